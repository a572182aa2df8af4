#!/usr/bin/python3
"""rostest: the map node restarting while the controller runs (issue 11, item 3).

The controller loads its own copy of the map (~map_path): it needs no map node to tick. The
VR side does: it asks /map/query whether a wall's contact point is reachable before it sends
the target. While the map node is down the VR side has no answer and sends "no target"
(kind NONE), the behaviour docs/faults.md gives the `map_restart` fault in the closed loop.
Here with the real nodes:

- this test is the robot (joint states at the home pose, wall clock, as in
  test_controller_node.py), the VR side (a query per 10 ms, its answer streamed as the
  target) and the map node's owner (it starts hwall_map_node, kills it with SIGKILL, a crash
  that leaves the service registered with the master but dead, and starts it again);
- with the map up the controller approaches the wall (APPROACH, the wall's target id);
- with the map down the VR side's queries fail at once (no hang), it sends NONE and the
  controller goes to IDLE, the board holding where it is: no SAFE_STOP, no fault, its torque
  commands and statuses go on, the state stream is not lost;
- with the map back (the same service name, the stale registration replaced) the answers are
  the same as before the crash and the controller approaches the wall again.
"""
import signal
import subprocess
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Point
from roslib.packages import find_node
from std_msgs.msg import Float64MultiArray

from hwall.msg import HapticStatus, HapticTarget
from hwall.srv import QueryReachability, QueryReachabilityRequest
from scripted_robot import HOME_PANEL_M, ScriptedRobot
from status_wait import first_status

WAIT_S = 30.0
SERVICE = "/map/query"
WALL_ID = 7
WALL_YAW_RAD = 0.0
# The scripted robot cannot move, so the wall is where the board already is.
WALL_POINT_M = HOME_PANEL_M


class VrSide(threading.Thread):
    """Asks the map at 100 Hz and streams the wall if reachable, NONE while the map is silent."""

    def __init__(self):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher("/hwall/target", HapticTarget, queue_size=10)
        self.query = rospy.ServiceProxy(SERVICE, QueryReachability)
        self.lock = threading.Lock()
        self.answers = []   # (monotonic, response or None)
        self.slowest_failure_s = 0.0

    def run(self):
        rate = rospy.Rate(100.0)
        request = QueryReachabilityRequest(wall_yaw_rad=WALL_YAW_RAD, point_m=Point(*WALL_POINT_M))
        while not rospy.is_shutdown():
            asked = time.monotonic()
            try:
                answer = self.query(request)
            except (rospy.ServiceException, rospy.ROSException):
                answer = None
                with self.lock:
                    self.slowest_failure_s = max(self.slowest_failure_s, time.monotonic() - asked)
            with self.lock:
                self.answers.append((time.monotonic(), answer))
            msg = HapticTarget()
            msg.header.frame_id = "iiwa_link_0"
            msg.header.stamp = rospy.Time.now()
            msg.target_id = WALL_ID
            if answer is not None and answer.reachable:
                msg.kind = HapticTarget.STATIC_WALL
                msg.wall_yaw_rad = WALL_YAW_RAD
                msg.sample_index = -1
                msg.contact_point_m = Point(*WALL_POINT_M)
            else:
                msg.kind = HapticTarget.NONE
            self.pub.publish(msg)
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                return


class MapRestartTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_map_restart")
        cls.rig_urdf = rospy.get_param("~rig_urdf")
        cls.shipped_map = rospy.get_param("~shipped_map")
        cls.lock = threading.Lock()
        cls.statuses = []
        cls.commands = 0
        cls.map_process = None
        cls.robot = ScriptedRobot()
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on_status, queue_size=1000)
        rospy.Subscriber("/iiwa/command/joint_torque", Float64MultiArray, cls.on_command, queue_size=1000)
        cls.robot.start()

    @classmethod
    def tearDownClass(cls):
        if cls.map_process is not None and cls.map_process.poll() is None:
            cls.map_process.send_signal(signal.SIGINT)
            cls.map_process.wait(timeout=30)

    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.statuses.append((time.monotonic(), msg))

    @classmethod
    def on_command(cls, msg):
        with cls.lock:
            cls.commands += 1
        cls.robot.effort = list(msg.data)

    def wait_for(self, predicate, what, since, timeout_s=WAIT_S):
        return first_status(self.statuses, self.lock, predicate, what, since, timeout_s)

    def start_map_node(self):
        node = find_node("hwall", "hwall_map_node")
        self.assertTrue(node, "hwall_map_node not found in the package")
        # Its output goes to this test's log (rostest keeps it).
        type(self).map_process = subprocess.Popen(
            [node[0], "__name:=map", f"_map_path:={self.shipped_map}", f"_urdf_path:={self.rig_urdf}"])

    def answers_since(self, since):
        with self.vr.lock:
            return [a for t, a in self.vr.answers if t >= since]

    def wait_for_answers(self, since, what):
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            answers = self.answers_since(since)
            if answers and answers[-1] is not None:
                return answers[-1]
            time.sleep(0.05)
        raise AssertionError(f"the map did not answer within {WAIT_S} s: {what}")

    def test_controller_holds_while_the_map_node_restarts(self):
        self.start_map_node()
        rospy.wait_for_service(SERVICE, timeout=WAIT_S)
        self.vr = VrSide()
        begin = time.monotonic()
        self.vr.start()

        # 1. Map up: the wall is reachable and the controller approaches it.
        before = self.wait_for_answers(begin, "the first map node")
        self.assertTrue(before.reachable, "the catalogue's wall is reachable in the shipped map")
        self.wait_for(lambda s: s.mode == HapticStatus.APPROACH and s.target_id == WALL_ID and s.board_arrived,
                      "APPROACH to the wall with the map up, the board there", since=begin)

        # 2. The map node crashes: its service stays registered but nobody answers.
        crashed = time.monotonic()
        with self.lock:
            commands_at_crash = self.commands
        self.map_process.send_signal(signal.SIGKILL)
        self.map_process.wait(timeout=30)
        idle = self.wait_for(lambda s: s.mode == HapticStatus.IDLE, "IDLE while the map is down", since=crashed)
        self.assertEqual(idle.target_id, WALL_ID)
        # The outage lasts 2 s: the controller keeps ticking through it.
        time.sleep(2.0)
        down_until = time.monotonic()
        answers_down = self.answers_since(crashed + 0.5)
        self.assertTrue(answers_down, "the VR side went on asking")
        self.assertTrue(all(a is None for a in answers_down), "no map answers while it is down")
        with self.vr.lock:
            self.assertLess(self.vr.slowest_failure_s, 1.0, "a query to the dead map node fails at once")
        with self.lock:
            during = [m for t, m in self.statuses if crashed <= t <= down_until]
            commands_down = self.commands - commands_at_crash
        self.assertGreater(commands_down, 0, "torque commands went on while the map was down")
        modes = {m.mode for m in during}
        self.assertNotIn(HapticStatus.SAFE_STOP, modes)
        last_down = during[-1]
        self.assertEqual(last_down.mode, HapticStatus.IDLE)
        self.assertEqual(last_down.fault, "", "no fault: no target is not an error")
        self.assertFalse(any(m.state_stream_lost for m in during))
        # IDLE holds the board where it is: the status's reference pose stays put.
        idle_statuses = [m for m in during if m.mode == HapticStatus.IDLE]
        first_ref, last_ref = idle_statuses[0].panel_reference.position, idle_statuses[-1].panel_reference.position
        drift_m = ((first_ref.x - last_ref.x) ** 2 + (first_ref.y - last_ref.y) ** 2 +
                   (first_ref.z - last_ref.z) ** 2) ** 0.5
        self.assertLess(drift_m, 1e-6, "the hold's reference does not move while there is no target")

        # 3. The map node comes back under the same name: same answers, APPROACH again.
        restarted = time.monotonic()
        self.start_map_node()
        after = self.wait_for_answers(restarted, "the restarted map node")
        for field in ("status", "reachable", "sample_index", "sample_yaw_rad", "d_m", "s_m", "z_m",
                      "boundary_distance_m"):
            self.assertEqual(getattr(after, field), getattr(before, field), field)
        self.wait_for(lambda s: s.mode == HapticStatus.APPROACH and s.target_id == WALL_ID and s.board_arrived,
                      "APPROACH again with the map back", since=restarted)
        with self.lock:
            whole = [m for t, m in self.statuses if t >= begin]
        self.assertNotIn(HapticStatus.SAFE_STOP, {m.mode for m in whole})
        rospy.loginfo("map restart: %d torque commands during the 2 s outage, slowest failed query %.3f s",
                      commands_down, self.vr.slowest_failure_s)


if __name__ == "__main__":
    rostest.rosrun("hwall", "map_restart", MapRestartTest, sys.argv)
