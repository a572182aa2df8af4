#!/usr/bin/python3
"""rostest for hwall_sim_node: it publishes /clock and /iiwa/joint_states once per physics
step in sim time, a torque command on A1 turns the arm (the other joints are held by
stiction in sim_node.test), and a command of the wrong length or with a NaN is rejected
with an error on /rosout and zero torque."""
import math
import threading
import time
import unittest

import rospy
import rostest
from rosgraph_msgs.msg import Clock, Log
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

JOINTS = ["iiwa_joint_%d" % i for i in range(1, 8)]
TORQUE_TOL_NM = 0.25  # see a1_motor_torque


class SimNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sim_node")
        cls.dt = rospy.get_param("~time_step_s")
        cls.a1_damping = rospy.get_param("~a1_damping_Nm_s_rad")
        cls.command_timeout = rospy.get_param("~command_timeout_s")
        cls.lock = threading.Lock()
        cls.states = []
        cls.clocks = []
        cls.errors = []
        rospy.Subscriber("/iiwa/joint_states", JointState, cls.on_state, queue_size=5000)
        rospy.Subscriber("/clock", Clock, cls.on_clock, queue_size=5000)
        rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=100)
        cls.command = rospy.Publisher("/iiwa/command/joint_torque", Float64MultiArray, queue_size=10)
        cls.wait_for(lambda: cls.states and cls.command.get_num_connections() > 0, 30.0, "the sim node")

    @classmethod
    def on_state(cls, msg):
        with cls.lock:
            cls.states.append(msg)

    @classmethod
    def on_clock(cls, msg):
        with cls.lock:
            cls.clocks.append(msg.clock.to_sec())

    @classmethod
    def on_log(cls, msg):
        if msg.level >= Log.ERROR and "rejected" in msg.msg:
            with cls.lock:
                cls.errors.append(msg.msg)

    @staticmethod
    def wait_for(predicate, wall_timeout_s, what):
        deadline = time.monotonic() + wall_timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError("timed out waiting for " + what)
            time.sleep(0.01)

    def latest(self):
        with self.lock:
            return self.states[-1]

    def states_after(self, t_s):
        with self.lock:
            return [s for s in self.states if s.header.stamp.to_sec() > t_s]

    def a1_motor_torque(self, state):
        """A1 has no dry friction, so its sensor reads the motor torque minus the viscous
        damping. DART applies the damping implicitly with the velocity before the stiction
        impulses of the other joints, not exactly the published end-of-step one: hence the
        tolerance TORQUE_TOL_NM on this estimate (about d * dt * acceleration)."""
        return state.effort[0] + self.a1_damping * state.velocity[0]

    def run_for(self, sim_s, tau=None):
        """Waits sim_s of sim time, publishing `tau` (list) at every new state if given;
        returns the states of that window."""
        t0 = self.latest().header.stamp.to_sec()
        last = t0
        while True:
            now = self.latest().header.stamp.to_sec()
            if tau is not None and now > last:
                self.command.publish(Float64MultiArray(data=tau))
                last = now
            if now >= t0 + sim_s:
                return self.states_after(t0)
            time.sleep(0.002)

    def test_clock_and_joint_states_every_step_in_sim_time(self):
        window = self.run_for(1.0)
        stamps = [s.header.stamp.to_sec() for s in window]
        steps = [round((b - a) / self.dt) for a, b in zip(stamps, stamps[1:])]
        for a, b in zip(stamps, stamps[1:]):
            # Every stamp is a whole number of steps after the previous one (exactly one
            # unless this subscriber dropped a message).
            self.assertAlmostEqual((b - a) / self.dt, round((b - a) / self.dt), delta=1e-3)
        self.assertGreaterEqual(min(steps), 1)
        # This subscriber may lose a few messages on a busy machine; the node sends them all.
        self.assertGreaterEqual(steps.count(1), 0.9 * len(steps), "gaps of %s steps" % sorted(set(steps)))
        self.assertGreaterEqual(len(window), 0.9 * 1.0 / self.dt)
        with self.lock:
            clocks = [c for c in self.clocks if c > stamps[0]]
        # /clock comes at the same rate, but a rospy subscriber of two 500 Hz topics on a busy
        # 2-core machine loses whole bursts of it past the publisher's 0.2 s queue (431 of 480
        # in one fresh-clone run): the check is that it runs with the states, not a rate.
        self.assertGreaterEqual(len(clocks), 0.5 * len(window))
        self.assertTrue(all(b > a for a, b in zip(clocks, clocks[1:])), "/clock must only advance")
        for c in clocks[:50]:
            self.assertAlmostEqual(c / self.dt, round(c / self.dt), delta=1e-3)
        msg = window[-1]
        self.assertEqual(list(msg.name), JOINTS)
        self.assertEqual(len(msg.position), 7)
        self.assertEqual(len(msg.velocity), 7)
        self.assertEqual(len(msg.effort), 7)
        # The home pose at rest, held by stiction: A2 carries the arm's weight.
        self.assertAlmostEqual(msg.position[1], math.radians(30.0), delta=1e-5)
        self.assertGreater(abs(msg.effort[1]), 5.0, "A2 torque %.3f N m" % msg.effort[1])

    def test_torque_command_turns_a1_and_stale_command_gives_zero(self):
        before = self.run_for(0.2)
        q1_start = before[-1].position[0]
        window = self.run_for(0.6, tau=[4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        end = window[-1]
        self.assertGreater(end.position[0] - q1_start, 0.02, "A1 should turn under +4 N m")
        for j in range(1, 7):
            self.assertAlmostEqual(end.position[j], before[-1].position[j], delta=1e-6, msg=JOINTS[j])
        # Once the commands flow, A1's sensor reads the command minus the damping.
        pushed = [self.a1_motor_torque(s) for s in window[len(window) // 2:]]
        outliers = [(i, e) for i, e in enumerate(pushed) if abs(e - 4.0) > TORQUE_TOL_NM]
        self.assertFalse(outliers, "(index, torque) of %d readings: %s" % (len(pushed), outliers[:10]))
        # No more commands: stale after command_timeout_s, then zero torque; A1 coasts.
        after = self.run_for(self.command_timeout + 0.3)
        self.assertLess(abs(self.a1_motor_torque(after[-1])), TORQUE_TOL_NM,
                        "A1 motor torque %.3f N m" % self.a1_motor_torque(after[-1]))
        self.assertLess(after[-1].effort[0], 0.0, "damping brakes the coasting A1")
        self.assertGreater(after[-1].velocity[0], 0.0)

    def test_bad_commands_are_rejected_with_an_error_and_zero_torque(self):
        good = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        window = self.run_for(0.3, tau=good)
        self.assertAlmostEqual(self.a1_motor_torque(window[-1]), 2.0, delta=TORQUE_TOL_NM,
                               msg="a valid command must reach A1")
        with self.lock:
            del self.errors[:]
        window = self.run_for(0.3, tau=[2.0] * 6)
        self.assertLess(abs(self.a1_motor_torque(window[-1])), TORQUE_TOL_NM, "a 6-value command must give zero torque")
        self.run_for(0.3, tau=good)
        window = self.run_for(0.3, tau=[2.0, float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0])
        self.assertLess(abs(self.a1_motor_torque(window[-1])), TORQUE_TOL_NM, "a NaN command must give zero torque")
        self.wait_for(lambda: len(self.errors) >= 2, 10.0, "the rejection errors on /rosout")
        with self.lock:
            self.assertIn("got 6 values", self.errors[0])
            self.assertTrue(any("NaN" in e for e in self.errors), self.errors)
            # Throttled: at most one error a second, not one per rejected message.
            self.assertLess(len(self.errors), 10)


if __name__ == "__main__":
    rostest.rosrun("hwall", "sim_node", SimNodeTest)
