"""hwall_vr_node: the VR side as a rospy node (docs/vr.md). Topics, parameters and timing only;
everything it decides is hwall_py.vr.vr_side.VrSide's.

Parameters (~):
  scene (str, required)              scenes/*.yaml
  map_path (str, required)           the reachability map (.hwmap) the controller uses
  base_in_world_m ([x, y, z], [0, 0, 0.84])   the robot base in the room (not rotated)
  station_in_world ([x, y, yaw_deg], [1.3, 0, 180])   where the user stands in the room (the avatar)
  axis_forward, axis_strafe, axis_turn (int, 1, 0, 3), button_turn_left/right (int, -1 = unused),
  scale_forward/strafe/turn (1), dead_zone (0.1), max_speed_mps (1.2), max_turn_rate_deg_s (60),
  body_radius_m (0.3)                the joystick and the avatar (hwall_py.vr.avatar.AvatarConfig)
  gaze_source (str, sim_truth)       sim_truth: the head orientation from /hwall/sim/truth (the
                                     simulated rig's stand-in for the HMD, as the scripted target
                                     source uses it); head_pose: /hwall/head_pose
                                     (geometry_msgs/PoseStamped, base frame, x axis = gaze); none:
                                     palm only
  redirect (bool, true)              false: no redirection (the baseline)
  rate_hz (double, 100)              /hwall/target at this rate and at once on a change
  end_s (double, 0)                  shut down at this time (sim time); 0: never
Subscribes /joy (sensor_msgs/Joy), /hwall/user (hwall/UserState, base frame), /hwall/status
(hwall/HapticStatus: the door leaf's angle). Publishes /hwall/target (hwall/HapticTarget, frame
iiwa_link_0), /tf (vr_world -> world), /hwall/vr/avatar (geometry_msgs/PoseStamped in vr_world),
/hwall/vr/doors (sensor_msgs/JointState: door ids, leaf angles in rad), /hwall/vr/redirection
(std_msgs/Float64: the avatar's injected turn summed since the start, rad), /hwall/vr/touch
(std_msgs/String, latched: the verdict when it or its object changes: "serving ID", "waiting: ID: ...",
"not served: ID: ...", "" for no touch).
"""

from __future__ import annotations

import math
import threading

import numpy as np

BASE_FRAME = "iiwa_link_0"


