"""Redirection (hwall_py/vr/redirection.py): snapping to the map's samples, the turn's rate
within the gain thresholds, translation toward the map, and servability, on an exact ball map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwall_py.maps import Grid1D, sphere_map
from hwall_py.maps.reachability import ReachabilityMap
from hwall_py.vr.avatar import Avatar, AvatarConfig, StickCommand
from hwall_py.vr.geometry import Pose2, wrap_angle
from hwall_py.vr.redirection import GainThresholds, RedirectionConfig, Redirector
from hwall_py.vr.scene import load_scene, shipped_scene_path

DT = 0.01
BASE = (0.0, 0.0, 0.84)


@pytest.fixture(scope="module")
def ball_map():
    # The arm's workspace as a ball of 0.45 m about (0.55, 0, 0.45) (base frame), 15 deg samples.
    contents = sphere_map((0.55, 0.0, 0.45), 0.45, np.radians(np.arange(-45.0, 46.0, 15.0)),
                          Grid1D(0.0, 0.02, 60), Grid1D(0.0, 0.02, 50))
    return ReachabilityMap.from_contents(contents)


@pytest.fixture
def scene():
    return load_scene(shipped_scene_path("test"))


def test_thresholds_are_steinickes():
    g = GainThresholds()
    assert g.turn_allowance_rad_s(+1, 0.5, 0.0) == pytest.approx(0.12)  # g_R up to 1.24
    assert g.turn_allowance_rad_s(-1, 0.5, 0.0) == pytest.approx(0.165)  # g_R down to 0.67
    assert g.turn_allowance_rad_s(+1, 0.0, 1.1) == pytest.approx(0.05)  # curvature radius 22 m
    assert g.turn_allowance_rad_s(+1, 0.0, 0.0) == 0.0  # a still user is never turned
    assert g.turn_allowance_rad_s(+1, 3.0, 0.0) == pytest.approx(math.radians(10.0))  # the cap
    assert g.turn_is_unnoticed(0.12, 0.5, 0.0) and not g.turn_is_unnoticed(0.13, 0.5, 0.0)


def _room(yaw_deg):
    # The room's yaw in vr_world; the room's origin where the station puts it.
    return Pose2(0.0, 0.0, math.radians(yaw_deg))


def test_plan_snaps_to_the_nearest_sample(ball_map):
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE))
    X = _room(0.0)
    # A face of vr_world yaw 190 deg in a room turned 180 deg: base yaw 10 deg, sample 15 deg.
    p_World = np.array([0.75, 0.0, 1.25])
    p_vr = X.apply(p_World)
    plan = red.plan(math.radians(10.0), p_vr, X, X.apply([1.3, 0.0]))
    assert math.degrees(plan.wall_yaw_base_rad) == pytest.approx(10.0)
    assert math.degrees(plan.sample_yaw_rad) == pytest.approx(15.0)
    assert math.degrees(plan.redirection_rad) == pytest.approx(5.0)
    assert plan.servable and plan.reachable_now
    np.testing.assert_allclose(plan.p_BaseContact_now_m, p_World - BASE, atol=1e-12)


def test_a_still_user_is_not_turned_a_turning_one_is_within_the_gain(ball_map, scene):
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE))
    avatar = Avatar(scene, AvatarConfig(station_in_world=Pose2(1.3, 0.0, math.pi)))
    face_yaw = wrap_angle(avatar.X_VrWorldWorld.yaw_rad + math.radians(20.0))  # base yaw 20 deg
    p_vr = avatar.X_VrWorldWorld.apply([0.75, 0.0, 1.25])
    pivot = np.array([avatar.pose.x_m, avatar.pose.y_m])
    plan = red.plan(face_yaw, p_vr, avatar.X_VrWorldWorld, pivot)
    assert red.step(avatar, plan, pivot, DT)[0] == 0.0
    # The user looks around, turning the head left and right (a sine of 30 deg/s, 1 s period) while
    # the avatar stands: the head's turn is real rotation that hides the injected one. The avatar
    # must turn by +5 deg (ccw): with a left turn by up to 24 %, against a right one by up to 33 %.
    applied = []
    for k in range(300):
        head_rate = math.radians(30.0) * math.sin(2.0 * math.pi * (k + 0.5) * DT)
        plan = red.plan(face_yaw, p_vr, avatar.X_VrWorldWorld, pivot)
        turn, _ = red.step(avatar, plan, pivot, DT, head_yaw_rate_rad_s=head_rate)
        applied.append(turn)
        assert red.thresholds.turn_is_unnoticed(turn / DT, head_rate, 0.0)
        assert abs(turn) <= (0.24 if head_rate > 0 else 0.33) * abs(head_rate) * DT + 1e-12
    plan = red.plan(face_yaw, p_vr, avatar.X_VrWorldWorld, pivot)
    assert abs(math.degrees(plan.redirection_rad)) < 0.1
    assert math.degrees(plan.sample_yaw_rad) == pytest.approx(15.0)
    assert math.degrees(sum(applied)) == pytest.approx(5.0, abs=0.1)
    assert any(a != 0.0 for a in applied)


def test_walking_turns_at_the_curvature_limit(ball_map, scene):
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE))
    avatar = Avatar(scene, AvatarConfig(), start=Pose2(-0.5, 0.0, 0.0))
    avatar.v_forward_mps = 1.1
    X = avatar.X_VrWorldWorld
    face_yaw = wrap_angle(X.yaw_rad + math.radians(-7.0))  # base yaw -7: to -15 is -8, to 0 is +7
    plan = red.plan(face_yaw, X.apply([0.75, 0.0, 1.25]), X, [avatar.pose.x_m, avatar.pose.y_m])
    assert math.degrees(plan.redirection_rad) == pytest.approx(7.0)
    turn, _ = red.step(avatar, plan, [avatar.pose.x_m, avatar.pose.y_m], DT)
    assert turn == pytest.approx(-1.1 / 22.0 * DT)


def test_a_point_outside_the_map_gets_a_room_shift(ball_map, scene):
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE, max_shift_m=0.3))
    X = _room(180.0)
    p_World = np.array([1.10, 0.0, 1.25])  # 0.55 m from the ball's centre: 10 cm outside
    p_vr = X.apply(p_World)
    plan = red.plan(X.yaw_rad, p_vr, X, X.apply([1.3, 0.0]))  # base yaw 0: a sample
    assert plan.redirection_rad == pytest.approx(0.0)
    assert not plan.reachable_now and plan.servable
    assert 0.09 < float(np.hypot(*plan.shift_World_m)) <= 0.3
    assert plan.shift_World_m[0] < 0.0  # toward the robot
    assert ball_map.reachable(0.0, plan.p_BaseContact_final_m.reshape(1, 3))[0]


def test_shift_is_realised_by_walking_within_the_translation_gain(ball_map, scene):
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE))
    station = Pose2(1.3, 0.0, math.pi)
    avatar = Avatar(scene, AvatarConfig(station_in_world=station), start=Pose2(-0.8, 0.0, 0.0))
    p_vr = np.array([1.2, 0.0, 1.25])  # 1.2 m ahead in vr_world: base x = 1.3 - 2.0 = ... far
    for _ in range(200):
        avatar.step(StickCommand(0.5, 0.0, 0.0), DT)
        pivot = [avatar.pose.x_m, avatar.pose.y_m]
        plan = red.plan(math.pi, p_vr, avatar.X_VrWorldWorld, pivot)
        before = np.array([avatar.pose.x_m, avatar.pose.y_m])
        _, shift = red.step(avatar, plan, pivot, DT)
        speed = math.hypot(avatar.v_forward_mps, avatar.v_strafe_mps)
        assert float(np.hypot(*shift)) <= 0.26 * speed * DT + 1e-12
    assert avatar.pose.x_m > -0.8 + 0.5 * 2.0 * 0.9  # walked, with some shift added


def test_unservable_when_no_shift_reaches_the_map(ball_map):
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE, max_shift_m=0.3))
    X = _room(180.0)
    plan = red.plan(X.yaw_rad, X.apply([2.0, 0.0, 1.25]), X, X.apply([2.3, 0.0]))
    assert not plan.servable and "no room shift within 0.3 m" in plan.reason


def test_the_sample_does_not_flip_about_the_middle_between_two_samples(ball_map):
    # A wall jittering +-0.6 deg about 7.5 deg, the middle between the samples 0 and 15: the
    # snapped sample (and with it the turn's sense and the board) must not flip with it.
    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE))
    X = _room(0.0)
    p_vr = X.apply([0.75, 0.0, 1.25])
    pivot = X.apply([1.3, 0.0])
    samples = [red.plan(math.radians(7.5 + (0.6 if k % 2 else -0.6)), p_vr, X, pivot, object_id="front").sample_index
               for k in range(20)]
    assert samples == [samples[0]] * 20 and math.degrees(ball_map.yaw_samples_rad[samples[0]]) == pytest.approx(0.0)
    # Past the band (1 deg beyond the middle) it does change, and then holds the new one.
    assert red.plan(math.radians(9.5), p_vr, X, pivot, object_id="front").sample_index == samples[0] + 1
    assert red.plan(math.radians(6.9), p_vr, X, pivot, object_id="front").sample_index == samples[0] + 1
    # Another face starts from its own nearest sample.
    assert red.plan(math.radians(6.9), p_vr, X, pivot, object_id="other").sample_index == samples[0]


def test_a_turn_while_walking_keeps_the_points_bearing_so_steering_does_not_undo_it(ball_map, scene):
    # Turned about the head, the contact point swings aside by the turn and a user who steers the
    # stick toward it turns the avatar back (the last session's gap: the net injected turn was
    # twice the snap). Turned about the point while the avatar walks, its bearing from the avatar
    # and its place in the room stay; the head's sideways move stays within the translation gain.
    from hwall_py.vr.redirection import pivot_for

    red = Redirector(ball_map, RedirectionConfig(base_in_world_m=BASE))
    avatar = Avatar(scene, AvatarConfig(), start=Pose2(-0.5, 0.0, 0.0))
    avatar.v_forward_mps = 1.1
    X = avatar.X_VrWorldWorld
    p_vr = X.apply([0.75, 0.1, 1.25])
    face_yaw = wrap_angle(X.yaw_rad + math.radians(-7.0))

    def bearing():
        return wrap_angle(math.atan2(p_vr[1] - avatar.pose.y_m, p_vr[0] - avatar.pose.x_m) - avatar.pose.yaw_rad)

    before, head = bearing(), np.array([avatar.pose.x_m, avatar.pose.y_m])
    pivot = pivot_for(avatar, head, p_vr)
    plan = red.plan(face_yaw, p_vr, X, pivot, object_id="front")
    turn, _ = red.step(avatar, plan, pivot, DT, head_VrWorld_xy=head)
    assert turn == pytest.approx(-1.1 / 22.0 * DT)  # the curvature allowance, as about the head
    assert bearing() == pytest.approx(before, abs=1e-12)
    np.testing.assert_allclose(avatar.X_VrWorldWorld.inverse().apply(p_vr), X.inverse().apply(p_vr), atol=1e-12)
    sideways = float(np.hypot(avatar.pose.x_m - head[0], avatar.pose.y_m - head[1]))
    assert 0.0 < sideways <= 0.26 * 1.1 * DT
    # Standing, the turn is about the head (no sideways move at all).
    avatar.v_forward_mps = 0.0
    np.testing.assert_allclose(pivot_for(avatar, [avatar.pose.x_m, avatar.pose.y_m], p_vr),
                               [avatar.pose.x_m, avatar.pose.y_m])
