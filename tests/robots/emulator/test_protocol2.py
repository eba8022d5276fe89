"""The emulator's Protocol 2.0 codec against the e-manual's worked examples and the SDK."""

import os
import tty

import pytest

from robots.aloha.emulator import protocol2 as p2

# (what, packet) from the e-manual's Protocol 2.0 page: whole packets, CRC included
SAMPLES = [
    ("ping id 1", "FF FF FD 00 01 03 00 01 19 4E"),
    ("ping status (model 1030, fw 38)", "FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
    ("read 132, 4 bytes", "FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
    ("read status 166", "FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),
    ("write 512 at 116", "FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
    ("write status", "FF FF FD 00 01 04 00 55 00 A1 0C"),
    ("reboot id 1", "FF FF FD 00 01 03 00 08 2F 4E"),
    ("sync read 132 of ids 1, 2", "FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"),
    ("sync write 116: 150, 170",
     "FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"),
]


@pytest.mark.parametrize("what,hexes", SAMPLES, ids=[s[0] for s in SAMPLES])
def test_crc_and_encoding_match_the_e_manual(what, hexes):
    raw = bytes.fromhex(hexes)
    assert p2.crc16(raw[:-2]) == int.from_bytes(raw[-2:], "little")
    (packet,) = p2.Reader().feed(raw)
    assert packet.crc_ok
    assert p2.encode(packet.id, bytes([packet.inst]) + packet.params) == raw


def test_crc_catches_a_flipped_bit():
    raw = bytearray.fromhex(SAMPLES[2][1])
    raw[9] ^= 0x01
    (packet,) = p2.Reader().feed(bytes(raw))
    assert not packet.crc_ok


def test_stuffing_inserts_fd_after_ff_ff_fd_and_round_trips():
    params = bytes([0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x01])
    wire = p2.instruction(1, p2.WRITE, params)
    assert b"\xff\xff\xfd\xfd\x01" in wire
    assert int.from_bytes(wire[5:7], "little") == 1 + len(params) + 1 + 2  # stuffed length
    (packet,) = p2.Reader().feed(wire)
    assert packet.crc_ok and packet.params == params
    assert p2.unstuff(p2.stuff(b"\xff\xff\xfd\xfd")) == b"\xff\xff\xfd\xfd"


def test_reader_skips_junk_and_waits_for_split_packets():
    ping = bytes.fromhex(SAMPLES[0][1])
    reader = p2.Reader()
    assert reader.feed(b"\x00\xff\x13" + ping[:5]) == []
    (packet,) = reader.feed(ping[5:] + ping)[:1]
    assert packet.id == 1 and packet.inst == p2.PING


def test_the_sdk_reads_a_stuffed_status_packet_from_a_pty():
    """The codec stuffs a status whose data holds FF FF FD; the SDK, reading the pty, gets
    the value back. (The other way, dynamixel-sdk 4.1.0 sends such data unstuffed:
    txPacket drops addStuffing's result. The codec reads that too; the driver's own
    packets never hold FF FF FD.)"""
    sdk = pytest.importorskip("dynamixel_sdk")
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        port = sdk.PortHandler(os.ttyname(slave))
        assert port.openPort()
        handler = sdk.PacketHandler(2.0)
        assert handler.readTx(port, 7, 116, 4) == sdk.COMM_SUCCESS
        (asked,) = p2.Reader().feed(os.read(master, 64))
        reply = p2.status(7, 0, b"\x00\xff\xff\xfd")
        assert b"\xff\xff\xfd\xfd" in reply
        os.write(master, reply)
        data, result, error = handler.readRx(port, 7, 4)
        port.closePort()
    finally:
        os.close(master)
        os.close(slave)
    assert asked.crc_ok and asked.inst == p2.READ and asked.params == bytes([116, 0, 4, 0])
    assert result == sdk.COMM_SUCCESS and error == 0
    assert bytes(data) == b"\x00\xff\xff\xfd"
