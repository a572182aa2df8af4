"""Batched Gauss-Newton projection of configurations onto map lines (C++, on KDL's kinematics).

The builder's cheap workhorse: it moves many configurations at once onto the set of
configurations that put the panel on a line (g, d, z) with the board normal n(g) (and, roll
fixed, the panel's x axis horizontal), optionally at a given s, within the joint limits and
(optionally) with every arm collision sphere behind the wall. A configuration that converges
is a *feasible point* of its line: a certificate that its s is reachable. Feasible points
seed the IPOPT extremisations (problem.py), carry solutions from line to line, walk toward
interval ends (`push`: an end is found here only when the walk reaches the ring's bound,
beyond which nothing lies; every other end is IPOPT's) and probe intervals for gaps.

Constraint rows (all zero at a feasible point), base frame, n = (cos g, sin g, 0),
t = (-sin g, cos g, 0), up = (0, 0, 1), panel axes x_P, y_P, z_P:
    n . p - d,   p_z - z,   z_P . t,   z_P . up,   [roll fixed] x_P . up,   [s given] t . p - s
and the inequalities z_P . n > 0, [roll fixed] y_P . up > 0 (the other solutions of the
equalities face the wrong way), [behind wall] n . c_m + r_m <= d - margin for every sphere.

`project` runs the C++ projector (`_core.LineProjector`, cpp/core/include/hwall/mapbuild/
line_projection.hpp: the loop over rows and iterations without numpy's temporaries);
`project_numpy` is the same algorithm on numpy arrays, kept as the reference the C++ one is
tested against (tests/python/test_line_projection.py) and for `_rows`, which the IPOPT
problem's check uses. The two differ in rounding only (numpy's einsum and cos/sin against
plain C++ sums and libm): on 4 x 20 000 random rows their verdicts agreed on every row and
the final configurations to a median of 1e-15 to 1e-10 rad, but the arm is redundant, so an
ulp can send a row along its self-motion to another point of the same line (99th percentile
1e-8 to 2e-6 rad, largest 1e-4 rad), and a row near a threshold (the give-up rule, a joint
limit) can fall on either side.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hwall_py import _core
from hwall_py.mapbuild.kinematics import ArmModel

FEASIBLE_TOL = 1e-9  # max |constraint| of a feasible point (m, or unitless for directions)
# np.einsum without optimize= is exactly numpy's C einsum behind a Python wrapper and its
# __array_function__ dispatch, which cost more than the sums themselves on the projection's
# small stacks (about a twentieth of a build's CPU): called directly, with the same results.
try:
    from numpy._core.multiarray import c_einsum as _einsum
except ImportError:  # another numpy layout: the public function (the same sums, slower)
    _einsum = np.einsum
_CHUNK = 4096  # rows per numpy pass (cache-sized: larger stacks run slower)
_MAX_STEP_RAD = 0.8


@dataclasses.dataclass(frozen=True)
class LineSpec:
    """What every line of one map shares: the arm, its limits, the roll and the wall rule."""

    arm: ArmModel
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    roll_free: bool
    behind_wall_margin_m: float | None  # None: the arm may reach through the wall plane

    @property
    def sphere_radii(self) -> np.ndarray:
        return np.array([s.radius_m for s in self.arm.collision_spheres])


def directions(yaw_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """n, t (N, 3) for yaws (N,)."""
    yaw = np.asarray(yaw_rad, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    zero = np.zeros_like(c)
    return np.stack([c, s, zero], -1), np.stack([-s, c, zero], -1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b along the last axis, broadcasting (faster than np.cross on small stacks)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _rows(spec: LineSpec, Q, n, t, d, z, s_target, want_jacobian: bool, orientation_only: bool = False):
    """Equality residuals (N, m), their Jacobian (N, m, dof), s (N,), the inequality
    margins (N, k) (feasible when all >= 0) and the sphere rows (value and Jacobian).
    orientation_only: no position rows and no spheres (is the board's orientation possible at all?)."""
    need_spheres = spec.behind_wall_margin_m is not None and not orientation_only
    out = spec.arm.fk_batch(Q, with_axes=want_jacobian, with_spheres=need_spheres)
    R, p = out[0], out[1]
    x_p, y_p, z_p = R[:, :, 0], R[:, :, 1], R[:, :, 2]
    s = _einsum("ni,ni->n", t, p)
    rows = [] if orientation_only else [_einsum("ni,ni->n", n, p) - d, p[:, 2] - z]
    rows += [_einsum("ni,ni->n", t, z_p), z_p[:, 2]]
    if not spec.roll_free:
        rows.append(x_p[:, 2])
    has_s = s_target is not None
    if has_s:
        rows.append(s - s_target)
    r = np.stack(rows, 1)
    ineq = [_einsum("ni,ni->n", n, z_p)]
    if not spec.roll_free:
        ineq.append(y_p[:, 2])
    sphere_value = sphere_jac = None
    J = None
    if want_jacobian:
        axes, points = out[2], out[3]
        # Geometric Jacobian: dp/dq_i = a_i x (p - o_i); a direction u of the panel turns as
        # du/dq_i = a_i x u, so d(u . v)/dq_i = a_i . (u x v) for a fixed v.
        Jp = _cross(axes, p[:, None, :] - points)  # (N, dof, 3)
        cols = [] if orientation_only else [_einsum("nki,ni->nk", Jp, n), Jp[:, :, 2]]
        up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), z_p.shape)
        cols += [_einsum("nki,ni->nk", axes, _cross(z_p, t)), _einsum("nki,ni->nk", axes, _cross(z_p, up))]
        if not spec.roll_free:
            cols.append(_einsum("nki,ni->nk", axes, _cross(x_p, up)))
        if has_s:
            cols.append(_einsum("nki,ni->nk", Jp, t))
        J = np.stack(cols, 1)
    if need_spheres:
        centers = out[-1]  # (N, S, 3)
        sphere_value = _einsum("nsi,ni->ns", centers, n) + spec.sphere_radii[None, :] - (d - spec.behind_wall_margin_m)[:, None]
        if want_jacobian:
            # d c_m / d q_i = a_i x (c_m - o_i) for joints before the sphere's link, else 0.
            link_index = np.array(spec.arm._link_of_sphere)
            joint_link = np.array(spec.arm._link_of_joint)
            moves = joint_link[None, :] <= link_index[:, None]  # (S, dof): joint i moves sphere m
            dc = _cross(axes[:, None, :, :], centers[:, :, None, :] - points[:, None, :, :])  # (N, S, dof, 3)
            sphere_jac = _einsum("nsji,ni->nsj", dc, n) * moves[None, :, :]
        ineq.append(-np.max(sphere_value, axis=1))
    return r, J, s, np.stack(ineq, 1), sphere_value, sphere_jac


