"""The real-robot bring-up's files (docs/real_robot.md): the first-run overlay
(launch_ros1/config/robot_first_run.yaml) over controller.yaml, the target script format
(hwall_py/session/target_script.py) and its example, sessions/robot_bringup.yaml.
robot.launch itself runs in the rostests tests/ros/robot_*.test."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from hwall_py.session.target_script import active_target, load_script, parse_script, script_end_s

_core = pytest.importorskip("hwall_py._core", reason="hwall_py._core is built by `make build`")

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "launch_ros1" / "config"


def flat(data: dict) -> dict:
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


NODE_ONLY = {"status_rate_hz"}
BASE = {k: v for k, v in flat(yaml.safe_load((CONFIG / "controller.yaml").read_text())).items() if k not in NODE_ONLY}
FIRST_RUN = flat(yaml.safe_load((CONFIG / "robot_first_run.yaml").read_text()))


def test_the_first_run_overlay_passes_the_controller_validation_on_controller_yaml():
    schema = {field["name"] for field in _core.controller_config_schema()}
    assert set(FIRST_RUN) <= schema, f"not fields: {sorted(set(FIRST_RUN) - schema)}"
    merged = {**BASE, **FIRST_RUN}
    assert _core.validate_controller_params(merged) == ""


@pytest.mark.parametrize("name", [
    "approach_stiffness_N_per_m", "hold_stiffness_N_per_m", "motion.speed_mps", "motion.accel_mps2",
    "motion.yaw_rate_rad_s", "velocity_limit_fraction", "torque_limit_fraction", "force_limit_N",
])
def test_the_first_run_is_softer_and_slower_than_the_demo(name):
    assert FIRST_RUN[name] < BASE[name], f"{name}: first run {FIRST_RUN[name]} is not below controller.yaml's {BASE[name]}"


def test_the_yaml_keeps_the_simulator_s_command_and_the_overlay_leaves_the_switches_alone():
    # The simulator applies the command as it is: controller.yaml must not take g(q) out, nor
    # dry-run; robot.launch sets both from its arguments.
    assert BASE["robot_compensates_gravity"] == 0 and BASE["dry_run"] == 0
    assert "robot_compensates_gravity" not in FIRST_RUN and "dry_run" not in FIRST_RUN


def test_the_bringup_script_s_walls_are_reachable_on_the_shipped_map():
    from hwall_py.maps.reachability import ReachabilityMap

    targets = load_script(ROOT / "sessions" / "robot_bringup.yaml")
    assert len(targets) >= 2
    reach = ReachabilityMap.load(ROOT / "maps" / "iiwa7_board_roll_fixed.hwmap")
    for t in targets:
        answer = reach.query(t.yaw_rad, [t.p_BaseContact_m])
        assert bool(answer.reachable[0]), f"target {t.target_id} at {t.p_BaseContact_m} is not reachable"


def test_the_active_target_follows_the_timeline():
    targets = parse_script({"targets": [
        {"id": 2, "kind": "wall", "contact_m": [0.8, 0.1, 0.5], "yaw_deg": 10, "start_s": 5, "end_s": 8},
        {"id": 1, "kind": "wall", "contact_m": [0.8, 0.0, 0.5], "yaw_deg": 0, "start_s": 1, "end_s": 3},
    ]})
    assert [t.target_id for t in targets] == [1, 2]
    assert active_target(targets, 0.5) is None
    assert active_target(targets, 1.0).target_id == 1
    assert active_target(targets, 3.0) is None
    assert active_target(targets, 7.9).target_id == 2
    assert active_target(targets, 7.9).yaw_rad == pytest.approx(math.radians(10))
    assert script_end_s(targets) == 8


def test_a_door_carries_its_hinge_and_spring():
    door = parse_script({"targets": [{"id": 3, "kind": "door", "contact_m": [0.8, 0.0, 0.5], "yaw_deg": 0,
                                      "start_s": 0, "end_s": 9, "hinge_m": [0.8, -0.35, 0.5], "width_m": 0.5,
                                      "stiffness_N_per_m": 200, "damping_Ns_per_m": 30}]})[0]
    assert door.kind == "door" and door.p_BaseHinge_m == (0.8, -0.35, 0.5)
    assert door.door_width_m == 0.5 and door.door_stiffness_N_per_m == 200 and door.door_damping_Ns_per_m == 30


WALL = {"id": 1, "kind": "wall", "contact_m": [0.8, 0.0, 0.5], "yaw_deg": 0, "start_s": 1, "end_s": 3}


@pytest.mark.parametrize("change,words", [
    ({"kind": "window"}, "kind must be wall or door"),
    ({"contact_m": [0.8, 0.0]}, "contact_m must be a list of 3 numbers"),
    ({"yaw_deg": float("nan")}, "yaw_deg must be a finite number"),
    ({"start_s": 4}, "needs 0 <= start_s < end_s"),
    ({"id": 0}, "id must be a whole number from 1"),
    ({"colour": "red"}, "unknown ['colour']"),
])
def test_a_bad_target_is_refused_naming_the_key(change, words):
    with pytest.raises(ValueError, match=r"targets\[0\]") as error:
        parse_script({"targets": [{**WALL, **change}]}, "bringup.yaml")
    assert words in str(error.value)


def test_overlapping_targets_and_an_empty_script_are_refused():
    with pytest.raises(ValueError, match="overlap in time"):
        parse_script({"targets": [WALL, {**WALL, "id": 2, "start_s": 2, "end_s": 5}]})
    with pytest.raises(ValueError, match="non-empty list under 'targets:'"):
        parse_script({"targets": []})
    with pytest.raises(ValueError, match="unknown top-level key"):
        parse_script({"targets": [WALL], "speed": 1})
