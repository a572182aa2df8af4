"""`hwall calibrate camera`: the depth camera's pose in the robot's base frame, without markers.

    hwall calibrate camera -o camera_calibration.yaml            # the simulated rig (use_sim_time)
    hwall calibrate camera -o cal.yaml --move-real-robot          # the real arm: it MOVES (see below)
    hwall calibrate camera -o cal.yaml --no-move                  # you bring the arm to each pose
    hwall calibrate camera -o cal.yaml --views views.npz          # again from views saved with --save-views

Live, it needs the controller, the camera and tf running (docs/tracking.md, "Camera
calibration"): the guess is tf's current base -> optical frame (the sim's nominal pose, or
robot.launch's camera_pose), the result is written as the camera's tf root in the base frame,
which the launch files publish with camera_calibration:=FILE. Nothing is written unless the
registration succeeds (exit 0); every refusal says why and exits 2.

Motion: the arm is moved only by the haptic controller, to the walls of the pose file, with the
controller's own limits. On a simulator (/use_sim_time true) that is the default; on a real arm
it is refused unless --move-real-robot is given (then: robot.launch dry_run:=false
first_run:=true targets:=none, the workspace clear, someone at the emergency stop), or
--no-move (the dry run: the arm floats and you move it by hand).
"""
from __future__ import annotations

import argparse
import datetime
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent.parent
DEFAULT_URDF = REPO / "description" / "hwall_rig.urdf"
DEFAULT_POSES = REPO / "launch_ros1" / "config" / "camera_calibration.yaml"
DEFAULT_CONTROLLER = REPO / "launch_ros1" / "config" / "controller.yaml"
JOINT_NAMES = [f"iiwa_joint_{j}" for j in range(1, 8)]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", type=Path, required=True, help="the calibration file to write (YAML)")
    p.add_argument("--urdf", type=Path, default=DEFAULT_URDF, help="the rig's URDF (default: the shipped one)")
    p.add_argument("--poses", type=Path, default=DEFAULT_POSES,
                   help="the arm's poses: walls for the controller (default launch_ros1/config/camera_calibration.yaml)")
    p.add_argument("--views", type=Path, default=None, help="calibrate from views saved earlier (no ROS)")
    p.add_argument("--save-views", type=Path, default=None, help="also save the captured views (.npz)")
    motion = p.add_mutually_exclusive_group()
    motion.add_argument("--no-move", action="store_true",
                        help="publish no targets: bring the arm to each pose yourself and press Enter")
    motion.add_argument("--move-real-robot", action="store_true",
                        help="allow moving a REAL arm (no /use_sim_time): the controller drives it to each pose")
    p.add_argument("--points-topic", default="/camera/depth/points")
    p.add_argument("--joints-topic", default="/iiwa/joint_states")
    p.add_argument("--base-frame", default="iiwa_link_0")
    p.add_argument("--camera-root", default="camera_link", help="the camera driver's tf root (the frame written)")
    p.add_argument("--optical-frame", default="camera_depth_optical_frame", help="the cloud's frame")
    p.add_argument("--min-views", type=int, default=3, help="fewer poses are refused (default 3)")
    p.add_argument("--controller-config", type=Path, default=DEFAULT_CONTROLLER,
                   help="its joint_stiffness_Nm_per_rad poses the links at q - tau_J / K, the controller's link-side "
                        "estimate (live: the running /controller's parameter first; default controller.yaml)")
    p.add_argument("--rigid-joints", action="store_true", help="pose the links at the measured q (no stiffness)")


