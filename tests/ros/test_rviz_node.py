#!/usr/bin/python3
"""rostest: RViz with launch_ros1/rviz/hwall.rviz under a virtual X server, and the markers node.

- rviz starts on the configuration and subscribes to every enabled display's topic
  (/hwall/viz/markers, /camera/depth/points, /tf, /tf_static), and is still running when the
  test ends (a configuration it cannot read would leave it without those subscriptions);
- hwall_rviz_markers, given a static-wall target and a status, publishes the wall, the contact
  point and the reachable slice of its plane (points on the plane), and the board reference.
Xvfb and rviz are this test's own processes, ended by their ids.
"""
import os
import subprocess
import tempfile
import threading
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import Point

from hwall.msg import HapticStatus, HapticTarget
from visualization_msgs.msg import MarkerArray

WAIT_S = 60.0
CONTACT_M = (0.804727149, 0.0, 0.486727149)


def subscriptions(node_prefix):
    _, subscribers, _ = rosgraph.Master("/test_rviz").getSystemState()
    return {topic for topic, nodes in subscribers if any(n.startswith(node_prefix) for n in nodes)}


class RvizTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_rviz")
        cls.lock = threading.Lock()
        cls.markers = []
        rospy.Subscriber("/hwall/viz/markers", MarkerArray, cls.on_markers, queue_size=100)
        cls.log = tempfile.NamedTemporaryFile(prefix="rviz-", suffix=".log", delete=False,
                                              dir=os.environ.get("ROS_LOG_DIR"))
        display = next(n for n in range(140, 400) if not os.path.exists(f"/tmp/.X{n}-lock"))
        cls.xvfb = subprocess.Popen(["Xvfb", f":{display}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                                    stdout=cls.log, stderr=cls.log)
        deadline = time.monotonic() + WAIT_S
        while not os.path.exists(f"/tmp/.X11-unix/X{display}") and time.monotonic() < deadline:
            if cls.xvfb.poll() is not None:
                raise RuntimeError(f"Xvfb :{display} ended at start (see {cls.log.name})")
            time.sleep(0.05)
        env = dict(os.environ, DISPLAY=f":{display}")
        cls.rviz = subprocess.Popen(["rviz", "-d", rospy.get_param("~config"), "__name:=rviz"], env=env,
                                    stdout=cls.log, stderr=cls.log)

    @classmethod
    def tearDownClass(cls):
        for p in (cls.rviz, cls.xvfb):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
        cls.log.close()

    @classmethod
    def on_markers(cls, msg):
        with cls.lock:
            cls.markers.append(msg)

    def test_rviz_loads_the_configuration(self):
        wanted = {"/hwall/viz/markers", "/camera/depth/points", "/tf", "/tf_static"}
        deadline = time.monotonic() + WAIT_S
        seen = set()
        while time.monotonic() < deadline and not wanted <= seen:
            self.assertIsNone(self.rviz.poll(), "rviz ended early (see its log: %s)" % self.log.name)
            seen = subscriptions("/rviz")
            time.sleep(0.2)
        self.assertTrue(wanted <= seen, f"rviz subscribes to {sorted(seen)}, not to all of {sorted(wanted)}")
        self.assertNotIn("/hwall/markers", seen, "the map node's display is disabled in the configuration")
        time.sleep(2.0)  # rendering a few frames with the markers below
        self.assertIsNone(self.rviz.poll(), "rviz ended while running")

    def test_markers_show_the_target_and_its_map_slice(self):
        target_pub = rospy.Publisher("/hwall/target", HapticTarget, queue_size=1, latch=True)
        status_pub = rospy.Publisher("/hwall/status", HapticStatus, queue_size=1, latch=True)
        target = HapticTarget(kind=HapticTarget.STATIC_WALL, target_id=4, wall_yaw_rad=0.0, sample_index=3,
                              contact_point_m=Point(*CONTACT_M))
        target.header.frame_id = "iiwa_link_0"
        status = HapticStatus(mode=HapticStatus.APPROACH, target_id=4, reachable=True)
        status.panel_reference.orientation.w = 1.0
        target_pub.publish(target)
        status_pub.publish(status)
        deadline = time.monotonic() + WAIT_S
        found = None
        while time.monotonic() < deadline and found is None:
            with self.lock:
                for msg in self.markers:
                    names = {(m.ns, m.id) for m in msg.markers if m.action == m.ADD}
                    if {("map_slice", 0), ("target", 0), ("target", 1), ("board", 0)} <= names:
                        found = msg
            time.sleep(0.05)
        self.assertIsNotNone(found, "no markers for the target, its slice and the board reference")
        by_name = {(m.ns, m.id): m for m in found.markers if m.action == m.ADD}
        cubes = by_name[("map_slice", 0)].points
        self.assertGreater(len(cubes), 100)
        self.assertTrue(all(abs(p.x - CONTACT_M[0]) < 1e-9 for p in cubes), "slice points on the wall's plane")
        point = by_name[("target", 1)]
        self.assertAlmostEqual(point.pose.position.z, CONTACT_M[2])
        self.assertGreater(point.color.g, point.color.r)  # reachable: green
        self.assertIn("APPROACH", by_name[("target", 3)].text)


if __name__ == "__main__":
    rostest.rosrun("hwall", "rviz_loads_config", RvizTest)
