"""URDF of the H-Wall rig: a KUKA LBR iiwa 7 R800 on a cart, carrying a tool and a board.

Pure Python + numpy (Debian has no xacro). The arm's kinematics, limits and inertias are
description A of /work/shared/reference/iiwa7_r800.md; the rig's parts (cart, tool, board)
are parameters in `RigParams`. `generate_urdf(params)` is deterministic: the same
parameters give the same text byte for byte, which lets a test pin the committed file.

Frames (tf names): world (floor, z = 0) -> cart -> iiwa_link_0 (robot base on the cart top)
-> iiwa_link_1 .. iiwa_link_7 -> iiwa_link_ee (flange) -> tool_link -> board_link -> panel
(centre of the board's touch surface, z = outward normal, x horizontal and y up at the
paper's wall orientation). See docs/robot_description.md.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence, Tuple

import numpy as np

NUM_ARM_JOINTS = 7

ARM_JOINT_NAMES: Tuple[str, ...] = tuple(f"iiwa_joint_{i}" for i in range(1, NUM_ARM_JOINTS + 1))
ARM_LINK_NAMES: Tuple[str, ...] = tuple(f"iiwa_link_{i}" for i in range(0, NUM_ARM_JOINTS + 1))
FLANGE_LINK = "iiwa_link_ee"
TOOL_LINK = "tool_link"
BOARD_LINK = "board_link"
PANEL_LINK = "panel"
CART_LINK = "cart"
WORLD_LINK = "world"

# --- Description A of the iiwa 7 R800 (reference table; facts of the robot, not tunable) ---

# Height of each joint frame (A1..A7) above iiwa_link_0 at q = 0, on the base z axis. The
# flange follows at the data-sheet height 0.34 + 0.40 + 0.40 + 0.126.
JOINT_HEIGHTS_M: Tuple[float, ...] = (0.1575, 0.3405, 0.5245, 0.7400, 0.9240, 1.1395, 1.2200)
FLANGE_HEIGHT_M = 1.266

# Absolute orientation (roll, pitch, yaw) of link frames 1..7 in the base frame at q = 0.
# Each joint turns about its own link frame's z, so these give the joint axes at q = 0:
# +z, +y, +z, -y, +z, +y, +z.
_PI = math.pi
LINK_RPY_AT_ZERO: Tuple[Tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.0),
    (_PI / 2, 0.0, _PI),
    (0.0, 0.0, 0.0),
    (_PI / 2, 0.0, 0.0),
    (0.0, 0.0, _PI),
    (_PI / 2, 0.0, _PI),
    (0.0, 0.0, 0.0),
)

# Inertial parameters of links 0..7, each in its own link frame (diagonal inertia about the
# centre of mass, axes parallel to the link frame).
LINK_MASS_KG: Tuple[float, ...] = (3.863, 2.7025, 2.7258, 3.175, 2.73, 1.69, 1.80, 0.40)
LINK_COM_M: Tuple[Tuple[float, float, float], ...] = (
    (-0.013, 0.0, 0.07),
    (0.0, -0.0347, 0.113),
    (0.0, 0.0668, 0.0344),
    (0.0, 0.0296, 0.1265),
    (0.0, 0.067, 0.034),
    (0.0001, 0.021, 0.076),
    (0.0, 0.0026, 0.0005),
    (0.0, 0.0, 0.0294),
)
LINK_INERTIA_DIAG_KG_M2: Tuple[Tuple[float, float, float], ...] = (
    (0.0141, 0.0171, 0.0178),
    (0.0171, 0.0163, 0.0060),
    (0.0170, 0.0162, 0.0061),
    (0.0250, 0.0238, 0.0076),
    (0.0170, 0.0162, 0.0061),
    (0.0100, 0.0087, 0.00449),
    (0.0051, 0.0049, 0.0035),
    (0.0004, 0.0004, 0.0005),
)

# Radii of the collision/visual capsules of links 0..7 (plausible for the iiwa 7: its
# housings are roughly 0.12-0.16 m across, tapering toward the wrist).
LINK_RADIUS_M: Tuple[float, ...] = (0.08, 0.075, 0.075, 0.07, 0.07, 0.065, 0.065, 0.055)

# Which ends of each link's capsule get a sphere (start = its joint, end = the next joint or
# the flange). The base stands flat on the cart; around the compact wrist full capsules
# would overlap bodies that are not neighbours whatever the configuration (link 5's end
# with link 7's start, link 6's end with the tool), which a self-collision check would
# report forever. Flat ends there keep every permanent overlap between neighbours.
LINK_END_SPHERES: Tuple[Tuple[bool, bool], ...] = (
    (False, False),
    (True, True),
    (True, True),
    (True, True),
    (True, True),
    (True, False),
    (True, False),
    (False, False),
)

# The wrist (links 5..7) as the iiwa is built, so that A6 folds through its full +-120 deg
# without the model's shapes touching (the real wrist does; a capsule of link 5 running up
# to the A6 axis touched link 7 above about 105 deg). Link 5 is, from A5 up: its round body
# (radius link_radius_m[5]) ending WRIST_BODY_END_BELOW_A6_M below the A6 axis, a narrower
# neck up to the joint housing (the real link's slanted cut faces, which make room for the
# folding wrist), and the A6 joint housing, a cylinder coaxial with A6 (unchanged by A6:
# the flange, 0.0805 m and more from the A6 axis, never reaches it). Link 6 runs from the
# A6 axis to A7, link 7 (the flange) from A7 to the flange plane. Clearance at |A6| = 120 deg
# between link 5 and link 7 with these numbers: 12 mm (tests/python/test_description.py).
WRIST_BODY_END_BELOW_A6_M = 0.115
WRIST_NECK_RADIUS_M = 0.025
A6_HOUSING_RADIUS_M = 0.065
A6_HOUSING_LENGTH_M = 0.13


def _floats(values: Sequence[float]) -> Tuple[float, ...]:
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class RigParams:
    """Everything about the rig that is a choice rather than a fact of the robot.

    Lengths in metres, masses in kg, angles in degrees (as KUKA states them).
    """

    # Board (acrylic). Width along panel x (horizontal), height along panel y (up),
    # thickness along panel z (the normal).
    board_width_m: float = 0.40
    board_height_m: float = 0.30
    board_thickness_m: float = 0.005
    board_density_kg_m3: float = 1190.0

    # Tool between flange and board: the tool centre point (TCP) lies tool_length_m along
    # the flange z axis; the board's back face sits on it.
    tool_mass_kg: float = 0.2
    tool_length_m: float = 0.1275
    tool_radius_m: float = 0.03

    # Cart under the robot: x (toward the user area), y, z (height). The robot base sits on
    # the cart top, offset (x, y) from the centre of the top.
    cart_size_m: Tuple[float, float, float] = (0.68, 0.605, 0.84)
    base_offset_on_cart_m: Tuple[float, float] = (0.0, 0.0)
    # A guess (the paper gives none). Nothing depends on it: the simulator welds the cart
    # to the world, and the arm model starts at iiwa_link_0.
    cart_mass_kg: float = 40.0

    # Joint limits A1..A7 (KUKA data sheet for the LBR iiwa 7 R800).
    lower_limits_deg: Tuple[float, ...] = _floats((-170, -120, -170, -120, -170, -120, -175))
    upper_limits_deg: Tuple[float, ...] = _floats((170, 120, 170, 120, 170, 120, 175))
    velocity_limits_deg_s: Tuple[float, ...] = _floats((98, 98, 100, 130, 140, 180, 180))
    effort_limits_nm: Tuple[float, ...] = _floats((176, 176, 110, 110, 110, 40, 40))

    # Collision/visual radii of links 0..7.
    link_radius_m: Tuple[float, ...] = LINK_RADIUS_M

    @property
    def base_height_m(self) -> float:
        """Height of iiwa_link_0 above the floor: the cart top."""
        return float(self.cart_size_m[2])

    @property
    def board_mass_kg(self) -> float:
        return self.board_density_kg_m3 * self.board_width_m * self.board_height_m * self.board_thickness_m

    @property
    def flange_to_panel_m(self) -> float:
        """Distance from the flange to the panel frame along the flange z axis."""
        return self.tool_length_m + self.board_thickness_m

    def validate(self) -> None:
        """Raise ValueError naming every bad parameter (and what would be acceptable)."""
        problems = []

        def positive(name: str, value: float) -> None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                problems.append(f"{name} must be a finite number > 0, got {value!r}")

        for name in ("board_width_m", "board_height_m", "board_thickness_m", "board_density_kg_m3",
                     "tool_mass_kg", "tool_length_m", "tool_radius_m", "cart_mass_kg"):
            positive(name, getattr(self, name))
        if len(self.cart_size_m) != 3:
            problems.append(f"cart_size_m must have 3 entries (x, y, z), got {len(self.cart_size_m)}")
        else:
            for axis, value in zip("xyz", self.cart_size_m):
                positive(f"cart_size_m[{axis}]", value)
        if len(self.base_offset_on_cart_m) != 2:
            problems.append(f"base_offset_on_cart_m must have 2 entries (x, y), got {len(self.base_offset_on_cart_m)}")
        elif len(self.cart_size_m) == 3:
            for i, axis in enumerate("xy"):
                off = self.base_offset_on_cart_m[i]
                half = self.cart_size_m[i] / 2 if math.isfinite(self.cart_size_m[i]) else math.inf
                if not (math.isfinite(off) and abs(off) <= half):
                    problems.append(f"base_offset_on_cart_m[{axis}] = {off!r} puts the robot base off the cart "
                                    f"top (|offset| must be <= {half!r})")

        tables = {
            "lower_limits_deg": self.lower_limits_deg,
            "upper_limits_deg": self.upper_limits_deg,
            "velocity_limits_deg_s": self.velocity_limits_deg_s,
            "effort_limits_nm": self.effort_limits_nm,
        }
        for name, table in tables.items():
            if len(table) != NUM_ARM_JOINTS:
                problems.append(f"{name} must have {NUM_ARM_JOINTS} entries (A1..A7), got {len(table)}")
            elif not all(math.isfinite(v) for v in table):
                problems.append(f"{name} must be finite, got {tuple(table)!r}")
        if len(self.lower_limits_deg) == len(self.upper_limits_deg) == NUM_ARM_JOINTS:
            for i, (lo, hi) in enumerate(zip(self.lower_limits_deg, self.upper_limits_deg)):
                if not lo < hi:
                    problems.append(f"joint A{i + 1}: lower limit {lo!r} deg must be below upper limit {hi!r} deg")
        for name in ("velocity_limits_deg_s", "effort_limits_nm"):
            table = tables[name]
            if len(table) == NUM_ARM_JOINTS:
                for i, v in enumerate(table):
                    if not v > 0:
                        problems.append(f"{name}[A{i + 1}] must be > 0, got {v!r}")
        if len(self.link_radius_m) != NUM_ARM_JOINTS + 1:
            problems.append(f"link_radius_m must have {NUM_ARM_JOINTS + 1} entries (links 0..7), "
                            f"got {len(self.link_radius_m)}")
        else:
            for i, r in enumerate(self.link_radius_m):
                positive(f"link_radius_m[{i}]", r)
        if problems:
            raise ValueError("bad rig parameters:\n  " + "\n  ".join(problems))


# --- rotations -------------------------------------------------------------------------------

def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def _snap(R: np.ndarray) -> np.ndarray:
    """Snap entries within 1e-12 of -1, 0 or 1 to them exactly.

    Every rotation in this description is made of quarter turns; cos(pi/2) = 6e-17 would
    otherwise leak into the printed origins as noise.
    """
    out = R.copy()
    for target in (-1.0, 0.0, 1.0):
        out[np.abs(out - target) < 1e-12] = target
    return out


def matrix_to_rpy(R: np.ndarray) -> Tuple[float, float, float]:
    """Inverse of rpy_to_matrix, with roll = 0 at gimbal lock (pitch = +-pi/2)."""
    R = _snap(R)
    sp = -R[2, 0]
    if abs(sp) >= 1.0 - 1e-12:
        pitch = math.copysign(math.pi / 2, sp)
        roll = 0.0
        # With roll = 0: R[0,1] = -sin(yaw), R[1,1] = cos(yaw) for either sign of pitch.
        yaw = math.atan2(-R[0, 1], R[1, 1])
    else:
        pitch = math.asin(sp)
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    return (roll, pitch, yaw)


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """The smallest rotation taking +z to the unit vector along `direction` (for cylinders)."""
    z = np.array([0.0, 0.0, 1.0])
    d = direction / np.linalg.norm(direction)
    axis = np.cross(z, d)
    s, c = float(np.linalg.norm(axis)), float(np.dot(z, d))
    if s < 1e-12:
        return np.eye(3) if c > 0 else rot_x(math.pi)
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return _snap(np.eye(3) + s * K + (1.0 - c) * (K @ K))


# --- poses of the arm at q = 0 --------------------------------------------------------------

def arm_link_poses_at_zero() -> list:
    """(R, p) of iiwa_link_0..iiwa_link_7 and iiwa_link_ee in the base frame at q = 0."""
    poses = [(np.eye(3), np.zeros(3))]
    for height, rpy in zip(JOINT_HEIGHTS_M, LINK_RPY_AT_ZERO):
        poses.append((_snap(rpy_to_matrix(rpy)), np.array([0.0, 0.0, height])))
    # The flange keeps link 7's orientation: its z is the flange axis.
    poses.append((poses[-1][0], np.array([0.0, 0.0, FLANGE_HEIGHT_M])))
    return poses


def _relative(parent, child):
    R_p, p_p = parent
    R_c, p_c = child
    R_rel = _snap(R_p.T @ R_c)
    p_rel = R_p.T @ (p_c - p_p)
    return R_rel, p_rel


# --- URDF text -------------------------------------------------------------------------------

def _num(x: float) -> str:
    """Shortest text of x at 15 significant digits: drops the last-bit noise of sums and
    differences (0.3405 - 0.1575 = 0.18300000000000002 prints as 0.183), far below any
    tolerance that matters."""
    text = repr(float(f"{float(x):.15g}"))
    return "0" if text in ("0.0", "-0.0") else text


def _ang(x: float) -> str:
    """Angles keep every bit (pi/2 must stay pi/2); tiny noise prints as 0."""
    x = float(x)
    text = "0" if abs(x) < 1e-15 else repr(x)
    return text


def _vec(values: Sequence[float]) -> str:
    return " ".join(_num(v) for v in values)


def _origin(xyz: Sequence[float], rpy: Sequence[float] = (0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{_vec(xyz)}" rpy="{" ".join(_ang(a) for a in rpy)}"/>'


def _inertial(mass: float, com: Sequence[float], diag: Sequence[float]) -> list:
    ixx, iyy, izz = diag
    return [
        "    <inertial>",
        f"      {_origin(com)}",
        f'      <mass value="{_num(mass)}"/>',
        f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" izz="{_num(izz)}"/>',
        "    </inertial>",
    ]


def _shape_pair(geometry: str, xyz, rpy, material: str) -> list:
    """The same shape as visual and collision (the collision model is what you see)."""
    origin = _origin(xyz, rpy)
    return [
        "    <visual>",
        f"      {origin}",
        f"      <geometry>{geometry}</geometry>",
        f'      <material name="{material}"/>',
        "    </visual>",
        "    <collision>",
        f"      {origin}",
        f"      <geometry>{geometry}</geometry>",
        "    </collision>",
    ]


def _capsule(start: np.ndarray, end: np.ndarray, radius: float, material: str,
             spheres: Tuple[bool, bool] = (True, True)) -> list:
    """URDF has no capsule: a cylinder along start->end plus a sphere at each end for which
    `spheres` says so."""
    lines = []
    seg = end - start
    length = float(np.linalg.norm(seg))
    if length > 1e-9:
        rpy = matrix_to_rpy(_rotation_z_to(seg))
        mid = (start + end) / 2
        lines += _shape_pair(f'<cylinder radius="{_num(radius)}" length="{_num(length)}"/>', mid, rpy, material)
    for point, wanted in zip((start, end), spheres):
        if not wanted:
            continue
        lines += _shape_pair(f'<sphere radius="{_num(radius)}"/>', point, (0.0, 0.0, 0.0), material)
    return lines


def _joint_axis_at_zero(poses: list, joint: int) -> np.ndarray:
    """Axis of joint `joint` (1..7) in the base frame at q = 0: its link frame's z."""
    return poses[joint][0][:, 2]


