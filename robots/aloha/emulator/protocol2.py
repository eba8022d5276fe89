"""Dynamixel Protocol 2.0 on the servo's side of the wire: packets, CRC-16, byte stuffing.

The driver talks through ROBOTIS' dynamixel-sdk; this codec exists so that the emulated
servos answer the SDK byte for byte as X-series servos do (e-manual, "Protocol 2.0").

A packet: FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAMS | CRC_L CRC_H. LEN counts INST,
the (stuffed) parameters and the CRC. Status packets carry INST 0x55 and an ERROR byte
before their parameters. Stuffing: wherever FF FF FD appears after the header, an extra FD
follows, so a receiver never mistakes data for the start of a packet.
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
STATUS = 0x55

PING, READ, WRITE, REG_WRITE, ACTION, FACTORY_RESET = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
REBOOT, CLEAR = 0x08, 0x10
SYNC_READ, SYNC_WRITE, BULK_READ, BULK_WRITE = 0x82, 0x83, 0x92, 0x93

# The status packet's ERROR byte: an error number in bits 0-6, bit 7 the hardware alert.
ERR_RESULT_FAIL, ERR_INSTRUCTION, ERR_CRC = 0x01, 0x02, 0x03
ERR_DATA_RANGE, ERR_DATA_LENGTH, ERR_DATA_LIMIT, ERR_ACCESS = 0x04, 0x05, 0x06, 0x07
ALERT = 0x80


def _table() -> list[int]:
    """CRC-16 with polynomial 0x8005, MSB first, initial value 0 (the e-manual's)."""
    out = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        out.append(crc & 0xFFFF)
    return out


_CRC_TABLE = _table()


def crc16(data: bytes) -> int:
    crc = 0
    for b in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """FF FF FD -> FF FF FD FD, over INST + PARAMS."""
    out = bytearray()
    for b in body:
        out.append(b)
        if b == 0xFD and out[-3:] == b"\xff\xff\xfd":
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    out, i = bytearray(), 0
    while i < len(body):
        out.append(body[i])
        if body[i - 2:i + 2] == b"\xff\xff\xfd\xfd" and i >= 2:
            i += 1  # the stuffed FD after FF FF FD: drop it
        i += 1
    return bytes(out)


def encode(packet_id: int, body: bytes) -> bytes:
    """A whole packet from its ID and its unstuffed INST + PARAMS (or 0x55, ERROR, PARAMS)."""
    stuffed = stuff(body)
    head = HEADER + bytes([packet_id]) + (len(stuffed) + 2).to_bytes(2, "little")
    crc = crc16(head + stuffed)
    return head + stuffed + crc.to_bytes(2, "little")


def instruction(packet_id: int, inst: int, params: bytes = b"") -> bytes:
    return encode(packet_id, bytes([inst]) + params)


def status(packet_id: int, error: int = 0, params: bytes = b"") -> bytes:
    return encode(packet_id, bytes([STATUS, error]) + params)


@dataclass(frozen=True)
class Packet:
    id: int
    inst: int
    params: bytes  # unstuffed (for a status packet: ERROR first, then the data)
    crc_ok: bool


class Reader:
    """Bytes in, packets out: finds headers, waits for whole packets, checks the CRC.

    Junk before a header is skipped (a line that was noisy, half a packet after a
    replug). A packet whose CRC is wrong is returned with `crc_ok=False`: a servo answers
    it with a CRC error, and never acts on it.
    """

    MAX_LEN = 1024  # a longer LEN is a corrupt header, not a packet to wait for

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[Packet]:
        self._buf.extend(data)
        out = []
        while (p := self._next()) is not None:
            out.append(p)
        return out

    def _next(self) -> Packet | None:
        buf = self._buf
        start = buf.find(HEADER)
        if start < 0:
            del buf[: max(0, len(buf) - 3)]  # keep a possible partial header
            return None
        del buf[:start]
        if len(buf) < 7:
            return None
        length = int.from_bytes(buf[5:7], "little")
        if length < 3 or length > self.MAX_LEN:
            del buf[:1]  # not a real header: look for the next one
            return self._next()
        end = 7 + length
        if len(buf) < end:
            return None
        raw = bytes(buf[:end])
        del buf[:end]
        body = unstuff(raw[7:-2])
        ok = crc16(raw[:-2]) == int.from_bytes(raw[-2:], "little")
        return Packet(raw[4], body[0], body[1:], ok)
