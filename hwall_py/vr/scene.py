"""The virtual building (scenes/*.yaml): its schema, written once, and its loader.

A scene is 2-D geometry on the floor of the `vr_world` frame (z up, floor z = 0) plus heights:

- walls: touchable vertical segments `from_m` -> `to_m` of `height_m` (either face);
- doors: revolving doors, touchable from their push side only: a leaf of `width_m` from the
  hinge `hinge_m`, closed along `closed_toward_deg` (the direction hinge -> free edge), opening
  `opens` (ccw or cw, seen from above) up to `opening_limit_deg`, rendered by the arm with
  spring `stiffness_n_per_m` and `damping_n_s_per_m` (f = k dx, the paper's eq. 2);
- mirrors: untouchable flat panels (segments with a bottom and top height), and pillars
  (untouchable circles): decoration, but they block walking and the gaze;
- avatar_start: where the avatar stands at the start (x_m, y_m, yaw_deg; yaw 0 = facing +x).

The format is documented in docs/vr.md; `load_scene` refuses unknown keys, missing keys,
zero-length walls, doors whose swept areas overlap, duplicate ids and non-finite numbers with a
SceneError naming the file, the key and the fix.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np

from hwall_py.vr.geometry import Pose2, convex_polygons_overlap
from hwall_py.vr.yaml_file import read_yaml

FRAME = "vr_world"
MIN_WALL_LENGTH_M = 0.01
DOOR_ARC_STEPS = 12  # the swept sector as a polygon of this many arc pieces (overlap test)


class SceneError(ValueError):
    """A bad scene file: the message names the file, the key, the problem and the fix."""


@dataclasses.dataclass(frozen=True)
class Wall:
    id: str
    a_m: np.ndarray  # (2,) vr_world
    b_m: np.ndarray
    height_m: float

    @property
    def length_m(self) -> float:
        return float(np.hypot(*(self.b_m - self.a_m)))


@dataclasses.dataclass(frozen=True)
class Door:
    id: str
    hinge_m: np.ndarray  # (2,) vr_world
    closed_toward_rad: float  # direction hinge -> free edge when shut
    width_m: float
    height_m: float
    opens_sign: int  # +1: the leaf turns counter-clockwise (seen from above) as it opens; -1 clockwise
    opening_limit_rad: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float

    def leaf_direction(self, angle_rad: float) -> np.ndarray:
        a = self.closed_toward_rad + self.opens_sign * angle_rad
        return np.array([math.cos(a), math.sin(a)])

    def leaf_end_m(self, angle_rad: float) -> np.ndarray:
        """The free edge of the leaf opened by angle_rad (>= 0)."""
        return self.hinge_m + self.width_m * self.leaf_direction(angle_rad)

    def push_normal(self, angle_rad: float) -> np.ndarray:
        """Unit normal of the leaf's push face (toward the user who pushes it open)."""
        u = self.leaf_direction(angle_rad)
        perp = np.array([-u[1], u[0]])  # where the free edge goes when the angle grows ccw
        return -self.opens_sign * perp

    def swept_polygon(self) -> np.ndarray:
        """The area the leaf sweeps from shut to its opening limit: a convex polygon (K, 2)."""
        angles = np.linspace(0.0, self.opening_limit_rad, DOOR_ARC_STEPS + 1)
        return np.vstack([self.hinge_m] + [self.leaf_end_m(a) for a in angles])


@dataclasses.dataclass(frozen=True)
class Mirror:
    id: str
    a_m: np.ndarray
    b_m: np.ndarray
    bottom_m: float
    top_m: float


@dataclasses.dataclass(frozen=True)
class Pillar:
    id: str
    center_m: np.ndarray
    radius_m: float
    height_m: float


@dataclasses.dataclass(frozen=True)
class Scene:
    name: str
    source: str
    avatar_start: Pose2  # X_VrWorldAvatar at the start
    walls: tuple[Wall, ...]
    doors: tuple[Door, ...]
    mirrors: tuple[Mirror, ...]
    pillars: tuple[Pillar, ...]

    def touchable(self) -> list[Wall | Door]:
        return [*self.walls, *self.doors]

    def by_id(self, object_id: str):
        for o in (*self.walls, *self.doors, *self.mirrors, *self.pillars):
            if o.id == object_id:
                return o
        raise KeyError(f"scene {self.name!r} has no object {object_id!r}")


# ---- the schema: every key of every entry, its type and meaning (docs/vr.md repeats it for readers) ----

