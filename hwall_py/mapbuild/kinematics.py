"""The arm as the map builder sees it: a serial chain from the map's base frame to the panel.

`ArmModel.from_urdf(path, base_frame, panel_frame)` loads the chain base -> panel into the
runtime's KDL model (`hwall_py._core.RobotModel`, the `RobotModel` of
cpp/core/include/hwall/model/robot_model.hpp: urdfdom + KDL, the same model the controller
runs on), and offers

- `fk_batch(Q)`: the panel pose in the base frame for many configurations at once (rows of
  Q), with the joint axes and points and the collision-sphere centres (seeding, screening,
  the Gauss-Newton Jacobians and the check of every IPOPT answer use it). It is KDL's
  forward kinematics, one C++ loop over the batch (`RobotModel.chain_kinematics_batch`);
- `casadi_panel_pose()`: the same pose as CasADi SX expressions of q, from adam-robotics
  (the builder's IPOPT problems need symbolic expressions with exact derivatives, which KDL
  does not give; adam is what the solver uses);
- the quantities the builder derives from the model: the joint limits (KDL's, from the
  URDF), the collision spheres (from the links' collision shapes, which a KDL chain does
  not hold: read with urdfdom through `_core.urdf_geometry`), the wrist centre in the panel
  frame if the last three axes meet in a point, the shoulder point if the first axes do,
  and the reach bounds of the wrist about the shoulder (the "ring"), all computed from
  KDL's frames and axes.

Two kinematics of one chain, on purpose: adam's (in the IPOPT problems) and KDL's (in
everything else, and in the check of every IPOPT answer). They share no code, so a stored
interval end is re-checked by kinematics independent of the solver's (docs/map_builder.md);
`hwall map check` uses a third, Pinocchio. The builder has no URDF parser or forward
kinematics of its own.

Frames: everything returned is in `base_frame` (for the rig: iiwa_link_0, 0.84 m above the
URDF root `world`); the panel's z axis is the board's outward normal.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from typing import Sequence

import numpy as np

from hwall_py import _core

MIN_ARM_JOINTS = 6  # = RobotModel::kMinJoints: a board with an exact position and normal


class ModelError(ValueError):
    """The URDF cannot serve as the arm of a map (the message names the problem and the fix)."""


@dataclasses.dataclass(frozen=True)
class CollisionSphere:
    """A sphere in a link frame that bounds part of the link's collision geometry (a URDF
    sphere, or a sphere at each end of a cylinder's axis with the cylinder's radius: the
    two spheres' convex hull holds the cylinder, so keeping both behind a plane keeps it)."""

    link: str
    center_link_m: np.ndarray
    radius_m: float


def _collision_spheres(link_name: str, shapes: list[dict], source: str) -> list[CollisionSphere]:
    """Spheres bounding the link's collision shapes (see CollisionSphere). A box is bounded
    by its circumscribed sphere; a mesh is refused (bounding it by its scale alone would make
    the map wrong)."""
    spheres = []
    for shape in shapes:
        X = np.asarray(shape["X_LinkShape"], dtype=float)
        kind = shape["shape"]
        if kind == "sphere":
            spheres.append(CollisionSphere(link_name, X[:3, 3].copy(), float(shape["radius_m"])))
        elif kind == "cylinder":
            r, length = float(shape["radius_m"]), float(shape["length_m"])
            for sign in (-1.0, 1.0):
                spheres.append(CollisionSphere(link_name, X[:3, 3] + sign * 0.5 * length * X[:3, 2], r))
        elif kind == "box":
            spheres.append(CollisionSphere(link_name, X[:3, 3].copy(), 0.5 * float(np.linalg.norm(shape["size_m"]))))
        else:
            raise ModelError(
                f"URDF '{source}': link '{link_name}' has a {kind} collision shape; keep-behind-the-wall "
                f"needs spheres, cylinders or boxes (give the arm links primitive collision shapes)"
            )
    return spheres


def _load_kdl(urdf_path: str, base_frame: str, panel_frame: str):
    """The runtime's KDL model of the chain; its errors with the builder's option names."""
    try:
        return _core.RobotModel(urdf_path, base_frame, panel_frame)
    except FileNotFoundError:
        raise ModelError(f"URDF '{urdf_path}' does not exist (give the rig's URDF with --urdf)") from None
    except ValueError as error:
        message = str(error)
        for frame, role, option in ((base_frame, "base frame", "--base-frame"), (panel_frame, "panel frame", "--panel-frame")):
            if f"frame '{frame}' is not a link" in message:
                message += f" (it was given as the {role}: pass the right name with {option})"
                break
        raise ModelError(message) from None


