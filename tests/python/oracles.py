"""Test oracles: plain, slow restatements of production rules, written independently of the
code they check (and kept out of the production packages).

reference_reachable: the map lookup's four-corner rule in vectorised numpy, straight from the
nodes (no precomputed cells), against hwall_py.maps.reachability.ReachabilityMap (C++). Also
the numpy baseline of bench/map_lookup_numpy.py, which imports it from here.

reference_canonical_json: the header's canonical JSON as docs/map_format.md defines it
(Python's json.dumps with sorted keys, no spaces, ASCII escapes, repr floats), against the
C++ writer's own canonical form.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def _wrap_to_pi(angle_rad: np.ndarray) -> np.ndarray:
    """Angles into (-pi, pi], like hwall::geometry::wrapToPi (in-range values unchanged)."""
    a = np.asarray(angle_rad, dtype=np.float64)
    two_pi = 2.0 * math.pi
    wrapped = a - two_pi * np.rint(a / two_pi)
    wrapped = np.where(wrapped <= -math.pi, wrapped + two_pi, wrapped)
    return np.where((a > -math.pi) & (a <= math.pi), a, wrapped)


def reference_reachable(contents: Any, yaw_rad: Any, points: Any, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The lookup rule of a MapContents in plain vectorised numpy. Returns (reachable bool
    (N,), sample_index int (N,), -1 where the input is not finite)."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    n = pts.shape[0]
    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (n,))
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    finite = np.isfinite(yaw) & np.isfinite(pts).all(axis=1) & math.isfinite(margin_m) & (margin_m >= 0.0)
    g = np.asarray(contents.yaw_samples_rad, dtype=np.float64)
    query = _wrap_to_pi(np.where(finite, yaw, 0.0))
    distance = np.abs(_wrap_to_pi(g[None, :] - query[:, None]))
    sample = np.argmin(distance, axis=1)  # the first minimum: ties go to the lower index
    cos_g, sin_g = np.cos(g)[sample], np.sin(g)[sample]
    d = cos_g * x + sin_g * y
    s = -sin_g * x + cos_g * y
    dg, zg = contents.d_grid, contents.z_grid
    with np.errstate(invalid="ignore"):
        in_grid = finite & (d >= dg.node(0)) & (d <= dg.last()) & (z >= zg.node(0)) & (z <= zg.last())
    d_safe = np.where(in_grid, d, dg.origin_m)
    z_safe = np.where(in_grid, z, zg.origin_m)
    j = np.minimum(((d_safe - dg.origin_m) * (1.0 / dg.spacing_m)).astype(np.int64), dg.count - 2)
    k = np.minimum(((z_safe - zg.origin_m) * (1.0 / zg.spacing_m)).astype(np.int64), zg.count - 2)
    node_begin = np.asarray(contents.node_begin, dtype=np.int64)
    intervals = np.asarray(contents.intervals_m, dtype=np.float64).reshape(-1, 2)
    most = int(np.diff(node_begin).max(initial=0))
    reachable = in_grid.copy()
    for dj in (0, 1):
        for dk in (0, 1):
            node = (sample * dg.count + j + dj) * zg.count + k + dk
            begin = node_begin[node]
            count = node_begin[node + 1] - begin
            inside = np.zeros(n, dtype=bool)
            for m in range(most):
                has = m < count
                row = np.where(has, begin + m, 0)
                inside |= has & (intervals[row, 0] + margin_m <= s) & (s <= intervals[row, 1] - margin_m)
            reachable &= inside
    return reachable, np.where(finite, sample, -1)


def reference_canonical_json(value: Any) -> str:
    """docs/map_format.md, "Canonical form", word for word."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