def _quat_z(yaw: float):
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def gaze_from_quaternion(w: float, x: float, y: float, z: float):
    """The head frame's x axis (the gaze, as the scripted target source reads SimTruth's head) of
    an orientation quaternion, or None for a zero quaternion."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n < 0.5:
        return None
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])


def main() -> int:
    import rospy
    from geometry_msgs.msg import PoseStamped, TransformStamped
    from hwall.msg import HapticStatus, HapticTarget, UserState
    from sensor_msgs.msg import JointState, Joy
    from std_msgs.msg import Float64, String
    from tf2_msgs.msg import TFMessage

    from hwall_py.maps.reachability import ReachabilityMap
    from hwall_py.vr.avatar import AvatarConfig, command_from_joy
    from hwall_py.vr.geometry import Pose2
    from hwall_py.vr.intent import IntentConfig, IntentKind
    from hwall_py.vr.redirection import RedirectionConfig
    from hwall_py.vr.scene import SceneError, load_scene
    from hwall_py.vr.vr_side import UserSample, VrSide

    rospy.init_node("hwall_vr_node")
    name = "hwall_vr_node"

    def fatal(text: str) -> int:
        rospy.logfatal(f"{name}: {text}")
        return 1

    scene_path = rospy.get_param("~scene", "")
    map_path = rospy.get_param("~map_path", "")
    if not scene_path or not map_path:
        return fatal("set ~scene (scenes/*.yaml) and ~map_path (the controller's .hwmap), e.g. "
                     "_scene:=$(rospack find hwall)/scenes/test.yaml")
    try:
        scene = load_scene(scene_path)
        reach_map = ReachabilityMap.load(map_path)
        base = [float(v) for v in rospy.get_param("~base_in_world_m", [0.0, 0.0, 0.84])]
        sx, sy, syaw = (float(v) for v in rospy.get_param("~station_in_world", [1.3, 0.0, 180.0]))
        avatar_cfg = AvatarConfig(
            axis_forward=int(rospy.get_param("~axis_forward", 1)), axis_strafe=int(rospy.get_param("~axis_strafe", 0)),
            axis_turn=int(rospy.get_param("~axis_turn", 3)),
            button_turn_left=int(rospy.get_param("~button_turn_left", -1)),
            button_turn_right=int(rospy.get_param("~button_turn_right", -1)),
            scale_forward=float(rospy.get_param("~scale_forward", 1.0)),
            scale_strafe=float(rospy.get_param("~scale_strafe", 1.0)),
            scale_turn=float(rospy.get_param("~scale_turn", 1.0)),
            dead_zone=float(rospy.get_param("~dead_zone", 0.1)),
            max_speed_mps=float(rospy.get_param("~max_speed_mps", 1.2)),
            max_turn_rate_rad_s=math.radians(float(rospy.get_param("~max_turn_rate_deg_s", 60.0))),
            body_radius_m=float(rospy.get_param("~body_radius_m", 0.3)),
            station_in_world=Pose2(sx, sy, math.radians(syaw)))
    except (SceneError, ValueError, TypeError) as error:
        return fatal(str(error))
    gaze_source = rospy.get_param("~gaze_source", "sim_truth")
    if gaze_source not in ("sim_truth", "head_pose", "none"):
        return fatal(f"~gaze_source is {gaze_source!r}; use sim_truth, head_pose or none")
    rate_hz = float(rospy.get_param("~rate_hz", 100.0))
    end_s = float(rospy.get_param("~end_s", 0.0))
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        return fatal(f"~rate_hz must be > 0, got {rate_hz}")
    vr = VrSide(scene, reach_map, avatar_cfg, IntentConfig(use_gaze=gaze_source != "none"),
                RedirectionConfig(base_in_world_m=tuple(base)), redirect=bool(rospy.get_param("~redirect", True)))
    rospy.loginfo(f"{name}: scene '{scene.name}' ({len(scene.walls)} walls, {len(scene.doors)} doors), map {map_path}, "
                  f"gaze from {gaze_source}")

    lock = threading.Lock()
    state = {"gaze": None, "last_kind": None, "last_id": None, "next_pub": 0.0, "verdict": None, "joy_error": None}
    target_pub = rospy.Publisher("/hwall/target", HapticTarget, queue_size=10)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=10)
    avatar_pub = rospy.Publisher("/hwall/vr/avatar", PoseStamped, queue_size=10)
    doors_pub = rospy.Publisher("/hwall/vr/doors", JointState, queue_size=10)
    touch_pub = rospy.Publisher("/hwall/vr/touch", String, queue_size=10, latch=True)
    redirection_pub = rospy.Publisher("/hwall/vr/redirection", Float64, queue_size=10)

    def on_joy(msg):
        try:
            command = command_from_joy(avatar_cfg, msg.axes, msg.buttons)
        except ValueError as error:
            if state["joy_error"] != str(error):
                state["joy_error"] = str(error)
                rospy.logerr(f"{name}: {error}")
            return
        with lock:
            vr.on_stick(command)

    def on_status(msg):
        with lock:
            vr.on_status(msg.header.stamp.to_sec(), msg.target_id, msg.door_angle_rad)

    def set_gaze(q):
        gaze = gaze_from_quaternion(q.w, q.x, q.y, q.z)
        if gaze is not None:
            with lock:
                state["gaze"] = gaze

    def on_truth(msg):
        set_gaze(msg.head.orientation)

    def on_head_pose(msg):
        if msg.header.frame_id != BASE_FRAME:
            rospy.logerr_throttle(5.0, f"{name}: /hwall/head_pose in frame '{msg.header.frame_id}', not "
                                       f"'{BASE_FRAME}'; ignored")
            return
        set_gaze(msg.pose.orientation)

    def on_user(msg):
        if msg.header.frame_id != BASE_FRAME:
            rospy.logerr_throttle(5.0, f"{name}: /hwall/user in frame '{msg.header.frame_id}', not '{BASE_FRAME}'; "
                                       f"ignored")
            return
        t = msg.header.stamp.to_sec()
        with lock:
            user = UserSample(t, np.array([msg.head_m.x, msg.head_m.y, msg.head_m.z]),
                              np.array([msg.palm_m.x, msg.palm_m.y, msg.palm_m.z]),
                              np.array([msg.palm_velocity_mps.x, msg.palm_velocity_mps.y, msg.palm_velocity_mps.z]),
                              state["gaze"], float(msg.confidence))
            step = vr.step(user)
            doors = dict(vr.door_angles_rad)
            pose = vr.avatar.pose
            injected = vr.injected_rad_total
        stamp = msg.header.stamp
        tgt = step.target
        changed = (tgt.kind, tgt.target_id) != (state["last_kind"], state["last_id"])
        if changed or t >= state["next_pub"]:
            state["next_pub"] = max(state["next_pub"] + 1.0 / rate_hz, t)
            state["last_kind"], state["last_id"] = tgt.kind, tgt.target_id
            out = HapticTarget()
            out.header.stamp = stamp
            out.header.frame_id = BASE_FRAME
            out.kind = int(tgt.kind)
            out.target_id = int(tgt.target_id)
            out.wall_yaw_rad = float(tgt.wall_yaw_rad)
            out.sample_index = int(tgt.sample_index)
            out.contact_point_m.x, out.contact_point_m.y, out.contact_point_m.z = (float(v) for v in tgt.contact_point_m)
            out.hinge_point_m.x, out.hinge_point_m.y, out.hinge_point_m.z = (float(v) for v in tgt.hinge_point_m)
            out.door_width_m = float(tgt.door_width_m)
            out.door_stiffness_n_per_m = float(tgt.door_stiffness_n_per_m)
            out.door_damping_n_s_per_m = float(tgt.door_damping_n_s_per_m)
            target_pub.publish(out)
            if changed:
                kind = IntentKind(tgt.kind).name
                rospy.loginfo(f"{name}: t = {t:.3f} s: target {tgt.target_id} {kind} {tgt.object_id or ''}")
            X = step.X_VrWorldWorld
            tf = TransformStamped()
            tf.header.stamp = stamp
            tf.header.frame_id = "vr_world"
            tf.child_frame_id = "world"
            tf.transform.translation.x, tf.transform.translation.y = X.x_m, X.y_m
            (tf.transform.rotation.x, tf.transform.rotation.y, tf.transform.rotation.z,
             tf.transform.rotation.w) = _quat_z(X.yaw_rad)
            tf_pub.publish(TFMessage([tf]))
            a = PoseStamped()
            a.header.stamp = stamp
            a.header.frame_id = "vr_world"
            a.pose.position.x, a.pose.position.y = pose.x_m, pose.y_m
            a.pose.orientation.x, a.pose.orientation.y, a.pose.orientation.z, a.pose.orientation.w = _quat_z(pose.yaw_rad)
            avatar_pub.publish(a)
            js = JointState()
            js.header.stamp = stamp
            js.name = list(doors)
            js.position = [float(v) for v in doors.values()]
            doors_pub.publish(js)
            redirection_pub.publish(Float64(injected))
        key = step.verdict.split(":")[:2]  # what and which object; the details change every step
        if key != state["verdict"]:
            state["verdict"] = key
            touch_pub.publish(String(step.verdict))
            if step.verdict.startswith("not served"):
                rospy.logwarn(f"{name}: t = {t:.3f} s: {step.verdict}")
        if end_s > 0.0 and t >= end_s:
            rospy.loginfo(f"{name}: end_s {end_s} s reached; shutting down")
            rospy.signal_shutdown("end_s")

    rospy.Subscriber("/joy", Joy, on_joy, queue_size=10)
    rospy.Subscriber("/hwall/status", HapticStatus, on_status, queue_size=10)
    rospy.Subscriber("/hwall/user", UserState, on_user, queue_size=10, tcp_nodelay=True)
    if gaze_source == "sim_truth":
        from hwall.msg import SimTruth
        rospy.Subscriber("/hwall/sim/truth", SimTruth, on_truth, queue_size=10, tcp_nodelay=True)
    elif gaze_source == "head_pose":
        rospy.Subscriber("/hwall/head_pose", PoseStamped, on_head_pose, queue_size=10)
    rospy.spin()
    return 0
