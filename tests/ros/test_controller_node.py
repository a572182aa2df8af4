#!/usr/bin/python3
"""rostest for hwall_controller_node against a scripted robot (this test publishes
/iiwa/joint_states itself, at the home pose, on the wall clock):

- the state watchdog: when the stream stops, /hwall/status keeps coming and says "robot state
  stream lost for ... s"; when it comes back the controller resumes (no SAFE_STOP, the fault
  clears) (issue 11: the status used to go quiet);
- a target flood (as fast as rospy sends) does not stop the ticks: statuses keep coming,
  the newest target wins and the replaced ones are counted in the status;
- /hwall/user in another frame than the base is rejected with a fault saying so;
- ~reset_fault is answered by the control thread (not in SAFE_STOP; after a NaN state and
  good states again, success);
- the node refuses to start on a map that was not built from its URDF (all-zero hash,
  another robot's map, the shipped map under a 0.4 m tool) naming both files and hashes and
  the rebuild command, and on parameters outside their ranges naming the parameter (the
  command switches dry_run and robot_compensates_gravity too: 0, 1, true or false).
"""
import hashlib
import math
import os
import subprocess
import sys
import threading
import time
import unittest

import rospy
import rostest
from roslib.packages import find_node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from hwall.msg import HapticStatus, HapticTarget, UserState
from status_wait import first_status

JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]
HOME_RAD = [0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0]
STATE_RATE_HZ = 500.0  # what rospy keeps up on a busy machine; the controller ticks per state
WAIT_S = 30.0          # wall time any expected status may take on a busy machine


class ScriptedRobot(threading.Thread):
    """Publishes the home pose at STATE_RATE_HZ until stopped; can pause and send one NaN."""

    def __init__(self):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher("/iiwa/joint_states", JointState, queue_size=10, tcp_nodelay=True)
        self.paused = threading.Event()
        self.nan_next = threading.Event()
        self.sent = 0

    def run(self):
        rate = rospy.Rate(STATE_RATE_HZ)
        while not rospy.is_shutdown():
            if not self.paused.is_set():
                msg = JointState(name=JOINTS, position=list(HOME_RAD), velocity=[0.0] * 7, effort=[0.0] * 7)
                if self.nan_next.is_set():
                    msg.position[3] = float("nan")
                    self.nan_next.clear()
                msg.header.stamp = rospy.Time.now()
                self.pub.publish(msg)
                self.sent += 1
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                return


class ControllerNodeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_controller_node")
        cls.fixtures = rospy.get_param("~fixtures")
        cls.rig_urdf = rospy.get_param("~rig_urdf")
        cls.shipped_map = rospy.get_param("~shipped_map")
        cls.state_timeout_s = rospy.get_param("~state_timeout_s")
        cls.lock = threading.Lock()
        cls.statuses = []
        cls.commands = 0
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on_status, queue_size=1000)
        rospy.Subscriber("/iiwa/command/joint_torque", Float64MultiArray, cls.on_command, queue_size=1000)
        cls.targets = rospy.Publisher("/hwall/target", HapticTarget, queue_size=100000)
        cls.users = rospy.Publisher("/hwall/user", UserState, queue_size=10)
        cls.robot = ScriptedRobot()
        cls.robot.start()
        cls.wait_for(lambda s: True, "a first status: the controller started on the scripted robot")

    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.statuses.append((time.monotonic(), msg))

    @classmethod
    def on_command(cls, msg):
        with cls.lock:
            cls.commands += 1

    @classmethod
    def wait_for(cls, predicate, what, since=None, timeout_s=WAIT_S):
        """The first status (received after `since`, monotonic) that satisfies predicate."""
        since = time.monotonic() if since is None else since
        return first_status(cls.statuses, cls.lock, predicate, what, since, timeout_s)

    def node(self):
        node = find_node("hwall", "hwall_controller_node")
        self.assertTrue(node, "hwall_controller_node not found in the package")
        return node[0]

    def refusal(self, name, *params):
        run = subprocess.run([self.node(), f"__name:={name}", *params], capture_output=True, text=True, timeout=120)
        output = run.stdout + run.stderr
        self.assertEqual(run.returncode, 1, output)
        return output

    # --- the running node ---------------------------------------------------------------

    def test_a_watchdog_reports_a_lost_stream_and_the_controller_resumes(self):
        self.wait_for(lambda s: not s.state_stream_lost, "a live stream first")
        stopped = time.monotonic()
        self.robot.paused.set()
        try:
            lost = self.wait_for(lambda s: s.state_stream_lost, "the watchdog's status", since=stopped)
            self.assertIn("robot state stream lost for", lost.fault)
            self.assertGreater(lost.state_gap_s, self.state_timeout_s)
            # The status keeps coming while the stream is lost (it used to go quiet), with a
            # growing gap. The outage stays under the controller's max_state_gap_s (0.5 s):
            # a longer one is taken for a clock jump, a resettable SAFE_STOP (state_time.hpp,
            # test_state_time), so "resumes without a SAFE_STOP" holds below it.
            later = self.wait_for(lambda s: s.state_stream_lost and s.state_gap_s > lost.state_gap_s + 0.1,
                                  "a later watchdog status", since=stopped)
            self.assertIn("robot state stream lost for", later.fault)
        finally:
            resumed = time.monotonic()
            self.robot.paused.clear()
        back = self.wait_for(lambda s: not s.state_stream_lost, "the stream back", since=resumed)
        self.assertNotIn("stream lost", back.fault)
        # Resumes safely: a second of ticks after the gap without a SAFE_STOP.
        settle_until = time.monotonic() + 1.0
        while time.monotonic() < settle_until:
            time.sleep(0.05)
        with self.lock:
            after = [m for t, m in self.statuses if t >= resumed and not m.state_stream_lost]
        self.assertTrue(after)
        self.assertFalse([m.fault for m in after if m.mode == HapticStatus.SAFE_STOP])

    def test_b_a_target_flood_keeps_the_ticks_and_the_newest_target_wins(self):
        start = time.monotonic()
        first_id, count = 1000, 20000
        with self.lock:
            commands_before = self.commands
        msg = HapticTarget(kind=HapticTarget.NONE)  # releases the board: no motion, only the id
        msg.header.frame_id = "iiwa_link_0"
        for k in range(count):
            msg.target_id = first_id + k
            self.targets.publish(msg)
        flood_s = time.monotonic() - start
        last = first_id + count - 1
        final = self.wait_for(lambda s: s.target_id == last, "the newest flooded target applied", since=start)
        self.assertGreater(final.targets_dropped, 0, "replaced targets are counted")
        with self.lock:
            during = [m for t, m in self.statuses if start <= t <= start + flood_s]
            commands = self.commands - commands_before
        ids = [m.target_id for m in during if m.target_id >= first_id]
        self.assertEqual(ids, sorted(ids), "targets applied newest first, never an older one after a newer")
        self.assertGreater(commands, 0, "torque commands went on during the flood")
        rospy.loginfo("flood: %d targets in %.2f s; %d torque commands meanwhile; %d targets dropped",
                      count, flood_s, commands, final.targets_dropped)

    def test_c_user_state_in_another_frame_is_rejected(self):
        msg = UserState(confidence=1.0)
        msg.header.frame_id = "world"
        msg.palm_m.x, msg.palm_m.y, msg.palm_m.z = 0.6, 0.0, 0.3
        start = time.monotonic()
        for _ in range(5):
            msg.header.stamp = rospy.Time.now()
            self.users.publish(msg)
            time.sleep(0.05)
        rejected = self.wait_for(lambda s: "user state rejected" in s.fault, "the rejection in the status", since=start)
        self.assertIn("'world'", rejected.fault)
        self.assertIn("iiwa_link_0", rejected.fault)
        msg.header.frame_id = "iiwa_link_0"
        good = time.monotonic()
        for _ in range(5):
            msg.header.stamp = rospy.Time.now()
            self.users.publish(msg)
            time.sleep(0.05)
        self.wait_for(lambda s: "user state rejected" not in s.fault, "the fault cleared by a good user state",
                      since=good)

    def test_d_reset_fault_is_answered_by_the_control_thread(self):
        rospy.wait_for_service("/controller/reset_fault", timeout=WAIT_S)
        reset = rospy.ServiceProxy("/controller/reset_fault", Trigger)
        reply = reset()
        self.assertFalse(reply.success)
        self.assertIn("not in SAFE_STOP", reply.message)
        start = time.monotonic()
        self.robot.nan_next.set()
        self.wait_for(lambda s: s.mode == HapticStatus.SAFE_STOP, "SAFE_STOP on the NaN state", since=start)
        time.sleep(0.2)  # good states again
        reply = reset()
        self.assertTrue(reply.success, reply.message)
        after = time.monotonic()
        self.wait_for(lambda s: s.mode == HapticStatus.IDLE, "IDLE after the reset", since=after)

    # --- refusals at start --------------------------------------------------------------

    def urdf_sha(self, path):
        with open(path, encoding="utf-8") as f:
            return hashlib.sha256(f.read().encode("utf-8")).hexdigest()

    def refused_map(self, name, map_path, urdf_path):
        output = self.refusal(name, f"_map_path:={map_path}", f"_urdf_path:={urdf_path}")
        for part in (map_path, urdf_path, self.urdf_sha(urdf_path), "hwall map build --urdf " + urdf_path):
            self.assertIn(part, output)
        return output

    def test_e_refuses_a_map_with_no_urdf_identity(self):
        output = self.refused_map("zero_hash", os.path.join(self.fixtures, "sphere.hwmap"), self.rig_urdf)
        self.assertIn("all zeros", output)

    def test_e_refuses_another_robots_map(self):
        output = self.refused_map("other_robot", os.path.join(self.fixtures, "other_robot.hwmap"), self.rig_urdf)
        self.assertIn(hashlib.sha256(b"another robot").hexdigest(), output)

    def test_e_refuses_the_shipped_map_under_a_longer_tool(self):
        output = self.refused_map("long_tool", self.shipped_map, os.path.join(self.fixtures, "long_tool.urdf"))
        self.assertIn(self.urdf_sha(self.rig_urdf), output)  # the hash the map was built for

    def test_f_refuses_parameters_outside_their_ranges(self):
        base = [f"_map_path:={self.shipped_map}", f"_urdf_path:={self.rig_urdf}"]
        for key, value in (("status_rate_hz", "0.0"), ("status_rate_hz", "5000.0"),
                           ("state_timeout_s", "0.0"), ("state_timeout_s", "5.0"),
                           ("realtime/priority", "99"), ("realtime/priority", "-1")):
            output = self.refusal("bad_" + key.replace("/", "_"), *base, f"_{key}:={value}")
            self.assertIn("~" + key, output)
            self.assertIn("valid range", output)
        output = self.refusal("bad_type", *base, "_state_timeout_s:=soon")
        self.assertIn("~state_timeout_s", output)
        output = self.refusal("bad_bool", *base, "_realtime/required:=sometimes")
        self.assertIn("~realtime/required", output)

    def test_g_refuses_bad_command_switches_and_takes_true_for_1(self):
        # dry_run and robot_compensates_gravity (docs/real_robot.md): 0, 1, true or false.
        base = [f"_map_path:={self.shipped_map}", f"_urdf_path:={self.rig_urdf}"]
        output = self.refusal("bad_dry_run", *base, "_dry_run:=2")
        self.assertIn("dry_run must be", output)
        output = self.refusal("bad_gravity_switch", *base, "_robot_compensates_gravity:=sometimes")
        self.assertIn("~robot_compensates_gravity must be 0, 1, true or false", output)
        # true is taken (the node gets as far as the next refusal, a bad status rate, and says
        # nothing of the switch).
        output = self.refusal("true_switch", *base, "_robot_compensates_gravity:=true", "_status_rate_hz:=0.0")
        self.assertIn("~status_rate_hz", output)
        self.assertNotIn("robot_compensates_gravity", output)


if __name__ == "__main__":
    rostest.rosrun("hwall", "controller_node", ControllerNodeTest, sys.argv)
