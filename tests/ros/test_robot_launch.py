#!/usr/bin/python3
"""rostest of launch_ros1/robot.launch (the real-robot bring-up) against a scripted iiwa: this
test publishes /iiwa/joint_states as iiwa_ros's driver would (the home pose at rest, its torque
sensors reading a constant gravity load; no simulator, wall-clock time) and reads what the
controller sends on iiwa_ros's /iiwa/TorqueController/command.

~expect says which of robot.launch's command settings the .test file chose:
  zero     dry_run:=true with robot_compensates_gravity:=true (robot.launch's defaults): every
           command is 7 zeros;
  gravity  dry_run:=true, robot_compensates_gravity:=false: every command is exactly g(q) at the
           state's link-side q (controller.yaml's joint stiffness: q = theta - tau_J / K),
           computed here with hwall_py._core's RobotModel.gravity_torques;
  law      dry_run:=false: the law's torque less g(q), which moves the board to the script's wall
           (some command departs from zero) and stays finite.
In every case: the commands are std_msgs/Float64MultiArray of 7 on the remapped topic and none
go to the controller's own /iiwa/command/joint_torque; the status reports the script's target
(target 1, APPROACH, reachable) while the commands are checked; the tracker, the target script
and the map server run (robot.launch's other nodes); the rig's frames (from the states) and the
camera's pose are on tf.
"""
import threading
import time
import unittest

import numpy as np
import rosgraph
import rospy
import rostest
from std_msgs.msg import Float64MultiArray

from tf2_msgs.msg import TFMessage

from hwall.msg import HapticStatus
from scripted_robot import HOME_RAD as SCRIPTED_HOME_RAD, ScriptedRobot
from status_wait import first_status

HOME_RAD = np.array(SCRIPTED_HOME_RAD)
WAIT_S = 60.0           # wall time any expected message may take on a busy machine
COMMANDS_CHECKED = 200  # commands checked after the status reports the script's target


class RobotLaunchTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_robot_launch")
        cls.expect = rospy.get_param("~expect")
        from hwall_py._core import RobotModel

        model = RobotModel(rospy.get_param("~urdf"))
        cls.K = np.array(rospy.get_param("/controller/joint_stiffness_Nm_per_rad"), dtype=float)
        # The load the torque sensors read: g at the home pose (any constant does; this one is
        # what a real arm at rest near home reads).
        cls.effort = np.array(model.gravity_torques(HOME_RAD))
        # The controller's link side of that state, and the gravity torque there.
        q_link = HOME_RAD - cls.effort / cls.K
        cls.g_link = np.array(model.gravity_torques(q_link))
        cls.lock = threading.Lock()
        cls.statuses = []
        cls.commands = []  # (monotonic time, data)
        cls.own_topic_messages = 0
        rospy.Subscriber("/hwall/status", HapticStatus, cls.on_status, queue_size=1000)
        rospy.Subscriber("/iiwa/TorqueController/command", Float64MultiArray, cls.on_command, queue_size=1000,
                         tcp_nodelay=True)
        rospy.Subscriber("/iiwa/command/joint_torque", Float64MultiArray, cls.on_own_topic, queue_size=10)
        cls.frames = set()  # (parent, child) of every transform on /tf and /tf_static
        rospy.Subscriber("/tf", TFMessage, cls.on_tf, queue_size=100)
        rospy.Subscriber("/tf_static", TFMessage, cls.on_tf, queue_size=100)
        cls.robot = ScriptedRobot()  # its torque sensors read a constant gravity load
        cls.robot.effort = list(cls.effort)
        cls.robot.start()

    @classmethod
    def on_status(cls, msg):
        with cls.lock:
            cls.statuses.append((time.monotonic(), msg))

    @classmethod
    def on_command(cls, msg):
        with cls.lock:
            cls.commands.append((time.monotonic(), tuple(msg.data)))

    @classmethod
    def on_tf(cls, msg):
        with cls.lock:
            cls.frames.update((t.header.frame_id, t.child_frame_id) for t in msg.transforms)

    @classmethod
    def on_own_topic(cls, msg):
        with cls.lock:
            cls.own_topic_messages += 1

    def commands_after(self, since, count):
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            with self.lock:
                batch = [data for t, data in self.commands if t >= since]
            if len(batch) >= count:
                return batch
            time.sleep(0.05)
        self.fail(f"fewer than {count} commands on /iiwa/TorqueController/command within {WAIT_S} s "
                  f"({len(batch)} came)")

    def test_commands_while_the_script_target_is_served(self):
        status = first_status(self.statuses, self.lock,
                              lambda m: m.target_id == 1 and m.mode == HapticStatus.APPROACH,
                              "target 1 of the script in APPROACH", 0.0, WAIT_S)
        self.assertTrue(status.reachable, "the script's first wall should be reachable on the shipped map")
        self.assertEqual(status.header.frame_id, "iiwa_link_0")
        since = time.monotonic()
        commands = np.array(self.commands_after(since, COMMANDS_CHECKED))
        self.assertEqual(commands.shape[1], 7, "a command is one torque per joint")
        self.assertTrue(np.isfinite(commands).all())
        if self.expect == "zero":
            self.assertEqual(np.abs(commands).max(), 0.0,
                             "dry run with robot_compensates_gravity: the command must be exactly zero")
        elif self.expect == "gravity":
            error = np.abs(commands - self.g_link).max()
            self.assertLess(error, 1e-9, f"dry run: the command must be g(q) at the link side {self.g_link}; "
                            f"off by up to {error} N m")
            self.assertGreater(np.abs(self.g_link).max(), 1.0, "g(q) should not be trivially small")
        elif self.expect == "law":
            # The reference moves toward the wall 13 mm away and the arm does not follow: the
            # impedance pulls. Not zero, and within the torque limits (clamped, gravity excluded).
            self.assertGreater(np.abs(commands).max(), 0.1, "the law commanded nothing beyond gravity")
            self.assertLess(np.abs(commands).max(), 176.0)
        else:
            self.fail(f"~expect = {self.expect!r}: use zero, gravity or law")
        with self.lock:
            self.assertEqual(self.own_topic_messages, 0, "commands also went to /iiwa/command/joint_torque: "
                             "robot.launch's remap did not take")

    def test_the_other_nodes_run(self):
        master = rosgraph.Master("/test_robot_launch")
        deadline = time.monotonic() + WAIT_S
        wanted = {"/controller", "/tracker", "/target_script", "/map", "/hwall/rig_state_publisher", "/camera_pose"}
        while time.monotonic() < deadline:
            publishers, subscribers, services = master.getSystemState()
            nodes = {node for _, names in publishers + subscribers + services for node in names}
            services = {name for name, _ in services}
            if wanted <= nodes and "/map/query" in services:
                break
            time.sleep(0.2)
        self.assertLessEqual(wanted, nodes, f"missing nodes: {sorted(wanted - nodes)}")
        self.assertIn("/map/query", services)
        # The tracker reads the preset's cloud topic (camera:=kinect1) and the robot's states.
        subscriptions = {topic for topic, names in subscribers if "/tracker" in names}
        self.assertIn("/camera/depth/points", subscriptions)
        self.assertIn("/iiwa/joint_states", subscriptions)

    def test_the_rig_and_the_camera_are_on_tf(self):
        # The rig's moving joints from the robot's states, its fixed board frames, and the
        # camera's root placed in the robot base by camera_pose.
        wanted = {("iiwa_link_6", "iiwa_link_7"), ("board_link", "panel"), ("iiwa_link_0", "camera_link")}
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline:
            with self.lock:
                if wanted <= self.frames:
                    return
            time.sleep(0.1)
        with self.lock:
            self.fail(f"not on /tf or /tf_static: {sorted(wanted - self.frames)}")


if __name__ == "__main__":
    rostest.rosrun("hwall", "test_robot_launch", RobotLaunchTest)
