#!/usr/bin/python3
"""rostest for hwall_sim_node's lockstep mode (~lockstep_timeout_s > 0): without commands the
simulator waits the timeout after every state; answering every state with a command lets it
step as soon as the answer arrives, one state per command."""
import threading
import time
import unittest

import rospy
import rostest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


class SimLockstepTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_lockstep")
        cls.timeout_s = rospy.get_param("~lockstep_timeout_s")
        cls.lock = threading.Lock()
        cls.stamps = []
        cls.answer = False
        cls.command = rospy.Publisher("/iiwa/command/joint_torque", Float64MultiArray, queue_size=10,
                                      tcp_nodelay=True)
        rospy.Subscriber("/iiwa/joint_states", JointState, cls.on_state, queue_size=1000, tcp_nodelay=True)
        deadline = time.monotonic() + 30.0
        while not (cls.stamps and cls.command.get_num_connections() > 0):
            if time.monotonic() > deadline:
                raise AssertionError("timed out waiting for the sim node")
            time.sleep(0.01)

    @classmethod
    def on_state(cls, msg):
        with cls.lock:
            cls.stamps.append(msg.header.stamp.to_sec())
            answer = cls.answer
        if answer:
            cls.command.publish(Float64MultiArray(data=[0.0] * 7))

    def count_during(self, wall_s):
        with self.lock:
            before = len(self.stamps)
        time.sleep(wall_s)
        with self.lock:
            return len(self.stamps) - before

    def test_waits_for_commands_then_steps_on_each_answer(self):
        SimLockstepTest.answer = False
        silent = self.count_during(2.0)
        # At most one state per timeout (plus the one in flight at each end).
        self.assertLessEqual(silent, 2.0 / self.timeout_s + 2, "states without any command")
        self.assertGreaterEqual(silent, 2.0 / self.timeout_s / 2, "the timeout must let the sim go on")
        SimLockstepTest.answer = True
        answered = self.count_during(2.0)
        # Answered at once, the sim steps far more often than once per timeout.
        self.assertGreater(answered, 5 * silent, "states with every state answered")
        with self.lock:
            stamps = list(self.stamps[-answered:])
        steps = [round((b - a) / 0.001) for a, b in zip(stamps, stamps[1:])]
        self.assertEqual(set(steps), {1}, "one step per state: nothing skipped")


if __name__ == "__main__":
    rostest.rosrun("hwall", "sim_lockstep", SimLockstepTest)
