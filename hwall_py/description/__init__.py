"""Robot description of the H-Wall rig (URDF generator). See docs/robot_description.md."""

from .rig import (
    ARM_JOINT_NAMES,
    ARM_LINK_NAMES,
    BOARD_LINK,
    CART_LINK,
    FLANGE_LINK,
    PANEL_LINK,
    TOOL_LINK,
    WORLD_LINK,
    RigParams,
    generate_urdf,
    DEFAULT_URDF_PATH,
    panel_rotation_in_flange,
    parse_board_size,
    write_urdf_atomically,
)

__all__ = [
    "ARM_JOINT_NAMES",
    "ARM_LINK_NAMES",
    "BOARD_LINK",
    "CART_LINK",
    "DEFAULT_URDF_PATH",
    "FLANGE_LINK",
    "PANEL_LINK",
    "TOOL_LINK",
    "WORLD_LINK",
    "RigParams",
    "generate_urdf",
    "panel_rotation_in_flange",
    "parse_board_size",
    "write_urdf_atomically",
]
