"""Touch intent (hwall_py/vr/intent.py) on the test scene: gaze dwell and reach, palm
extrapolation, their combination, occlusion, doors' push side, latching and hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwall_py.vr.intent import IntentConfig, IntentKind, TouchIntent
from hwall_py.vr.scene import load_scene, shipped_scene_path

DT = 0.02
STILL = np.zeros(3)


@pytest.fixture
def scene():
    return load_scene(shipped_scene_path("test"))


def _look(intent, head, at, palm, v=STILL, seconds=0.3, t0=0.0, doors={}):
    gaze = np.asarray(at, float) - np.asarray(head, float)
    out = None
    for k in range(int(round(seconds / DT)) + 1):
        out = intent.update(t0 + k * DT, head, gaze, palm, v, doors)
    return out


def test_gaze_names_the_wall_after_the_dwell_within_reach(scene):
    intent = TouchIntent(scene, IntentConfig(gaze_dwell_s=0.2, reach_m=1.0))
    head, at, palm = [1.2, 0.0, 1.6], [2.0, 0.1, 1.3], [1.4, -0.2, 1.0]
    first = intent.update(0.0, head, np.subtract(at, head), palm, STILL)
    assert first.kind == IntentKind.NONE and first.approach.object_id == "front"
    out = _look(intent, head, at, palm, seconds=0.25, t0=DT)
    assert out.kind == IntentKind.WALL and out.object_id == "front" and out.cue == "gaze"
    np.testing.assert_allclose(out.p_VrWorldContact_m, at, atol=1e-9)
    assert out.face.yaw_rad == pytest.approx(math.pi)  # the face toward the user


def test_far_gaze_is_only_an_approach(scene):
    intent = TouchIntent(scene, IntentConfig(reach_m=1.0, approach_m=5.0))
    out = _look(intent, [0.0, 0.0, 1.6], [2.0, 0.0, 1.3], [0.2, -0.2, 1.0])
    assert out.kind == IntentKind.NONE and out.approach is not None and out.approach.object_id == "front"


def test_a_sweeping_gaze_names_nothing(scene):
    intent = TouchIntent(scene, IntentConfig(gaze_dwell_s=0.2))
    head = np.array([1.0, -0.6, 1.6])
    targets = [[2.0, -0.6, 1.3], [1.2, -1.5, 1.3]]  # front and right wall in turn
    for k in range(20):
        out = intent.update(k * DT, head, np.subtract(targets[(k // 3) % 2], head), [1.1, -0.8, 1.0], STILL)
        assert out.kind == IntentKind.NONE


def test_palm_extrapolation_alone(scene):
    intent = TouchIntent(scene, IntentConfig(use_gaze=False))
    palm, v = np.array([1.4, 0.3, 1.2]), np.array([0.6, 0.0, 0.05])
    out = intent.update(0.0, [1.1, 0.3, 1.6], None, palm, v)
    assert out.kind == IntentKind.WALL and out.object_id == "front" and out.cue == "palm"
    assert out.time_to_contact_s == pytest.approx(1.0)
    np.testing.assert_allclose(out.p_VrWorldContact_m, [2.0, 0.3, 1.25], atol=1e-9)


def test_a_slow_hand_is_no_reach(scene):
    intent = TouchIntent(scene, IntentConfig(use_gaze=False, min_approach_speed_mps=0.15))
    out = intent.update(0.0, [1.1, 0.3, 1.6], None, [1.4, 0.3, 1.2], [0.1, 0.0, 0.0])
    assert out.kind == IntentKind.NONE


def test_a_committed_hand_overrides_the_gaze(scene):
    intent = TouchIntent(scene, IntentConfig(palm_commit_s=0.4))
    head, palm = np.array([1.2, -0.9, 1.6]), np.array([1.2, -1.1, 1.2])
    _look(intent, head, [2.0, -0.9, 1.3], palm)  # eyes on the front wall
    out = intent.update(1.0, head, np.subtract([2.0, -0.9, 1.3], head), palm, [0.0, -1.0, 0.0])
    assert out.object_id == "right" and out.cue == "palm"  # the hand goes to the right wall in 0.4 s


def test_the_hand_headed_elsewhere_on_the_gazed_wall_moves_the_point(scene):
    intent = TouchIntent(scene, IntentConfig(gaze_agreement_m=0.1, palm_commit_s=0.1))
    head, at = np.array([1.2, 0.0, 1.6]), np.array([2.0, 0.0, 1.3])
    _look(intent, head, at, [1.4, 0.0, 1.0])
    out = intent.update(1.0, head, at - head, [1.4, 0.4, 1.2], [0.6, 0.0, 0.0])  # ttc 1 s, 0.4 m to the left
    assert out.object_id == "front" and out.cue == "palm"
    np.testing.assert_allclose(out.p_VrWorldContact_m, [2.0, 0.4, 1.2], atol=1e-9)


def test_the_pillar_occludes_the_gaze(scene):
    intent = TouchIntent(scene, IntentConfig(reach_m=2.0))
    head = np.array([0.5, 0.0, 1.6])
    out = _look(intent, head, [0.5, -1.5, 1.6], [0.6, 0.0, 1.0])  # through the pillar at (0.5, -0.8)
    assert out.kind == IntentKind.NONE and out.approach is None


def test_the_mirror_is_not_touchable_and_hides_the_wall(scene):
    intent = TouchIntent(scene, IntentConfig(reach_m=1.5))
    out = _look(intent, [-0.3, 0.0, 1.6], [-1.0, 0.0, 1.5], [-0.3, -0.2, 1.0])
    assert out.kind == IntentKind.NONE


def test_door_from_its_push_side_only(scene):
    inside = TouchIntent(scene, IntentConfig())
    out = _look(inside, [0.95, 0.8, 1.6], [0.95, 1.5, 1.3], [0.9, 0.9, 1.0])
    assert out.kind == IntentKind.DOOR and out.object_id == "door"
    outside = TouchIntent(scene, IntentConfig())
    out = _look(outside, [0.95, 2.2, 1.6], [0.95, 1.5, 1.3], [0.9, 2.1, 1.0])
    assert out.kind == IntentKind.NONE


def test_door_point_stays_inside_the_leaf(scene):
    intent = TouchIntent(scene, IntentConfig(leaf_margin_m=0.1))
    out = _look(intent, [0.55, 0.8, 1.6], [0.52, 1.5, 1.3], [0.6, 0.9, 1.0])  # looks next to the hinge
    assert out.kind == IntentKind.DOOR
    assert out.p_VrWorldContact_m[0] == pytest.approx(0.6)


def test_latched_near_the_face_and_kept_while_pushing(scene):
    intent = TouchIntent(scene, IntentConfig(latch_distance_m=0.02, unlatch_distance_m=0.06))
    head, at = np.array([1.4, 0.0, 1.6]), np.array([2.0, 0.0, 1.3])
    _look(intent, head, at, [1.5, 0.0, 1.2])
    out = intent.update(1.0, head, at - head, [1.99, 0.02, 1.3], [0.1, 0.0, 0.0])
    assert out.cue == "latched"
    latched = out.p_VrWorldContact_m.copy()
    out = intent.update(1.02, head, [0.0, 1.0, 0.0], [2.03, 0.1, 1.3], [0.0, 0.0, 0.0])  # through, eyes away
    assert out.object_id == "front" and out.cue == "latched"
    np.testing.assert_allclose(out.p_VrWorldContact_m, latched)
    out = intent.update(1.04, head, at - head, [1.9, 0.1, 1.3], [-0.5, 0.0, 0.0])  # back 10 cm: unlatched
    assert out.cue != "latched"


def test_held_briefly_then_none(scene):
    intent = TouchIntent(scene, IntentConfig(hold_s=0.3))
    head, at = np.array([1.2, 0.0, 1.6]), np.array([2.0, 0.0, 1.3])
    _look(intent, head, at, [1.4, 0.0, 1.0], seconds=0.3)
    away = np.array([-1.0, 0.0, 0.0])  # looks at the back wall, 2.2 m away: no touch there
    assert intent.update(0.5, head, away, [1.4, 0.0, 1.0], STILL).object_id == "front"
    assert intent.update(0.7, head, away, [1.4, 0.0, 1.0], STILL).kind == IntentKind.NONE
