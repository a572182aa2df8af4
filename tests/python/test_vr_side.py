"""The VR side's step (hwall_py/vr/vr_side.py): a walk to the test scene's front wall gives the
controller's target in the base frame; doors carry their hinge, width, k and b and take their
angle from the status; an unservable touch is NONE with the reason; and a few simulated walks
in the gym (hwall_py/vr/walk_sim.py, the benchmark's population) are served within the gains."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from hwall_py.maps import Grid1D, sphere_map
from hwall_py.maps.reachability import ReachabilityMap
from hwall_py.vr.avatar import AvatarConfig, StickCommand
from hwall_py.vr.geometry import Pose2
from hwall_py.vr.intent import IntentKind
from hwall_py.vr.scene import load_scene, shipped_scene_path
from hwall_py.vr.vr_side import UserSample, VrSide
from hwall_py.vr.walk_sim import make_episode, run_episode

BASE = np.array([0.0, 0.0, 0.84])
STATION = Pose2(1.15, 0.0, math.pi)
HEAD_World = np.array([1.15, 0.0, 1.65])
ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))


@pytest.fixture(scope="module")
def ball_map():
    contents = sphere_map((0.55, 0.0, 0.45), 0.45, np.radians(np.arange(-45.0, 46.0, 15.0)),
                          Grid1D(-0.4, 0.02, 80), Grid1D(-0.4, 0.02, 70))
    return ReachabilityMap.from_contents(contents)


def _user(t, gaze_World, palm_World=(1.1, -0.2, 1.0), v=(0.0, 0.0, 0.0)):
    return UserSample(t, HEAD_World - BASE, np.asarray(palm_World) - BASE, np.asarray(v, float),
                      np.asarray(gaze_World, float))


def _walk(vr, seconds, gaze_World=(-1.0, 0.0, -0.3), t0=0.0, dt=0.02):
    step = None
    for k in range(int(round(seconds / dt))):
        step = vr.step(_user(t0 + k * dt, gaze_World))
    return step


def test_walk_to_the_front_wall_gives_its_target(ball_map):
    # The geometry exactly: no deadband (that is the next test's).
    vr = VrSide(load_scene(shipped_scene_path("test")), ball_map, AvatarConfig(station_in_world=STATION),
                target_deadband_m=0.0)
    vr.on_stick(StickCommand(1.0, 0.0, 0.0))
    step = _walk(vr, 3.0)
    assert vr.avatar.pose.x_m == pytest.approx(1.7, abs=0.01)  # blocked 0.3 m before the wall
    vr.on_stick(StickCommand(0.0, 0.0, 0.0))
    step = _walk(vr, 0.5, t0=3.0)
    t = step.target
    assert t.kind == IntentKind.WALL and t.object_id == "front" and step.verdict == "serving front"
    assert t.wall_yaw_rad == pytest.approx(0.0, abs=1e-9) and t.sample_index == 3
    # The wall 0.3 m ahead of the station: room x 0.85; the gaze 15 deg... down from 1.65 m.
    assert t.contact_point_m[0] == pytest.approx(0.85, abs=1e-6)
    g = np.array([-1.0, 0.0, -0.3]) / np.linalg.norm([-1.0, 0.0, -0.3])
    expected_z = HEAD_World[2] + (0.85 - HEAD_World[0]) / g[0] * g[2] - BASE[2]
    assert t.contact_point_m[2] == pytest.approx(expected_z, abs=1e-6)
    X = step.X_VrWorldWorld
    np.testing.assert_allclose(X.apply([0.85, 0.0]), [2.0, 0.0], atol=0.011)
    first_id = t.target_id
    step = _walk(vr, 0.5, gaze_World=(0.0, 1.0, 0.0), t0=3.5)  # looks away: held, then none
    assert step.target.kind == IntentKind.NONE
    step = _walk(vr, 0.5, t0=4.0)
    assert step.target.target_id == first_id + 1  # a new pick is a new id


def test_door_target_and_its_angle_from_the_status(ball_map):
    scene = load_scene(shipped_scene_path("test"))
    # The avatar 0.4 m in front of the door's middle, facing it (+y): the door stands like the front wall did.
    vr = VrSide(scene, ball_map, AvatarConfig(station_in_world=STATION))
    vr.avatar.pose = Pose2(0.95, 1.5 - 0.55, math.pi / 2)
    step = _walk(vr, 0.5)
    t = step.target
    assert t.kind == IntentKind.DOOR and t.object_id == "door", step.verdict
    door = scene.by_id("door")
    assert (t.door_width_m, t.door_stiffness_n_per_m, t.door_damping_n_s_per_m) == (0.9, 200.0, 20.0)
    X = step.X_VrWorldWorld
    hinge_vr = X.apply(np.asarray(t.hinge_point_m) + BASE)
    np.testing.assert_allclose(hinge_vr[:2], door.hinge_m, atol=1e-9)
    assert t.wall_yaw_rad == pytest.approx(0.0, abs=1e-9)  # the push face toward the user
    vr.on_status(0.5, t.target_id, 0.4)
    assert vr.door_angles_rad["door"] == pytest.approx(0.4)
    vr.on_status(0.5, t.target_id + 7, 1.0)  # another target's status: not this door's
    assert vr.door_angles_rad["door"] == pytest.approx(0.4)
    _walk(vr, 0.4, t0=0.52)  # no more status: the virtual closer, 0.5 rad/s after 0.1 s
    assert vr.door_angles_rad["door"] == pytest.approx(0.4 - 0.5 * (0.4 - 0.1), abs=0.03)


def test_unservable_touch_is_none_with_the_reason(ball_map):
    far = AvatarConfig(station_in_world=Pose2(2.5, 0.0, math.pi))  # the room far from the robot
    vr = VrSide(load_scene(shipped_scene_path("test")), ball_map, far)
    vr.avatar.pose = Pose2(1.4, 0.0, 0.0)
    step = None
    for k in range(25):
        step = vr.step(UserSample(k * 0.02, np.array([2.5, 0.0, 1.65]) - BASE, np.array([2.4, -0.2, 1.0]) - BASE,
                                  np.zeros(3), np.array([-1.0, 0.0, -0.3])))
    assert step.intent.kind == IntentKind.WALL
    assert step.target.kind == IntentKind.NONE and step.verdict.startswith("not served: front: no room shift")


def test_simulated_walks_in_the_gym_are_served_within_the_gains():
    reach_map = ReachabilityMap.load(os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap"))
    scene = load_scene(shipped_scene_path("gym"))
    rng = np.random.default_rng(3)
    outcomes = []
    for _ in range(4):
        vr = VrSide(scene, reach_map)
        outcomes.append(run_episode(vr, make_episode(vr, rng), np.random.default_rng(rng.integers(1 << 31))))
    for o in outcomes:
        assert not math.isnan(o.contact_t_s), o.episode
        assert o.gain_violations == 0
        assert o.first_intent_id == o.episode.object_id
        if o.servable:
            assert o.served and o.lead_s > 0.3


def test_no_target_while_the_wall_is_beyond_the_maps_yaw_range(ball_map):
    vr = VrSide(load_scene(shipped_scene_path("test")), ball_map, AvatarConfig(station_in_world=STATION))
    vr.avatar.pose = Pose2(1.5, 0.0, math.radians(-60.0))  # the front wall at base yaw 60 deg: 15 past the end
    # The eyes on the wall straight ahead of the avatar, seen from the room: the avatar's heading.
    gaze_World = vr.avatar.X_VrWorldWorld.inverse().rotate_vector([0.5, -0.866, -0.3])
    step = None
    for k in range(25):
        step = vr.step(_user(k * 0.02, gaze_World))
    assert step.intent.object_id == "front"
    assert step.target.kind == IntentKind.NONE
    assert step.verdict.startswith("waiting: front: the wall's yaw 60.0 deg is 15.0 deg from the nearest sample")


def test_a_shift_a_standing_avatar_cannot_make_is_announced_not_served(ball_map):
    # The avatar stands 0.3 m before the front wall; the station puts that wall 5 cm beyond the
    # ball map (room x 1.05). A room shift of a few cm would bring the point in, but a shift is
    # made of the avatar's walk, and the hand is already on its way: the VR side must say so.
    vr = VrSide(load_scene(shipped_scene_path("test")), ball_map,
                AvatarConfig(station_in_world=Pose2(1.35, 0.0, math.pi)))
    vr.avatar.pose = Pose2(1.7, 0.0, 0.0)
    head = np.array([1.35, 0.0, 1.65])
    gaze = np.array([1.05, 0.0, 1.29]) - head
    step = None
    for k in range(15):
        t = k * 0.02
        palm = np.array([1.25 - 0.5 * t, -0.05, 1.25])
        step = vr.step(UserSample(t, head - BASE, palm - BASE, np.array([-0.5, 0.0, 0.0]), gaze / np.linalg.norm(gaze)))
    assert step.intent.kind == IntentKind.WALL and step.intent.object_id == "front"
    assert step.plan.servable and not step.plan.reachable_now  # a shift exists, yet none is possible now
    assert step.target.kind == IntentKind.NONE
    assert step.verdict.startswith("not served: front: the point needs a room shift"), step.verdict


def test_a_served_touch_stays_served_while_its_point_jumps_out_of_the_map(ball_map):
    # Served once, the target stays until the intent leaves the object: the board holds where it
    # was instead of leaving as the hand arrives (in the gym walk the predicted point jumped in and
    # out of the map during a reach: the NONEs in between drove the arm to a SAFE_STOP).
    vr = VrSide(load_scene(shipped_scene_path("test")), ball_map, AvatarConfig(station_in_world=STATION))
    vr.on_stick(StickCommand(1.0, 0.0, 0.0))
    _walk(vr, 3.0)
    vr.on_stick(StickCommand(0.0, 0.0, 0.0))
    served = _walk(vr, 0.5, t0=3.0).target
    assert served.kind == IntentKind.WALL
    # The eyes drop to a point of the wall 0.8 m lower, outside the ball map.
    step = _walk(vr, 0.3, gaze_World=(-1.0, 0.0, -2.6), t0=3.5)
    assert step.intent.object_id == "front" and not step.plan.reachable_now
    assert step.target == served and step.verdict == "serving front"
    # Once the intent leaves the wall and comes back there, the new point rules.
    _walk(vr, 0.6, gaze_World=(0.0, 1.0, 0.0), t0=3.8)
    step = _walk(vr, 0.5, gaze_World=(-1.0, 0.0, -2.6), t0=4.4)
    assert step.target.kind == IntentKind.NONE and step.verdict.startswith(("waiting", "not served"))


def test_a_served_door_does_not_move_in_the_base_frame(ball_map):
    # The controller renders the door about the hinge it was sent, and the user pushes the leaf
    # about the hinge they see: once a door target went out, the room must not turn or shift
    # under it (redirection) until the intent leaves the door. In the gym walk the room turned
    # while the hand was on the door, the hinge moved 0.4 m in the base frame, the hand pushed
    # 31 N instead of 12 N and the release SAFE_STOPped.
    scene = load_scene(shipped_scene_path("test"))
    vr = VrSide(scene, ball_map, AvatarConfig(station_in_world=STATION))
    # Facing the door 7 deg off its normal: the redirection has a turn to make, hidden in the
    # head's own turning (the gaze sweeps +-10 deg over the door).
    vr.avatar.pose = Pose2(0.95, 1.5 - 0.55, math.pi / 2 + math.radians(7.0))
    served = []
    for k in range(150):
        t = 0.02 * k
        a = math.radians(10.0 * math.sin(2.0 * math.pi * 0.7 * t))
        step = vr.step(_user(t, (-math.cos(a), math.sin(a), -0.3)))
        if step.target.kind == IntentKind.DOOR:
            served.append(step)
    assert len(served) > 100, "the door was not served"
    assert all(s.target.target_id == served[0].target.target_id for s in served)
    hinge_xy = np.array([s.target.hinge_point_m[:2] for s in served])
    np.testing.assert_allclose(hinge_xy, np.broadcast_to(hinge_xy[0], hinge_xy.shape), atol=1e-9)
    assert all(s.turn_rad == 0.0 and not np.any(s.shift_VrWorld_m) for s in served[1:])


def test_walking_toward_a_looked_at_wall_sends_the_board_where_it_will_stand(ball_map):
    # The avatar walks at the front wall (x = 2 m) looking at it: the target goes out while the head
    # is still more than reach_m (1 m) from the wall, at the point where the wall will stand once
    # the avatar stops stand_off_m (0.45 m) before it: room x = 1.15 - 0.45 = 0.70 m, not where it
    # stands now (beyond the robot). Without the walking cue, nothing yet.
    from hwall_py.vr.intent import IntentConfig

    scene = load_scene(shipped_scene_path("test"))
    for use_walk in (True, False):
        vr = VrSide(scene, ball_map, AvatarConfig(station_in_world=STATION),
                    intent_config=IntentConfig(use_walk=use_walk, stand_off_m=0.45))
        vr.on_stick(StickCommand(1.0, 0.0, 0.0))
        first = None
        for k in range(100):
            step = vr.step(_user(k * 0.02, (-1.0, 0.0, -0.3)))
            if step.target.kind != IntentKind.NONE:
                first = (vr.avatar.pose.x_m, step)
                break
        k += 1
        if not use_walk:
            assert first is None or first[0] > 1.0 - 1e-9  # the gaze alone: within reach_m only
            continue
        assert first is not None and first[0] < 0.9, first
        x, step = first
        assert step.target.object_id == "front" and step.intent.cue == "approach"
        assert step.target.contact_point_m[0] == pytest.approx(1.15 - 0.45, abs=0.01)
        # Braking (the stick released), the avatar's own stop: v^2 / (2 a) ahead, whatever stand_off_m says.
        while vr.avatar.pose.x_m < 0.8:
            step = vr.step(_user(k * 0.02, (-1.0, 0.0, -0.3)))
            k += 1
        vr.on_stick(StickCommand(0.0, 0.0, 0.0))
        step = vr.step(_user(k * 0.02, (-1.0, 0.0, -0.3)))
        v = vr.avatar.v_forward_mps
        x_stop = vr.avatar.pose.x_m + 0.5 * v * v / vr.avatar.config.max_accel_mps2
        assert v > 0.3 and step.target.object_id == "front"
        assert step.target.contact_point_m[0] == pytest.approx(1.15 - (2.0 - x_stop), abs=0.01)


def test_a_target_that_moved_less_than_the_deadband_is_not_sent_again(ball_map):
    # Standing before the front wall, the eyes wander by a few millimetres: the target sent stays,
    # so the board can come to rest; a look 5 cm away moves it.
    vr = VrSide(load_scene(shipped_scene_path("test")), ball_map, AvatarConfig(station_in_world=STATION),
                target_deadband_m=0.02)
    vr.avatar.pose = Pose2(1.7, 0.0, 0.0)
    first = _walk(vr, 0.5).target
    assert first.kind == IntentKind.WALL
    wander = _walk(vr, 0.3, gaze_World=(-1.0, 0.01, -0.3), t0=0.5).target  # the hit ~4 mm aside
    np.testing.assert_array_equal(wander.contact_point_m, first.contact_point_m)
    moved = _walk(vr, 0.3, gaze_World=(-1.0, 0.15, -0.3), t0=0.8).target  # ~5 cm aside
    assert moved.target_id == first.target_id
    assert float(np.linalg.norm(moved.contact_point_m - first.contact_point_m)) > 0.04


def test_a_door_target_is_one_the_controller_accepts_in_a_walk_whose_sample_was_chosen_off_the_shown_yaw():
    """The walk's door target (session 10: "door parameters invalid", the door never swung): the
    redirection chose the door's sample on the yaw without its injected turns, 7 deg of them toward
    one sample, then the natural yaw drifted past the middle to the next: the sample stood 15 deg
    from the door as shown, the published yaw was clamped to the middle (validateTarget passed it),
    and the hinge on the shown leaf lay 15.2 deg off the board's plane, where the controller's door
    is refused. One walk of the benchmark's population (seed 14, doors only, the 25th), written out:
    every door target it sends must pass the controller's own rules (hwall::control::validateTarget
    through _core, which judges the door's geometry at the sample) and its sample stay within half
    the sample gap plus the hysteresis of the door as shown."""
    import yaml

    from hwall_py.bridge.controller_rules import controller_validator
    from hwall_py.vr.walk_sim import Episode

    path = os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap")
    with open(os.path.join(ROOT, "launch_ros1", "config", "controller.yaml")) as f:
        validator = controller_validator(yaml.safe_load(f), path)
    reach_map = ReachabilityMap.load(path)
    scene = load_scene(shipped_scene_path("gym"))
    vr = VrSide(scene, reach_map)
    samples = np.asarray(reach_map.yaw_samples_rad)
    bound_deg = math.degrees(vr.redirector.half_gap_rad + vr.redirector.config.sample_hysteresis_rad)
    ep = Episode("door_north", IntentKind.DOOR, np.array([0.0, 6.196621560645021, 1.2862612355873961]),
                 np.array([1.0, 0.0]), Pose2(3.389371359524171, 5.300212177330536, -2.913384802262714),
                 0.359367748848544, True, 0.3665831739746478, 0.6052426043848244, None)
    doors, problems = [], []
    step = vr.step

    def checked(user):
        s = step(user)
        t = s.target
        if t.kind == IntentKind.DOOR:
            c, h = t.contact_point_m, t.hinge_point_m
            verdict = validator.validate(int(t.kind), t.wall_yaw_rad, t.sample_index, *c, *h, t.door_width_m,
                                         t.door_stiffness_n_per_m, t.door_damping_n_s_per_m)
            r = (c - h)[:2]
            n = np.array([math.cos(samples[t.sample_index]), math.sin(samples[t.sample_index])])
            off_deg = math.degrees(math.asin(min(1.0, abs(float(r @ n)) / float(np.hypot(*r)))))
            doors.append(off_deg)
            if verdict[0] != 0 or off_deg > bound_deg + 1e-6:
                problems.append((round(user.t_s, 2), round(off_deg, 2), verdict[2]))
        return s

    vr.step = checked
    out = run_episode(vr, ep, np.random.default_rng(471576291))
    assert out.served and doors
    assert not problems, problems[:3]
