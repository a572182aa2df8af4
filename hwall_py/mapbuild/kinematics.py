"""The arm as the map builder sees it: a serial chain from the map's base frame to the panel.

`ArmModel.from_urdf(path, base_frame, panel_frame)` reads the URDF (plain XML, so that a bad
file gets an error naming the problem), finds the chain base -> panel, and offers

- `casadi_panel_pose()`: the panel pose in the base frame as CasADi SX expressions of q,
  from adam-robotics (the builder's optimisation problems use these);
- `fk_batch(Q)`: the same pose for many configurations at once in numpy (rows of Q), with
  the joint axes and the collision-sphere centres (seeding, screening and tests use it);
- the quantities the builder derives from the model: the joint limits, the wrist centre in
  the panel frame if the last three axes meet in a point, the shoulder point if the first
  axes do, and the reach bounds of the wrist about the shoulder (the "ring").

Frames: everything returned is in `base_frame` (for the rig: iiwa_link_0, 0.84 m above the
URDF root `world`); the panel's z axis is the board's outward normal.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import xml.etree.ElementTree as ET
from typing import Sequence

import numpy as np

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
MIN_ARM_JOINTS = 6


class ModelError(ValueError):
    """The URDF cannot serve as the arm of a map (the message names the problem and the fix)."""


# ---- small rotation helpers ------------------------------------------------------------------


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def homogeneous(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


# ---- URDF reading ----------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    T_parent_joint: np.ndarray  # 4x4, the joint frame (= child link frame at q = 0) in the parent link
    axis: np.ndarray  # unit axis in the joint frame
    lower: float
    upper: float


@dataclasses.dataclass(frozen=True)
class CollisionSphere:
    """A sphere in a link frame that bounds part of the link's collision geometry (a URDF
    sphere, or a sphere at each end of a cylinder's axis with the cylinder's radius: the
    two spheres' convex hull holds the cylinder, so keeping both behind a plane keeps it)."""

    link: str
    center_link_m: np.ndarray
    radius_m: float


