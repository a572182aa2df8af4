"""Feeds a SessionScene live from ROS (run in the venv's Python, which sees Debian's rospy):
/iiwa/joint_states (the rig), /hwall/status (mode, force, door angle, the board's reference),
/hwall/target (the wall or door, and the map slice of its plane when a map is given),
/hwall/user (the tracked head and palm), /hwall/sim/truth and /hwall/sim/user_truth (the true
ones, in simulation), /tf's vr_world -> world (where the scene's building stands in the room)
and /hwall/vr/doors (the scene's door leaves). A callback only hands the message's values to
the scene, which keeps the latest of each and draws them at its own fixed rate (scene.py): the
1 kHz joint states cost a conversion each, not a websocket message."""

from __future__ import annotations

import math


def yaw_of_panel_normal(o) -> float:
    """The yaw of a pose's z axis (the panel's normal) from its quaternion (x, y, z, w fields)."""
    zx = 2.0 * (o.x * o.z + o.w * o.y)
    zy = 2.0 * (o.y * o.z - o.w * o.x)
    return math.atan2(zy, zx)


def yaw_of_quaternion(o) -> float:
    """The rotation about z of a planar quaternion (x, y, z, w fields)."""
    return 2.0 * math.atan2(o.z, o.w)


def connect(scene, slicer=None) -> list:
    """Subscribes (rospy.init_node must have run); returns the subscribers. slicer: a
    hwall_py.view.target_slice.TargetSlicer, or None for no map slice."""
    import rospy
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    from hwall.msg import HapticStatus, HapticTarget, SimTruth, UserState

    index = {name: i for i, name in enumerate(scene.joint_names)}
    last = {"reachable": False, "placement": None}

    def on_joints(msg):
        if len(msg.position) != len(msg.name):
            return
        q = [0.0] * len(index)
        for name, value in zip(msg.name, msg.position):
            if name in index:
                q[index[name]] = value
        if all(math.isfinite(v) for v in q):
            scene.set_joints(q)

    def on_status(msg):
        last["reachable"] = msg.reachable
        p = msg.panel_reference.position
        scene.set_status(msg.mode, msg.target_id, msg.reachable, msg.normal_force_n, msg.door_angle_rad,
                         (p.x, p.y, p.z), yaw_of_panel_normal(msg.panel_reference.orientation))

    def on_target(msg):
        c, h = msg.contact_point_m, msg.hinge_point_m
        scene.set_target(msg.kind, msg.wall_yaw_rad, (c.x, c.y, c.z), last["reachable"], (h.x, h.y, h.z))
        if slicer is not None:
            before = slicer.key
            points = slicer.points_for(msg.kind, msg.target_id, msg.wall_yaw_rad, (c.x, c.y, c.z))
            if slicer.key != before:
                scene.set_slice(points)

    def on_user(msg):
        scene.set_user((msg.head_m.x, msg.head_m.y, msg.head_m.z), (msg.palm_m.x, msg.palm_m.y, msg.palm_m.z),
                       msg.confidence > 0)

    def on_truth(msg):
        h, p = msg.head.position, msg.palm.position
        scene.set_truth((h.x, h.y, h.z), (p.x, p.y, p.z))

    def on_user_truth(msg):
        scene.set_truth((msg.head_m.x, msg.head_m.y, msg.head_m.z), (msg.palm_m.x, msg.palm_m.y, msg.palm_m.z))

    def on_tf(msg):
        for tf in msg.transforms:
            if tf.header.frame_id.lstrip("/") == "vr_world" and tf.child_frame_id.lstrip("/") == "world":
                t = tf.transform.translation
                placement = (round(t.x, 4), round(t.y, 4), round(yaw_of_quaternion(tf.transform.rotation), 5))
                if placement != last["placement"]:
                    last["placement"] = placement
                    scene.place_building(*placement)

    def on_doors(msg):
        if len(msg.name) == len(msg.position):
            scene.set_door_angles(dict(zip(msg.name, msg.position)))

    return [rospy.Subscriber("/iiwa/joint_states", JointState, on_joints, queue_size=1),
            rospy.Subscriber("/hwall/status", HapticStatus, on_status, queue_size=1),
            rospy.Subscriber("/hwall/target", HapticTarget, on_target, queue_size=1),
            rospy.Subscriber("/hwall/user", UserState, on_user, queue_size=1),
            rospy.Subscriber("/hwall/sim/truth", SimTruth, on_truth, queue_size=1),
            rospy.Subscriber("/hwall/sim/user_truth", UserState, on_user_truth, queue_size=1),
            rospy.Subscriber("/tf", TFMessage, on_tf, queue_size=10),
            rospy.Subscriber("/hwall/vr/doors", JointState, on_doors, queue_size=1)]


__all__ = ["connect", "yaw_of_panel_normal", "yaw_of_quaternion"]
