"""`stack emulate`: an emulated ALOHA on pseudo-terminals, until stopped.

It writes a robot config (`--write-config`) that `stack run --robot PATH` takes, prints what
happens on its buses (watchdog stops, faults starting and clearing), its servos' status on
SIGUSR1 (one JSON line), and stops cleanly on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import tempfile
import threading
import time
from pathlib import Path

from stack.errors import UserError
from stack.setup.emulator import make_emulator


def emulate_command(args: argparse.Namespace) -> int:
    out = Path(args.write_config)
    if out.suffix not in (".yaml", ".yml"):
        raise UserError(f"--write-config {out}: give a .yaml path (stack run --robot takes it)")
    folder = Path(args.dir) if args.dir else Path(tempfile.mkdtemp(prefix="aloha-emu-"))
    emu, twin = make_emulator(args.task, folder, physics=args.physics, seed=args.seed,
                              faults=args.fault, camera_hz=args.camera_hz,
                              camera_size=args.camera_size, depth=not args.no_depth)
    signal.signal(signal.SIGTERM, lambda *_: emu.request_stop())
    signal.signal(signal.SIGUSR1, lambda *_: print(json.dumps(
        {**emu.status(), "timing": emu.timing()}), flush=True))
    printer = threading.Thread(target=_print_events, args=(emu,), daemon=True)
    with emu.start(loop=False):  # the physics runs here: the twin's renderer was made here
        try:
            emu.write_config(out)
        except OSError as e:
            raise UserError(f"cannot write {out}: {e.strerror}") from None
        print(f"emulated ALOHA ({args.physics} physics, task {args.task}, seed {args.seed}): "
              f"buses in {folder}; robot config {out}: run "
              f"`stack run --robot {out} --task {args.task}`",
              flush=True)
        printer.start()
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C: stop cleanly
            emu.run(args.duration)
    printer.join(timeout=1.0)
    summary = _summary(emu, twin)
    if twin is not None:
        twin.close()
    print(f"stopped: {json.dumps(summary)}", flush=True)
    return 0


def _print_events(emu) -> None:
    """Each bus event as it happens (watchdog stops, faults), until the emulator stops."""
    shown, t0 = 0, time.monotonic()
    while True:
        done = emu.stopped
        for e in emu.events[shown:]:
            print(f"[{e.t - t0:8.3f} s, monotonic {e.t:.3f}] {e.bus}: {e.text}", flush=True)
        shown = len(emu.events)
        if done:
            return
        time.sleep(0.05)


def _summary(emu, twin) -> dict:
    """Packets per bus, how the emulator kept time, and with the twin its task's score:
    over the real backend the stack cannot score an episode, the world behind it can."""
    out = {name: {k: bus[k] for k in ("packets", "dropped", "corrupted")}
           for name, bus in emu.status().items()}
    out["timing"] = emu.timing()
    if twin is not None:
        score = twin.score()
        out["twin"] = {"seed": twin.seed, "score": score.score, "success": score.success,
                       "subgoals": score.subgoals}
    return out
