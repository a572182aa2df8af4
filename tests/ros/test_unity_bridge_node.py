#!/usr/bin/python3
"""rostest: hwall_unity_bridge between the reference Unity client and the real controller.

This test is the robot (rigid, at rest at the home pose, wall clock: as in
test_map_restart.py) and the Unity scene (hwall_py.bridge.client.UnityClient: their greeting,
their 20-byte datagrams at 100 Hz). The board is already where the wall is, so nothing depends
on an arm that cannot move. Checked:
- the greeting is answered; datagrams before it are not targets;
- a static wall at their orientation 180 becomes /hwall/target STATIC_WALL (sample 3, the
  point in metres), and the controller takes it: APPROACH on the bridge's target id, no fault;
- the status datagram carries the controller's mode and the target id;
- a door (orientation 780) becomes DOOR with the configured door, and the controller goes to
  DOOR without a fault;
- silence makes the target NONE; then malformed datagrams and a flood from a stranger never
  become a target, and the bridge still serves afterwards.
"""
import random
import threading
import time
import unittest

import rospy
import rostest
from std_msgs.msg import Float64MultiArray

from hwall.msg import HapticStatus, HapticTarget
from hwall_py.bridge import protocol
from hwall_py.bridge.client import UnityClient
from hwall_py.bridge.malformed import malformed
from scripted_robot import HOME_PANEL_M, ScriptedRobot
from status_wait import first_status

WAIT_S = 30.0
# The panel at the home pose (test_map_restart.py), facing +x: their orientation 180.
WALL_POINT_MM = tuple(1000.0 * x for x in HOME_PANEL_M)


class Stream(threading.Thread):
    """Their FixedUpdate: one datagram every 10 ms while running."""

    def __init__(self, client, orientation_deg):
        super().__init__(daemon=True)
        self.client = client
        self.orientation_deg = orientation_deg
        self.running = threading.Event()
        self.running.set()

    def run(self):
        while self.running.is_set():
            self.client.send(self.orientation_deg, *WALL_POINT_MM)
            time.sleep(0.01)

    def stop(self):
        self.running.clear()
        self.join(timeout=2.0)


class UnityBridgeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_unity_bridge")
        cls.lock = threading.Lock()
        cls.statuses = []
        cls.targets = []
        cls.robot = ScriptedRobot()
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on_status, queue_size=1000)
        rospy.Subscriber("/hwall/target", HapticTarget, cls.on_target, queue_size=1000)
        rospy.Subscriber("/iiwa/command/joint_torque", Float64MultiArray, cls.on_command, queue_size=1000)
        cls.robot.start()

    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.statuses.append((time.monotonic(), msg))

    @classmethod
    def on_target(cls, msg):
        with cls.lock:
            cls.targets.append((time.monotonic(), msg))

    @classmethod
    def on_command(cls, msg):
        cls.robot.effort = list(msg.data)

    def wait_status(self, predicate, what, since):
        return first_status(self.statuses, self.lock, predicate, what, since, WAIT_S)

    def wait_target(self, predicate, what, since):
        return first_status(self.targets, self.lock, predicate, what, since, WAIT_S)

    def targets_between(self, begin, end):
        with self.lock:
            return [m for t, m in self.targets if begin <= t <= end]

    def wait_datagram(self, client, predicate, what):
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            datagram = client.receive_status(timeout_s=WAIT_S)
            if predicate(datagram):
                return datagram
        raise AssertionError(f"no status datagram within {WAIT_S} s: {what}")

    def bridge_port(self):
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            port = rospy.get_param("/unity_bridge/bound_port", 0)
            if port:
                return port
            time.sleep(0.05)
        raise AssertionError("hwall_unity_bridge did not bind (no ~bound_port)")

    def test_unity_scene_through_the_bridge(self):
        server = ("127.0.0.1", self.bridge_port())
        begin = time.monotonic()
        self.wait_status(lambda s: True, "the controller's first status", since=begin)
        with UnityClient(server) as client, UnityClient(server) as stranger:
            # Before the greeting: not a target (the bridge streams NONE meanwhile).
            client.send(180.0, *WALL_POINT_MM)
            self.assertEqual(client.connect(), protocol.REPLY.decode())

            # 1. A static wall straight ahead.
            started = time.monotonic()
            stream = Stream(client, 180.0)
            stream.start()
            wall = self.wait_target(lambda m: m.kind == HapticTarget.STATIC_WALL, "a STATIC_WALL target", started)
            self.assertEqual(wall.sample_index, 3)
            self.assertAlmostEqual(wall.wall_yaw_rad, 0.0, places=6)
            self.assertAlmostEqual(wall.contact_point_m.x, WALL_POINT_MM[0] / 1000.0, places=4)
            self.assertEqual(wall.header.frame_id, "iiwa_link_0")
            status = self.wait_status(lambda s: s.mode == HapticStatus.APPROACH and s.target_id == wall.target_id,
                                      "APPROACH on the bridge's wall", started)
            self.assertEqual(status.fault, "")
            self.assertTrue(status.reachable)
            # The status datagram reports the controller's mode for the bridge's target.
            datagram = self.wait_datagram(client, lambda d: d.mode == HapticStatus.APPROACH, "APPROACH")
            self.assertEqual(datagram.target_id, wall.target_id)
            self.assertTrue(datagram.flags & protocol.FLAG_REACHABLE and datagram.flags & protocol.FLAG_MAP_OK)
            self.assertEqual(datagram.sample_index, 3)

            # 2. The same place as a door.
            stream.orientation_deg = 780.0
            door_at = time.monotonic()
            door = self.wait_target(lambda m: m.kind == HapticTarget.DOOR, "a DOOR target", door_at)
            self.assertNotEqual(door.target_id, wall.target_id)
            self.assertAlmostEqual(door.hinge_point_m.y, -0.35, places=4)
            self.assertAlmostEqual(door.door_stiffness_n_per_m, 150.0)
            status = self.wait_status(lambda s: s.mode == HapticStatus.DOOR and s.target_id == door.target_id,
                                      "DOOR on the bridge's door", door_at)
            self.assertEqual(status.fault, "")

            # 3. Silence: NONE, the controller IDLE.
            stream.stop()
            quiet = time.monotonic()
            self.wait_target(lambda m: m.kind == HapticTarget.NONE, "NONE after silence", quiet)
            self.wait_status(lambda s: s.mode == HapticStatus.IDLE, "IDLE after silence", quiet)

            # 4. Garbage from the client and valid datagrams from a stranger: never a target.
            garbage_at = time.monotonic()
            rng = random.Random(15)
            for k, (data, _) in enumerate(malformed(rng, 5000)):
                client.send_raw(data)
                if k % 20 == 0:  # paced below the sockets' buffers: every datagram arrives
                    time.sleep(0.001)
            for k in range(2000):
                stranger.send(180.0, *WALL_POINT_MM)
                if k % 20 == 0:
                    time.sleep(0.001)
            time.sleep(1.0)
            garbage_end = time.monotonic()
            during = self.targets_between(garbage_at, garbage_end)
            self.assertTrue(during, "the bridge went on publishing (NONE) during the garbage")
            self.assertTrue(all(m.kind == HapticTarget.NONE for m in during),
                            f"{sum(m.kind != HapticTarget.NONE for m in during)} targets from garbage")
            # 5000 malformed + 2000 of the stranger's, all counted as rejected.
            self.wait_datagram(client, lambda d: d.rejected >= 7000, "7000 rejected datagrams")

            # 5. Still serving: the wall again.
            again_at = time.monotonic()
            stream = Stream(client, 180.0)
            stream.start()
            try:
                again = self.wait_target(lambda m: m.kind == HapticTarget.STATIC_WALL, "the wall after the garbage",
                                         again_at)
            finally:
                stream.stop()
            self.assertNotEqual(again.target_id, door.target_id)


if __name__ == "__main__":
    rostest.rosrun("hwall", "unity_bridge_with_controller", UnityBridgeTest)
