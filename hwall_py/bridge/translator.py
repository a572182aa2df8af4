"""Unity datagrams -> haptic targets, without sockets or ROS (the bridge's logic, one place).

`Translator.handle(data, sender, now_s)` takes one received datagram and says what to do: the
text reply to a greeting, a new target, or a rejection (counted by reason, logged at most once
per `log_interval_s` per reason, never a target). Rules, in order:

1. A greeting (protocol.is_greeting) makes its sender the client (the last greeter wins) and
   is answered with protocol.REPLY. Anything else from an address that has not greeted is
   rejected (NOT_GREETED): their client always greets first, and a stray sender cannot steer
   the arm.
2. Rate: a token bucket of `max_rate_hz` with `rate_burst` tokens; a datagram without a token
   is rejected (RATE). Unity sends 100 Hz.
3. protocol.decode_datagram: size, NaN/inf, the orientation's static/door ranges, positions,
   roughness.
4. The controller's own target rules (hwall_py._core.TargetValidator = validateTarget of the
   controller with the controller's configuration and map): the yaw snapped to the map's
   nearest sample, within the redirection bound, the contact point within reach and inside the
   map's grid, the door's width, stiffness and damping. A target the controller would reject
   is rejected here (CONTROLLER_RULE) with its message. Inside the grid but unreachable is a
   target (the controller reports UNREACHABLE, the status datagram says so).

The target: kind STATIC_WALL or DOOR, wall_yaw_rad from the datagram, sample_index the
snapped sample (the controller re-checks it), the contact point. Its id changes when the
wall changes: after silence, another kind, another orientation (by more than 0.5 deg), or a
plane moved by more than `new_wall_distance_m` along the sample's normal. A door's hinge lies
on the board's plane at `door_hinge_offset_m` along the plane's horizontal t = (-sin g, cos g, 0)
from the first contact point of that target, at its height, and stays there for the target.
No accepted datagram for `silence_timeout_s` (Unity sends only while the hand is near) makes
the current target NONE.

Thread-safe: one lock around the state.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import threading
from typing import Any, Callable, NamedTuple

from hwall_py.bridge import protocol
from hwall_py.bridge.protocol import Rejection

KIND_NONE = 0  # HapticTarget.NONE, STATIC_WALL, DOOR
KIND_STATIC_WALL = 1
KIND_DOOR = 2
# The controller's door rule (door.hpp, validateDoorParams): the contact at least this far
# from the hinge and at most the door's width.
DOOR_MIN_HINGE_DISTANCE_M = 0.05
NEW_WALL_ORIENTATION_DEG = 0.5


@dataclasses.dataclass(frozen=True)
class BridgeConfig:
    yaw_sign: float = 1.0  # protocol.to_wall: +1 (their export's mirror) or -1
    max_rate_hz: float = 200.0  # datagrams per second accepted (Unity: 100)
    rate_burst: int = 20  # datagrams accepted back to back
    silence_timeout_s: float = 0.2  # no datagram for this long: target NONE
    new_wall_distance_m: float = 0.05  # a plane moved farther: another wall (new target id)
    door_hinge_offset_m: float = -0.35  # hinge along t from the contact (negative: the user's left)
    door_width_m: float = 0.8
    door_stiffness_n_per_m: float = 150.0
    door_damping_n_s_per_m: float = 10.0
    log_interval_s: float = 5.0  # at most one log line per rejection reason this often

    def check(self) -> None:
        """ValueError naming the field, its value and the fix."""
        problems = []
        if self.yaw_sign not in (1.0, -1.0):
            problems.append(f"yaw_sign {self.yaw_sign!r} must be 1 or -1")
        for name in ("max_rate_hz", "silence_timeout_s", "new_wall_distance_m", "door_width_m", "log_interval_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                problems.append(f"{name} {value!r} must be a finite number > 0")
        if not (isinstance(self.rate_burst, int) and self.rate_burst >= 1):
            problems.append(f"rate_burst {self.rate_burst!r} must be an integer >= 1")
        offset = abs(self.door_hinge_offset_m) if math.isfinite(self.door_hinge_offset_m) else math.inf
        if not (DOOR_MIN_HINGE_DISTANCE_M <= offset <= self.door_width_m):
            problems.append(
                f"door_hinge_offset_m {self.door_hinge_offset_m!r}: the contact must lie {DOOR_MIN_HINGE_DISTANCE_M} m "
                f"to door_width_m ({self.door_width_m!r}) from the hinge (the controller's door rule, door.hpp)"
            )
        if problems:
            raise ValueError("Unity bridge configuration: " + "; ".join(problems))


class Target(NamedTuple):
    """HapticTarget's fields (base frame, m), and the bridge's view of it."""

    kind: int = KIND_NONE
    target_id: int = 0
    wall_yaw_rad: float = 0.0
    sample_index: int = -1
    p_BaseContact_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    p_BaseHinge_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    door_width_m: float = 0.0
    door_stiffness_n_per_m: float = 0.0
    door_damping_n_s_per_m: float = 0.0
    # Not in the message: the map's answer and the avatar's turn, for the status datagram.
    sample_yaw_rad: float = 0.0
    redirection_rad: float = 0.0
    map_reachable: bool = False


NONE_TARGET = Target()


class Outcome(NamedTuple):
    reply: bytes | None = None  # send this back to the sender
    target: Target | None = None  # publish this
    rejection: Rejection | None = None
    message: str = ""


@dataclasses.dataclass(frozen=True)
class ControllerView:
    """What the status datagram takes from the controller's /hwall/status."""

    mode: int
    reachable: bool
    in_contact: bool
    fault: bool
    door_angle_rad: float
    normal_force_n: float


