"""Planar geometry of the VR side: poses (x, y, yaw), segments, rays and circles on the floor.

Everything here is in one frame given by the caller (vr_world or the room); the z axis is up
and every wall is vertical, so the building's geometry is 2-D plus heights.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def wrap_angle(a_rad: float) -> float:
    """a in (-pi, pi]."""
    w = math.fmod(a_rad + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


@dataclasses.dataclass(frozen=True)
class Pose2:
    """A planar pose: position (m) and yaw (rad) of a frame B in a frame A (X_AB)."""

    x_m: float
    y_m: float
    yaw_rad: float

    def compose(self, other: "Pose2") -> "Pose2":
        """X_AC = X_AB * X_BC (self is X_AB, other X_BC)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return Pose2(
            self.x_m + c * other.x_m - s * other.y_m,
            self.y_m + s * other.x_m + c * other.y_m,
            wrap_angle(self.yaw_rad + other.yaw_rad),
        )

    def inverse(self) -> "Pose2":
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return Pose2(-(c * self.x_m + s * self.y_m), -(-s * self.x_m + c * self.y_m), wrap_angle(-self.yaw_rad))

    def apply(self, p) -> np.ndarray:
        """p_A = X_AB p_B for points (2,), (3,), (N, 2) or (N, 3): z passes through unchanged."""
        p = np.asarray(p, dtype=np.float64)
        out = p.copy()
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        out[..., 0] = self.x_m + c * p[..., 0] - s * p[..., 1]
        out[..., 1] = self.y_m + s * p[..., 0] + c * p[..., 1]
        return out

    def rotate_vector(self, v) -> np.ndarray:
        v = np.asarray(v, dtype=np.float64)
        out = v.copy()
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        out[..., 0] = c * v[..., 0] - s * v[..., 1]
        out[..., 1] = s * v[..., 0] + c * v[..., 1]
        return out

    def turned_about(self, pivot_xy, delta_rad: float) -> "Pose2":
        """This pose rotated by delta_rad about the vertical axis through pivot_xy (same frame A)."""
        px, py = float(pivot_xy[0]), float(pivot_xy[1])
        c, s = math.cos(delta_rad), math.sin(delta_rad)
        dx, dy = self.x_m - px, self.y_m - py
        return Pose2(px + c * dx - s * dy, py + s * dx + c * dy, wrap_angle(self.yaw_rad + delta_rad))


def closest_point_on_segment(p, a, b) -> tuple[np.ndarray, float]:
    """The point of segment ab nearest to p (2-D) and its parameter u in [0, 1]."""
    p, a, b = (np.asarray(v, dtype=np.float64)[:2] for v in (p, a, b))
    ab = b - a
    L2 = float(ab @ ab)
    u = 0.0 if L2 == 0.0 else min(1.0, max(0.0, float((p - a) @ ab) / L2))
    return a + u * ab, u


def distance_to_segment(p, a, b) -> float:
    q, _ = closest_point_on_segment(p, a, b)
    return float(np.hypot(*(np.asarray(p, dtype=np.float64)[:2] - q)))


def ray_segment(origin, direction, a, b) -> float | None:
    """Distance t >= 0 along the horizontal ray origin + t * direction (direction's xy, need not be
    unit; t is in its units) to segment ab, or None when the ray misses it."""
    o = np.asarray(origin, dtype=np.float64)[:2]
    d = np.asarray(direction, dtype=np.float64)[:2]
    a = np.asarray(a, dtype=np.float64)[:2]
    e = np.asarray(b, dtype=np.float64)[:2] - a
    den = d[0] * e[1] - d[1] * e[0]
    if abs(den) < 1e-12:
        return None
    w = a - o
    t = (w[0] * e[1] - w[1] * e[0]) / den
    u = (w[0] * d[1] - w[1] * d[0]) / den
    if t < 0.0 or u < 0.0 or u > 1.0:
        return None
    return float(t)


def ray_circle(origin, direction, center, radius: float) -> float | None:
    """First t >= 0 where the horizontal ray enters the circle (0 if it starts inside), or None."""
    o = np.asarray(origin, dtype=np.float64)[:2]
    d = np.asarray(direction, dtype=np.float64)[:2]
    c = np.asarray(center, dtype=np.float64)[:2]
    f = o - c
    A = float(d @ d)
    if A == 0.0:
        return None
    B = 2.0 * float(f @ d)
    C = float(f @ f) - radius * radius
    if C <= 0.0:
        return 0.0
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return None
    t = (-B - math.sqrt(disc)) / (2.0 * A)
    return float(t) if t >= 0.0 else None


def segments_intersect(a, b, c, d) -> bool:
    """Do the closed segments ab and cd meet?"""

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    a, b, c, d = (np.asarray(v, dtype=np.float64)[:2] for v in (a, b, c, d))
    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    if (o1 * o2 < 0.0) and (o3 * o4 < 0.0):
        return True
    for o, p, q, r in ((o1, a, b, c), (o2, a, b, d), (o3, c, d, a), (o4, c, d, b)):
        if abs(o) < 1e-12 and min(p[0], q[0]) - 1e-12 <= r[0] <= max(p[0], q[0]) + 1e-12 and \
                min(p[1], q[1]) - 1e-12 <= r[1] <= max(p[1], q[1]) + 1e-12:
            return True
    return False


def convex_polygons_overlap(P: np.ndarray, Q: np.ndarray, tol_m: float = 1e-9) -> bool:
    """Separating-axis test of two convex polygons (K, 2): True when their interiors overlap by
    more than tol_m along every axis (touching edges do not count)."""
    for poly in (P, Q):
        n = len(poly)
        for i in range(n):
            e = poly[(i + 1) % n] - poly[i]
            axis = np.array([-e[1], e[0]])
            norm = float(np.hypot(*axis))
            if norm == 0.0:
                continue
            axis /= norm
            pp, qq = P @ axis, Q @ axis
            if pp.max() <= qq.min() + tol_m or qq.max() <= pp.min() + tol_m:
                return False
    return True
