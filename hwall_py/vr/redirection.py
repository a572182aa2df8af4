"""Redirection: every touched wall stands at one of the map's sampled yaws when the hand arrives.

The paper (section 5.4) snaps the yaw of the wall relative to the avatar to the nearest sampled
orientation and turns the avatar by the difference. We turn it gradually instead, hidden in the
user's own motion, within the detection thresholds of Steinicke, Bruder, Jerald, Frenz and
Lappe, "Estimation of Detection Thresholds for Redirected Walking Techniques", IEEE TVCG 16(1),
2010 (the values adopted, `GainThresholds`):

- rotation gains g_R = displayed / real rotation in [0.67, 1.24] go unnoticed: while the user
  turns at w (the joystick's turn plus the head's own yaw rate), the avatar may be turned by up
  to +24 % of w in the same sense or 33 % against it;
- curvature gains: walking straight, a path bent on a circle of radius >= 22 m goes unnoticed:
  while the avatar moves at v, it may be turned by up to v / 22 m rad/s;
- translation gains g_T in [0.86, 1.26]: while the avatar moves at v, it may be moved a further
  26 % of v along its motion, or 14 % less.
Turn and curvature are not added: the larger of the two allowances applies, and never more than
`max_injected_rad_s` (10 deg/s, our choice). The thresholds were
measured for real walking; here the motion is the joystick's plus the head's, which we take as
the "real" motion (an assumption, see docs/vr.md).

Frames: the room `world`, the robot base (not rotated in the room, `base_in_world_m` above its
origin), vr_world. A wall of vr_world yaw psi has yaw psi - theta in the room when the room's yaw
in vr_world is theta (X_VrWorldWorld); turning the avatar by delta turns theta by delta. The
map's redirection r = wrap(sample - yaw_base) (decision 5: the scene's turn about world z) is
therefore an avatar turn of -r.

When the predicted contact point, at the sampled yaw, is outside the map, the room is shifted
(translation gain) by the smallest horizontal offset that brings it into the map (searched over
the wall's plane: along the wall and along its normal, through the map's public lookup). When
no such shift exists within `max_shift_m`, the touch cannot be served, and `Plan.servable`
says so before the hand gets there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hwall_py.vr.geometry import Pose2, wrap_angle


@dataclasses.dataclass(frozen=True)
class GainThresholds:
    """Detection thresholds (Steinicke et al. 2010, see the module docstring)."""

    rotation_gain_min: float = 0.67
    rotation_gain_max: float = 1.24
    translation_gain_min: float = 0.86
    translation_gain_max: float = 1.26
    curvature_radius_min_m: float = 22.0
    # Chosen, not from the paper: no injected turn faster than this, however fast the user turns
    # (the thresholds were measured at walking and turning speeds, not for a head snapping round).
    max_injected_rad_s: float = math.radians(10.0)

    def turn_allowance_rad_s(self, turn_sign: float, real_turn_rate_rad_s: float, speed_mps: float) -> float:
        """The largest injected turn rate in the sense turn_sign (+1/-1) that stays unnoticed."""
        w = real_turn_rate_rad_s
        rotation = 0.0
        if w != 0.0:
            same = math.copysign(1.0, w) == math.copysign(1.0, turn_sign)
            rotation = abs(w) * ((self.rotation_gain_max - 1.0) if same else (1.0 - self.rotation_gain_min))
        return min(self.max_injected_rad_s, max(rotation, abs(speed_mps) / self.curvature_radius_min_m))

    def turn_is_unnoticed(self, injected_rad_s: float, real_turn_rate_rad_s: float, speed_mps: float,
                          tolerance: float = 1e-9) -> bool:
        """Is an injected turn rate within the thresholds (the benchmark's independent check)?"""
        if injected_rad_s == 0.0:
            return True
        return abs(injected_rad_s) <= self.turn_allowance_rad_s(
            math.copysign(1.0, injected_rad_s), real_turn_rate_rad_s, speed_mps) * (1.0 + tolerance) + tolerance


@dataclasses.dataclass(frozen=True)
class RedirectionConfig:
    base_in_world_m: tuple = (0.0, 0.0, 0.84)  # the robot base in the room (not rotated)
    max_shift_m: float = 0.30  # the largest room shift (translation gain) a touch may need
    shift_step_m: float = 0.02  # the shift search's grid
    inside_m: float = 0.02  # a shifted point must lie this far inside the map (its boundary distance)
    done_rad: float = math.radians(0.05)  # a remaining turn below this is finished
    # A face keeps its sample until its yaw is this far past the middle between two samples (our
    # choice: more than the gaze's and the stick's jitter, well under a sample gap), so that the
    # snapped sample, the turn's sense and the board do not flip between two samples.
    sample_hysteresis_rad: float = math.radians(1.0)


@dataclasses.dataclass(frozen=True)
class Plan:
    """What a touch of one face needs, from the current state."""

    sample_index: int
    sample_yaw_rad: float  # the wall's yaw in the base frame once redirected
    wall_yaw_base_rad: float  # its yaw now
    redirection_rad: float  # the map's r = wrap(sample - yaw now); the avatar turns by -r
    shift_World_m: np.ndarray  # (2,) the room shift still needed (0 when the point is in the map)
    p_BaseContact_now_m: np.ndarray  # the contact point under the current transform
    p_BaseContact_final_m: np.ndarray  # under the planned turn and shift
    reachable_now: bool  # at the sample yaw, with the current transform
    servable: bool  # reachable once turned and shifted
    reason: str  # why not, when not servable


class Redirector:
    """Plans a face's redirection and injects it step by step within the thresholds."""

    def __init__(self, reachability, config: RedirectionConfig = RedirectionConfig(),
                 thresholds: GainThresholds = GainThresholds()):
        self.map = reachability  # hwall_py.maps.reachability.ReachabilityMap (public API only)
        self.config = config
        self.thresholds = thresholds
        self._base = np.asarray(config.base_in_world_m, dtype=np.float64)
        n = int(round(config.max_shift_m / config.shift_step_m))
        a, b = np.meshgrid(np.arange(-n, n + 1) * config.shift_step_m, np.arange(-n, n + 1) * config.shift_step_m)
        keep = np.hypot(a, b) <= config.max_shift_m + 1e-12
        order = np.argsort(np.hypot(a[keep], b[keep]), kind="stable")
        self._shift_grid = np.stack([a[keep][order], b[keep][order]], axis=1)  # (K, 2) along t, n; nearest first
        self._held: dict[str, int] = {}  # the face being redirected -> its sample (the hysteresis)
        samples = np.sort(np.asarray(reachability.yaw_samples_rad, dtype=np.float64))
        # Half the widest sample gap: the farthest a yaw lies from its nearest sample, and the
        # controller's bound between a target's yaw and its sample (redirectionBound_rad).
        self.half_gap_rad = 0.5 * float(np.max(np.diff(samples))) if len(samples) > 1 else 0.0
        self._injected_for_face_rad = 0.0  # the avatar turns injected since that face came up

    def snap(self, yaw_base_rad: float, object_id: str | None = None) -> tuple[int, float, float]:
        """(sample index, sample yaw, r = wrap(sample - yaw)) for a face's yaw in the base frame: the
        nearest sample, except that the face named object_id keeps the sample it had while its yaw
        stays within the middle between the two samples plus `sample_hysteresis_rad`. The face's
        yaw judged so is the one it would have without the turns injected for it (the injected
        turns move it toward the held sample: judged on the yaw with them, a hold would lock in
        and fight the user's own drift toward the other sample).
        The sample is always one the face can be shown with as it stands (yaw_base_rad): at most
        half the widest sample gap from it (the held sample: plus the hysteresis), else the
        nearest to it. The yaw without the injected turns can be far from the one the user sees
        (a turn injected toward one sample, then the natural yaw drifted past the middle): its
        sample, up to 15 deg from the face as shown, rendered the wall that far off and put a
        door's hinge off the board's plane (the controller refused the walk's door, session 10)."""
        if object_id is not None and object_id not in self._held:
            self._injected_for_face_rad = 0.0
        natural = wrap_angle(yaw_base_rad + self._injected_for_face_rad) if object_id is not None else yaw_base_rad
        samples = np.asarray(self.map.yaw_samples_rad, dtype=np.float64)
        snap = self.map.snap(natural)
        index, sample = int(snap.sample_index), float(snap.sample_yaw_rad)
        held = self._held.get(object_id) if object_id is not None else None
        if held is not None and held != index:
            held_yaw = float(samples[held])
            # Past the middle by x, the held sample is 2 x farther than the nearest (a neighbour;
            # one farther off is a whole gap farther and is dropped).
            excess = abs(wrap_angle(held_yaw - natural)) - abs(wrap_angle(sample - natural))
            if excess <= 2.0 * self.config.sample_hysteresis_rad:
                index, sample = held, held_yaw
        bound = self.half_gap_rad + (self.config.sample_hysteresis_rad if index == held else 0.0)
        if abs(wrap_angle(sample - yaw_base_rad)) > bound + 1e-12:
            shown = self.map.snap(yaw_base_rad)
            index, sample = int(shown.sample_index), float(shown.sample_yaw_rad)
        if object_id is not None:
            self._held = {object_id: index}  # one face at a time: another face starts afresh
        return index, sample, wrap_angle(sample - yaw_base_rad)

    def to_base(self, X_VrWorldWorld: Pose2, p_VrWorld) -> np.ndarray:
        return X_VrWorldWorld.inverse().apply(p_VrWorld) - self._base

    def plan(self, face_yaw_VrWorld_rad: float, p_VrWorldContact_m, X_VrWorldWorld: Pose2, pivot_VrWorld_xy,
             object_id: str | None = None) -> Plan:
        """The plan for a face of vr_world yaw face_yaw_VrWorld_rad, contact point p (vr_world, (3,)),
        the current room transform, turning about pivot; object_id: the face's (the sample's hysteresis)."""
        yaw_base = wrap_angle(face_yaw_VrWorld_rad - X_VrWorldWorld.yaw_rad)
        sample_index, sample_yaw, r = self.snap(yaw_base, object_id)
        p_now = self.to_base(X_VrWorldWorld, p_VrWorldContact_m)
        reachable_now = bool(self.map.reachable(sample_yaw, p_now.reshape(1, 3))[0])
        X_turned = _turned_room(X_VrWorldWorld, pivot_VrWorld_xy, -r)
        p_turned = self.to_base(X_turned, p_VrWorldContact_m)
        n = np.array([math.cos(sample_yaw), math.sin(sample_yaw)])
        t = np.array([-n[1], n[0]])
        candidates = self._shift_grid[:, :1] * t + self._shift_grid[:, 1:] * n  # (K, 2) room shifts of the point
        points = np.repeat(p_turned.reshape(1, 3), len(candidates), axis=0)
        points[:, :2] += candidates
        if reachable_now and np.allclose(r, 0.0):
            ok = np.zeros(len(points), dtype=bool)
            ok[0] = True  # already in place: no shift
        else:
            result = self.map.query(sample_yaw, points)
            ok = result.reachable & (result.boundary_distance_m >= self.config.inside_m)
            if not ok.any():
                ok = result.reachable  # a narrow section: anywhere inside it
        if not ok.any():
            return Plan(sample_index, sample_yaw, yaw_base, r, np.zeros(2), p_now, p_turned, reachable_now,
                        False, f"no room shift within {self.config.max_shift_m} m puts the point "
                               f"({p_turned[0]:.3f}, {p_turned[1]:.3f}, {p_turned[2]:.3f}) m (base) in the map "
                               f"at yaw {math.degrees(sample_yaw):.1f} deg")
        shift = candidates[int(np.argmax(ok))]
        p_final = p_turned.copy()
        p_final[:2] += shift
        return Plan(sample_index, sample_yaw, yaw_base, r, shift, p_now, p_final, reachable_now, True, "")

    def step(self, avatar, plan: Plan, pivot_VrWorld_xy, dt_s: float, head_yaw_rate_rad_s: float = 0.0,
             head_VrWorld_xy=None) -> tuple:
        """Inject this step's share of the plan into the avatar (avatar.turn_about / avatar.shift);
        the motion that hides it is the avatar's own (its turn rate plus the head's, and its speed).
        A pivot away from the head (the contact point, while walking: `pivot_for`) also moves the
        head sideways by |turn| times its distance to the pivot; that sideways move is kept within
        the translation gain's share of the walk ((g_T,max - 1) v dt).
        Returns (turn applied rad, shift applied in vr_world (2,))."""
        turn_needed = -plan.redirection_rad
        turn = 0.0
        real_w = avatar.turn_rate_rad_s + head_yaw_rate_rad_s
        speed = math.hypot(avatar.v_forward_mps, avatar.v_strafe_mps)
        if abs(turn_needed) > self.config.done_rad:
            allowance = self.thresholds.turn_allowance_rad_s(math.copysign(1.0, turn_needed), real_w, speed)
            if head_VrWorld_xy is not None:
                lever_m = float(np.hypot(*(np.asarray(pivot_VrWorld_xy, float)[:2] - np.asarray(head_VrWorld_xy, float)[:2])))
                if lever_m > 1e-6:
                    allowance = min(allowance, (self.thresholds.translation_gain_max - 1.0) * speed / lever_m)
            turn = math.copysign(min(abs(turn_needed), allowance * dt_s), turn_needed)
            if turn != 0.0:
                avatar.turn_about(pivot_VrWorld_xy, turn)
                self._injected_for_face_rad += turn
        shift_vr = np.zeros(2)
        if plan.servable and float(np.hypot(*plan.shift_World_m)) > 1e-4 and speed > 0.0:
            # Moving the point by s in the room is moving the avatar by -R(theta) s in vr_world.
            wanted_vr = -avatar.X_VrWorldWorld.rotate_vector(plan.shift_World_m)
            c, s = math.cos(avatar.pose.yaw_rad), math.sin(avatar.pose.yaw_rad)
            v = np.array([c * avatar.v_forward_mps - s * avatar.v_strafe_mps,
                          s * avatar.v_forward_mps + c * avatar.v_strafe_mps])
            u = v / speed
            along = float(wanted_vr @ u)
            step = speed * dt_s
            along = min(along, (self.thresholds.translation_gain_max - 1.0) * step)
            along = max(along, -(1.0 - self.thresholds.translation_gain_min) * step)
            shift_vr = along * u
            avatar.shift(shift_vr)
        return turn, shift_vr


def pivot_for(avatar, head_VrWorld_xy, p_VrWorldContact_m, moving_mps: float = 0.05) -> np.ndarray:
    """Where to turn the avatar about. While it walks: the contact point. Turning the avatar and the
    room about it keeps the point where it was in the room and keeps its bearing from the avatar,
    so a user who steers the stick toward it has nothing to correct (turned about the head, the
    point swings aside by the turn and the steering turns the avatar back, undoing the
    redirection). Standing (a head or stick turn hides the injection): the head, whose view
    turns without a sideways jump."""
    if math.hypot(avatar.v_forward_mps, avatar.v_strafe_mps) > moving_mps and p_VrWorldContact_m is not None:
        return np.asarray(p_VrWorldContact_m, dtype=np.float64)[:2].copy()
    return np.asarray(head_VrWorld_xy, dtype=np.float64)[:2].copy()


def _turned_room(X_VrWorldWorld: Pose2, pivot_VrWorld_xy, delta_rad: float) -> Pose2:
    """The room transform after the avatar turns by delta_rad about a vr_world pivot."""
    return X_VrWorldWorld.turned_about(pivot_VrWorld_xy, delta_rad)
