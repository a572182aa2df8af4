"""Command-line part of `hwall map plot` (wired by hwall_py/cli.py):

    parser = map_commands.add_parser("plot", help=...)
    add_arguments(parser); parser.set_defaults(run=run)

    hwall map plot MAP [MAP ...] --out-dir DIR [--orientation-deg G] [--plane-index J]

For each map and each orientation (or only G): planes_3d_<yaw>.png, planes_xy_<yaw>.png and
plane_<yaw>_<d>.png (plane J, default the plane with the largest area), then
area_per_orientation.png over all the maps, whose numbers are printed on stdout. With one
map its figures go into DIR; with several, into DIR/<map file stem>/. Every input is checked
before the first file is written: a bad one raises ValueError (the caller prints it and
exits 2) and nothing is written. run returns 0.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "PNG figures of reachability maps in the manner of the paper's Figure 4: all planes of an orientation "
        "in 3D, their projection on x-y, one plane on its own, and the reachable volume per orientation of "
        "all the maps given (the numbers are printed as a table)."
    )
    parser.add_argument("maps", nargs="+", metavar="MAP", help=".hwmap file(s)")
    parser.add_argument("--out-dir", required=True, help="directory for the PNG files (created if missing)")
    parser.add_argument("--orientation-deg", type=float, default=None,
                        help="only this yaw sample, degrees (default: every yaw sample of each map)")
    parser.add_argument("--plane-index", type=int, default=None,
                        help="plane j for plane_<yaw>_<d>.png (default: the plane with the largest area)")


def _plan(args: argparse.Namespace):
    """Read and check everything; return the figures to draw and the area chart's inputs."""
    from hwall_py.maps.mapfile import read_map
    from hwall_py.mapplot import figures

    paths = [Path(p) for p in args.maps]
    stems = [p.stem for p in paths]
    repeated = sorted({s for s in stems if stems.count(s) > 1})
    if len(paths) > 1 and repeated:
        raise ValueError(
            f"maps with the same file name would share an output folder: {', '.join(repeated)}; "
            "copy or rename them so that their names differ"
        )
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out-dir '{out_dir}' exists and is not a directory; give a directory")

    jobs, named = [], []
    for path in paths:
        contents = read_map(path)  # MapFileError (a ValueError) names the file and the problem
        try:
            if args.orientation_deg is None:
                orientations = list(range(contents.orientation_count))
            else:
                orientations = [figures.orientation_index(contents, args.orientation_deg)]
            if args.plane_index is not None:
                figures.check_plane_index(contents, args.plane_index)
            # Reading the build settings here makes a bad behind-the-wall entry fail before any file.
            figures.behind_wall_label(contents.build_settings)
        except ValueError as error:
            raise ValueError(f"map '{path}': {error}") from error
        folder = out_dir if len(paths) == 1 else out_dir / path.stem
        for i in orientations:
            yaw_deg = float(math.degrees(contents.yaw_samples_rad[i]))
            j = figures.default_plane_index(contents, i) if args.plane_index is None else args.plane_index
            yaw_label = figures.file_label_deg(yaw_deg)
            d_label = figures.file_label_mm(contents.d_grid.node(j))
            common = dict(map_name=path.name)
            jobs.append((figures.plot_planes_3d, (contents, yaw_deg, folder / f"planes_3d_{yaw_label}.png"), common))
            jobs.append((figures.plot_planes_xy, (contents, yaw_deg, folder / f"planes_xy_{yaw_label}.png"), common))
            jobs.append((figures.plot_plane, (contents, yaw_deg, j, folder / f"plane_{yaw_label}_{d_label}.png"), common))
        named.append((path.name, contents))
    return jobs, named, out_dir / "area_per_orientation.png"


def run(args: argparse.Namespace) -> int:
    from hwall_py.mapplot import figures

    jobs, named, area_path = _plan(args)
    for function, positional, keywords in jobs:
        written = function(*positional, **keywords)
        print(f"plot: wrote {written}", file=sys.stderr)
    areas = figures.plot_area_per_orientation(named, area_path)
    print(f"plot: wrote {area_path}", file=sys.stderr)
    print(figures.area_table_text(areas))
    return 0
