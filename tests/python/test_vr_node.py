"""hwall_vr_node's own pieces that need no ROS master (the node itself: tests/ros/vr_node.test)."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np

from hwall_py.vr.node import gaze_from_quaternion

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))


def test_gaze_is_the_head_frames_x_axis():
    np.testing.assert_allclose(gaze_from_quaternion(1.0, 0.0, 0.0, 0.0), [1.0, 0.0, 0.0], atol=1e-12)
    h = math.sqrt(0.5)
    np.testing.assert_allclose(gaze_from_quaternion(h, 0.0, 0.0, h), [0.0, 1.0, 0.0], atol=1e-12)  # yaw 90 deg
    # Pitched down 30 deg (about +y): x axis tips toward -z.
    a = math.radians(30.0)
    np.testing.assert_allclose(gaze_from_quaternion(math.cos(a / 2), 0.0, math.sin(a / 2), 0.0),
                               [math.cos(a), 0.0, -math.sin(a)], atol=1e-12)
    assert gaze_from_quaternion(0.0, 0.0, 0.0, 0.0) is None


def test_session_launch_keeps_the_scripted_targets_by_default():
    launch = ET.parse(os.path.join(ROOT, "launch_ros1", "session.launch")).getroot()
    args = {a.get("name"): a.get("default") for a in launch.findall("arg")}
    assert args["targets"] == "script"
    nodes = {n.get("type"): n.get("if") for n in launch.findall("node")}
    assert nodes["hwall_target_source_node"] == "$(eval targets == 'script')"
    assert nodes["hwall_vr_node"] == "$(eval targets == 'vr')"
    assert os.access(os.path.join(ROOT, "scripts", "hwall_vr_node"), os.X_OK)
