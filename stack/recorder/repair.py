"""A recording cut short (killed, disk full) may end in a half-written message.

An .rrd is a 12-byte file header ("RRF" + version + options) followed by messages, each
a 16-byte header (kind: u64 LE, length: u64 LE) and its payload; a cleanly closed file
ends with an End message (kind 0) and its footer. Rerun's viewer and CLI read a file up
to a torn message, but its Python reader refuses the whole file: `complete_length` finds
where the last complete message ends so the rest can be cut off.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

FILE_HEADER = 12
MESSAGE_HEADER = struct.Struct("<QQ")
END = 0


def complete_length(path: str | Path) -> int | None:
    """Bytes up to the end of the last complete message, or None if the file is whole."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        if f.read(3) != b"RRF":
            raise ValueError(f"{path} is not a Rerun recording (.rrd)")
        offset = FILE_HEADER
        f.seek(offset)
        while True:
            head = f.read(MESSAGE_HEADER.size)
            if len(head) < MESSAGE_HEADER.size:
                return None if len(head) == 0 else offset  # a torn message header
            kind, length = MESSAGE_HEADER.unpack(head)
            if kind == END:
                return None  # closed cleanly: the footer follows
            if offset + MESSAGE_HEADER.size + length > size:
                return offset  # a torn payload
            offset += MESSAGE_HEADER.size + length
            f.seek(offset)


def cut_torn_tail(path: str | Path) -> int:
    """Truncate a torn last message; returns the bytes cut (0 when the file was whole)."""
    keep = complete_length(path)
    if keep is None:
        return 0
    cut = os.path.getsize(path) - keep
    if cut:
        os.truncate(path, keep)
    return cut
