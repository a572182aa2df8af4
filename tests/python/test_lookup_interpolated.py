"""The interpolated lookup (LookupRule.INTERPOLATED, map_lookup.hpp step 5) where the true set
pinches, splits and steps between nodes: synthetic solids with an exactly known answer
(hwall_py.maps.synthetic.Solid). The lookup must never claim a point outside the solid and
must claim more of the solid than the four-corner rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwall_py.maps import Grid1D
from hwall_py.maps.reachability import LookupRule, ReachabilityMap
from hwall_py.maps.synthetic import Solid, solid_map

YAWS = np.radians([-30.0, 0.0, 30.0])
D_GRID = Grid1D(-0.85, 0.05, 36)  # -0.85 .. 0.90 m
Z_GRID = Grid1D(-0.50, 0.05, 29)  # -0.50 .. 0.90 m

# Each solid is a reach ball (0.8 m about the shoulder at z 0.34, like the wrist's) with the
# features the real maps have: an inner hole whose chords close to a point where a line is
# tangent to it (the interval splits and merges, and the hole's ends curve the unsafe way,
# infinitely so at the tangent), a box cut whose top face makes the ends step between two
# z nodes and whose front face between two d nodes (a collision cut), and a second ball that
# meets the first in a waist. Centres and sizes are off the 50 mm grid.
SOLIDS = {
    "ball_with_inner_hole": Solid(balls=[((0.0, 0.0, 0.34), 0.80)], hole_balls=[((0.013, 0.007, 0.353), 0.231)]),
    "ball_with_off_centre_holes": Solid(
        balls=[((0.0, 0.0, 0.34), 0.80)],
        hole_balls=[((0.21, -0.17, 0.48), 0.163), ((-0.33, 0.26, 0.07), 0.118)]),
    "ball_with_box_cut": Solid(
        balls=[((0.0, 0.0, 0.34), 0.80)],
        hole_boxes=[((-0.9, 0.127), (-0.337, 0.291), (-0.6, 0.163))]),
    "hole_and_cut": Solid(
        balls=[((0.0, 0.0, 0.34), 0.80)],
        hole_balls=[((0.013, 0.007, 0.353), 0.231)],
        hole_boxes=[((-0.9, 0.127), (-0.337, 0.291), (-0.6, 0.163)), ((0.433, 0.9), (0.12, 0.9), (0.571, 0.9))]),
    "two_balls_waist": Solid(balls=[((0.0, -0.2, 0.34), 0.55), ((0.07, 0.55, 0.31), 0.33)]),
}


def plane_points(yaw: float, d: np.ndarray, s: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.column_stack([d * math.cos(yaw) - s * math.sin(yaw), d * math.sin(yaw) + s * math.cos(yaw), z])


def random_plane_queries(rng: np.random.Generator, n: int):
    d = rng.uniform(D_GRID.node(0), D_GRID.last(), n)
    s = rng.uniform(-0.9, 0.9, n)
    z = rng.uniform(Z_GRID.node(0), Z_GRID.last(), n)
    return d, s, z


@pytest.fixture(scope="module", params=sorted(SOLIDS))
def case(request):
    solid = SOLIDS[request.param]
    contents = solid_map(solid, YAWS, D_GRID, Z_GRID)
    return request.param, solid, contents


@pytest.mark.parametrize("margin_m", [0.0, 0.002])
def test_never_claims_outside_the_solid_and_beats_the_four_corner_rule(case, margin_m):
    name, solid, contents = case
    interpolated = ReachabilityMap.from_contents(contents, margin_m=margin_m)
    four_corner = ReachabilityMap.from_contents(contents, margin_m=margin_m, rule=LookupRule.FOUR_CORNER)
    assert interpolated.rule is LookupRule.INTERPOLATED and four_corner.rule is LookupRule.FOUR_CORNER
    rng = np.random.default_rng([12, len(name)])
    n = 200_000
    reached = claimed_new = claimed_old = 0
    for yaw in YAWS:
        d, s, z = random_plane_queries(rng, n)
        pts = plane_points(float(yaw), d, s, z)
        truth = solid.contains(d, s, z)
        new = interpolated.reachable(float(yaw), pts)
        old = four_corner.reachable(float(yaw), pts)
        wrong = np.flatnonzero(new & ~truth)
        assert wrong.size == 0, (
            f"{name}: the interpolated lookup claims {wrong.size} points outside the solid, e.g. "
            f"d {d[wrong[0]]:.4f} s {s[wrong[0]]:.4f} z {z[wrong[0]]:.4f} m")
        reached += int(truth.sum())
        claimed_new += int((new & truth).sum())
        claimed_old += int((old & truth).sum())
    assert claimed_new > claimed_old, f"{name}: interpolation claims no more than the four-corner rule"
    print(f"{name} margin {margin_m}: recall four-corner {claimed_old / reached:.4f}, "
          f"interpolated {claimed_new / reached:.4f}")


def test_dense_near_the_pinch(case):
    """Many points right where the hole's chords close (lines tangent to the hole ball), at
    the outer surface and next to the box's faces: the places an interpolation of the ends
    would overshoot. Outer surfaces and boxes: no claim outside the solid. Holes: a hole
    born between nodes can be wider mid-cell than at any corner (assumption (T) of
    docs/map_format.md, shared with the four-corner rule, which claims such points too); the
    interpolation must not add a wrong claim there that the four-corner rule does not make."""
    name, solid, contents = case
    interpolated = ReachabilityMap.from_contents(contents, margin_m=0.0)
    four_corner = ReachabilityMap.from_contents(contents, margin_m=0.0, rule=LookupRule.FOUR_CORNER)
    rng = np.random.default_rng([13, len(name)])
    features = [(c, r, True) for c, r in solid.hole_balls] + [(c, r, False) for c, r in solid.balls]
    n = 100_000
    for c, r, is_hole in features:
        # points on a shell of the feature's surface, within 3 cm of it
        direction = rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        p = c + direction * (r + rng.uniform(-0.03, 0.03, n))[:, None]
        d, s, z = p[:, 0], p[:, 1], p[:, 2]
        keep = (d >= D_GRID.node(0)) & (d <= D_GRID.last()) & (z >= Z_GRID.node(0)) & (z <= Z_GRID.last())
        d, s, z = d[keep], s[keep], z[keep]
        yaw = float(YAWS[1])
        pts = plane_points(yaw, d, s, z)
        new = interpolated.reachable(yaw, pts)
        wrong = new & ~solid.contains(d, s, z)
        if is_hole:
            wrong &= ~four_corner.reachable(yaw, pts)
        wrong = np.flatnonzero(wrong)
        assert wrong.size == 0, (
            f"{name}: {wrong.size} claims outside the solid near a {'hole' if is_hole else 'ball'} surface"
            f"{' that the four-corner rule does not make' if is_hole else ''}, e.g. "
            f"d {d[wrong[0]]:.4f} s {s[wrong[0]]:.4f} z {z[wrong[0]]:.4f} m")
    for (d0, d1), (s0, s1), (z0, z1) in solid.hole_boxes:
        d = rng.uniform(max(d0, D_GRID.node(0)) - 0.06, min(d1, D_GRID.last()) + 0.06, n).clip(D_GRID.node(0), D_GRID.last())
        s = rng.uniform(s0 - 0.06, s1 + 0.06, n)
        z = rng.uniform(max(z0, Z_GRID.node(0)) - 0.06, min(z1, Z_GRID.last()) + 0.06, n).clip(Z_GRID.node(0), Z_GRID.last())
        yaw = float(YAWS[0])
        new = interpolated.reachable(yaw, plane_points(yaw, d, s, z))
        wrong = np.flatnonzero(new & ~solid.contains(d, s, z))
        assert wrong.size == 0, (
            f"{name}: {wrong.size} claims inside a box cut, e.g. d {d[wrong[0]]:.4f} s {s[wrong[0]]:.4f} "
            f"z {z[wrong[0]]:.4f} m")


def test_on_node_lines_neither_rule_claims_outside_the_solid():
    """Queries on node lines (where rounding picks either neighbouring cell) claim nothing outside the solid."""
    solid = SOLIDS["hole_and_cut"]
    contents = solid_map(solid, YAWS, D_GRID, Z_GRID)
    rng = np.random.default_rng(5)
    for rule in LookupRule:
        rmap = ReachabilityMap.from_contents(contents, margin_m=0.0, rule=rule)
        j = rng.integers(1, D_GRID.count - 1, 5000)
        k = rng.integers(1, Z_GRID.count - 1, 5000)
        s = rng.uniform(-0.9, 0.9, 5000)
        d, z = D_GRID.origin_m + D_GRID.spacing_m * j, Z_GRID.origin_m + Z_GRID.spacing_m * k
        claimed = rmap.reachable(0.0, plane_points(0.0, d, s, z))
        assert not np.any(claimed & ~solid.contains(d, s, z)), rule


def test_rule_names_and_errors():
    contents = solid_map(SOLIDS["ball_with_box_cut"], YAWS, D_GRID, Z_GRID)
    assert ReachabilityMap.from_contents(contents, rule="four_corner").rule is LookupRule.FOUR_CORNER
    assert "rule interpolated" in repr(ReachabilityMap.from_contents(contents))
    with pytest.raises(ValueError, match="unknown lookup rule 'bilinear'"):
        ReachabilityMap.from_contents(contents, rule="bilinear")
