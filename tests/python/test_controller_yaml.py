"""launch_ros1/config/controller.yaml against the controller's own description of its config.

hwall::control::visitFields (controller_config.hpp) lists every ControllerConfig field once,
with its default and valid range; `_core.controller_config_schema()` hands that list to
Python. The YAML says its values are those defaults, which the benchmarks measure: every key
must name a field (the node refuses unknown keys too, at start), every field must be in the
YAML, every value must equal the default and lie in the field's range, and the whole file must
pass the controller's validation.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

_core = pytest.importorskip("hwall_py._core", reason="hwall_py._core is built by `make build`")

ROOT = Path(__file__).resolve().parents[2]
YAML_PATH = ROOT / "launch_ros1" / "config" / "controller.yaml"
# Node parameters that are not ControllerConfig fields (hwall_controller_node reads them).
NODE_ONLY = {"status_rate_hz"}
# Fields the YAML may leave out (it shows them in a comment): their default is "not set".
COMMENTED = {"posture_q_rad"}
# Keys whose YAML value may differ from the header's default, each with the reason (which the
# YAML's own comment must give too). The header's defaults are a rigid robot with an instant
# command path (the unit tests' rig); controller.yaml is the real, elastic iiwa behind FRI
# (docs/controller.md, "Elastic joints and the delayed command path").
_ELASTIC = "the real iiwa: elastic joints behind FRI's 1-2 ms (the header's default: a rigid, instant robot)"
DIFFERS: dict[str, str] = {
    "joint_stiffness_Nm_per_rad": _ELASTIC,
    "motor_inertia_kg_m2": _ELASTIC,
    "link_rate_filter_s": _ELASTIC,
    "gain_transition_s": _ELASTIC,
    "loop_delay_s": _ELASTIC,
    "observer.gain_per_s": _ELASTIC,
    "path_lead_slow_m": _ELASTIC,
    "path_lead_stop_m": _ELASTIC,
    "door_impedance": _ELASTIC,
    "door_force_gain": _ELASTIC,
    "door_force_limit_N": _ELASTIC,
    "door_force_filter_s": _ELASTIC,
    "door_friction_coulomb_Nm": _ELASTIC,
    "observer.onset_gain_per_s": "the observer's onset channel: on for the demo (docs/controller.md, 'Contact onset'); "
    "off in the header, so that the unit tests' and the golden replay's contact timing is the main estimate's alone",
}

SCHEMA = {field["name"]: field for field in _core.controller_config_schema()}


def yaml_params() -> dict[str, object]:
    """The YAML's parameters by dotted field name ('observer.gain_per_s')."""
    data = yaml.safe_load(YAML_PATH.read_text())
    params = {}
    for key, value in data.items():
        if isinstance(value, dict):
            params.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            params[key] = value
    return params


def in_range(field: dict, value: float) -> bool:
    if not math.isfinite(value):
        return False
    lo, hi = field["min"], field["max"]
    if lo is not None and (value <= lo if field["min_open"] else value < lo):
        return False
    if hi is not None and (value >= hi if field["max_open"] else value > hi):
        return False
    return True


def test_the_schema_lists_the_fields():
    # A schema that listed nothing would let every check below pass.
    assert len(SCHEMA) >= 60, sorted(SCHEMA)
    hold = SCHEMA["hold_stiffness_N_per_m"]
    assert hold["default"] == 20000.0 and hold["min"] == 0.0 and hold["min_open"] and hold["max"] == 50000.0
    assert SCHEMA["observer.gain_per_s"]["key"] == "observer/gain_per_s"
    assert SCHEMA["motion.path"]["choices"] == ["cylindrical", "cartesian"]
    for name, field in SCHEMA.items():
        assert field["doc"], f"{name} has no doc"
        if field["type"] in ("float", "int"):
            assert in_range(field, field["default"]), f"{name}'s default {field['default']} is outside {field['range']}"


@pytest.mark.parametrize("name,value", sorted(yaml_params().items()), ids=str)
def test_every_yaml_key_is_a_field_with_that_default(name, value):
    if name in NODE_ONLY:
        return
    assert name in SCHEMA, (
        f"{YAML_PATH.name}: '{name}' is not a ControllerConfig field; the node would refuse it "
        f"(fields: {', '.join(sorted(SCHEMA))})")
    field = SCHEMA[name]
    if field["type"] in ("float", "int"):
        assert in_range(field, float(value)), f"{YAML_PATH.name}: {name} = {value} is outside {field['range']}"
    if name in DIFFERS:
        return
    default = field["default"]
    if field["type"] in ("vector", "vector3"):
        assert [float(v) for v in value] == pytest.approx(default, rel=1e-12, abs=0.0), f"{name}: {value} != {default}"
    elif field["type"] == "choice":
        assert value == default, f"{YAML_PATH.name}: {name} = {value}, but the header's default is {default}"
    else:
        assert float(value) == pytest.approx(float(default), rel=1e-12, abs=0.0), (
            f"{YAML_PATH.name}: {name} = {value}, but the header's default is {default}: the benchmarks "
            "measure the default; change both, or enter the key in DIFFERS with the reason and say it in the YAML")


def test_every_field_is_in_the_yaml():
    missing = sorted(set(SCHEMA) - set(yaml_params()) - COMMENTED)
    assert not missing, f"{YAML_PATH.name} does not document {missing}"
    for name in COMMENTED:
        assert name in YAML_PATH.read_text(), f"{YAML_PATH.name} should show {name} in a comment"


def test_the_yaml_passes_the_controller_validation():
    params = {k: v for k, v in yaml_params().items() if k not in NODE_ONLY}
    assert _core.validate_controller_params(params) == ""


def test_the_validation_names_a_bad_value_and_an_unknown_key():
    # The checks above would pass on a validator that says nothing.
    problems = _core.validate_controller_params({"hold_stiffness_N_per_m": -1.0, "hold_stifness_N_per_m": 1.0})
    assert "hold_stiffness_N_per_m must be finite and in (0, 50000] (got -1)" in problems
    assert "hold_stifness_N_per_m is not a ControllerConfig field" in problems
    assert "motion.path has the wrong type" in _core.validate_controller_params({"motion.path": "diagonal"})


def test_every_number_field_has_an_upper_bound():
    # Issue 11: every parameter gets a range a real cell can run safely (map_margin_m's "< 0:
    # the map's own" has no lower one, but an upper one).
    unbounded = [name for name, f in SCHEMA.items() if f["type"] in ("float", "int", "vector", "vector3") and f["max"] is None]
    assert not unbounded, f"fields without an upper bound: {unbounded}"


@pytest.mark.parametrize("name,value,range_text", [
    ("motion.speed_mps", 50.0, "in (0, 1.4]"),   # issue 11: started without complaint
    ("force_limit_N", 1e6, "in (0, 140]"),       # ... and switched off the ISO/TS 15066 yield
    ("hold_stiffness_N_per_m", 1e7, "in (0, 50000]"),
    ("tick_s", 0.1, "in (0, 0.01]"),
])
def test_unsafe_values_are_refused_naming_field_value_and_range(name, value, range_text):
    problems = _core.validate_controller_params({name: value})
    assert f"{name} must be finite and {range_text} (got {value:g})" in problems, problems
