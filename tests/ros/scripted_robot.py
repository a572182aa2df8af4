"""The rostests' robot when no simulator runs: a rigid arm at rest at the home pose, its
torque sensors reading the last command (no external force, so the controller's observer
sees no contact). The board is then where the home pose puts it, HOME_PANEL_M (forward
kinematics of HOME_RAD on the rig's URDF, facing +x): a test's wall there needs no motion."""
import threading

import rospy
from sensor_msgs.msg import JointState

JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]
HOME_RAD = [0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0]
HOME_PANEL_M = (0.804727149, 0.0, 0.486727149)
STATE_RATE_HZ = 500.0


class ScriptedRobot(threading.Thread):
    """Publishes /iiwa/joint_states at STATE_RATE_HZ (wall clock); set `effort` to the last
    command's torques."""

    def __init__(self):
        super().__init__(daemon=True)
        self.pub = rospy.Publisher("/iiwa/joint_states", JointState, queue_size=10, tcp_nodelay=True)
        self.effort = [0.0] * 7

    def run(self):
        rate = rospy.Rate(STATE_RATE_HZ)
        while not rospy.is_shutdown():
            msg = JointState(name=JOINTS, position=list(HOME_RAD), velocity=[0.0] * 7, effort=list(self.effort))
            msg.header.stamp = rospy.Time.now()
            try:
                self.pub.publish(msg)
                rate.sleep()
            except rospy.ROSException:  # shutting down (ROSInterruptException is one too)
                return
