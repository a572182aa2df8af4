"""Touch intent: which wall or door the user is about to touch, and where the palm will land.

Inputs (vr_world, from the tracked user through X_VrWorldWorld): the head's position and gaze
direction (the HMD), the palm's position and velocity. Two cues, as in the authors' system
(the wall chosen by a ray from the head camera, the point from the palm) and in our scripted
stand-in (decision 20: gaze first, the palm's extrapolation when it disagrees):

- gaze: the head's ray cast through the scene; the first surface hit (walls, door leaves,
  mirrors and pillars all occlude) counts when it is a touchable face (a wall from either side,
  a door from its push side) within `reach_m` of the head horizontally and the eyes have rested
  on it for `gaze_dwell_s` (a sweep across the room does not name a wall);
- palm: when the palm moves toward a touchable face faster than `min_approach_speed_mps` and
  its straight-line extrapolation meets the face inside its extent (plus `aim_margin_m`) within
  `max_lookahead_s`, that face and point (a reach is a nearly straight minimum-jerk line).

Combination. Object: the palm's face when it would arrive within `palm_commit_s` (the hand is
going there, whatever the eyes do); else the gaze's face; else the palm's face at any lookahead;
else the current object is kept for `hold_s` and then dropped (NONE). Contact point: the gaze's
point on the chosen face, unless the palm is headed more than `gaze_agreement_m` from it (then
the palm's extrapolated point); with neither, the palm's orthogonal projection onto the face at
the palm's height (the authors' rule); clamped to the face's extent (doors: `leaf_margin_m`
inside both ends of the leaf). Latched once the palm is within `latch_distance_m` of the face (or
through it), so the board does not chase a pushing hand.

The gaze also names an `approach` face further out (`approach_m`): the wall the user walks
toward, which the redirection starts turning long before the hand can reach it.

Walking toward a wall (the tour's approach): when the avatar walks (faster than
`walk_min_speed_mps`) toward a touchable face (its walking direction, cast from the head, meets
the face within `approach_m`, at most `walk_max_angle_deg` off its normal) and the eyes rest on
the same face (the gaze's dwell), that face is the touch intent too, with cue `approach` and the
gaze's point: a person walks up to a wall they look at to touch it. The avatar is predicted to
stop `stand_off_m` before the face facing the point (`Intent.walk_VrWorld_m`, the walk still to
go, along the line to the point: the user steers toward it; set whenever the walk heads to the intent's face, whichever cue named it), so that the VR side can send the board where the face will stand then, seconds
before the hand can reach (a target of the face where it stands now would be far outside the
map). The agreement survives a glance elsewhere for `walk_hold_s` while the walk still heads to
the face. Gaze and palm cues, when they name a face, come first.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Mapping

import numpy as np

from hwall_py.vr.geometry import ray_circle, ray_segment
from hwall_py.vr.scene import Scene


class IntentKind(enum.IntEnum):
    NONE = 0  # the values of hwall/HapticTarget's kind
    WALL = 1
    DOOR = 2


@dataclasses.dataclass(frozen=True)
class IntentConfig:
    use_gaze: bool = True  # False: the palm-only baseline
    reach_m: float = 1.0  # gaze hits closer than this (horizontally, from the head) are touch candidates
    approach_m: float = 5.0  # gaze hits closer than this name the approach face (redirection)
    gaze_dwell_s: float = 0.2
    min_approach_speed_mps: float = 0.15
    max_lookahead_s: float = 1.5
    palm_commit_s: float = 0.4
    aim_margin_m: float = 0.05
    gaze_agreement_m: float = 0.10
    latch_distance_m: float = 0.02
    unlatch_distance_m: float = 0.06
    hold_s: float = 0.3
    leaf_margin_m: float = 0.10
    reach_speed_mps: float = 0.8  # for the time-to-contact estimate of a hand that is not moving yet
    # The walking cue (see the module docstring). stand_off_m is our assumption of where a person
    # stops to touch a wall at a comfortable arm's reach (the avatar, where the user stands, to the
    # face, horizontally); the avatar's
    # real stop corrects the board's goal by the difference once it stands.
    use_walk: bool = True
    walk_min_speed_mps: float = 0.3
    walk_max_angle_deg: float = 50.0
    walk_hold_s: float = 1.0
    stand_off_m: float = 0.45


@dataclasses.dataclass(frozen=True)
class Face:
    """A vertical face: segment a->b on the floor, [bottom, top] high, normal toward the user."""

    object_id: str
    kind: IntentKind  # NONE for untouchable
    a_m: np.ndarray
    b_m: np.ndarray
    bottom_m: float
    top_m: float
    normal: np.ndarray  # (2,) unit, toward the side the user is on

    @property
    def yaw_rad(self) -> float:
        """Yaw of the face's user-facing normal (vr_world)."""
        return math.atan2(float(self.normal[1]), float(self.normal[0]))


