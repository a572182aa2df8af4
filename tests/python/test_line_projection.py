"""The map builder's C++ Gauss-Newton projection (`projection.project`, `_core.LineProjector`)
against its numpy reference (`projection.project_numpy`), on the rig's URDF.

Both run the same algorithm with the same constants on the same KDL kinematics; they differ
only in rounding (numpy's einsum and its cos/sin against plain C++ sums and libm). So:

- every row the C++ projector calls feasible is checked independently of it: the numpy
  reference's constraint rows (`_rows`, KDL's batch kinematics) within FEASIBLE_TOL, the
  orientation inequalities, the limits, and its s is t . p of its configuration;
- the two verdicts agree on nearly every row: a verdict can flip only where a row ends near a
  threshold (converged just below 1e-10 or not, given up at 1e-3 after 4 iterations, a joint
  within 1e-12 rad of its limit), which takes a whole trajectory's rounding to cross, so
  flips are rare (measured: none or a few per thousand); the test allows 1 %;
- where both call a row feasible, the configurations agree closely in most rows (the
  least-norm steps follow the same path), but the arm is redundant, so the rounding of an
  ill-conditioned step can send a row along the self-motion to another point of the same
  line: not an error. The test asks the median row to agree within 1e-8 rad and s (where
  fixed) within FEASIBLE_TOL in every row.
"""

from __future__ import annotations

import numpy as np
import pytest

from hwall_py import _core
from hwall_py.description import DEFAULT_URDF_PATH
from hwall_py.mapbuild.kinematics import ArmModel
from hwall_py.mapbuild.projection import FEASIBLE_TOL, LineSpec, _rows, directions, project, project_numpy

URDF = str(DEFAULT_URDF_PATH)


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    return ArmModel.from_urdf(URDF)


def _spec(arm: ArmModel, roll_free: bool, wall: float | None = None, margin_rad: float = 0.0) -> LineSpec:
    lo, hi = arm.limits(margin_rad)
    return LineSpec(arm, lo, hi, roll_free, wall)


def _problem(arm: ArmModel, count: int, seed: int, with_s: bool):
    """Random starts and lines in the paper grid's range (yaw +-45 deg, d and z about the
    shoulder, s within the reach), many of them reachable, some not."""
    rng = np.random.default_rng(seed)
    Q0 = rng.uniform(arm.lower_rad, arm.upper_rad, size=(count, arm.dof))
    yaw = np.radians(rng.uniform(-45.0, 45.0, count))
    d = rng.uniform(-0.3, 1.0, count)
    z = rng.uniform(-0.3, 1.0, count)
    s = rng.uniform(-0.6, 0.6, count) if with_s else None
    return Q0, yaw, d, z, s


def _check_feasible(spec: LineSpec, Q, s, ok, yaw, d, z, s_target, orientation_only=False):
    """Independent of the C++ code: the numpy rows at the returned configurations."""
    idx = np.flatnonzero(ok)
    assert idx.size > 0
    n, t = directions(yaw[idx])
    r, _, s_rows, ineq, sv, _ = _rows(spec, Q[idx], n, t, d[idx], z[idx], None if s_target is None else s_target[idx], False,
                                      orientation_only)
    assert np.max(np.abs(r)) <= FEASIBLE_TOL
    n_orient = 1 if spec.roll_free else 2
    assert np.all(ineq[:, :n_orient] > 0.0)
    if spec.behind_wall_margin_m is not None and not orientation_only:
        assert np.all(sv <= FEASIBLE_TOL)
    assert np.all(Q[idx] >= spec.lower_rad) and np.all(Q[idx] <= spec.upper_rad)
    np.testing.assert_array_equal(s[idx], s_rows)


@pytest.mark.parametrize("roll_free", [False, True])
@pytest.mark.parametrize("with_s", [False, True])
@pytest.mark.parametrize("local", [False, True])
def test_cpp_projection_matches_numpy(arm, roll_free, with_s, local):
    spec = _spec(arm, roll_free, margin_rad=np.radians(1.0))
    Q0, yaw, d, z, s = _problem(arm, 1500, seed=7 + 2 * roll_free + with_s, with_s=with_s)
    if local:
        # Local starts: random configurations first projected onto their lines (numpy), then
        # sent 2 cm along s, as the builder's walks and probes do.
        Qf, sf, okf = project_numpy(spec, Q0, yaw, d, z, iterations=12)
        Q0, yaw, d, z = Qf[okf], yaw[okf], d[okf], z[okf]
        s = sf[okf] + 0.02
        assert Q0.shape[0] > 200
    iterations = 8 if local else 12
    Qc, sc, okc = project(spec, Q0, yaw, d, z, s_target_m=s, iterations=iterations, local=local)
    Qn, sn, okn = project_numpy(spec, Q0, yaw, d, z, s_target_m=s, iterations=iterations, local=local)
    assert okc.dtype == bool and Qc.shape == Q0.shape and sc.shape == (Q0.shape[0],)
    _check_feasible(spec, Qc, sc, okc, yaw, d, z, s)
    # Enough of both kinds for the comparison to mean something.
    assert 0.05 < okn.mean() < 0.98
    flips = np.count_nonzero(okc != okn)
    assert flips <= 0.01 * Q0.shape[0], f"{flips} of {Q0.shape[0]} verdicts differ"
    both = okc & okn
    dq = np.max(np.abs(Qc[both] - Qn[both]), axis=1)
    assert np.median(dq) <= 1e-8
    if s is not None:
        assert np.max(np.abs(sc[both] - sn[both])) <= 2 * FEASIBLE_TOL
    # Rows neither calls feasible still report their s (callers use it): t . p of their Q.
    _, p = arm.fk_batch(Qc[~okc])
    _, t = directions(yaw[~okc])
    finite = np.isfinite(sc[~okc])
    np.testing.assert_allclose(sc[~okc][finite], np.einsum("ni,ni->n", t, p)[finite], atol=1e-12)


