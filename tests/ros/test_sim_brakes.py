#!/usr/bin/python3
"""rostest for hwall_sim_node on the realistic rig (sim.yaml) with no controller: the arm holds
on its brakes (the joint positions do not change: no start-up fall), /hwall/user is published
from the simulated user's truth (base frame, >= 30 Hz, confidence 1, the palm where
/hwall/sim/truth has it). (~release_safety_stop is std_srvs/Trigger, whose Python module this
machine's ROS lacks: RigWorld::releaseSafetyStop is tested in test_rig_world_realism.cpp.)"""
import threading
import time
import unittest

import rospy
import rostest
from sensor_msgs.msg import JointState

from hwall.msg import SimTruth, UserState


class SimBrakesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_brakes")
        cls.lock = threading.Lock()
        cls.states, cls.users, cls.truths = [], [], []
        rospy.Subscriber("/iiwa/joint_states", JointState, cls.append(cls.states), queue_size=10000)
        rospy.Subscriber("/hwall/user", UserState, cls.append(cls.users), queue_size=1000)
        rospy.Subscriber("/hwall/sim/truth", SimTruth, cls.append(cls.truths), queue_size=10000)

    @classmethod
    def append(cls, into):
        def callback(msg):
            with cls.lock:
                into.append(msg)
        return callback

    def wait_sim_time(self, seconds, wall_timeout_s=60.0):
        deadline = time.monotonic() + wall_timeout_s
        while True:
            with self.lock:
                if self.states and self.states[-1].header.stamp.to_sec() - self.states[0].header.stamp.to_sec() >= seconds:
                    return
            if time.monotonic() > deadline:
                self.fail("the sim node did not publish %.1f s of joint states" % seconds)
            time.sleep(0.02)

    def test_the_arm_holds_on_its_brakes_without_a_controller(self):
        self.wait_sim_time(1.0)
        with self.lock:
            first, last = self.states[0], self.states[-1]
        moved = max(abs(a - b) for a, b in zip(first.position, last.position))
        # Without brakes the arm fell several hundredths of a radian in 0.3 s (the ideal rig:
        # test_rig_world_realism.cpp); on the brakes the motor-side positions stay put.
        self.assertLess(moved, 1e-6, "the arm moved %.4f rad with no command" % moved)

    def test_user_truth_is_published_in_the_base_frame_at_30_hz_or_more(self):
        self.wait_sim_time(1.0)
        with self.lock:
            users, truths = list(self.users), list(self.truths)
        self.assertGreater(len(users), 10)
        span = users[-1].header.stamp.to_sec() - users[0].header.stamp.to_sec()
        self.assertGreaterEqual((len(users) - 1) / span, 30.0)
        by_stamp = {t.header.stamp: t for t in truths}
        matched = 0
        for user in users:
            self.assertEqual(user.header.frame_id, "iiwa_link_0")
            self.assertEqual(user.confidence, 1.0)
            truth = by_stamp.get(user.header.stamp)
            if truth is None:
                continue
            matched += 1
            self.assertAlmostEqual(user.palm_m.x, truth.palm.position.x, places=9)
            self.assertAlmostEqual(user.palm_m.y, truth.palm.position.y, places=9)
            self.assertAlmostEqual(user.palm_m.z, truth.palm.position.z, places=9)
        self.assertGreater(matched, 0)


if __name__ == "__main__":
    rostest.rosrun("hwall", "sim_brakes", SimBrakesTest)