@dataclasses.dataclass(frozen=True)
class RingBound:
    """Exact necessary condition from the arm's structure: the wrist centre w lies at distance
    r_min_m .. r_max_m from the fixed shoulder point (both in the base frame). w is the panel
    origin plus R_BasePanel @ wrist_in_panel_m; with the board's roll free only the part
    along the normal is known, so the ring widens by the off-axis part (off_axis_m)."""

    shoulder_m: np.ndarray
    wrist_in_panel_m: np.ndarray
    r_min_m: float
    r_max_m: float

    @property
    def off_axis_m(self) -> float:
        return float(np.hypot(self.wrist_in_panel_m[0], self.wrist_in_panel_m[1]))


class ArmModel:
    """The serial chain base_frame -> panel_frame of a URDF (see the module docstring)."""

    def __init__(self, urdf_path: str, text: str, base_frame: str, panel_frame: str):
        self.urdf_path = urdf_path
        self.urdf_sha256 = hashlib.sha256(text.encode("utf-8")).hexdigest()
        self.base_frame = base_frame
        self.panel_frame = panel_frame
        self.kdl = _load_kdl(urdf_path, base_frame, panel_frame)
        try:
            geometry = _core.urdf_geometry(urdf_path)
        except (OSError, ValueError) as error:
            raise ModelError(str(error)) from None
        self.robot_name = geometry["robot_name"] or "robot"
        self.link_shapes: dict[str, list[dict]] = dict(geometry["links"])
        # Frames on the chain: the base, then every link (segment) up to the panel.
        self.frame_names = list(self.kdl.frame_names)
        self.joint_names = list(self.kdl.joint_names)
        self.joint_types = list(self.kdl.joint_types)
        self.is_prismatic = np.array([t == "prismatic" for t in self.joint_types])
        lower, upper = np.array(self.kdl.lower_limits_rad), np.array(self.kdl.upper_limits_rad)
        for name, lo, hi in zip(self.joint_names, lower, upper):
            if not lo < hi:
                raise ModelError(f"URDF '{urdf_path}': joint '{name}': lower limit {lo!r} is not below upper limit {hi!r}")
        # Continuous joints (KDL: infinite limits): one full turn is all there is.
        self.lower_rad = np.where(np.isfinite(lower), lower, -math.pi)
        self.upper_rad = np.where(np.isfinite(upper), upper, math.pi)
        # Frame index of each moving joint's segment: joint i moves every frame from there on.
        self._link_of_joint = list(self.kdl.joint_frame_indices)
        # The arm's links: the base and every link up to the one the last moving joint moves.
        # The tool and board beyond it sit behind the board's front face (the board is what
        # the user touches), so keep-behind-the-wall does not apply to them.
        self.arm_links = self.frame_names[: self._link_of_joint[-1] + 1]
        self.collision_spheres = []
        for name in self.arm_links:
            self.collision_spheres += _collision_spheres(name, self.link_shapes.get(name, []), urdf_path)
        self._link_of_sphere = [self.frame_names.index(s.link) for s in self.collision_spheres]
        self._sphere_frames = np.array(self._link_of_sphere, dtype=np.int32)
        self._sphere_centers = np.array([s.center_link_m for s in self.collision_spheres], dtype=float).reshape(-1, 3)
        self._casadi = None

    @classmethod
    def from_urdf(cls, path: str | os.PathLike, base_frame: str = "iiwa_link_0", panel_frame: str = "panel") -> "ArmModel":
        p = os.fspath(path)
        try:
            with open(p, encoding="utf-8") as f:
                text = f.read()
        except FileNotFoundError:
            raise ModelError(f"URDF '{p}' does not exist (give the rig's URDF with --urdf)") from None
        except (OSError, UnicodeDecodeError) as error:
            raise ModelError(f"URDF '{p}' cannot be read: {error}") from None
        return cls(p, text, base_frame, panel_frame)

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def limits(self, margin_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits shrunk by margin_rad on each side (prismatic joints: unchanged)."""
        m = np.where(self.is_prismatic, 0.0, float(margin_rad))
        lo, hi = self.lower_rad + m, self.upper_rad - m
        bad = np.flatnonzero(lo >= hi)
        if bad.size:
            j = int(bad[0])
            raise ModelError(
                f"joint '{self.joint_names[j]}' has range {math.degrees(self.lower_rad[j]):.1f} .. "
                f"{math.degrees(self.upper_rad[j]):.1f} deg; a joint margin of {math.degrees(margin_rad):.2f} deg on "
                f"each side leaves nothing (choose a smaller margin)"
            )
        return lo, hi

    # ---- KDL kinematics --------------------------------------------------------------------

    def fk_batch(self, Q: np.ndarray, *, with_axes: bool = False, with_spheres: bool = False):
        """Panel pose for each row of Q (N, dof): R (N, 3, 3), p (N, 3) in the base frame.
        with_axes: also the joint axes and points (N, dof, 3) each (for Jacobians);
        with_spheres: also the collision-sphere centres (N, n_spheres, 3). KDL's forward
        kinematics (RobotModel.chain_kinematics_batch)."""
        Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
        spheres = with_spheres and self._sphere_frames.size > 0
        R, p, axes, points, centers = self.kdl.chain_kinematics_batch(
            Q, with_axes, self._sphere_frames if spheres else None, self._sphere_centers if spheres else None)
        out = [R, p]
        if with_axes:
            out += [axes, points]
        if with_spheres:
            out.append(centers if spheres else np.zeros((Q.shape[0], 0, 3)))
        return tuple(out)

    def fk(self, q: Sequence[float]) -> np.ndarray:
        """X_BasePanel (4x4) for one configuration."""
        R, p = self.fk_batch(np.asarray(q, dtype=float)[None, :])
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R[0], p[0]
        return X

    # ---- CasADi kinematics (adam) ----------------------------------------------------------

    def casadi_panel_pose(self):
        """(q, R, p, sphere_centers): q an SX symbol (dof,), R (3x3) and p (3x1) the panel pose
        in the base frame, sphere_centers a list of 3x1 SX (one per collision sphere), all from
        adam-robotics' forward kinematics (rooted at the URDF's root, divided by the constant
        pose of the base frame)."""
        if self._casadi is None:
            import casadi as cs
            from adam.casadi import KinDynComputations

            kin = KinDynComputations(self.urdf_path, self.joint_names)
            q = cs.SX.sym("q", self.dof)
            eye = cs.DM.eye(4)
            X_root_base = kin.forward_kinematics_fun(self.base_frame)(eye, q)
            # The base must not move with the arm's joints (it is the root of the chain).
            X_base_root = _inverse_sx(X_root_base)
            X_base_panel = X_base_root @ kin.forward_kinematics_fun(self.panel_frame)(eye, q)
            centers = []
            link_cache = {}
            for sphere in self.collision_spheres:
                if sphere.link not in link_cache:
                    link_cache[sphere.link] = X_base_root @ kin.forward_kinematics_fun(sphere.link)(eye, q)
                X = link_cache[sphere.link]
                centers.append(X[:3, :3] @ cs.DM(sphere.center_link_m) + X[:3, 3])
            self._casadi = (q, X_base_panel[:3, :3], X_base_panel[:3, 3], centers)
        return self._casadi

    # ---- structure: wrist, shoulder, ring ---------------------------------------------------

    def _axes_at(self, q: np.ndarray):
        R, p, axes, points = self.fk_batch(q[None, :], with_axes=True)
        return R[0], p[0], axes[0], points[0]

    def ring_bound(self, margin_rad: float = 0.0) -> RingBound | None:
        """The ring of the module docstring if the arm has a spherical wrist (last three axes
        meet in one point) and a shoulder point (the first two axes meet, the third passes
        through it or is the elbow) on revolute joints; None otherwise. Checked on a few
        configurations, so a near miss of the axes (> 1e-7 m) means no ring."""
        if self.dof < MIN_ARM_JOINTS or np.any(self.is_prismatic):
            return None
        rng = np.random.default_rng(12345)
        lo, hi = self.limits(0.0)
        configs = [np.zeros(self.dof)] + [rng.uniform(lo, hi) for _ in range(4)]
        wrist_panel = None
        shoulder = None
        n_shoulder = None
        for q in configs:
            R, p, axes, points = self._axes_at(q)
            w = _meet_point(axes[-3:], points[-3:])
            if w is None:
                return None
            w_panel = R.T @ (w - p)
            if wrist_panel is None:
                wrist_panel = w_panel
            elif np.linalg.norm(w_panel - wrist_panel) > 1e-7:
                return None
            # Shoulder: the longest run of leading axes through one point (at least 2).
            for k in (3, 2):
                c = _meet_point(axes[:k], points[:k])
                if c is not None:
                    break
            if c is None:
                return None
            if shoulder is None:
                shoulder, n_shoulder = c, k
            elif np.linalg.norm(c - shoulder) > 1e-7 or k != n_shoulder:
                return None
        # |w - c| depends only on the joints between the shoulder and the wrist.
        middle = list(range(n_shoulder, self.dof - 3))
        if len(middle) != 1:
            return None  # e.g. a 6-joint arm with an offset elbow: no 1-D ring; a looser bound is used
        lo, hi = self.limits(margin_rad)
        jm = middle[0]

        def radius(values: np.ndarray) -> np.ndarray:
            Q = np.zeros((values.size, self.dof))
            Q[:, jm] = values
            R, p = self.fk_batch(Q)
            w = p + np.einsum("nij,j->ni", R, wrist_panel)
            return np.linalg.norm(w - shoulder, axis=1)

        # r(q) of the one middle joint: extremes at the limits or at interior stationary
        # points, found on a dense grid and refined by golden section to ~1e-12 rad.
        grid = np.linspace(lo[jm], hi[jm], 4001)
        r = radius(grid)
        extremes = []
        for pick, sign in ((np.argmin, 1.0), (np.argmax, -1.0)):
            i = int(pick(r))
            a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
            for _ in range(80):
                m1, m2 = b - 0.618034 * (b - a), a + 0.618034 * (b - a)
                f1, f2 = sign * radius(np.array([m1, m2]))
                if f1 < f2:
                    b = m2
                else:
                    a = m1
            candidates = radius(np.array([0.5 * (a + b), lo[jm], hi[jm], grid[i]]))
            extremes.append(float(candidates.min() if sign > 0 else candidates.max()))
        # A hair of padding for rounding: the ring must never exclude a reachable point.
        pad = 1e-9
        return RingBound(shoulder, wrist_panel, max(extremes[0] - pad, 0.0), extremes[1] + pad)

    def base_turn_sign(self) -> float | None:
        """+1 (-1) if the first joint is revolute about the base frame's +z (-z) axis through
        its origin: turning it by a turns the whole arm, and the panel, by +a (-a) about z.
        None otherwise."""
        if self.joint_types[0] != "revolute":  # KDL: revolute or continuous
            return None
        _, _, axes, points = self._axes_at(np.zeros(self.dof))
        a, o = axes[0], points[0]
        if np.linalg.norm(a[:2]) > 1e-12 or np.linalg.norm(o[:2]) > 1e-12:
            return None
        return float(np.sign(a[2]))

    def reach_bound_m(self) -> tuple[np.ndarray, float]:
        """(centre, radius) of a ball in the base frame holding every panel position: centred on
        the first joint's point, radius the sum of the distances between consecutive joint
        points and the panel (prismatic joints add their stroke). Loose but always valid."""
        _, p0, _, points = self._axes_at(np.zeros(self.dof))
        radius = 0.0
        previous = points[0]
        for point in list(points[1:]) + [p0]:
            radius += float(np.linalg.norm(point - previous))
            previous = point
        for j in np.flatnonzero(self.is_prismatic):
            radius += max(abs(self.lower_rad[j]), abs(self.upper_rad[j]))
        return points[0], radius


def _meet_point(axes: np.ndarray, points: np.ndarray, tol: float = 1e-7) -> np.ndarray | None:
    """The point where all the lines (points[i] + t axes[i]) meet, or None. Parallel lines
    meet only if they coincide (then the point is taken from the non-parallel ones)."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for a, c in zip(axes, points):
        P = np.eye(3) - np.outer(a, a)
        A += P
        b += P @ c
    if np.linalg.matrix_rank(A, tol=1e-9) < 3:
        return None  # all collinear: no unique point
    x = np.linalg.solve(A, b)
    for a, c in zip(axes, points):
        v = x - c
        if np.linalg.norm(v - a * (a @ v)) > tol:
            return None
    return x


def _inverse_sx(X):
    import casadi as cs

    R = X[:3, :3]
    p = X[:3, 3]
    out = cs.SX.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out
