"""Grids of a map build: yaw samples, plane distances d and heights z.

The default grid is the paper's (seven yaws -45..45 deg in 15 deg steps; 38 planes x 31
heights at 50 mm) placed around the arm's actual reach, derived from the model:

- d: the plane whose wrist line passes through the shoulder is the widest one,
  d* = c . n + L (c the shoulder, L how far the wrist centre lies behind the panel along
  the normal); a node sits on d*, with floor((count - 1) / 2) nodes below it and the rest
  above, so that d* +- r_max (the wrist's reach about the shoulder) is covered;
- z: a node sits at the shoulder's height (of the panel: z* = c_z - w_y), and the top node
  is the first at or above z* + r_max (the highest the panel can be); the rest go below.

Parsing of the command line's grid options lives here too (`parse_yaw_deg`, `parse_range`).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from hwall_py.maps.mapfile import Grid1D
from hwall_py.mapbuild.kinematics import ArmModel

PAPER_YAW_DEG = (-45.0, -30.0, -15.0, 0.0, 15.0, 30.0, 45.0)
PAPER_SPACING_M = 0.05
PAPER_D_COUNT = 38
PAPER_Z_COUNT = 31


class GridError(ValueError):
    """A bad grid or yaw list (the message names the problem and the fix)."""


def parse_number_list(text: str, what: str, unit: str) -> list[float]:
    """'LO:HI:STEP' (inclusive of HI when it falls on the grid) or 'A,B,C'."""
    text = text.strip()
    if not text:
        raise GridError(f"{what} is empty; give LO:HI:STEP or a comma-separated list ({unit})")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise GridError(f"{what} {text!r}: a range is LO:HI:STEP ({unit}), e.g. -45:45:15")
        try:
            lo, hi, step = (float(p) for p in parts)
        except ValueError:
            raise GridError(f"{what} {text!r}: LO, HI and STEP must be numbers ({unit})") from None
        if not all(math.isfinite(v) for v in (lo, hi, step)):
            raise GridError(f"{what} {text!r}: LO, HI and STEP must be finite")
        if step <= 0:
            raise GridError(f"{what} {text!r}: STEP must be > 0")
        if hi < lo:
            raise GridError(f"{what} {text!r} is inverted: HI ({hi:g}) is below LO ({lo:g})")
        count = int(math.floor((hi - lo) / step + 1e-9)) + 1
        return [lo + step * i for i in range(count)]
    try:
        values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise GridError(f"{what} {text!r}: not a comma-separated list of numbers ({unit})") from None
    if not values:
        raise GridError(f"{what} is empty")
    if not all(math.isfinite(v) for v in values):
        raise GridError(f"{what} {text!r}: every value must be finite")
    return values


def parse_yaw_deg(text: str) -> list[float]:
    """Yaw samples in degrees: a range or a list; must be strictly increasing in (-180, 180]."""
    values = parse_number_list(text, "--yaw-deg", "degrees")
    check_yaw_samples_deg(values)
    return values


def check_yaw_samples_deg(values: Sequence[float]) -> None:
    if len(values) == 0:
        raise GridError("no yaw samples: give at least one orientation (--yaw-deg)")
    for i, v in enumerate(values):
        if not math.isfinite(v) or not -180.0 < v <= 180.0:
            raise GridError(f"yaw sample {v!r} deg is outside (-180, 180]; wrap it into that range")
        if i and not v > values[i - 1]:
            raise GridError(f"yaw samples must be strictly increasing: {values[i - 1]:g} is followed by {v:g} deg")


def grid_from_range(text: str, what: str) -> Grid1D:
    """'LO:HI:STEP' in metres -> Grid1D (at least 2 nodes)."""
    if ":" not in text:
        raise GridError(f"{what} {text!r}: give LO:HI:STEP in metres, e.g. -0.6:1.2:0.05")
    values = parse_number_list(text, what, "metres")
    lo, hi, step = (float(p) for p in text.split(":"))
    grid = Grid1D(lo, step, len(values))
    check_grid(grid, what)
    return grid


def check_grid(grid: Grid1D, what: str) -> None:
    if not (math.isfinite(grid.origin_m) and math.isfinite(grid.spacing_m)):
        raise GridError(f"{what}: origin and spacing must be finite")
    if not grid.spacing_m > 0:
        raise GridError(f"{what}: spacing {grid.spacing_m!r} m must be > 0")
    if grid.count < 2:
        raise GridError(f"{what}: {grid.count} node(s); a grid needs at least 2 (HI must be at least LO + STEP)")


def default_grids(
    arm: ArmModel,
    yaw_samples_rad: Sequence[float],
    spacing_m: float = PAPER_SPACING_M,
    d_count: int | None = None,
    z_count: int | None = None,
) -> tuple[Grid1D, Grid1D]:
    """The default d and z grids (module docstring). With another spacing than the paper's,
    the counts scale so that the grids cover the same extent."""
    if not (math.isfinite(spacing_m) and spacing_m > 0):
        raise GridError(f"grid spacing {spacing_m!r} m must be a finite number > 0")
    scale = PAPER_SPACING_M / spacing_m
    if d_count is None:
        d_count = max(2, int(round((PAPER_D_COUNT - 1) * scale)) + 1)
    if z_count is None:
        z_count = max(2, int(round((PAPER_Z_COUNT - 1) * scale)) + 1)
    ring = arm.ring_bound()
    if ring is not None:
        centre, reach = ring.shoulder_m, ring.r_max_m
        behind = -float(ring.wrist_in_panel_m[2])
        up = float(ring.wrist_in_panel_m[1])
    else:
        centre, reach = arm.reach_bound_m()
        behind, up = 0.0, 0.0
    yaws = np.asarray(yaw_samples_rad, dtype=float)
    d_star = [float(centre @ np.array([math.cos(g), math.sin(g), 0.0])) + behind for g in yaws]
    d_mid = 0.5 * (min(d_star) + max(d_star))
    below = (d_count - 1) // 2
    d_grid = Grid1D(_round_mm(d_mid - below * spacing_m), spacing_m, d_count)
    z_star = float(centre[2]) - up
    above = int(math.ceil(reach / spacing_m - 1e-9))
    above = min(above, z_count - 1)
    z_grid = Grid1D(_round_mm(z_star - (z_count - 1 - above) * spacing_m), spacing_m, z_count)
    return d_grid, z_grid


def _round_mm(x: float) -> float:
    """Origins to a tenth of a millimetre: readable headers, no effect on coverage."""
    return round(x, 4)
