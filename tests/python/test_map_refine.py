"""The refinement section (format version 2) and the lookup that uses it, where the true set
pinches, splits and steps between nodes: synthetic solids with an exact answer
(hwall_py.maps.synthetic.Solid), refined by hwall_py.mapbuild.refine with exact sub-lines.
A refined map must never claim a point outside the solid, must claim more of it than the
same map without refinement, and must read and write as version 2 without touching the
base part; the builder's stages on a patch give sub-lines that IK agrees with."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwall_py.maps import FORMAT_VERSION, FORMAT_VERSION_REFINED, Grid1D, MapFileError, decode_map, encode_map, sub_line_slot
from hwall_py.maps.reachability import LookupRule, ReachabilityMap
from hwall_py.maps.synthetic import Solid, solid_map
from hwall_py.mapbuild import refine

YAWS = np.radians([-30.0, 0.0, 30.0])
D_GRID = Grid1D(-0.85, 0.05, 36)  # -0.85 .. 0.90 m
Z_GRID = Grid1D(-0.50, 0.05, 29)  # -0.50 .. 0.90 m

# The solids of test_lookup_interpolated.py: a reach ball with an inner hole whose chords close
# to a point (a line tangent to it), off-centre holes, box cuts whose faces step the ends
# between nodes (a collision cut), and two balls meeting in a waist.
SOLIDS = {
    "ball_with_inner_hole": Solid(balls=[((0.0, 0.0, 0.34), 0.80)], hole_balls=[((0.013, 0.007, 0.353), 0.231)]),
    "ball_with_box_cut": Solid(
        balls=[((0.0, 0.0, 0.34), 0.80)],
        hole_boxes=[((-0.9, 0.127), (-0.337, 0.291), (-0.6, 0.163))]),
    "hole_and_cut": Solid(
        balls=[((0.0, 0.0, 0.34), 0.80)],
        hole_balls=[((0.013, 0.007, 0.353), 0.231)],
        hole_boxes=[((-0.9, 0.127), (-0.337, 0.291), (-0.6, 0.163)), ((0.433, 0.9), (0.12, 0.9), (0.571, 0.9))]),
    "two_balls_waist": Solid(balls=[((0.0, -0.2, 0.34), 0.55), ((0.07, 0.55, 0.31), 0.33)]),
}


def exact_patch_solver(solid: Solid):
    def solve(i, yaw, d_nodes, z_nodes):
        return [np.asarray(solid.line_intervals(float(d), float(z)), dtype=float).reshape(-1, 2)
                for d in d_nodes for z in z_nodes]
    return solve


def plane_points(yaw: float, d, s, z) -> np.ndarray:
    return np.column_stack([d * math.cos(yaw) - s * math.sin(yaw), d * math.sin(yaw) + s * math.cos(yaw), z])


@pytest.fixture(scope="module", params=sorted(SOLIDS))
def case(request):
    solid = SOLIDS[request.param]
    base = solid_map(solid, YAWS, D_GRID, Z_GRID)
    losses = refine.cell_losses(base)
    cells = refine.select_cells(losses)
    refined = refine.refine_contents(base, cells, 5, exact_patch_solver(solid))
    return request.param, solid, base, refined, cells


def test_refined_map_is_version_2_and_round_trips(case):
    name, solid, base, refined, cells = case
    assert base.format_version == FORMAT_VERSION and base.refinement is None
    assert refined.format_version == FORMAT_VERSION_REFINED
    assert 0 < len(cells) < base.cell_count
    back = decode_map(encode_map(refined))
    assert back == refined and encode_map(back) == encode_map(refined)
    # The base part is untouched: without the section, the bytes are the base map's.
    stripped = decode_map(encode_map(refined))
    stripped.set_refinement(0, {})
    assert encode_map(stripped) == encode_map(base)
    assert "refinement:" in refined.describe()


@pytest.mark.parametrize("margin_m", [0.0, 0.002])
def test_never_claims_outside_the_solid_and_claims_more_than_the_base_map(case, margin_m):
    name, solid, base, refined, cells = case
    rng = np.random.default_rng([21, len(name)])
    n = 200_000
    for rule in (LookupRule.INTERPOLATED, LookupRule.FOUR_CORNER):
        before = ReachabilityMap.from_contents(base, margin_m=margin_m, rule=rule)
        after = ReachabilityMap.from_contents(refined, margin_m=margin_m, rule=rule)
        reached = claimed_before = claimed_after = 0
        for yaw in YAWS:
            d = rng.uniform(D_GRID.node(0), D_GRID.last(), n)
            s = rng.uniform(-0.9, 0.9, n)
            z = rng.uniform(Z_GRID.node(0), Z_GRID.last(), n)
            pts = plane_points(float(yaw), d, s, z)
            truth = solid.contains(d, s, z)
            new = after.reachable(float(yaw), pts)
            old = before.reachable(float(yaw), pts)
            wrong = np.flatnonzero(new & ~truth)
            assert wrong.size == 0, (
                f"{name} {rule.name}: the refined map claims {wrong.size} points outside the solid, e.g. "
                f"d {d[wrong[0]]:.4f} s {s[wrong[0]]:.4f} z {z[wrong[0]]:.4f} m")
            reached += int(truth.sum())
            claimed_before += int((old & truth).sum())
            claimed_after += int((new & truth).sum())
        assert claimed_after > claimed_before, f"{name} {rule.name}: refinement claims no more"
        print(f"{name} {rule.name} margin {margin_m}: recall {claimed_before / reached:.4f} -> "
              f"{claimed_after / reached:.4f} ({len(cells)} of {base.cell_count} cells refined 5 x 5)")


def test_dense_near_the_surfaces_and_the_cuts(case):
    """Points within 3 cm of every ball's surface and around every box cut, where the rim,
    the waist between two balls and the cut faces pass through refined cells."""
    name, solid, base, refined, cells = case
    after = ReachabilityMap.from_contents(refined, margin_m=0.0)
    rng = np.random.default_rng([22, len(name)])
    n = 100_000
    yaw = float(YAWS[1])
    for c, r in solid.balls:
        direction = rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        p = c + direction * (r + rng.uniform(-0.03, 0.03, n))[:, None]
        d, s, z = p[:, 0], p[:, 1], p[:, 2]
        keep = (d >= D_GRID.node(0)) & (d <= D_GRID.last()) & (z >= Z_GRID.node(0)) & (z <= Z_GRID.last())
        d, s, z = d[keep], s[keep], z[keep]
        wrong = np.flatnonzero(after.reachable(yaw, plane_points(yaw, d, s, z)) & ~solid.contains(d, s, z))
        assert wrong.size == 0, f"{name}: {wrong.size} claims outside a ball, e.g. d {d[wrong[0]]:.4f} s {s[wrong[0]]:.4f} z {z[wrong[0]]:.4f}"
    for (d0, d1), (s0, s1), (z0, z1) in solid.hole_boxes:
        d = rng.uniform(max(d0, D_GRID.node(0)) - 0.06, min(d1, D_GRID.last()) + 0.06, n).clip(D_GRID.node(0), D_GRID.last())
        s = rng.uniform(s0 - 0.06, s1 + 0.06, n)
        z = rng.uniform(max(z0, Z_GRID.node(0)) - 0.06, min(z1, Z_GRID.last()) + 0.06, n).clip(Z_GRID.node(0), Z_GRID.last())
        for y in YAWS:
            wrong = np.flatnonzero(after.reachable(float(y), plane_points(float(y), d, s, z)) & ~solid.contains(d, s, z))
            assert wrong.size == 0, f"{name}: {wrong.size} claims inside a box cut"


def test_cells_are_chosen_where_the_lookup_loses():
    """A rim between two z nodes: the cells it crosses lose their whole corner length and are
    chosen; cells well inside the set lose nothing and are not."""
    solid = Solid(balls=[((0.0, 0.0, 0.34), 0.80)])
    base = solid_map(solid, [0.0], D_GRID, Z_GRID)
    losses = refine.cell_losses(base)
    cells = set(refine.select_cells(losses))
    inner = base.cell_index(0, 17, 16)  # d 0.0 .. 0.05, z 0.30 .. 0.35: 0.35 m inside the ball
    assert losses[inner] < refine.DEFAULT_MIN_LOST_M and inner not in cells
    # The top of the ball (z 1.14) is beyond the grid; the bottom rim z = -0.46 at d = 0 lies in cell k = 0.
    rim = base.cell_index(0, 17, 0)
    assert rim in cells and losses[rim] > 0.1
    few = refine.select_cells(losses, max_cells=3)
    assert len(few) == 3 and all(losses[c] >= np.sort(losses)[-3] for c in few)


def test_refinement_errors_name_the_problem():
    base = solid_map(SOLIDS["two_balls_waist"], [0.0], D_GRID, Z_GRID)
    with pytest.raises(MapFileError) as error:
        base.set_refinement(3, {5: [np.zeros((0, 2))] * 3})
    assert error.value.code == "bad_refinement" and "needs 12" in str(error.value)
    bad = refine.refine_contents(base, [5], 2, lambda i, y, d, z: [np.zeros((0, 2))] * 9)
    bad.refinement.intervals_m = np.array([[0.2, 0.1]])
    bad.refinement.line_begin = np.array([0, 1, 1, 1, 1, 1], dtype=np.uint32)
    with pytest.raises(MapFileError) as error:
        bad.validate()
    assert error.value.code == "inverted_interval" and "refined cell (i, j, k)" in str(error.value)
    with pytest.raises(refine.RefineError, match="not built by hwall_py.mapbuild"):
        refine.settings_from_map(base)
    with pytest.raises(refine.RefineError, match="subdivisions"):
        refine.refine_contents(base, [5], 1, exact_patch_solver(SOLIDS["two_balls_waist"]))


# ---- the builder's stages on a patch ------------------------------------------------------


def test_builder_patch_lines_are_reached_by_ik_at_their_ends():
    """One cell of a small real map (kinematic stages only, as in test_mapbuild.py's small
    grid; the line crosses the shoulder's hole, so every line holds two intervals) refined
    2 x 2 by the builder's stages: the sub-lines have the corners' topology, every interval
    end lies within 2 cm of the hull of the corners' ends, and the checker's independent IK
    (Pinocchio, hwall_py.mapcheck) reaches every sub-line interval 1 mm inside both its ends
    and its middle. The refined lookup claims at least what the base one does there."""
    pytest.importorskip("casadi")
    pytest.importorskip("pinocchio")
    from hwall_py.description import DEFAULT_URDF_PATH
    from hwall_py.mapbuild.builder import BuildSettings, build_map
    from hwall_py.mapcheck.check import node_line_points, oracle_for_map

    settings = BuildSettings(urdf_path=str(DEFAULT_URDF_PATH), yaw_samples_deg=(0.0,), d_grid=Grid1D(0.46, 0.05, 2),
                             z_grid=Grid1D(0.34, 0.05, 2), jobs=1, reproducible=True, collision=None)
    base, _ = build_map(settings)
    assert base.cell_count == 1
    refined = refine.refine_with_builder(base, [0], 2, settings, jobs=1)
    ref = refined.refinement
    assert ref.subdivisions == 2 and len(ref.cells) == 1
    corners = [base.intervals(0, j, k) for j in (0, 1) for k in (0, 1)]
    count = corners[0].shape[0]
    assert count >= 1 and all(c.shape[0] == count for c in corners), corners
    oracle = oracle_for_map(base, collision_check=False).build()
    _, d_nodes, z_nodes = refine.patch_nodes(base, 0, 2)
    for a in range(3):
        for b in range(3):
            slot = sub_line_slot(a, b, 2)
            if slot < 0:
                continue
            line = ref.line_intervals(0, slot)
            assert line.shape[0] == count, (a, b, line)
            for m in range(count):
                lo = min(c[m, 0] for c in corners)
                hi = max(c[m, 1] for c in corners)
                assert lo - 0.02 < line[m, 0] < line[m, 1] < hi + 0.02, (a, b, m, line, lo, hi)
            s = np.concatenate([line[:, 0] + 0.001, line.mean(axis=1), line[:, 1] - 0.001])
            pts = node_line_points(0.0, np.full(s.size, d_nodes[a]), s, np.full(s.size, z_nodes[b]))
            reached, _ = oracle.query(0.0, pts)
            assert reached.all(), (a, b, line, s[~reached])
    before = ReachabilityMap.from_contents(base)
    after = ReachabilityMap.from_contents(refined)
    s = np.linspace(-0.8, 0.8, 801)
    for d in (0.47, 0.485, 0.5):
        for z in (0.35, 0.365, 0.38):
            pts = np.column_stack([np.full_like(s, d), s, np.full_like(s, z)])
            assert np.count_nonzero(after.reachable(0.0, pts)) >= np.count_nonzero(before.reachable(0.0, pts)) - 4


def test_check_reports_the_unrefined_lookup_on_the_same_points():
    """`hwall map check` on a refined map: map_recall_lookup through the refined lookup and
    map_recall_lookup_unrefined through the same map without the section, on the same points
    (here against the solid itself as the oracle): the before and after of a refinement."""
    from hwall_py.mapcheck.check import CheckReport, CheckSettings, check_orientation

    solid = SOLIDS["ball_with_box_cut"]
    base = solid_map(solid, [0.0], D_GRID, Z_GRID)
    refined = refine.refine_contents(base, refine.select_cells(refine.cell_losses(base)), 5, exact_patch_solver(solid))

    class SolidOracle:
        queries, seconds = 0, 0.0

        def reseed(self, seed):
            pass

        def query(self, yaw, pts):
            self.queries += len(pts)
            return solid.contains(pts[:, 0], pts[:, 1], pts[:, 2]), None

    settings = CheckSettings(samples=20000, boundary_lines=0)
    figures = []
    for contents in (base, refined):
        report = CheckReport(map_path=None, oracle="solid", settings=settings,
                             orientations=[check_orientation(contents, 0, SolidOracle(), settings)],
                             seconds=0.0)
        figures.append(report.figures())
    before, after = figures
    assert "map_recall_lookup_unrefined" not in before
    assert after["map_recall_lookup_unrefined"] == before["map_recall_lookup"]
    assert after["map_precision_unrefined"] == before["map_precision"] == 1.0
    assert after["map_precision"] == 1.0 and after["map_recall_lookup"] > before["map_recall_lookup"] + 0.02


def test_builder_refines_each_orientation_in_one_run():
    """All of an orientation's patches are solved by one builder run on the orientation's
    grid cut r ways (only the patches' sub-nodes built): two orientations, two neighbouring
    cells each, kinematic stages only. The sub-nodes are patch_nodes'; the line the two
    neighbouring patches share is stored alike in both; lines outside the patches are not
    built; and two worker processes give the same section as one (seeds from the map's seed
    and the orientation's yaw, not from the order)."""
    pytest.importorskip("casadi")
    from hwall_py.description import DEFAULT_URDF_PATH
    from hwall_py.mapbuild.builder import BuildSettings, _worker_context, build_map
    from hwall_py.mapbuild.orientation import OrientationBuilder

    settings = BuildSettings(urdf_path=str(DEFAULT_URDF_PATH), yaw_samples_deg=(0.0, 15.0), d_grid=Grid1D(0.46, 0.05, 3),
                             z_grid=Grid1D(0.34, 0.05, 2), jobs=1, reproducible=True, collision=None)
    base, _ = build_map(settings)
    assert base.cell_count == 4
    r = 2
    d_fine, z_fine = refine.fine_nodes(base.d_grid, r), refine.fine_nodes(base.z_grid, r)
    assert d_fine.size == 5 and z_fine.size == 3
    for cell in range(4):
        _, d, z = refine.patch_nodes(base, cell, r)
        _, j, k = refine.cell_ijk(base, cell)
        # The same lines (a cell's far edge is the next node itself: at most a last-bit difference).
        assert np.allclose(d, d_fine[j * r : j * r + r + 1], rtol=0, atol=1e-12)
        assert np.allclose(z, z_fine[k * r : k * r + r + 1], rtol=0, atol=1e-12)
    one = refine.refine_with_builder(base, [0, 1, 2, 3], r, settings, jobs=1)
    two = refine.refine_with_builder(base, [0, 1, 2, 3], r, settings, jobs=2)
    assert two.refinement == one.refinement
    ref = one.refinement
    assert list(ref.cells) == [0, 1, 2, 3]
    for i in (0, 1):
        # Cells (i, 0, 0) and (i, 1, 0) share the line d = d_fine[2], z = z_fine[1]: sub-node
        # (r, 1) of the first, (0, 1) of the second.
        left = ref.line_intervals(2 * i, sub_line_slot(r, 1, r))
        right = ref.line_intervals(2 * i + 1, sub_line_slot(0, 1, r))
        assert left.shape[0] >= 1 and np.array_equal(left, right), (i, left, right)
    # Only masked lines are built.
    spec, solver, ring, ball, *_ = _worker_context(settings)
    mask = np.zeros((5, 3), dtype=bool)
    mask[0:3, 0:3] = True
    builder = OrientationBuilder(spec, solver, ring, ball, 0.0, d_fine, z_fine, settings.params,
                                 np.random.default_rng(0), node_mask=mask)
    lines = builder.run()
    assert builder.stats.lines == 9
    assert all(lines[n].shape[0] == 0 for n in range(15) if not mask.ravel()[n])
    assert any(lines[n].shape[0] > 0 for n in range(15) if mask.ravel()[n])
    with pytest.raises(ValueError, match="node_mask has 3 entries for 15 nodes"):
        OrientationBuilder(spec, solver, ring, ball, 0.0, d_fine, z_fine, settings.params, np.random.default_rng(0),
                           node_mask=np.ones(3, dtype=bool))
