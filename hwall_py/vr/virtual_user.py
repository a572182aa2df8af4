"""The virtual user: a simulated person whose goals are in vr_world (a tour, hwall_py/vr/tour.py)
and who sees them through the VR side's current room transform, with its own reaction delay.
ROS-free; hwall_py/vr/virtual_user_node.py wires it (docs/vr.md, "The virtual user").

It is the mind, the simulator's user (cpp/sim SimulatedUser) is the body: each step it gets the
room transform X_VrWorldWorld as it was `reaction_s` ago (what the person has seen and reacted
to: `DelayedView`) and returns the joystick (forward, strafe, turn in [-1, 1]) and the body's
live actions in the scenario format (`SimulatedUser::command`, one YAML action each): looks at
the goal as displayed in the room, a reach for it, the push, the release and the lowered hand.
Redirection therefore reaches the body as it would a person: the turned or shifted wall is seen
late, and a reach under way is corrected to where the wall is now displayed.

Per touch: walk (steer the stick toward the point, full forward within 30 deg of it, stop so
that the avatar halts `stop_m` before the face, making up for the reaction delay: it brakes for
where the avatar is by now, the seen distance less its speed times `reaction_s`), settle (stick released; `square_up` turns the
avatar to face the face) for at least the reaction time and until the avatar stands, reach
(`reach_s`, minimum jerk, 3 cm into the face: the hand aims at the wall, not at its skin), push
(a wall: ramp to `push_N` in 0.4 s, hold `hold_s`; a door: push_door about its hinge, as seen in
the room, by `sweep_deg` over `door_s`), release (0.15 m back, 0.5 s), lower (0.7 s).
The body stands at the room's station all along: the avatar walks, the person does not.
"""

from __future__ import annotations

import bisect
import dataclasses
import math

import numpy as np

from hwall_py.vr.geometry import Pose2, wrap_angle
from hwall_py.vr.scene import Scene
from hwall_py.vr.tour import Tour, Touch

LOOK_PERIOD_S = 0.1  # the eyes follow the displayed goal: a new look this often
LOOK_S = 0.15  # each look's duration
CORRECT_M = 0.015  # a reach under way is re-aimed when its goal, as displayed, moved this far
REACH_INTO_M = 0.03  # the hand aims this far behind the face
MAX_ACCEL_MPS2 = 2.0  # the avatar's (AvatarConfig.max_accel_mps2): the user brakes in time
RELEASE_S, LOWER_S, PUSH_RAMP_S = 0.5, 0.7, 0.4
PHASES = ("walk", "settle", "reach", "push", "release", "lower", "done")


class DelayedView:
    """X_VrWorldWorld over time (the VR node's tf); `at(t)` the latest one stamped <= t."""

    def __init__(self, keep_s: float = 5.0):
        self._t: list[float] = []
        self._X: list[Pose2] = []
        self._keep_s = keep_s

    def add(self, t_s: float, X: Pose2) -> None:
        if self._t and t_s < self._t[-1]:
            return  # out of order: ignore (tf from one publisher arrives in order)
        self._t.append(t_s)
        self._X.append(X)
        while len(self._t) > 2 and self._t[1] < t_s - self._keep_s:
            self._t.pop(0)
            self._X.pop(0)

    def at(self, t_s: float) -> Pose2 | None:
        return self.stamped_at(t_s)[1]

    def stamped_at(self, t_s: float) -> tuple[float, Pose2 | None]:
        """(its stamp, the transform) of the latest one stamped <= t (the first one before that)."""
        if not self._X:
            return math.nan, None
        i = max(0, bisect.bisect_right(self._t, t_s) - 1)
        return self._t[i], self._X[i]


@dataclasses.dataclass(frozen=True)
class Output:
    stick: tuple[float, float, float]  # forward, strafe, turn in [-1, 1]
    commands: tuple[str, ...]  # scenario actions for the body, in order
    phase: str
    touch_index: int  # -1 when done


def _yaml_vec(v) -> str:
    return "[" + ", ".join(f"{float(c):.4f}" for c in v) + "]"