# (key, kind, required, doc); kinds: "str", "num", "pos" (> 0), "nonneg", "xy", "enum:a|b"
_TOP = (
    ("name", "str", False, "the scene's name (default: the file's stem)"),
    ("frame", "enum:vr_world", False, "must be vr_world: every coordinate is in the virtual building's frame"),
    ("avatar_start", "start", True, "{x_m, y_m, yaw_deg}: the avatar's start pose"),
    ("walls", "list", False, "touchable walls"),
    ("doors", "list", False, "revolving doors"),
    ("mirrors", "list", False, "untouchable mirrors"),
    ("pillars", "list", False, "untouchable pillars"),
)
_START = (
    ("x_m", "num", True, ""),
    ("y_m", "num", True, ""),
    ("yaw_deg", "num", True, "0 = facing +x"),
)
_WALL = (
    ("id", "str", True, ""),
    ("from_m", "xy", True, "[x, y] of one end"),
    ("to_m", "xy", True, "[x, y] of the other end"),
    ("height_m", "pos", True, "top of the wall above the floor"),
)
_DOOR = (
    ("id", "str", True, ""),
    ("hinge_m", "xy", True, "[x, y] of the hinge axis"),
    ("closed_toward_deg", "num", True, "direction hinge -> free edge when shut"),
    ("width_m", "pos", True, "leaf width"),
    ("height_m", "pos", True, "leaf height"),
    ("opens", "enum:ccw|cw", True, "the leaf's turn as it opens, seen from above"),
    ("opening_limit_deg", "pos", True, "the stop, (0, 180]"),
    ("stiffness_n_per_m", "pos", True, "k of f = k dx"),
    ("damping_n_s_per_m", "nonneg", True, "b"),
)
_MIRROR = (
    ("id", "str", True, ""),
    ("from_m", "xy", True, ""),
    ("to_m", "xy", True, ""),
    ("bottom_m", "nonneg", True, ""),
    ("top_m", "pos", True, ""),
)
_PILLAR = (
    ("id", "str", True, ""),
    ("center_m", "xy", True, ""),
    ("radius_m", "pos", True, ""),
    ("height_m", "pos", True, ""),
)
_LISTS = {"walls": _WALL, "doors": _DOOR, "mirrors": _MIRROR, "pillars": _PILLAR}


def schema() -> dict[str, tuple]:
    """The scene schema (for docs and tools): section -> ((key, kind, required, doc), ...)."""
    return {"top": _TOP, "avatar_start": _START, **_LISTS}


