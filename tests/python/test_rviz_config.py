"""launch_ros1/rviz/hwall.rviz parses, and names what the rig and the nodes provide; the map
slice the markers node draws (hwall_py.viz.map_slice). RViz itself loads the file in the
rostest tests/ros/rviz.test (headless, under xvfb-run)."""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from hwall_py.maps.reachability import ReachabilityMap
from hwall_py.viz.map_slice import plane_slice

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RVIZ = os.path.join(ROOT, "launch_ros1", "rviz", "hwall.rviz")
URDF = os.path.join(ROOT, "description", "hwall_rig.urdf")
MARKERS_NODE = os.path.join(ROOT, "scripts", "hwall_rviz_markers")
MAP = os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap")


def displays():
    with open(RVIZ) as f:
        config = yaml.safe_load(f)
    return config, {d["Class"]: d for d in config["Visualization Manager"]["Displays"]}


def test_config_names_what_exists():
    config, by_class = displays()
    links = {link.get("name") for link in ET.parse(URDF).getroot().iter("link")}
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] in links
    assert manager["Views"]["Current"]["Target Frame"] in links
    assert by_class["rviz/Grid"]["Reference Frame"] in links
    assert {"rviz/RobotModel", "rviz/TF", "rviz/MarkerArray", "rviz/PointCloud2"} <= set(by_class)
    assert by_class["rviz/RobotModel"]["Robot Description"] == "robot_description"
    for frame in by_class["rviz/TF"]["Frames"]:
        assert frame == "All Enabled" or frame in links, frame
    marker_topics = {d["Marker Topic"] for d in manager["Displays"] if d["Class"] == "rviz/MarkerArray"}
    with open(MARKERS_NODE) as f:
        published = set(re.findall(r'rospy\.Publisher\("([^"]+)", MarkerArray', f.read()))
    assert published == {"/hwall/viz/markers"} and published <= marker_topics
    assert "/hwall/markers" in marker_topics  # the map node's (cpp/nodes/map_node.cpp)
    assert by_class["rviz/PointCloud2"]["Topic"] == "/camera/depth/points"  # docs/architecture.md topics


def test_launch_has_rviz_argument():
    root = ET.parse(os.path.join(ROOT, "launch_ros1", "session.launch")).getroot()
    args = {a.get("name"): a.get("default") for a in root.iter("arg")}
    assert args["rviz"] == "false"
    nodes = {n.get("type"): n for n in root.iter("node")}
    assert "$(arg rviz)" in nodes["rviz"].get("if") and "hwall.rviz" in nodes["rviz"].get("args")
    assert nodes["hwall_rviz_markers"].get("if") == "$(arg rviz)"
    params = {p.get("name") for p in root.iter("param")}
    assert "robot_description" in params


def test_map_slice_is_the_lookups_answer():
    m = ReachabilityMap.load(MAP)
    home_panel = np.array([0.804727149, 0.0, 0.486727149])
    sl = plane_slice(m, math.radians(2.0), home_panel, step_m=0.05)
    n = np.array([1.0, 0.0, 0.0])  # snapped to the 0 deg sample
    assert sl.sample_index == 3 and sl.d_m == pytest.approx(home_panel[0])
    assert np.allclose(sl.points_m @ n, sl.d_m)
    assert np.array_equal(sl.reachable, m.reachable(0.0, sl.points_m))
    assert 0 < sl.reachable.sum() < len(sl.reachable)
    # The home panel's neighbour on the grid is reachable (boundary distance there ~0.5 m).
    nearest = np.argmin(np.linalg.norm(sl.points_m - home_panel, axis=1))
    assert sl.reachable[nearest]
    # A plane beyond the map's grid has no reachable point.
    assert plane_slice(m, 0.0, (1.5, 0.0, 0.5), step_m=0.05).reachable.sum() == 0
    with pytest.raises(ValueError, match="step_m"):
        plane_slice(m, 0.0, home_panel, step_m=0.0)