def project(
    spec: LineSpec,
    Q0: np.ndarray,
    yaw_rad: np.ndarray,
    d_m: np.ndarray,
    z_m: np.ndarray,
    s_target_m: np.ndarray | None = None,
    iterations: int = 10,
    orientation_only: bool = False,
    local: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moves each row of Q0 onto its line (per-row yaw, d, z; s fixed if s_target_m given).
    Returns (Q, s, feasible): the final configurations, their s, and which are feasible
    points (every equality within FEASIBLE_TOL, every inequality met, limits held).
    local: the starts are near their targets (a few cm), so a row still far off after a few
    iterations is given up early (Gauss-Newton converges quadratically from there, or not at
    all); the answer for such a row is "not feasible". Runs in C++ (`_core.LineProjector`)."""
    Q0 = np.ascontiguousarray(np.atleast_2d(np.asarray(Q0, dtype=float)))
    N = Q0.shape[0]

    def rows(values) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(values, dtype=float), (N,)))

    return _projector(spec).project(Q0, rows(yaw_rad), rows(d_m), rows(z_m),
                                    None if s_target_m is None else rows(s_target_m), int(iterations),
                                    bool(orientation_only), bool(local))


# The C++ projector of each LineSpec (a LineSpec is frozen and holds numpy arrays, so it is
# neither hashable nor a place for a compiled object that must not be pickled): keyed by id,
# with the spec kept alive beside it so that the id cannot be reused; the last few only.
_PROJECTORS: dict[int, tuple[LineSpec, object]] = {}
_MAX_PROJECTORS = 8


def _projector(spec: LineSpec):
    hit = _PROJECTORS.get(id(spec))
    if hit is not None and hit[0] is spec:
        return hit[1]
    arm = spec.arm
    wall = spec.behind_wall_margin_m
    spheres = wall is not None and len(arm.collision_spheres) > 0
    projector = _core.LineProjector(
        arm.kdl, np.asarray(spec.lower_rad, dtype=float), np.asarray(spec.upper_rad, dtype=float), bool(spec.roll_free),
        None if wall is None else float(wall),
        arm._sphere_frames if spheres else None, arm._sphere_centers if spheres else None,
        spec.sphere_radii if spheres else None)
    while len(_PROJECTORS) >= _MAX_PROJECTORS:
        _PROJECTORS.pop(next(iter(_PROJECTORS)))
    _PROJECTORS[id(spec)] = (spec, projector)
    return projector


def project_numpy(
    spec: LineSpec,
    Q0: np.ndarray,
    yaw_rad: np.ndarray,
    d_m: np.ndarray,
    z_m: np.ndarray,
    s_target_m: np.ndarray | None = None,
    iterations: int = 10,
    orientation_only: bool = False,
    local: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`project` on numpy arrays (the reference of the C++ projector; see the module docstring)."""
    Q0 = np.atleast_2d(np.asarray(Q0, dtype=float))
    N = Q0.shape[0]
    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=float), (N,))
    d = np.broadcast_to(np.asarray(d_m, dtype=float), (N,))
    z = np.broadcast_to(np.asarray(z_m, dtype=float), (N,))
    st = None if s_target_m is None else np.broadcast_to(np.asarray(s_target_m, dtype=float), (N,))
    Q_out = np.empty_like(Q0)
    s_out = np.empty(N)
    ok_out = np.zeros(N, dtype=bool)
    for a in range(0, N, _CHUNK):
        b = min(N, a + _CHUNK)
        n, t = directions(yaw[a:b])
        Q, s, ok = _project_chunk(spec, Q0[a:b].copy(), n, t, d[a:b], z[a:b], None if st is None else st[a:b], iterations,
                                  orientation_only, local)
        Q_out[a:b], s_out[a:b], ok_out[a:b] = Q, s, ok
    return Q_out, s_out, ok_out


