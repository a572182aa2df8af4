#!/usr/bin/python3
"""rostest for hwall_map_node: its service must answer like the exact geometry of the
synthetic ball map it serves (conservatively), publish the map on /hwall/markers, and refuse
a corrupt map file, or a map that was not built from its URDF (an all-zero hash, another
robot's map, the shipped map under a URDF with a 0.4 m tool), with a message that names the
problem, both files and how to fix it."""
import hashlib
import json
import math
import os
import random
import subprocess
import sys
import unittest

import rospy
import rostest
from geometry_msgs.msg import Point
from roslib.packages import find_node
from visualization_msgs.msg import MarkerArray

from hwall.srv import QueryReachability, QueryReachabilityRequest, QueryReachabilityResponse

SERVICE = "/map/query"


class MapNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_map_node")
        cls.fixtures = rospy.get_param("~fixtures")
        cls.rig_urdf = rospy.get_param("~rig_urdf")
        cls.shipped_map = rospy.get_param("~shipped_map")
        with open(os.path.join(cls.fixtures, "sphere.json")) as f:
            cls.ball = json.load(f)
        rospy.wait_for_service(SERVICE, timeout=30.0)
        cls.query = rospy.ServiceProxy(SERVICE, QueryReachability)

    def ask(self, yaw_rad, p):
        return self.query(QueryReachabilityRequest(wall_yaw_rad=yaw_rad, point_m=Point(*p)))

    def distance_to_centre(self, p):
        return math.dist(p, self.ball["center_m"])

    def test_deep_inside_is_reachable_and_outside_is_not(self):
        c, r = self.ball["center_m"], self.ball["radius_m"]
        rng = random.Random(3)
        checked_inside = 0
        for _ in range(300):
            yaw = rng.choice(self.ball["yaw_samples_rad"])
            p = [c[i] + rng.uniform(-r, r) for i in range(3)]
            reply = self.ask(yaw, p)
            distance = self.distance_to_centre(p)
            if reply.reachable:
                # Conservative: never reachable where the exact ball says no.
                self.assertLessEqual(distance, r + 1e-9, f"reachable outside the ball at {p}")
            if distance < r - 0.1:
                checked_inside += 1
                self.assertTrue(reply.reachable, f"deep inside the ball but unreachable at {p}")
                self.assertEqual(reply.status, QueryReachabilityResponse.REACHABLE)
            self.assertEqual(reply.reachable, reply.boundary_distance_m >= 0.0)
        self.assertGreater(checked_inside, 20)
        far = [c[0] + 2.0 * r, c[1], c[2]]
        self.assertFalse(self.ask(0.0, far).reachable)

    def test_snapping_and_redirection(self):
        samples = self.ball["yaw_samples_rad"]
        middle = len(samples) // 2
        wall_yaw = samples[middle] + 0.05
        reply = self.ask(wall_yaw, self.ball["center_m"])
        self.assertEqual(reply.sample_index, middle)
        self.assertAlmostEqual(reply.sample_yaw_rad, samples[middle], places=12)
        self.assertAlmostEqual(reply.redirection_rad, -0.05, places=12)
        n = (math.cos(samples[middle]), math.sin(samples[middle]), 0.0)
        self.assertAlmostEqual(reply.d_m, sum(a * b for a, b in zip(n, self.ball["center_m"])), places=12)

    def test_nan_input_is_invalid(self):
        reply = self.ask(float("nan"), self.ball["center_m"])
        self.assertFalse(reply.reachable)
        self.assertEqual(reply.status, QueryReachabilityResponse.INVALID_INPUT)

    def test_markers_show_the_map(self):
        markers = rospy.wait_for_message("/hwall/markers", MarkerArray, timeout=30.0)
        self.assertEqual(len(markers.markers), 1)
        lines = markers.markers[0]
        self.assertGreater(len(lines.points), 0)
        c, r = self.ball["center_m"], self.ball["radius_m"]
        for p in lines.points:  # every segment end lies on the ball's surface
            self.assertAlmostEqual(self.distance_to_centre((p.x, p.y, p.z)), r, places=6)

    def test_refuses_a_corrupt_map(self):
        good = os.path.join(self.fixtures, "sphere.hwmap")
        bad = os.path.join(self.fixtures, "corrupt.hwmap")
        data = bytearray(open(good, "rb").read())
        data[len(data) // 2] ^= 0xFF
        open(bad, "wb").write(bytes(data))
        node = find_node("hwall", "hwall_map_node")
        self.assertTrue(node, "hwall_map_node not found in the package")
        run = subprocess.run([node[0], "__name:=corrupt_map", f"_map_path:={bad}", f"_urdf_path:={self.rig_urdf}"],
                             capture_output=True, text=True, timeout=60)
        self.assertEqual(run.returncode, 1, run.stdout + run.stderr)
        self.assertIn("checksum", (run.stdout + run.stderr).lower())

    def refusal(self, map_path, urdf_path, name):
        node = find_node("hwall", "hwall_map_node")
        self.assertTrue(node, "hwall_map_node not found in the package")
        run = subprocess.run([node[0], f"__name:={name}", f"_map_path:={map_path}", f"_urdf_path:={urdf_path}"],
                             capture_output=True, text=True, timeout=60)
        output = run.stdout + run.stderr
        self.assertEqual(run.returncode, 1, output)
        with open(urdf_path, encoding="utf-8") as f:
            urdf_sha = hashlib.sha256(f.read().encode("utf-8")).hexdigest()
        for part in (map_path, urdf_path, urdf_sha, "hwall map build --urdf " + urdf_path):
            self.assertIn(part, output)
        return output

    def test_refuses_a_map_with_no_urdf_identity(self):
        output = self.refusal(os.path.join(self.fixtures, "sphere.hwmap"), self.rig_urdf, "zero_hash_map")
        self.assertIn("all zeros", output)

    def test_refuses_another_robots_map(self):
        output = self.refusal(os.path.join(self.fixtures, "other_robot.hwmap"), self.rig_urdf, "other_robot_map")
        self.assertIn(hashlib.sha256(b"another robot").hexdigest(), output)

    def test_refuses_the_shipped_map_under_a_longer_tool(self):
        self.refusal(self.shipped_map, os.path.join(self.fixtures, "long_tool.urdf"), "long_tool_map")

    def test_refuses_a_collision_margin_out_of_range(self):
        node = find_node("hwall", "hwall_map_node")
        self.assertTrue(node, "hwall_map_node not found in the package")
        for value in ("-0.01", "10.0"):  # negative; cm given as m
            run = subprocess.run([node[0], "__name:=bad_margin", f"_map_path:={self.shipped_map}",
                                  f"_urdf_path:={self.rig_urdf}", f"_map_collision_margin_m:={value}"],
                                 capture_output=True, text=True, timeout=60)
            output = run.stdout + run.stderr
            self.assertEqual(run.returncode, 1, output)
            self.assertIn("~map_collision_margin_m", output)
            self.assertIn("outside its valid range 0 .. 0.1 m", output)


if __name__ == "__main__":
    rostest.rosrun("hwall", "map_node", MapNodeTest, sys.argv)
