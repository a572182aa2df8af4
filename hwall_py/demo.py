"""`make demo`: a walk through the virtual gym on the simulated rig, recorded and reported.

It says in two lines which rig and map it uses, then runs the session (default
sessions/gym.yaml) through hwall_py.session.run: the DART simulator, the haptic controller, the
VR side (hwall_vr_node in scenes/gym.yaml: the avatar, touch intent, redirection, the targets)
and the virtual user (hwall_virtual_user, tours/gym.yaml: the simulated person drives the avatar
with a scripted joystick, looks, reaches and pushes, seeing the gym through the VR side's
current transform with its own reaction delay), in roslaunch on a private master, recorded by
this process. It prints the per-touch summary table and the VR side's per-touch table (intent
lead time, redirection angle, whether each touch was served: hwall_py/vr/touch_log.py) and
writes the report (summary.txt, summary.json, vr_touches.json, plots, recording.npz) into
REPORT_DIR, whose path it prints (docs/session_report.md). It also records the session to a
rosbag (session.bag) and checks that the bag's report equals the live one
(`bag_report_matches`). Needs the build's ROS environment (source build/devel/setup.bash, as
`make demo` does).

--targets vr (make demo WALK=1) runs the walk through the virtual gym instead (sessions/gym.yaml,
the VR side and the virtual user); --targets script (the default) is the scripted session
(sessions/demo.yaml, its walls and door listed in the session file, no VR side).
--tour prints the older tour instead (no ROS): the rig's frames, limits and home pose, and
answers from the reachability map (named touches and a batch of random points), with a
copy in REPORT_DIR/summary.txt.
"""
from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import math
import sys
from pathlib import Path

import numpy as np

from hwall_py.description import DEFAULT_URDF_PATH, FLANGE_LINK, PANEL_LINK
from hwall_py.maps.reachability import LookupStatus, ReachabilityMap

REPO = Path(__file__).resolve().parent.parent
DEFAULT_MAP = REPO / "maps" / "iiwa7_board_roll_fixed.hwmap"
# The H-Wall authors' home posture (shared/reference/iiwa7_r800.md): the board upright,
# facing straight ahead (+x of iiwa_link_0).
HOME_POSTURE_DEG = (0.0, 30.0, 0.0, -90.0, 0.0, -30.0, 0.0)


def _vec(v: np.ndarray, digits: int = 4) -> str:
    return "(" + ", ".join(f"{x:+.{digits}f}" for x in v) + ")"


def tour_rig(urdf_path: Path) -> np.ndarray:
    """Prints the rig; returns X_BasePanel at the home posture."""
    from hwall_py._core import RobotModel

    text = urdf_path.read_bytes()
    model = RobotModel(str(urdf_path))
    print(f"== rig: {urdf_path.relative_to(REPO) if urdf_path.is_relative_to(REPO) else urdf_path}"
          f" (sha256 {hashlib.sha256(text).hexdigest()[:16]}...)")
    print(f"chain {model.base_frame} -> {model.tip_frame}: {model.num_joints} joints; frames "
          + ", ".join(model.frame_names))
    print(f"  {'joint':<14}{'lower deg':>10}{'upper deg':>10}{'speed deg/s':>13}{'torque Nm':>11}")
    for name, lo, hi, v, t in zip(model.joint_names, model.lower_limits_rad, model.upper_limits_rad,
                                  model.velocity_limits_rad_s, model.effort_limits_nm):
        print(f"  {name:<14}{math.degrees(lo):>10.1f}{math.degrees(hi):>10.1f}"
              f"{math.degrees(v):>13.1f}{t:>11.1f}")
    zero = np.zeros(model.num_joints)
    X_BaseFlange0 = model.fk(zero, frame=FLANGE_LINK)
    print(f"flange ({FLANGE_LINK}) at q = 0: {X_BaseFlange0[2, 3]:.4f} m above {model.base_frame}")
    q_home = np.radians(HOME_POSTURE_DEG)
    X_BasePanel = model.fk(q_home, frame=PANEL_LINK)
    n = X_BasePanel[:3, 2]
    print(f"home posture q = {HOME_POSTURE_DEG} deg:")
    print(f"  panel origin in {model.base_frame}: {_vec(X_BasePanel[:3, 3])} m")
    print(f"  panel normal (z): {_vec(n)}, yaw {math.degrees(math.atan2(n[1], n[0])):+.2f} deg;"
          f" panel x {_vec(X_BasePanel[:3, 0])}, y {_vec(X_BasePanel[:3, 1])}")
    return X_BasePanel


