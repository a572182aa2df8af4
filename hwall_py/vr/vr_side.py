"""The VR side in one step, ROS-free: joystick -> avatar, user -> intent, redirection, target.

`VrSide.step` is what hwall_vr_node does at each tracked-user message and what the benchmark
(bench/vr_intent.py) does in its simulated walks, so both run the same code:

1. the avatar moves under the last stick command (blocked by the scene, doors at their angle);
2. the tracked user (robot base frame, as /hwall/user carries it) goes to vr_world through the
   room's transform;
3. intent names the touch (or NONE) and the approach face;
4. the redirection plans the touch's face (else the approach face) and injects this step's share
   of the turn and shift into the avatar;
5. the target for the controller (base frame) from the touch under the updated transform: the
   wall's current yaw and the sample it snaps to, the contact point; a door's hinge, width, k, b
   for its shut leaf. NONE when there is no touch, when the touch cannot be served (the reason
   in `Step.verdict`), while the point is still outside the map (the shift under way) or while
   the wall's yaw is farther from its sample than half the widest sample gap (beyond the map's
   yaw range: the controller would refuse it); but once a target went out for the object, it
   stays (the last one) until the intent leaves the object: the board does not leave from under
   an arriving hand. Once a door's target went out, the redirection injects nothing until the
   intent leaves the door (`_door_held`): the door does not move in the base frame under the hand.
Walking toward a face the eyes rest on is a touch intent too (intent.py, cue "approach"): its
plan and target are made under the room transform at the avatar's predicted stop (`_at_stop`),
so the board goes to where the face will stand, and the room shift the point needs is planned
while there is still walk to hide it in. A door's approach does not hold the room (the hand is
not on it yet). A target that moved less than `target_deadband_m` from the one sent for the same
object and sample is not sent again (`_settled`): the board comes to rest before the hand.
Door leaves: a door's angle is the controller's (`on_status`, while the status is about that
door's target); otherwise the virtual door swings shut at `door_close_rate_rad_s`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hwall_py.vr.avatar import Avatar, AvatarConfig, StickCommand
from hwall_py.vr.geometry import Pose2, wrap_angle
from hwall_py.vr.intent import Intent, IntentConfig, IntentKind, TouchIntent
from hwall_py.vr.redirection import GainThresholds, Plan, RedirectionConfig, Redirector, pivot_for
from hwall_py.vr.scene import Scene


@dataclasses.dataclass(frozen=True)
class UserSample:
    """The tracked user in the robot base frame (hwall/UserState; gaze from the HMD or None)."""

    t_s: float
    p_BaseHead_m: np.ndarray
    p_BasePalm_m: np.ndarray
    v_BasePalm_mps: np.ndarray
    gaze_Base: np.ndarray | None = None
    confidence: float = 1.0


@dataclasses.dataclass(frozen=True)
class Target:
    """hwall/HapticTarget's fields (base frame)."""

    kind: IntentKind
    target_id: int
    wall_yaw_rad: float = 0.0
    sample_index: int = -1
    contact_point_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    hinge_point_m: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    door_width_m: float = 0.0
    door_stiffness_n_per_m: float = 0.0
    door_damping_n_s_per_m: float = 0.0
    object_id: str | None = None


@dataclasses.dataclass(frozen=True)
class Step:
    target: Target
    intent: Intent
    plan: Plan | None
    X_VrWorldWorld: Pose2
    turn_rad: float  # injected this step
    shift_VrWorld_m: np.ndarray
    verdict: str  # "", "serving <id>", "waiting: ...", "not served: ..."