class _Reader:
    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, problem: str, fix: str) -> SceneError:
        return SceneError(f"{self.source}: {where}: {problem}; {fix}")

    def mapping(self, value: Any, where: str, fields: tuple) -> dict:
        if not isinstance(value, dict):
            raise self.fail(where, f"expected a mapping, got {type(value).__name__}",
                            "write it as {key: value, ...} with keys " + ", ".join(f[0] for f in fields))
        known = {f[0] for f in fields}
        for key in value:
            if key not in known:
                raise self.fail(f"{where}.{key}", f"unknown key {key!r}",
                                f"remove it or use one of: {', '.join(sorted(known))} (docs/vr.md)")
        out = {}
        for key, kind, required, doc in fields:
            if key not in value:
                if required:
                    raise self.fail(f"{where}.{key}", "missing", f"add {key}: ({doc or kind})")
                continue
            out[key] = self.value(value[key], f"{where}.{key}", kind)
        return out

    def value(self, v: Any, where: str, kind: str) -> Any:
        if kind == "str":
            if not isinstance(v, (str, int)) or isinstance(v, bool) or str(v) == "":
                raise self.fail(where, f"expected a non-empty name, got {v!r}", "give a string")
            return str(v)
        if kind.startswith("enum:"):
            allowed = kind[5:].split("|")
            if v not in allowed:
                raise self.fail(where, f"{v!r} is not allowed", f"use one of {allowed}")
            return v
        if kind in ("num", "pos", "nonneg"):
            x = self.number(v, where)
            if kind == "pos" and not x > 0.0:
                raise self.fail(where, f"must be > 0, got {x}", "give a positive value")
            if kind == "nonneg" and not x >= 0.0:
                raise self.fail(where, f"must be >= 0, got {x}", "give a value >= 0")
            return x
        if kind == "xy":
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise self.fail(where, f"expected [x, y] in metres, got {v!r}", "give two numbers")
            return np.array([self.number(c, where) for c in v])
        if kind == "list":
            if v is None:
                return []
            if not isinstance(v, list):
                raise self.fail(where, f"expected a list, got {type(v).__name__}", "write it as a YAML list (- {...})")
            return v
        if kind == "start":
            return v
        raise AssertionError(kind)

    def number(self, v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise self.fail(where, f"expected a finite number, got {v!r}", "write a plain number (no quotes)")
        return float(v)


def parse_scene(data: Any, source: str = "<scene>") -> Scene:
    """A Scene from parsed YAML (a dict); raises SceneError."""
    r = _Reader(source)
    top = r.mapping(data, "scene", _TOP)
    start = r.mapping(top["avatar_start"], "avatar_start", _START)
    name = top.get("name") or os.path.splitext(os.path.basename(source))[0]

    entries: dict[str, list[dict]] = {}
    seen: dict[str, str] = {}
    for section, fields in _LISTS.items():
        entries[section] = []
        for i, item in enumerate(r.value(top.get(section), section, "list") if section in top else []):
            where = f"{section}[{i}]"
            e = r.mapping(item, where, fields)
            if e["id"] in seen:
                raise r.fail(f"{where}.id", f"id {e['id']!r} is used twice (also {seen[e['id']]})",
                             "give every wall, door, mirror and pillar its own id")
            seen[e["id"]] = where
            e["_where"] = where
            entries[section].append(e)

    walls = []
    for e in entries["walls"]:
        w = Wall(e["id"], e["from_m"], e["to_m"], e["height_m"])
        if w.length_m < MIN_WALL_LENGTH_M:
            raise r.fail(f"{e['_where']} ({w.id})", f"zero-length wall: from_m and to_m are {w.length_m:.4f} m apart",
                         f"move to_m at least {MIN_WALL_LENGTH_M} m from from_m, or delete the wall")
        walls.append(w)
    mirrors = []
    for e in entries["mirrors"]:
        m = Mirror(e["id"], e["from_m"], e["to_m"], e["bottom_m"], e["top_m"])
        if float(np.hypot(*(m.b_m - m.a_m))) < MIN_WALL_LENGTH_M:
            raise r.fail(f"{e['_where']} ({m.id})", "zero-length mirror", "move to_m away from from_m")
        if not m.top_m > m.bottom_m:
            raise r.fail(f"{e['_where']}.top_m ({m.id})", f"top_m {m.top_m} is not above bottom_m {m.bottom_m}",
                         "make top_m > bottom_m")
        mirrors.append(m)
    doors = []
    for e in entries["doors"]:
        limit_deg = e["opening_limit_deg"]
        if limit_deg > 180.0:
            raise r.fail(f"{e['_where']}.opening_limit_deg ({e['id']})", f"{limit_deg} deg is past 180",
                         "give the door's stop in (0, 180] deg")
        doors.append(Door(e["id"], e["hinge_m"], math.radians(e["closed_toward_deg"]), e["width_m"], e["height_m"],
                          1 if e["opens"] == "ccw" else -1, math.radians(limit_deg), e["stiffness_n_per_m"],
                          e["damping_n_s_per_m"]))
    for i in range(len(doors)):
        for j in range(i + 1, len(doors)):
            if convex_polygons_overlap(doors[i].swept_polygon(), doors[j].swept_polygon(), tol_m=1e-6):
                raise r.fail(f"{entries['doors'][j]['_where']} ({doors[j].id})",
                             f"doors {doors[i].id!r} and {doors[j].id!r} overlap: their leaves sweep the same floor",
                             "move a hinge, shorten a leaf (width_m) or lower an opening_limit_deg")
    pillars = [Pillar(e["id"], e["center_m"], e["radius_m"], e["height_m"]) for e in entries["pillars"]]
    if not walls and not doors:
        raise r.fail("walls", "the scene has nothing to touch", "add at least one wall or door")
    return Scene(name, source, Pose2(start["x_m"], start["y_m"], math.radians(start["yaw_deg"])),
                 tuple(walls), tuple(doors), tuple(mirrors), tuple(pillars))


def load_scene(path: str | os.PathLike) -> Scene:
    """Reads and validates scenes/*.yaml; raises SceneError (also for a missing file or bad YAML)."""
    return parse_scene(read_yaml(path, "scene", "scenes", SceneError), os.fspath(path))


def shipped_scene_path(name: str) -> str:
    """Path of a scene shipped in scenes/ (gym, corridor, test)."""
    return os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "scenes",
                        f"{name}.yaml")
