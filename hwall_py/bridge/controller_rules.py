"""The controller's target rules for the bridge: its configuration and its map, as the
controller node reads them (the node's parameters under its namespace, `map_path`).

    validator = controller_validator(rospy.get_param("/controller"), map_path)
    validator.validate(kind, yaw, -1, x, y, z, ...)   # hwall_py._core.TargetValidator

The validator is hwall::control::validateTarget with that configuration and its own copy of
the map: the rule is written once, in C++, and the bridge sends only what the controller takes.
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from hwall_py import _core


def _flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def controller_fields(params: Mapping[str, Any]) -> dict[str, Any]:
    """The ControllerConfig fields among a controller node's parameters (nested as rosparam gives
    them, or dotted): {dotted name: value}. The node's own keys (urdf_path, status_rate_hz, ...)
    are left out; the controller node checks those itself."""
    names = {f["name"] for f in _core.controller_config_schema()}
    return {k: v for k, v in _flatten(params).items() if k in names}


def controller_validator(params: Mapping[str, Any], map_path: str | os.PathLike) -> Any:
    """A _core.TargetValidator for these controller parameters and this map file. Raises
    ValueError (invalid configuration) or MapFileError (the map), naming the problem."""
    return _core.TargetValidator(controller_fields(params), _core.read_map_file(os.fspath(map_path)))


__all__ = ["controller_fields", "controller_validator"]
