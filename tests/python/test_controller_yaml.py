"""launch_ros1/config/controller.yaml against the C++ defaults it documents.

The YAML says its values are the header's defaults (ControllerConfig in haptic_controller.hpp,
MomentumObserverConfig in force_estimation.hpp, BoardMotionLimits in board_trajectory.hpp)
and that the benchmarks measure those. The node ignores a key it does not know, so a typo
would silently keep the default: every key must name a field, and every number must equal
the field's default.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
YAML_PATH = ROOT / "launch_ros1" / "config" / "controller.yaml"
HEADERS = {
    "": ROOT / "cpp/core/include/hwall/control/haptic_controller.hpp",
    "observer": ROOT / "cpp/core/include/hwall/control/force_estimation.hpp",
    "motion": ROOT / "cpp/core/include/hwall/control/board_trajectory.hpp",
}
STRUCTS = {"": "ControllerConfig", "observer": "MomentumObserverConfig", "motion": "BoardMotionLimits"}
# Node parameters that are not ControllerConfig fields (hwall_controller_node reads them).
NODE_ONLY = {"status_rate_hz"}
# Fields whose header default is not a number literal; the YAML documents them in comments.
NOT_NUMERIC = {"posture_q_rad", "g_Base_m_s2", "path"}
# Keys whose YAML value may differ from the header's default, each with the reason (which the
# YAML's own comment must give too). None at present: the benchmarks measure what the nodes run.
DIFFERS: dict[str, str] = {}
NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def struct_defaults(header: Path, struct: str) -> dict[str, str]:
    """name -> default text of the `type name = default;` members of `struct`."""
    text = header.read_text()
    start = text.index(f"struct {struct} {{")
    body = text[start:text.index("\n};", start)]
    members = re.findall(r"^\s*[\w:<>, ]+?\s+(\w+)\s*=\s*([^;]+);", body, flags=re.MULTILINE)
    return {name: value.strip() for name, value in members}


def yaml_entries() -> list[tuple[str, str, object]]:
    data = yaml.safe_load(YAML_PATH.read_text())
    entries = []
    for key, value in data.items():
        if isinstance(value, dict):
            entries += [(key, k, v) for k, v in value.items()]
        else:
            entries.append(("", key, value))
    return entries


def test_the_parser_finds_the_structs():
    # A parser that found nothing would let every check below pass.
    for group, header in HEADERS.items():
        defaults = struct_defaults(header, STRUCTS[group])
        assert len(defaults) >= 5, f"{STRUCTS[group]}: only {sorted(defaults)}"
    assert struct_defaults(HEADERS[""], "ControllerConfig")["hold_stiffness_N_per_m"] == "20000.0"


@pytest.mark.parametrize("group,key,value", yaml_entries(), ids=lambda x: str(x))
def test_every_yaml_key_is_a_field_with_that_default(group, key, value):
    if group == "" and key in NODE_ONLY:
        return
    defaults = struct_defaults(HEADERS[group], STRUCTS[group])
    where = f"{group + '/' if group else ''}{key}"
    assert key in defaults, (
        f"{YAML_PATH.name}: '{where}' is not a field of {STRUCTS[group]}; the node would ignore it "
        f"(fields: {', '.join(sorted(defaults))})")
    if key in NOT_NUMERIC or where in DIFFERS:
        return
    default = defaults[key]
    assert NUMBER.match(default), f"{STRUCTS[group]}.{key} = {default}: add it to NOT_NUMERIC"
    assert float(value) == pytest.approx(float(default), rel=1e-12, abs=0.0), (
        f"{YAML_PATH.name}: {where} = {value}, but the header's default is {default}: the benchmarks "
        "measure the default; change both, or enter the key in DIFFERS with the reason and say it in the YAML")
