"""A Dynamixel bus on a pseudo-terminal: what a U2D2 adapter and its daisy chain look like.

`PtyBus` opens a pty, links a stable name to its slave side (as udev's /dev/ttyDXL_* names
do), and answers Protocol 2.0 instruction packets for its servos on a thread. Faults are
injected here, at the wire: instruction packets lost, status packets corrupted, a servo that
stops answering, the adapter unplugged (the pty closed: the driver's port fails as a USB
serial port does) and plugged back (a new pty under the same name).
"""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robots.aloha.drivers.control_table import GOAL_POSITION
from robots.aloha.emulator import protocol2 as p2
from robots.aloha.emulator.servo import Servo


@dataclass
class WireFaults:
    """What goes wrong on this bus now (changed by the emulator's fault plan or a test)."""

    drop: float = 0.0  # probability that an instruction packet never arrives
    corrupt: float = 0.0  # probability that a status packet arrives with a flipped byte
    silent: set[int] = field(default_factory=set)  # servo IDs that stop answering
    seed: int = 0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)


@dataclass
class WireStats:
    packets: int = 0
    dropped: int = 0
    corrupted: int = 0
    crc_errors: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    first_packet_at: float | None = None  # monotonic s: when a controller first spoke
    first_goal_at: float | None = None  # ... and first sent goal positions (a command)


class PtyBus:
    def __init__(self, name: str, link: Path, servos: list[Servo], seed: int = 0):
        self.name, self.link = name, Path(link)
        self.servos = {s.id: s for s in servos}
        self.faults = WireFaults(seed=seed)
        self.stats = WireStats()
        self.lock = threading.Lock()  # the servos' registers: this thread and the physics
        self._fds: tuple[int, int] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ---- life cycle ----------------------------------------------------------------------

    def start(self) -> None:
        self.plug()
        self._thread = threading.Thread(target=self._serve, name=f"bus-{self.name}",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self.unplug()

    def plug(self) -> None:
        """A fresh pty under the bus's name (the adapter plugged in)."""
        if self._fds is not None:
            return
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line discipline: bytes as on a serial line
        tmp = self.link.with_name(self.link.name + ".new")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(os.ttyname(slave))
        os.replace(tmp, self.link)
        self._fds = (master, slave)

    def unplug(self) -> None:
        """Close the pty: the driver's open port now fails with an I/O error."""
        fds, self._fds = self._fds, None
        if fds is not None:
            self.link.unlink(missing_ok=True)
            for fd in fds:
                os.close(fd)

    @property
    def plugged(self) -> bool:
        return self._fds is not None

    # ---- serving -------------------------------------------------------------------------

    def _serve(self) -> None:
        reader, last = p2.Reader(), None
        while not self._stop.is_set():
            fds = self._fds
            if fds is None:
                time.sleep(0.005)
                continue
            if fds is not last:  # replugged: what was in flight is gone
                reader, last = p2.Reader(), fds
            fd = fds[0]
            try:
                ready, _, _ = select.select([fd], [], [], 0.01)
                data = os.read(fd, 4096) if ready else b""
            except OSError:  # unplugged under us
                continue
            self.stats.bytes_in += len(data)
            for packet in reader.feed(data):
                self._answer(fd, packet)

    def _answer(self, fd: int, packet: p2.Packet) -> None:
        self.stats.packets += 1
        if self.stats.first_packet_at is None:
            self.stats.first_packet_at = time.monotonic()
        if self.faults.drop and self.faults.rng.random() < self.faults.drop:
            self.stats.dropped += 1
            return
        now = time.monotonic()
        with self.lock:
            replies = self._handle(packet, now)
        out = b"".join(replies)
        if out and self.faults.corrupt and self.faults.rng.random() < self.faults.corrupt:
            i = int(self.faults.rng.integers(7, len(out)))
            out = out[:i] + bytes([out[i] ^ 0x5A]) + out[i + 1:]
            self.stats.corrupted += 1
        if out:
            try:
                os.write(fd, out)
                self.stats.bytes_out += len(out)
            except OSError:
                pass

    def _listening(self, servo_id: int, now: float) -> Servo | None:
        s = self.servos.get(servo_id)
        if s is None or servo_id in self.faults.silent or now < s.deaf_until:
            return None
        s.tick(now)  # a watchdog that ran out before this packet fires, however late the
        s.last_heard = now  # physics loop (which also runs it) is to notice
        return s

    def _handle(self, packet: p2.Packet, now: float) -> list[bytes]:
        """The status packets the servos send back for one instruction packet."""
        if not packet.crc_ok:
            self.stats.crc_errors += 1
            s = self._listening(packet.id, now)  # a servo answers a garbled packet to it
            return [s.status(p2.ERR_CRC)] if s is not None else []
        if packet.id == p2.BROADCAST_ID:
            return self._broadcast(packet, now)
        s = self._listening(packet.id, now)
        if s is None:
            return []
        return [_unicast(s, packet, now)]

    def _broadcast(self, packet: p2.Packet, now: float) -> list[bytes]:
        inst, params = packet.inst, packet.params
        if inst == p2.PING:
            return [s.ping() for i in sorted(self.servos) if (s := self._listening(i, now))]
        if inst not in (p2.SYNC_READ, p2.SYNC_WRITE) or len(params) < 4:
            return []  # an instruction the servos do not take in broadcast: ignored
        address = int.from_bytes(params[0:2], "little")
        length = int.from_bytes(params[2:4], "little")
        if inst == p2.SYNC_READ:  # each listed servo answers in turn
            return [s.read(address, length) for i in params[4:]
                    if (s := self._listening(i, now))]
        body = params[4:]
        if address == GOAL_POSITION.address and self.stats.first_goal_at is None:
            self.stats.first_goal_at = now
        for k in range(0, len(body) - length, length + 1):  # ID, data, ID, data, ...
            s = self._listening(body[k], now)
            if s is not None:
                s.write(address, body[k + 1:k + 1 + length])  # sync write: no reply
        return []


def _unicast(s: Servo, packet: p2.Packet, now: float) -> bytes:
    inst, params = packet.inst, packet.params
    if inst == p2.PING:
        return s.ping()
    if inst == p2.READ and len(params) == 4:
        return s.read(int.from_bytes(params[0:2], "little"), int.from_bytes(params[2:4], "little"))
    if inst == p2.WRITE and len(params) >= 3:
        return s.status(s.write(int.from_bytes(params[0:2], "little"), params[2:]))
    if inst == p2.REBOOT:
        return s.reboot(now)
    if inst in (p2.READ, p2.WRITE):
        return s.status(p2.ERR_DATA_LENGTH)
    return s.status(p2.ERR_INSTRUCTION)