def _wrist_link_5(a6_point: np.ndarray, a6_axis: np.ndarray, radius: float, material: str) -> list:
    """Link 5's shapes in its own frame (origin at A5, A6 at a6_point): body with a sphere at
    A5, neck, and the A6 housing coaxial with `a6_axis` (see WRIST_BODY_END_BELOW_A6_M)."""
    length = float(np.linalg.norm(a6_point))
    up = a6_point / length
    body_end = up * (length - WRIST_BODY_END_BELOW_A6_M)
    neck_end = up * (length - A6_HOUSING_RADIUS_M)
    lines = _capsule(np.zeros(3), body_end, radius, material, (True, False))
    lines += _capsule(body_end, neck_end, WRIST_NECK_RADIUS_M, material, (False, False))
    axis = a6_axis / np.linalg.norm(a6_axis)
    lines += _shape_pair(f'<cylinder radius="{_num(A6_HOUSING_RADIUS_M)}" length="{_num(A6_HOUSING_LENGTH_M)}"/>',
                         a6_point, matrix_to_rpy(_rotation_z_to(axis)), material)
    return lines


def _fixed_joint(name: str, parent: str, child: str, xyz, rpy=(0.0, 0.0, 0.0)) -> list:
    return [
        f'  <joint name="{name}" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f"    {_origin(xyz, rpy)}",
        "  </joint>",
    ]


