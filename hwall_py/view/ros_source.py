"""Feeds a SessionScene live from ROS (run in the venv's Python, which sees Debian's rospy):
/iiwa/joint_states (the rig), /hwall/status (mode, force, door angle, the board's reference),
/hwall/target (the wall or door), /hwall/user (head and palm). The 1 kHz joint states and the
100 Hz statuses are drawn at most `max_rate_hz` (30) times a second each: the browser shows
no more, and every update is a websocket message per client."""

from __future__ import annotations

import math
import time


class _Throttle:
    def __init__(self, rate_hz: float):
        self.period_s = 1.0 / rate_hz
        self.next_s = 0.0

    def due(self) -> bool:
        now = time.monotonic()
        if now < self.next_s:
            return False
        self.next_s = now + self.period_s
        return True


def connect(scene, max_rate_hz: float = 30.0) -> list:
    """Subscribes (rospy.init_node must have run); returns the subscribers."""
    import rospy
    from sensor_msgs.msg import JointState

    from hwall.msg import HapticStatus, HapticTarget, UserState

    joints, statuses = _Throttle(max_rate_hz), _Throttle(max_rate_hz)
    index = {name: i for i, name in enumerate(scene.joint_names)}
    last = {"reachable": False}

    def on_joints(msg):
        if not joints.due() or len(msg.position) != len(msg.name):
            return
        q = [0.0] * len(index)
        for name, value in zip(msg.name, msg.position):
            if name in index:
                q[index[name]] = value
        if all(math.isfinite(v) for v in q):
            scene.set_joints(q)

    def on_status(msg):
        last["reachable"] = msg.reachable
        if not statuses.due():
            return
        p, o = msg.panel_reference.position, msg.panel_reference.orientation
        # The panel's z axis (its normal) from the quaternion: its yaw is the board's.
        zx = 2.0 * (o.x * o.z + o.w * o.y)
        zy = 2.0 * (o.y * o.z - o.w * o.x)
        scene.set_status(msg.mode, msg.target_id, msg.reachable, msg.normal_force_n, msg.door_angle_rad,
                         (p.x, p.y, p.z), math.atan2(zy, zx))

    def on_target(msg):
        c, h = msg.contact_point_m, msg.hinge_point_m
        scene.set_target(msg.kind, msg.wall_yaw_rad, (c.x, c.y, c.z), last["reachable"], (h.x, h.y, h.z))

    def on_user(msg):
        scene.set_user((msg.head_m.x, msg.head_m.y, msg.head_m.z), (msg.palm_m.x, msg.palm_m.y, msg.palm_m.z),
                       msg.confidence > 0)

    return [rospy.Subscriber("/iiwa/joint_states", JointState, on_joints, queue_size=1),
            rospy.Subscriber("/hwall/status", HapticStatus, on_status, queue_size=1),
            rospy.Subscriber("/hwall/target", HapticTarget, on_target, queue_size=1),
            rospy.Subscriber("/hwall/user", UserState, on_user, queue_size=1)]


__all__ = ["connect"]