class VirtualUser:
    def __init__(self, scene: Scene, tour: Tour, station_in_world: Pose2):
        self.scene = scene
        self.tour = tour
        self.station = station_in_world
        self.view = DelayedView()
        self.index = 0
        self.phase = "walk"
        self._phase_t = None  # when the phase began
        self._last_look_t = -math.inf
        self._reach_goal_World = None
        self._reach_end_t = 0.0
        self._phase_end_t = 0.0
        self._prev_avatar: tuple[float, Pose2] | None = None
        self._speed_mps = 0.0
        self._still_since = None
        self._normal = None  # the touch's face normal toward the user (vr_world, (2,))

    # ---- what the person sees -----------------------------------------------------------

    def seen(self, t_s: float) -> Pose2 | None:
        return self.view.at(t_s - self.tour.reaction_s)

    def _touch(self) -> Touch:
        return self.tour.touches[self.index]

    def _face_normal(self, touch: Touch, avatar: Pose2) -> np.ndarray:
        obj = self.scene.by_id(touch.object_id)
        if touch.is_door:
            return obj.push_normal(0.0)
        e = (obj.b_m - obj.a_m) / obj.length_m
        n = np.array([-e[1], e[0]])
        return n if float(n @ (np.array([avatar.x_m, avatar.y_m]) - touch.p_VrWorld_m[:2])) >= 0.0 else -n

    # ---- the step -----------------------------------------------------------------------

    def step(self, t_s: float) -> Output:
        stamp, X = self.view.stamped_at(t_s - self.tour.reaction_s)
        if X is None or self.index >= len(self.tour.touches):
            return Output((0.0, 0.0, 0.0), (), "done" if X is not None else "walk", -1 if X is not None else 0)
        avatar = X.compose(self.station)  # X_VrWorldAvatar = X_VrWorldWorld * X_WorldStation
        # The speed from the transforms' own stamps: a late batch of them (a busy VR node) is not a
        # sudden sprint.
        if self._prev_avatar is None:
            self._prev_avatar = (stamp, avatar)
        elif stamp > self._prev_avatar[0] + 0.05:
            p = self._prev_avatar[1]
            self._speed_mps = math.hypot(avatar.x_m - p.x_m, avatar.y_m - p.y_m) / (stamp - self._prev_avatar[0])
            self._prev_avatar = (stamp, avatar)
        touch = self._touch()
        if self._phase_t is None:
            self._phase_t = t_s
            self._normal = self._face_normal(touch, avatar)
        commands: list[str] = []
        n_vr = self._normal
        p_vr = touch.p_VrWorld_m
        p_World = X.inverse().apply(p_vr)
        n_World = X.inverse().rotate_vector(np.append(n_vr, 0.0))
        stick = (0.0, 0.0, 0.0)
        # The body runs one action at a time (a new one cuts the running one short): the eyes follow
        # the goal while walking and settling; from the reach on they rest where they last looked.
        if self.phase in ("walk", "settle") and t_s - self._last_look_t >= LOOK_PERIOD_S:
            self._last_look_t = t_s
            commands.append(f"{{look: {{at: {_yaml_vec(p_World)}, duration_s: {LOOK_S}}}}}")

        if self.phase == "walk":
            to = p_vr[:2] - np.array([avatar.x_m, avatar.y_m])
            heading_error = wrap_angle(math.atan2(to[1], to[0]) - avatar.yaw_rad)
            # The person makes up for their own reaction delay (the view is reaction_s old; they
            # brake for where the avatar is by now, as people do), so they stop near stop_m rather
            # than a reaction's worth of walk further (into the face, blocked by the body's radius).
            plane_distance = float(n_vr @ (np.array([avatar.x_m, avatar.y_m]) - p_vr[:2])) \
                - self._speed_mps * self.tour.reaction_s
            forward = 1.0 if abs(heading_error) < math.radians(30) else 0.3
            braking = 0.5 * self._speed_mps ** 2 / MAX_ACCEL_MPS2
            blocked = self._stuck(t_s, plane_distance)
            if plane_distance <= self.tour.stop_m + braking or blocked:
                self._enter("settle", t_s)
                forward = 0.0
            stick = (forward, 0.0, max(-1.0, min(1.0, 2.0 * heading_error)))
        elif self.phase == "settle":
            turn = 0.0
            if touch.square_up:
                face_yaw = math.atan2(n_vr[1], n_vr[0])
                turn = max(-1.0, min(1.0, 2.0 * wrap_angle(face_yaw + math.pi - avatar.yaw_rad)))
            stick = (0.0, 0.0, turn)
            if t_s - self._phase_t >= max(0.3, self.tour.reaction_s) and self._speed_mps < 0.05 and abs(turn) < 0.1:
                self._enter("reach", t_s)
                goal = p_World - REACH_INTO_M * n_World
                self._reach_goal_World = goal
                self._reach_end_t = t_s + self.tour.reach_s
                commands.append(self._reach(goal, -n_World, self.tour.reach_s))
        elif self.phase == "reach":
            goal = p_World - REACH_INTO_M * n_World
            remaining = self._reach_end_t - t_s
            if remaining <= 0.0:
                self._enter("push", t_s)
                if touch.is_door:
                    door = self.scene.by_id(touch.object_id)
                    hinge = X.inverse().apply(np.array([door.hinge_m[0], door.hinge_m[1], p_World[2]]))
                    sweep = math.degrees(door.opens_sign * touch.sweep_rad)
                    commands.append(f"{{push_door: {{hinge: {_yaml_vec(hinge[:2])}, sweep_deg: {sweep:.2f}, "
                                    f"force_N: {touch.push_N:.2f}, duration_s: {touch.door_s:.2f}}}}}")
                    self._phase_end_t = t_s + touch.door_s
                else:
                    ramp, end = PUSH_RAMP_S, PUSH_RAMP_S + touch.hold_s
                    commands.append(f"{{push: {{force_N: [[0.0, 0.0], [{ramp}, {touch.push_N:.2f}], "
                                    f"[{end:.3f}, {touch.push_N:.2f}]], direction: {_yaml_vec(-n_World)}, "
                                    f"max_travel_m: 0.10}}}}")
                    self._phase_end_t = t_s + end
            elif float(np.linalg.norm(goal - self._reach_goal_World)) > CORRECT_M and remaining > 0.1:
                # The wall moved on the display: re-aim from where the hand is, in the time left.
                self._reach_goal_World = goal
                commands.append(self._reach(goal, -n_World, remaining, any_duration=True))
        elif self.phase == "push":
            if t_s >= self._phase_end_t:
                self._enter("release", t_s)
                commands.append(f"{{release: {{distance_m: 0.15, duration_s: {RELEASE_S}}}}}")
                self._phase_end_t = t_s + RELEASE_S
        elif self.phase == "release":
            if t_s >= self._phase_end_t:
                self._enter("lower", t_s)
                commands.append(f"{{lower: {{duration_s: {LOWER_S}}}}}")
                self._phase_end_t = t_s + LOWER_S
        elif self.phase == "lower":
            if t_s >= self._phase_end_t:
                self.index += 1
                self._phase_t = None
                self._still_since = None
                self.phase = "walk" if self.index < len(self.tour.touches) else "done"
        return Output(stick, tuple(commands), self.phase, self.index if self.phase != "done" else -1)

    def _enter(self, phase: str, t_s: float) -> None:
        self.phase = phase
        self._phase_t = t_s

    def _stuck(self, t_s: float, plane_distance: float) -> bool:
        """Walking but not getting closer for 0.5 s near the face: blocked (by the body's radius)."""
        if self._speed_mps > 0.05 or t_s - self._phase_t < 1.0 or plane_distance > self.tour.stop_m + 0.4:
            self._still_since = None
            return False
        if self._still_since is None:
            self._still_since = t_s
        return t_s - self._still_since >= 0.5

    @staticmethod
    def _reach(goal_World, palm_normal_World, duration_s: float, any_duration: bool = False) -> str:
        extra = ", allow_any_duration: true" if any_duration else ""
        return (f"{{reach: {{to: {_yaml_vec(goal_World)}, palm_normal: {_yaml_vec(palm_normal_World)}, "
                f"duration_s: {duration_s:.3f}{extra}}}}}")
