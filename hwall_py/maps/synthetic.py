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
