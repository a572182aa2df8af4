#!/usr/bin/python3
"""A node of the rostests' scripted robot (scripted_robot.py): /iiwa/joint_states at the home
pose at rest, the torque sensors reading the gravity load there (computed on ~urdf), as a
real iiwa's driver publishes it before anything moves. For launch files that need a robot and
no simulator (tests/python/test_robot_record.py)."""
import rospy

from scripted_robot import HOME_RAD, ScriptedRobot

if __name__ == "__main__":
    rospy.init_node("scripted_robot")
    from hwall_py._core import RobotModel

    robot = ScriptedRobot()
    robot.effort = list(RobotModel(rospy.get_param("~urdf")).gravity_torques(HOME_RAD))
    robot.start()
    rospy.spin()