_GIVE_UP_ITERATION = 4  # local projections: rows still off by more than _GIVE_UP_ERROR here stop
_GIVE_UP_ERROR = 1e-3


def _project_chunk(spec, Q, n, t, d, z, st, iterations, orientation_only, local):
    lo, hi = spec.lower_rad, spec.upper_rad
    Q = np.clip(Q, lo, hi)
    N = Q.shape[0]
    n_orient = 1 if spec.roll_free else 2
    wall = spec.behind_wall_margin_m is not None and not orientation_only
    active = np.ones(N, dtype=bool)
    ok = np.zeros(N, dtype=bool)
    s_out = np.full(N, np.nan)

    def judge(idx, r, s, ineq):
        """Final verdict on rows idx from their residuals and inequality margins."""
        good = (np.max(np.abs(r), axis=1) <= FEASIBLE_TOL) & np.all(ineq[:, :n_orient] > 0.0, axis=1)
        if wall:
            good &= ineq[:, n_orient] >= -FEASIBLE_TOL
        ok[idx] = good
        s_out[idx] = s

    for iteration in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        r, J, s, ineq, sv, sj = _rows(spec, Q[idx], n[idx], t[idx], d[idx], z[idx], None if st is None else st[idx], True,
                                      orientation_only)
        if sv is not None:
            # Active set: a sphere in front of its limit becomes an equality row at the limit.
            r = np.concatenate([r, np.maximum(sv, 0.0)], 1)
            J = np.concatenate([J, sj * (sv > 0.0)[:, :, None]], 1)
        err = np.max(np.abs(r), axis=1)
        converged = err < 0.1 * FEASIBLE_TOL
        if np.any(converged):
            judge(idx[converged], r[converged], s[converged], ineq[converged])
            active[idx[converged]] = False
        stop = ~converged
        if local and iteration >= _GIVE_UP_ITERATION:
            hopeless = stop & (err > _GIVE_UP_ERROR)
            active[idx[hopeless]] = False  # ok stays False
            stop &= ~hopeless
        if not np.any(stop):
            continue
        idx, r, J, Qk = idx[stop], r[stop], J[stop], Q[idx[stop]]
        step = _min_norm_step(J, r)
        # Joints at a limit that the step pushes outward are frozen, and the step recomputed.
        blocked = ((Qk <= lo + 1e-12) & (step < 0)) | ((Qk >= hi - 1e-12) & (step > 0))
        if np.any(blocked):
            rows = np.flatnonzero(np.any(blocked, axis=1))
            Jb = J[rows] * (~blocked[rows])[:, None, :]
            step[rows] = _min_norm_step(Jb, r[rows])
        big = np.max(np.abs(step), axis=1)
        step *= np.minimum(1.0, _MAX_STEP_RAD / np.maximum(big, 1e-300))[:, None]
        Q[idx] = np.clip(Qk + step, lo, hi)
    idx = np.flatnonzero(active)
    if idx.size:
        r, _, s, ineq, _, _ = _rows(spec, Q[idx], n[idx], t[idx], d[idx], z[idx], None if st is None else st[idx], False,
                                    orientation_only)
        judge(idx, r, s, ineq)
    if not np.all(np.isfinite(Q)):
        ok &= np.all(np.isfinite(Q), axis=1)
    # s of rows given up early (never judged) is still wanted by callers: fill it in cheaply.
    missing = np.flatnonzero(np.isnan(s_out))
    if missing.size:
        R, p = spec.arm.fk_batch(Q[missing])
        s_out[missing] = _einsum("ni,ni->n", t[missing], p)
    return Q, s_out, ok


