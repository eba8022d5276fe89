"""`stack review PATH.rrd [--web] [--port N]`: open a recording in the Rerun viewer.

The layout is the recording's own default blueprint (stack/recorder/blueprint.py). The
viewer runs as the `rerun` executable that ships with rerun-sdk, with its analytics
turned off through a private config folder (the user's own Rerun settings are left as
they are). `--web` serves the web viewer on 127.0.0.1 only, for a headless machine, with
the browser-side analytics turned off too (web_viewer.py).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rerun_cli

from stack.errors import UserError
from stack.recorder.readback import Recording
from stack.recorder.web_viewer import ViewerFront

RRD_MAGIC = b"RRF"  # every .rrd starts with RRF<version>
HOST = "127.0.0.1"
START_TIMEOUT_S = 30.0


def review(path: str, web: bool = False, port: int = 9090) -> int:
    rrd = check_recording(path)
    exe = viewer_executable()
    env = viewer_env(exe)
    if not web:
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            raise UserError("no display to open the viewer on: use `stack review PATH --web` "
                            "and open the printed URL in a browser")
        return subprocess.call([exe, str(rrd)], env=env)
    proc, front = serve_web(rrd, port, exe=exe, env=env)
    # The viewer runs in its own session: a SIGTERM or hang-up must still stop it.
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _exit_on_signal)
    print(f"serving {rrd} at {front.url}  (Ctrl-C to stop)", flush=True)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        stop(proc)
        front.close()


def _exit_on_signal(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


def serve_web(
    rrd: Path, port: int, *, exe: str | None = None, env: dict[str, str] | None = None
) -> tuple[subprocess.Popen, ViewerFront]:
    """Serve the web viewer for `rrd` on 127.0.0.1:port; returns Rerun's process and the front.

    Rerun's own web-viewer server runs on a private port behind the front
    (stack/recorder/web_viewer.py), which serves the recording and the page.
    """
    if not 0 < port < 65536:
        raise UserError(f"--port {port} is not a TCP port: choose one in 1..65535")
    try:
        front = ViewerFront(rrd, port, viewer_port=_free_port(avoid=port))
    except OSError:
        raise UserError(f"port {port} on {HOST} is in use: pass another with --port N") from None
    cmd = [
        exe or viewer_executable(), "--serve-web", "--bind", HOST,
        "--web-viewer-port", str(front.viewer_port), "--port", str(_free_port(avoid=port)),
        front.recording_url,
    ]
    log = tempfile.TemporaryFile()  # noqa: SIM115 - lives as long as the viewer process
    proc = subprocess.Popen(
        cmd, env=env or viewer_env(cmd[0]), stdout=subprocess.DEVNULL, stderr=log,
        start_new_session=True,  # Ctrl-C reaches us; we stop the viewer ourselves
    )
    front.start()
    deadline = time.monotonic() + START_TIMEOUT_S
    while not _listening(front.viewer_port):
        if proc.poll() is not None:
            front.close()
            log.seek(0)
            err = log.read().decode(errors="replace").strip()
            last = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
            raise UserError(f"the Rerun web viewer did not start: {last}")
        if time.monotonic() > deadline:
            stop(proc)
            front.close()
            raise UserError(f"the Rerun web viewer did not start within {START_TIMEOUT_S:.0f} s")
        time.sleep(0.1)
    return proc, front


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def check_recording(path: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise UserError(f"recording {p} does not exist: pass the episode.rrd of a run "
                        "(runs/<episode>/episode.rrd)")
    if p.is_dir():
        found = sorted(p.glob("*.rrd")) or sorted(p.glob("*/episode.rrd"))
        hint = f", e.g. {found[0]}" if found else ""
        raise UserError(f"{p} is a folder: pass one .rrd file{hint}")
    try:
        with p.open("rb") as f:
            head = f.read(4)
    except OSError as e:
        raise UserError(f"cannot read {p}: {e.strerror}") from None
    if p.suffix != ".rrd" or not head.startswith(RRD_MAGIC):
        raise UserError(f"{p} is not a Rerun recording (.rrd): pass an episode.rrd "
                        "written by `stack run`")
    check_decodes(p)
    return p


def check_decodes(p: Path) -> None:
    """Refuse a recording that does not decode as a whole, or holds no data.

    A run that was killed leaves a file without footer, maybe ending in a torn message;
    the viewer shows its complete part, which `Recording` reads, so the file is reviewed,
    with a note. Decoding costs about 7 ms per MB.
    """
    try:
        rec = Recording(p)
    except OSError as e:  # reading it, or copying its complete part to the temp folder
        raise UserError(f"cannot check {p} ({e.strerror or e}): make sure it is readable "
                        f"and {tempfile.gettempdir()} has room for a copy") from None
    except (RuntimeError, ValueError) as e:
        # One line, without the reader's own (maybe temporary) path.
        first = (str(e).strip().splitlines() or [type(e).__name__])[0]
        reason = re.sub(r"\S+\.rrd: ", "", first)
        raise UserError(f"recording {p} is truncated or corrupt ({reason}): re-record it "
                        "with `stack run`, or pass another episode.rrd") from None
    if not rec.entity_paths():
        raise UserError(f"recording {p} holds no data (cut short right at the start?): "
                        "re-record it with `stack run`, or pass another episode.rrd")
    if rec.torn_bytes:
        size = p.stat().st_size
        print(f"note: recording {p} was cut short (the run was killed?); the viewer shows "
              f"its first {size - rec.torn_bytes} of {size} bytes", file=sys.stderr)


def viewer_executable() -> str:
    exe = Path(rerun_cli.__file__).with_name("rerun")
    if not exe.exists():
        raise UserError(f"the Rerun viewer executable is missing ({exe}): "
                        "reinstall rerun-sdk (pip install --force-reinstall rerun-sdk)")
    return str(exe)


def viewer_env(exe: str | None = None) -> dict[str, str]:
    """The environment for the viewer: analytics off via a private Rerun config folder.

    `rerun analytics disable` is run once against that folder, so the settings file is
    written by Rerun itself in the format it reads.
    """
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "core-vla-stack"
    config = base / "rerun-config"
    env = {**os.environ, "XDG_CONFIG_HOME": str(config)}
    settings = config / "rerun" / "analytics.json"
    try:
        enabled = json.loads(settings.read_text()).get("analytics_enabled", True)
    except (OSError, ValueError):
        enabled = True
    if enabled is not False:
        try:
            config.mkdir(parents=True, exist_ok=True)
            subprocess.run([exe or viewer_executable(), "analytics", "disable"], env=env,
                           capture_output=True, timeout=30, check=True)
        except (OSError, subprocess.SubprocessError) as e:
            raise UserError(f"cannot turn the viewer's analytics off in {config} ({e}): "
                            "set XDG_CACHE_HOME to a writable folder") from None
    return env


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex((HOST, port)) == 0


def _free_port(avoid: int) -> int:
    while True:
        with socket.socket() as s:
            s.bind((HOST, 0))
            port = s.getsockname()[1]
        if port != avoid:
            return port


def review_command(args: argparse.Namespace) -> int:
    if args.routing:
        if args.web:
            raise UserError("--routing draws a PNG and --web serves a recording: use one")
        return routing_figure(args.path, Path(args.out), as_json=args.json)
    if len(args.path) != 1:
        raise UserError(f"{len(args.path)} recordings given: the viewer opens one .rrd "
                        "(--routing draws several episodes' expert usage)")
    if args.json:
        raise UserError("--json goes with --routing (the viewer prints nothing)")
    return review(args.path[0], web=args.web, port=args.port)


def routing_figure(paths: list[str], out: Path, as_json: bool = False) -> int:
    """Expert usage of the episodes under `paths`, drawn to `out` (docs/routing.md)."""
    from stack.eval import routing, routing_plot

    if out.suffix.lower() != ".png":
        raise UserError(f"--out {out}: the figure is a PNG, give a path ending in .png")
    episodes, untraced = [], []
    for folder in routing.episode_dirs(paths):
        check_recording(str(folder / "episode.rrd"))
        ep = routing.read_episode(folder)
        (episodes if ep is not None else untraced).append(ep or folder)
    for folder in untraced:
        print(f"note: {folder} has no routing trace (a scripted or served policy, or "
              "recording.routing_trace=false): left out", file=sys.stderr)
    if not episodes:
        raise UserError("none of the episodes has a routing trace: record a local CoRE-VLA "
                        "with `stack run` or `stack eval --record`")
    u = routing.usage(episodes)
    routing_plot.plot(u, out)
    if as_json:
        print(json.dumps({**u, "figure": str(out)}))
        return 0
    labels = [f"G{e}" if e < u["n_general"] else f"M{e - u['n_general']}"
              for e in range(len(u["overall"]))]
    print(f"{u['episodes']} episodes, {u['chunks']} chunks, {u['dispatches']} dispatches")
    print(f"{'':34s}" + "".join(f"{x:>6s}" for x in labels))
    for kind in ("task", "subgoal", "z_mod"):
        for name, row in u[f"by_{kind}"].items():
            print(f"{name[:33]:34s}" + "".join(f"{100 * v:6.1f}" for v in row["usage"]))
    print(f"figure: {out}")
    return 0
