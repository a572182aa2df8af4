"""Capturing the calibration's views over ROS: topics and timing only.

For each pose of the pose file (launch_ros1/config/camera_calibration.yaml: walls in the base
frame) the haptic controller is sent that wall on /hwall/target (hwall/HapticTarget, 20 Hz,
as a session's target source does) and moves the arm there with its own limits; once every
joint has been slower than still_rad_s for settle_s, the next cloud on the points topic is
taken with the joint state nearest its stamp. With move=False nothing is published: the
operator brings the arm to each pose (by hand in robot.launch's dry run, where the arm
floats) and presses Enter; the capture then waits for the arm to be still the same way.
After the last pose NONE is sent: the board holds where it is.
"""
from __future__ import annotations

import bisect
import threading
from dataclasses import dataclass

import numpy as np

from hwall_py.calibration.views import Views

BASE_FRAME = "iiwa_link_0"


@dataclass
class Pose:
    contact_m: tuple[float, float, float]
    yaw_deg: float


@dataclass
class PoseFile:
    poses: list[Pose]
    settle_s: float
    still_rad_s: float
    move_timeout_s: float


def load_poses(path) -> PoseFile:
    import yaml

    try:
        data = yaml.safe_load(open(path))
    except OSError as e:
        raise ValueError(f"{path}: cannot read the pose file ({e.strerror})")
    try:
        poses = [Pose(tuple(float(c) for c in p["contact_m"]), float(p["yaw_deg"])) for p in data["poses"]]
        pf = PoseFile(poses, float(data["settle_s"]), float(data["still_rad_s"]), float(data["move_timeout_s"]))
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: a pose file has poses (each contact_m [x, y, z] and yaw_deg), settle_s, "
                         f"still_rad_s and move_timeout_s (see launch_ros1/config/camera_calibration.yaml): {e}")
    if any(len(p.contact_m) != 3 for p in poses) or pf.settle_s <= 0 or pf.still_rad_s <= 0 or pf.move_timeout_s <= 0:
        raise ValueError(f"{path}: contact_m is 3 numbers; settle_s, still_rad_s, move_timeout_s are > 0")
    return pf


def cloud_points(msg) -> np.ndarray:
    """N x 3 float32 of a PointCloud2 with float32 x, y, z at offsets 0, 4, 8 (NaN kept)."""
    offsets = {f.name: (f.offset, f.datatype) for f in msg.fields}
    if any(offsets.get(n) != (o, 7) for n, o in (("x", 0), ("y", 4), ("z", 8))):
        raise ValueError(f"the cloud's fields are not float32 x, y, z at offsets 0, 4, 8 "
                         f"({[f.name for f in msg.fields]}): give the depth camera's xyz cloud")
    n = msg.width * msg.height
    raw = np.frombuffer(msg.data, dtype=np.uint8, count=n * msg.point_step).reshape(n, msg.point_step)
    return raw[:, :12].copy().view(np.float32).reshape(n, 3)


