#!/usr/bin/python3
"""rostest for hwall_sim_node with a user and the camera: the organised cloud arrives in
camera_depth_optical_frame with Kinect-range depths, the camera's pose is on /tf_static, and
the scripted push reaches the board through physics: /hwall/sim/truth reports contact with
a normal force near the scenario's 15 N on the board's face."""
import math
import sys
import threading
import time
import unittest

import rospy
import rostest
from sensor_msgs import point_cloud2
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage

from hwall.msg import SimTruth


class SimUserCameraTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_user_camera")
        cls.push_force_n = rospy.get_param("~push_force_n")
        cls.lock = threading.Lock()
        cls.truths = []
        rospy.Subscriber("/hwall/sim/truth", SimTruth, cls.on_truth, queue_size=10000)

    @classmethod
    def on_truth(cls, msg):
        with cls.lock:
            cls.truths.append(msg)

    def test_cloud_is_organised_in_the_optical_frame_with_kinect_depths(self):
        cloud = rospy.wait_for_message("/camera/depth/points", PointCloud2, timeout=60.0)
        self.assertEqual((cloud.width, cloud.height), (640, 480))
        self.assertEqual(cloud.header.frame_id, "camera_depth_optical_frame")
        self.assertFalse(cloud.is_dense)
        self.assertEqual([f.name for f in cloud.fields[:3]], ["x", "y", "z"])
        depths = [p[2] for p in point_cloud2.read_points(cloud, field_names=("x", "y", "z"))]
        finite = [z for z in depths if math.isfinite(z)]
        self.assertEqual(len(depths), 640 * 480)
        self.assertGreater(len(finite), 0.2 * len(depths), "the camera sees almost nothing")
        self.assertGreaterEqual(min(finite), 0.8 - 0.05)  # Kinect range 0.8 .. 4 m (plus noise)
        self.assertLessEqual(max(finite), 4.0 + 0.2)

    def test_camera_pose_is_on_tf_static(self):
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            msg = rospy.wait_for_message("/tf_static", TFMessage, timeout=60.0)
            frames = {t.child_frame_id for t in msg.transforms}
            if "camera_depth_optical_frame" in frames:
                return
        self.fail("camera_depth_optical_frame never appeared on /tf_static")

    def test_scripted_push_reaches_the_board_with_its_force(self):
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline:
            with self.lock:
                contact = [t for t in self.truths if t.in_contact]
            # The push's steady phase lasts 1.1 s of sim time: wait for most of it.
            if len(contact) > 1000:
                break
            time.sleep(0.05)
        with self.lock:
            contact = [t for t in self.truths if t.in_contact]
        self.assertGreater(len(contact), 1000, "the user's hand never pushed the board")
        # The board's normal is the panel's z: the user pushes into it (negative f_z).
        forces = sorted(-t.contact_wrench_panel.force.z for t in contact)
        median = forces[len(forces) // 2]
        self.assertAlmostEqual(median, self.push_force_n, delta=0.2 * self.push_force_n)


if __name__ == "__main__":
    rostest.rosrun("hwall", "sim_user_camera", SimUserCameraTest, sys.argv)
