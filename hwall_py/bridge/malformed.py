"""Malformed datagrams, each invalid by construction and labelled with the rule it breaks:
the tests' and the benchmark's garbage (bench/unity_bridge.py, tests/python/test_unity_bridge.py).

`malformed(rng, n)` (rng: a random.Random; stdlib only, so that ROS's /usr/bin/python3 runs it) yields (bytes, expected protocol.Rejection) pairs; the kinds rotate through
wrong sizes of random bytes, truncated or padded datagrams, broken greetings, NaN/inf fields,
orientations outside both ranges, positions beyond 10 m, bad roughness, and well-formed
datagrams the controller must refuse (a yaw beyond every sample's bound, a point beyond reach).
A bridge that turns any of them into a target is wrong.
"""

from __future__ import annotations

import math
import random
import struct
from typing import Iterator

from hwall_py.bridge import protocol
from hwall_py.bridge.protocol import Rejection

_F32_MAX = 3.4028234e38


_FLOAT32 = struct.Struct("<f")


def _f32(rng: random.Random, lo: float, hi: float) -> float:
    """A uniform value rounded to float32 (what the datagram carries)."""
    return _FLOAT32.unpack(_FLOAT32.pack(min(rng.uniform(lo, hi), _F32_MAX)))[0]


def _valid_fields(rng: random.Random) -> list[float]:
    o = _f32(rng, 135.0, 225.0) + (protocol.DOOR_FLAG_DEG if rng.random() < 0.3 else 0.0)
    return [o, _f32(rng, 300.0, 1000.0), _f32(rng, -500.0, 500.0), _f32(rng, 0.0, 1000.0), 0.0]


def _bad_orientation(rng: random.Random) -> float:
    choice = rng.randrange(4)
    if choice == 0:
        return -_f32(rng, 0.0, 1e6)
    if choice == 1:
        return _f32(rng, 0.0, 134.0 - 45.0)  # below the static range
    if choice == 2:
        return _f32(rng, 271.0, 689.0)  # between the ranges
    return _f32(rng, 871.0, _F32_MAX)


def malformed(rng: random.Random, n: int) -> Iterator[tuple[bytes, Rejection]]:
    for k in range(n):
        kind = k % 10
        if kind == 0:  # random bytes of any other size
            size = int(rng.randrange(0, 200))
            if size == protocol.DATAGRAM_SIZE:
                size += 1
            data = rng.randbytes(size)
            if protocol.is_greeting(data):
                data = b"\x00" + data[1:]
            yield data, Rejection.SIZE
        elif kind == 1:  # a good datagram cut short or padded
            data = protocol.encode_datagram(*_valid_fields(rng))
            cut = int(rng.randrange(1, 8))
            yield (data[:-cut] if rng.random() < 0.5 else data + rng.randbytes(cut)), Rejection.SIZE
        elif kind == 2:  # a greeting spoiled by unprintable bytes (or their text at another length)
            spoil = bytes([int(rng.randrange(0, 32))]) if rng.random() < 0.5 else b"\xff"
            yield protocol.GREETING + spoil + rng.randbytes(int(rng.randrange(0, 4))), Rejection.SIZE
        elif kind == 3:  # NaN or inf in one field
            fields = _valid_fields(rng)
            fields[int(rng.randrange(5))] = rng.choice((math.nan, math.inf, -math.inf))
            yield protocol.encode_datagram(*fields), Rejection.NOT_FINITE
        elif kind == 4:  # NaN with a random payload, bit for bit
            fields = _valid_fields(rng)
            raw = bytearray(protocol.encode_datagram(*fields))
            i = int(rng.randrange(5))
            raw[4 * i:4 * i + 4] = struct.pack("<I", 0x7F800001 | int(rng.randrange(0, 1 << 22)) | (int(rng.randrange(2)) << 31))
            yield bytes(raw), Rejection.NOT_FINITE
        elif kind == 5:  # orientation outside both ranges
            fields = _valid_fields(rng)
            fields[0] = _bad_orientation(rng)
            yield protocol.encode_datagram(*fields), Rejection.ORIENTATION
        elif kind == 6:  # a position beyond the room
            fields = _valid_fields(rng)
            fields[1 + int(rng.randrange(3))] = rng.choice((-1.0, 1.0)) * _f32(rng, 10_001.0, _F32_MAX)
            yield protocol.encode_datagram(*fields), Rejection.POSITION
        elif kind == 7:  # roughness negative or huge
            fields = _valid_fields(rng)
            fields[4] = -_f32(rng, 1e-3, 1e6) if rng.random() < 0.5 else _f32(rng, 1.1e6, _F32_MAX)
            yield protocol.encode_datagram(*fields), Rejection.ROUGHNESS
        elif kind == 8:  # well formed, a yaw the map cannot show (beyond 45 + 7.5 deg of any sample)
            fields = _valid_fields(rng)
            off = rng.choice((-1.0, 1.0)) * _f32(rng, 53.0, 90.0)
            fields[0] = protocol.STRAIGHT_AHEAD_DEG + off + (protocol.DOOR_FLAG_DEG if rng.random() < 0.3 else 0.0)
            yield protocol.encode_datagram(*fields), Rejection.CONTROLLER_RULE
        else:  # well formed, beyond the arm's reach (1.6 m) but in the room
            fields = _valid_fields(rng)
            direction = [rng.gauss(0.0, 1.0) for _ in range(3)]
            norm = math.sqrt(sum(v * v for v in direction)) or 1.0
            distance = _f32(rng, 1700.0, 9000.0)
            fields[1:4] = [v / norm * distance for v in direction]
            yield protocol.encode_datagram(*fields), Rejection.CONTROLLER_RULE


__all__ = ["malformed"]
