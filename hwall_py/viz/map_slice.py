"""The reachable region of one wall plane, as the runtime lookup answers it.

For a wall of yaw `wall_yaw_rad` whose plane passes through `p_BaseContact_m`, the lookup's
sample g (the nearest), normal n = (cos g, sin g, 0), in-plane horizontal t = (-sin g, cos g, 0)
and plane offset d = n . p: the panel-centre positions p = d n + s t + z e_z on a square grid
of `step_m` over the map's z range and s in [-s_extent_m, s_extent_m], and for each whether the
map (ReachabilityMap.reachable, the conservative four-corner lookup with its margin) says the
board can be put there facing that wall. What the viewer draws is then exactly what the
controller's map would answer, not a re-implementation of the intervals.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class PlaneSlice:
    sample_index: int
    sample_yaw_rad: float
    d_m: float
    points_m: np.ndarray  # (N, 3) grid points on the plane, base frame
    reachable: np.ndarray  # (N,) bool

    @property
    def reachable_points_m(self) -> np.ndarray:
        return self.points_m[self.reachable]


def plane_slice(reachability_map, wall_yaw_rad: float, p_BaseContact_m, step_m: float = 0.02,
                s_extent_m: float = 1.2) -> PlaneSlice:
    """The reachable grid points of the plane of a wall (see the module docstring)."""
    if not (np.isfinite(step_m) and step_m > 0):
        raise ValueError(f"step_m must be finite and > 0, got {step_m!r}")
    snap = reachability_map.snap(float(wall_yaw_rad))
    if snap.sample_index < 0:
        raise ValueError(f"wall_yaw_rad {wall_yaw_rad!r} is not finite")
    g = snap.sample_yaw_rad
    n = np.array([np.cos(g), np.sin(g), 0.0])
    t = np.array([-np.sin(g), np.cos(g), 0.0])
    d = float(n @ np.asarray(p_BaseContact_m, dtype=float))
    zg = reachability_map.z_grid
    z = np.arange(zg.origin_m, zg.last() + 1e-9, step_m)
    s = np.arange(-s_extent_m, s_extent_m + 1e-9, step_m)
    S, Z = np.meshgrid(s, z, indexing="ij")
    points = d * n[None, :] + S.reshape(-1, 1) * t[None, :] + Z.reshape(-1, 1) * np.array([0.0, 0.0, 1.0])
    reachable = np.asarray(reachability_map.reachable(g, points), dtype=bool)
    return PlaneSlice(int(snap.sample_index), float(g), d, points, reachable)


__all__ = ["PlaneSlice", "plane_slice"]
