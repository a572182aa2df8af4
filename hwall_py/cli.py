"""The `hwall` command line. Each sub-command only parses arguments and calls the library.

    hwall map info MAP                      what a map file holds
    hwall map query MAP --yaw-deg Y X Y Z   one lookup, printed
    hwall map build -o MAP [options]        build a map from the URDF (docs/map_builder.md)
    hwall map refine MAP -o OUT             finer lines where the boundary bends (docs/map_builder.md)
    hwall map check MAP                     verify a map with independent IK (docs/map_check.md)
    hwall map compare MAP                   against the H-Wall authors' maps
    hwall map plot MAP [MAP ...] --out-dir DIR   PNG figures (docs/map_plots.md)
    hwall report RECORDING.npz | --bag BAG  a session's report again (docs/session_report.md)
    hwall urdf [options]                    (re)generate the rig's URDF (see `hwall urdf -h`)
    hwall view [--port 8080] [--bag BAG]    a web viewer of the running session, or a recorded one
                                            (docs/viewer.md)
    hwall calibrate camera -o FILE          the depth camera's pose from the robot's own shape
                                            (docs/tracking.md, "Camera calibration")
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path


def _map_info(args: argparse.Namespace) -> int:
    from hwall_py.maps.mapfile import read_map

    contents = read_map(args.map)
    print(contents.describe())
    return 0


def _map_query(args: argparse.Namespace) -> int:
    import numpy as np

    from hwall_py.maps.reachability import LookupStatus, ReachabilityMap

    m = ReachabilityMap.load(args.map, margin_m=args.margin_m)
    result = m.query(math.radians(args.yaw_deg), np.array([[args.x, args.y, args.z]]))
    row = {field.name: getattr(result, field.name)[0] for field in dataclasses.fields(result)}
    row["status"] = LookupStatus(int(row["status"])).name
    for name, value in row.items():
        print(f"{name}: {value}")
    return 0 if row["reachable"] else 3


def _urdf(argv: list[str]) -> int:
    from hwall_py.description.__main__ import main as urdf_main

    return urdf_main(argv)


def _view(args: argparse.Namespace) -> int:
    if args.bag is not None:
        return _view_replay(args)
    import rosgraph

    if not rosgraph.is_master_online():
        raise OSError(f"no ROS master at {rosgraph.get_master_uri()}: start the session first "
                      f"(roslaunch hwall session.launch, make demo), or replay a recording with --bag FILE")
    from hwall_py.view.scene import SessionScene

    # The page can be opened (and the rig drawn) while rospy starts and the map loads.
    scene = SessionScene(args.urdf, host=args.host, port=args.port)
    print(f"hwall view: open {scene.url} (live from the ROS master {rosgraph.get_master_uri()}; "
          f"rig {'from the cache' if scene.rig_from_cache else 'read from the URDF, now cached'})", flush=True)
    try:
        import rospy

        from hwall_py.view import ros_source

        rospy.init_node("hwall_view", anonymous=True)
        map_path = args.map or rospy.get_param("/controller/map_path", "") or None
        scene_path = args.scene or rospy.get_param("/vr/scene", "") or None
        _load_building(scene, scene_path)
        ros_source.connect(scene, _slicer(map_path))
        print(f"hwall view: live (map slice: {map_path or 'none (no map)'}; scene: {scene_path or 'none'})",
              flush=True)
        rospy.spin()
    finally:
        scene.close()
    return 0


def _view_replay(args: argparse.Namespace) -> int:
    import time

    from hwall_py.view.replay import Player, read_tape
    from hwall_py.view.scene import SessionScene

    scene = SessionScene(args.urdf, host=args.host, port=args.port)
    try:
        tape = read_tape(args.bag, scene.joint_names)
        map_path = args.map or tape.meta.get("map") or str(Path(__file__).resolve().parent.parent / "maps" /
                                                             "iiwa7_board_roll_fixed.hwmap")
        _load_building(scene, args.scene)
        player = Player(scene, tape, _slicer(map_path), speed=args.speed)
        t0, t1 = tape.span_s
        print(f"hwall view: open {scene.url} (replay of {args.bag}: {t1 - t0:.1f} s of session, "
              + ", ".join(f"{n} {k}" for k, n in tape.counts().items()) + " messages; Ctrl-C ends)", flush=True)
        if args.play:
            player.toggle()
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0
    finally:
        scene.close()


def _slicer(map_path):
    if not map_path:
        return None
    from hwall_py.maps.reachability import ReachabilityMap
    from hwall_py.view.target_slice import TargetSlicer

    return TargetSlicer(ReachabilityMap.load(map_path))


def _load_building(scene, scene_path) -> None:
    if scene_path:
        from hwall_py.vr.scene import load_scene

        scene.set_building(load_scene(scene_path))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hwall", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)

    map_parser = commands.add_parser("map", help="reachability map files")
    map_commands = map_parser.add_subparsers(dest="map_command", required=True)
    info = map_commands.add_parser("info", help="print what a map file holds")
    info.add_argument("map", help=".hwmap file")
    info.set_defaults(run=_map_info)
    query = map_commands.add_parser("query", help="look one panel position up (exit 3 if unreachable)")
    query.add_argument("map", help=".hwmap file")
    query.add_argument("--yaw-deg", type=float, required=True, help="wall yaw in the base frame, degrees")
    query.add_argument("--margin-m", type=float, default=None, help="s-margin (default: the map's)")
    query.add_argument("x", type=float, help="panel centre x in the base frame, m")
    query.add_argument("y", type=float, help="panel centre y, m")
    query.add_argument("z", type=float, help="panel centre z, m")
    query.set_defaults(run=_map_query)

    from hwall_py.mapbuild import cli as build_cli
    from hwall_py.mapcheck import cli as check_cli
    from hwall_py.mapplot import cli as plot_cli

    build = map_commands.add_parser("build", help="build a reachability map (CasADi + IPOPT)")
    build_cli.add_arguments(build)
    build.set_defaults(run=build_cli.run)
    from hwall_py.mapbuild import refine as refine_cli

    refine = map_commands.add_parser("refine", help="add finer lines where the lookup between nodes loses workspace")
    refine_cli.add_arguments(refine)
    refine.set_defaults(run=refine_cli.run)
    check = map_commands.add_parser("check", help="verify a map with independent IK (exit 1 if a target is missed)")
    check_cli.add_check_arguments(check)
    check.set_defaults(run=check_cli.run_check)
    compare = map_commands.add_parser("compare", help="compare a map with the H-Wall authors' maps")
    check_cli.add_compare_arguments(compare)
    compare.set_defaults(run=check_cli.run_compare)

    plot = map_commands.add_parser("plot", help="PNG figures of one or more maps")
    plot_cli.add_arguments(plot)
    plot.set_defaults(run=plot_cli.run)

    from hwall_py.session import report_cli

    report = commands.add_parser("report", help="a session's report from its recording.npz or a rosbag")
    report_cli.add_arguments(report)
    report.set_defaults(run=report_cli.run)

    commands.add_parser("urdf", help="generate the rig's URDF (options: hwall urdf -h)", add_help=False)
    view = commands.add_parser("view", help="web viewer of the running session (three.js in the browser; docs/viewer.md)")
    view.add_argument("--urdf", default=str(Path(__file__).resolve().parent.parent / "description" / "hwall_rig.urdf"),
                      help="the rig's URDF (default: the shipped one)")
    view.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    view.add_argument("--port", type=int, default=8080)
    view.add_argument("--bag", type=Path, default=None,
                      help="replay this recorded session (a rosbag: make demo's session.bag, record:=true) "
                           "instead of showing the live one")
    view.add_argument("--map", default=None, help="the map whose slice of the active wall is shown (default: "
                                                  "live /controller/map_path; replay: the bag's, else the shipped one)")
    view.add_argument("--scene", default=None, help="the VR scene (scenes/*.yaml) whose walls and doors are shown "
                                                    "(default: live /vr/scene, if the VR side runs)")
    view.add_argument("--speed", type=float, default=1.0, help="--bag: replay speed (0.25, 0.5, 1, 2, 4)")
    view.add_argument("--play", action="store_true", help="--bag: start playing at once")
    view.set_defaults(run=_view)

    from hwall_py.calibration import cli as calibrate_cli

    calibrate = commands.add_parser("calibrate", help="calibrations of the rig")
    calibrate_commands = calibrate.add_subparsers(dest="calibrate_command", required=True)
    camera = calibrate_commands.add_parser("camera", help="the depth camera's pose in the base frame, from the robot's "
                                                          "shape (no markers)",
                                           description=calibrate_cli.__doc__,
                                           formatter_class=argparse.RawDescriptionHelpFormatter)
    calibrate_cli.add_arguments(camera)
    camera.set_defaults(run=calibrate_cli.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["urdf"]:
        return _urdf(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (ValueError, OSError) as error:  # bad input: say what, never a traceback
        print(f"hwall {args.command}: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