def _floats(text: str | None, count: int, what: str, default: Sequence[float]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise ModelError(f"{what}: {text!r} is not {count} numbers") from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise ModelError(f"{what}: {text!r} is not {count} finite numbers")
    return values


def _origin(element: ET.Element | None, what: str) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = _floats(element.get("xyz"), 3, f"{what} origin xyz", (0.0, 0.0, 0.0))
    rpy = _floats(element.get("rpy"), 3, f"{what} origin rpy", (0.0, 0.0, 0.0))
    return homogeneous(rpy_matrix(rpy), xyz)


def _parse_urdf(text: str, source: str):
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise ModelError(f"URDF '{source}' is not valid XML: {error}") from None
    if root.tag != "robot":
        raise ModelError(f"URDF '{source}': the root element is <{root.tag}>, not <robot>")
    robot_name = root.get("name") or "robot"
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError(f"URDF '{source}': a <link> has no name")
        links[name] = link
    joints = {}
    for joint in root.findall("joint"):
        name = joint.get("name") or ""
        jtype = joint.get("type") or ""
        parent = joint.find("parent")
        child = joint.find("child")
        if not name or parent is None or child is None:
            raise ModelError(f"URDF '{source}': joint {name!r} lacks a name, <parent> or <child>")
        what = f"URDF '{source}': joint '{name}'"
        axis = _floats(joint.find("axis").get("xyz") if joint.find("axis") is not None else None, 3,
                       f"{what} axis", (1.0, 0.0, 0.0))
        if jtype in MOVABLE_TYPES:
            norm = float(np.linalg.norm(axis))
            if norm < 1e-12:
                raise ModelError(f"{what}: the axis is zero")
            axis = axis / norm
        lower, upper = -math.inf, math.inf
        if jtype in ("revolute", "prismatic"):
            limit = joint.find("limit")
            if limit is None or limit.get("lower") is None or limit.get("upper") is None:
                raise ModelError(f"{what} ({jtype}) has no <limit lower upper>; the map needs joint limits")
            lower = float(_floats(limit.get("lower"), 1, f"{what} lower limit", (0.0,))[0])
            upper = float(_floats(limit.get("upper"), 1, f"{what} upper limit", (0.0,))[0])
            if not lower < upper:
                raise ModelError(f"{what}: lower limit {lower!r} is not below upper limit {upper!r}")
        joints[name] = UrdfJoint(name, jtype, parent.get("link") or "", child.get("link") or "",
                                 _origin(joint.find("origin"), what), axis, lower, upper)
    return robot_name, links, joints


def _collision_spheres(link_name: str, link: ET.Element, source: str) -> list[CollisionSphere]:
    """Spheres bounding the link's <collision> shapes (see CollisionSphere). Boxes and meshes
    are bounded by their circumscribed sphere (a mesh by its scale only if no better is
    known: refused, since the map would then be wrong)."""
    spheres = []
    for collision in link.findall("collision"):
        T = _origin(collision.find("origin"), f"URDF '{source}': link '{link_name}' collision")
        geometry = collision.find("geometry")
        if geometry is None or len(geometry) == 0:
            continue
        shape = geometry[0]
        if shape.tag == "sphere":
            spheres.append(CollisionSphere(link_name, T[:3, 3].copy(), float(shape.get("radius"))))
        elif shape.tag == "cylinder":
            r, length = float(shape.get("radius")), float(shape.get("length"))
            for sign in (-1.0, 1.0):
                spheres.append(CollisionSphere(link_name, T[:3, 3] + sign * 0.5 * length * T[:3, 2], r))
        elif shape.tag == "box":
            size = _floats(shape.get("size"), 3, f"link '{link_name}' box size", (0, 0, 0))
            spheres.append(CollisionSphere(link_name, T[:3, 3].copy(), 0.5 * float(np.linalg.norm(size))))
        else:
            raise ModelError(
                f"URDF '{source}': link '{link_name}' has a <{shape.tag}> collision shape; keep-behind-the-wall "
                f"needs spheres, cylinders or boxes (give the arm links primitive collision shapes)"
            )
    return spheres


# ---- the arm ---------------------------------------------------------------------------------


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
        self.urdf_text = text
        self.urdf_sha256 = hashlib.sha256(text.encode("utf-8")).hexdigest()
        self.base_frame = base_frame
        self.panel_frame = panel_frame
        robot_name, links, joints = _parse_urdf(text, urdf_path)
        self.robot_name = robot_name
        for frame, role in ((base_frame, "base frame"), (panel_frame, "panel frame")):
            if frame not in links:
                known = ", ".join(sorted(links)[:16]) + (", ..." if len(links) > 16 else "")
                raise ModelError(
                    f"URDF '{urdf_path}' has no link named '{frame}' (the {role}); its links are {known}; "
                    f"pass the right name (--base-frame / --panel-frame)"
                )
        by_child = {}
        for joint in joints.values():
            if joint.child in by_child:
                raise ModelError(f"URDF '{urdf_path}': link '{joint.child}' has two parent joints")
            by_child[joint.child] = joint
        # Walk up from the panel to the base.
        chain: list[UrdfJoint] = []
        link = panel_frame
        seen = set()
        while link != base_frame:
            if link in seen or link not in by_child:
                raise ModelError(
                    f"URDF '{urdf_path}': the panel frame '{panel_frame}' does not hang below the base frame "
                    f"'{base_frame}' (no chain of joints leads from the base to the panel)"
                )
            seen.add(link)
            joint = by_child[link]
            chain.append(joint)
            link = joint.parent
        chain.reverse()
        self.chain = chain
        self.joints = [j for j in chain if j.type in MOVABLE_TYPES]
        unsupported = [j for j in chain if j.type not in MOVABLE_TYPES + ("fixed",)]
        if unsupported:
            raise ModelError(
                f"URDF '{urdf_path}': joint '{unsupported[0].name}' between base and panel is of type "
                f"'{unsupported[0].type}'; only revolute, continuous, prismatic and fixed joints are supported"
            )
        if len(self.joints) < MIN_ARM_JOINTS:
            raise ModelError(
                f"URDF '{urdf_path}': the chain '{base_frame}' -> '{panel_frame}' has {len(self.joints)} movable "
                f"joints; placing a board with an exact position and normal needs at least {MIN_ARM_JOINTS}"
            )
        self.joint_names = [j.name for j in self.joints]
        self.lower_rad = np.array([j.lower for j in self.joints])
        self.upper_rad = np.array([j.upper for j in self.joints])
        # Continuous joints: one full turn is all there is.
        self.lower_rad = np.where(np.isfinite(self.lower_rad), self.lower_rad, -math.pi)
        self.upper_rad = np.where(np.isfinite(self.upper_rad), self.upper_rad, math.pi)
        self.is_prismatic = np.array([j.type == "prismatic" for j in self.joints])
        # The arm's links: the base and every link up to the child of the last movable joint.
        # The tool and board beyond it sit behind the board's front face (the board is what
        # the user touches), so keep-behind-the-wall does not apply to them.
        chain_links = [base_frame] + [j.child for j in chain]
        last_movable = max(i for i, j in enumerate(chain) if j.type in MOVABLE_TYPES)
        self.arm_links = chain_links[: last_movable + 2]
        self.collision_spheres = []
        for name in self.arm_links:
            self.collision_spheres += _collision_spheres(name, links[name], urdf_path)
        self._link_of_sphere = [chain_links.index(s.link) for s in self.collision_spheres]
        # Index in chain_links of each movable joint's child: joint i moves every link from there on.
        self._link_of_joint = [ci + 1 for ci, j in enumerate(chain) if j.type in MOVABLE_TYPES]
        self._casadi = None

    @classmethod
    def from_urdf(cls, path: str | os.PathLike, base_frame: str = "iiwa_link_0", panel_frame: str = "panel") -> "ArmModel":
        p = os.fspath(path)
        try:
            with open(p, encoding="utf-8") as f:
                text = f.read()
        except FileNotFoundError:
            raise ModelError(f"URDF '{p}' does not exist") from None
        except (OSError, UnicodeDecodeError) as error:
            raise ModelError(f"URDF '{p}' cannot be read: {error}") from None
        return cls(p, text, base_frame, panel_frame)

    @property
    def dof(self) -> int:
        return len(self.joints)

    def limits(self, margin_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits shrunk by margin_rad on each side (prismatic joints: unchanged)."""
        m = np.where(self.is_prismatic, 0.0, float(margin_rad))
        lo, hi = self.lower_rad + m, self.upper_rad - m
        bad = np.flatnonzero(lo >= hi)
        if bad.size:
            j = self.joints[int(bad[0])]
            raise ModelError(
                f"joint '{j.name}' has range {math.degrees(j.lower):.1f} .. {math.degrees(j.upper):.1f} deg; a joint "
                f"margin of {math.degrees(margin_rad):.2f} deg on each side leaves nothing (choose a smaller margin)"
            )
        return lo, hi

    # ---- numpy kinematics ------------------------------------------------------------------

    def _plan(self):
        """Per chain joint: (offset or None, rotation or None, kind, axis, [axis]x), computed once."""
        if getattr(self, "_fk_plan", None) is None:
            plan = []
            for joint in self.chain:
                T = joint.T_parent_joint
                offset = T[:3, 3].copy() if np.any(T[:3, 3] != 0.0) else None
                rotation = T[:3, :3].copy() if not np.allclose(T[:3, :3], np.eye(3), rtol=0.0, atol=0.0) else None
                kind = "fixed"
                if joint.type == "prismatic":
                    kind = "prismatic"
                elif joint.type in MOVABLE_TYPES:
                    kind = "z" if np.array_equal(joint.axis, [0.0, 0.0, 1.0]) else "revolute"
                plan.append((offset, rotation, kind, joint.axis.copy(), skew(joint.axis)))
            self._fk_plan = plan
        return self._fk_plan

    def fk_batch(self, Q: np.ndarray, *, with_axes: bool = False, with_spheres: bool = False):
        """Panel pose for each row of Q (N, dof): R (N, 3, 3), p (N, 3) in the base frame.
        with_axes: also the joint axes and points (N, dof, 3) each (for Jacobians);
        with_spheres: also the collision-sphere centres (N, n_spheres, 3)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        n = Q.shape[0]
        R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        p = np.zeros((n, 3))
        axes = np.zeros((n, self.dof, 3)) if with_axes else None
        points = np.zeros((n, self.dof, 3)) if with_axes else None
        link_poses = [(R, p)] if with_spheres else None
        jq = 0
        # Stacks of 3x3 products are done as one (3N x 3) @ (3 x 3) product: numpy's batched
        # matmul on tiny matrices is ten times slower.
        for offset, rotation, kind, a, K in self._plan():
            if offset is not None:
                p = p + _rows_times(R, offset)
            if rotation is not None:
                R = _stack_times(R, rotation)
            if kind != "fixed":
                if kind == "z":
                    Ra = R[:, :, 2].copy()
                else:
                    Ra = _rows_times(R, a)
                if with_axes:
                    axes[:, jq] = Ra
                    points[:, jq] = p
                if kind == "prismatic":
                    p = p + Ra * Q[:, jq : jq + 1]
                elif kind == "z":
                    # R Rz(q): columns x' = c x + s y, y' = -s x + c y, z' = z.
                    c = np.cos(Q[:, jq])[:, None]
                    s = np.sin(Q[:, jq])[:, None]
                    x, y = R[:, :, 0], R[:, :, 1]
                    R_new = np.empty_like(R)
                    R_new[:, :, 0] = c * x + s * y
                    R_new[:, :, 1] = c * y - s * x
                    R_new[:, :, 2] = R[:, :, 2]
                    R = R_new
                else:
                    sin_q = np.sin(Q[:, jq])[:, None, None]
                    cos_q = np.cos(Q[:, jq])[:, None, None]
                    # R Rot(a, q) = cos q R + sin q (R [a]x) + (1 - cos q) (R a) a^T
                    R = cos_q * R + sin_q * _stack_times(R, K) + (1.0 - cos_q) * (Ra[:, :, None] * a[None, None, :])
                jq += 1
            if with_spheres:
                link_poses.append((R, p))
        out = [R, p]
        if with_axes:
            out += [axes, points]
        if with_spheres:
            centers = np.zeros((n, len(self.collision_spheres), 3))
            for m, (sphere, li) in enumerate(zip(self.collision_spheres, self._link_of_sphere)):
                R_l, p_l = link_poses[li]
                centers[:, m] = p_l + _rows_times(R_l, sphere.center_link_m)
            out.append(centers)
        return tuple(out)

    def fk(self, q: Sequence[float]) -> np.ndarray:
        """X_BasePanel (4x4) for one configuration."""
        R, p = self.fk_batch(np.asarray(q, dtype=float)[None, :])
        return homogeneous(R[0], p[0])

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
        if self.dof < 6 or np.any(self.is_prismatic):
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
        first = self.joints[0]
        if first.type not in ("revolute", "continuous"):
            return None
        if self.chain.index(first) != 0 and any(j.type != "fixed" for j in self.chain[: self.chain.index(first)]):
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
        for j, joint in enumerate(self.joints):
            if joint.type == "prismatic":
                radius += max(abs(joint.lower), abs(joint.upper))
        return points[0], radius


def _stack_times(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """R[n] @ M for a stack R (N, 3, 3) and one M (3, 3)."""
    return (R.reshape(-1, 3) @ M).reshape(R.shape)


def _rows_times(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R[n] @ v for a stack R (N, 3, 3) and one v (3,)."""
    return (R.reshape(-1, 3) @ v).reshape(R.shape[0], 3)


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
