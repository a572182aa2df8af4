"""Synthetic maps with exactly known answers: the per-plane slices of one or two balls.

The "robot" of such a map can put the panel centre anywhere in a ball B = {p : |p - c| <= r},
with any orientation. On the plane of orientation yaw g at distance d (n = (cos g, sin g, 0),
t = (-sin g, cos g, 0), docs/map_format.md) at height z, a point is p = d n + s t + z e_z, so

    |p - c|^2 = (d - n.c)^2 + (s - t.c)^2 + (z - c_z)^2 <= r^2

and the stored interval of s is the chord t.c +- sqrt(r^2 - (d - n.c)^2 - (z - c_z)^2)
(none where the radicand is negative). With two balls a line can cross both: two intervals,
or one where the chords overlap or touch. Lookup tests compare against this geometry, and a
demo can run without building a real map. The identity fields say the map is synthetic.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from hwall_py.maps.mapfile import NO_URDF_SHA256, Grid1D, MapContents, RobotIdentity, canonical_json

SYNTHETIC_ROBOT_NAME = "synthetic"


def ball_chord(
    center_m: Sequence[float], radius_m: float, yaw_rad: float, d_m: float, z_m: float
) -> tuple[float, float] | None:
    """The interval [lo, hi] of s where line (yaw, d, z) lies in the ball, or None."""
    cx, cy, cz = (float(v) for v in center_m)
    n_dot_c = math.cos(yaw_rad) * cx + math.sin(yaw_rad) * cy
    t_dot_c = -math.sin(yaw_rad) * cx + math.cos(yaw_rad) * cy
    radicand = radius_m**2 - (d_m - n_dot_c) ** 2 - (z_m - cz) ** 2
    if radicand < 0.0:
        return None
    half = math.sqrt(radicand)
    return (t_dot_c - half, t_dot_c + half)


def _chords(center_m, radius_m, yaw, d, z):
    """Chords of one ball on every node: lo, hi (N,) and whether the node has one."""
    c = np.asarray(center_m, dtype=np.float64)
    n_dot_c = np.cos(yaw) * c[0] + np.sin(yaw) * c[1]
    t_dot_c = -np.sin(yaw) * c[0] + np.cos(yaw) * c[1]
    radicand = (
        radius_m**2
        - (d[None, :, None] - n_dot_c[:, None, None]) ** 2
        - (z[None, None, :] - c[2]) ** 2
    )
    present = radicand >= 0.0
    half = np.sqrt(np.where(present, radicand, 0.0))
    lo = t_dot_c[:, None, None] - half
    hi = t_dot_c[:, None, None] + half
    return lo.reshape(-1), hi.reshape(-1), present.reshape(-1)


def sphere_map(
    center_m: Sequence[float],
    radius_m: float,
    yaw_samples_rad: Sequence[float],
    d_grid: Grid1D,
    z_grid: Grid1D,
    *,
    second_center_m: Sequence[float] | None = None,
    second_radius_m: float | None = None,
    roll_free: bool = True,
    lookup_margin_m: float = 0.0,
    base_frame: str = "iiwa_link_0",
    panel_frame: str = "panel",
) -> MapContents:
    """The exact per-plane map of the ball (center_m, radius_m), or of the union of two
    balls when second_center_m and second_radius_m are given. Validated before return."""
    balls = [(np.asarray(center_m, dtype=np.float64).reshape(3), float(radius_m))]
    if (second_center_m is None) != (second_radius_m is None):
        raise ValueError("give both second_center_m and second_radius_m, or neither")
    if second_center_m is not None:
        balls.append((np.asarray(second_center_m, dtype=np.float64).reshape(3), float(second_radius_m)))
    for center, radius in balls:
        if not (np.all(np.isfinite(center)) and math.isfinite(radius) and radius > 0.0):
            raise ValueError(f"a ball needs a finite centre and a radius > 0, got {center.tolist()}, {radius}")

    yaw = np.asarray(yaw_samples_rad, dtype=np.float64).reshape(-1)
    d, z = d_grid.nodes(), z_grid.nodes()
    lo1, hi1, has1 = _chords(balls[0][0], balls[0][1], yaw, d, z)
    if len(balls) == 1:
        first_lo, first_hi, has_first = lo1, hi1, has1
        second_lo = second_hi = np.zeros_like(lo1)
        has_second = np.zeros_like(has1)
    else:
        lo2, hi2, has2 = _chords(balls[1][0], balls[1][1], yaw, d, z)
        both = has1 & has2
        one_first = np.where(both, lo1 <= lo2, has1)  # which chord comes first on the line
        first_lo, first_hi = np.where(one_first, lo1, lo2), np.where(one_first, hi1, hi2)
        other_lo, other_hi = np.where(one_first, lo2, lo1), np.where(one_first, hi2, hi1)
        # Overlapping or touching chords are one interval (the file refuses touching pairs).
        merged = both & (other_lo <= first_hi)
        first_hi = np.where(merged, np.maximum(first_hi, other_hi), first_hi)
        has_first = has1 | has2
        has_second = both & ~merged
        second_lo, second_hi = other_lo, other_hi

    pairs = np.stack(
        [np.stack([first_lo, first_hi], axis=-1), np.stack([second_lo, second_hi], axis=-1)], axis=1
    )  # (N, 2 slots, 2)
    keep = np.stack([has_first, has_second], axis=1)  # (N, 2 slots)
    counts = keep.sum(axis=1)
    node_begin = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=node_begin[1:])

    build = {
        "builder": "hwall_py.maps.synthetic.sphere_map",
        "synthetic": True,
        "balls": [{"center_m": [float(v) for v in c], "radius_m": r} for c, r in balls],
    }
    contents = MapContents(
        robot=RobotIdentity(
            robot_name=SYNTHETIC_ROBOT_NAME,
            tool_name="synthetic_ball" if len(balls) == 1 else "synthetic_two_balls",
            urdf_sha256=NO_URDF_SHA256,
            base_frame=base_frame,
            panel_frame=panel_frame,
        ),
        yaw_samples_rad=yaw,
        d_grid=Grid1D(float(d_grid.origin_m), float(d_grid.spacing_m), int(d_grid.count)),
        z_grid=Grid1D(float(z_grid.origin_m), float(z_grid.spacing_m), int(z_grid.count)),
        roll_free=roll_free,
        lookup_margin_m=lookup_margin_m,
        joint_limit_margin_rad=0.0,
        build_settings_json=canonical_json(build),
        node_begin=node_begin.astype(np.uint32),
        intervals_m=pairs[keep].reshape(-1, 2),
    )
    contents.validate()
    return contents


def demo_sphere_map() -> MapContents:
    """A stand-in for a real iiwa map: the 0.8 m ball about the shoulder (0.34 m above
    iiwa_link_0) that the wrist centre reaches, on the paper's seven yaw samples and
    5 cm grids."""
    return sphere_map(
        center_m=(0.0, 0.0, 0.34),
        radius_m=0.8,
        yaw_samples_rad=np.radians(np.arange(-45.0, 46.0, 15.0)),
        d_grid=Grid1D(0.2, 0.05, 17),
        z_grid=Grid1D(-0.3, 0.05, 29),
    )


class Solid:
    """A reachable set with an exactly known answer, the same on every orientation: the union
    of closed balls minus open balls and open boxes, all in plane coordinates (d, s, z)
    (metres, docs/map_format.md). Holes make the per-line sets split, merge and pinch (a hole
    ball's chords close to a point where a line is tangent to it), and a box makes interval
    ends step between nodes (like a collision cut): the cases a lookup between nodes must
    not get wrong.

    balls, hole_balls: ((d, s, z) centre, radius); hole_boxes: ((d0, d1), (s0, s1), (z0, z1)).
    """

    def __init__(self, balls, hole_balls=(), hole_boxes=()):
        self.balls = [(np.asarray(c, dtype=np.float64).reshape(3), float(r)) for c, r in balls]
        self.hole_balls = [(np.asarray(c, dtype=np.float64).reshape(3), float(r)) for c, r in hole_balls]
        self.hole_boxes = [tuple((float(a), float(b)) for a, b in box) for box in hole_boxes]
        if not self.balls:
            raise ValueError("a Solid needs at least one ball")

    def contains(self, d_m, s_m, z_m) -> np.ndarray:
        """bool, broadcast over the arguments: is (d, s, z) in the set?"""
        d, s, z = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (d_m, s_m, z_m)))
        inside = np.zeros(d.shape, dtype=bool)
        for c, r in self.balls:
            inside |= (d - c[0]) ** 2 + (s - c[1]) ** 2 + (z - c[2]) ** 2 <= r * r
        for c, r in self.hole_balls:
            inside &= ~((d - c[0]) ** 2 + (s - c[1]) ** 2 + (z - c[2]) ** 2 < r * r)
        for (d0, d1), (s0, s1), (z0, z1) in self.hole_boxes:
            inside &= ~((d0 < d) & (d < d1) & (s0 < s) & (s < s1) & (z0 < z) & (z < z1))
        return inside

    def line_intervals(self, d_m: float, z_m: float) -> list[tuple[float, float]]:
        """The set on line (d, z): sorted, strictly separated closed intervals of s."""
        chords = []
        for c, r in self.balls:
            radicand = r * r - (d_m - c[0]) ** 2 - (z_m - c[2]) ** 2
            if radicand >= 0.0:
                chords.append((c[1] - math.sqrt(radicand), c[1] + math.sqrt(radicand)))
        chords.sort()
        merged: list[list[float]] = []
        for lo, hi in chords:
            if merged and lo <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        cuts = []  # open intervals of s removed on this line
        for c, r in self.hole_balls:
            radicand = r * r - (d_m - c[0]) ** 2 - (z_m - c[2]) ** 2
            if radicand > 0.0:
                cuts.append((c[1] - math.sqrt(radicand), c[1] + math.sqrt(radicand)))
        for (d0, d1), (s0, s1), (z0, z1) in self.hole_boxes:
            if d0 < d_m < d1 and z0 < z_m < z1:
                cuts.append((s0, s1))
        out = [tuple(iv) for iv in merged]
        for a, b in cuts:
            kept = []
            for lo, hi in out:
                if b <= lo or a >= hi:  # the open cut misses [lo, hi] (or only touches an end)
                    kept.append((lo, hi))
                    continue
                if lo <= a:
                    kept.append((lo, a))
                if b <= hi:
                    kept.append((b, hi))
            out = kept
        return out


def solid_map(solid: Solid, yaw_samples_rad: Sequence[float], d_grid: Grid1D, z_grid: Grid1D, *,
              lookup_margin_m: float = 0.0, roll_free: bool = True) -> MapContents:
    """The exact per-plane map of `solid` (the same on every orientation). Validated."""
    yaw = np.asarray(yaw_samples_rad, dtype=np.float64).reshape(-1)
    per_line = [solid.line_intervals(d_grid.node(j), z_grid.node(k))
                for j in range(d_grid.count) for k in range(z_grid.count)]
    counts = [len(v) for v in per_line] * len(yaw)
    node_begin = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=node_begin[1:])
    rows = [iv for _ in yaw for v in per_line for iv in v]
    build = {"builder": "hwall_py.maps.synthetic.solid_map", "synthetic": True,
             "solid": {"balls": [[c.tolist(), r] for c, r in solid.balls],
                       "hole_balls": [[c.tolist(), r] for c, r in solid.hole_balls],
                       "hole_boxes": [list(map(list, b)) for b in solid.hole_boxes]}}
    contents = MapContents(
        robot=RobotIdentity(robot_name=SYNTHETIC_ROBOT_NAME, tool_name="synthetic_solid", urdf_sha256=NO_URDF_SHA256,
                            base_frame="iiwa_link_0", panel_frame="panel"),
        yaw_samples_rad=yaw,
        d_grid=Grid1D(float(d_grid.origin_m), float(d_grid.spacing_m), int(d_grid.count)),
        z_grid=Grid1D(float(z_grid.origin_m), float(z_grid.spacing_m), int(z_grid.count)),
        roll_free=roll_free, lookup_margin_m=lookup_margin_m, joint_limit_margin_rad=0.0,
        build_settings_json=canonical_json(build),
        node_begin=node_begin.astype(np.uint32),
        intervals_m=np.asarray(rows, dtype=np.float64).reshape(-1, 2),
    )
    contents.validate()
    return contents
