"""`stack bench driver`: one control cycle of the Dynamixel driver on the emulated ALOHA.

A cycle is what the stack does each step on hardware: read_joints (one Sync Read of the
present block per follower bus) and write_joints (one Sync Write of goal positions per
bus), plus the same Sync Read on both leader buses (teleoperation reads them too): all
servos of four arms. The wire's physical floor is the bytes that cycle puts on each bus
at 1 Mbps, 10 bits a byte (8N1); the driver visits the buses one after another, so the
floor of a cycle is the sum over buses. A pty carries bytes at memory speed, not at 1 Mbps:
`cycle_ms` is the SDK's and the emulated servos' own time (the emulator runs in this
process, its threads sharing the interpreter with the SDK's polling), and on the real wire
a cycle takes at least `wire_floor_ms` plus the adapters' latency. Compare on one machine.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

BAUD = 1_000_000
BITS_PER_BYTE = 10


def wire_bytes(servos: int, data: int = 10, goal: int = 4) -> dict[str, int]:
    """Bytes on one bus for one Sync Read of `data` bytes and one Sync Write of `goal`."""
    sync_read = 14 + servos  # header 7 + inst + addr 2 + len 2 + IDs + CRC 2
    statuses = servos * (11 + data)  # header 7 + inst + error + data + CRC 2, each
    sync_write = 14 + servos * (1 + goal)
    return {"read": sync_read + statuses, "write": sync_write}


def run(cycles: int = 300) -> dict:
    from robots.aloha.drivers.dynamixel import DynamixelAloha
    from robots.aloha.emulator.aloha import EmulatedAloha
    from robots.aloha.emulator.physics import ServoPhysics

    with EmulatedAloha(tempfile.mkdtemp(prefix="bench-driver-"), ServoPhysics()) as emu:
        args = emu.robot_config()["real"]["driver_args"]
        driver = DynamixelAloha(device=emu.port("follower_left"), **args)
        driver.open()
        q = driver.read_joints().positions
        times = []
        for _ in range(cycles):
            t = time.perf_counter()
            driver.read_joints()
            driver.read_leaders()
            driver.write_joints(q)
            times.append(time.perf_counter() - t)
            time.sleep(0.002)  # let the emulator's loop run between cycles
        driver.close()
    servos = len(emu.layouts["follower_left"].ids)
    per_bus = wire_bytes(servos)
    total = 2 * (per_bus["read"] + per_bus["write"]) + 2 * per_bus["read"]
    ms = np.asarray(times) * 1e3
    return {
        "cycle_ms_p50": float(np.percentile(ms, 50)),
        "cycle_ms_p99": float(np.percentile(ms, 99)),
        "wire_bytes_per_cycle": int(total),
        "wire_floor_ms": total * BITS_PER_BYTE / BAUD * 1e3,
        "servos": 4 * servos,
        "cycles": cycles,
    }
