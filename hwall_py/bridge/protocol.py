"""The H-Wall authors' Unity UDP protocol, and our status reply: the codec, written once.

Their client (a Unity MonoBehaviour, docs/unity_bridge.md) speaks plain UDP:

1. It sends the text greeting GREETING (ASCII, no terminator) and blocks until the first
   datagram comes back, which it logs as text: the server answers with REPLY.
2. Then, once per Unity fixed update (0.01 s) while the virtual hand is near a touchable
   object, one 20-byte datagram of five little-endian IEEE float32:
     orientation_deg   the target wall's orientation relative to the robot: static walls
                       135, 150, ..., 225 (180 = straight ahead of the robot); a door adds
                       DOOR_FLAG_DEG (600)
     x_mm, y_mm, z_mm  the predicted contact point, millimetres, in the robot base frame
                       (right-handed; z includes the base's mounting height offset)
     roughness         a surface roughness code of their texture experiments; 0 for plain walls
   Nothing is sent otherwise (silence means "no target").

Our addition, which their client does not read (it reads one datagram only, the reply):
a 32-byte STATUS datagram to the greeted client at the bridge's status rate (encode_status,
the layout in STATUS_FIELDS), so that an updated scene can show the mode, whether the wall
is reachable, the door's angle, the normal force and the avatar's turn.

Orientation -> wall yaw (the HapticTarget convention: yaw of the wall's user-facing normal in
the base frame, 0 = straight ahead): yaw_deg = yaw_sign * (orientation_deg - 180). yaw_sign
+1 follows from their export (Unity's left-handed x is negated on the way out, which turns
Unity's clockwise yaw into the right-handed counter-clockwise one); it is a parameter because
it has not been checked on their rig.

Every function here is pure (no sockets, no ROS): the bridge, the reference client, the tests
and the benchmark share it.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import struct
from typing import NamedTuple

GREETING = b"Hello! I'm Unity, client."  # their client's greeting, byte for byte
# Older variants of their client greet with other text after this prefix; the bridge takes
# any printable greeting that starts with it.
GREETING_PREFIX = b"Hello! I'm Unity"
GREETING_MAX_BYTES = 64
REPLY = b"Hello! I'm hwall, server."  # any text does for their client; it logs it

DATAGRAM_SIZE = 20
_DATAGRAM = struct.Struct("<5f")

STRAIGHT_AHEAD_DEG = 180.0  # their orientation of a wall straight ahead of the robot
DOOR_FLAG_DEG = 600.0  # added to a door's orientation
# Accepted orientations (degrees, their convention): a quarter turn either side of straight
# ahead, for a static wall and (plus the flag) for a door. Their samples use +-45; what the
# map can show is then the controller's rule (redirection bound), checked by the bridge.
ORIENTATION_SPAN_DEG = 180.0
# Position components beyond 10 m are no point in a room (the controller's distance rule,
# max_target_distance_m, is checked after this).
MAX_POSITION_MM = 10_000.0
MAX_ROUGHNESS = 1.0e6

STATUS_MAGIC = b"HWST"
STATUS_VERSION = 1
# Little-endian. mode: HapticStatus.mode (IDLE 0, APPROACH 1, HOLD 2, DOOR 3, UNREACHABLE 4,
# SAFE_STOP 5), NO_STATUS (255) before the controller's first status. flags: the FLAG_* bits.
_STATUS = struct.Struct("<4sBBBbIIfffI")
STATUS_SIZE = _STATUS.size  # 32
STATUS_FIELDS = (
    ("magic", "4 bytes", "b'HWST'"),
    ("version", "uint8", "1"),
    ("mode", "uint8", "HapticStatus.mode; 255 before the controller's first status"),
    ("flags", "uint8", "bit 0 reachable (controller), 1 in contact, 2 controller fault, 3 bridge map check of the last datagram passed, 4 target active"),
    ("sample_index", "int8", "the yaw sample the board takes; -1 none"),
    ("target_id", "uint32", "the bridge's current target id; 0 none"),
    ("seq", "uint32", "status counter"),
    ("redirection_deg", "float32", "turn the avatar by this about the vertical (sample - wall)"),
    ("door_angle_deg", "float32", "the door's opening angle"),
    ("normal_force_n", "float32", "push along the board's normal, positive into the board"),
    ("rejected", "uint32", "datagrams rejected since the bridge started"),
)
NO_STATUS = 255
FLAG_REACHABLE = 1
FLAG_IN_CONTACT = 2
FLAG_FAULT = 4
FLAG_MAP_OK = 8
FLAG_TARGET_ACTIVE = 16


class Rejection(enum.Enum):
    """Why a datagram did not become a target (the bridge counts each)."""

    SIZE = "size"  # neither 20 bytes nor a greeting
    NOT_FINITE = "not_finite"  # NaN or inf in a field
    ORIENTATION = "orientation"  # outside the static or the door range of the convention
    POSITION = "position"  # a component beyond MAX_POSITION_MM
    ROUGHNESS = "roughness"  # negative or beyond MAX_ROUGHNESS
    NOT_GREETED = "not_greeted"  # from an address that did not greet (first)
    RATE = "rate"  # above the bridge's datagram rate
    CONTROLLER_RULE = "controller_rule"  # the controller would reject the target (validateTarget)


class UnityDatagram(NamedTuple):
    """One decoded datagram, in their units."""

    orientation_deg: float
    x_mm: float
    y_mm: float
    z_mm: float
    roughness: float


@dataclasses.dataclass(frozen=True)
class DecodeError:
    """Why bytes are not a valid datagram: the reason and, in words, the field and value."""

    reason: Rejection
    message: str


class WallCommand(NamedTuple):
    """A datagram in the project's terms: kind, the wall's yaw and the contact point (base frame)."""

    is_door: bool
    wall_yaw_rad: float
    p_BaseContact_m: tuple[float, float, float]
    roughness: float


def is_greeting(data: bytes) -> bool:
    """True for their client's greeting text (any printable text starting with GREETING_PREFIX)."""
    if len(data) > GREETING_MAX_BYTES or not data.startswith(GREETING_PREFIX):
        return False
    return all(32 <= b < 127 for b in data)