def tour_map(map_path: Path, X_BasePanel_home: np.ndarray, rng: np.random.Generator) -> None:
    m = ReachabilityMap.load(map_path)
    contents = m.contents()
    print(f"== map: {map_path.relative_to(REPO) if map_path.is_relative_to(REPO) else map_path}")
    print("  " + contents.describe().replace("\n", "\n  "))
    p_home = X_BasePanel_home[:3, 3]
    touches = [
        ("home posture's panel, as a pose", None, p_home),
        ("wall ahead, at arm's length", 0.0, np.array([0.90, 0.0, 0.40])),
        ("wall turned 20 deg (snaps to 15)", 20.0, np.array([0.85, 0.25, 0.50])),
        ("wall turned -52 deg (snaps to -45)", -52.0, np.array([0.80, -0.40, 0.30])),
        ("near the edge of the reach", -52.0, np.array([0.85, -0.55, 0.45])),
        ("wall beside the robot", 0.0, np.array([0.20, 0.70, 0.30])),
        ("too close: the elbow cannot fold so far", 0.0, np.array([0.60, 0.0, 0.40])),
        ("too far ahead", 0.0, np.array([1.40, 0.0, 0.40])),
        ("above the arm's reach", 0.0, np.array([0.50, 0.0, 1.35])),
        ("not a number", 0.0, np.array([math.nan, 0.0, 0.4])),
    ]
    print("== queries (panel centre in the base frame, wall yaw in degrees)")
    print(f"  {'touch':<40}{'yaw':>6}  {'point m':<26}{'sample':>7}{'turn avatar':>12}  "
          f"{'answer':<14}{'to boundary':>12}")
    for label, yaw_deg, p in touches:
        if yaw_deg is None:
            r = m.query_pose(X_BasePanel_home)
            yaw_deg = round(math.degrees(math.atan2(X_BasePanel_home[1, 2], X_BasePanel_home[0, 2])), 6) + 0.0
        else:
            r = m.query(math.radians(yaw_deg), p.reshape(1, 3))
        i = int(r.sample_index[0])
        sample = f"{math.degrees(m.yaw_samples_rad[i]):+.0f}" if i >= 0 else "-"
        distance = float(r.boundary_distance_m[0])
        turn = float(r.redirection_rad[0])
        turn_text = f"{math.degrees(turn):+.1f} deg" if math.isfinite(turn) else "-"
        print(f"  {label:<40}{yaw_deg:>+6.0f}  {_vec(p, 2):<26}{sample:>7}"
              f"{turn_text:>12}  "
              f"{LookupStatus(int(r.status[0])).name:<14}"
              f"{(f'{distance * 1000:+.0f} mm' if math.isfinite(distance) else '-'):>12}")
    count = 1_000_000
    lo = np.array([contents.d_grid.origin_m, -1.2, contents.z_grid.origin_m])
    hi = np.array([contents.d_grid.last(), 1.2, contents.z_grid.last()])
    points = rng.uniform(lo, hi, size=(count, 3))
    print(f"== batch: {count:,} random panel positions in the box {_vec(lo, 2)} .. {_vec(hi, 2)} m")
    for i, yaw in enumerate(m.yaw_samples_rad):
        share = float(np.mean(m.reachable(yaw, points)))
        print(f"  yaw {math.degrees(yaw):+6.1f} deg: {100 * share:5.1f} % reachable;"
              f" stored reachable volume {_reachable_volume_m3(contents, i):.3f} m^3")


def _reachable_volume_m3(contents, sample_index: int) -> float:
    """Volume of the panel-centre positions one orientation's stored intervals cover: the sum
    of their lengths times the d and z spacings (a midpoint rule over the grid)."""
    nodes_per_sample = contents.d_grid.count * contents.z_grid.count
    begin = contents.node_begin[sample_index * nodes_per_sample]
    end = contents.node_begin[(sample_index + 1) * nodes_per_sample]
    lengths = contents.intervals_m[begin:end, 1] - contents.intervals_m[begin:end, 0]
    return float(np.sum(lengths) * contents.z_grid.spacing_m * contents.d_grid.spacing_m)