def _capture(args) -> "Views":
    import rosgraph

    from hwall_py.calibration.capture import capture_views, load_poses
    from hwall_py.calibration.views import Views

    pf = load_poses(args.poses)
    if len(pf.poses) < args.min_views and not args.no_move:
        raise ValueError(f"{args.poses}: {len(pf.poses)} poses, at least {args.min_views} are needed (--min-views)")
    if not rosgraph.is_master_online():
        raise OSError(f"no ROS master at {rosgraph.get_master_uri()}: start the rig first (on the simulator: "
                      f"roslaunch hwall session.launch session:=$(rospack find hwall)/sessions/camera_calibration.yaml "
                      f"targets:=none camera:=true), or calibrate from saved views (--views FILE)")
    import rospy
    import tf2_ros

    rospy.init_node("hwall_calibrate_camera", anonymous=True, disable_signals=True)
    on_sim = bool(rospy.get_param("/use_sim_time", False))
    if not on_sim and not args.no_move and not args.move_real_robot:
        raise ValueError("this is not the simulator (/use_sim_time is not true): the calibration would MOVE THE REAL "
                         "ARM through the poses of " + str(args.poses) + ". Give --move-real-robot once robot.launch "
                         "runs with dry_run:=false first_run:=true targets:=none, the workspace is clear and someone "
                         "holds the emergency stop; or --no-move to bring the arm to each pose by hand (dry run)")
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)

    def lookup(parent, child):
        try:
            t = buffer.lookup_transform(parent, child, rospy.Time(0), rospy.Duration(5.0))
        except (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException) as e:
            raise ValueError(f"no tf from {parent} to {child} ({e}): the calibration starts from the camera's "
                             f"measured pose; give it (robot.launch camera_pose:=\"x y z yaw pitch roll\")")
        from hwall_py.calibration.extrinsics import rotation_from_xyzw

        X = np.eye(4)
        r, p = t.transform.rotation, t.transform.translation
        X[:3, :3] = rotation_from_xyzw([r.x, r.y, r.z, r.w])
        X[:3, 3] = [p.x, p.y, p.z]
        return X

    views = Views(joint_names=JOINT_NAMES, base_frame=args.base_frame, root_frame=args.camera_root,
                  optical_frame=args.optical_frame)
    views.X_BaseCamera_guess = lookup(args.base_frame, args.optical_frame)
    views.X_RootOptical = lookup(args.camera_root, args.optical_frame)
    capture_views(pf, views, args.points_topic, args.joints_topic, move=not args.no_move)
    return views


def joint_stiffness(args) -> list[float]:
    """K of the running controller (live), else of --controller-config; [] with --rigid-joints."""
    if args.rigid_joints:
        return []
    if args.views is None:
        import rospy

        if rospy.has_param("/controller/joint_stiffness_Nm_per_rad"):
            return [float(k) for k in rospy.get_param("/controller/joint_stiffness_Nm_per_rad")]
    import yaml

    try:
        config = yaml.safe_load(Path(args.controller_config).read_text()) or {}
    except OSError as e:
        raise ValueError(f"{args.controller_config}: cannot read the controller's configuration ({e.strerror}); "
                         f"give --controller-config FILE or --rigid-joints")
    return [float(k) for k in config.get("joint_stiffness_Nm_per_rad", []) or []]


def run(args: argparse.Namespace) -> int:
    from hwall_py import _core
    from hwall_py.calibration import extrinsics
    from hwall_py.calibration import views as views_io

    if args.output.exists() and args.output.is_dir():
        raise ValueError(f"{args.output} is a folder: give the calibration file's path (e.g. {args.output}/camera.yaml)")
    if not args.output.parent.is_dir():
        raise ValueError(f"{args.output.parent} does not exist: create it or give another --output")
    v = views_io.load(args.views) if args.views is not None else _capture(args)
    if args.save_views is not None:
        views_io.save(args.save_views, v)
    K = joint_stiffness(args)
    out = _core.calibrate_camera(str(args.urdf), v.joint_names, v.clouds, [np.asarray(q, float) for q in v.q_rad],
                                 np.asarray(v.X_BaseCamera_guess, float), min_views=args.min_views,
                                 joint_stiffness_Nm_per_rad=K,
                                 tau_J_Nm=[np.asarray(t, float) for t in v.tau_J_Nm] if K else [])
    if out["result"] != "ok":
        raise ValueError(f"calibration refused ({out['result']}): {out['diagnostic']}; nothing written")
    X_BaseOptical = np.asarray(out["X_BaseCamera"])
    X_BaseRoot = X_BaseOptical @ np.linalg.inv(v.X_RootOptical)
    fit = {
        "views": len(v.clouds),
        "rms_mm": round(1e3 * out["rms_m"], 2),
        "points_per_view": list(out["points_per_view"]),
        "iterations": out["iterations"],
        "correction_mm": round(1e3 * out["correction_m"], 2),
        "correction_deg": round(out["correction_deg"], 3),
        "joints": "q - tau_J / K" if K else "q as measured",
    }
    header = [f"hwall calibrate camera, {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC: "
              f"{v.root_frame} in {v.base_frame}, from {len(v.clouds)} arm poses (docs/tracking.md, \"Camera calibration\").",
              f"Use: roslaunch hwall robot.launch camera_calibration:={args.output.resolve()}"]
    extrinsics.write(args.output, X_BaseRoot, v.base_frame, v.root_frame, header, fit)
    print(f"hwall calibrate camera: wrote {args.output}: the camera moved {fit['correction_mm']} mm and "
          f"{fit['correction_deg']} deg from the guess; fit RMS {fit['rms_mm']} mm over {sum(fit['points_per_view'])} points")
    return 0
