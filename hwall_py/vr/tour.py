"""A virtual user's tour (tours/*.yaml): its goals in vr_world, the schema written once, and the
loader. The virtual user (hwall_py/vr/virtual_user.py) walks the avatar to each goal with the
joystick, looks at the point, reaches, pushes (a wall) or pushes open (a door), lets go.

    scene: gym                    # the scene's name (scenes/gym.yaml); checked against the VR side's
    reaction_s: 0.25              # optional: how late the user sees the display (its reaction delay)
    reach_s: 0.8                  # optional: the reach's duration (0.4-1.0 s, a human reach)
    stop_m: 0.45                  # optional: the avatar stops this far from the face (0.3-0.6 m)
    touches:
      - {object: east, at_m: [10.0, 3.0, 1.25], push_N: 15, hold_s: 0.5, square_up: false}
      - {object: door_north, at_m: [0.0, 6.0, 1.2], push_N: 12, sweep_deg: 20}

Each touch: `object` a touchable wall or door of the scene, `at_m` the point to touch (vr_world,
within 5 cm of the object's face, between 0.8 and 1.7 m high), `push_N` how hard (0-60 N);
walls: `hold_s` how long the push holds (0.1-3 s); doors: `sweep_deg` how far the hand swings the
door open (5-60 deg, the door's own opening sense) over `door_s` (default 3 s); `square_up`
(default false): once stopped, the user turns the avatar to face the face squarely. A bad tour
raises TourError naming the file, the key, the problem and the fix.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np

from hwall_py.vr.geometry import closest_point_on_segment
from hwall_py.vr.scene import Door, Scene
from hwall_py.vr.yaml_file import read_yaml

FACE_TOLERANCE_M = 0.05


class TourError(ValueError):
    """A bad tour file: the message names the file, the key, the problem and the fix."""


@dataclasses.dataclass(frozen=True)
class Touch:
    object_id: str
    is_door: bool
    p_VrWorld_m: np.ndarray  # (3,)
    push_N: float
    hold_s: float = 0.5
    sweep_rad: float = 0.0
    door_s: float = 3.0
    square_up: bool = False


@dataclasses.dataclass(frozen=True)
class Tour:
    source: str
    scene_name: str
    reaction_s: float
    reach_s: float
    stop_m: float
    touches: tuple[Touch, ...]


# key -> (required, kind, (lo, hi) or None, doc)
_TOP = {
    "scene": (True, "str", None, "the scene's name"),
    "reaction_s": (False, "num", (0.05, 1.0), "the user's reaction delay, s"),
    "reach_s": (False, "num", (0.4, 1.0), "a reach's duration, s"),
    "stop_m": (False, "num", (0.3, 0.6), "where the avatar stops before the face, m"),
    "touches": (True, "list", None, "a list of touches"),
}
_TOUCH = {
    "object": (True, "str", None, "a wall or door id of the scene"),
    "at_m": (True, "xyz", None, "[x, y, z] in vr_world"),
    "push_N": (True, "num", (0.0, 60.0), "the push, N"),
    "hold_s": (False, "num", (0.1, 3.0), "walls: how long the push holds, s"),
    "sweep_deg": (False, "num", (5.0, 60.0), "doors: how far the hand swings the door, deg"),
    "door_s": (False, "num", (1.0, 6.0), "doors: the swing's duration, s"),
    "square_up": (False, "bool", None, "face the face squarely once stopped"),
}


def _fail(source: str, where: str, problem: str, fix: str) -> TourError:
    return TourError(f"{source}: {where}: {problem}; {fix}")


def _fields(source: str, value: Any, where: str, schema: dict) -> dict:
    if not isinstance(value, dict):
        raise _fail(source, where, f"expected a mapping, got {type(value).__name__}",
                    "write it as {key: value, ...} with keys " + ", ".join(schema))
    for key in value:
        if key not in schema:
            raise _fail(source, f"{where}.{key}", f"unknown key {key!r}",
                        f"remove it or use one of: {', '.join(sorted(schema))} (hwall_py/vr/tour.py)")
    out = {}
    for key, (required, kind, bounds, doc) in schema.items():
        if key not in value:
            if required:
                raise _fail(source, f"{where}.{key}", "missing", f"add {key}: ({doc})")
            continue
        v, at = value[key], f"{where}.{key}"
        if kind == "str":
            if not isinstance(v, str) or not v:
                raise _fail(source, at, f"expected a name, got {v!r}", "give a string")
        elif kind == "bool":
            if not isinstance(v, bool):
                raise _fail(source, at, f"expected true or false, got {v!r}", "write true or false")
        elif kind == "list":
            if not isinstance(v, list) or not v:
                raise _fail(source, at, "expected a non-empty list", "write it as a YAML list (- {...})")
        elif kind == "xyz":
            if not isinstance(v, (list, tuple)) or len(v) != 3 or any(
                    isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c) for c in v):
                raise _fail(source, at, f"expected [x, y, z] in metres, got {v!r}", "give three finite numbers")
            v = np.array([float(c) for c in v])
        else:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                raise _fail(source, at, f"expected a finite number, got {v!r}", "write a plain number")
            v = float(v)
            if bounds is not None and not bounds[0] <= v <= bounds[1]:
                raise _fail(source, at, f"{v:g} is outside [{bounds[0]:g}, {bounds[1]:g}]", f"give {doc} in that range")
        out[key] = v
    return out


def parse_tour(data: Any, scene: Scene, source: str = "<tour>") -> Tour:
    """A Tour from parsed YAML, checked against the scene; raises TourError."""
    top = _fields(source, data, "tour", _TOP)
    if top["scene"] != scene.name:
        raise _fail(source, "tour.scene", f"the tour is for scene {top['scene']!r}, the VR side runs {scene.name!r}",
                    "run the tour in its scene (session.launch scene:=...) or fix the name")
    touchable = {o.id: o for o in scene.touchable()}
    touches = []
    for i, item in enumerate(top["touches"]):
        where = f"touches[{i}]"
        t = _fields(source, item, where, _TOUCH)
        obj = touchable.get(t["object"])
        if obj is None:
            raise _fail(source, f"{where}.object", f"{t['object']!r} is no wall or door of scene {scene.name!r}",
                        "use one of: " + ", ".join(sorted(touchable)))
        p = t["at_m"]
        is_door = isinstance(obj, Door)
        a, b = (obj.hinge_m, obj.leaf_end_m(0.0)) if is_door else (obj.a_m, obj.b_m)
        q, _ = closest_point_on_segment(p[:2], a, b)
        if float(np.hypot(*(p[:2] - q))) > FACE_TOLERANCE_M:
            raise _fail(source, f"{where}.at_m", f"({p[0]:g}, {p[1]:g}) is {float(np.hypot(*(p[:2] - q))):.2f} m "
                        f"from {obj.id}'s face", f"give a point within {FACE_TOLERANCE_M} m of it")
        if not 0.8 <= p[2] <= 1.7:
            raise _fail(source, f"{where}.at_m", f"height {p[2]:g} m is outside 0.8-1.7 m (a standing reach)",
                        "give a height in that range")
        if is_door and "sweep_deg" not in t:
            raise _fail(source, f"{where}.sweep_deg", "missing for a door", "add sweep_deg: (how far to push it open)")
        if not is_door and ("sweep_deg" in t or "door_s" in t):
            raise _fail(source, f"{where}", "sweep_deg/door_s are for doors", f"remove them ({obj.id} is a wall)")
        touches.append(Touch(obj.id, is_door, p, t["push_N"], t.get("hold_s", 0.5),
                             math.radians(t.get("sweep_deg", 0.0)), t.get("door_s", 3.0), t.get("square_up", False)))
    return Tour(source, top["scene"], top.get("reaction_s", 0.25), top.get("reach_s", 0.8), top.get("stop_m", 0.45),
                tuple(touches))


def load_tour(path: str | os.PathLike, scene: Scene) -> Tour:
    return parse_tour(read_yaml(path, "tour", "tours", TourError), scene, os.fspath(path))