def _min_norm_step(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """-J^T (J J^T + mu I)^-1 r per row: the least-norm Gauss-Newton step, damped a little so
    that rank-deficient rows (singular poses, duplicate active rows) stay finite.

    The m x m systems (m <= 8 rows of constraints) are solved by a Cholesky factorisation
    written out over the batch: each entry of L is one vector operation over all rows, about
    3x cheaper in CPU than numpy's batched LAPACK solve, which pays a call per row. mu = 1e-10
    keeps every pivot >= mu in exact arithmetic; a pivot that rounding pushes below 1e-12
    is held there (the step is then capped by the caller, as a singular solve's was)."""
    N, m, _ = J.shape
    Jt = np.ascontiguousarray(J.transpose(1, 2, 0))  # (m, dof, N)
    rt = np.ascontiguousarray(r.T)  # (m, N)
    L = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            a = _einsum("kn,kn->n", Jt[i], Jt[j])
            for p in range(j):
                a -= L[i][p] * L[j][p]
            if i == j:
                L[i][i] = np.sqrt(np.maximum(a + 1e-10, 1e-12))
            else:
                L[i][j] = a / L[j][j]
    y = [None] * m
    for i in range(m):
        v = rt[i].copy()
        for p in range(i):
            v -= L[i][p] * y[p]
        y[i] = v / L[i][i]
    x = [None] * m
    for i in reversed(range(m)):
        v = y[i]
        for p in range(i + 1, m):
            v = v - L[p][i] * x[p]
        x[i] = v / L[i][i]
    return -_einsum("mkn,mn->nk", Jt, np.stack(x))


def push(
    spec: LineSpec,
    Q: np.ndarray,
    s: np.ndarray,
    yaw_rad: float,
    d_m: np.ndarray,
    z_m: np.ndarray,
    direction: np.ndarray,
    bound_m: np.ndarray,
    max_step_m: float = 0.05,
    min_step_m: float = 1e-3,
    first_step_m: float = 0.01,
    iterations: int = 8,
    rounds: int = 40,
) -> tuple[np.ndarray, np.ndarray]:
    """Moves feasible points (Q, s) of their lines as far as they go along s toward bound_m
    (direction +1: up, -1: down), by steps of at most max_step_m, each a projection with s
    fixed from the last success; a failed step is halved, a success doubles it, until the
    step is below min_step_m or the bound is reached. Every returned point is feasible, and
    the walk never jumps more than max_step_m: with max_step_m = h, the points passed are
    reachable at spacing h. Returns the final (Q, s)."""
    Q = np.array(Q, dtype=float, copy=True)
    s = np.array(s, dtype=float, copy=True)
    direction = np.asarray(direction, dtype=float)
    bound = np.asarray(bound_m, dtype=float)
    d = np.asarray(d_m, dtype=float)
    z = np.asarray(z_m, dtype=float)
    step = np.full(s.shape, min(first_step_m, max_step_m))
    for _ in range(rounds):
        remaining = direction * (bound - s)
        live = (step >= min_step_m) & (remaining > 1e-12)
        if not np.any(live):
            break
        a = np.flatnonzero(live)
        target = s[a] + direction[a] * np.minimum(step[a], remaining[a])
        Qn, sn, ok = project(spec, Q[a], yaw_rad, d[a], z[a], s_target_m=target, iterations=iterations, local=True)
        good, bad = a[ok], a[~ok]
        Q[good], s[good] = Qn[ok], sn[ok]
        step[good] = np.minimum(step[good] * 2.0, max_step_m)
        step[bad] *= 0.5
    # Walks that stalled just short of the bound try the bound itself with a longer solve:
    # near a singular bound (the stretched arm) Gauss-Newton converges, but slowly.
    remaining = direction * (bound - s)
    near = np.flatnonzero((remaining > 1e-12) & (remaining <= 4.0 * min_step_m))
    if near.size:
        Qn, sn, ok = project(spec, Q[near], yaw_rad, d[near], z[near], s_target_m=bound[near], iterations=3 * iterations)
        Q[near[ok]], s[near[ok]] = Qn[ok], sn[ok]
    return Q, s
