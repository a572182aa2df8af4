"""The avatar: the user's body in vr_world, driven by a joystick, blocked by the building.

As in the paper (section 4.4) the user moves the avatar with the controller's stick and turns
it with the other stick (or two buttons); the physical room rides with the avatar, so the user
standing at the room's user station sees the building from the avatar's pose:

    X_VrWorldWorld = X_VrWorldAvatar * inv(X_WorldAvatar)

where X_WorldAvatar is the station (a fixed pose in the room, facing the robot). A tracked head
or palm p_World is at X_VrWorldWorld p_World in the building.

Motion: stick -> commanded forward/sideways speed and turn rate (dead zone, scaled to the
maxima), then rate-limited (acceleration limits), integrated, and blocked by walls, shut or
partly open door leaves, mirrors and pillars (the avatar is a circle of body_radius_m): a
blocked step slides along the obstacle, and a step that would go deeper into one is refused.
An open door's leaf stands aside, so the avatar walks through its doorway.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Mapping, Sequence

import numpy as np

from hwall_py.vr.geometry import Pose2, closest_point_on_segment, wrap_angle
from hwall_py.vr.scene import Scene


@dataclasses.dataclass(frozen=True)
class AvatarConfig:
    """Joystick mapping and motion limits. Axis indices are into sensor_msgs/Joy.axes; -1: unused."""

    axis_forward: int = 1  # left stick up = +1: walk forward
    axis_strafe: int = 0  # left stick left = +1: step left
    axis_turn: int = 3  # right stick left = +1: turn left (counter-clockwise)
    button_turn_left: int = -1  # the paper turns with buttons; -1: unused
    button_turn_right: int = -1
    scale_forward: float = 1.0  # -1 flips an axis
    scale_strafe: float = 1.0
    scale_turn: float = 1.0
    dead_zone: float = 0.1  # |axis| below this is 0 (stick drift)
    max_speed_mps: float = 1.2
    max_turn_rate_rad_s: float = math.radians(60.0)
    max_accel_mps2: float = 2.0
    max_turn_accel_rad_s2: float = math.radians(240.0)
    body_radius_m: float = 0.3
    station_in_world: Pose2 = Pose2(1.3, 0.0, math.pi)  # X_WorldAvatar: where the user stands, facing the robot

    def __post_init__(self):
        for name in ("max_speed_mps", "max_turn_rate_rad_s", "max_accel_mps2", "max_turn_accel_rad_s2",
                     "body_radius_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"AvatarConfig.{name} must be finite and > 0, got {v!r}")
        if not 0.0 <= self.dead_zone < 1.0:
            raise ValueError(f"AvatarConfig.dead_zone must be in [0, 1), got {self.dead_zone!r}")


@dataclasses.dataclass(frozen=True)
class StickCommand:
    forward: float  # -1..1
    strafe: float
    turn: float


def _dead(v: float, dz: float) -> float:
    if abs(v) <= dz:
        return 0.0
    return math.copysign((abs(v) - dz) / (1.0 - dz), v)


def command_from_joy(config: AvatarConfig, axes: Sequence[float], buttons: Sequence[int] = ()) -> StickCommand:
    """The stick command of one sensor_msgs/Joy (axes, buttons). Raises ValueError naming an axis or
    button index the message does not have (fix: the ~axis_* / ~button_* parameters)."""

    def axis(index: int, name: str) -> float:
        if index < 0:
            return 0.0
        if index >= len(axes):
            raise ValueError(f"joystick has {len(axes)} axes, {name} is axis {index}; set ~{name} to an axis it has")
        v = float(axes[index])
        return 0.0 if not math.isfinite(v) else max(-1.0, min(1.0, v))

    def button(index: int, name: str) -> bool:
        if index < 0:
            return False
        if index >= len(buttons):
            raise ValueError(f"joystick has {len(buttons)} buttons, {name} is button {index}; "
                             f"set ~{name} to a button it has or -1")
        return bool(buttons[index])

    turn = config.scale_turn * _dead(axis(config.axis_turn, "axis_turn"), config.dead_zone)
    turn += float(button(config.button_turn_left, "button_turn_left")) - float(
        button(config.button_turn_right, "button_turn_right"))
    return StickCommand(
        config.scale_forward * _dead(axis(config.axis_forward, "axis_forward"), config.dead_zone),
        config.scale_strafe * _dead(axis(config.axis_strafe, "axis_strafe"), config.dead_zone),
        max(-1.0, min(1.0, turn)),
    )


def _slew(current: float, goal: float, max_step: float) -> float:
    return current + max(-max_step, min(max_step, goal - current))


class Avatar:
    """The avatar's pose X_VrWorldAvatar and its (rate-limited) velocity."""

    def __init__(self, scene: Scene, config: AvatarConfig = AvatarConfig(), start: Pose2 | None = None):
        self.scene = scene
        self.config = config
        self.pose = start if start is not None else scene.avatar_start
        self.v_forward_mps = 0.0  # avatar-frame velocity actually commanded (after the rate limit)
        self.v_strafe_mps = 0.0
        self.turn_rate_rad_s = 0.0
        self.blocked = False  # the last step was cut short by an obstacle

    # ---- the room ----------------------------------------------------------------------

    @property
    def X_VrWorldWorld(self) -> Pose2:
        return self.pose.compose(self.config.station_in_world.inverse())

    # ---- obstacles ---------------------------------------------------------------------

    def _segments(self, door_angles_rad: Mapping[str, float]) -> list[tuple[np.ndarray, np.ndarray]]:
        segs = [(w.a_m, w.b_m) for w in self.scene.walls]
        segs += [(m.a_m, m.b_m) for m in self.scene.mirrors]
        for d in self.scene.doors:
            segs.append((d.hinge_m, d.leaf_end_m(float(door_angles_rad.get(d.id, 0.0)))))
        return segs

    def clearance_m(self, xy, door_angles_rad: Mapping[str, float] = {}) -> tuple[float, np.ndarray]:
        """Distance from the body's edge to the nearest obstacle (negative: overlapping) and the unit
        direction from that obstacle to xy."""
        p = np.asarray(xy, dtype=np.float64)[:2]
        best, away = math.inf, np.zeros(2)
        for a, b in self._segments(door_angles_rad):
            q, _ = closest_point_on_segment(p, a, b)
            dist = float(np.hypot(*(p - q)))
            if dist < best:
                best, away = dist, (p - q) / dist if dist > 0 else np.zeros(2)
        for pil in self.scene.pillars:
            dist = float(np.hypot(*(p - pil.center_m))) - pil.radius_m
            if dist < best:
                best, away = dist, (p - pil.center_m) / max(1e-12, dist + pil.radius_m)
        return best - self.config.body_radius_m, away

    def _free(self, xy, door_angles_rad, before_m: float) -> bool:
        c, _ = self.clearance_m(xy, door_angles_rad)
        return c >= 0.0 or c >= before_m  # never deeper into an obstacle than before

    # ---- motion ------------------------------------------------------------------------

    def step(self, command: StickCommand, dt_s: float, door_angles_rad: Mapping[str, float] = {}) -> None:
        """Advance by dt_s under the stick command; door_angles_rad: each door's leaf angle (0 shut)."""
        if not (math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"dt_s must be finite and >= 0, got {dt_s!r}")
        cfg = self.config
        self.v_forward_mps = _slew(self.v_forward_mps, command.forward * cfg.max_speed_mps, cfg.max_accel_mps2 * dt_s)
        self.v_strafe_mps = _slew(self.v_strafe_mps, command.strafe * cfg.max_speed_mps, cfg.max_accel_mps2 * dt_s)
        speed = math.hypot(self.v_forward_mps, self.v_strafe_mps)
        if speed > cfg.max_speed_mps:  # diagonal sticks: the speed limit is on the magnitude
            self.v_forward_mps *= cfg.max_speed_mps / speed
            self.v_strafe_mps *= cfg.max_speed_mps / speed
        self.turn_rate_rad_s = _slew(self.turn_rate_rad_s, command.turn * cfg.max_turn_rate_rad_s,
                                     cfg.max_turn_accel_rad_s2 * dt_s)
        yaw = wrap_angle(self.pose.yaw_rad + self.turn_rate_rad_s * dt_s)
        c, s = math.cos(self.pose.yaw_rad), math.sin(self.pose.yaw_rad)
        v = np.array([c * self.v_forward_mps - s * self.v_strafe_mps, s * self.v_forward_mps + c * self.v_strafe_mps])
        p = np.array([self.pose.x_m, self.pose.y_m])
        # Sub-steps of at most a tenth of the body radius, so that a fast step cannot jump a wall.
        n = max(1, int(math.ceil(float(np.hypot(*v)) * dt_s / (0.1 * cfg.body_radius_m))))
        self.blocked = False
        for _ in range(n):
            move = v * dt_s / n
            before, _ = self.clearance_m(p, door_angles_rad)
            if self._free(p + move, door_angles_rad, before):
                p = p + move
                continue
            self.blocked = True
            # Up to the obstacle (bisection of the step), then slide: the rest of the step less its
            # part toward the obstacle.
            lo, hi = 0.0, 1.0
            for _ in range(10):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if self._free(p + mid * move, door_angles_rad, before) else (lo, mid)
            p = p + lo * move
            rest = (1.0 - lo) * move
            _, away = self.clearance_m(p + rest, door_angles_rad)
            slide = rest - min(0.0, float(rest @ away)) * away
            if self._free(p + slide, door_angles_rad, self.clearance_m(p, door_angles_rad)[0]):
                p = p + slide
        self.pose = Pose2(float(p[0]), float(p[1]), yaw)

    @property
    def velocity_VrWorld_mps(self) -> np.ndarray:
        """The commanded velocity (after the rate limit) in vr_world, (2,) m/s."""
        c, s = math.cos(self.pose.yaw_rad), math.sin(self.pose.yaw_rad)
        return np.array([c * self.v_forward_mps - s * self.v_strafe_mps, s * self.v_forward_mps + c * self.v_strafe_mps])

    # ---- redirection (hwall_py.vr.redirection decides how much) --------------------------

    def turn_about(self, pivot_VrWorld_xy, delta_rad: float) -> None:
        """Turn the avatar (and the room with it) by delta_rad about the vertical axis through a
        vr_world point (the user's head: the view turns without a sideways jump)."""
        self.pose = self.pose.turned_about(pivot_VrWorld_xy, delta_rad)

    def shift(self, delta_VrWorld_xy) -> None:
        """Move the avatar (and the room) by a vr_world offset (translation gain)."""
        d = np.asarray(delta_VrWorld_xy, dtype=np.float64)
        self.pose = Pose2(self.pose.x_m + float(d[0]), self.pose.y_m + float(d[1]), self.pose.yaw_rad)
