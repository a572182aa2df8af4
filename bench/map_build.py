"""Benchmark: build the paper's full map grid (7 yaws x 38 planes x 31 heights, 50 mm), with
the collision filter (the shipped maps' settings).

    .venv/bin/python bench/map_build.py                        # roll fixed and roll free
    .venv/bin/python bench/map_build.py --fine                 # also the fine map (37 yaws at 2.5 deg, 20 mm)
    .venv/bin/python bench/map_build.py --baseline-rev main    # also the same builds by another revision's builder
    .venv/bin/python bench/map_build.py --no-paper-grid --fine-part-yaw-deg=-45:-37.5:2.5 --baseline-rev main
                                                               # one chain (4 yaws) of the fine map, both builders

Prints (the last lines, one figure each):
    map_build_seconds: wall time of the default map (roll fixed), jobs = os.cpu_count()
    map_build_cpu_seconds: CPU time of that build (all its processes, user + system)
    map_build_paper_ratio: 25200 s (the paper's ~7 hours) / map_build_seconds
    map_build_roll_free_seconds, map_build_roll_free_cpu_seconds: the same grid with the board's roll free
    map_build_fine_seconds, map_build_fine_cpu_seconds: (with --fine) the fine map
    map_build_fine_part_seconds, map_build_fine_part_cpu_seconds: (with --fine-part-yaw-deg Y) the fine
        map's grid (20 mm) for the yaws Y only, e.g. one chain of four: where the whole fine map
        cannot be built in the time there is (a loaded machine); map_build_fine_part_yaws says how many
    ..._baseline: (with --baseline-rev REV) the same build by the builder of git revision REV
        (its hwall_py from `git archive`, with this tree's compiled _core), in the same run;
        or (--baseline-tree DIR) by the builder of another tree
    map_build_load_average: the 1-minute load average before the first build
Every build is a fresh process (`python -m hwall_py.mapbuild.cli ...`, the maps' own command), so
set-up (URDF, CasADi problems, collision model) is included and the CPU time is the build's
alone. The load average before and after each build goes to stderr: on a machine shared with
other work the wall times grow with the load and the CPU times much less; CPU time / jobs is
what the wall time approaches on a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
PAPER_SECONDS = 7 * 3600.0
FINE_ARGS = ["--yaw-deg=-45:45:2.5", "--spacing-m", "0.02"]

# Runs the builder of a given tree (this one, or the baseline's): an editable install's finder
# would import the installed checkout's hwall_py instead, so it is taken off the import path.
_SHIM = """import runpy, sys
root = sys.argv.pop(1)
sys.meta_path = [f for f in sys.meta_path if "editable" not in type(f).__module__]
sys.path.insert(0, root)
sys.argv[0] = "hwall_py.mapbuild.cli"
runpy.run_module("hwall_py.mapbuild.cli", run_name="__main__", alter_sys=True)
"""


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _build(label: str, args: list[str], directory: str, jobs: int | None, tree: str | None = None) -> tuple[float, float]:
    """(wall s, CPU s) of one build in a fresh process; tree: another checkout's root."""
    output = os.path.join(directory, f"{label}.hwmap")
    cli = ["--quiet", "-o", output, *args] + ([] if jobs is None else ["--jobs", str(jobs)])
    command = [sys.executable, "-c", _SHIM, tree or ROOT, *cli]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    print(f"# {label}: load average before {_load()} (1, 5, 15 min) on {os.cpu_count()} cores", file=sys.stderr)
    cpu0, start = _children_cpu(), time.perf_counter()
    run = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
    seconds, cpu = time.perf_counter() - start, _children_cpu() - cpu0
    if run.returncode != 0:
        sys.stderr.write(run.stdout + run.stderr)
        raise SystemExit(f"{label}: the build failed (exit {run.returncode})")
    print(f"# {label}: {seconds:.1f} s wall, {cpu:.1f} s CPU, load after {_load()}; {run.stdout.strip().splitlines()[-1] if run.stdout.strip() else ''}",
          file=sys.stderr)
    return seconds, cpu


