"""Numerical inverse kinematics for placing the panel on a wall plane, vectorised over numpy.

Independent of the map builder (which uses CasADi/IPOPT on adam's expressions): the chain is
read with Pinocchio (pip `pin`) from the URDF, and forward kinematics and the Jacobian are then
evaluated for thousands of configurations at once in numpy (tests check them against
`pinocchio.forwardKinematics` / `computeFrameJacobian`). Pinocchio itself evaluates one
configuration per Python call; a check of a map needs millions of configuration-iterations,
which batched numpy does about 30x faster.

Task (docs/map_format.md, docs/map_check.md): wall yaw g, n = (cos g, sin g, 0),
t = (-sin g, cos g, 0), panel centre p (base frame).

- roll fixed (6-D): X_BasePanel = [[t, up, n], p] exactly (panel x = t, y = up, z = n);
- roll free (5-D): panel origin at p and panel z = n; the roll about n is free.

Solver: Levenberg-Marquardt damped least squares (damping grows with the squared error, so it
behaves like Gauss-Newton near a solution and like a short gradient step far away), with the
joint limits (minus the map's joint_limit_margin_rad) respected by projection: joints at a
limit whose step points outward are frozen for that step (their Jacobian column removed and the
step re-solved), then the configuration is clipped into the limits. Optionally every arm link's
collision sphere is kept `behind_wall_margin_m` behind the wall plane n . x = n . p (one-sided
rows added while violated or nearly so). Each target gets many starts (rounds of 4, 8, 16, ...
up to `restarts`): the caller's warm starts, then uniform random configurations from a seeded
generator; it is reached as soon as one start converges to the tolerances. Targets that exact
necessary conditions rule out (ReachBound) are refused without iterating. The answer is "reached" only with a
configuration in hand whose forward kinematics meets the target; "not reached" means no start
converged: it is evidence, not proof, of unreachability (docs/map_check.md discusses the odds).

    kin = ArmKinematics.from_urdf("description/hwall_rig.urdf")
    ik = PanelIk(kin, IkOptions(roll_free=False, joint_limit_margin_rad=0.0))
    result = ik.solve(np.radians(15.0), points)      # points (N, 3) in iiwa_link_0
    result.reached, result.q
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Sequence

import numpy as np

DEFAULT_BASE_FRAME = "iiwa_link_0"
DEFAULT_TIP_FRAME = "panel"


def default_urdf_path() -> str:
    """The rig's committed URDF (description/hwall_rig.urdf in the repository)."""
    here = os.path.dirname(os.path.abspath(__file__))
    return os.path.normpath(os.path.join(here, "..", "..", "description", "hwall_rig.urdf"))


class KinematicsError(ValueError):
    """The URDF cannot serve as the arm model (missing frame, unsupported joint, ...)."""


# ---- small batched geometry helpers --------------------------------------------------------


def wall_axes(yaw_rad: Any) -> tuple[np.ndarray, np.ndarray]:
    """n (N, 3) and t (N, 3) of wall yaws (scalar or (N,))."""
    g = np.atleast_1d(np.asarray(yaw_rad, dtype=np.float64))
    c, s = np.cos(g), np.sin(g)
    zero = np.zeros_like(g)
    return np.stack([c, s, zero], axis=-1), np.stack([-s, c, zero], axis=-1)


def panel_rotation(yaw_rad: Any) -> np.ndarray:
    """R_BasePanel (N, 3, 3) of the roll-fixed wall pose: columns t, up, n."""
    n, t = wall_axes(yaw_rad)
    up = np.zeros_like(n)
    up[:, 2] = 1.0
    return np.stack([t, up, n], axis=-1)