DEFAULT_SESSION = REPO / "sessions" / "gym.yaml"
SCRIPTED_SESSION = REPO / "sessions" / "demo.yaml"
DEFAULT_SCENE = REPO / "scenes" / "gym.yaml"
DEFAULT_TOUR = REPO / "tours" / "gym.yaml"
STATION_IN_WORLD = "[1.3, 0.0, 180.0]"  # scenarios/gym_walk.yaml's start: the user stands there
VR_END_S = 74.0  # the walk's cap (sim s), inside scenarios/gym_walk.yaml's 75 s stand
VR_TOUCHES = "vr_touches.json"
# Where the session's /hwall/user comes from (session.launch tracking:=): truth until the demo's
# checks pass on the tracker (docs/tracking.md, "The loop on the tracker"); --tracking camera
# runs hwall_tracker_node on the simulated Kinect.
DEFAULT_TRACKING = "truth"


def describe_setup(urdf_path: Path, map_path: Path) -> None:
    """Two lines: the rig's chain and the map's identity and samples."""
    from hwall_py._core import RobotModel

    model = RobotModel(str(urdf_path))
    contents = ReachabilityMap.load(map_path).contents()
    samples = ", ".join(f"{math.degrees(y):+.0f}" for y in contents.yaw_samples_rad)
    print(f"rig: {_short(urdf_path)}: {model.base_frame} -> {model.tip_frame}, {model.num_joints} joints")
    print(f"map: {_short(map_path)}: yaw samples {samples} deg; {contents.d_grid.count} planes of "
          f"{contents.z_grid.count} heights each")