def _export(rev: str, directory: str) -> str:
    """hwall_py and description/ of git revision rev, with this tree's compiled _core."""
    tree = os.path.join(directory, "baseline")
    os.makedirs(tree)
    archive = subprocess.run(["git", "-C", ROOT, "archive", rev, "hwall_py", "description"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", tree], input=archive.stdout, check=True)
    core = [name for name in os.listdir(os.path.join(ROOT, "hwall_py")) if name.startswith("_core") and name.endswith(".so")]
    if not core:
        raise SystemExit("no compiled hwall_py/_core*.so in this tree: run `make build` first")
    shutil.copy2(os.path.join(ROOT, "hwall_py", core[0]), os.path.join(tree, "hwall_py", core[0]))
    return tree


def _yaw_values(text: str) -> list[float]:
    """The yaws of a --yaw-deg value (LO:HI:STEP or a comma list), for the printed count."""
    from hwall_py.mapbuild.grid import parse_yaw_deg

    return list(parse_yaw_deg(text))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fine", action="store_true", help="also build the fine map (takes many minutes)")
    parser.add_argument("--no-roll-free", action="store_true", help="skip the roll-free build")
    parser.add_argument("--no-paper-grid", action="store_true",
                        help="skip the paper grid's builds (both rolls): only --fine / --fine-part-yaw-deg")
    parser.add_argument("--fine-part-yaw-deg", default=None, metavar="YAWS",
                        help="also build the fine map's 20 mm grid for these yaws only (hwall map build's --yaw-deg "
                             "syntax; a value starting with a minus needs =)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default os.cpu_count())")
    parser.add_argument("--baseline-rev", default=None, help="also build with the builder of this git revision")
    parser.add_argument("--baseline-tree", default=None, metavar="DIR",
                        help="also build with the builder in DIR (a tree with hwall_py/ and description/)")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="write the maps to DIR/<label>.hwmap and keep them (e.g. to ship them)")
    args = parser.parse_args()
    figures = [("map_build_load_average", _load().split()[0])]
    with tempfile.TemporaryDirectory(prefix="hwall-map-bench-") as scratch:
        directory = scratch if args.keep is None else os.path.abspath(args.keep)
        os.makedirs(directory, exist_ok=True)
        base = args.baseline_tree if args.baseline_rev is None else _export(args.baseline_rev, scratch)
        builds = [] if args.no_paper_grid else [("roll_fixed", "map_build", [])]
        if not (args.no_roll_free or args.no_paper_grid):
            builds.append(("roll_free", "map_build_roll_free", ["--roll", "free"]))
        if args.fine:
            builds.append(("fine", "map_build_fine", FINE_ARGS))
        if args.fine_part_yaw_deg is not None:
            builds.append(("fine_part", "map_build_fine_part", [f"--yaw-deg={args.fine_part_yaw_deg}", *FINE_ARGS[1:]]))
            figures.append(("map_build_fine_part_yaws", str(len(_yaw_values(args.fine_part_yaw_deg)))))
        # This tree's builds first (their maps are done soonest), then the baseline's.
        for label, name, extra in builds:
            seconds, cpu = _build(label, extra, directory, args.jobs)
            figures += [(f"{name}_seconds", f"{seconds:.1f}"), (f"{name}_cpu_seconds", f"{cpu:.1f}")]
            if label == "roll_fixed":
                figures.append(("map_build_paper_ratio", f"{PAPER_SECONDS / seconds:.0f}"))
        for label, name, extra in builds if base is not None else []:
            seconds, cpu = _build(f"{label}_baseline", extra, directory, args.jobs, tree=base)
            figures += [(f"{name}_seconds_baseline", f"{seconds:.1f}"), (f"{name}_cpu_seconds_baseline", f"{cpu:.1f}")]
    for name, value in figures:
        print(f"{name}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