def generate_urdf(params: RigParams = RigParams()) -> str:
    """The rig's URDF as text. Raises ValueError (naming each problem) for bad parameters."""
    params.validate()
    poses = arm_link_poses_at_zero()
    L = []
    L.append('<?xml version="1.0"?>')
    L.append("<!-- The H-Wall rig: KUKA LBR iiwa 7 R800 on a cart, with tool and board.")
    L.append("     GENERATED by `python -m hwall_py.description` (hwall_py/description/rig.py); do not edit by hand.")
    L.append(f"     board {_num(params.board_width_m)} x {_num(params.board_height_m)} x "
             f"{_num(params.board_thickness_m)} m, {_num(params.board_density_kg_m3)} kg/m^3; "
             f"tool {_num(params.tool_mass_kg)} kg, TCP {_num(params.tool_length_m)} m;")
    L.append(f"     cart {_vec(params.cart_size_m)} m. Arm: description A of the iiwa 7 R800 reference. -->")
    L.append('<robot name="hwall_rig">')
    for name, rgba in (("cart_grey", "0.35 0.35 0.38 1"), ("kuka_orange", "1 0.42 0.04 1"),
                       ("kuka_grey", "0.55 0.55 0.58 1"), ("tool_black", "0.1 0.1 0.1 1"),
                       ("acrylic", "0.75 0.9 1 0.4")):
        L.append(f'  <material name="{name}"><color rgba="{rgba}"/></material>')

    # world: the room, floor at z = 0, origin on the floor under the robot base.
    L.append(f'  <link name="{WORLD_LINK}"/>')

    # cart: frame on the floor under the robot base; the box is shifted so that the base
    # sits at base_offset_on_cart_m from the centre of its top.
    cx, cy, cz = params.cart_size_m
    ox, oy = params.base_offset_on_cart_m
    m_cart = params.cart_mass_kg
    L.append(f'  <link name="{CART_LINK}">')
    L += _inertial(m_cart, (-ox, -oy, cz / 2),
                   (m_cart / 12 * (cy ** 2 + cz ** 2), m_cart / 12 * (cx ** 2 + cz ** 2),
                    m_cart / 12 * (cx ** 2 + cy ** 2)))
    L += _shape_pair(f'<box size="{_vec(params.cart_size_m)}"/>', (-ox, -oy, cz / 2), (0.0, 0.0, 0.0), "cart_grey")
    L.append("  </link>")
    L += _fixed_joint("world_to_cart", WORLD_LINK, CART_LINK, (0.0, 0.0, 0.0))

    # Arm links 0..7: inertias from the table; capsules along each link's segment, from its
    # own joint (or the base) to the next joint (or the flange), in the link frame.
    for i in range(NUM_ARM_JOINTS + 1):
        R_i, p_i = poses[i]
        p_next = poses[i + 1][1]
        seg_start = np.zeros(3)
        seg_end = R_i.T @ (p_next - p_i)
        material = "kuka_grey" if i in (0, 7) else "kuka_orange"
        L.append(f'  <link name="{ARM_LINK_NAMES[i]}">')
        L += _inertial(LINK_MASS_KG[i], LINK_COM_M[i], LINK_INERTIA_DIAG_KG_M2[i])
        if i == 5:
            L += _wrist_link_5(seg_end, R_i.T @ _joint_axis_at_zero(poses, 6), params.link_radius_m[i], material)
        else:
            L += _capsule(seg_start, seg_end, params.link_radius_m[i], material, LINK_END_SPHERES[i])
        L.append("  </link>")
        if i == 0:
            L += _fixed_joint("cart_to_iiwa_link_0", CART_LINK, ARM_LINK_NAMES[0], (0.0, 0.0, params.base_height_m))
            continue
        R_rel, p_rel = _relative(poses[i - 1], poses[i])
        j = i - 1
        L += [
            f'  <joint name="{ARM_JOINT_NAMES[j]}" type="revolute">',
            f'    <parent link="{ARM_LINK_NAMES[i - 1]}"/>',
            f'    <child link="{ARM_LINK_NAMES[i]}"/>',
            f"    {_origin(p_rel, matrix_to_rpy(R_rel))}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_ang(math.radians(params.lower_limits_deg[j]))}" '
            f'upper="{_ang(math.radians(params.upper_limits_deg[j]))}" '
            f'effort="{_num(params.effort_limits_nm[j])}" '
            f'velocity="{_ang(math.radians(params.velocity_limits_deg_s[j]))}"/>',
            "  </joint>",
        ]

    # Flange: a frame on link 7 (same orientation), FLANGE_HEIGHT_M above the base at q = 0.
    R_rel, p_rel = _relative(poses[7], poses[8])
    L.append(f'  <link name="{FLANGE_LINK}"/>')
    L += _fixed_joint("iiwa_joint_ee", ARM_LINK_NAMES[7], FLANGE_LINK, p_rel, matrix_to_rpy(R_rel))

    # Tool: a solid cylinder from the flange to the TCP along flange z.
    m_t, r_t, l_t = params.tool_mass_kg, params.tool_radius_m, params.tool_length_m
    L.append(f'  <link name="{TOOL_LINK}">')
    L += _inertial(m_t, (0.0, 0.0, l_t / 2),
                   (m_t / 12 * (3 * r_t ** 2 + l_t ** 2), m_t / 12 * (3 * r_t ** 2 + l_t ** 2), m_t * r_t ** 2 / 2))
    L += _shape_pair(f'<cylinder radius="{_num(r_t)}" length="{_num(l_t)}"/>', (0.0, 0.0, l_t / 2),
                     (0.0, 0.0, 0.0), "tool_black")
    L.append("  </link>")
    L += _fixed_joint("flange_to_tool", FLANGE_LINK, TOOL_LINK, (0.0, 0.0, 0.0))

    # Board: frame at the board's centre, axes as the panel's (a +90 deg turn about flange z:
    # x = flange y, y = -flange x), so the box is width x height x thickness. Its back face
    # lies on the TCP.
    w, h, t = params.board_width_m, params.board_height_m, params.board_thickness_m
    m_b = params.board_mass_kg
    L.append(f'  <link name="{BOARD_LINK}">')
    L += _inertial(m_b, (0.0, 0.0, 0.0),
                   (m_b / 12 * (h ** 2 + t ** 2), m_b / 12 * (w ** 2 + t ** 2), m_b / 12 * (w ** 2 + h ** 2)))
    L += _shape_pair(f'<box size="{_vec((w, h, t))}"/>', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "acrylic")
    L.append("  </link>")
    L += _fixed_joint("tool_to_board", TOOL_LINK, BOARD_LINK, (0.0, 0.0, l_t + t / 2),
                      matrix_to_rpy(panel_rotation_in_flange()))

    # Panel: the centre of the touch (front) surface; z = outward normal.
    L.append(f'  <link name="{PANEL_LINK}"/>')
    L += _fixed_joint("board_to_panel", BOARD_LINK, PANEL_LINK, (0.0, 0.0, t / 2))
    L.append("</robot>")
    return "\n".join(L) + "\n"