class VrSide:
    def __init__(self, scene: Scene, reachability, avatar_config: AvatarConfig = AvatarConfig(),
                 intent_config: IntentConfig = IntentConfig(), redirection_config: RedirectionConfig = RedirectionConfig(),
                 thresholds: GainThresholds = GainThresholds(), door_close_rate_rad_s: float = 0.5,
                 redirect: bool = True, target_deadband_m: float = 0.02):
        self.scene = scene
        self.map = reachability
        self.avatar = Avatar(scene, avatar_config)
        self.intent = TouchIntent(scene, intent_config)
        self.redirector = Redirector(reachability, redirection_config, thresholds)
        self.base_in_world_m = np.asarray(redirection_config.base_in_world_m, dtype=np.float64)
        self.door_angles_rad = {d.id: 0.0 for d in scene.doors}
        self.door_close_rate_rad_s = door_close_rate_rad_s
        self.redirect = redirect
        # A target's point that moved less than this from the one sent for the same object and
        # sample is not sent again (the one sent stays): the gaze's hit wanders by a centimetre
        # every few tenths of a second and small injected turns move the point by millimetres, so
        # the board followed a goal that never stood still and was never at rest before the hand
        # (board_arrived). Our choice: well under the board's size and the hand's own scatter.
        self.target_deadband_m = float(target_deadband_m)
        self._half_gap_rad = self.redirector.half_gap_rad if len(reachability.yaw_samples_rad) > 1 else math.pi
        self.command = StickCommand(0.0, 0.0, 0.0)
        self.injected_rad_total = 0.0  # the avatar's injected turn, summed over the steps (signed)
        self._last_t_s: float | None = None
        self._gaze_yaw_World: float | None = None
        self._target_id = 0
        self._target_object: str | None = None
        self._served: Target | None = None  # the last target sent for the current object
        self._door_by_target: dict[int, str] = {}
        self._door_status_t: dict[str, float] = {}

    # ---- inputs ------------------------------------------------------------------------

    def on_stick(self, command: StickCommand) -> None:
        self.command = command

    def on_status(self, t_s: float, target_id: int, door_angle_rad: float) -> None:
        door = self._door_by_target.get(int(target_id))
        if door is not None and math.isfinite(door_angle_rad):
            limit = self.scene.by_id(door).opening_limit_rad
            self.door_angles_rad[door] = min(limit, max(0.0, float(door_angle_rad)))
            self._door_status_t[door] = t_s

    # ---- the step ----------------------------------------------------------------------

    def _to_vr(self, X: Pose2, p_Base) -> np.ndarray:
        return X.apply(np.asarray(p_Base, dtype=np.float64) + self.base_in_world_m)

    def step(self, user: UserSample) -> Step:
        dt = 0.0 if self._last_t_s is None else max(0.0, user.t_s - self._last_t_s)
        self._last_t_s = user.t_s
        for door, t in list(self._door_status_t.items()):
            if user.t_s - t > 0.1:  # the controller no longer reports it: the virtual closer
                self.door_angles_rad[door] = max(0.0, self.door_angles_rad[door] - self.door_close_rate_rad_s * dt)
        self.avatar.step(self.command, dt, self.door_angles_rad)
        X = self.avatar.X_VrWorldWorld

        if not (user.confidence > 0.0):
            self._target_object = None
            self._served = None
            return Step(Target(IntentKind.NONE, self._target_id), Intent(IntentKind.NONE), None, X, 0.0,
                        np.zeros(2), "user not tracked")
        head = self._to_vr(X, user.p_BaseHead_m)
        palm = self._to_vr(X, user.p_BasePalm_m)
        v_palm = X.rotate_vector(user.v_BasePalm_mps)
        gaze = None if user.gaze_Base is None or not np.any(user.gaze_Base) else X.rotate_vector(user.gaze_Base)
        head_rate = 0.0
        if user.gaze_Base is not None and np.hypot(user.gaze_Base[0], user.gaze_Base[1]) > 1e-6:
            yaw = math.atan2(float(user.gaze_Base[1]), float(user.gaze_Base[0]))
            if self._gaze_yaw_World is not None and dt > 0.0:
                head_rate = wrap_angle(yaw - self._gaze_yaw_World) / dt
            self._gaze_yaw_World = yaw
        intent = self.intent.update(user.t_s, head, gaze, palm, v_palm, self.door_angles_rad,
                                    v_avatar_xy=self.avatar.velocity_VrWorld_mps,
                                    p_avatar_xy=np.array([self.avatar.pose.x_m, self.avatar.pose.y_m]))

        face = intent.face if intent.kind != IntentKind.NONE else intent.approach
        point = intent.p_VrWorldContact_m if intent.kind != IntentKind.NONE else intent.approach_point_m
        plan = None
        turn, shift = 0.0, np.zeros(2)
        if face is not None and point is not None:
            face_yaw = _face_yaw_for_target(self.scene, face)
            pivot = pivot_for(self.avatar, head[:2], point)
            plan = self.redirector.plan(face_yaw, point, self._at_stop(X, intent), pivot, object_id=face.object_id)
            if self.redirect and not self._door_held(intent):
                turn, shift = self.redirector.step(self.avatar, plan, pivot, dt, head_rate, head_VrWorld_xy=head[:2])
                self.injected_rad_total += turn
            X = self.avatar.X_VrWorldWorld

        if intent.kind == IntentKind.NONE:
            self._target_object = None
            self._served = None
            return Step(Target(IntentKind.NONE, self._target_id), intent, plan, X, turn, shift, "")
        if intent.object_id != self._target_object:
            self._target_id += 1
            self._target_object = intent.object_id
            self._served = None
            if intent.kind == IntentKind.DOOR:
                self._door_by_target[self._target_id] = intent.object_id
        # Walking toward the face (cue "approach"): the target is the face where it will stand once
        # the avatar stops (the board is there, at the sample's yaw, before the hand can reach).
        target, verdict = self._target(intent, self._at_stop(X, intent), plan)
        if target.kind != IntentKind.NONE:
            target = self._settled(target)
            self._served = target
        elif self._served is not None and verdict.startswith(("waiting", "not served")):
            # Served once, the touch stays served until the intent leaves the object: the board
            # holds where it was rather than leave as the hand arrives (the predicted point jumps
            # between the gaze's and the palm's during a reach; a NONE between two targets made
            # the board flee and return, in the gym walk up to a SAFE_STOP).
            return Step(self._served, intent, plan, X, turn, shift, f"serving {intent.object_id}")
        return Step(target, intent, plan, X, turn, shift, verdict)

    def _at_stop(self, X: Pose2, intent: Intent) -> Pose2:
        """The room transform once the avatar has walked the rest of its way to the intent's face,
        X itself when it is not walking toward it (or is blocked). Braking to a stop (the stick's
        forward released while the avatar still moves), the avatar's own rate limit says where it
        stops: v^2 / (2 a_max) along its motion. Else, walking toward the face: the user steers
        toward the point and stops stand_off_m before the face (Intent.walk_VrWorld_m). Either way
        it stops facing the point (the user steered toward it), and not nearer the face than the
        avatar's body radius (the face blocks it there). The room rides with the avatar (X_VrWorldWorld = X_VrWorldAvatar * inv(X_WorldStation))."""
        av = self.avatar
        if av.blocked or intent.kind == IntentKind.NONE:  # blocked: it stands where it is
            return X
        speed = math.hypot(av.v_forward_mps, av.v_strafe_mps)
        commanded = math.hypot(self.command.forward, self.command.strafe) * av.config.max_speed_mps
        if speed > 1e-3 and commanded < 0.05 * av.config.max_speed_mps:
            walk = (0.5 * speed / av.config.max_accel_mps2) * av.velocity_VrWorld_mps
        elif intent.walk_VrWorld_m is not None:
            walk = intent.walk_VrWorld_m
        else:
            return X
        # The avatar's body stops it at its radius from the face (avatar.py): never predicted past that.
        here = np.array([av.pose.x_m, av.pose.y_m])
        face = intent.face
        d_now = float(face.normal @ (here - face.a_m))
        d_end = float(face.normal @ (here + walk - face.a_m))
        r = av.config.body_radius_m
        if d_end < r and d_now - d_end > 1e-9:
            walk = walk * max(0.0, d_now - r) / (d_now - d_end)
        to = np.asarray(intent.p_VrWorldContact_m, dtype=np.float64)[:2] - here
        yaw = math.atan2(float(to[1]), float(to[0])) if float(np.hypot(*to)) > 0.2 else av.pose.yaw_rad
        stop = Pose2(av.pose.x_m + float(walk[0]), av.pose.y_m + float(walk[1]), yaw)
        return stop.compose(av.config.station_in_world.inverse())

    def _settled(self, target: Target) -> Target:
        """The target sent before for the same object, kind and sample when the new one's contact
        point (and a door's hinge) moved less than target_deadband_m from it (with the new wall
        yaw: the controller renders the sample either way); the new one otherwise."""
        old = self._served
        if (old is None or old.kind != target.kind or old.object_id != target.object_id
                or old.sample_index != target.sample_index):
            return target
        moved = float(np.linalg.norm(target.contact_point_m - old.contact_point_m))
        if target.kind == IntentKind.DOOR:
            moved = max(moved, float(np.linalg.norm(target.hinge_point_m - old.hinge_point_m)))
        if moved >= self.target_deadband_m:
            return target
        return dataclasses.replace(old, wall_yaw_rad=target.wall_yaw_rad)

    def _door_held(self, intent: Intent) -> bool:
        """A door target went out for the door the intent is on: the room holds still (no turn, no
        shift) until the intent leaves it. The controller renders the door about the hinge it was
        sent and the user pushes the leaf about the hinge they see; a redirection under way moves
        the one and not the other (in the gym walk the hinge moved 0.4 m in the base frame during
        the push, the hand pushed 31 N for the tour's 12 N and the release SAFE_STOPped)."""
        return (intent.kind == IntentKind.DOOR and intent.cue != "approach" and self._served is not None
                and self._served.kind == IntentKind.DOOR and intent.object_id == self._target_object)

    def _target(self, intent: Intent, X: Pose2, plan: Plan | None) -> tuple[Target, str]:
        none = Target(IntentKind.NONE, self._target_id, object_id=intent.object_id)
        if plan is not None and not plan.servable:
            return none, f"not served: {intent.object_id}: {plan.reason}"
        p_vr = np.asarray(intent.p_VrWorldContact_m, dtype=np.float64)
        hinge = np.zeros(3)
        door = None
        if intent.kind == IntentKind.DOOR:
            door = self.scene.by_id(intent.object_id)
            # The controller's door starts shut: the contact on the shut leaf, at the same radius.
            radius = float(np.hypot(*(p_vr[:2] - door.hinge_m)))
            xy = door.hinge_m + radius * door.leaf_direction(0.0)
            p_vr = np.array([xy[0], xy[1], p_vr[2]])
            hinge = self._to_base(X, np.array([door.hinge_m[0], door.hinge_m[1], p_vr[2]]))
        yaw_vr = _face_yaw_for_target(self.scene, intent.face)
        yaw_base = wrap_angle(yaw_vr - X.yaw_rad)
        nearest = self.map.snap(yaw_base)
        if abs(float(nearest.redirection_rad)) > self._half_gap_rad:
            # The controller refuses a yaw this far from its sample (validateTarget): the wall is
            # beyond the map's yaw range and the turn toward its end sample is still under way.
            return none, (f"waiting: {intent.object_id}: the wall's yaw {math.degrees(yaw_base):.1f} deg is "
                          f"{abs(math.degrees(float(nearest.redirection_rad))):.1f} deg from the nearest sample; "
                          f"turning it")
        # The plan's sample (held through the hysteresis band past the middle between two samples,
        # unless the plan is about another face). In the band the wall is up to
        # sample_hysteresis_rad past the middle: the published yaw is the middle's, within the
        # controller's bound of the sample (the board renders the sample either way).
        if plan is not None:  # with a touch intent the plan is the touch's face's
            sample_index, sample_yaw = plan.sample_index, plan.sample_yaw_rad
        else:
            sample_index, sample_yaw = int(nearest.sample_index), float(nearest.sample_yaw_rad)
        r = wrap_angle(sample_yaw - yaw_base)
        yaw_published = wrap_angle(sample_yaw - max(-self._half_gap_rad, min(self._half_gap_rad, r)))
        p_base = self._to_base(X, p_vr)
        if not bool(self.map.reachable(sample_yaw, p_base.reshape(1, 3))[0]):
            late = self._shift_too_late(intent, plan)
            if late:
                return none, f"not served: {intent.object_id}: {late}"
            return none, (f"waiting: {intent.object_id}: the point ({p_base[0]:.3f}, {p_base[1]:.3f}, "
                          f"{p_base[2]:.3f}) m (base) is outside the map; room shift under way")
        kind = intent.kind
        return Target(kind, self._target_id, yaw_published, sample_index, p_base, hinge,
                      door.width_m if door else 0.0, door.stiffness_n_per_m if door else 0.0,
                      door.damping_n_s_per_m if door else 0.0, intent.object_id), f"serving {intent.object_id}"

    def _shift_too_late(self, intent: Intent, plan: Plan | None) -> str:
        """Why the room shift the point needs cannot be done before the hand arrives ("" if it can):
        the shift is made of the avatar's walk (at most (g_T,max - 1) of it), so a standing avatar
        shifts nothing, and a slow one too little in the time to contact."""
        if plan is None or not plan.servable:
            return ""
        shift_m = float(np.hypot(*plan.shift_World_m))
        ttc = intent.time_to_contact_s
        if shift_m <= 1e-4 or not math.isfinite(ttc):
            return ""
        speed = math.hypot(self.avatar.v_forward_mps, self.avatar.v_strafe_mps)
        rate = (self.redirector.thresholds.translation_gain_max - 1.0) * speed
        if rate * ttc >= shift_m:
            return ""
        return (f"the point needs a room shift of {shift_m:.3f} m, the avatar moves at {speed:.2f} m/s and the hand "
                f"arrives in {ttc:.2f} s (a shift is at most {100 * (rate / speed if speed else 0.26):.0f} % of the walk)")

    def _to_base(self, X: Pose2, p_VrWorld) -> np.ndarray:
        return X.inverse().apply(p_VrWorld) - self.base_in_world_m


def _face_yaw_for_target(scene: Scene, face) -> float:
    """The face's user-facing normal yaw in vr_world; a door's as shut (the controller's door
    model starts from its shut leaf)."""
    if face.kind == IntentKind.DOOR:
        n = scene.by_id(face.object_id).push_normal(0.0)
        return math.atan2(float(n[1]), float(n[0]))
    return face.yaw_rad