def _axis_angle_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) about one unit axis (3,) by angles (N,) (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = axis
    C = 1.0 - c
    R = np.empty(angle.shape + (3, 3))
    R[:, 0, 0] = c + x * x * C
    R[:, 0, 1] = x * y * C - z * s
    R[:, 0, 2] = x * z * C + y * s
    R[:, 1, 0] = y * x * C + z * s
    R[:, 1, 1] = c + y * y * C
    R[:, 1, 2] = y * z * C - x * s
    R[:, 2, 0] = z * x * C - y * s
    R[:, 2, 1] = z * y * C + x * s
    R[:, 2, 2] = c + z * z * C
    return R


def _rotate_about_local_axis(B: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """B @ Rot(axis, angle) for B (N, 3, 3): column arithmetic for the coordinate axes."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    for a, (i, j) in ((2, (0, 1)), (0, (1, 2)), (1, (2, 0))):
        sign = axis[a]
        if abs(abs(sign) - 1.0) < 1e-15:
            out = B.copy()
            out[:, :, i] = c * B[:, :, i] + sign * s * B[:, :, j]
            out[:, :, j] = -sign * s * B[:, :, i] + c * B[:, :, j]
            return out
    return B @ _axis_angle_rotation(axis, angle)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcasting); much faster than np.cross for small rows."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) of rotations (N, 3, 3), via the quaternion (robust up to pi)."""
    m = R
    trace = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    # Shepperd: pick the largest of w^2, x^2, y^2, z^2 for a stable division.
    cand = np.stack([trace, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=-1)
    pick = np.argmax(cand, axis=-1)
    q = np.empty((len(m), 4))
    # w largest
    s = np.sqrt(np.maximum(1.0 + trace, 1e-300)) * 2.0
    w_case = np.stack([0.25 * s, (m[:, 2, 1] - m[:, 1, 2]) / s, (m[:, 0, 2] - m[:, 2, 0]) / s,
                       (m[:, 1, 0] - m[:, 0, 1]) / s], axis=-1)
    sx = np.sqrt(np.maximum(1.0 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2], 1e-300)) * 2.0
    x_case = np.stack([(m[:, 2, 1] - m[:, 1, 2]) / sx, 0.25 * sx, (m[:, 0, 1] + m[:, 1, 0]) / sx,
                       (m[:, 0, 2] + m[:, 2, 0]) / sx], axis=-1)
    sy = np.sqrt(np.maximum(1.0 + m[:, 1, 1] - m[:, 0, 0] - m[:, 2, 2], 1e-300)) * 2.0
    y_case = np.stack([(m[:, 0, 2] - m[:, 2, 0]) / sy, (m[:, 0, 1] + m[:, 1, 0]) / sy, 0.25 * sy,
                       (m[:, 1, 2] + m[:, 2, 1]) / sy], axis=-1)
    sz = np.sqrt(np.maximum(1.0 + m[:, 2, 2] - m[:, 0, 0] - m[:, 1, 1], 1e-300)) * 2.0
    z_case = np.stack([(m[:, 1, 0] - m[:, 0, 1]) / sz, (m[:, 0, 2] + m[:, 2, 0]) / sz,
                       (m[:, 1, 2] + m[:, 2, 1]) / sz, 0.25 * sz], axis=-1)
    q = np.choose(pick[:, None], [w_case, x_case, y_case, z_case])
    q = np.where(q[:, :1] < 0.0, -q, q)  # w >= 0: angle in [0, pi]
    v = q[:, 1:]
    vn = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(vn, q[:, 0])
    scale = np.where(vn > 1e-12, angle / np.maximum(vn, 1e-300), 2.0)
    return v * scale[:, None]


# ---- the arm model -------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LinkSphere:
    """A collision sphere of an arm link: centre in the frame of joint `joint` (0 = base), m."""

    link: str
    joint: int  # index into the chain, 0 = base frame, 1..n = after joint 1..n
    center_m: np.ndarray
    radius_m: float


@dataclasses.dataclass(frozen=True)
class ReachBound:
    """Exact necessary conditions for spherical-wrist arms (the iiwa): the wrist centre
    W = p_tip - wrist_to_tip_m * z_tip lies within reach_m of the shoulder point S, whatever
    the joints (|W - S| <= |E - S| + |W - E|, both lengths constant), and its distance depends
    on the elbow joint alone: |W - S|^2 = a + b cos(q_elbow + phi). Used to skip IK for targets
    no configuration can reach; only built when the model verifiably has that shape."""

    shoulder_m: np.ndarray  # S, base frame
    wrist_to_tip_m: float
    reach_m: float
    elbow_joint: int  # index of the joint between shoulder and wrist
    a_m2: float
    b_m2: float
    phi_rad: float

    def distance_range(self, lower: np.ndarray, upper: np.ndarray) -> tuple[float, float]:
        """min and max of |W - S| over the elbow joint's range [lower, upper] (exact)."""
        lo, hi = float(lower[self.elbow_joint]), float(upper[self.elbow_joint])
        candidates = [lo, hi]
        for k in range(-3, 4):  # critical points of cos(q + phi): q + phi = k pi
            q = k * math.pi - self.phi_rad
            if lo < q < hi:
                candidates.append(q)
        values = [math.sqrt(max(self.a_m2 + self.b_m2 * math.cos(q + self.phi_rad), 0.0)) for q in candidates]
        return min(values), max(values)


class ArmKinematics:
    """A serial chain of revolute joints from `base_frame` to `tip_frame`, from a URDF via
    Pinocchio; batched forward kinematics and base-frame Jacobians at the tip.

    Joint k rotates about its local axis `axes[k]`; its frame is
    X_{k-1,k}(q) = M_k * Rot(axis_k, q_k) (M_1 relative to the base frame); the tip is
    X_{n,tip} = M_tip. Limits are the URDF's."""

    def __init__(self, urdf_path: str, joint_names: list[str], M_R: np.ndarray, M_p: np.ndarray,
                 axes: np.ndarray, tip_R: np.ndarray, tip_p: np.ndarray, lower: np.ndarray,
                 upper: np.ndarray, spheres: list[LinkSphere], base_frame: str, tip_frame: str):
        self.urdf_path = urdf_path
        self.joint_names = joint_names
        self.M_R, self.M_p, self.axes = M_R, M_p, axes
        self.tip_R, self.tip_p = tip_R, tip_p
        self.lower, self.upper = lower, upper
        self.spheres = spheres
        self.base_frame, self.tip_frame = base_frame, tip_frame
        self.nq = len(joint_names)
        self._sphere_joint = np.array([s.joint for s in spheres], dtype=np.int64)
        self._sphere_center = np.array([s.center_m for s in spheres], dtype=np.float64).reshape(-1, 3)
        self._sphere_radius = np.array([s.radius_m for s in spheres], dtype=np.float64)
        cols = [int(np.argmax(np.abs(a))) for a in axes]
        if all(abs(abs(a[c]) - 1.0) < 1e-15 for a, c in zip(axes, cols)):
            self._axis_columns = (np.array(cols), np.array([np.sign(a[c]) for a, c in zip(axes, cols)]))
        else:
            self._axis_columns = None
        self.reach_bound = self._find_reach_bound()

    @classmethod
    def from_urdf(cls, urdf_path: str | None = None, base_frame: str = DEFAULT_BASE_FRAME,
                  tip_frame: str = DEFAULT_TIP_FRAME) -> "ArmKinematics":
        """Reads the chain base_frame -> tip_frame. Raises FileNotFoundError or KinematicsError
        (naming the problem and the fix)."""
        import pinocchio as pin

        path = urdf_path or default_urdf_path()
        if not os.path.isfile(path):
            raise FileNotFoundError(f"URDF '{path}' not found; pass --urdf with the rig's URDF "
                                    f"(description/hwall_rig.urdf)")
        try:
            model = pin.buildModelFromUrdf(path)
        except Exception as error:  # pinocchio raises plain ValueError/RuntimeError
            raise KinematicsError(f"URDF '{path}' could not be read by Pinocchio: {error}") from None
        names = [f.name for f in model.frames]
        for frame in (base_frame, tip_frame):
            if not model.existFrame(frame):
                raise KinematicsError(f"URDF '{path}' has no frame '{frame}' (it has: "
                                      f"{', '.join(n for n in names if n != 'universe')}); "
                                      f"pass the right base/tip frame names")
        base = model.frames[model.getFrameId(base_frame)]
        if base.parentJoint != 0:
            raise KinematicsError(f"base frame '{base_frame}' moves with joint "
                                  f"'{model.names[base.parentJoint]}'; it must be fixed to the URDF root")
        tip = model.frames[model.getFrameId(tip_frame)]
        chain = []
        j = tip.parentJoint
        while j != 0:
            chain.append(j)
            j = model.parents[j]
        chain.reverse()
        if len(chain) < 6:
            raise KinematicsError(f"the chain {base_frame} -> {tip_frame} in '{path}' has {len(chain)} "
                                  f"moving joints; placing the panel needs at least 6")
        data = model.createData()
        q0 = pin.neutral(model)
        pin.forwardKinematics(model, data, q0)
        pin.updateFramePlacements(model, data)
        X_WorldBase = data.oMf[model.getFrameId(base_frame)]
        axes, M_R, M_p = [], [], []
        for index, j in enumerate(chain):
            joint = model.joints[j]
            kind = joint.shortname()
            if joint.nq != 1 or joint.nv != 1:
                raise KinematicsError(f"joint '{model.names[j]}' ({kind}) is not a 1-DoF joint")
            if kind in ("JointModelRX", "JointModelRY", "JointModelRZ"):
                axis = np.eye(3)["XYZ".index(kind[-1])]
            elif kind == "JointModelRevoluteUnaligned":
                axis = np.asarray(joint.extract().axis, dtype=np.float64).copy()
            else:
                raise KinematicsError(f"joint '{model.names[j]}' is {kind}; only revolute joints are supported")
            placement = model.jointPlacements[j]
            if index == 0:
                placement = X_WorldBase.inverse() * placement
            axes.append(axis / np.linalg.norm(axis))
            M_R.append(np.array(placement.rotation))
            M_p.append(np.array(placement.translation))
        lower = np.array([model.lowerPositionLimit[model.joints[j].idx_q] for j in chain])
        upper = np.array([model.upperPositionLimit[model.joints[j].idx_q] for j in chain])
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower < upper)):
            raise KinematicsError(f"joint limits in '{path}' must be finite with lower < upper, got "
                                  f"{lower.tolist()} .. {upper.tolist()}")
        spheres = _arm_spheres(pin, model, path, chain, X_WorldBase)
        return cls(path, [model.names[j] for j in chain], np.array(M_R), np.array(M_p), np.array(axes),
                   np.array(tip.placement.rotation), np.array(tip.placement.translation), lower, upper,
                   spheres, base_frame, tip_frame)

    def with_joint_heights(self, joint_heights_m: Sequence[float], tip_height_m: float) -> "ArmKinematics":
        """The same chain with its joint origins moved along the base z axis (where they all lie
        at q = 0, as on the iiwa) to the given heights, and the tip to tip_height_m: e.g. the
        KUKA data-sheet lengths (0.34, 0.40, 0.40, 0.126 m) instead of a description's. Collision
        spheres are dropped (no behind-the-wall constraint with such a model)."""
        heights = np.asarray(joint_heights_m, dtype=np.float64).reshape(-1)
        if heights.size != self.nq:
            raise ValueError(f"give {self.nq} joint heights, not {heights.size}")
        Rs, ps = self.joint_frames(np.zeros((1, self.nq)))
        X = self._tip_pose(Rs, ps)
        on_axis = np.abs(ps[0, 1:, :2]).max() < 1e-9 and np.abs(X[0, :2, 3]).max() < 1e-9
        if not on_axis:
            raise ValueError("the joint origins are not all on the base z axis at q = 0; heights cannot be moved")
        origins = np.zeros((self.nq + 1, 3))
        origins[1:, 2] = heights
        M_p = np.array([Rs[0, k].T @ (origins[k + 1] - origins[k]) for k in range(self.nq)])
        tip_p = Rs[0, -1].T @ (np.array([0.0, 0.0, tip_height_m]) - origins[-1])
        return ArmKinematics(self.urdf_path, list(self.joint_names), self.M_R.copy(), M_p, self.axes.copy(),
                             self.tip_R.copy(), tip_p, self.lower.copy(), self.upper.copy(), [],
                             self.base_frame, self.tip_frame)

    # ---- forward kinematics ---------------------------------------------------------------

    def joint_frames(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (N, n+1, 3, 3) and origins (N, n+1, 3) of the base (index 0) and each
        joint frame after its motion (index k = joint k), in the base frame."""
        Q = np.asarray(Q, dtype=np.float64).reshape(-1, self.nq)
        N = Q.shape[0]
        Rs = np.empty((N, self.nq + 1, 3, 3))
        ps = np.empty((N, self.nq + 1, 3))
        Rs[:, 0] = np.eye(3)
        ps[:, 0] = 0.0
        R = np.broadcast_to(np.eye(3), (N, 3, 3))
        p = np.zeros((N, 3))
        for k in range(self.nq):
            # (N*3, 3) @ (3, 3) products go to BLAS; batched (N, 3, 3) @ (N, 3, 3) would not
            p = p + (R.reshape(-1, 3) @ self.M_p[k]).reshape(N, 3)
            B = (R.reshape(-1, 3) @ self.M_R[k]).reshape(N, 3, 3)
            R = _rotate_about_local_axis(B, self.axes[k], Q[:, k])
            Rs[:, k + 1] = R
            ps[:, k + 1] = p
        return Rs, ps

    def fk(self, Q: np.ndarray) -> np.ndarray:
        """X_BaseTip (N, 4, 4)."""
        Rs, ps = self.joint_frames(Q)
        return self._tip_pose(Rs, ps)

    def _tip_pose(self, Rs, ps) -> np.ndarray:
        R = Rs[:, -1] @ self.tip_R
        p = ps[:, -1] + Rs[:, -1] @ self.tip_p
        X = np.zeros((len(R), 4, 4))
        X[:, :3, :3] = R
        X[:, :3, 3] = p
        X[:, 3, 3] = 1.0
        return X

    def fk_jacobian(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tip pose and its Jacobian: R (N,3,3), p (N,3), J (N,6,n) with rows (v, w) in the base
        frame at the tip origin (Pinocchio's LOCAL_WORLD_ALIGNED), and the joint frames' origins
        and axes ((N,n,3) each) for sphere Jacobians."""
        Rs, ps = self.joint_frames(Q)
        X = self._tip_pose(Rs, ps)
        p = X[:, :3, 3]
        if self._axis_columns is not None:  # coordinate axes: a column of the joint frame
            idx, sign = self._axis_columns
            axes_w = Rs[:, 1:].transpose(0, 1, 3, 2)[:, np.arange(self.nq), idx, :] * sign[None, :, None]
        else:
            axes_w = np.einsum("nkij,kj->nki", Rs[:, 1:], self.axes)  # (N, n, 3)
        origins = ps[:, 1:]
        J = np.empty((len(p), 6, self.nq))
        J[:, :3] = _cross(axes_w, p[:, None, :] - origins).transpose(0, 2, 1)
        J[:, 3:] = axes_w.transpose(0, 2, 1)
        return X[:, :3, :3], p, J, (Rs, ps, axes_w, origins)

    def sphere_centers(self, frames) -> np.ndarray:
        """Centres (N, S, 3) of the arm's collision spheres, from joint_frames' output."""
        Rs, ps = frames[0], frames[1]
        R = Rs[:, self._sphere_joint]  # (N, S, 3, 3)
        return ps[:, self._sphere_joint] + np.einsum("nsij,sj->nsi", R, self._sphere_center)

    def sphere_normal_jacobian(self, frames, centers: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """d(n . c_s)/dq (N, S, n): how each sphere centre moves along the wall normal (N, 3)."""
        _, _, axes_w, origins = frames
        # column k for sphere s: (axis_k x (c_s - o_k)) . n = (n x axis_k) . (c_s - o_k)
        n_cross_a = _cross(normal[:, None, :], axes_w)  # (N, n, 3)
        lever = centers[:, :, None, :] - origins[:, None, :, :]  # (N, S, n, 3)
        col = np.einsum("nkj,nskj->nsk", n_cross_a, lever)
        moves = np.arange(1, self.nq + 1)[None, :] <= self._sphere_joint[:, None]  # joint k before sphere
        return col * moves[None]

    @property
    def sphere_radii(self) -> np.ndarray:
        return self._sphere_radius

    def random_configurations(self, rng: np.random.Generator, count: int, lower=None, upper=None) -> np.ndarray:
        lo = self.lower if lower is None else lower
        hi = self.upper if upper is None else upper
        return lo + (hi - lo) * rng.random((count, self.nq))

    # ---- reach bound ----------------------------------------------------------------------

    def _find_reach_bound(self) -> ReachBound | None:
        """ReachBound if the chain is a 7-joint arm with shoulder S = joint 2's origin, elbow
        E = joint 4's, wrist W = joint 6's on the tip z axis, checked on random configurations
        (S fixed, |E - S| and |W - E| constant, W on the tip z axis at a constant distance,
        |W - S| a function of joint 4 alone, of the form sqrt(a + b cos(q4 + phi)))."""
        if self.nq != 7:
            return None
        rng = np.random.default_rng(12345)
        Q = self.random_configurations(rng, 256)
        Rs, ps = self.joint_frames(Q)
        X = self._tip_pose(Rs, ps)
        S, E, W = ps[:, 2], ps[:, 4], ps[:, 6]
        tip, z = X[:, :3, 3], X[:, :3, 2]
        l1 = np.linalg.norm(E - S, axis=1)
        l2 = np.linalg.norm(W - E, axis=1)
        L = np.einsum("ni,ni->n", tip - W, z)
        off_axis = np.linalg.norm(tip - W - L[:, None] * z, axis=1)
        tol = 1e-9
        if (np.ptp(S, axis=0).max() > tol or np.ptp(l1) > tol or np.ptp(l2) > tol or np.ptp(L) > tol
                or off_axis.max() > tol):
            return None
        elbow = 3

        def dist2(q4):
            q = np.zeros((len(q4), 7))
            q[:, elbow] = q4
            _, pp = self.joint_frames(q)
            return np.sum((pp[:, 6] - pp[:, 2]) ** 2, axis=1)

        g0, g1, g2 = dist2(np.array([0.0, 0.5 * math.pi, math.pi]))
        a = 0.5 * (g0 + g2)
        b_cos, b_sin = 0.5 * (g0 - g2), a - g1
        b, phi = math.hypot(b_cos, b_sin), math.atan2(b_sin, b_cos)
        measured = np.sum((W - S) ** 2, axis=1)
        if np.abs(measured - (a + b * np.cos(Q[:, elbow] + phi))).max() > 1e-9:
            return None
        return ReachBound(shoulder_m=S[0].copy(), wrist_to_tip_m=float(L[0]), reach_m=float(l1[0] + l2[0]),
                          elbow_joint=elbow, a_m2=float(a), b_m2=float(b), phi_rad=float(phi))


def _arm_spheres(pin, model, path, chain, X_WorldBase) -> list[LinkSphere]:
    """Spheres bounding the collision shapes of the arm links (the base frame's body and each
    joint's child link; not the tool or board, which sit behind the board's front face): a
    sphere is itself, a cylinder is bounded by a sphere of its radius at each end of its axis
    (their convex hull holds it), a box by its circumscribed sphere. The same bound the map
    builder keeps behind the wall (hwall_py/mapbuild), derived here from Pinocchio's geometry."""
    try:
        geom = pin.buildGeomFromUrdf(model, path, pin.COLLISION)
    except Exception:  # no collision geometry support: no spheres (behind-wall checks refuse)
        return []
    joint_index = {j: k + 1 for k, j in enumerate(chain)}
    arm_bodies = set()
    for f in model.frames:
        if f.type == pin.FrameType.BODY:
            parent = model.frames[f.parentFrame]
            if parent.type == pin.FrameType.JOINT and parent.parentJoint in joint_index:
                arm_bodies.add(f.name)
    spheres = []
    for obj in geom.geometryObjects:
        frame = model.frames[obj.parentFrame]
        if obj.parentJoint == 0:
            if not _is_base_body(model, frame, X_WorldBase):
                continue
            placement = X_WorldBase.inverse() * obj.placement
            joint = 0
        elif obj.parentJoint in joint_index and frame.name in arm_bodies:
            placement = obj.placement
            joint = joint_index[obj.parentJoint]
        else:
            continue
        shape = obj.geometry
        kind = type(shape).__name__
        center = np.array(placement.translation)
        if kind == "Sphere":
            spheres.append(LinkSphere(frame.name, joint, center, float(shape.radius)))
        elif kind == "Cylinder":
            axis = np.array(placement.rotation)[:, 2]
            for sign in (-1.0, 1.0):
                spheres.append(LinkSphere(frame.name, joint, center + sign * float(shape.halfLength) * axis,
                                          float(shape.radius)))
        elif kind == "Box":
            spheres.append(LinkSphere(frame.name, joint, center, float(np.linalg.norm(shape.halfSide))))
        else:
            raise KinematicsError(f"URDF '{path}': link '{frame.name}' has a {kind} collision shape; keeping the "
                                  f"arm behind the wall needs spheres, cylinders or boxes")
    unique: dict = {}
    for sphere in spheres:  # a sphere shared by a cylinder end and a URDF sphere counts once
        key = (sphere.joint, *np.round(sphere.center_m, 12), round(sphere.radius_m, 12))
        unique.setdefault(key, sphere)
    return list(unique.values())


def _is_base_body(model, frame, X_WorldBase) -> bool:
    """The body the base frame is (the arm's link 0): same placement as the base frame."""
    placement = frame.placement
    return bool(np.allclose(placement.translation, X_WorldBase.translation) and
                np.allclose(placement.rotation, X_WorldBase.rotation) and frame.type.name == "BODY")


# ---- the solver -----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class IkOptions:
    """What counts as reaching a wall pose, and how hard to try."""

    roll_free: bool = False  # True: 5-D task (normal only), False: 6-D (roll fixed)
    joint_limit_margin_rad: float = 0.0  # the limits shrink by this at both ends
    behind_wall_margin_m: float | None = None  # None: no constraint; else every arm sphere this far behind
    restarts: int = 48  # starts per target (warm starts included)
    starts_per_round: int = 4  # starts in the first round; each later round doubles
    max_iterations: int = 80  # LM iterations per start
    position_tolerance_m: float = 1e-5
    rotation_tolerance_rad: float = 1e-5
    rotation_weight_m: float = 0.3  # metres per radian in the error norm
    use_reach_bound: bool = True  # skip targets an exact necessary condition rules out

    def validate(self) -> None:
        problems = []
        if not (math.isfinite(self.joint_limit_margin_rad) and self.joint_limit_margin_rad >= 0):
            problems.append(f"joint_limit_margin_rad = {self.joint_limit_margin_rad!r} must be finite and >= 0")
        if self.behind_wall_margin_m is not None and not math.isfinite(self.behind_wall_margin_m):
            problems.append(f"behind_wall_margin_m = {self.behind_wall_margin_m!r} must be finite")
        for name in ("restarts", "starts_per_round", "max_iterations"):
            if int(getattr(self, name)) < 1:
                problems.append(f"{name} = {getattr(self, name)!r} must be >= 1")
        for name in ("position_tolerance_m", "rotation_tolerance_rad", "rotation_weight_m"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} = {getattr(self, name)!r} must be > 0")
        if problems:
            raise ValueError("bad IK options: " + "; ".join(problems))


@dataclasses.dataclass
class IkResult:
    reached: np.ndarray  # bool (N,)
    q: np.ndarray  # (N, n): the solution where reached, else the best configuration found
    position_error_m: np.ndarray  # (N,) of q
    rotation_error_rad: np.ndarray  # (N,) of q
    starts: np.ndarray  # int (N,): starts used
    skipped: np.ndarray  # bool (N,): refused without IK by an exact necessary condition


class PanelIk:
    """Batched IK for wall poses of the panel. Not thread-safe (holds a random generator)."""

    def __init__(self, kin: ArmKinematics, options: IkOptions = IkOptions(), seed: int = 0):
        options.validate()
        self.kin = kin
        self.options = options
        margin = options.joint_limit_margin_rad
        self.lower = kin.lower + margin
        self.upper = kin.upper - margin
        if np.any(self.lower >= self.upper):
            raise ValueError(f"joint_limit_margin_rad = {margin} leaves no range for some joint "
                             f"(limits {kin.lower.tolist()} .. {kin.upper.tolist()})")
        if options.behind_wall_margin_m is not None and not kin.spheres:
            raise ValueError("a behind-the-wall margin needs the arm's collision spheres, and the URDF "
                             f"'{kin.urdf_path}' has none on the arm links")
        bound = kin.reach_bound
        self.distance_range = None if bound is None else bound.distance_range(self.lower, self.upper)
        self.rng = np.random.default_rng(seed)
        self.iterations = 0  # configuration-iterations done, for speed figures

    def reseed(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    # ---- public ------------------------------------------------------------------------

    def solve(self, yaw_rad: Any, points: Any, seeds: np.ndarray | None = None,
              restarts: int | None = None) -> IkResult:
        """IK for N wall poses: yaw (scalar or (N,)), panel centres (N, 3) in the base frame.
        seeds: optional warm starts (N, 7) or (N, K, 7) (NaN rows are ignored), tried first."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (len(pts),)).copy()
        finite = np.isfinite(pts).all(axis=1) & np.isfinite(yaw)
        T = self._targets(np.where(finite, yaw, 0.0), np.where(finite[:, None], pts, 0.0))
        return self._solve(T, finite, seeds, restarts)

    def solve_pose(self, R_BasePanel: Any, points: Any, seeds: np.ndarray | None = None,
                   restarts: int | None = None) -> IkResult:
        """IK for N arbitrary panel poses (rotations (N, 3, 3), origins (N, 3)); with roll_free
        only the rotations' z axes count. For tests and tools; walls use solve()."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        R = np.broadcast_to(np.asarray(R_BasePanel, dtype=np.float64), (len(pts), 3, 3)).copy()
        finite = np.isfinite(pts).all(axis=1) & np.isfinite(R).all(axis=(1, 2))
        R = np.where(finite[:, None, None], R, np.eye(3))
        T = self._pose_targets(R, np.where(finite[:, None], pts, 0.0))
        return self._solve(T, finite, seeds, restarts)

    def _solve(self, T: dict, finite: np.ndarray, seeds, restarts) -> IkResult:
        N = len(T["p"])
        budget = int(self.options.restarts if restarts is None else restarts)
        nq = self.kin.nq
        reached = np.zeros(N, dtype=bool)
        best_q = np.full((N, nq), np.nan)
        best_err = np.full(N, np.inf)
        best_pos = np.full(N, np.inf)
        best_rot = np.full(N, np.inf)
        starts = np.zeros(N, dtype=np.int64)
        if N == 0:
            return IkResult(reached, best_q, best_pos, best_rot, starts, np.zeros(0, dtype=bool))
        skipped = ~finite | ~self._may_reach(T)

        warm, warm_count = self._seed_array(seeds, N)
        pending = np.flatnonzero(~skipped)
        used = np.zeros(N, dtype=np.int64)
        per = int(self.options.starts_per_round)
        while pending.size:
            # rounds of 4, 8, 16, ... starts: most targets are reached in the first round, and
            # the hard ones get big batches (numpy's per-call overhead amortised)
            take = np.minimum(per, budget - used[pending])
            per *= 2
            rows = np.repeat(pending, take)
            # start number k of each row: used[target], used[target] + 1, ...
            first = np.repeat(np.cumsum(take) - take, take)
            k = used[rows] + np.arange(len(rows)) - first
            Q = self.lower + (self.upper - self.lower) * self.rng.random((len(rows), nq))
            is_warm = k < warm_count[rows]
            if is_warm.any():
                Q[is_warm] = np.clip(warm[rows[is_warm], k[is_warm]], self.lower, self.upper)
            used[pending] += take
            q_out, ok, err, pos, rot = self._run(Q, self._subset(T, rows))
            # per target, the first row by (target, not converged, error): a converged one if any
            order = np.lexsort((err, ~ok, rows))
            first_row = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
            target = rows[first_row]
            better = ok[first_row] | (err[first_row] < best_err[target])
            t, r = target[better], first_row[better]
            best_q[t], best_err[t], best_pos[t], best_rot[t] = q_out[r], err[r], pos[r], rot[r]
            reached[t] |= ok[r]
            starts[pending] = used[pending]
            pending = pending[~reached[pending] & (used[pending] < budget)]
        return IkResult(reached, best_q, best_pos, best_rot, starts, skipped)

    def check_configuration(self, q: np.ndarray, yaw_rad: Any, points: np.ndarray) -> np.ndarray:
        """bool (N,): does q (N, n) place the panel at points (N, 3) with the wall pose of
        yaw (within the tolerances), inside the reduced limits, behind-wall spheres satisfied?"""
        q = np.asarray(q, dtype=np.float64).reshape(-1, self.kin.nq)
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (len(pts),))
        ok = np.isfinite(q).all(axis=1)
        qs = np.where(ok[:, None], q, 0.0)
        e, _, pos, rot, wall = self._errors(qs, self._targets(yaw, pts), need_jacobian=False)
        inside = np.all((qs >= self.lower - 1e-12) & (qs <= self.upper + 1e-12), axis=1)
        return ok & inside & (pos <= self.options.position_tolerance_m) & \
            (rot <= self.options.rotation_tolerance_rad) & (wall <= 1e-9)

    # ---- internals ---------------------------------------------------------------------

    def _may_reach(self, T: dict) -> np.ndarray:
        """False where an exact necessary condition fails (no IK needed): the wrist centre's
        distance from the shoulder outside what the elbow's (reduced) range allows, or a
        base-fixed collision sphere in front of the wall."""
        pts, n = T["p"], T["n"]
        ok = np.ones(len(pts), dtype=bool)
        bound = self.kin.reach_bound
        if bound is not None and self.options.use_reach_bound:
            r_min, r_max = self.distance_range
            wrist = pts - bound.wrist_to_tip_m * n
            r = np.linalg.norm(wrist - bound.shoulder_m, axis=1)
            ok &= (r <= r_max + 1e-7) & (r >= r_min - 1e-7)
        margin = self.options.behind_wall_margin_m
        if margin is not None and self.options.use_reach_bound:
            fixed = self.kin._sphere_joint == 0
            if fixed.any():
                c = self.kin._sphere_center[fixed]
                rad = self.kin._sphere_radius[fixed]
                ok &= np.all(np.einsum("ni,si->ns", n, c) + rad[None] <= T["d"][:, None] - margin + 1e-9, axis=1)
        return ok

    def _seed_array(self, seeds, N) -> tuple[np.ndarray, np.ndarray]:
        """Warm starts as (N, K, n) with the finite ones first, and their count per target."""
        nq = self.kin.nq
        if seeds is None:
            return np.zeros((N, 0, nq)), np.zeros(N, dtype=np.int64)
        S = np.asarray(seeds, dtype=np.float64)
        if S.ndim == 2:
            S = S[:, None, :]
        if S.ndim != 3 or S.shape[0] != N or S.shape[2] != nq:
            raise ValueError(f"seeds must have shape (N, {nq}) or (N, K, {nq}) with N = {N}, got {S.shape}")
        good = np.isfinite(S).all(axis=2)
        order = np.argsort(~good, axis=1, kind="stable")  # finite rows first
        S = np.take_along_axis(S, order[:, :, None], axis=1)
        return S, good.sum(axis=1)

    def _targets(self, yaw: np.ndarray, pts: np.ndarray) -> dict:
        """What the iterations compare against, computed once per batch of starts."""
        return self._pose_targets(panel_rotation(yaw), pts)

    def _pose_targets(self, R: np.ndarray, pts: np.ndarray) -> dict:
        n = np.ascontiguousarray(R[:, :, 2])
        T = {"p": pts, "n": n, "d": np.einsum("ni,ni->n", n, pts)}
        if self.options.roll_free:
            # basis of the plane perpendicular to n: rotation errors about n do not count
            b1 = _cross(n, np.broadcast_to([0.0, 0.0, 1.0], n.shape))
            norm = np.linalg.norm(b1, axis=1)
            b1 = np.where(norm[:, None] > 1e-6, b1 / np.maximum(norm, 1e-300)[:, None], [1.0, 0.0, 0.0])
            b1 = b1 - np.einsum("ni,ni->n", b1, n)[:, None] * n
            b1 /= np.linalg.norm(b1, axis=1)[:, None]
            T["B"] = np.stack([b1, _cross(n, b1)], axis=-1)
        else:
            T["Rt"] = R
        return T

    @staticmethod
    def _subset(T: dict, keep: np.ndarray) -> dict:
        return {key: value[keep] for key, value in T.items()}

    def _errors(self, Q, T, need_jacobian=True):
        """Weighted error e (M, m), Jacobian (M, m, n) or None, position and rotation errors,
        and the worst behind-wall violation (M,) (0 if none)."""
        o = self.options
        kin = self.kin
        if need_jacobian:
            R, p, J, frames = kin.fk_jacobian(Q)
        else:
            frames = kin.joint_frames(Q)
            X = kin._tip_pose(frames[0], frames[1])
            R, p, J = X[:, :3, :3], X[:, :3, 3], None
        n = T["n"]
        e_pos = T["p"] - p
        if o.roll_free:
            z = R[:, :, 2]
            axis = _cross(z, n)
            sin_a = np.sqrt(np.einsum("ni,ni->n", axis, axis))
            cos_a = np.einsum("ni,ni->n", z, n)
            angle = np.arctan2(sin_a, cos_a)
            # the rotation vector taking z to n (perpendicular to n); if z = -n, any such axis
            unit = np.where(sin_a[:, None] > 1e-12, axis / np.maximum(sin_a, 1e-300)[:, None], T["B"][:, :, 0])
            B = T["B"]
            e_rot = np.einsum("nij,ni->nj", B, unit * angle[:, None])
            rot = angle
            rows_rot = None if J is None else B.transpose(0, 2, 1) @ J[:, 3:]
        else:
            w = rotation_log(T["Rt"] @ R.transpose(0, 2, 1))  # base-frame rotation taking R to Rt
            e_rot = w
            rot = np.sqrt(np.einsum("ni,ni->n", w, w))
            rows_rot = None if J is None else J[:, 3:]
        pos = np.sqrt(np.einsum("ni,ni->n", e_pos, e_pos))
        e = np.concatenate([e_pos, o.rotation_weight_m * e_rot], axis=1)
        Jt = None if J is None else np.concatenate([J[:, :3], o.rotation_weight_m * rows_rot], axis=1)
        wall = np.zeros(len(Q))
        if o.behind_wall_margin_m is not None and kin.spheres:
            centers = kin.sphere_centers(frames)
            slack = (T["d"] - o.behind_wall_margin_m)[:, None] - np.einsum("ni,nsi->ns", n, centers) - kin.sphere_radii[None]
            wall = np.maximum(0.0, -slack).max(axis=1)
            if J is not None:
                # one-sided rows: active while violated or within 1 mm of it
                active = slack < 1e-3
                if active.any():
                    Jn = kin.sphere_normal_jacobian(frames, centers, n)  # (M, S, n)
                    # want n.c to change by `target`: back by the violation (and 10 um more),
                    # and not forward while within 1 mm of the margin; rows zero where inactive
                    target = np.where(active, np.minimum(slack, 0.0) - 1e-5 * (slack < 0.0), 0.0)
                    e = np.concatenate([e, target], axis=1)
                    Jt = np.concatenate([Jt, Jn * active[:, :, None]], axis=1)
        return e, Jt, pos, rot, wall

    def _run(self, Q, T):
        """LM iterations from starts Q (M, n) for targets T (M rows); returns the final q,
        converged, the error norm, position and rotation errors."""
        o = self.options
        M = len(Q)
        q_out = Q.copy()
        ok = np.zeros(M, dtype=bool)
        err_out = np.full(M, np.inf)
        pos_out = np.full(M, np.inf)
        rot_out = np.full(M, np.inf)
        live = np.arange(M)
        q = Q.copy()
        best = np.full(M, np.inf)
        stall = np.zeros(M, dtype=np.int64)
        lo, hi = self.lower, self.upper
        eye = np.eye(self.kin.nq)
        m_task = 5 if o.roll_free else 6
        for it in range(o.max_iterations + 1):
            if live.size == 0:
                break
            e, J, pos, rot, wall = self._errors(q, T)
            task = e[:, :m_task]
            norm = np.sqrt(np.einsum("nj,nj->n", task, task) + wall**2)
            done = (pos <= o.position_tolerance_m) & (rot <= o.rotation_tolerance_rad) & (wall <= 1e-9)
            improved = norm < 0.99 * best[live]
            best[live] = np.minimum(best[live], norm)
            stall[live] = np.where(improved, 0, stall[live] + 1)
            # a start that has not improved by 1 % in 15 iterations and is far off is stuck
            stuck = (stall[live] >= 15) & (norm > 1e-3)
            last = it == o.max_iterations
            finish = done | stuck | last
            if finish.any():
                idx = live[finish]
                q_out[idx], ok[idx] = q[finish], done[finish]
                err_out[idx], pos_out[idx], rot_out[idx] = norm[finish], pos[finish], rot[finish]
                keep = ~finish
                if not keep.any():
                    break
                live, q, e, J = live[keep], q[keep], e[keep], J[keep]
                T = self._subset(T, keep)
            self.iterations += live.size
            lam = 0.5 * np.einsum("nj,nj->n", e, e) + 1e-6
            dq = self._step(J, e, lam, eye)
            # freeze joints at a limit whose step points out, and solve again without them
            blocked = ((q <= lo + 1e-12) & (dq < 0)) | ((q >= hi - 1e-12) & (dq > 0))
            if blocked.any():
                rows = np.flatnonzero(blocked.any(axis=1))
                Jb = J[rows] * (~blocked[rows])[:, None, :]
                dq[rows] = self._step(Jb, e[rows], lam[rows], eye)
                dq[rows] *= ~blocked[rows]
            # no step longer than 0.5 rad in any joint (keeps far-off starts tame)
            biggest = np.abs(dq).max(axis=1)
            dq *= np.minimum(1.0, 0.5 / np.maximum(biggest, 1e-300))[:, None]
            q = np.clip(q + dq, lo, hi)
        return q_out, ok, err_out, pos_out, rot_out

    @staticmethod
    def _step(J, e, lam, eye):
        H = J.transpose(0, 2, 1) @ J + lam[:, None, None] * eye
        g = np.einsum("nji,nj->ni", J, e)
        return np.linalg.solve(H, g[:, :, None])[:, :, 0]


__all__ = ["ArmKinematics", "IkOptions", "IkResult", "KinematicsError", "LinkSphere", "PanelIk", "ReachBound",
           "default_urdf_path", "panel_rotation", "rotation_log", "wall_axes"]
