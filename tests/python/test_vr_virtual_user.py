"""The virtual user (hwall_py/vr/virtual_user.py), its tour files (tour.py) and its per-touch
figures (touch_log.py), without ROS."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from hwall_py.vr.geometry import Pose2
from hwall_py.vr.scene import load_scene, shipped_scene_path
from hwall_py.vr.touch_log import TouchLog, format_table
from hwall_py.vr.tour import TourError, load_tour, parse_tour
from hwall_py.vr.virtual_user import REACH_INTO_M, VirtualUser

STATION = Pose2(1.15, 0.0, math.pi)


@pytest.fixture
def scene():
    return load_scene(shipped_scene_path("test"))


def _tour(scene, **touch):
    t = {"object": "front", "at_m": [2.0, 0.1, 1.25], "push_N": 20}
    t.update(touch)
    return parse_tour({"scene": "test", "reaction_s": 0.25, "touches": [t]}, scene, "t.yaml")


def test_the_shipped_gym_tour_loads():
    scene = load_scene(shipped_scene_path("gym"))
    tour = load_tour(shipped_scene_path("gym").replace("scenes", "tours"), scene)
    assert len(tour.touches) >= 4 and any(t.is_door for t in tour.touches)


@pytest.mark.parametrize("change, words", [
    ({"colour": 1}, "unknown key 'colour'"),
    ({"object": "mirror"}, "'mirror' is no wall or door"),
    ({"at_m": [1.5, 0.0, 1.25]}, "from front's face"),
    ({"at_m": [2.0, 0.0, 0.2]}, "outside 0.8-1.7 m"),
    ({"push_N": 500}, "outside [0, 60]"),
    ({"sweep_deg": 20}, "sweep_deg/door_s are for doors"),
    ({"object": "door", "at_m": [0.9, 1.5, 1.2]}, "missing for a door"),
])
def test_bad_tours_are_refused_with_the_key(scene, change, words):
    with pytest.raises(TourError, match=re.escape(words)):
        _tour(scene, **change)
    with pytest.raises(TourError, match="the VR side runs 'test'"):
        parse_tour({"scene": "gym", "touches": [{"object": "front", "at_m": [2, 0, 1.2], "push_N": 1}]}, scene)


def test_a_missing_or_broken_tour_file_is_refused_with_the_fix(scene, tmp_path):
    with pytest.raises(TourError, match="no such tour file; give a path to tours/"):
        load_tour(tmp_path / "nope.yaml", scene)
    broken = tmp_path / "broken.yaml"
    broken.write_text("scene: test\ntouches: [\n")
    with pytest.raises(TourError, match="(?s)not valid YAML .*fix the syntax"):
        load_tour(broken, scene)


def _goal(command):
    m = re.search(r"reach: \{to: \[([^\]]+)\]", command)
    return None if m is None else np.array([float(v) for v in m.group(1).split(",")])


def test_walks_stops_reaches_where_the_wall_is_displayed_and_reacts_late_to_a_turn(scene):
    tour = _tour(scene)
    user = VirtualUser(scene, tour, STATION)
    X = scene.avatar_start.compose(STATION.inverse())
    user.view.add(0.0, X)
    out = user.step(0.0)
    assert out.phase == "walk" and out.stick[0] == 1.0 and any(c.startswith("{look:") for c in out.commands)
    # The avatar arrives 0.45 m before the wall (x 1.55) and stands: settle, then reach.
    X = Pose2(1.55, 0.1, 0.0).compose(STATION.inverse())
    reach = None
    t = 0.02
    while reach is None and t < 3.0:
        user.view.add(t, X)
        out = user.step(t)
        reach = next((c for c in out.commands if c.startswith("{reach:")), None)
        t += 0.02
    assert out.phase == "reach" and out.stick == (0.0, 0.0, 0.0)
    expected = X.inverse().apply([2.0 + REACH_INTO_M, 0.1, 1.25])  # in the room, 3 cm into the wall
    np.testing.assert_allclose(_goal(reach), expected, atol=1e-4)
    # The VR side turns the avatar by 3 deg about the head: the user sees it only 0.25 s later.
    X_turned = X.turned_about([1.55, 0.1], math.radians(3.0))
    t_turn = t
    corrections = []
    for k in range(20):
        now = t_turn + 0.02 * k
        user.view.add(now, X_turned)
        for c in user.step(now).commands:
            assert not c.startswith("{look:")  # a look would cut the reach short (one action at a time)
            if c.startswith("{reach:"):
                corrections.append((now, _goal(c)))
    assert corrections and corrections[0][0] >= t_turn + 0.25 - 1e-9
    np.testing.assert_allclose(corrections[0][1], X_turned.inverse().apply([2.0 + REACH_INTO_M, 0.1, 1.25]),
                               atol=1e-4)


def test_touch_figures_from_the_events():
    log = TouchLog()
    log.on_phase(0.0, 0, "front", "walk")
    log.on_injected(0.0, 0.0)
    log.on_verdict(1.0, "waiting: front: outside the map")
    log.on_verdict(1.5, "serving front")
    log.on_injected(1.9, math.radians(4.0))
    log.on_phase(2.0, 0, "front", "reach")
    log.on_status(2.5, 1, 1, False, math.radians(0.5))
    log.on_truth(2.79, False)
    log.on_truth(2.8, True)
    log.on_status(2.85, 1, 2, True, math.radians(0.5))
    log.on_phase(3.0, 0, "front", "push")
    log.on_phase(4.0, 0, "front", "release")
    log.on_phase(4.5, 0, "front", "lower")
    log.on_phase(5.0, 1, "door", "walk", is_door=True)
    log.on_verdict(5.5, "not served: door: no room shift within 0.3 m")
    log.on_phase(6.0, 1, "door", "reach")
    log.on_phase(7.0, 1, "door", "push")
    log.on_phase(9.0, 1, "door", "release")
    log.on_phase(9.5, 1, "door", "lower")
    log.on_phase(10.0, -1, "-", "done")
    log.on_phase(11.0, 2, "east", "walk")
    log.on_phase(12.0, 2, "east", "reach")
    log.on_status(12.5, 3, 2, True, 0.0)  # the controller's estimate says contact; the hand never came
    log.on_phase(13.0, 2, "east", "lower")
    a, b, c = log.figures()
    assert not c.served and math.isnan(c.contact_s)
    # A door held like a wall (HOLD, not DOOR) is not served.
    log.on_phase(14.0, 3, "door", "walk", is_door=True)
    log.on_phase(15.0, 3, "door", "reach")
    log.on_truth(15.4, False)
    log.on_truth(15.5, True)
    log.on_status(15.6, 4, 2, True, 0.0)
    log.on_phase(16.0, 3, "door", "lower")
    assert not log.figures()[3].served
    assert a.served and not a.announced and a.contact_s == 2.8
    assert a.intent_lead_s == pytest.approx(1.3) and a.redirection_deg == pytest.approx(4.0)
    assert a.residual_deg == pytest.approx(0.5)
    assert not b.served and b.announced and math.isnan(b.contact_s) and b.intent_lead_s == 0.0


def test_a_late_batch_of_transforms_is_not_a_sprint(scene):
    # A busy VR node sends its transforms late and in a batch: the user must judge the avatar's
    # speed by their stamps, not by when they arrive (a sudden "sprint" would make it brake at once).
    user = VirtualUser(scene, _tour(scene), STATION)
    X0 = scene.avatar_start.compose(STATION.inverse())
    user.view.add(0.0, X0)
    for k in range(5):
        user.step(0.3 + 0.02 * k)
    # 0.5 s of walking at 1 m/s arrives at once.
    for k in range(1, 26):
        user.view.add(0.02 * k, Pose2(X0.x_m + 0.02 * k, X0.y_m, X0.yaw_rad))
    out = user.step(0.4)
    assert out.phase == "walk" and user._speed_mps == pytest.approx(1.0, abs=0.05)


def test_board_in_place_first_and_the_contact_speeds():
    log = TouchLog()
    log.on_phase(0.0, 0, "front", "walk")
    log.on_verdict(0.5, "serving front")
    log.on_status(0.6, 1, 1, False, 0.0, False, 0.30)  # the board on its way
    log.on_status(1.2, 1, 1, False, 0.0, True, 0.001)  # in place from 1.2 s
    log.on_phase(1.5, 0, "front", "reach")
    log.on_status(1.8, 1, 1, False, 0.0, True, 0.002)
    for k in range(11):  # the palm at 0.4 m/s along x up to the contact at 2.0 s
        t = 1.9 + 0.01 * k
        log.on_truth(t, k == 10, (0.4 * t, 0.0, 1.0))
    log.on_status(2.05, 1, 2, True, 0.0, True, 0.0)
    log.on_phase(3.0, 0, "front", "release")
    log.on_truth(3.2, False, (0.7, 0.0, 1.0))
    log.on_phase(3.5, 0, "front", "lower")
    # The second touch: the board still moving when the hand lands.
    log.on_phase(4.0, 1, "east", "walk")
    log.on_verdict(4.5, "serving east")
    log.on_phase(5.0, 1, "east", "reach")
    log.on_status(5.4, 2, 1, False, 0.0, True, 0.0)  # arrived, then its goal moved on
    log.on_status(5.7, 2, 1, False, 0.0, False, 0.12)
    log.on_truth(5.8, True, (0.0, 0.0, 1.0))
    log.on_status(5.85, 2, 2, True, 0.0, False, 0.05)
    log.on_phase(6.5, 1, "east", "lower")
    a, b = log.figures()
    assert a.served and a.board_first and a.board_lead_s == pytest.approx(0.8)
    assert a.hand_mps == pytest.approx(0.4, rel=1e-6) and a.board_mps == pytest.approx(0.002)
    assert b.served and not b.board_first and b.board_lead_s == 0.0 and b.board_mps == pytest.approx(0.12)
    assert math.isnan(b.hand_mps)  # one truth sample: no speed
    assert "board first" in format_table([a, b])


def test_the_user_brakes_for_where_the_avatar_is_by_now(scene):
    # The avatar walks at 1.2 m/s toward the front wall (x = 2 m); the user sees it 0.25 s late and
    # brakes when the avatar, as it is by now (0.3 m further than seen), is stop_m plus the braking
    # distance before the face: seen 0.45 + 0.36 + 0.3 m.
    user = VirtualUser(scene, _tour(scene), STATION)
    v, dt = 1.2, 0.02
    seen_x = None
    for k in range(200):
        t = k * dt
        avatar = Pose2(-1.0 + v * t, 0.1, 0.0)  # at the point's y, facing it
        user.view.add(t, avatar.compose(STATION.inverse()))
        out = user.step(t)
        if out.phase == "settle":
            seen_x = -1.0 + v * (t - 0.25)
            break
    assert seen_x is not None
    assert 2.0 - seen_x == pytest.approx(0.45 + v * v / (2 * 2.0) + v * 0.25, abs=v * dt + 1e-6)