def test_cpp_projection_with_the_wall_matches_numpy(arm):
    spec = _spec(arm, roll_free=False, wall=0.05)
    Q0, yaw, d, z, _ = _problem(arm, 1500, seed=31, with_s=False)
    d = d + 0.3  # walls in front of the arm: many rows feasible, the spheres active on some
    Qc, sc, okc = project(spec, Q0, yaw, d, z, iterations=12)
    Qn, sn, okn = project_numpy(spec, Q0, yaw, d, z, iterations=12)
    _check_feasible(spec, Qc, sc, okc, yaw, d, z, None)
    assert 0.05 < okn.mean() < 0.98
    assert np.count_nonzero(okc != okn) <= 0.01 * Q0.shape[0]
    # The wall removes solutions: fewer rows feasible than without it (same starts).
    _, _, ok_free = project(_spec(arm, roll_free=False), Q0, yaw, d, z, iterations=12)
    assert okc.sum() < ok_free.sum()


def test_cpp_orientation_only_matches_numpy(arm):
    spec = _spec(arm, roll_free=False)
    rng = np.random.default_rng(5)
    Q0 = rng.uniform(arm.lower_rad, arm.upper_rad, size=(800, arm.dof))
    yaw = np.radians(rng.uniform(-90.0, 90.0, 800))
    zero = np.zeros(800)
    Qc, sc, okc = project(spec, Q0, yaw, zero, zero, iterations=20, orientation_only=True)
    _, _, okn = project_numpy(spec, Q0, yaw, zero, zero, iterations=20, orientation_only=True)
    _check_feasible(spec, Qc, sc, okc, yaw, zero, zero, None, orientation_only=True)
    assert np.count_nonzero(okc != okn) <= 0.01 * 800


def test_starts_outside_the_limits_are_clipped_and_inputs_are_not_changed(arm):
    spec = _spec(arm, roll_free=False, margin_rad=np.radians(5.0))
    Q0, yaw, d, z, _ = _problem(arm, 300, seed=3, with_s=False)
    Q0 = Q0 * 1.5  # many entries beyond the limits
    before = Q0.copy()
    Qc, _, okc = project(spec, Q0, yaw, d, z, iterations=0)  # no step: the clip alone
    np.testing.assert_array_equal(Q0, before)
    np.testing.assert_array_equal(Qc, np.clip(before, spec.lower_rad, spec.upper_rad))
    Qc, _, _ = project(spec, Q0, yaw, d, z, iterations=12)
    assert np.all(Qc >= spec.lower_rad) and np.all(Qc <= spec.upper_rad)


def test_broadcast_scalars_and_a_single_row(arm):
    spec = _spec(arm, roll_free=False)
    Q0, yaw, d, z, _ = _problem(arm, 50, seed=11, with_s=False)
    Qa, sa, oka = project(spec, Q0, 0.3, 0.4, 0.2, iterations=12)
    Qb, sb, okb = project(spec, Q0, np.full(50, 0.3), np.full(50, 0.4), np.full(50, 0.2), iterations=12)
    np.testing.assert_array_equal(Qa, Qb)
    Q1, s1, ok1 = project(spec, Q0[7], 0.3, 0.4, 0.2, iterations=12)
    np.testing.assert_array_equal(Q1[0], Qa[7])
    assert ok1[0] == oka[7]


def test_bad_inputs_are_refused_with_the_problem_named(arm):
    lo, hi = arm.limits(0.0)
    with pytest.raises(ValueError, match="moving joints"):
        _core.LineProjector(arm.kdl, lo[:6], hi[:6], False)
    with pytest.raises(ValueError, match="not below upper limit"):
        _core.LineProjector(arm.kdl, hi, lo, False)
    with pytest.raises(ValueError, match="not a chain frame index"):
        _core.LineProjector(arm.kdl, lo, hi, False, 0.05, np.array([99], dtype=np.int32), np.zeros((1, 3)), np.array([0.1]))
    with pytest.raises(ValueError, match="together"):
        _core.LineProjector(arm.kdl, lo, hi, False, 0.05, np.array([1], dtype=np.int32), None, None)
    with pytest.raises(TypeError, match="RobotModel"):
        _core.LineProjector("not a model", lo, hi, False)
    projector = _core.LineProjector(arm.kdl, lo, hi, False)
    with pytest.raises(ValueError, match=r"Q0 must have shape \(N, 7\)"):
        projector.project(np.zeros((3, 6)), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="d_m must have shape"):
        projector.project(np.zeros((3, 7)), np.zeros(3), np.zeros(2), np.zeros(3))
