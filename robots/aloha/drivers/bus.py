"""One Dynamixel bus (a U2D2 adapter and the servos of one arm) through ROBOTIS' SDK.

Every failure is a DriverError whose message names the bus, the servo and the SDK's reason
(a timeout, a corrupt reply, the servo's error byte); a port that fails (the adapter was
unplugged) is closed and reopened by name on the next call, as udev names it again.
"""

from __future__ import annotations

import contextlib
import termios

import dynamixel_sdk as sdk
import serial

from robots.aloha.driver import DriverError
from robots.aloha.drivers import control_table as ct

# what a serial port raises when its adapter is gone (termios.error is no OSError)
PORT_ERRORS = (OSError, serial.SerialException, termios.error)


class _Port(sdk.PortHandler):
    """The SDK's port, with the adapter's latency timer as a setting: the SDK waits for a
    reply 2 x 16 ms (an FTDI chip's default) plus the bytes' time. A U2D2 set to 1 ms
    (ALOHA's udev rule) answers far sooner; a loaded computer may need longer."""

    def __init__(self, name: str, latency_ms: float):
        super().__init__(name)
        self.latency_ms = latency_ms

    def setPacketTimeout(self, packet_length):  # noqa: N802 (the SDK's name)
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = self.tx_time_per_byte * packet_length + 2 * self.latency_ms + 2.0


class Bus:
    def __init__(self, name: str, port: str, baud: int, latency_ms: float = 16.0):
        self.name, self.port, self.baud = name, port, baud
        self.latency_ms = latency_ms
        self.packets = sdk.PacketHandler(2.0)
        self._port: _Port | None = None
        self.reopened = 0  # times the port was opened again after a failure

    # ---- the port ------------------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def open(self) -> None:
        if self._port is not None:
            return
        port = _Port(self.port, self.latency_ms)
        try:
            ok = port.openPort() and port.setBaudRate(self.baud)
        except PORT_ERRORS as e:
            raise DriverError(f"{self.name}: cannot open {self.port}: {e}: check the "
                              "adapter's cable and udev name") from None
        if not ok:
            raise DriverError(f"{self.name}: {self.port} refused {self.baud} baud")
        self._port = port

    def close(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            with contextlib.suppress(*PORT_ERRORS):
                port.closePort()

    def _require(self) -> _Port:
        if self._port is None:
            self.open()
            self.reopened += 1
        return self._port

    def _io(self, what: str, fn, *args):
        """Call the SDK; a port failure closes the port (reopened next time)."""
        port = self._require()
        try:
            return fn(port, *args)
        except PORT_ERRORS as e:
            self.close()
            raise DriverError(f"{self.name}: {what}: port {self.port} failed ({e}): "
                              "adapter unplugged?") from None

    def _check(self, what: str, result: int, error: int = 0) -> None:
        if result != sdk.COMM_SUCCESS:
            raise DriverError(f"{self.name}: {what}: {self.packets.getTxRxResult(result)}")
        if error & 0x7F:
            raise DriverError(f"{self.name}: {what}: {self.packets.getRxPacketError(error)}")

    # ---- single servos -------------------------------------------------------------------

    def ping(self, servo_id: int) -> tuple[int, bool]:
        """(model number, alert bit set)."""
        model, result, error = self._io(f"ping id {servo_id}", self.packets.ping, servo_id)
        self._check(f"ping id {servo_id}", result, error)
        return model, bool(error & 0x80)

    def read(self, item: ct.Item, servo_id: int) -> int:
        what = f"read {item.address} of id {servo_id}"
        data, result, error = self._io(what, self.packets.readTxRx, servo_id, item.address,
                                       item.size)
        self._check(what, result, error)
        return ct.from_bytes(item, bytes(data))

    def write(self, item: ct.Item, servo_id: int, value: int) -> None:
        what = f"write {value} at {item.address} of id {servo_id}"
        data = list(ct.to_bytes(item, value))
        result, error = self._io(what, self.packets.writeTxRx, servo_id, item.address,
                                 item.size, data)
        self._check(what, result, error)

    def reboot(self, servo_id: int) -> None:
        result, error = self._io(f"reboot id {servo_id}", self.packets.reboot, servo_id)
        self._check(f"reboot id {servo_id}", result, error)

    # ---- all servos at once ----------------------------------------------------------------

    def sync_read(self, address: int, length: int, ids: list[int]) -> dict[int, bytes]:
        """One Sync Read packet; every listed servo answers in turn."""
        what = f"sync read {address}+{length} of ids {ids}"

        def run(port):
            group = sdk.GroupSyncRead(port, self.packets, address, length)
            for i in ids:
                group.addParam(i)
            return group, group.txRxPacket()

        group, result = self._io(what, run)
        self._check(what, result)
        return {i: bytes(group.data_dict[i][:length]) for i in ids}

    def sync_write(self, item: ct.Item, values: dict[int, int]) -> None:
        """One Sync Write packet (no reply: the servos do not answer broadcasts)."""
        what = f"sync write at {item.address}"

        def run(port):
            group = sdk.GroupSyncWrite(port, self.packets, item.address, item.size)
            for i, v in values.items():
                group.addParam(i, list(ct.to_bytes(item, v)))
            return group.txPacket()

        self._check(what, self._io(what, run))
