"""Batched reachability queries through ReachabilityMap.reachable (C++ via hwall_py._core),
against the same rule written in plain vectorised numpy (reference_reachable, the tests' oracle
in tests/python/oracles.py).

Map: the two-ball synthetic map on the paper's 7 yaw samples and 38 x 31 nodes at 50 mm (the
size of the H-Wall authors' maps), margin 1 cm. Queries: 1e6 random wall yaws in [-60, 60] deg
and points whose plane coordinates fall inside the grid. Both answers must agree on every
query before anything is timed. One core: the C++ batch loop is single-threaded and numpy's
element-wise operations are too.

Prints queries per second (best of several runs):
  lookup_batched_qps, lookup_batched_query_qps (every field), lookup_batched_numpy_qps,
  speedup_vs_numpy
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from hwall_py.maps import Grid1D, sphere_map  # noqa: E402
from hwall_py.maps.reachability import ReachabilityMap  # noqa: E402

# The numpy baseline is the tests' oracle of the lookup rule: a test helper, not production
# code, so it lives in tests/python/oracles.py; this benchmark times that same function
# rather than a copy of it.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
from oracles import reference_reachable  # noqa: E402

QUERY_COUNT = 1_000_000
MARGIN_M = 0.01


def best_seconds(function, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> int:
    contents = sphere_map(
        (0.1, 0.0, 0.34),
        0.8,
        np.radians(np.arange(-45.0, 46.0, 15.0)),
        Grid1D(-0.8, 0.05, 38),
        Grid1D(-0.5, 0.05, 31),
        second_center_m=(0.6, 0.9, 0.3),
        second_radius_m=0.35,
        lookup_margin_m=MARGIN_M,
    )
    m = ReachabilityMap.from_contents(contents)

    rng = np.random.default_rng(42)
    yaw = rng.uniform(math.radians(-60.0), math.radians(60.0), QUERY_COUNT)
    g = m.snap(yaw).sample_yaw_rad
    d = rng.uniform(contents.d_grid.node(0), contents.d_grid.last(), QUERY_COUNT)
    s = rng.uniform(-1.2, 1.4, QUERY_COUNT)
    z = rng.uniform(contents.z_grid.node(0), contents.z_grid.last(), QUERY_COUNT)
    points = np.column_stack([d * np.cos(g) - s * np.sin(g), d * np.sin(g) + s * np.cos(g), z])

    # Correctness before speed.
    fast = m.reachable(yaw, points)
    reference, _ = reference_reachable(contents, yaw, points, MARGIN_M)
    disagree = np.flatnonzero(fast != reference)
    if disagree.size:
        q = int(disagree[0])
        print(
            f"map_lookup_numpy: {disagree.size} of {QUERY_COUNT} answers disagree with the numpy reference "
            f"(first: query {q}, yaw {yaw[q]!r}, point {points[q].tolist()}, C++ {bool(fast[q])}, "
            f"numpy {bool(reference[q])}): not timing a wrong answer",
            file=sys.stderr,
        )
        return 1
    full = m.query(yaw, points)
    if not (np.array_equal(full.reachable, fast) and np.array_equal(full.reachable, full.boundary_distance_m >= 0.0)):
        print("map_lookup_numpy: query() disagrees with reachable() or its boundary distance", file=sys.stderr)
        return 1
    share = fast.mean()
    if not 0.1 < share < 0.9:
        print(f"map_lookup_numpy: query mix is off ({share:.1%} reachable)", file=sys.stderr)
        return 1

    batched = best_seconds(lambda: m.reachable(yaw, points), repeats=7)
    batched_query = best_seconds(lambda: m.query(yaw, points), repeats=5)
    numpy_time = best_seconds(lambda: reference_reachable(contents, yaw, points, MARGIN_M), repeats=3)

    print(f"# queries: {QUERY_COUNT} ({share:.1%} reachable), margin {MARGIN_M} m")
    print(f"lookup_batched_qps: {QUERY_COUNT / batched:.4g}")
    print(f"lookup_batched_query_qps: {QUERY_COUNT / batched_query:.4g}")
    print(f"lookup_batched_numpy_qps: {QUERY_COUNT / numpy_time:.4g}")
    print(f"speedup_vs_numpy: {numpy_time / batched:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