@dataclasses.dataclass(frozen=True)
class Intent:
    kind: IntentKind
    object_id: str | None = None
    face: Face | None = None
    p_VrWorldContact_m: np.ndarray | None = None
    cue: str = ""  # gaze | palm | projection | held | latched (where the point came from)
    time_to_contact_s: float = math.nan
    approach: Face | None = None  # the face the gaze names within approach_m (may be the touch's)
    approach_point_m: np.ndarray | None = None
    # While the avatar walks toward the face (the walking cue on it, whatever named it): its walk
    # still to go, along the line from the avatar to the point, until the avatar is stand_off_m
    # from the face's plane (vr_world, (2,)). None otherwise.
    walk_VrWorld_m: np.ndarray | None = None


def _faces(scene: Scene, door_angles_rad: Mapping[str, float], viewer_xy: np.ndarray) -> list[Face]:
    """Every face of the scene as seen from viewer_xy (touchable walls, doors from their push side;
    untouchable sides and mirrors with kind NONE)."""
    faces = []

    def toward_viewer(a, b):
        e = b - a
        n = np.array([-e[1], e[0]]) / float(np.hypot(*e))
        return n if float(n @ (viewer_xy - a)) >= 0.0 else -n

    for w in scene.walls:
        faces.append(Face(w.id, IntentKind.WALL, w.a_m, w.b_m, 0.0, w.height_m, toward_viewer(w.a_m, w.b_m)))
    for m in scene.mirrors:
        faces.append(Face(m.id, IntentKind.NONE, m.a_m, m.b_m, m.bottom_m, m.top_m, toward_viewer(m.a_m, m.b_m)))
    for d in scene.doors:
        angle = float(door_angles_rad.get(d.id, 0.0))
        a, b = d.hinge_m, d.leaf_end_m(angle)
        n = d.push_normal(angle)
        kind = IntentKind.DOOR if float(n @ (viewer_xy - a)) >= 0.0 else IntentKind.NONE
        faces.append(Face(d.id, kind, a, b, 0.0, d.height_m, n if kind == IntentKind.DOOR else -n))
    return faces


def cast_gaze(scene: Scene, faces: list[Face], p_head, gaze) -> tuple[Face | None, np.ndarray | None, float]:
    """The first face the head's ray meets (pillars occlude and return None), its 3-D hit point and
    distance; (None, None, inf) when nothing is hit."""
    p_head = np.asarray(p_head, dtype=np.float64)
    g = np.asarray(gaze, dtype=np.float64)
    if float(np.hypot(g[0], g[1])) < 1e-6:
        return None, None, math.inf
    g = g / float(np.linalg.norm(g))
    best_t, best = math.inf, None
    for f in faces:
        t = ray_segment(p_head, g, f.a_m, f.b_m)
        if t is None or t >= best_t:
            continue
        z = p_head[2] + t * g[2]
        if f.bottom_m <= z <= f.top_m:
            best_t, best = t, f
    for pil in scene.pillars:
        t = ray_circle(p_head, g, pil.center_m, pil.radius_m)
        if t is not None and t < best_t and p_head[2] + t * g[2] <= pil.height_m:
            best_t, best = t, None
    if best is None:
        return None, None, math.inf
    return best, p_head + best_t * g, best_t


def _extent(face: Face, p, margin_m: float) -> bool:
    """p (3,) within the face's horizontal extent and height, widened by margin_m."""
    L = float(np.hypot(*(face.b_m - face.a_m)))
    s = float((np.asarray(p)[:2] - face.a_m) @ ((face.b_m - face.a_m) / L))
    return -margin_m <= s <= L + margin_m and face.bottom_m - margin_m <= p[2] <= face.top_m + margin_m


