"""`hwall map check` on the shipped default map (maps/*.hwmap, roll fixed), with the default
settings (2000 points per orientation for precision and again for recall, 32 bisected node
lines per orientation), on every available CPU.

Prints one line per figure:
  map_precision, map_recall, map_recall_lookup (through the default interpolated lookup),
  map_recall_lookup_four_corner, map_precision_four_corner (the four-corner rule on the same
  points: the baseline; fractions), map_boundary_p50_mm,
  map_boundary_p99_mm, map_boundary_max_mm, spikes, map_check_targets_met (1 or 0),
  ik_solve_ms (mean wall time per IK query, one process), map_check_seconds.
Exits non-zero if no map is found (or the check could not run).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import glob  # noqa: E402
import sys  # noqa: E402

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, ROOT)

from hwall_py.maps.mapfile import read_map  # noqa: E402
from hwall_py.mapcheck.check import CheckSettings, oracle_for_map, run_check  # noqa: E402


def default_map() -> str | None:
    """The roll-fixed map in maps/, preferring a name with 'default' in it."""
    candidates = []
    for path in sorted(glob.glob(os.path.join(ROOT, "maps", "*.hwmap"))):
        try:
            contents = read_map(path)
        except ValueError:
            continue
        if not contents.roll_free and contents.robot.robot_name != "synthetic":
            candidates.append(path)
    candidates.sort(key=lambda p: ("default" not in os.path.basename(p), p))
    return candidates[0] if candidates else None


def main() -> int:
    path = default_map()
    if path is None:
        print(f"map_check: no roll-fixed map found in {os.path.join(ROOT, 'maps')} (maps/*.hwmap); build one with "
              f"`hwall map build` first")
        return 1
    try:
        jobs = len(os.sched_getaffinity(0))
    except AttributeError:
        jobs = os.cpu_count() or 1
    contents = read_map(path)
    report = run_check(contents, oracle_for_map(contents), CheckSettings(jobs=jobs), map_path=path)
    print(f"map: {os.path.relpath(path, ROOT)} ({contents.orientation_count} orientations, "
          f"{contents.d_grid.count} x {contents.z_grid.count} nodes); {jobs} job(s)")
    print(report.table())
    f = report.figures()
    for name in ("map_precision", "map_recall", "map_recall_lookup", "map_recall_lookup_four_corner",
                 "map_precision_four_corner", "map_boundary_p50_mm", "map_boundary_p99_mm",
                 "map_boundary_max_mm", "spikes"):
        print(f"{name}: {f[name]:.6g}" if isinstance(f[name], float) else f"{name}: {f[name]}")
    print(f"map_check_targets_met: {1 if report.passed else 0}")
    print(f"ik_solve_ms: {f['ik_solve_ms']:.4f}")
    print(f"map_check_seconds: {report.seconds:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