def _short(path: Path) -> Path:
    path = Path(path).resolve()
    return path.relative_to(REPO) if path.is_relative_to(REPO) else path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--urdf", type=Path, default=DEFAULT_URDF_PATH, help="robot description")
    parser.add_argument("--map", type=Path, default=DEFAULT_MAP, help="reachability map (.hwmap)")
    parser.add_argument("--report-dir", type=Path, default=REPO / "build" / "demo", help="where the report goes")
    parser.add_argument("--session", type=Path, help="the session to run (sessions/*.yaml; default "
                        "sessions/demo.yaml, with --targets vr sessions/gym.yaml)")
    # The scripted session stays the default until the gym walk is reliable: at the session 10
    # merge the walk's door was not served (its target refused as invalid door geometry, the
    # door never swung) and tests/ros/experimental/gym_walk.test failed on it (docs/vr.md).
    parser.add_argument("--targets", choices=("vr", "script"), default="script",
                        help="script: the session's scripted targets (default, make demo: sessions/demo.yaml); vr: "
                        "the gym walk, the VR side and the virtual user (make demo WALK=1; not yet reliable, docs/vr.md)")
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE, help="--targets vr: the scene (scenes/*.yaml)")
    parser.add_argument("--vr-tour", type=Path, default=DEFAULT_TOUR,
                        help="--targets vr: the virtual user's tour (tours/*.yaml)")
    parser.add_argument("--real-time-factor", type=float, default=1.0,
                        help="simulation speed: 1 = real time, 0 = as fast as the machine allows")
    parser.add_argument("--tracking", choices=("camera", "truth"), default=DEFAULT_TRACKING,
                        help="where /hwall/user (the controller's and the target source's hand) comes from: camera = "
                        "hwall_tracker_node on the simulated Kinect, truth = the simulator's (session.launch tracking:=; "
                        f"default {DEFAULT_TRACKING}; make demo TRACKING=...)")
    parser.add_argument("--view", action="store_true", help="also show the session in the web viewer (prints its URL)")
    parser.add_argument("--view-port", type=int, default=8080, help="--view: the viewer's port")
    parser.add_argument("--tour", action="store_true", help="the rig-and-map tour instead of a session (no ROS)")
    parser.add_argument("--seed", type=int, default=1, help="--tour: seed of the random batch of points")
    args = parser.parse_args(argv)
    if not args.map.exists():
        print(f"demo: no map at {args.map}; build one with `hwall map build -o {args.map}`", file=sys.stderr)
        return 2
    if args.tour:
        return _tour(args)
    from hwall_py.session.run import SessionError, run_session

    session = args.session or (DEFAULT_SESSION if args.targets == "vr" else SCRIPTED_SESSION)
    launch_args = []
    touch_log = args.report_dir.resolve() / VR_TOUCHES
    if args.targets == "vr":
        for what, path in (("scene", args.scene), ("tour", args.vr_tour)):
            if not path.is_file():
                print(f"demo: no {what} file {path}", file=sys.stderr)
                return 2
        args.report_dir.mkdir(parents=True, exist_ok=True)
        touch_log.unlink(missing_ok=True)  # an earlier run's must not pass for this one's
        launch_args = ["targets:=vr", f"scene:={args.scene.resolve()}", f"tour:={args.vr_tour.resolve()}",
                       f"station_in_world:={STATION_IN_WORLD}", f"touch_log:={touch_log}", f"vr_end_s:={VR_END_S:g}"]
        print(f"hwall demo: a walk through the virtual {args.scene.stem} ({_short(args.vr_tour)}) on the simulated rig")
    else:
        print("hwall demo: one scripted haptic session of the simulated rig")
    launch_args.append(f"tracking:={args.tracking}")
    print(f"hwall demo: the user's hand from {'the depth-camera tracker' if args.tracking == 'camera' else 'the simulator truth'} "
          f"(tracking:={args.tracking})")
    describe_setup(Path(args.urdf), args.map)
    try:
        code = run_session(session, args.report_dir, args.real_time_factor, args.map, record_bag=True,
                           launch_args=launch_args, view=args.view, view_port=args.view_port)
    except SessionError as error:
        print(error, file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        print("demo: interrupted; every child process was stopped", file=sys.stderr)
        return 130
    if code == 0 and args.targets == "vr":
        code = _vr_touches(touch_log)
    return code if code != 0 else _check_bag_report(args.report_dir)


def _vr_touches(path: Path) -> int:
    """The VR side's per-touch table (hwall_py/vr/touch_log.py) from the virtual user's log."""
    import json

    from hwall_py.vr.touch_log import TouchFigures, format_table

    if not path.is_file():
        print(f"demo: the virtual user wrote no {path} (did its tour end? see launch.log)", file=sys.stderr)
        return 1
    touches = [TouchFigures(**{k: (math.nan if v is None else v) for k, v in t.items()})
               for t in json.loads(path.read_text())["touches"]]
    print("VR side, per touch (lead: intent lead time, from the first target of the touch's object to contact; redir: "
          "the avatar turn injected for it; resid: the wall's yaw left off its sample at contact; board first: the "
          "board at rest at its goal when the hand arrived, board lead: since when; hand, board: their speeds at "
          "contact):")
    print(format_table(touches))
    served = [t.served for t in touches]
    print(f"touches_served_pct: {100.0 * sum(served) / len(served):.1f}  ({sum(served)} of {len(served)} touches of "
          f"the walk; unserved and announced in advance: {sum(t.announced and not t.served for t in touches)})")
    first = [t.board_first for t in touches if t.served]
    if first:
        print(f"board_first_pct: {100.0 * sum(first) / len(first):.1f}  (of the served touches, the board in place "
              f"before the hand)")
    return 0


def _check_bag_report(report_dir: Path) -> int:
    """The session's rosbag reported again must give the live report (issue 16's figure)."""
    from hwall_py.session.bag import bag_report_differences
    from hwall_py.session.run import BAG_NAME

    differences, outside = bag_report_differences(report_dir / BAG_NAME, report_dir / "recording.npz")
    print(f"bag_report_matches: {int(not differences)}  (over the time both recorders listened; outside it "
          + ", ".join(f"{count} {stream}" for stream, count in outside.items()) + " messages)")
    for line in differences[:20]:
        print(f"  bag report differs: {line}")
    return 0 if not differences else 1


def _tour(args) -> int:
    out = io.StringIO()
    with contextlib.redirect_stdout(_Tee(sys.stdout, out)):
        print("hwall demo: the rig's description and its reachability map")
        X_BasePanel_home = tour_rig(Path(args.urdf))
        tour_map(args.map, X_BasePanel_home, np.random.default_rng(args.seed))
    args.report_dir.mkdir(parents=True, exist_ok=True)
    (args.report_dir / "summary.txt").write_text(out.getvalue())
    print(f"report: {args.report_dir / 'summary.txt'}")
    return 0


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self._streams = streams

    def write(self, text: str) -> int:
        for stream in self._streams:
            stream.write(text)
        return len(text)


if __name__ == "__main__":
    sys.exit(main())