def clamp_to_face(face: Face, p, leaf_margin_m: float) -> np.ndarray:
    """p projected onto the face's plane and clamped to its extent (a door's leaf: leaf_margin_m
    inside both ends)."""
    p = np.asarray(p, dtype=np.float64)
    L = float(np.hypot(*(face.b_m - face.a_m)))
    e = (face.b_m - face.a_m) / L
    margin = min(leaf_margin_m, 0.5 * L) if face.kind == IntentKind.DOOR else 0.0
    s = min(L - margin, max(margin, float((p[:2] - face.a_m) @ e)))
    xy = face.a_m + s * e
    return np.array([xy[0], xy[1], min(face.top_m, max(face.bottom_m, float(p[2])))])


def _distance_to_plane(face: Face, p) -> float:
    return float(face.normal @ (np.asarray(p)[:2] - face.a_m))


class TouchIntent:
    """Stateful intent estimator (gaze dwell, latch, hold); call update() at the tracking rate."""

    def __init__(self, scene: Scene, config: IntentConfig = IntentConfig()):
        self.scene = scene
        self.config = config
        self._gaze_id: str | None = None
        self._gaze_since_s = -math.inf
        self._current: Intent = Intent(IntentKind.NONE)
        self._last_named_s = -math.inf
        self._latched = False
        self._walk_id: str | None = None  # the face walked toward and looked at
        self._walk_agreed_s = -math.inf  # when gaze and walk last agreed on it
        self._walk_point: np.ndarray | None = None  # the gaze's point then

    @property
    def current(self) -> Intent:
        return self._current

    def update(self, t_s: float, p_head, gaze, p_palm, v_palm, door_angles_rad: Mapping[str, float] = {},
               v_avatar_xy=None, p_avatar_xy=None) -> Intent:
        """One estimate; every vector in vr_world (3,). gaze None or zero: no gaze (palm only).
        v_avatar_xy, p_avatar_xy: the avatar's velocity and position in vr_world ((2,); None: no
        walking cue; the position defaults to the head's)."""
        cfg = self.config
        p_head = np.asarray(p_head, dtype=np.float64)
        p_palm = np.asarray(p_palm, dtype=np.float64)
        v_palm = np.asarray(v_palm, dtype=np.float64)
        faces = _faces(self.scene, door_angles_rad, p_head[:2])
        by_id = {f.object_id: f for f in faces}

        # Gaze.
        gaze_face = gaze_point = approach = approach_point = None
        if cfg.use_gaze and gaze is not None:
            hit, point, _ = cast_gaze(self.scene, faces, p_head, gaze)
            if hit is not None and hit.kind != IntentKind.NONE:
                horizontal = float(np.hypot(*(point[:2] - p_head[:2])))
                if horizontal <= cfg.approach_m:
                    approach, approach_point = hit, point
                if hit.object_id != self._gaze_id:
                    self._gaze_id, self._gaze_since_s = hit.object_id, t_s
                if horizontal <= cfg.reach_m and t_s - self._gaze_since_s >= cfg.gaze_dwell_s:
                    gaze_face, gaze_point = hit, point
            else:
                self._gaze_id = None

        # Walking toward a face the eyes rest on.
        walk_face, walk_into, walk_dist = self._walk_cue(t_s, faces, p_head, v_avatar_xy, approach, approach_point,
                                                         p_head[:2] if p_avatar_xy is None else p_avatar_xy)

        # Palm.
        palm_face = palm_point = None
        palm_ttc = math.inf
        for f in faces:
            if f.kind == IntentKind.NONE:
                continue
            dist = _distance_to_plane(f, p_palm)
            speed = -float(f.normal @ v_palm[:2])
            if dist < 0.0 or speed <= cfg.min_approach_speed_mps:
                continue
            ttc = dist / speed
            if ttc > cfg.max_lookahead_s or ttc >= palm_ttc:
                continue
            q = p_palm + v_palm * ttc
            if _extent(f, q, cfg.aim_margin_m):
                palm_face, palm_point, palm_ttc = f, q, ttc

        # The object.
        face = None
        if palm_face is not None and palm_ttc <= cfg.palm_commit_s:
            face = palm_face
        elif gaze_face is not None:
            face = gaze_face
        elif palm_face is not None:
            face = palm_face
        elif walk_face is not None:
            face = walk_face
        cur = self._current
        if face is None and cur.kind != IntentKind.NONE and cur.object_id in by_id:
            if self._latched or t_s - self._last_named_s <= cfg.hold_s:
                face = by_id[cur.object_id]
        if face is None or face.kind == IntentKind.NONE:
            self._latched = False
            self._current = Intent(IntentKind.NONE, approach=approach, approach_point_m=approach_point)
            return self._current
        if face is gaze_face or face is palm_face or face is walk_face:
            self._last_named_s = t_s
        same = cur.kind != IntentKind.NONE and cur.object_id == face.object_id

        # The point.
        dist = _distance_to_plane(face, p_palm)
        if same and self._latched and dist < cfg.unlatch_distance_m:
            point, cue = cur.p_VrWorldContact_m, "latched"
        else:
            self._latched = False
            if face is gaze_face and not (palm_face is face and
                                          float(np.linalg.norm(palm_point - gaze_point)) > cfg.gaze_agreement_m):
                point, cue = gaze_point, "gaze"
            elif face is palm_face:
                point, cue = palm_point, "palm"
            elif face is walk_face:
                point, cue = self._walk_point, "approach"
            elif same and cur.p_VrWorldContact_m is not None:
                point, cue = cur.p_VrWorldContact_m, "held"
            else:
                point, cue = p_palm, "projection"
            point = clamp_to_face(face, point, cfg.leaf_margin_m)
            if dist <= cfg.latch_distance_m:
                self._latched = True
                cue = "latched"
        ttc = palm_ttc if face is palm_face else max(0.0, dist) / cfg.reach_speed_mps
        walk = None
        if walk_face is not None and face.object_id == walk_face.object_id:
            # Still walking toward the face, whichever cue named it: it will stand nearer.
            # The user steers toward the point: the rest of the walk is along the line to it, until
            # the head is stand_off_m from the face's plane.
            speed = float(np.hypot(*v_avatar_xy))
            to = np.asarray(point, dtype=np.float64)[:2] - (p_head[:2] if p_avatar_xy is None else
                                                             np.asarray(p_avatar_xy, dtype=np.float64)[:2])
            u = to / max(1e-9, float(np.hypot(*to)))
            into = max(-float(face.normal @ u), math.cos(math.radians(cfg.walk_max_angle_deg)))
            remaining = max(0.0, walk_dist - cfg.stand_off_m) / into
            walk = remaining * u
            if cue == "approach":
                ttc = remaining / speed + cfg.stand_off_m / cfg.reach_speed_mps
        self._current = Intent(face.kind, face.object_id, face, point, cue, ttc, approach or face,
                               approach_point if approach is not None else point, walk)
        return self._current

    def _walk_cue(self, t_s, faces, p_head, v_avatar_xy, approach, approach_point, p_avatar_xy):
        """The face walked toward while the eyes rest on it (see the module docstring): (face,
        cos of the walk's angle to its normal, the avatar's distance to its plane), or (None, 0, 0)."""
        cfg = self.config
        none = (None, 0.0, 0.0)
        if not cfg.use_walk or v_avatar_xy is None:
            self._walk_id = None
            return none
        v = np.asarray(v_avatar_xy, dtype=np.float64)[:2]
        speed = float(np.hypot(*v))
        if speed < cfg.walk_min_speed_mps:
            self._walk_id = None
            return none
        u = v / speed
        hit, point, _ = cast_gaze(self.scene, faces, p_head, [u[0], u[1], 0.0])
        if hit is None or hit.kind == IntentKind.NONE or float(np.hypot(*(point[:2] - p_head[:2]))) > cfg.approach_m:
            self._walk_id = None
            return none
        into = -float(hit.normal @ u)
        if into < math.cos(math.radians(cfg.walk_max_angle_deg)):
            self._walk_id = None
            return none
        looked = (approach is not None and approach.object_id == hit.object_id and self._gaze_id == hit.object_id
                  and t_s - self._gaze_since_s >= cfg.gaze_dwell_s)
        if looked:
            self._walk_id, self._walk_agreed_s = hit.object_id, t_s
            self._walk_point = clamp_to_face(hit, approach_point, cfg.leaf_margin_m)
        elif self._walk_id != hit.object_id or t_s - self._walk_agreed_s > cfg.walk_hold_s:
            self._walk_id = None
            return none
        return hit, into, float(hit.normal @ (np.asarray(p_avatar_xy, dtype=np.float64)[:2] - hit.a_m))
