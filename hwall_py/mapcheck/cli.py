"""Command-line parts of `hwall map check` and `hwall map compare` (wired by hwall_py/cli.py).

    parser = map_commands.add_parser("check", help=...)
    add_check_arguments(parser); parser.set_defaults(run=run_check)

run_check / run_compare return the exit status: 0 every target met (compare: always 0 once it
ran), 1 a target missed, 2 bad input (raised as ValueError / OSError for the caller to print).
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def _default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not >= 1")
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if not value >= 0.0:
        raise argparse.ArgumentTypeError(f"{value} is not >= 0")
    return value


def add_check_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Verify a reachability map with independent numerical IK (Pinocchio): precision, recall, "
                          "boundary error and spikes per orientation. Exit 1 if a target is missed.")
    parser.add_argument("map", help=".hwmap file to check")
    parser.add_argument("--urdf", default=None, help="URDF the map was built from (default: description/hwall_rig.urdf)")
    parser.add_argument("--samples", type=_positive_int, default=2000,
                        help="random points per orientation, for precision and again on node lines for recall "
                             "(default 2000)")
    parser.add_argument("--boundary-lines", type=int, default=32,
                        help="node lines per orientation whose interval ends are bisected (default 32)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0); same seed, same result")
    parser.add_argument("--orientations", default=None,
                        help="check only these yaw sample indices, a comma list (default: all); each orientation "
                             "draws the same points as in a check of all")
    parser.add_argument("--jobs", type=_positive_int, default=_default_jobs(),
                        help="worker processes (default: the CPUs available)")
    parser.add_argument("--restarts", type=_positive_int, default=48, help="IK starts per point (default 48)")
    parser.add_argument("--margin-m", type=_non_negative_float, default=None,
                        help="lookup s-margin for precision (default: the map's lookup_margin_m)")
    parser.add_argument("--behind-wall-margin-m", type=float, default=None,
                        help="keep every arm link this far behind the wall (default: what the map's build settings say)")
    parser.add_argument("--no-collision-check", action="store_true",
                        help="skip map_claims_collision_free (the claims' collision-free configurations)")
    parser.add_argument("--collision-margin-m", type=_non_negative_float, default=0.0,
                        help="clearance a claim's configuration must keep for map_claims_collision_free (default 0: "
                             "no contact; the map's own margin applies to recall and boundaries)")
    parser.add_argument("--allow-urdf-mismatch", action="store_true",
                        help="check even if the URDF's SHA-256 differs from the one recorded in the map")
    parser.add_argument("--json", action="store_true", help="print a machine-readable summary instead of the table")


def run_check(args: argparse.Namespace) -> int:
    from hwall_py.maps.mapfile import read_map
    from hwall_py.mapcheck.check import CheckSettings, oracle_for_map, run_check as check

    contents = read_map(args.map)
    behind = "auto" if args.behind_wall_margin_m is None else args.behind_wall_margin_m
    spec = oracle_for_map(contents, args.urdf, behind_wall_margin_m=behind, ik_restarts=args.restarts,
                          allow_urdf_mismatch=args.allow_urdf_mismatch, collision_check=not args.no_collision_check,
                          claims_margin_m=args.collision_margin_m)
    settings = CheckSettings(samples=args.samples, boundary_lines=args.boundary_lines, seed=args.seed,
                             lookup_margin_m=args.margin_m, jobs=args.jobs,
                             orientations=None if args.orientations is None
                             else tuple(int(v) for v in args.orientations.split(",")))

    def progress(i, report):
        print(f"check: orientation {i} ({report.yaw_rad * 57.29577951308232:.2f} deg) done in {report.seconds:.1f} s",
              file=sys.stderr, flush=True)

    report = check(contents, spec, settings, map_path=args.map, progress=None if args.json else progress)
    if args.json:
        print(json.dumps(report.to_json(), indent=1, sort_keys=True))
    else:
        print(f"map {args.map}: {contents.orientation_count} orientations, d {contents.d_grid.count} x z "
              f"{contents.z_grid.count} nodes, roll {'free' if contents.roll_free else 'fixed'}; oracle {report.oracle}")
        print(report.table())
        f = report.figures()
        print(f"{f['oracle_queries']} IK queries, {f['ik_solve_ms']:.3f} ms each; {report.seconds:.1f} s with "
              f"{settings.jobs} job(s)")
    return 0 if report.passed else 1


def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = ("Compare a map with the H-Wall authors' published maps (aligned to our frames, see "
                          "docs/map_check.md), and let IK settle every disagreement.")
    parser.add_argument("map", nargs="?", default=None,
                        help=".hwmap file (roll fixed, like the authors'); omit to compare the authors' maps with "
                             "IK boundaries alone")
    parser.add_argument("--authors-dir", default=None,
                        help="directory of ori_1.txt .. ori_7.txt (default: ../shared/reference/hwall_authors_maps beside the repository "
                             "or $HWALL_AUTHORS_MAPS)")
    parser.add_argument("--urdf", default=None, help="URDF for IK (default: description/hwall_rig.urdf)")
    parser.add_argument("--tolerance-mm", type=_non_negative_float, default=5.0,
                        help="cells agree when both ends are within this (default 5 mm)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the IK (default 0)")
    parser.add_argument("--jobs", type=_positive_int, default=_default_jobs(), help="worker processes")
    parser.add_argument("--restarts", type=_positive_int, default=48, help="IK starts per point (default 48)")
    parser.add_argument("--arm", choices=("urdf", "authors"), default="urdf",
                        help="arm model for IK: 'urdf' (ours, default) or 'authors' (KUKA data-sheet lengths 0.34/0.40/"
                             "0.40/0.126 m, as the authors' maps show), to separate their solver's failures from the "
                             "difference between the two arm models")
    parser.add_argument("--allow-urdf-mismatch", action="store_true",
                        help="compare even if the URDF's SHA-256 differs from the one recorded in the map")
    parser.add_argument("--json", action="store_true", help="print a machine-readable summary instead of the table")


def run_compare(args: argparse.Namespace) -> int:
    from hwall_py.mapcheck.compare import CompareSettings, compare_with_authors, default_authors_dir

    settings = CompareSettings(tolerance_m=args.tolerance_mm * 1e-3, seed=args.seed, jobs=args.jobs,
                               restarts=args.restarts, arm=args.arm)
    report = compare_with_authors(args.map, args.authors_dir or default_authors_dir(), urdf_path=args.urdf,
                                  settings=settings, allow_urdf_mismatch=args.allow_urdf_mismatch)
    if args.json:
        print(json.dumps(report.to_json(), indent=1, sort_keys=True))
    else:
        print(report.table())
    return 0


__all__ = ["add_check_arguments", "add_compare_arguments", "run_check", "run_compare"]
