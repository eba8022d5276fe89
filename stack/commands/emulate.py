"""`stack emulate`: an emulated ALOHA on pseudo-terminals, until stopped.

It writes a robot config (`--write-config`) that `stack run --robot PATH` takes, prints what
happens on its buses (watchdog stops, faults starting and clearing), its servos' status on
SIGUSR1 (one JSON line), and stops cleanly on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import argparse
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
                              faults=args.fault)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGUSR1, lambda *_: print(json.dumps(emu.status()), flush=True))
    with emu:
        try:
            emu.write_config(out)
        except OSError as e:
            raise UserError(f"cannot write {out}: {e.strerror}") from None
        print(f"emulated ALOHA ({args.physics} physics, task {args.task}): buses in {folder}; "
              f"robot config {out}: run `stack run --robot {out} --task {args.task}`",
              flush=True)
        _serve(emu, stop, args.duration)
    if twin is not None:
        twin.close()
    print(f"stopped: {json.dumps(_summary(emu))}", flush=True)
    return 0


def _serve(emu, stop: threading.Event, duration: float | None) -> None:
    shown, t0 = 0, time.monotonic()
    try:
        while not stop.wait(0.05):
            for e in emu.events[shown:]:
                print(f"[{e.t - t0:8.3f} s] {e.bus}: {e.text}", flush=True)
            shown = len(emu.events)
            if duration is not None and time.monotonic() - t0 >= duration:
                break
    except KeyboardInterrupt:
        pass
    for e in emu.events[shown:]:
        print(f"[{e.t - t0:8.3f} s] {e.bus}: {e.text}", flush=True)


def _summary(emu) -> dict:
    return {name: {k: bus[k] for k in ("packets", "dropped", "corrupted")}
            for name, bus in emu.status().items()}