class Capture:
    def __init__(self, points_topic: str, joints_topic: str, joint_names: list[str]):
        import rospy
        from sensor_msgs.msg import JointState, PointCloud2

        self._lock = threading.Lock()
        self._joints: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []  # (stamp, q, qdot, tau_J), by stamp
        self._cloud = None
        self._names = joint_names
        self._order = None
        self._joint_sub = rospy.Subscriber(joints_topic, JointState, self._on_joints, queue_size=200)
        self._cloud_sub = rospy.Subscriber(points_topic, PointCloud2, self._on_cloud, queue_size=1, buff_size=2 ** 24)

    def _on_joints(self, msg) -> None:
        if self._order is None:
            missing = [n for n in self._names if n not in msg.name]
            if missing:
                return
            self._order = [list(msg.name).index(n) for n in self._names]
        q = np.array([msg.position[i] for i in self._order])
        qd = np.array([msg.velocity[i] for i in self._order]) if len(msg.velocity) == len(msg.name) else np.zeros(len(q))
        tau = np.array([msg.effort[i] for i in self._order]) if len(msg.effort) == len(msg.name) else np.full(len(q), np.nan)
        with self._lock:
            self._joints.append((msg.header.stamp.to_sec(), q, qd, tau))
            if len(self._joints) > 20000:
                del self._joints[:10000]

    def _on_cloud(self, msg) -> None:
        with self._lock:
            self._cloud = msg

    def latest_joints(self):
        with self._lock:
            return self._joints[-1] if self._joints else None

    def joints_near(self, stamp_s: float):
        with self._lock:
            stamps = [j[0] for j in self._joints]
            k = bisect.bisect_left(stamps, stamp_s)
            best = min((i for i in (k - 1, k) if 0 <= i < len(stamps)), key=lambda i: abs(stamps[i] - stamp_s),
                       default=None)
            return None if best is None else self._joints[best]

    def take(self, pf: PoseFile, label: str):
        """Waits until the arm is still for settle_s, then the next cloud and its nearest joints."""
        import rospy

        t0 = rospy.Time.now().to_sec()
        still_since = None
        while not rospy.is_shutdown():
            now = rospy.Time.now().to_sec()
            j = self.latest_joints()
            if j is not None and np.max(np.abs(j[2])) < pf.still_rad_s:
                still_since = now if still_since is None else still_since
            else:
                still_since = None
            if still_since is not None and now - still_since >= pf.settle_s:
                break
            if now - t0 > pf.move_timeout_s:
                raise ValueError(f"{label}: the arm was not still (every joint below {pf.still_rad_s} rad/s for "
                                 f"{pf.settle_s} s) within {pf.move_timeout_s} s"
                                 + (" (no joint states)" if j is None else "")
                                 + ": is the controller running and the pose reachable (hwall map query)?")
            rospy.sleep(0.02)
        with self._lock:
            self._cloud = None
        while not rospy.is_shutdown():
            with self._lock:
                msg = self._cloud
            if msg is not None:
                break
            if rospy.Time.now().to_sec() - t0 > pf.move_timeout_s + 5.0:
                raise ValueError(f"{label}: no cloud on the points topic: is the camera running?")
            rospy.sleep(0.02)
        stamp = msg.header.stamp.to_sec()
        j = self.joints_near(stamp)
        if j is None or abs(j[0] - stamp) > 0.1:
            raise ValueError(f"{label}: no joint state within 0.1 s of the cloud's stamp: are the camera's and the "
                             f"robot's clocks the same (use_sim_time)?")
        return msg, j[1], j[3]


def target_message(pose: Pose | None, target_id: int):
    import math

    import rospy
    from hwall.msg import HapticTarget

    msg = HapticTarget()
    msg.header.stamp = rospy.Time.now()
    msg.header.frame_id = BASE_FRAME
    if pose is None:
        msg.kind = HapticTarget.NONE
        return msg
    msg.kind = HapticTarget.STATIC_WALL
    msg.target_id = target_id
    msg.wall_yaw_rad = math.radians(pose.yaw_deg)
    msg.sample_index = -1
    msg.contact_point_m.x, msg.contact_point_m.y, msg.contact_point_m.z = pose.contact_m
    return msg


def capture_views(pf: PoseFile, views: Views, points_topic: str, joints_topic: str, move: bool,
                  log=print) -> None:
    """Fills views.clouds and views.q_rad, one per pose (move) or per Enter (not move)."""
    import rospy
    from hwall.msg import HapticTarget

    cap = Capture(points_topic, joints_topic, views.joint_names)
    pub = rospy.Publisher("/hwall/target", HapticTarget, queue_size=10) if move else None
    current = {"msg": None}
    stop = threading.Event()

    def stream():
        rate = rospy.Rate(20.0)
        while not stop.is_set() and not rospy.is_shutdown():
            if current["msg"] is not None:
                current["msg"].header.stamp = rospy.Time.now()
                pub.publish(current["msg"])
            rate.sleep()

    thread = threading.Thread(target=stream, daemon=True) if move else None
    if thread:
        thread.start()
    try:
        for k, pose in enumerate(pf.poses):
            label = f"pose {k + 1} of {len(pf.poses)}"
            if move:
                log(f"hwall calibrate camera: {label}: the board to the wall at {list(pose.contact_m)} m, "
                    f"yaw {pose.yaw_deg} deg")
                current["msg"] = target_message(pose, 9000 + k)
                rospy.sleep(0.5)  # the controller takes it, the arm starts
            else:
                input(f"hwall calibrate camera: bring the arm to {label} (by hand), then press Enter ")
            msg, q, tau = cap.take(pf, label)
            if msg.header.frame_id != views.optical_frame:
                raise ValueError(f"{label}: the cloud is in '{msg.header.frame_id}', the calibration expects "
                                 f"'{views.optical_frame}' (--optical-frame)")
            views.clouds.append(cloud_points(msg))
            views.q_rad.append(q)
            views.tau_J_Nm.append(tau)
            log(f"hwall calibrate camera: {label}: cloud of {msg.width} x {msg.height} at t = "
                f"{msg.header.stamp.to_sec():.3f} s, q_deg = {np.round(np.degrees(q), 1).tolist()}")
    finally:
        if move:
            current["msg"] = target_message(None, 0)  # NONE: the board holds where it is
            rospy.sleep(0.2)
            stop.set()
