"""ReachabilityMap (hwall_py.maps.reachability) on synthetic ball maps with exactly known answers.

Most tests pin the four-corner rule (LookupRule.FOUR_CORNER), whose answers follow from the
nodes alone (oracles.reference_reachable); the interpolated rule, the default, has its own
tests in test_lookup_interpolated.py, and the rule-free behaviour (snap, invalid input,
batches) is the same for both."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hwall_py import _core
from hwall_py.maps import Grid1D, MapContents, MapFileError, sphere_map, write_map
from hwall_py.maps.reachability import LookupRule, LookupStatus, QueryResult, ReachabilityMap
from oracles import reference_reachable  # tests/python/oracles.py (pytest puts tests/python on sys.path)

PAPER_YAWS = np.radians(np.arange(-45.0, 46.0, 15.0))
BALL1 = (np.array([0.45, -0.25, 0.30]), 0.45)
BALL2 = (np.array([0.45, 0.45, 0.30]), 0.35)
MARGIN = 0.01


def two_ball_contents(lookup_margin_m: float = MARGIN) -> MapContents:
    return sphere_map(
        BALL1[0],
        BALL1[1],
        PAPER_YAWS,
        Grid1D(-0.1, 0.05, 23),
        Grid1D(-0.2, 0.05, 21),
        second_center_m=BALL2[0],
        second_radius_m=BALL2[1],
        lookup_margin_m=lookup_margin_m,
    )


@pytest.fixture(scope="module")
def contents() -> MapContents:
    return two_ball_contents()


@pytest.fixture(scope="module")
def rmap(contents) -> ReachabilityMap:
    return ReachabilityMap.from_contents(contents, rule=LookupRule.FOUR_CORNER)


def plane_point(yaw: float, d: float, s: float, z: float) -> np.ndarray:
    return np.array([d * math.cos(yaw) - s * math.sin(yaw), d * math.sin(yaw) + s * math.cos(yaw), z])


def random_queries(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    yaw = rng.uniform(-math.pi, math.pi, n)
    points = np.column_stack([rng.uniform(-0.2, 1.1, n), rng.uniform(-0.8, 0.9, n), rng.uniform(-0.3, 0.9, n)])
    return yaw, points


def pose(yaw: float, p, roll: float = 0.0) -> np.ndarray:
    """Panel pose: z axis = normal (cos yaw, sin yaw, 0), x horizontal, y up, rolled about z."""
    z_axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    y0 = np.array([0.0, 0.0, 1.0])
    x0 = np.cross(y0, z_axis)
    X = np.eye(4)
    X[:3, 0] = math.cos(roll) * x0 + math.sin(roll) * y0
    X[:3, 1] = -math.sin(roll) * x0 + math.cos(roll) * y0
    X[:3, 2] = z_axis
    X[:3, 3] = p
    return X


# ---- construction and properties ---------------------------------------------------------


def test_properties_mirror_the_contents(contents, rmap):
    assert np.array_equal(rmap.yaw_samples_rad, contents.yaw_samples_rad)
    assert rmap.d_grid == contents.d_grid
    assert rmap.z_grid == contents.z_grid
    assert rmap.robot == contents.robot
    assert rmap.roll_free == contents.roll_free
    assert rmap.margin_m == contents.lookup_margin_m == rmap.lookup_margin_m
    assert rmap.build_settings == contents.build_settings
    assert rmap.contents() == contents


def test_load_reads_the_file_and_answers_like_from_contents(tmp_path, contents, rmap):
    path = tmp_path / "two_balls.hwmap"
    write_map(path, contents)
    loaded = ReachabilityMap.load(path, rule="four_corner")
    assert loaded.contents() == contents
    yaw, points = random_queries(np.random.default_rng(1), 5000)
    assert np.array_equal(loaded.reachable(yaw, points), rmap.reachable(yaw, points))
    assert ReachabilityMap.load(str(path), margin_m=0.0).margin_m == 0.0


def test_load_errors_are_map_file_errors_with_the_cpp_message(tmp_path, contents):
    with pytest.raises(MapFileError) as missing:
        ReachabilityMap.load(tmp_path / "nope.hwmap")
    assert missing.value.code == "file_not_found"
    assert "nope.hwmap" in str(missing.value)

    path = tmp_path / "corrupt.hwmap"
    write_map(path, contents)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(MapFileError) as corrupt:
        ReachabilityMap.load(path)
    assert corrupt.value.code == "checksum_mismatch"
    assert corrupt.value.path == str(path)


def test_from_contents_goes_through_the_cpp_validation(contents):
    bad = two_ball_contents()
    bad.yaw_samples_rad = bad.yaw_samples_rad[::-1].copy()  # not increasing
    with pytest.raises(MapFileError) as error:
        ReachabilityMap.from_contents(bad)
    assert error.value.code == "bad_yaw_samples"
    assert "fix" in str(error.value)

    inverted = two_ball_contents()
    inverted.intervals_m = inverted.intervals_m[:, ::-1].copy()
    with pytest.raises(MapFileError) as error:
        ReachabilityMap.from_contents(inverted)
    assert error.value.code == "inverted_interval"


def test_margin_must_be_finite_and_not_negative(contents):
    for margin in (-0.01, math.nan, math.inf):
        with pytest.raises(ValueError, match="margin_m"):
            ReachabilityMap.from_contents(contents, margin_m=margin)


# ---- answers -------------------------------------------------------------------------------


def test_well_inside_and_well_outside(rmap):
    inside = np.array([BALL1[0], BALL2[0], BALL1[0] + [0.1, -0.1, 0.05]])
    assert rmap.reachable(0.0, inside).all()
    assert rmap.reachable(np.radians(30.0), inside).all()
    between_and_far = np.array([[0.45, 0.2, 0.75], [0.45, -0.25, -0.15], [0.0, 0.0, 0.3]])
    result = rmap.query(0.0, between_and_far)
    assert not result.reachable.any()
    outside = rmap.query(0.0, np.array([[2.0, 0.0, 0.3], [0.45, 0.0, 5.0], [-0.2, 0.0, 0.3]]))
    assert (outside.status == LookupStatus.OUTSIDE_GRID).all()
    assert np.all(outside.boundary_distance_m == -np.inf)


def test_just_inside_and_just_outside_a_cell_boundary(contents, rmap):
    # A query mid-cell on sample 3 (yaw 0): the answer's low end is the largest corner lo plus
    # the margin, its high end the smallest corner hi minus the margin.
    i, j, k = 3, 12, 10
    yaw = float(contents.yaw_samples_rad[i])
    d = contents.d_grid.node(j) + 0.021
    z = contents.z_grid.node(k) + 0.033
    corners = [contents.intervals(i, jj, kk) for jj in (j, j + 1) for kk in (k, k + 1)]
    assert all(len(c) == 1 for c in corners)
    lo = max(c[0, 0] for c in corners) + MARGIN
    hi = min(c[0, 1] for c in corners) - MARGIN
    eps = 1e-9
    s_values = [lo + eps, hi - eps, lo - eps, hi + eps, lo - 2 * MARGIN]
    points = np.array([plane_point(yaw, d, s, z) for s in s_values])
    result = rmap.query(yaw, points)
    assert result.reachable.tolist() == [True, True, False, False, False]
    np.testing.assert_allclose(result.boundary_distance_m[:4], [eps, eps, -eps, -eps], atol=1e-12)
    # Without the margin the last one (2 margins below lo) is still outside, by one margin.
    no_margin = ReachabilityMap.from_contents(contents, margin_m=0.0, rule=LookupRule.FOUR_CORNER).query(yaw, points)
    assert no_margin.reachable.tolist() == [True, True, True, True, False]
    np.testing.assert_allclose(no_margin.boundary_distance_m[4], -MARGIN, atol=1e-12)


def test_between_nodes_is_never_reachable_where_a_corner_is_not(contents, rmap):
    rng = np.random.default_rng(2)
    yaw, points = random_queries(rng, 50000)
    result = rmap.query(yaw, points)
    nb = contents.node_begin
    iv = contents.intervals_m
    dg, zg = contents.d_grid, contents.z_grid
    checked = 0
    for q in np.flatnonzero(result.reachable):
        i = result.sample_index[q]
        j = min(int((result.d_m[q] - dg.origin_m) // dg.spacing_m), dg.count - 2)
        k = min(int((result.z_m[q] - zg.origin_m) // zg.spacing_m), zg.count - 2)
        s = result.s_m[q]
        for jj in (j, j + 1):
            for kk in (k, k + 1):
                n = contents.node_index(i, jj, kk)
                rows = iv[nb[n] : nb[n + 1]]
                assert np.any((rows[:, 0] + MARGIN <= s) & (s <= rows[:, 1] - MARGIN)), (q, jj, kk)
        checked += 1
    assert checked > 2000


def test_a_line_with_two_intervals(contents, rmap):
    counts = np.diff(contents.node_begin.astype(np.int64)).reshape(len(PAPER_YAWS), 23, 21)
    # A cell whose four corners all hold two intervals, on sample 3 (yaw 0).
    i = 3
    both = (counts[i, :-1, :-1] == 2) & (counts[i, 1:, :-1] == 2) & (counts[i, :-1, 1:] == 2) & (counts[i, 1:, 1:] == 2)
    assert both.any(), "the two-ball map must have lines with two intervals"
    j, k = (int(v) for v in np.argwhere(both)[0])
    corners = [contents.intervals(i, jj, kk) for jj in (j, j + 1) for kk in (k, k + 1)]
    first_hi = min(c[0, 1] for c in corners) - MARGIN
    second_lo = max(c[1, 0] for c in corners) + MARGIN
    assert first_hi < second_lo
    d = contents.d_grid.node(j) + 0.5 * contents.d_grid.spacing_m
    z = contents.z_grid.node(k) + 0.5 * contents.z_grid.spacing_m
    gap_mid = 0.5 * (first_hi + second_lo)
    s_values = [first_hi - 1e-6, gap_mid, second_lo + 1e-6]
    result = rmap.query(0.0, np.array([plane_point(0.0, d, s, z) for s in s_values]))
    assert result.reachable.tolist() == [True, False, True]
    np.testing.assert_allclose(result.boundary_distance_m[1], -(0.5 * (second_lo - first_hi)), atol=1e-12)


@pytest.mark.parametrize("rule", list(LookupRule))
def test_reachable_implies_inside_the_exact_ball_for_every_orientation(rule):
    # One ball: its slices' half-width is concave in (d, z), so the four-corner rule is
    # conservative against the exact geometry too, not only against the nodes, and so is the
    # interpolated rule (concave ends: the interpolation lies inside). (A union of
    # two balls is not: between nodes the neck between them can be narrower than at every
    # corner, which is why the rule is stated on the nodes.)
    center, radius = BALL1
    spacing = 0.05
    one_ball = sphere_map(center, radius, PAPER_YAWS, Grid1D(-0.1, spacing, 23), Grid1D(-0.2, spacing, 21))
    rng = np.random.default_rng(3)
    yaw = rng.uniform(-math.pi, math.pi, 200000)
    points = center + radius * rng.uniform(-1.0, 1.0, (200000, 3))
    for margin in (0.0, MARGIN):
        m = ReachabilityMap.from_contents(one_ball, margin_m=margin, rule=rule)
        result = m.query(yaw, points)
        reachable = result.reachable
        assert reachable.sum() > 20000
        distance = np.linalg.norm(points - center, axis=1)
        assert np.all(distance[reachable] <= radius + 1e-12)
        # the margin is kept along the plane's horizontal on both sides
        g = result.sample_yaw_rad[reachable]
        t = np.column_stack([-np.sin(g), np.cos(g), np.zeros_like(g)])
        for sign in (1.0, -1.0):
            moved = points[reachable] + sign * margin * t
            assert np.all(np.linalg.norm(moved - center, axis=1) <= radius + 1e-12)
        # and not needlessly conservative: deeper than a cell diagonal plus the margin, in the
        # grid, is reachable
        deep = (distance <= radius - math.sqrt(2.0) * spacing - margin - 1e-9) & (
            result.status != LookupStatus.OUTSIDE_GRID
        )
        assert deep.sum() > 10000
        assert reachable[deep].all()


def test_matches_the_numpy_reference_rule(contents, rmap):
    rng = np.random.default_rng(4)
    yaw, points = random_queries(rng, 100000)
    for margin in (0.0, MARGIN, 0.04):
        m = ReachabilityMap.from_contents(contents, margin_m=margin, rule=LookupRule.FOUR_CORNER)
        result = m.query(yaw, points)
        reference, sample = reference_reachable(contents, yaw, points, margin)
        assert np.array_equal(result.reachable, reference)
        assert np.array_equal(result.sample_index, sample)
        assert reference.sum() > 5000


def test_reachable_iff_boundary_distance_not_negative(rmap):
    rng = np.random.default_rng(5)
    yaw, points = random_queries(rng, 200000)
    points[::97] = np.nan
    result = rmap.query(yaw, points)
    assert np.array_equal(result.reachable, result.boundary_distance_m >= 0.0)
    assert np.array_equal(result.reachable, result.status == LookupStatus.REACHABLE)
    statuses = set(np.unique(result.status).tolist())
    assert {LookupStatus.REACHABLE, LookupStatus.UNREACHABLE, LookupStatus.OUTSIDE_GRID, LookupStatus.INVALID_INPUT} <= statuses


def test_batch_equals_single_queries(rmap, contents):
    lookup = _core.ReachabilityLookup(rmap._lookup.map, _core.LookupRule.FOUR_CORNER)  # a second, independent one
    rng = np.random.default_rng(6)
    yaw, points = random_queries(rng, 3000)
    yaw[5] = np.nan
    batch = rmap.query(yaw, points)
    for q in range(len(yaw)):
        single = lookup.lookup(float(yaw[q]), points[q].tolist(), MARGIN)
        assert int(single.status) == batch.status[q]
        assert single.reachable == batch.reachable[q]
        assert single.sample_index == batch.sample_index[q]
        for field in ("sample_yaw_rad", "redirection_rad", "d_m", "s_m", "z_m", "boundary_distance_m"):
            a, b = getattr(single, field), getattr(batch, field)[q]
            assert (math.isnan(a) and math.isnan(b)) or a == b, (q, field)
    scalar = rmap.query(0.3, points)
    assert np.array_equal(scalar.reachable, rmap.query(np.full(len(points), 0.3), points).reachable)


def test_invalid_inputs_are_unreachable(rmap):
    points = np.array([BALL1[0]] * 4)
    points[1, 0] = np.nan
    points[2, 2] = np.inf
    yaw = np.array([0.0, 0.0, 0.0, np.nan])
    result = rmap.query(yaw, points)
    assert result.status.tolist() == [LookupStatus.REACHABLE] + [LookupStatus.INVALID_INPUT] * 3
    assert result.reachable.tolist() == [True, False, False, False]
    assert result.sample_index[1:].tolist() == [-1, -1, -1]
    assert np.all(result.boundary_distance_m[1:] == -np.inf)


# ---- snapping and redirection --------------------------------------------------------------


def wrap_contents(yaws_rad) -> MapContents:
    return sphere_map((0.0, 0.0, 0.0), 1.0, yaws_rad, Grid1D(-0.5, 0.1, 11), Grid1D(-0.5, 0.1, 11))


def test_snap_across_the_wrap():
    m = ReachabilityMap.from_contents(wrap_contents(np.radians([-170.0, 175.0])))
    snap = m.snap(np.radians(-179.0))
    assert snap.sample_index == 1
    assert snap.sample_yaw_rad == pytest.approx(np.radians(175.0))
    assert snap.redirection_rad == pytest.approx(np.radians(-6.0))
    many = m.snap(np.radians([-179.0, 181.0, 180.0, -176.0, 0.0, 3.0, 175.0 + 720.0]))
    assert many.sample_index.tolist() == [1, 1, 1, 0, 0, 1, 1]
    np.testing.assert_allclose(np.degrees(many.redirection_rad), [-6.0, -6.0, -5.0, 6.0, -170.0, 172.0, 0.0], atol=1e-9)
    assert m.snap(math.nan).sample_index == -1


def test_snap_ties_go_to_the_lower_index():
    m = ReachabilityMap.from_contents(wrap_contents([-1.0, 0.0, 1.0]))
    snap = m.snap([0.5, -0.5, np.nextafter(0.5, 1.0)])
    assert snap.sample_index.tolist() == [1, 0, 2]


def test_redirection_turns_the_wall_onto_the_sample(rmap):
    yaw = np.random.default_rng(7).uniform(-20.0, 20.0, 10000)
    snap = rmap.snap(yaw)
    residual = np.angle(np.exp(1j * (yaw + snap.redirection_rad - snap.sample_yaw_rad)))
    np.testing.assert_allclose(residual, 0.0, atol=1e-9)
    assert np.all(snap.redirection_rad > -math.pi) and np.all(snap.redirection_rad <= math.pi)
    # no sample is nearer than the chosen one
    others = np.abs(np.angle(np.exp(1j * (rmap.yaw_samples_rad[None, :] - yaw[:, None]))))
    assert np.all(np.abs(snap.redirection_rad) <= others.min(axis=1) + 1e-12)


def test_query_reports_the_snap(rmap):
    points = np.array([BALL1[0]] * 3)
    result = rmap.query([np.radians(-50.0), np.radians(8.0), np.radians(170.0)], points)
    assert result.sample_index.tolist() == [0, 4, 6]
    np.testing.assert_allclose(np.degrees(result.redirection_rad), [5.0, 7.0, -125.0], atol=1e-9)


# ---- poses ---------------------------------------------------------------------------------


def test_query_pose_matches_query_and_ignores_roll(rmap):
    rng = np.random.default_rng(8)
    yaw, points = random_queries(rng, 2000)
    roll = rng.uniform(-math.pi, math.pi, len(yaw))
    X = np.stack([pose(a, p, r) for a, p, r in zip(yaw, points, roll)])
    by_pose = rmap.query_pose(X)
    by_yaw = rmap.query(yaw, points)
    assert isinstance(by_pose, QueryResult) and len(by_pose) == len(yaw)
    assert np.array_equal(by_pose.status, by_yaw.status)
    assert np.array_equal(by_pose.sample_index, by_yaw.sample_index)
    np.testing.assert_allclose(by_pose.s_m, by_yaw.s_m, atol=1e-12)
    assert by_pose.reachable.sum() > 100
    one = rmap.query_pose(pose(0.0, BALL1[0]))
    assert one.reachable.shape == (1,) and bool(one.reachable[0])


def test_query_pose_refuses_tilted_or_broken_poses(rmap):
    good = pose(0.0, BALL1[0])
    tilted = good.copy()
    c, s = math.cos(1e-3), math.sin(1e-3)
    tilted[:3, :3] = tilted[:3, :3] @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    scaled = good.copy()
    scaled[:3, :3] *= 2.0
    projective = good.copy()
    projective[3, 0] = 0.5
    with_nan = good.copy()
    with_nan[0, 0] = np.nan
    result = rmap.query_pose(np.stack([good, tilted, scaled, projective, with_nan]))
    assert result.status.tolist() == [LookupStatus.REACHABLE] + [LookupStatus.INVALID_INPUT] * 4


# ---- inputs ----------------------------------------------------------------------------------


def test_wrong_shapes_are_clear_value_errors(rmap):
    points = np.zeros((4, 3))
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\).*got shape \(3,\)"):
        rmap.reachable(0.0, np.zeros(3))
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\).*\(4, 2\)"):
        rmap.reachable(0.0, np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"yaw_rad must be a scalar or have shape \(N,\) = \(4,\).*got shape \(3,\)"):
        rmap.reachable(np.zeros(3), points)
    with pytest.raises(ValueError, match=r"yaw_rad.*\(4, 1\)"):
        rmap.query(np.zeros((4, 1)), points)
    with pytest.raises(ValueError, match=r"X_BasePanel must have shape \(N, 4, 4\) or \(4, 4\)"):
        rmap.query_pose(np.eye(3))
    with pytest.raises(ValueError, match="points must be a float array-like"):
        rmap.reachable(0.0, [["a", "b", "c"]])


def test_any_float_array_like_is_accepted(rmap):
    rng = np.random.default_rng(9)
    yaw, points = random_queries(rng, 1000)
    expected = rmap.reachable(yaw, points)
    assert expected.dtype == np.bool_ and expected.shape == (1000,)
    assert np.array_equal(rmap.reachable(yaw.tolist(), points.tolist()), expected)
    assert np.array_equal(rmap.reachable(yaw.astype(np.float32).astype(np.float64), points), expected)
    fortran = np.asfortranarray(points)
    assert np.array_equal(rmap.reachable(yaw, fortran), expected)
    strided = np.zeros((1000, 6))
    strided[:, ::2] = points
    assert np.array_equal(rmap.reachable(yaw, strided[:, ::2]), expected)
    assert np.array_equal(rmap.reachable(yaw[::-1].copy()[::-1], points), expected)
    as_int = rmap.reachable(0, np.round(points * 10).astype(np.int64) / 10)
    assert as_int.shape == (1000,)
    assert rmap.reachable(0.0, np.zeros((0, 3))).shape == (0,)
