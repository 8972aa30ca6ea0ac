"""Unitree's message CRC: CRC-32, polynomial 0x04C11DB7, initial 0xFFFFFFFF, no final XOR, MSB
first, over the message's C struct (natural alignment, zero padding: `clayout.py`) read as
little-endian 32-bit words, without the final `crc` word (LowCmd_ 1004 B -> 250 words,
LowState_ 2092 B -> 522 words).

`crc32_words_bitwise` is the definition, one bit at a time (the test oracle); `crc32_le` is the
same CRC through zlib's reflected CRC-32 (bytes and result bit-reversed, final XOR undone), fast
enough for the robot double at 500 Hz.
"""
import binascii

import numpy as np

POLY = 0x04C11DB7
_REV8 = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))


def crc32_words_bitwise(words):
    """The CRC over 32-bit words, each fed from bit 31 down to bit 0."""
    crc = 0xFFFFFFFF
    for w in words:
        for bit in range(31, -1, -1):
            top = ((crc >> 31) & 1) ^ ((w >> bit) & 1)
            crc = (crc << 1) & 0xFFFFFFFF
            if top:
                crc ^= POLY
    return crc


def _rev32(x):
    return int(f"{x:032b}"[::-1], 2)


def crc32_le(buf):
    """The CRC over `buf` (a multiple of 4 bytes) as little-endian words."""
    if len(buf) % 4:
        raise ValueError(f"CRC input of {len(buf)} bytes is not a whole number of 32-bit words")
    be = np.frombuffer(bytes(buf), dtype="<u4").astype(">u4").tobytes()
    z = binascii.crc32(be.translate(_REV8))
    return _rev32(z ^ 0xFFFFFFFF)


def words_le(buf):
    return [int(w) for w in np.frombuffer(bytes(buf), dtype="<u4")]
