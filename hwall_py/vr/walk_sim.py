"""A seeded population of simulated VR users walking to a wall or door and reaching for it
(bench/vr_intent.py and the tests). Not the simulator's user (cpp/sim, issue 14 part 6): a
kinematic stand-in that drives the VrSide through the same inputs the node gives it.

One episode: the avatar starts 2.5-4 m from a random point on a touchable face of the scene,
within 35 deg of its normal; the user steers the stick toward an aim point near it (a
proportional turn, forward at full stick while roughly facing it), stops 0.35-0.55 m from the
face, sometimes squares up to the face, waits a reaction time (0.2-0.6 s), and reaches with a
minimum-jerk palm (0.6-1.0 s) for the point *as currently displayed* (it follows the
redirection at once: no reaction delay to it). The eyes rest on the aim point (1.5 deg noise)
except one glance at another face in half the episodes (0.3-0.7 s, during the walk); the head (the
HMD: the gaze the VR side sees) turns toward them at up to 200 deg/s. Starts are inside
the building with a clear straight way for the body (the stick does no path planning). The user
stands at the room's station; the head is 1.65 m high, the palm rests at the right hip.
Contact: the palm reaches the face's plane.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hwall_py.vr.avatar import command_from_joy
from hwall_py.vr.geometry import Pose2, wrap_angle
from hwall_py.vr.intent import IntentKind, _faces, cast_gaze
from hwall_py.vr.vr_side import UserSample, VrSide

HEAD_HEIGHT_M = 1.65
HEAD_TURN_RATE_RAD_S = math.radians(200.0)  # the head turns toward what the eyes go for at most this fast


@dataclasses.dataclass
class Episode:
    object_id: str
    kind: IntentKind
    p_VrWorld_m: np.ndarray  # the aimed point on the face
    face_normal: np.ndarray
    start: Pose2
    stop_distance_m: float
    square_up: bool
    reaction_s: float
    reach_s: float
    glance: tuple | None  # (start_s, duration_s, point (3,)) or None


@dataclasses.dataclass
class Outcome:
    episode: Episode
    contact_t_s: float  # nan: no contact (timeout)
    first_target_id: str | None  # the first non-NONE target's object
    first_intent_id: str | None  # the first touch intent's object (before the reachability gate)
    intent_lead_s: float  # as lead_s, for the intent (a touch the map cannot serve still has one)
    lead_s: float  # contact - start of the last uninterrupted run of correct targets (0 if none)
    served: bool  # a correct target (not NONE) at contact
    servable: bool  # the redirected point is in the map (the plan at contact)
    announced_unservable: bool  # the VR side said "not served" before contact
    injected_deg: float  # |the avatar's net injected turn| from the start to contact
    contact_wall_yaw_base_rad: float  # the face's yaw in the base frame at contact (nan: none)
    residual_deg: float  # |wall yaw - sample| in the base frame at contact
    gain_violations: int  # steps whose injected turn left the thresholds (checked independently)
    steps: int
    refused_targets: int = 0  # steps whose target the given check refused (run_episode's target_check)


def _min_jerk(s: float) -> float:
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def make_episode(vr: VrSide, rng: np.random.Generator, door_share: float = 0.2) -> Episode:
    scene = vr.scene
    walls = [w for w in scene.walls if w.length_m >= 1.6]
    for _ in range(1000):
        if scene.doors and rng.random() < door_share:
            door = scene.doors[int(rng.integers(len(scene.doors)))]
            r = rng.uniform(0.3, door.width_m - 0.15)
            xy = door.hinge_m + r * door.leaf_direction(0.0)
            n = door.push_normal(0.0)
            object_id, kind, top = door.id, IntentKind.DOOR, door.height_m
        else:
            wall = walls[int(rng.integers(len(walls)))]
            u = rng.uniform(0.6, wall.length_m - 0.6)
            e = (wall.b_m - wall.a_m) / wall.length_m
            xy = wall.a_m + u * e
            n = np.array([-e[1], e[0]]) * (1.0 if rng.random() < 0.5 else -1.0)
            object_id, kind, top = wall.id, IntentKind.WALL, wall.height_m
        z = rng.uniform(1.0, min(1.5, top - 0.2))
        p = np.array([xy[0], xy[1], z])
        ang = math.atan2(n[1], n[0]) + rng.uniform(-math.radians(35), math.radians(35))
        dist = rng.uniform(2.5, 4.0)
        start_xy = xy + dist * np.array([math.cos(ang), math.sin(ang)])
        if vr.avatar.clearance_m(start_xy)[0] < 0.1:
            continue
        faces = _faces(scene, {}, start_xy)
        head = np.array([start_xy[0], start_xy[1], HEAD_HEIGHT_M])
        hit, _, _ = cast_gaze(scene, faces, head, p - head)
        if hit is None or hit.object_id != object_id or hit.kind != kind:
            continue
        if not _inside(scene, start_xy):
            continue
        # The body's way to the stop point must be clear (the stick steers straight, no path planning).
        stop_xy = xy + 0.6 * (start_xy - xy) / dist
        if any(vr.avatar.clearance_m(start_xy + f * (stop_xy - start_xy))[0] < 0.05 for f in np.linspace(0, 1, 40)):
            continue
        to_point = math.atan2(p[1] - start_xy[1], p[0] - start_xy[0])
        start = Pose2(float(start_xy[0]), float(start_xy[1]), wrap_angle(to_point + rng.uniform(-0.5, 0.5)))
        glance = None
        if rng.random() < 0.5:
            others = [f for f in faces if f.object_id != object_id]
            f = others[int(rng.integers(len(others)))]
            q = f.a_m + rng.uniform(0.2, 0.8) * (f.b_m - f.a_m)
            glance = (rng.uniform(0.3, 1.5), rng.uniform(0.3, 0.7), np.array([q[0], q[1], rng.uniform(1.0, 1.6)]))
        return Episode(object_id, kind, p, n, start, rng.uniform(0.35, 0.55), bool(rng.random() < 0.5),
                       rng.uniform(0.2, 0.6), rng.uniform(0.6, 1.0), glance)
    raise RuntimeError("no valid episode start found in 1000 tries: is the scene open enough?")


def _inside(scene, xy) -> bool:
    """Inside the building: a horizontal ray in each of 8 directions meets a face (walls, doors,
    mirrors; pillars alone do not enclose)."""
    faces = _faces(scene, {}, np.asarray(xy))
    head = np.array([xy[0], xy[1], HEAD_HEIGHT_M])
    for k in range(8):
        a = k * math.pi / 4
        hit, _, _ = cast_gaze(scene, faces, head, [math.cos(a), math.sin(a), 0.0])
        if hit is None:
            return False
    return True


def run_episode(vr: VrSide, ep: Episode, rng: np.random.Generator, dt_s: float = 0.02,
                timeout_s: float = 15.0, target_check=None) -> Outcome:
    """Runs one episode on a fresh VrSide state (the caller makes a new VrSide per episode).
    target_check: None, or a callable(Target) -> bool (True: the controller would take it, e.g.
    its validateTarget through _core); the steps it refuses are counted (Outcome.refused_targets)."""
    av = vr.avatar
    av.pose = ep.start
    thresholds = vr.redirector.thresholds
    station = av.config.station_in_world
    head_World = np.array([station.x_m, station.y_m, HEAD_HEIGHT_M])
    c, s = math.cos(station.yaw_rad), math.sin(station.yaw_rad)
    # The right palm at rest: 0.15 m ahead, 0.2 m to the right, 0.65 m below the head.
    palm_rest_World = head_World + np.array([0.15 * c + 0.2 * s, 0.15 * s - 0.2 * c, -0.65])
    base = vr.base_in_world_m
    aim = ep.p_VrWorld_m
    phase, phase_t = "walk", 0.0
    palm_World = palm_rest_World.copy()
    reach_from = palm_rest_World.copy()
    t = 0.0
    first_target = None
    first_intent = None
    run_start = math.nan
    intent_run_start = math.nan
    announced = False
    injected_total = 0.0
    violations = 0
    steps = 0
    refused = 0
    contact_t = math.nan
    last_step = None
    previous_gaze = None
    # Where the eyes rest wanders slowly about the aim (an Ornstein-Uhlenbeck offset, 1.5 deg, 0.5 s):
    # an HMD's head orientation is smooth; white noise would read as fast head turns.
    gaze_sigma, gaze_tau = math.radians(1.5), 0.5
    gaze_offset = np.zeros(2)
    head_yaw = head_pitch = None
    face_yaw = math.atan2(ep.face_normal[1], ep.face_normal[0])
    while t < timeout_s:
        X = av.X_VrWorldWorld
        # The stick.
        to = aim[:2] - np.array([av.pose.x_m, av.pose.y_m])
        heading_error = wrap_angle(math.atan2(to[1], to[0]) - av.pose.yaw_rad)
        plane_distance = float(ep.face_normal @ (np.array([av.pose.x_m, av.pose.y_m]) - aim[:2]))
        if phase == "walk":
            forward = 1.0 if abs(heading_error) < math.radians(30) else 0.3
            if plane_distance <= ep.stop_distance_m + 0.5 * av.v_forward_mps ** 2 / av.config.max_accel_mps2 or \
                    av.blocked:
                phase, phase_t = "settle", t
                forward = 0.0
            stick = (forward, max(-1.0, min(1.0, 2.0 * heading_error)))
        elif phase == "settle":
            turn = 0.0
            if ep.square_up:
                turn = max(-1.0, min(1.0, 2.0 * wrap_angle(face_yaw + math.pi - av.pose.yaw_rad)))
            stick = (0.0, turn)
            if t - phase_t >= ep.reaction_s and abs(av.v_forward_mps) < 0.05:
                phase, phase_t = "reach", t
                reach_from = palm_World.copy()
        else:
            stick = (0.0, 0.0)
        # Through the joystick's axes, dead zone included: a real stick does not correct a heading
        # error of a few degrees.
        axes = [0.0] * 4
        axes[av.config.axis_forward], axes[av.config.axis_turn] = stick
        vr.on_stick(command_from_joy(av.config, axes))
        # The eyes: at the aim point, or at the glance's point.
        look = aim
        if ep.glance is not None and phase == "walk" and ep.glance[0] <= t < ep.glance[0] + ep.glance[1]:
            look = ep.glance[2]
        look_World = X.inverse().apply(look)
        g = look_World - head_World
        g = g / np.linalg.norm(g)
        a = dt_s / gaze_tau
        gaze_offset = (1.0 - a) * gaze_offset + math.sqrt(2.0 * a) * gaze_sigma * rng.normal(size=2)
        want_yaw = math.atan2(g[1], g[0]) + gaze_offset[0]
        want_pitch = math.asin(max(-1.0, min(1.0, g[2]))) + gaze_offset[1]
        if head_yaw is None:
            head_yaw, head_pitch = want_yaw, want_pitch
        step_max = HEAD_TURN_RATE_RAD_S * dt_s
        head_yaw = wrap_angle(head_yaw + max(-step_max, min(step_max, wrap_angle(want_yaw - head_yaw))))
        head_pitch += max(-step_max, min(step_max, want_pitch - head_pitch))
        yaw, pitch = head_yaw, head_pitch
        gaze_World = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
        # The palm.
        palm_before = palm_World.copy()
        if phase == "reach":
            goal_World = X.inverse().apply(aim) - 0.03 * np.append(X.inverse().rotate_vector(ep.face_normal), 0.0)
            palm_World = reach_from + _min_jerk((t - phase_t) / ep.reach_s) * (goal_World - reach_from)
        v_palm = (palm_World - palm_before) / dt_s if t > 0 else np.zeros(3)
        user = UserSample(t, head_World - base, palm_World - base, v_palm, gaze_World)
        yaw_before = av.pose.yaw_rad
        step = vr.step(user)
        steps += 1
        if target_check is not None and step.target.kind != IntentKind.NONE and not target_check(step.target):
            refused += 1
        last_step = step
        # Independent check of the injected turn against the thresholds: the avatar's yaw change
        # minus its own (commanded) turn over the step.
        injected = wrap_angle(av.pose.yaw_rad - yaw_before) - av.turn_rate_rad_s * dt_s
        head_rate = _yaw_rate(user.gaze_Base, previous_gaze, dt_s)
        previous_gaze = user.gaze_Base
        real = (av.turn_rate_rad_s + head_rate) * dt_s
        speed = math.hypot(av.v_forward_mps, av.v_strafe_mps)
        if abs(injected) > 1e-12:
            ok_curv = abs(injected) / dt_s <= speed / thresholds.curvature_radius_min_m + 1e-9
            ok_gain = real != 0.0 and thresholds.rotation_gain_min - 1e-9 <= (real + injected) / real <= \
                thresholds.rotation_gain_max + 1e-9
            if not (ok_curv or ok_gain):
                violations += 1
        # Bookkeeping.
        injected_total += injected
        it = step.intent
        if it.kind != IntentKind.NONE:
            if first_intent is None:
                first_intent = it.object_id
            if it.object_id == ep.object_id:
                if math.isnan(intent_run_start):
                    intent_run_start = t
            else:
                intent_run_start = math.nan
        else:
            intent_run_start = math.nan
        tgt = step.target
        if tgt.kind != IntentKind.NONE:
            if first_target is None:
                first_target = tgt.object_id
            if tgt.object_id == ep.object_id:
                if math.isnan(run_start):
                    run_start = t
            else:
                run_start = math.nan
        else:
            run_start = math.nan
        if step.verdict.startswith("not served") and step.intent.object_id == ep.object_id:
            announced = True
        # Contact: the palm at the face's plane (in vr_world, now).
        palm_vr = av.X_VrWorldWorld.apply(palm_World)
        if phase == "reach" and float(ep.face_normal @ (palm_vr[:2] - aim[:2])) <= 0.0:
            contact_t = t
            break
        t += dt_s
    served = last_step is not None and last_step.target.kind != IntentKind.NONE and \
        last_step.target.object_id == ep.object_id and not math.isnan(contact_t)
    plan = last_step.plan if last_step is not None else None
    residual = math.nan
    contact_yaw = math.nan
    if not math.isnan(contact_t):
        face_yaw_vr = math.atan2(ep.face_normal[1], ep.face_normal[0])
        contact_yaw = wrap_angle(face_yaw_vr - av.X_VrWorldWorld.yaw_rad)
    if served:
        residual = abs(math.degrees(wrap_angle(last_step.target.wall_yaw_rad -
                                               float(vr.map.yaw_samples_rad[last_step.target.sample_index]))))
    lead = (contact_t - run_start) if (served and not math.isnan(run_start)) else 0.0
    intent_lead = (contact_t - intent_run_start) if not (math.isnan(contact_t) or math.isnan(intent_run_start)) else 0.0
    return Outcome(ep, contact_t, first_target, first_intent, intent_lead, lead, served, bool(plan is not None and plan.servable), announced,
                   abs(math.degrees(injected_total)), contact_yaw, residual, violations, steps, refused)


def _yaw_rate(gaze, previous, dt_s: float) -> float:
    if previous is None or gaze is None:
        return 0.0
    return wrap_angle(math.atan2(gaze[1], gaze[0]) - math.atan2(previous[1], previous[0])) / dt_s