def encode_datagram(orientation_deg: float, x_mm: float, y_mm: float, z_mm: float, roughness: float = 0.0) -> bytes:
    """The 20 bytes their client sends (BitConverter.GetBytes of five floats, little-endian)."""
    return _DATAGRAM.pack(orientation_deg, x_mm, y_mm, z_mm, roughness)


_HALF_SPAN_DEG = 0.5 * ORIENTATION_SPAN_DEG
_DOOR_CENTRE_DEG = DOOR_FLAG_DEG + STRAIGHT_AHEAD_DEG
_NAMES = ("orientation", "x", "y", "z", "roughness")


def decode_datagram(data: bytes) -> UnityDatagram | DecodeError:
    """Checks size, finiteness and ranges; never raises on any bytes. (The valid path is a few
    comparisons: it runs for every datagram.)"""
    if len(data) != DATAGRAM_SIZE:
        return DecodeError(Rejection.SIZE, f"{len(data)} bytes: a datagram has {DATAGRAM_SIZE} (five float32)")
    fields = _DATAGRAM.unpack(data)
    o, x, y, z, r = fields
    # Five float32 values sum to a finite double exactly when each is finite.
    if not math.isfinite(o + x + y + z + r):
        i = next(i for i, v in enumerate(fields) if not math.isfinite(v))
        return DecodeError(Rejection.NOT_FINITE, f"{_NAMES[i]} is {fields[i]}")
    if not (abs(o - STRAIGHT_AHEAD_DEG) <= _HALF_SPAN_DEG or abs(o - _DOOR_CENTRE_DEG) <= _HALF_SPAN_DEG):
        hint = " (a negative orientation was an older variant's compliance flag: not supported)" if o < 0 else ""
        return DecodeError(
            Rejection.ORIENTATION,
            f"orientation {o:g} deg is outside {_range_text(0.0)} (static wall) and {_range_text(DOOR_FLAG_DEG)} "
            f"(door: +{DOOR_FLAG_DEG:g}){hint}",
        )
    if max(abs(x), abs(y), abs(z)) > MAX_POSITION_MM:
        i = next(i for i in (1, 2, 3) if abs(fields[i]) > MAX_POSITION_MM)
        return DecodeError(Rejection.POSITION, f"{_NAMES[i]} {fields[i]:g} mm is beyond +-{MAX_POSITION_MM:g} mm")
    if not 0.0 <= r <= MAX_ROUGHNESS:
        return DecodeError(Rejection.ROUGHNESS, f"roughness {r:g} is outside [0, {MAX_ROUGHNESS:g}]")
    return UnityDatagram(o, x, y, z, r)


