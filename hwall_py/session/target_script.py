"""A timed list of haptic targets for the real robot (robot.launch targets:=script).

The simulated session's scripted targets (hwall_target_source_node) follow the simulator's
true palm and gaze; a real arm has no truth. This script is what a bring-up needs instead: walls
and doors at fixed places of the base frame (iiwa_link_0), each active from start_s to end_s
after the node's start, NONE in between. The controller moves the board to each one (at the
speeds of its motion/* parameters) and holds it there for a hand to touch.

File format (YAML; sessions/robot_bringup.yaml is the example):

    name: bringup
    targets:
      - {id: 1, kind: wall, contact_m: [0.80, 0.0, 0.50], yaw_deg: 0, start_s: 3, end_s: 18}
      - {id: 2, kind: door, contact_m: [0.80, 0.0, 0.50], yaw_deg: 0, start_s: 20, end_s: 40,
         hinge_m: [0.80, -0.35, 0.50], width_m: 0.5, stiffness_N_per_m: 200, damping_Ns_per_m: 30}

contact_m is the board's touch point (the panel's centre), yaw_deg the wall's user-facing normal
about the base z axis. Targets must not overlap in time. Every problem is a ValueError naming the
target and the key.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

WALL_KEYS = {"id", "kind", "contact_m", "yaw_deg", "start_s", "end_s"}
DOOR_KEYS = WALL_KEYS | {"hinge_m", "width_m", "stiffness_N_per_m", "damping_Ns_per_m"}


@dataclass(frozen=True)
class ScriptTarget:
    target_id: int
    kind: str                                 # "wall" or "door"
    p_BaseContact_m: tuple[float, float, float]
    yaw_rad: float
    start_s: float
    end_s: float
    p_BaseHinge_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    door_width_m: float = 0.0
    door_stiffness_N_per_m: float = 0.0
    door_damping_Ns_per_m: float = 0.0


def _vector3(where: str, key: str, value) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{where}: {key} must be a list of 3 numbers [x, y, z] in m (base frame), got {value!r}")
    return tuple(_number(where, key, v) for v in value)  # type: ignore[return-value]


def _number(where: str, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value or abs(value) == float("inf"):
        raise ValueError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def parse_script(data: dict, source: str = "the script") -> list[ScriptTarget]:
    """The targets of a loaded script file, sorted by start; ValueError naming any problem."""
    import math

    if not isinstance(data, dict) or not isinstance(data.get("targets"), list) or not data["targets"]:
        raise ValueError(f"{source}: needs a non-empty list under 'targets:' (see hwall_py/session/target_script.py)")
    unknown = set(data) - {"name", "targets"}
    if unknown:
        raise ValueError(f"{source}: unknown top-level key(s) {sorted(unknown)}; known: name, targets")
    out: list[ScriptTarget] = []
    for i, t in enumerate(data["targets"]):
        where = f"{source}: targets[{i}]"
        if not isinstance(t, dict):
            raise ValueError(f"{where}: must be a mapping of keys, got {t!r}")
        kind = t.get("kind")
        if kind not in ("wall", "door"):
            raise ValueError(f"{where}: kind must be wall or door, got {kind!r}")
        keys = DOOR_KEYS if kind == "door" else WALL_KEYS
        missing, extra = keys - set(t), set(t) - keys
        if missing or extra:
            raise ValueError(f"{where} ({kind}): missing {sorted(missing)}, unknown {sorted(extra)}; a {kind} has "
                             f"{sorted(keys)}")
        if isinstance(t["id"], bool) or not isinstance(t["id"], int) or not 1 <= t["id"] < 2**32:
            raise ValueError(f"{where}: id must be a whole number from 1, got {t['id']!r}")
        start_s, end_s = _number(where, "start_s", t["start_s"]), _number(where, "end_s", t["end_s"])
        if not 0.0 <= start_s < end_s:
            raise ValueError(f"{where}: needs 0 <= start_s < end_s, got start_s {start_s}, end_s {end_s}")
        door = {}
        if kind == "door":
            door = dict(p_BaseHinge_m=_vector3(where, "hinge_m", t["hinge_m"]),
                        door_width_m=_number(where, "width_m", t["width_m"]),
                        door_stiffness_N_per_m=_number(where, "stiffness_N_per_m", t["stiffness_N_per_m"]),
                        door_damping_Ns_per_m=_number(where, "damping_Ns_per_m", t["damping_Ns_per_m"]))
        out.append(ScriptTarget(target_id=t["id"], kind=kind, p_BaseContact_m=_vector3(where, "contact_m", t["contact_m"]),
                                yaw_rad=math.radians(_number(where, "yaw_deg", t["yaw_deg"])), start_s=start_s,
                                end_s=end_s, **door))
    out.sort(key=lambda target: target.start_s)
    for a, b in zip(out, out[1:]):
        if b.start_s < a.end_s:
            raise ValueError(f"{source}: targets {a.target_id} ({a.start_s}..{a.end_s} s) and {b.target_id} "
                             f"({b.start_s}..{b.end_s} s) overlap in time")
    return out


def load_script(path: str | Path) -> list[ScriptTarget]:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ValueError(f"cannot read the target script {path}: {e.strerror}") from e
    return parse_script(data, str(path))


def active_target(targets: list[ScriptTarget], t_s: float) -> ScriptTarget | None:
    """The target active at t_s after the start (start_s <= t_s < end_s), or None."""
    for target in targets:
        if target.start_s <= t_s < target.end_s:
            return target
    return None


def script_end_s(targets: list[ScriptTarget]) -> float:
    return max(target.end_s for target in targets)