def panel_rotation_in_flange() -> np.ndarray:
    """R_FlangePanel: panel x = flange y, panel y = -flange x, panel z = flange z (a +90 deg
    turn about the flange axis), so that at R_BaseFlange = Rz(g) Ry(pi/2) the panel's x is
    horizontal and its y points up. The panel origin is at (0, 0, flange_to_panel_m)."""
    return _snap(rot_z(math.pi / 2))


# --- files -----------------------------------------------------------------------------------

# The committed description (output of generate_urdf() with default parameters).
DEFAULT_URDF_PATH = Path(__file__).resolve().parents[2] / "description" / "hwall_rig.urdf"


def parse_board_size(text: str) -> Tuple[float, float, float]:
    """'0.40x0.30x0.005' -> (width, height, thickness) in metres."""
    parts = text.lower().replace("*", "x").split("x")
    if len(parts) != 3:
        raise ValueError(f"board size {text!r} must be WIDTHxHEIGHTxTHICKNESS in metres, e.g. 0.40x0.30x0.005")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"board size {text!r} must be three numbers in metres, e.g. 0.40x0.30x0.005") from None
    return values  # type: ignore[return-value]


def write_urdf_atomically(text: str, path: Path) -> None:
    """Write to a temporary file next to `path`, then rename: readers never see half a file."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise ValueError(f"output directory {str(directory)!r} does not exist; create it first")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp_name, 0o644)
        os.replace(tmp_name, path)
    except BaseException:
        if os.path.exists(tmp_name):
            os.unlink(tmp_name)
        raise
