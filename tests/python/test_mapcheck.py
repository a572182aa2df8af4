"""hwall_py.mapcheck: the independent IK, `check`'s statistics and `compare`'s reading of the
authors' maps (docs/map_check.md)."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from hwall_py.maps import Grid1D, MapContents, merge_intervals, sphere_map, write_map
from hwall_py.mapcheck import compare as cmp
from hwall_py.mapcheck.check import (CheckSettings, behind_wall_margin_from_build, find_boundaries,
                                     oracle_for_map, run_check, urdf_sha256)
from hwall_py.mapcheck.ik import ArmKinematics, IkOptions, PanelIk, default_urdf_path, panel_rotation
from hwall_py.mapcheck.oracle import BallOracle, IkOracle

URDF = default_urdf_path()
# Description A: shoulder 0.3405 m, links 0.3995 m, wrist to panel 0.1265 + 0.1325 m.
SHOULDER_Z, REACH, WRIST_TO_PANEL = 0.3405, 0.799, 0.259


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics.from_urdf(URDF)


def _ball_chord(h: float, dz: float) -> float:
    return math.sqrt(REACH**2 - h**2 - dz**2)


# ---- kinematics and IK ---------------------------------------------------------------------


def test_batched_kinematics_match_pinocchio(kin):
    import pinocchio as pin

    model = pin.buildModelFromUrdf(URDF)
    data = model.createData()
    base, panel = model.getFrameId("iiwa_link_0"), model.getFrameId("panel")
    Q = kin.random_configurations(np.random.default_rng(1), 30)
    R, p, J, _ = kin.fk_jacobian(Q)
    for n, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        X = data.oMf[base].inverse() * data.oMf[panel]
        np.testing.assert_allclose(p[n], X.translation, atol=1e-12)
        np.testing.assert_allclose(R[n], X.rotation, atol=1e-12)
        # the base frame is only translated from the world, so world-aligned = base-aligned
        np.testing.assert_allclose(J[n], pin.computeFrameJacobian(model, data, q, panel, pin.LOCAL_WORLD_ALIGNED),
                                   atol=1e-12)


def test_reach_bound_matches_the_arm(kin):
    bound = kin.reach_bound
    assert bound is not None
    np.testing.assert_allclose(bound.shoulder_m, [0.0, 0.0, SHOULDER_Z], atol=1e-12)
    assert bound.reach_m == pytest.approx(REACH, abs=1e-12)
    assert bound.wrist_to_tip_m == pytest.approx(WRIST_TO_PANEL, abs=1e-12)
    # elbow at +-120 deg: the wrist comes no closer than one link length
    lo, hi = bound.distance_range(kin.lower, kin.upper)
    assert lo == pytest.approx(0.3995, abs=1e-9) and hi == pytest.approx(REACH, abs=1e-9)


@pytest.mark.parametrize("roll_free", [False, True])
def test_ik_reaches_poses_of_random_configurations(kin, roll_free):
    ik = PanelIk(kin, IkOptions(roll_free=roll_free), seed=3)
    Q = kin.random_configurations(np.random.default_rng(7), 100)
    X = kin.fk(Q)
    result = ik.solve_pose(X[:, :3, :3], X[:, :3, 3])
    assert result.reached.all()
    X_found = kin.fk(result.q)
    np.testing.assert_allclose(X_found[:, :3, 3], X[:, :3, 3], atol=2e-5)
    np.testing.assert_allclose(X_found[:, :3, 2], X[:, :3, 2], atol=2e-5)
    if not roll_free:
        np.testing.assert_allclose(X_found[:, :3, :3], X[:, :3, :3], atol=2e-5)
    assert np.all((result.q >= kin.lower) & (result.q <= kin.upper))


def test_ik_wall_poses_and_joint_margin(kin):
    margin = math.radians(5.0)
    ik = PanelIk(kin, IkOptions(joint_limit_margin_rad=margin), seed=0)
    yaw = np.radians([-45.0, 0.0, 30.0])
    pts = np.array([[0.55, -0.35, 0.5], [0.7, 0.0, 0.3], [0.45, 0.4, 0.6]])
    result = ik.solve(yaw, pts)
    assert result.reached.all()
    X = kin.fk(result.q)
    np.testing.assert_allclose(X[:, :3, :3], panel_rotation(yaw), atol=2e-5)
    np.testing.assert_allclose(X[:, :3, 3], pts, atol=2e-5)
    assert np.all(result.q >= kin.lower + margin - 1e-12) and np.all(result.q <= kin.upper - margin + 1e-12)
    assert ik.check_configuration(result.q, yaw, pts).all()


def test_ik_reports_failure_on_far_points(kin):
    # without the reach bound the solver itself must give up on every start
    ik = PanelIk(kin, IkOptions(use_reach_bound=False, restarts=16), seed=0)
    far = np.array([[2.0, 0.0, 0.3], [0.0, -1.8, 0.5], [0.3, 0.3, 2.5]])
    result = ik.solve(0.0, far)
    assert not result.reached.any() and not result.skipped.any()
    assert np.all(result.starts == 16)
    assert np.all(result.position_error_m > 0.5)
    # with it, the same points are refused without a single iteration
    ik2 = PanelIk(kin, IkOptions(), seed=0)
    r2 = ik2.solve(0.0, far)
    assert r2.skipped.all() and not r2.reached.any() and ik2.iterations == 0


def test_ik_finds_the_reach_ball_boundary(kin):
    """Beyond the inner limits the wall chord is the wrist ball's: |s| = sqrt(R^2 - h^2 - dz^2);
    the stretched arm is a singular configuration, the hardest kind of boundary for IK."""
    oracle = IkOracle(PanelIk(kin, IkOptions(), seed=1))
    h = np.array([0.3, 0.0, 0.45, 0.2])
    dz = np.array([0.1, 0.0, -0.15, 0.35])
    d = WRIST_TO_PANEL + h
    z = SHOULDER_Z + dz
    chord = np.sqrt(REACH**2 - h**2 - dz**2)
    for sign in (1.0, -1.0):
        # start 3 cm inside and 3 cm outside of the truth: the search must bracket either way
        for start in (chord - 0.03, chord + 0.03):
            result = find_boundaries(oracle, 0.0, d, z, sign * start, np.full(4, sign), np.zeros(4), tolerance_m=2e-4)
            assert list(result.status) == ["ok"] * 4
            np.testing.assert_allclose(result.boundary_s_m, sign * chord, atol=2e-4)


def test_ik_keeps_the_arm_behind_the_wall(kin):
    margin = 0.05
    ik = PanelIk(kin, IkOptions(behind_wall_margin_m=margin), seed=2)
    free = PanelIk(kin, IkOptions(), seed=2)
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(0.13, 0.45, 400), rng.uniform(-0.8, 0.8, 400), rng.uniform(-0.3, 1.0, 400)])
    # low and close to the base the elbow cannot stay behind a wall 5 cm in front of it
    low = np.array([[0.3888, 0.0286, -0.1901], [0.3815, -0.0297, -0.1851]])
    pts = np.vstack([pts, low])
    with_margin = ik.solve(0.0, pts)
    without = free.solve(0.0, pts)
    assert with_margin.reached.sum() > 200
    assert not np.any(with_margin.reached & ~without.reached)  # the constraint only removes poses
    assert without.reached[-2:].all() and not with_margin.reached[-2:].any()
    assert with_margin.skipped[pts[:, 0] < 0.08 + margin].all()  # the base's sphere is in front
    q = with_margin.q[with_margin.reached]
    centers = kin.sphere_centers(kin.joint_frames(q))
    d = pts[with_margin.reached, 0]  # yaw 0: n = x
    assert np.all(centers[:, :, 0] + kin.sphere_radii[None] <= d[:, None] - margin + 1e-9)
    assert ik.check_configuration(q, 0.0, pts[with_margin.reached]).all()


# ---- check's statistics on maps with known answers --------------------------------------------

CENTER = (0.5, 0.0, 0.4)
YAWS = np.radians([-30.0, 0.0, 30.0])
D_GRID, Z_GRID = Grid1D(0.15, 0.05, 15), Grid1D(0.05, 0.05, 15)


def _ball_map(radius):
    return sphere_map(CENTER, radius, YAWS, D_GRID, Z_GRID)


def _expected_node_ratio(r_num, r_den):
    """sum of chords of ball r_num / sum of chords of ball r_den over every node line."""
    total = []
    for r in (r_num, r_den):
        acc = 0.0
        for g in YAWS:
            n = np.array([math.cos(g), math.sin(g), 0.0])
            for d in D_GRID.nodes():
                for z in Z_GRID.nodes():
                    rad = r**2 - (d - n @ CENTER) ** 2 - (z - CENTER[2]) ** 2
                    acc += 2.0 * math.sqrt(rad) if rad > 0 else 0.0
        total.append(acc)
    return total[0] / total[1]


def test_check_of_an_exact_map_passes():
    report = run_check(_ball_map(0.3), BallOracle.of([(CENTER, 0.3)]), CheckSettings(samples=3000, boundary_lines=20))
    f = report.figures()
    assert f["map_precision"] == 1.0 and f["map_recall"] == 1.0
    assert f["map_boundary_p99_mm"] <= 0.5 * 0.1 + 1e-9  # half the bisection bracket
    assert f["spikes"] == 0 and report.passed


def test_check_of_a_too_small_ball_shows_the_recall_loss():
    report = run_check(_ball_map(0.30), BallOracle.of([(CENTER, 0.32)]), CheckSettings(samples=4000, boundary_lines=20))
    f = report.figures()
    expected = _expected_node_ratio(0.30, 0.32)  # of the true chords, the share the map holds
    assert f["map_precision"] == 1.0
    assert f["map_recall"] == pytest.approx(expected, abs=0.02)
    assert f["map_boundary_p50_mm"] > 15.0 and not report.passed


def test_check_of_a_too_large_ball_shows_the_precision_loss():
    report = run_check(_ball_map(0.32), BallOracle.of([(CENTER, 0.30)]), CheckSettings(samples=4000, boundary_lines=20))
    f = report.figures()
    o = report.orientations
    node_precision = sum(r.node_reached_claimed for r in o) / sum(r.node_claimed for r in o)
    assert node_precision == pytest.approx(_expected_node_ratio(0.30, 0.32), abs=0.02)
    assert f["map_precision"] < 0.99 and f["map_recall"] == 1.0 and not report.passed


def test_boundary_bisection_on_a_known_line():
    oracle = BallOracle.of([(CENTER, 0.3)]).build()
    yaw = 0.2
    n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    t = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    d = np.array([n @ CENTER, n @ CENTER + 0.1, n @ CENTER - 0.2])
    z = np.array([0.4, 0.5, 0.35])
    chord = np.sqrt(0.09 - (d - n @ CENTER) ** 2 - (z - 0.4) ** 2)
    mid = np.full(3, t @ CENTER)
    for offset in (-0.08, -0.001, 0.0005, 0.05):  # stored ends too narrow ... too wide
        upper = find_boundaries(oracle, yaw, d, z, mid + chord + offset, np.ones(3), mid, tolerance_m=1e-4)
        lower = find_boundaries(oracle, yaw, d, z, mid - chord - offset, -np.ones(3), mid, tolerance_m=1e-4)
        np.testing.assert_allclose(upper.boundary_s_m, mid + chord, atol=5e-5)
        np.testing.assert_allclose(lower.boundary_s_m, mid - chord, atol=5e-5)
        np.testing.assert_allclose(upper.error_m, abs(offset), atol=5e-5)
    # a stored interval with nothing reachable inside it, and one that reaches beyond the search
    far = find_boundaries(oracle, yaw, np.array([1.5]), np.array([0.4]), np.array([0.1]), np.ones(1), np.array([0.0]))
    assert far.status[0] == "nothing_inside"
    big = BallOracle.of([(CENTER, 2.0)]).build()
    wide = find_boundaries(big, yaw, d[:1], z[:1], mid[:1] + 0.1, np.ones(1), mid[:1], max_search_m=0.3)
    assert wide.status[0] == "beyond" and wide.error_m[0] == pytest.approx(0.3)


def _with_node(contents: MapContents, i, j, k, intervals) -> MapContents:
    per = []
    for n in range(contents.node_count):
        per.append(contents.intervals_m[contents.node_begin[n]:contents.node_begin[n + 1]])
    per[contents.node_index(i, j, k)] = np.asarray(intervals, dtype=float).reshape(-1, 2)
    out = MapContents(contents.robot, contents.yaw_samples_rad, contents.d_grid, contents.z_grid,
                      contents.roll_free, build_settings_json=contents.build_settings_json)
    out.set_all_intervals(per)
    return out


def test_spikes_and_holes_are_found_and_listed():
    exact = _ball_map(0.3)
    i, j, k = 1, 7, 7  # a node in the middle of the ball
    lo, hi = exact.intervals(i, j, k)[0]
    spiked = _with_node(exact, i, j, k, [[lo + 0.06, hi]])
    holed = _with_node(exact, 1, 7, 9, [])
    oracle = BallOracle.of([(CENTER, 0.3)])
    settings = CheckSettings(samples=500, boundary_lines=5)
    assert run_check(exact, oracle, settings).figures()["spikes"] == 0
    report = run_check(spiked, oracle, settings)
    spikes = report.to_json()["spikes"]
    assert len(spikes) == 1
    s = spikes[0]
    assert (s["j"], s["k"], s["kind"], s["end"]) == (j, k, "end", "lo")
    assert s["error_mm"] == pytest.approx(60.0, abs=0.2)
    holes = run_check(holed, oracle, settings).to_json()["spikes"]
    assert [(h["kind"], h["j"], h["k"]) for h in holes] == [("hole", 7, 9)]


def test_check_is_deterministic_and_parallel_safe():
    oracle = BallOracle.of([(CENTER, 0.31)])
    one = run_check(_ball_map(0.3), oracle, CheckSettings(samples=800, boundary_lines=6, seed=5, jobs=1))
    two = run_check(_ball_map(0.3), oracle, CheckSettings(samples=800, boundary_lines=6, seed=5, jobs=2))
    a, b = one.figures(), two.figures()
    for key in ("map_precision", "map_recall", "map_recall_lookup", "map_boundary_p50_mm", "map_boundary_p99_mm",
                "spikes"):
        assert a[key] == b[key]
    other = run_check(_ball_map(0.3), oracle, CheckSettings(samples=800, boundary_lines=6, seed=6, jobs=1)).figures()
    assert other["map_recall"] != a["map_recall"]


def test_check_of_some_orientations_draws_their_points_as_a_full_check_does():
    """--orientations: the chosen orientations' reports are those of a check of all (each
    orientation draws its points from the seed and its index), and a bad index is refused."""
    oracle = BallOracle.of([(CENTER, 0.31)])
    full = run_check(_ball_map(0.3), oracle, CheckSettings(samples=600, boundary_lines=4, seed=3))
    some = run_check(_ball_map(0.3), oracle, CheckSettings(samples=600, boundary_lines=4, seed=3, orientations=(2, 0)))
    assert [round(r.yaw_rad, 12) for r in some.orientations] == [round(float(YAWS[i]), 12) for i in (0, 2)]
    for mine, theirs in zip(some.orientations, [full.orientations[0], full.orientations[2]]):
        assert (mine.claimed, mine.claimed_reached, mine.reached, mine.node_reached) == \
            (theirs.claimed, theirs.claimed_reached, theirs.reached, theirs.node_reached)
    with pytest.raises(ValueError, match="yaw sample index 0 .. 2"):
        run_check(_ball_map(0.3), oracle, CheckSettings(samples=10, boundary_lines=0, orientations=(3,)))


# ---- check with IK on a small brute-force map ---------------------------------------------------


@pytest.fixture(scope="module")
def brute_map(kin):
    from hwall_py.mapcheck.bruteforce import brute_force_map

    oracle = IkOracle(PanelIk(kin, IkOptions(), seed=11))
    return brute_force_map(oracle, [0.0], Grid1D(0.4, 0.1, 3), Grid1D(0.2, 0.15, 3), roll_free=False,
                           urdf_sha256=urdf_sha256(URDF), step_m=0.02)


def _shifted(contents: MapContents, delta_m: float) -> MapContents:
    per = []
    for n in range(contents.node_count):
        iv = contents.intervals_m[contents.node_begin[n]:contents.node_begin[n + 1]].copy()
        iv[:, 0] -= delta_m
        iv[:, 1] += delta_m
        iv = iv[iv[:, 1] > iv[:, 0]]
        per.append(merge_intervals(iv) if len(iv) else np.zeros((0, 2)))
    out = MapContents(contents.robot, contents.yaw_samples_rad, contents.d_grid, contents.z_grid,
                      contents.roll_free, build_settings_json=contents.build_settings_json)
    out.set_all_intervals(per)
    return out


def test_check_with_ik_on_right_widened_and_narrowed_maps(brute_map):
    spec = oracle_for_map(brute_map, URDF)
    settings = CheckSettings(samples=400, boundary_lines=4, seed=1)
    right = run_check(brute_map, spec, settings).figures()
    assert right["map_precision"] == 1.0 and right["map_recall"] >= 0.99
    assert right["map_boundary_p99_mm"] < 1.0
    wide = run_check(_shifted(brute_map, 0.05), spec, settings).figures()
    assert wide["map_precision"] < 0.97 and wide["map_recall"] == 1.0
    assert wide["map_boundary_p50_mm"] == pytest.approx(50.0, abs=1.0)
    narrow = run_check(_shifted(brute_map, -0.05), spec, settings).figures()
    assert narrow["map_recall"] < 0.95 and narrow["map_precision"] == 1.0


def test_oracle_follows_the_map_header(brute_map, tmp_path):
    spec = oracle_for_map(brute_map, URDF)
    assert spec.options.roll_free is False and spec.options.behind_wall_margin_m is None
    other = tmp_path / "other.urdf"
    other.write_text(open(URDF).read() + "\n<!-- changed -->\n")
    with pytest.raises(ValueError, match="SHA-256"):
        oracle_for_map(brute_map, str(other))
    assert behind_wall_margin_from_build({"behind_wall_margin_m": 0.03}) == 0.03
    assert behind_wall_margin_from_build({"behind_wall_margin_m": None, "seed": 1}) is None
    with pytest.raises(ValueError):
        behind_wall_margin_from_build({"behind_wall_margin_m": "far"})


def test_cli_check_json_and_exit_status(tmp_path, capsys):
    import argparse

    from hwall_py.mapcheck.cli import add_check_arguments, run_check as cli_run

    parser = argparse.ArgumentParser()
    add_check_arguments(parser)
    good, bad = tmp_path / "good.hwmap", tmp_path / "bad.hwmap"
    write_map(good, _ball_map(0.3))
    wrong = _ball_map(0.3)
    wrong.build_settings_json = wrong.build_settings_json.replace('"radius_m":0.3', '"radius_m":0.31')
    write_map(bad, wrong)
    assert cli_run(parser.parse_args([str(good), "--samples", "300", "--json", "--jobs", "1"])) == 0
    out = json.loads(capsys.readouterr().out)
    for name in ("map_precision", "map_recall", "map_recall_lookup", "map_boundary_p50_mm", "map_boundary_p99_mm",
                 "spikes"):
        assert name in out["figures"]
    assert out["passed"] is True
    assert cli_run(parser.parse_args([str(bad), "--samples", "300", "--jobs", "1"])) == 1
    assert "MISSED" in capsys.readouterr().out


# ---- compare: the authors' files -----------------------------------------------------------------

AUTHORS = cmp.default_authors_dir()
needs_authors = pytest.mark.skipif(not os.path.isdir(AUTHORS), reason=f"authors' maps not found in {AUTHORS}")


@needs_authors
def test_authors_files_parse_with_their_known_defects():
    maps = {m.name: m for m in cmp.read_authors_maps(AUTHORS)}
    assert sorted(maps) == ["ori_1.txt", "ori_2_f.txt", "ori_3.txt", "ori_4.txt", "ori_5.txt", "ori_6.txt", "ori_7.txt"]
    for m in maps.values():
        assert m.lo_mm.shape == (38, 31) and m.hi_mm.shape == (38, 31)
    ori4 = maps["ori_4.txt"]
    # the README: widest interval [-800, 800] at plane 16, slice 12; planes 29..37 empty
    assert ori4.lo_mm[16, 12] == pytest.approx(-800, abs=1) and ori4.hi_mm[16, 12] == pytest.approx(800, abs=1)
    assert not ori4.has_lo[29:].any() and not ori4.has_hi[29:].any()
    assert cmp.duplicate_files(list(maps.values())) == [("ori_2_f.txt", "ori_3.txt")]
    spikes = {name: len(cmp.readme_spikes(m)) for name, m in maps.items()}
    assert min(spikes.values()) == 6 and max(spikes.values()) == 30 and spikes["ori_4.txt"] == 30
    assert len(cmp.wrong_signs(ori4, cmp.ALIGNMENTS["ori_4.txt"])) == 7
    zeros = cmp.interior_zeros(ori4)
    assert (13, 0, "hi") in zeros["half"]  # plane 13, slice 0: a minimum and no maximum


def test_authors_file_with_the_wrong_count_is_refused(tmp_path):
    path = tmp_path / "ori_4.txt"
    path.write_text(" ".join(["0"] * 2355))
    with pytest.raises(ValueError, match="2356"):
        cmp.read_authors_map(str(path))
    path.write_text(" ".join(["0"] * 2355 + ["x"]))
    with pytest.raises(ValueError, match="numbers"):
        cmp.read_authors_map(str(path))


@needs_authors
def test_alignment_constants_fit_the_data():
    maps = {m.name: m for m in cmp.read_authors_maps(AUTHORS)}
    for name in ("ori_1.txt", "ori_3.txt", "ori_4.txt", "ori_6.txt", "ori_7.txt"):
        a = cmp.ALIGNMENTS[name]
        fit = cmp.fit_alignment(maps[name], a.yaw_deg)
        assert fit["rms_mm"] < 2.0, name
        assert fit["plane_step_mm"] == pytest.approx(50.0 * a.plane_scale, abs=0.5), name
        assert fit["centre_slice"] == pytest.approx(12.0, abs=0.1), name
        assert fit["ball_radius_mm"] == pytest.approx(800.0, abs=2.0), name
        assert fit["tip_distance_mm"] == pytest.approx(926.0 * a.plane_scale, abs=2.0), name
        if a.yaw_deg:
            assert fit["flange_offset_mm"] == pytest.approx(126.0, abs=2.5), name
    # ori_5's planes are 50 tan(15 deg) apart in d_i, 12.9 mm along the normal
    fit5 = cmp.fit_alignment(maps["ori_5.txt"], 15.0)
    assert fit5["plane_step_mm"] == pytest.approx(50.0 * math.sin(math.radians(15.0)), abs=0.3)


def test_alignment_converts_both_ways():
    a = cmp.ALIGNMENTS["ori_6.txt"]
    plane = np.arange(38)
    y = np.linspace(-700, 700, 38)
    np.testing.assert_allclose(a.y_from_s(plane, a.s_from_y(plane, y)), y, atol=1e-9)
    # on the plane through the flange ball's centre (d_flange = 0.126) the chord is centred at 0.126 sin g
    i_c = (cmp.AUTHORS_TIP_M - 0.126 / a.plane_scale) / cmp.AUTHORS_PLANE_STEP_M
    assert a.y_from_s(i_c, 0.0) == pytest.approx(126.0 * math.sin(math.radians(30.0)), abs=1e-9)
    assert cmp.flange_to_panel_m(URDF) == pytest.approx(0.1325, abs=1e-12)


@needs_authors
def test_compare_agreement_on_a_few_cells(tmp_path):
    """The comparison itself on a reduced copy of ori_4 (five cells): two exact chords of the
    uncut side, one of them with a planted spike; IK must side with the exact value."""
    m = cmp.read_authors_map(os.path.join(AUTHORS, "ori_4.txt"))
    lo, hi = np.zeros((38, 31)), np.zeros((38, 31))
    a = cmp.ALIGNMENTS["ori_4.txt"]
    for plane, sl in ((4, 12), (6, 10)):
        d_f = a.d_flange_m(plane)
        h = d_f - 0.1265  # our wrist-flange offset
        dz = a.z_m(sl) - SHOULDER_Z
        chord = 1e3 * _ball_chord(h, dz)
        lo[plane, sl], hi[plane, sl] = -chord, chord
    lo[6, 10] += 150.0  # a spike: the minimum 150 mm too far in
    text = " ".join(f"{v:.4f}" for v in np.stack([lo, hi], axis=1).reshape(-1))
    (tmp_path / "ori_4.txt").write_text(text)
    report = cmp.compare_with_authors(None, str(tmp_path), settings=cmp.CompareSettings(jobs=1))
    (f,) = report.files
    assert f.cells_ik_only == 2 and f.cells_ik_only_agree == 1  # no map: everything against IK
    (rec,) = f.ends_disputed
    assert (rec["plane"], rec["slice"], rec["end"], rec["verdict"]) == (6, 10, "lo", "ik")
    assert rec["authors_error_mm"] == pytest.approx(150.0, abs=1.0)
    assert report.to_json()["totals"]["cells_ik_only_agree"] == 1
    # against a map: a brute-force map of ori_4's two lines, then the spike is "ours"
    from hwall_py.mapcheck.bruteforce import brute_force_map

    d = a.d_flange_m(np.array([6.0, 4.0])) + 0.1325
    z = a.z_m(np.array([10.0, 12.0]))
    oracle = IkOracle(PanelIk(ArmKinematics.from_urdf(URDF), IkOptions(), seed=1))
    ours = brute_force_map(oracle, [0.0], Grid1D(float(d[0]), float(d[1] - d[0]), 2), Grid1D(float(z[0]),
                           float(z[1] - z[0]), 2), roll_free=False, urdf_sha256=urdf_sha256(URDF), step_m=0.02)
    against = cmp.compare_with_authors(None, str(tmp_path), contents=ours, settings=cmp.CompareSettings(jobs=1))
    (g,) = against.files
    # 3 x 3 of the authors' lines fall on or between our four nodes; the authors hold two of them
    assert g.cells_compared == 9 and g.cells_agree == 1
    disputed = {(r["plane"], r["slice"], r["end"]): r for r in g.ends_disputed}
    assert (4, 12, "lo") not in disputed and (4, 12, "hi") not in disputed
    assert disputed[(6, 10, "lo")]["verdict"] == "ours" and (6, 10, "hi") not in disputed
    # the seven cells the reduced file leaves empty: IK confirms our ends on the nodes; between
    # nodes 100 mm apart bilinear interpolation may be more than 5 mm off (then: neither)
    others = [r for key, r in disputed.items() if key[:2] not in ((4, 12), (6, 10))]
    assert len(others) == 14 and all(r["authors_s_m"] is None for r in others)
    assert all(r["verdict"] == "ours" for r in others if r["ours_from"] == "node")
    assert all(r["verdict"] in ("ours", "neither") for r in others)
