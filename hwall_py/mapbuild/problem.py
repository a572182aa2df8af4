"""The optimisation problems of one map line, in CasADi, solved with IPOPT.

A line is (g, d, z): the panel centre on the plane n(g) . p = d at height z, the board normal
exactly n(g) and (roll fixed) the panel's x axis horizontal. `LineSolver` builds one
parametric NLP per process (SX expressions of the kinematics from adam-robotics, expanded,
exact Hessian) and reuses it for every line: `extremise` minimises sign * s over the joints,
s = t . p, subject to the line, side bounds s_lo <= s <= s_hi (the piece of the line: the
ring's bounds, or one side of a gap), the joint limits shrunk by the margin, and optionally
keep-behind-the-wall.

Every answer IPOPT calls a success is checked again with the independent KDL kinematics
(kinematics.ArmModel.fk_batch, the runtime's RobotModel, which shares no code with adam): the
constraints must hold within ACCEPT_TOL and the joints within their limits, else the solve
counts as failed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hwall_py.mapbuild.projection import LineSpec, _rows, directions

ACCEPT_TOL = 1e-7  # max |equality| of an accepted solution (m / unitless), checked with KDL
_BIG = 1e3  # "no bound" on s, metres
PROX_WEIGHT = 1e-7  # m per rad^2: see LineSolver.__init__

# IPOPT options: quiet, tight on constraints, adaptive barrier (fewer iterations on these
# small problems), bounds honoured exactly (no relaxation: a joint limit is a joint limit).
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.acceptable_iter": 0,
    "ipopt.mu_strategy": "adaptive",
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.max_iter": 60,
    "ipopt.hessian_approximation": "exact",
    "ipopt.linear_solver": "mumps",
}


@dataclasses.dataclass
class SolveResult:
    ok: bool
    s_m: float
    q: np.ndarray
    iterations: int
    status: str


class LineSolver:
    """IPOPT problems of the lines of one map (see the module docstring). One per process."""

    def __init__(self, spec: LineSpec, max_iter: int = 60):
        import casadi as cs

        self.spec = spec
        arm = spec.arm
        q, R, p, centers = arm.casadi_panel_pose()
        dof = arm.dof
        # yaw, d, z, the sign of s in the objective, then the proximal centre q_c.
        par = cs.SX.sym("par", 4 + dof)
        yaw, d, z, sign = (par[i] for i in range(4))
        q_c = par[4:]
        n = cs.vertcat(cs.cos(yaw), cs.sin(yaw), 0)
        t = cs.vertcat(-cs.sin(yaw), cs.cos(yaw), 0)
        x_p, y_p, z_p = R[:, 0], R[:, 1], R[:, 2]
        s = cs.dot(t, p)
        eq = [cs.dot(n, p) - d, p[2] - z, cs.dot(z_p, t), z_p[2]]
        if not spec.roll_free:
            eq.append(x_p[2])
        # Rows: equalities, then s (side bounds), then the orientation's sign inequalities,
        # then the spheres (n . c + r - d <= -margin).
        rows = eq + [s, cs.dot(z_p, n)]
        lbg = [0.0] * len(eq) + [-_BIG, 0.5]
        ubg = [0.0] * len(eq) + [_BIG, 1.5]
        if not spec.roll_free:
            rows.append(y_p[2])
            lbg.append(0.5)
            ubg.append(1.5)
        if spec.behind_wall_margin_m is not None:
            for c_m, sphere in zip(centers, arm.collision_spheres):
                rows.append(cs.dot(n, c_m) + sphere.radius_m - d)
                lbg.append(-_BIG)
                ubg.append(-spec.behind_wall_margin_m)
        self._s_row = len(eq)
        self._lbg = np.array(lbg)
        self._ubg = np.array(ubg)
        # A faint proximal term keeps the optimum isolated where the arm's redundancy (or the
        # free roll) leaves a continuum of optimal configurations, on which IPOPT otherwise
        # crawls; it moves the optimal s by at most PROX_WEIGHT * |q - q_c|^2 (< 1e-5 m).
        prox = PROX_WEIGHT * cs.sumsqr(q - q_c)
        nlp = {"x": q, "p": par, "f": sign * s + prox, "g": cs.vertcat(*rows)}
        options = dict(IPOPT_OPTIONS)
        options["ipopt.max_iter"] = int(max_iter)
        options["expand"] = True
        self._solver = cs.nlpsol("hwall_line", "ipopt", nlp, options)
        self.solves = 0
        self.iterations = 0

    @property
    def options(self) -> dict:
        return dict(IPOPT_OPTIONS)

    def _solve(self, q0, yaw, d, z, sign, s_lo, s_hi) -> SolveResult:
        lbg = self._lbg.copy()
        ubg = self._ubg.copy()
        lbg[self._s_row] = max(s_lo, -_BIG)
        ubg[self._s_row] = min(s_hi, _BIG)
        x0 = np.clip(np.asarray(q0, dtype=float), self.spec.lower_rad, self.spec.upper_rad)
        out = self._solver(
            x0=x0, p=np.concatenate([[yaw, d, z, sign], x0]), lbx=self.spec.lower_rad, ubx=self.spec.upper_rad,
            lbg=lbg, ubg=ubg,
        )
        stats = self._solver.stats()
        iters = int(stats.get("iter_count", 0))
        self.solves += 1
        self.iterations += iters
        q = np.array(out["x"], dtype=float).reshape(-1)
        status = str(stats.get("return_status", ""))
        ok = bool(stats.get("success", False)) and np.all(np.isfinite(q))
        s_value = math.nan
        if ok:
            ok, s_value = self._verify(q, yaw, d, z, s_lo, s_hi)
        return SolveResult(ok, s_value, q, iters, status)

    def _verify(self, q, yaw, d, z, s_lo, s_hi):
        """Independent check of a solution with the KDL kinematics (not adam's)."""
        spec = self.spec
        if np.any(q < spec.lower_rad) or np.any(q > spec.upper_rad):
            return False, math.nan
        n, t = directions(np.array([yaw]))
        r, _, s, ineq, sv, _ = _rows(spec, q[None, :], n, t, np.array([d]), np.array([z]), None, False)
        n_orient = 1 if spec.roll_free else 2
        ok = float(np.max(np.abs(r))) <= ACCEPT_TOL and bool(np.all(ineq[0, :n_orient] > 0.0))
        if sv is not None:
            ok = ok and float(np.max(sv)) <= ACCEPT_TOL
        s_value = float(s[0])
        ok = ok and s_lo - ACCEPT_TOL <= s_value <= s_hi + ACCEPT_TOL
        return ok, s_value

    def extremise(self, q0, yaw, d, z, sign: int, s_lo=-math.inf, s_hi=math.inf) -> SolveResult:
        """Minimise sign * s (sign +1: the lowest s, -1: the highest) from q0, within
        s_lo <= s <= s_hi. ok is False unless IPOPT succeeded and the KDL check agrees."""
        return self._solve(q0, yaw, d, z, float(sign), s_lo, s_hi)
