"""Brute-force maps from an oracle: sample every node line densely, bisect each transition.

Slow (every sample is an IK query) and blind to features narrower than the sampling step, so
it is no substitute for the builder; it makes small maps with an answer independent of the
builder, for tests of `check` and `compare` and for spot checks of single lines.
"""

from __future__ import annotations

import numpy as np

from hwall_py.maps.mapfile import Grid1D, MapContents, RobotIdentity, merge_intervals
from hwall_py.mapcheck.check import node_line_points


def bisect_transitions(oracle, yaw_rad: float, d_m, z_m, s_reached_m, s_unreached_m, tolerance_m: float = 2.5e-4,
                       seeds=None) -> np.ndarray:
    """For each line, the transition between a reachable s and an unreachable s (to tolerance)."""
    a = np.array(s_reached_m, dtype=np.float64).reshape(-1)
    b = np.array(s_unreached_m, dtype=np.float64).reshape(-1)
    d = np.broadcast_to(np.asarray(d_m, dtype=np.float64), a.shape)
    z = np.broadcast_to(np.asarray(z_m, dtype=np.float64), a.shape)
    q_in = None if seeds is None else np.array(seeds, dtype=np.float64)
    while True:
        live = np.flatnonzero(np.abs(b - a) > tolerance_m)
        if live.size == 0:
            return 0.5 * (a + b)
        m = 0.5 * (a[live] + b[live])
        reached, q = oracle.query(yaw_rad, node_line_points(yaw_rad, d[live], m, z[live]),
                                  seeds=None if q_in is None else q_in[live])
        a[live[reached]] = m[reached]
        b[live[~reached]] = m[~reached]
        if q_in is not None and q is not None and reached.any():
            q_in[live[reached]] = q[reached]


def line_intervals(oracle, yaw_rad: float, d_m: np.ndarray, z_m: np.ndarray, s_min_m: float, s_max_m: float,
                   step_m: float = 0.025, tolerance_m: float = 2.5e-4) -> list[np.ndarray]:
    """Reachable intervals of s on each line (d_m[l], z_m[l]) within [s_min_m, s_max_m]."""
    d = np.asarray(d_m, dtype=np.float64).reshape(-1)
    z = np.asarray(z_m, dtype=np.float64).reshape(-1)
    s = np.arange(s_min_m, s_max_m + 0.5 * step_m, step_m)
    L, S = len(d), len(s)
    reached, q = oracle.query(yaw_rad, node_line_points(yaw_rad, np.repeat(d, S), np.tile(s, L), np.repeat(z, S)))
    reached = reached.reshape(L, S)
    q = None if q is None else q.reshape(L, S, -1)
    rises = []  # (line, reachable s, unreachable s, seed) at every transition
    for line in range(L):
        r = reached[line]
        for c in np.flatnonzero(r[1:] != r[:-1]):
            inside, outside = (c + 1, c) if r[c + 1] else (c, c + 1)
            rises.append((line, s[inside], s[outside], None if q is None else q[line, inside], inside > outside))
    if rises:
        lines = np.array([t[0] for t in rises])
        seeds = None if q is None else np.array([t[3] for t in rises])
        edge = bisect_transitions(oracle, yaw_rad, d[lines], z[lines], [t[1] for t in rises], [t[2] for t in rises],
                                  tolerance_m, seeds)
    out = []
    for line in range(L):
        r = reached[line]
        pieces = []
        idx = [n for n, t in enumerate(rises) if t[0] == line]
        lo = s[0] if r[0] else None
        for n in idx:
            if rises[n][4]:  # reachable above the transition: an interval starts
                lo = edge[n]
            else:
                pieces.append((lo, edge[n]))
                lo = None
        if lo is not None:
            pieces.append((lo, s[-1]))
        out.append(merge_intervals(pieces) if pieces else np.zeros((0, 2)))
    return out


def brute_force_map(oracle, yaw_samples_rad, d_grid: Grid1D, z_grid: Grid1D, *, roll_free: bool,
                    joint_limit_margin_rad: float = 0.0, urdf_sha256: str = "0" * 64, s_range_m=(-1.1, 1.1),
                    step_m: float = 0.025, tolerance_m: float = 2.5e-4, build_extra: dict | None = None) -> MapContents:
    """A map whose every node holds line_intervals() of the oracle (see the module docstring)."""
    yaw = np.asarray(yaw_samples_rad, dtype=np.float64).reshape(-1)
    D, Z = np.meshgrid(d_grid.nodes(), z_grid.nodes(), indexing="ij")
    per_node = []
    for g in yaw:
        per_node += line_intervals(oracle, float(g), D.reshape(-1), Z.reshape(-1), s_range_m[0], s_range_m[1],
                                   step_m, tolerance_m)
    build = {"builder": "hwall_py.mapcheck.bruteforce", "step_m": step_m, "tolerance_m": tolerance_m,
             "s_range_m": list(s_range_m)}
    build.update(build_extra or {})
    contents = MapContents.empty(
        RobotIdentity("kuka_lbr_iiwa_7_r800", "hwall_board_400x300x5", urdf_sha256, "iiwa_link_0", "panel"),
        yaw, d_grid, z_grid, roll_free=roll_free, joint_limit_margin_rad=joint_limit_margin_rad,
        build_settings=build)
    contents.set_all_intervals(per_node)
    contents.validate()
    return contents


__all__ = ["bisect_transitions", "brute_force_map", "line_intervals"]
