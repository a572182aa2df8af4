"""Benchmark: build the paper's full map grid (7 yaws x 38 planes x 31 heights, 50 mm).

    .venv/bin/python bench/map_build.py            # roll fixed and roll free
    .venv/bin/python bench/map_build.py --fine     # also the fine map (37 yaws at 2.5 deg, 20 mm grid)

Prints (the last lines, one figure each):
    map_build_seconds: wall time of the default map (roll fixed), jobs = os.cpu_count()
    map_build_paper_ratio: 25200 s (the paper's ~7 hours) / map_build_seconds
    map_build_roll_free_seconds: the same grid with the board's roll free
    map_build_fine_seconds: (with --fine) the fine map
The load average before each build goes to stderr: other work on the machine slows the
builds down, and the figures are only comparable on a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from hwall_py.description import DEFAULT_URDF_PATH  # noqa: E402
from hwall_py.mapbuild import BuildSettings, build_map  # noqa: E402

PAPER_SECONDS = 7 * 3600.0


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unknown"


def _build(label: str, settings: BuildSettings, directory: str) -> float:
    print(f"# {label}: load average before {_load()} (1, 5, 15 min) on {os.cpu_count()} cores", file=sys.stderr)
    start = time.perf_counter()
    contents, report = build_map(settings, output_path=os.path.join(directory, f"{label}.hwmap"))
    seconds = time.perf_counter() - start
    counts = contents.build_settings["counts"]
    print(f"# {label}: {seconds:.2f} s, {contents.orientation_count} yaws x {contents.d_grid.count} x {contents.z_grid.count}, "
          f"{counts['lines_reachable']} reachable lines, {counts['ipopt_solves']} IPOPT solves, "
          f"{counts['ends_at_ring']}/{counts['ends']} ends at the ring, load after {_load()}", file=sys.stderr)
    return seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fine", action="store_true", help="also build the fine map (takes minutes)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default os.cpu_count())")
    args = parser.parse_args()
    urdf = str(DEFAULT_URDF_PATH)
    figures = []
    with tempfile.TemporaryDirectory(prefix="hwall-map-bench-") as directory:
        fixed = _build("roll_fixed", BuildSettings(urdf_path=urdf, jobs=args.jobs), directory)
        figures += [("map_build_seconds", f"{fixed:.2f}"), ("map_build_paper_ratio", f"{PAPER_SECONDS / fixed:.0f}")]
        free = _build("roll_free", BuildSettings(urdf_path=urdf, roll_free=True, jobs=args.jobs), directory)
        figures.append(("map_build_roll_free_seconds", f"{free:.2f}"))
        if args.fine:
            yaws = tuple(-45.0 + 2.5 * i for i in range(37))
            fine = _build("fine", BuildSettings(urdf_path=urdf, yaw_samples_deg=yaws, spacing_m=0.02, jobs=args.jobs), directory)
            figures.append(("map_build_fine_seconds", f"{fine:.1f}"))
    for name, value in figures:
        print(f"{name}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
