#!/usr/bin/python3
"""rostest of the VR side (vr_node.test): a scripted joystick walks the avatar through the test
scene (scenes/test.yaml) up to its front wall; the simulated user then reaches for the spot where
that wall stands in the room. Checks:
- the room rides with the avatar: /tf vr_world -> world moves by the walk (about 1.7 m along x);
- hwall_vr_node names the front wall (STATIC_WALL) and says it serves it (/hwall/vr/touch);
- the touch is served: the controller holds the board (HOLD, in contact) for the VR node's target
  id with the board arrived before the contact, at the point where the hand lands;
- no SAFE_STOP."""
import math
import threading
import time
import unittest

import rospy
import rostest
from hwall.msg import HapticStatus, HapticTarget, SimTruth
from sensor_msgs.msg import Joy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

TOUCH_BASE_M = (0.85, 0.05, 1.25 - 0.84)  # scenarios/vr_test.yaml's reach, in the base frame
POINT_TOLERANCE_M = 0.05


class VrNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_vr_node")
        cls.lock = threading.Lock()
        cls.statuses, cls.targets, cls.tfs, cls.touch, cls.truths = [], [], [], [], []
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on(cls.statuses), queue_size=1000)
        rospy.Subscriber("/hwall/target", HapticTarget, cls.on(cls.targets), queue_size=1000)
        rospy.Subscriber("/hwall/vr/touch", String, cls.on(cls.touch), queue_size=100)
        rospy.Subscriber("/tf", TFMessage, cls.on_tf, queue_size=1000)
        rospy.Subscriber("/hwall/sim/truth", SimTruth, cls.on_truth, queue_size=5000)
        joy = rospy.Publisher("/joy", Joy, queue_size=10)
        wall_timeout_s = rospy.get_param("~wall_timeout_s")
        walk_s = rospy.get_param("~walk_s")
        end_s = rospy.get_param("~end_s")
        start = time.monotonic()
        while not rospy.is_shutdown() and (rospy.Time.now().to_sec() <= 0.0 or not cls.targets):
            assert time.monotonic() - start < 60.0, "no /hwall/target from hwall_vr_node within 60 s"
            time.sleep(0.05)
        t0 = rospy.Time.now().to_sec()
        # The scripted joystick: full forward for walk_s (sim time), then the stick released.
        while not rospy.is_shutdown() and rospy.Time.now().to_sec() < end_s:
            assert time.monotonic() - start < wall_timeout_s, "the session did not end in time"
            msg = Joy()
            msg.header.stamp = rospy.Time.now()
            msg.axes = [0.0, 1.0 if rospy.Time.now().to_sec() - t0 < walk_s else 0.0, 0.0, 0.0]
            msg.buttons = [0, 0]
            joy.publish(msg)
            time.sleep(0.02)

    @classmethod
    def on(cls, store):
        def callback(msg):
            with cls.lock:
                store.append(msg)
        return callback

    @classmethod
    def on_tf(cls, msg):
        for tf in msg.transforms:
            if tf.header.frame_id == "vr_world" and tf.child_frame_id == "world":
                with cls.lock:
                    cls.tfs.append(tf)

    @classmethod
    def on_truth(cls, msg):
        if msg.in_contact:
            with cls.lock:
                cls.truths.append(msg)

    def test_room_rides_with_the_avatar(self):
        self.assertTrue(self.tfs, "no vr_world -> world on /tf")
        dx = self.tfs[-1].transform.translation.x - self.tfs[0].transform.translation.x
        self.assertGreater(dx, 1.5, "the avatar walked less than 1.5 m toward the front wall")
        self.assertLess(dx, 1.71, "the avatar went through the front wall (blocked 0.3 m before it)")

    def test_the_front_wall_is_served(self):
        walls = [t for t in self.targets if t.kind == HapticTarget.STATIC_WALL]
        self.assertTrue(walls, "hwall_vr_node never named a wall")
        self.assertIn("serving front", [m.data for m in self.touch])
        self.assertTrue(self.truths, "the simulated hand never touched anything")
        onset = self.truths[0].header.stamp
        at_contact = [t for t in walls if t.header.stamp <= onset]
        self.assertTrue(at_contact, "no wall target before the contact")
        target = at_contact[-1]
        p = target.contact_point_m
        error = math.dist((p.x, p.y, p.z), TOUCH_BASE_M)
        self.assertLess(error, POINT_TOLERANCE_M, f"target point ({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) is "
                                                  f"{error:.3f} m from where the hand lands")
        self.assertEqual(target.sample_index, 3, "the front wall stands at yaw 0 in the room: sample 3 of 15 deg")
        mine = [s for s in self.statuses if s.target_id == target.target_id]
        held = [s for s in mine if s.mode == HapticStatus.HOLD and s.in_contact]
        self.assertTrue(held, f"the controller never held target {target.target_id} in contact")
        before = [s for s in mine if s.header.stamp < onset]
        self.assertTrue(before and before[-1].board_arrived, "the board had not arrived when the hand came")

    def test_no_safe_stop(self):
        stops = [s for s in self.statuses if s.mode == HapticStatus.SAFE_STOP]
        self.assertFalse(stops, f"SAFE_STOP: {stops[0].fault if stops else ''}")


if __name__ == "__main__":
    rostest.rosrun("hwall", "vr_node", VrNodeTest)
