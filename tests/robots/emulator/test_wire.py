"""Emulated servos on a real pty, spoken to by ROBOTIS' SDK: the behaviours of an X-series
servo that the driver relies on (e-manual control table and Protocol 2.0)."""

import time

import pytest

from robots.aloha.drivers import control_table as ct
from robots.aloha.emulator.servo import Servo
from robots.aloha.emulator.wire import PtyBus

sdk = pytest.importorskip("dynamixel_sdk")


@pytest.fixture
def wire(tmp_path, monkeypatch):
    # the SDK waits 2 x 16 ms for a reply; the emulated servos share two busy cores
    monkeypatch.setattr(sdk.port_handler, "LATENCY_TIMER", 50)
    bus = PtyBus("test", tmp_path / "ttyDXL_test", [Servo(1, "XM540-W270"),
                                                    Servo(2, "XM430-W350")])
    bus.start()
    port = sdk.PortHandler(str(bus.link))
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield bus, port, sdk.PacketHandler(2.0)
    port.closePort()
    bus.stop()


def test_ping_answers_each_model_and_nothing_for_absent_ids(wire):
    bus, port, ph = wire
    assert ph.ping(port, 1)[:2] == (1120, sdk.COMM_SUCCESS)
    assert ph.ping(port, 2)[:2] == (1020, sdk.COMM_SUCCESS)
    assert ph.ping(port, 3)[1] == sdk.COMM_RX_TIMEOUT
    found, result = ph.broadcastPing(port)
    assert result == sdk.COMM_SUCCESS and {i: m for i, (m, _) in found.items()} == {
        1: 1120, 2: 1020}


def test_eeprom_is_locked_while_the_torque_is_on(wire):
    bus, port, ph = wire
    assert ph.write1ByteTxRx(port, 1, ct.OPERATING_MODE.address, 5) == (sdk.COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address, 1) == (sdk.COMM_SUCCESS, 0)
    result, error = ph.write1ByteTxRx(port, 1, ct.OPERATING_MODE.address, 3)
    assert (result, error) == (sdk.COMM_SUCCESS, 0x07)  # Access Error
    assert ph.read1ByteTxRx(port, 1, ct.OPERATING_MODE.address)[0] == 5
    # read-only items refuse writes; out-of-range values are a Data Range Error
    assert ph.write2ByteTxRx(port, 1, ct.PRESENT_CURRENT.address, 5)[1] == 0x07
    assert ph.write1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address, 2)[1] == 0x04


def test_goal_position_outside_the_position_limits_is_refused(wire):
    bus, port, ph = wire
    before = ph.read4ByteTxRx(port, 2, ct.GOAL_POSITION.address)[0]
    assert ph.write4ByteTxRx(port, 2, ct.GOAL_POSITION.address, 5000)[1] == 0x06
    assert ph.read4ByteTxRx(port, 2, ct.GOAL_POSITION.address)[0] == before


def test_sync_read_and_sync_write_reach_every_listed_servo(wire):
    bus, port, ph = wire
    write = sdk.GroupSyncWrite(port, ph, ct.GOAL_POSITION.address, 4)
    for i, v in ((1, 1000), (2, 3000)):
        write.addParam(i, list(v.to_bytes(4, "little")))
    assert write.txPacket() == sdk.COMM_SUCCESS
    read = sdk.GroupSyncRead(port, ph, ct.GOAL_POSITION.address, 4)
    read.addParam(1)
    read.addParam(2)
    assert read.txRxPacket() == sdk.COMM_SUCCESS
    assert [read.getData(i, ct.GOAL_POSITION.address, 4) for i in (1, 2)] == [1000, 3000]


def test_hardware_error_sets_the_alert_bit_until_a_reboot(wire):
    bus, port, ph = wire
    ph.write1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address, 1)
    with bus.lock:
        bus.servos[1].fail(ct.HW_OVERLOAD)
    value, result, error = ph.read1ByteTxRx(port, 1, ct.HARDWARE_ERROR_STATUS.address)
    assert (value, result, error) == (ct.HW_OVERLOAD, sdk.COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address)[0] == 0  # shut down
    assert ph.write1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address, 1)[1] == 0x81  # refused
    assert ph.reboot(port, 1) == (sdk.COMM_SUCCESS, 0x80)  # answered, then restarts
    time.sleep(0.15)
    assert ph.read1ByteTxRx(port, 1, ct.HARDWARE_ERROR_STATUS.address) == (0, 0, 0)


def test_bus_watchdog_stops_the_servo_and_locks_its_goals(wire):
    bus, port, ph = wire
    ph.write1ByteTxRx(port, 1, ct.TORQUE_ENABLE.address, 1)
    ph.write4ByteTxRx(port, 1, ct.GOAL_POSITION.address, 3000)  # far from where it is
    assert ph.write1ByteTxRx(port, 1, ct.BUS_WATCHDOG.address, 3) == (0, 0)  # 60 ms
    time.sleep(0.1)  # the bus is quiet; nothing runs tick() here, so do it as the loop does
    with bus.lock:
        servo = bus.servos[1]
        servo.tick(time.monotonic())
        present = servo.get(ct.PRESENT_POSITION)
    assert servo.watchdog_fired_at is not None
    assert ph.read1ByteTxRx(port, 1, ct.BUS_WATCHDOG.address)[0] == 0xFF  # -1
    assert ph.read4ByteTxRx(port, 1, ct.GOAL_POSITION.address)[0] == present  # holds
    assert ph.write4ByteTxRx(port, 1, ct.GOAL_POSITION.address, 2500)[1] == 0x04
    assert ph.write1ByteTxRx(port, 1, ct.BUS_WATCHDOG.address, 0) == (0, 0)  # cleared
    assert ph.write4ByteTxRx(port, 1, ct.GOAL_POSITION.address, 2500) == (0, 0)


def test_a_corrupted_instruction_gets_a_crc_error(wire):
    bus, port, ph = wire
    packet = bytearray.fromhex("FF FF FD 00 01 03 00 01 19 4E")
    packet[-1] ^= 0xFF
    port.clearPort()
    port.writePort(bytes(packet))
    port.setPacketTimeout(11)
    reply, result = ph.rxPacket(port, False)
    assert result == sdk.COMM_SUCCESS and reply[8] == 0x03  # CRC Error
    assert bus.stats.crc_errors == 1
