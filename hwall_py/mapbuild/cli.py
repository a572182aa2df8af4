"""`hwall map build`: the command line of the map builder (wired into hwall_py/cli.py).

    hwall map build -o maps/iiwa7_board_roll_fixed.hwmap
    hwall map build --roll free -o maps/iiwa7_board_roll_free.hwmap
    hwall map build --yaw-deg=-45:45:2.5 --spacing-m 0.02 -o /tmp/fine.hwmap
    hwall map build --yaw-deg 0,30 --d-m 0.1:0.6:0.05 --z-m 0.2:0.6:0.05 --behind-wall-margin 0.05 -o /tmp/x.hwmap

`add_arguments(parser)` adds the options to an argparse parser, `run(args)` builds and
returns the exit status: 0 built and written, 2 bad input (nothing written), 1 the write
failed (the target unchanged), 130 interrupted (nothing written).
"""

from __future__ import annotations

import argparse
import math
import os
import sys


def _default_urdf() -> str:
    from hwall_py.description import DEFAULT_URDF_PATH

    return str(DEFAULT_URDF_PATH)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", required=True, help="the .hwmap file to write (atomically)")
    parser.add_argument("--urdf", default=None, help="robot description (default: description/hwall_rig.urdf)")
    parser.add_argument("--base-frame", default="iiwa_link_0", help="frame of the map's coordinates (default iiwa_link_0)")
    parser.add_argument("--panel-frame", default="panel", help="frame whose origin the intervals locate (default panel)")
    parser.add_argument("--yaw-deg", default="-45:45:15",
                        help="wall orientations: LO:HI:STEP or a comma list, degrees (default -45:45:15, the paper's "
                             "seven); a value starting with a minus needs '=': --yaw-deg=-45:45:5")
    parser.add_argument("--roll", choices=("fixed", "free"), default="fixed",
                        help="the board's roll about its normal: fixed (panel x horizontal, the paper) or free")
    parser.add_argument("--spacing-m", type=float, default=0.05,
                        help="spacing of the default d and z grids, metres (default 0.05: 38 planes x 31 heights); "
                             "another spacing keeps their extent")
    parser.add_argument("--d-m", default=None, metavar="LO:HI:STEP",
                        help="plane distances d, metres (default: derived from the model's reach); "
                             "--d-m=-0.6:1.2:0.05 if it starts with a minus")
    parser.add_argument("--z-m", default=None, metavar="LO:HI:STEP",
                        help="heights z in the base frame, metres (default: derived from the model's reach); "
                             "--z-m=-0.3:1.1:0.05 if it starts with a minus")
    parser.add_argument("--joint-margin-deg", type=float, default=0.0,
                        help="keep every joint this far inside its limits, degrees (default 0)")
    parser.add_argument("--behind-wall-margin", type=float, default=None, metavar="M",
                        help="keep every arm link's collision spheres at least M metres behind the wall plane "
                             "(default: off)")
    parser.add_argument("--collision-margin-m", type=float, default=0.01, metavar="M",
                        help="clearance every checked pair of bodies keeps (self, cart, floor, keep-out; default 0.01)")
    parser.add_argument("--keep-out", default=None, metavar="YAML",
                        help="keep-out boxes (a table, the room's walls) the rig may not enter, base frame "
                             "(docs/map_builder.md)")
    parser.add_argument("--no-collisions", action="store_true",
                        help="joint limits only: the map claims poses where the arm hits the cart (nodes refuse it)")
    parser.add_argument("--collision-step-m", type=float, default=0.02,
                        help="sample spacing along each interval for the collision check (default 0.02)")
    parser.add_argument("--lookup-margin-m", type=float, default=None,
                        help="recommended lookup margin written to the header (default: from the build, >= 2 mm)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0); same seed, same map")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: os.cpu_count())")
    parser.add_argument("--robot-name", default=None, help="robot name in the header (default: the URDF's)")
    parser.add_argument("--tool-name", default=None, help="tool name in the header (default: from the URDF's tool links)")
    parser.add_argument("--reproducible", action="store_true",
                        help="leave timing and date out of the header: the same inputs give the same bytes")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def settings_from_args(args: argparse.Namespace):
    from hwall_py.mapbuild import grid
    from hwall_py.description.collision import CollisionSettings
    from hwall_py.mapbuild.builder import BuildError, BuildSettings

    try:
        yaw = grid.parse_yaw_deg(args.yaw_deg)
        d_grid = grid.grid_from_range(args.d_m, "--d-m") if args.d_m else None
        z_grid = grid.grid_from_range(args.z_m, "--z-m") if args.z_m else None
    except grid.GridError as error:
        raise BuildError(str(error)) from None
    if not math.isfinite(args.joint_margin_deg) or args.joint_margin_deg < 0:
        raise BuildError(f"--joint-margin-deg {args.joint_margin_deg!r} must be a finite number >= 0")
    return BuildSettings(
        urdf_path=args.urdf or _default_urdf(),
        base_frame=args.base_frame,
        panel_frame=args.panel_frame,
        yaw_samples_deg=tuple(yaw),
        d_grid=d_grid,
        z_grid=z_grid,
        spacing_m=float(args.spacing_m),
        roll_free=args.roll == "free",
        joint_margin_rad=math.radians(args.joint_margin_deg),
        behind_wall_margin_m=args.behind_wall_margin,
        seed=int(args.seed),
        jobs=args.jobs,
        lookup_margin_m=args.lookup_margin_m,
        robot_name=args.robot_name,
        tool_name=args.tool_name,
        reproducible=bool(args.reproducible),
        collision=None if args.no_collisions else CollisionSettings(float(args.collision_margin_m), args.keep_out),
        collision_step_m=float(args.collision_step_m),
    )


def run(args: argparse.Namespace) -> int:
    # The builder's parallelism is its processes: one BLAS thread each (effective if numpy
    # is not loaded yet; the workers also set it through OpenBLAS itself).
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    from hwall_py.mapbuild.builder import BuildError, build_map
    from hwall_py.maps.mapfile import MapFileError

    try:
        settings = settings_from_args(args)
        contents, report = build_map(settings, output_path=args.output, progress_stream=None if args.quiet else sys.stderr)
    except BuildError as error:
        print(f"hwall map build: error: {error} (nothing written)", file=sys.stderr)
        return 2
    except MapFileError as error:  # the write itself failed (disk full, ...): target unchanged
        print(f"hwall map build: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("\nhwall map build: interrupted; nothing written", file=sys.stderr)
        return 130
    counts = contents.build_settings["counts"]
    print(f"wrote {args.output}: {contents.orientation_count} yaw samples x {contents.d_grid.count} planes x "
          f"{contents.z_grid.count} heights, roll {'free' if contents.roll_free else 'fixed'}; "
          f"{counts['lines_reachable']} reachable lines, {contents.interval_count} intervals "
          f"({counts['gaps_split']} gaps split); lookup margin {contents.lookup_margin_m * 1000:g} mm")
    print(f"built in {report.seconds:.1f} s: {counts['ends']} interval ends, {counts['ends_at_ring']} at the ring bound, "
          f"{counts['ipopt_solves']} IPOPT solves")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hwall map build", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