def _range_text(offset: float) -> str:
    return f"[{STRAIGHT_AHEAD_DEG - _HALF_SPAN_DEG + offset:g}, {STRAIGHT_AHEAD_DEG + _HALF_SPAN_DEG + offset:g}]"


def to_wall(d: UnityDatagram, yaw_sign: float = 1.0) -> WallCommand:
    """Their orientation and millimetres -> the HapticTarget's kind, wall yaw (rad) and point (m)."""
    o = d[0]
    is_door = o > DOOR_FLAG_DEG * 0.5
    if is_door:
        o -= DOOR_FLAG_DEG
    return WallCommand(is_door, math.radians(yaw_sign * (o - STRAIGHT_AHEAD_DEG)),
                       (d[1] * 1e-3, d[2] * 1e-3, d[3] * 1e-3), d[4])


def orientation_deg(wall_yaw_rad: float, is_door: bool, yaw_sign: float = 1.0) -> float:
    """The inverse of to_wall's yaw: what their client sends for a wall of this yaw."""
    return STRAIGHT_AHEAD_DEG + yaw_sign * math.degrees(wall_yaw_rad) + (DOOR_FLAG_DEG if is_door else 0.0)


@dataclasses.dataclass(frozen=True)
class BridgeStatus:
    """The status datagram's fields (STATUS_FIELDS)."""

    mode: int = NO_STATUS
    flags: int = 0
    sample_index: int = -1
    target_id: int = 0
    seq: int = 0
    redirection_deg: float = 0.0
    door_angle_deg: float = 0.0
    normal_force_n: float = 0.0
    rejected: int = 0

    @property
    def reachable(self) -> bool:
        return bool(self.flags & FLAG_REACHABLE)


def encode_status(s: BridgeStatus) -> bytes:
    """32 bytes; values outside a field's type are clamped (the status never fails to encode)."""

    def u(value: int, bits: int) -> int:
        return min(max(int(value), 0), (1 << bits) - 1)

    def f(value: float) -> float:
        return float(value) if math.isfinite(value) and abs(value) < 3.0e38 else float("nan")

    return _STATUS.pack(
        STATUS_MAGIC, STATUS_VERSION, u(s.mode, 8), u(s.flags, 8), min(max(int(s.sample_index), -1), 127),
        u(s.target_id, 32), u(s.seq, 32), f(s.redirection_deg), f(s.door_angle_deg), f(s.normal_force_n),
        u(s.rejected, 32),
    )


def decode_status(data: bytes) -> BridgeStatus:
    """Raises ValueError for anything that is not a status datagram of this version."""
    if len(data) != STATUS_SIZE:
        raise ValueError(f"a status datagram has {STATUS_SIZE} bytes, got {len(data)}")
    magic, version, mode, flags, sample, target_id, seq, redir, door, force, rejected = _STATUS.unpack(data)
    if magic != STATUS_MAGIC or version != STATUS_VERSION:
        raise ValueError(f"not a status datagram of version {STATUS_VERSION}: magic {magic!r}, version {version}")
    return BridgeStatus(mode, flags, sample, target_id, seq, redir, door, force, rejected)


__all__ = [
    "BridgeStatus", "DATAGRAM_SIZE", "DOOR_FLAG_DEG", "DecodeError", "GREETING", "REPLY", "Rejection",
    "STATUS_FIELDS", "STATUS_SIZE", "UnityDatagram", "WallCommand", "decode_datagram", "decode_status",
    "encode_datagram", "encode_status", "is_greeting", "orientation_deg", "to_wall",
]