class Translator:
    def __init__(self, validator: Any, config: BridgeConfig = BridgeConfig(),
                 log: Callable[[str], None] | None = None):
        """validator: a hwall_py._core.TargetValidator (the controller's configuration and map)."""
        config.check()
        self._validator = validator
        self._config = config
        self._log = log or (lambda text: None)
        self._lock = threading.Lock()
        self._client: Any = None
        self._tokens = float(config.rate_burst)
        self._tokens_t_s: float | None = None
        self._target = NONE_TARGET
        self._door = (config.door_width_m, config.door_stiffness_n_per_m, config.door_damping_n_s_per_m)
        self._last_accept_s = -math.inf
        self._last_orientation_deg = math.nan
        self._next_id = 1
        self.greetings = 0
        self.accepted = 0
        self.rejected: collections.Counter[Rejection] = collections.Counter()
        self._unlogged: collections.Counter[Rejection] = collections.Counter()
        self._last_log_s: dict[Rejection, float] = {}

    @property
    def config(self) -> BridgeConfig:
        return self._config

    @property
    def client(self) -> Any:
        """The address of the greeted client (None before the first greeting)."""
        with self._lock:
            return self._client

    @property
    def rejected_total(self) -> int:
        with self._lock:
            return sum(self.rejected.values())

    def handle(self, data: bytes, sender: Any, now_s: float) -> Outcome:
        """One datagram received at now_s (monotonic seconds). Never raises for any bytes."""
        with self._lock:
            if protocol.is_greeting(data):
                self._client = sender
                self.greetings += 1
                self._log(f"Unity client {sender} greeted ({data.decode('ascii')!r}); replying")
                return Outcome(reply=protocol.REPLY)
            if sender != self._client:
                return self._reject(Rejection.NOT_GREETED,
                                    f"from {sender}, which has not sent the greeting {protocol.GREETING!r}", now_s)
            if not self._take_token(now_s):
                return self._reject(Rejection.RATE, f"above {self._config.max_rate_hz:g} datagrams/s", now_s)
            decoded = protocol.decode_datagram(data)
            if isinstance(decoded, protocol.DecodeError):
                return self._reject(decoded.reason, decoded.message, now_s)
            return self._to_target(decoded, now_s)

    def current_target(self, now_s: float) -> Target:
        """The target to (re)publish now: the last one, or NONE after silence_timeout_s."""
        with self._lock:
            if now_s - self._last_accept_s > self._config.silence_timeout_s and self._target.kind != KIND_NONE:
                self._target = NONE_TARGET
            return self._target

    def status(self, controller: ControllerView | None, seq: int, now_s: float) -> protocol.BridgeStatus:
        """The status datagram's fields from the controller's last status (None: none yet)."""
        target = self.current_target(now_s)
        flags = 0
        if target.kind != KIND_NONE:
            flags |= protocol.FLAG_TARGET_ACTIVE
            if target.map_reachable:
                flags |= protocol.FLAG_MAP_OK
        if controller is not None:
            flags |= protocol.FLAG_REACHABLE if controller.reachable else 0
            flags |= protocol.FLAG_IN_CONTACT if controller.in_contact else 0
            flags |= protocol.FLAG_FAULT if controller.fault else 0
        return protocol.BridgeStatus(
            mode=protocol.NO_STATUS if controller is None else controller.mode,
            flags=flags,
            sample_index=target.sample_index if target.kind != KIND_NONE else -1,
            target_id=target.target_id,
            seq=seq,
            redirection_deg=math.degrees(target.redirection_rad) if target.kind != KIND_NONE else 0.0,
            door_angle_deg=0.0 if controller is None else math.degrees(controller.door_angle_rad),
            normal_force_n=0.0 if controller is None else controller.normal_force_n,
            rejected=self.rejected_total,
        )

    # ---- inside the lock ---------------------------------------------------------------

    def _take_token(self, now_s: float) -> bool:
        c = self._config
        if self._tokens_t_s is not None:
            elapsed = max(0.0, now_s - self._tokens_t_s)
            self._tokens = min(float(c.rate_burst), self._tokens + elapsed * c.max_rate_hz)
        self._tokens_t_s = now_s
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    def _reject(self, reason: Rejection, message: str, now_s: float) -> Outcome:
        self.rejected[reason] += 1
        self._unlogged[reason] += 1
        last = self._last_log_s.get(reason)
        if last is None or now_s - last >= self._config.log_interval_s:
            count = self._unlogged.pop(reason)
            self._last_log_s[reason] = now_s
            self._log(f"rejected {count} datagram(s) ({reason.value}) since the last report; latest: {message}")
        return Outcome(rejection=reason, message=message)

    def _to_target(self, d: protocol.UnityDatagram, now_s: float) -> Outcome:
        c = self._config
        is_door, yaw_rad, contact, _roughness = protocol.to_wall(d, c.yaw_sign)
        kind = KIND_DOOR if is_door else KIND_STATIC_WALL
        cx, cy, cz = contact
        door = self._door if is_door else _NO_DOOR
        # First the wall's rules (they give the sample the hinge is placed by, below); a door is then
        # checked whole, its hinge included (validateTarget judges the door's geometry at the sample).
        fault, fault_text, message, sample, sample_yaw, redirection, reachable, _status = self._validator.validate(
            KIND_STATIC_WALL if is_door else kind, yaw_rad, -1, cx, cy, cz, 0.0, 0.0, 0.0, *_NO_DOOR)
        if fault != 0:
            return self._reject(Rejection.CONTROLLER_RULE, f"{fault_text}: {message}", now_s)
        prev = self._target
        o = d[0]
        same_wall = (
            prev.kind == kind
            and prev.sample_index == sample
            and now_s - self._last_accept_s <= c.silence_timeout_s
            and abs(o - self._last_orientation_deg) <= NEW_WALL_ORIENTATION_DEG
            and abs(math.cos(sample_yaw) * (cx - prev.p_BaseContact_m[0])
                    + math.sin(sample_yaw) * (cy - prev.p_BaseContact_m[1])) <= c.new_wall_distance_m
        )
        hinge = (0.0, 0.0, 0.0)
        if same_wall:
            hinge = prev.p_BaseHinge_m
        elif is_door:  # on the board's plane, along t = (-sin g, cos g, 0)
            offset = c.door_hinge_offset_m
            hinge = (cx - offset * math.sin(sample_yaw), cy + offset * math.cos(sample_yaw), cz)
        if is_door:
            fault, fault_text, message, *_ = self._validator.validate(kind, yaw_rad, sample, cx, cy, cz, *hinge, *door)
            if fault != 0:
                return self._reject(Rejection.CONTROLLER_RULE, f"{fault_text}: {message}", now_s)
        if same_wall:
            target_id = prev.target_id
        else:
            target_id = self._next_id
            self._next_id = self._next_id + 1 if self._next_id < 0xFFFFFFFF else 1
        self._target = target = Target(kind, target_id, yaw_rad, sample, contact, hinge, door[0], door[1], door[2],
                                       sample_yaw, redirection, reachable)
        self._last_accept_s = now_s
        self._last_orientation_deg = o
        self.accepted += 1
        return Outcome(None, target)


_NO_DOOR = (0.0, 0.0, 0.0)

__all__ = ["BridgeConfig", "ControllerView", "KIND_DOOR", "KIND_NONE", "KIND_STATIC_WALL", "NONE_TARGET", "Outcome",
           "Target", "Translator"]
