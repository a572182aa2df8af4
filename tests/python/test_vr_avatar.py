"""The avatar (hwall_py/vr/avatar.py): joystick mapping, rate limits, walls, doors, the room frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwall_py.vr.avatar import Avatar, AvatarConfig, StickCommand, command_from_joy
from hwall_py.vr.geometry import Pose2
from hwall_py.vr.scene import load_scene, shipped_scene_path

DT = 0.02


@pytest.fixture
def scene():
    return load_scene(shipped_scene_path("test"))


def _run(avatar, command, seconds, doors={}):
    for _ in range(int(round(seconds / DT))):
        avatar.step(command, DT, doors)


def test_joy_mapping_dead_zone_scale_and_buttons():
    cfg = AvatarConfig(axis_forward=1, axis_strafe=0, axis_turn=3, button_turn_left=0, button_turn_right=1,
                       scale_strafe=-1.0, dead_zone=0.1)
    cmd = command_from_joy(cfg, [0.5, 0.05, 0.0, -0.55], [0, 0])
    assert cmd.forward == pytest.approx(0.0) and cmd.strafe == pytest.approx(-0.4 / 0.9)
    assert cmd.turn == pytest.approx(-0.5)
    assert command_from_joy(cfg, [0, 0, 0, 0], [1, 0]).turn == pytest.approx(1.0)
    with pytest.raises(ValueError, match="axis_turn is axis 3"):
        command_from_joy(cfg, [0.0, 0.0], [0, 0])


def test_walk_is_rate_limited_and_capped(scene):
    cfg = AvatarConfig(max_speed_mps=1.0, max_accel_mps2=2.0)
    avatar = Avatar(scene, cfg)
    avatar.step(StickCommand(1.0, 0.0, 0.0), DT)
    assert avatar.v_forward_mps == pytest.approx(2.0 * DT)
    _run(avatar, StickCommand(1.0, 1.0, 0.0), 0.3)
    assert math.hypot(avatar.v_forward_mps, avatar.v_strafe_mps) <= 1.0 + 1e-12


def test_turn_is_rate_limited(scene):
    cfg = AvatarConfig(max_turn_rate_rad_s=math.radians(60), max_turn_accel_rad_s2=math.radians(240))
    avatar = Avatar(scene, cfg)
    _run(avatar, StickCommand(0.0, 0.0, 1.0), 1.0)
    # 0.25 s ramp to 60 deg/s, then 0.75 s at full rate: 7.5 + 45 deg.
    assert math.degrees(avatar.pose.yaw_rad) == pytest.approx(52.5, abs=1.3)


def test_blocked_by_the_front_wall_at_body_radius(scene):
    avatar = Avatar(scene, AvatarConfig(body_radius_m=0.3))
    _run(avatar, StickCommand(1.0, 0.0, 0.0), 4.0)
    assert avatar.blocked
    assert avatar.pose.x_m == pytest.approx(2.0 - 0.3, abs=0.01)
    assert avatar.pose.x_m <= 2.0 - 0.3 + 1e-9


def test_slides_along_a_wall(scene):
    avatar = Avatar(scene, AvatarConfig(body_radius_m=0.3), start=Pose2(1.6, -0.5, math.radians(45)))
    _run(avatar, StickCommand(1.0, 0.0, 0.0), 0.6)
    assert avatar.pose.x_m <= 1.7 + 1e-9
    assert avatar.pose.y_m > -0.5 + 0.2  # it kept moving along the wall


def test_shut_door_blocks_open_door_passes(scene):
    start = Pose2(0.95, 0.8, math.radians(90))  # in front of the door's middle, facing it
    shut = Avatar(scene, AvatarConfig(body_radius_m=0.3), start=start)
    _run(shut, StickCommand(1.0, 0.0, 0.0), 2.0, {"door": 0.0})
    assert shut.pose.y_m <= 1.5 - 0.3 + 1e-9
    open_ = Avatar(scene, AvatarConfig(body_radius_m=0.3), start=start)
    _run(open_, StickCommand(1.0, 0.0, 0.0), 2.0, {"door": math.radians(90)})
    assert open_.pose.y_m > 1.5 + 0.3  # through the doorway


def test_pillar_blocks(scene):
    avatar = Avatar(scene, AvatarConfig(body_radius_m=0.3), start=Pose2(0.5, 0.0, -math.pi / 2))
    _run(avatar, StickCommand(1.0, 0.0, 0.0), 2.0)
    assert avatar.pose.y_m >= -0.8 + 0.15 + 0.3 - 1e-9


def test_room_rides_with_the_avatar(scene):
    station = Pose2(1.3, 0.0, math.pi)
    avatar = Avatar(scene, AvatarConfig(station_in_world=station), start=Pose2(0.4, 0.2, 0.3))
    X = avatar.X_VrWorldWorld
    # The station (where the user stands in the room) is the avatar in vr_world.
    np.testing.assert_allclose(X.apply([1.3, 0.0]), [0.4, 0.2], atol=1e-12)
    # In the room the user faces -x (the robot); in vr_world that is the avatar's heading.
    heading = X.rotate_vector([-1.0, 0.0])
    np.testing.assert_allclose(heading, [math.cos(0.3), math.sin(0.3)], atol=1e-12)


def test_turn_about_the_head_keeps_the_head_in_place(scene):
    avatar = Avatar(scene, AvatarConfig())
    head_World = np.array([1.1, 0.2, 1.6])
    head_before = avatar.X_VrWorldWorld.apply(head_World)
    avatar.turn_about(head_before[:2], math.radians(5))
    np.testing.assert_allclose(avatar.X_VrWorldWorld.apply(head_World), head_before, atol=1e-12)
    assert avatar.pose.yaw_rad == pytest.approx(math.radians(5))
