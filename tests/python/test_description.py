"""The rig's URDF: the generator, its command line, and four libraries agreeing on it.

KDL (through hwall_py._core), Pinocchio and adam (CasADi) each parse the URDF on their own;
their forward kinematics of `panel` must agree to 1e-9 m on 1000 random configurations
within the joint limits. (KDL vs DART is tests/cpp/test_rig_skeleton.cpp.)
"""

from __future__ import annotations

import importlib
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from hwall_py.description import (
    ARM_JOINT_NAMES,
    DEFAULT_URDF_PATH,
    RigParams,
    generate_urdf,
    panel_rotation_in_flange,
    parse_board_size,
    write_urdf_atomically,
)

REPO = Path(__file__).resolve().parents[2]
RIG_URDF = REPO / "description" / "hwall_rig.urdf"
FLANGE_HEIGHT_M = 1.266
TOOL_LENGTH_M = 0.1275
BOARD_THICKNESS_M = 0.005
SEED = 20240611
NUM_RANDOM = 1000


def _core():
    """hwall_py._core, or a skip when it has not been built (a broken build still fails)."""
    try:
        _core = importlib.import_module("hwall_py._core")
    except ModuleNotFoundError as e:
        if e.name == "hwall_py._core":
            pytest.skip("hwall_py._core is not built (make build)")
        raise
    return _core


def _random_configurations(lower: np.ndarray, upper: np.ndarray, n: int = NUM_RANDOM) -> np.ndarray:
    rng = np.random.default_rng(SEED)
    return lower + rng.random((n, len(lower))) * (upper - lower)


def _limits_from_urdf(path: Path):
    root = ET.parse(path).getroot()
    lower, upper = [], []
    for name in ARM_JOINT_NAMES:
        limit = root.find(f"joint[@name='{name}']/limit")
        lower.append(float(limit.get("lower")))
        upper.append(float(limit.get("upper")))
    return np.array(lower), np.array(upper)


def _home_with_yaw(yaw_rad: float) -> np.ndarray:
    # The authors' home pose turned by A1: R_BaseFlange = Rz(yaw) Ry(pi/2).
    return np.array([yaw_rad, math.radians(30), 0.0, math.radians(-90), 0.0, math.radians(-30), 0.0])


class _Pinocchio:
    """X_Base<frame> from Pinocchio (its own URDF parser; base = iiwa_link_0)."""

    def __init__(self, urdf: Path):
        pin = pytest.importorskip("pinocchio")
        self.pin = pin
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.data = self.model.createData()
        joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        assert joint_names == list(ARM_JOINT_NAMES)

    def pose(self, q: np.ndarray, frame: str, base: str = "iiwa_link_0") -> np.ndarray:
        self.pin.framesForwardKinematics(self.model, self.data, q)
        X_World_Base = self.data.oMf[self.model.getFrameId(base)]
        X_World_Frame = self.data.oMf[self.model.getFrameId(frame)]
        return (X_World_Base.inverse() * X_World_Frame).homogeneous

    def jacobian(self, q: np.ndarray, frame: str = "panel", base: str = "iiwa_link_0") -> np.ndarray:
        pin = self.pin
        pin.computeJointJacobians(self.model, self.data, q)
        pin.framesForwardKinematics(self.model, self.data, q)
        J_World = pin.getFrameJacobian(self.model, self.data, self.model.getFrameId(frame),
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        R_World_Base = self.data.oMf[self.model.getFrameId(base)].rotation
        J_Base = J_World.copy()
        J_Base[:3] = R_World_Base.T @ J_World[:3]
        J_Base[3:] = R_World_Base.T @ J_World[3:]
        return J_Base


# --- the generator -----------------------------------------------------------------------

def test_committed_urdf_is_the_generator_output():
    assert DEFAULT_URDF_PATH == RIG_URDF
    committed = RIG_URDF.read_text(encoding="utf-8")
    assert committed == generate_urdf(RigParams()), (
        "description/hwall_rig.urdf differs from the generator: regenerate it with "
        "`python -m hwall_py.description -o description/hwall_rig.urdf`, do not edit it by hand")


def test_urdf_has_no_meshes_or_package_uris():
    text = generate_urdf()
    assert "package://" not in text
    assert "<mesh" not in text


def test_board_mass_from_density_and_tool_mass():
    root = ET.fromstring(generate_urdf())
    board_mass = float(root.find("link[@name='board_link']/inertial/mass").get("value"))
    assert board_mass == pytest.approx(1190.0 * 0.40 * 0.30 * 0.005, rel=1e-12)
    assert float(root.find("link[@name='tool_link']/inertial/mass").get("value")) == pytest.approx(0.2)
    box = root.find("link[@name='board_link']/collision/geometry/box").get("size")
    assert [float(v) for v in box.split()] == [0.40, 0.30, 0.005]


def test_every_arm_link_has_collision_shapes():
    root = ET.fromstring(generate_urdf())
    for i in range(8):
        link = root.find(f"link[@name='iiwa_link_{i}']")
        assert link.findall("collision"), f"iiwa_link_{i} has no collision shape"
        assert len(link.findall("collision")) == len(link.findall("visual"))
        radii = [float(s.get("radius")) for s in link.iter("cylinder")] + \
                [float(s.get("radius")) for s in link.iter("sphere")]
        # link 5's neck below the A6 housing (docs/robot_description.md) is the one thin part
        body = [r for r in radii if not (i == 5 and r == 0.025)]
        assert body and all(0.05 <= r <= 0.08 for r in body), (i, radii)


def _collision_neighbours(urdf: Path):
    """Parent of each link with collision shapes: its nearest ancestor that has shapes (the
    shape-less flange frame does not separate link 7 from the tool)."""
    root = ET.parse(urdf).getroot()
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")}
    shaped = {link.get("name") for link in root.findall("link") if link.find("collision") is not None}
    neighbour = {}
    for name in shaped:
        p = parent.get(name)
        while p is not None and p not in shaped:
            p = parent.get(p)
        neighbour[name] = p
    return neighbour


@pytest.mark.parametrize("q_deg", [(0, 0, 0, 0, 0, 0, 0), (0, 30, 0, -90, 0, -30, 0), (45, 30, 0, -90, 0, -30, 0),
                                   (0, 0, 0, 0, 0, 100, 0), (0, 0, 0, 0, 0, -100, 0)])
def test_no_self_collision_at_rest_poses(q_deg):
    # The simplified shapes must only overlap neighbouring bodies at ordinary poses; an overlap
    # here would make a self-collision check in the simulator fire for ever.
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(RIG_URDF))
    geometry = pin.buildGeomFromUrdf(model, str(RIG_URDF), pin.GeometryType.COLLISION)
    neighbour = _collision_neighbours(RIG_URDF)
    body = [obj.name.rsplit("_", 1)[0] for obj in geometry.geometryObjects]  # "<link>_<k>"
    assert set(body) == set(neighbour)
    for a in range(len(body)):
        for b in range(a + 1, len(body)):
            if body[a] != body[b] and neighbour[body[a]] != body[b] and neighbour[body[b]] != body[a]:
                geometry.addCollisionPair(pin.CollisionPair(a, b))
    data, geometry_data = model.createData(), geometry.createData()
    pin.computeCollisions(model, data, geometry, geometry_data, np.radians(q_deg), False)
    hits = [(geometry.geometryObjects[p.first].name, geometry.geometryObjects[p.second].name)
            for k, p in enumerate(geometry.collisionPairs) if geometry_data.collisionResults[k].isCollision()]
    assert not hits, hits


@pytest.mark.parametrize("changes, names", [
    ({"board_width_m": 0.0}, ["board_width_m"]),
    ({"board_thickness_m": -0.005}, ["board_thickness_m"]),
    ({"board_height_m": float("nan")}, ["board_height_m"]),
    ({"tool_mass_kg": 0.0, "tool_length_m": -1.0}, ["tool_mass_kg", "tool_length_m"]),
    ({"board_density_kg_m3": 0.0}, ["board_density_kg_m3"]),
    ({"cart_size_m": (0.68, 0.605, 0.0)}, ["cart_size_m[z]"]),
    ({"cart_size_m": (0.68, 0.605)}, ["cart_size_m"]),
    ({"base_offset_on_cart_m": (0.5, 0.0)}, ["base_offset_on_cart_m[x]"]),
    ({"lower_limits_deg": (-170, -120, -170, 130, -170, -120, -175)}, ["joint A4"]),
    ({"upper_limits_deg": (170, 120, 170)}, ["upper_limits_deg", "7 entries"]),
    ({"velocity_limits_deg_s": (98, 98, 100, 0, 140, 180, 180)}, ["velocity_limits_deg_s[A4]"]),
    ({"link_radius_m": (0.08,) * 7}, ["link_radius_m", "8 entries"]),
])
def test_bad_parameters_are_named(changes, names):
    with pytest.raises(ValueError) as excinfo:
        generate_urdf(RigParams(**changes))
    for name in names:
        assert name in str(excinfo.value), str(excinfo.value)


def test_good_parameters_validate():
    RigParams().validate()
    RigParams(board_width_m=0.6, board_height_m=0.5, board_thickness_m=0.01, tool_mass_kg=0.5).validate()


def test_parse_board_size():
    assert parse_board_size("0.40x0.30x0.005") == (0.40, 0.30, 0.005)
    for bad in ("0.4x0.3", "axbxc", "0.4x0.3x0.005x1", ""):
        with pytest.raises(ValueError, match="WIDTHxHEIGHTxTHICKNESS|three numbers"):
            parse_board_size(bad)


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "hwall_py.description", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)


def test_cli_writes_the_default_description(tmp_path):
    out = tmp_path / "rig.urdf"
    result = _run_cli("-o", str(out))
    assert result.returncode == 0, result.stderr
    assert out.read_text(encoding="utf-8") == RIG_URDF.read_text(encoding="utf-8")
    assert [p.name for p in tmp_path.iterdir()] == ["rig.urdf"], "temporary file left behind"


def test_cli_board_size_moves_the_panel(tmp_path):
    out = tmp_path / "big_board.urdf"
    result = _run_cli("--board-size", "0.5x0.4x0.008", "--tool-length", "0.2", "-o", str(out))
    assert result.returncode == 0, result.stderr
    root = ET.parse(out).getroot()
    box = root.find("link[@name='board_link']/collision/geometry/box").get("size")
    assert [float(v) for v in box.split()] == [0.5, 0.4, 0.008]
    pin_model = _Pinocchio(out)
    X_BasePanel = pin_model.pose(np.zeros(7), "panel")
    assert X_BasePanel[2, 3] == pytest.approx(FLANGE_HEIGHT_M + 0.2 + 0.008, abs=1e-9)


def test_cli_bad_board_size_writes_nothing(tmp_path):
    out = tmp_path / "rig.urdf"
    out.write_text("previous contents", encoding="utf-8")
    for args in (("--board-size", "0x0.3x0.005"), ("--board-size", "0.4x0.3"), ("--tool-mass", "-1")):
        result = _run_cli(*args, "-o", str(out))
        assert result.returncode == 2, (args, result.stderr)
        assert "error:" in result.stderr
        assert out.read_text(encoding="utf-8") == "previous contents", args
    assert "board_width_m" in _run_cli("--board-size", "0x0.3x0.005", "-o", str(out)).stderr
    assert [p.name for p in tmp_path.iterdir()] == ["rig.urdf"]


def test_atomic_write_refuses_missing_directory(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        write_urdf_atomically("x", tmp_path / "missing" / "rig.urdf")


# --- geometry ----------------------------------------------------------------------------

def test_flange_and_panel_heights_at_zero():
    pin_model = _Pinocchio(RIG_URDF)
    q = np.zeros(7)
    X_BaseFlange = pin_model.pose(q, "iiwa_link_ee")
    np.testing.assert_allclose(X_BaseFlange[:3, 3], [0, 0, FLANGE_HEIGHT_M], atol=1e-9)
    X_BasePanel = pin_model.pose(q, "panel")
    np.testing.assert_allclose(X_BasePanel[:3, 3], [0, 0, FLANGE_HEIGHT_M + TOOL_LENGTH_M + BOARD_THICKNESS_M],
                               atol=1e-9)
    X_WorldBase = pin_model.pose(q, "iiwa_link_0", base="world")
    np.testing.assert_allclose(X_WorldBase[:3, 3], [0, 0, 0.84], atol=1e-12)


def test_panel_in_flange_matches_the_helpers():
    # The map builder may place the panel from the flange with these helpers.
    pin_model = _Pinocchio(RIG_URDF)
    q = np.array([0.3, -0.4, 0.5, -1.2, 0.7, 0.9, -1.1])
    X_FlangePanel = np.linalg.inv(pin_model.pose(q, "iiwa_link_ee")) @ pin_model.pose(q, "panel")
    np.testing.assert_allclose(X_FlangePanel[:3, :3], panel_rotation_in_flange(), atol=1e-12)
    np.testing.assert_allclose(X_FlangePanel[:3, 3], [0, 0, RigParams().flange_to_panel_m], atol=1e-12)
    assert RigParams().flange_to_panel_m == pytest.approx(TOOL_LENGTH_M + BOARD_THICKNESS_M)


@pytest.mark.parametrize("yaw_deg", [-45, -30, -15, 0, 15, 30, 45])
def test_panel_axes_at_the_wall_orientation(yaw_deg):
    g = math.radians(yaw_deg)
    pin_model = _Pinocchio(RIG_URDF)
    R_BaseFlange = pin_model.pose(_home_with_yaw(g), "iiwa_link_ee")[:3, :3]
    c, s = math.cos(g), math.sin(g)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    Ry = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # Ry(pi/2)
    np.testing.assert_allclose(R_BaseFlange, Rz @ Ry, atol=1e-12)
    R_BasePanel = pin_model.pose(_home_with_yaw(g), "panel")[:3, :3]
    np.testing.assert_allclose(R_BasePanel[:, 2], [c, s, 0], atol=1e-9)   # normal
    np.testing.assert_allclose(R_BasePanel[:, 0], [-s, c, 0], atol=1e-9)  # horizontal
    np.testing.assert_allclose(R_BasePanel[:, 1], [0, 0, 1], atol=1e-9)   # up


# --- four libraries agree ----------------------------------------------------------------

def _adam_poses(urdf: Path, Q: np.ndarray) -> np.ndarray:
    """X_BasePanel from adam (CasADi backend). adam roots the model at the URDF's root link
    (world; its root_link argument is deprecated), so the base pose is divided out."""
    pytest.importorskip("casadi")
    adam_casadi = pytest.importorskip("adam.casadi")
    kin_dyn = adam_casadi.KinDynComputations(str(urdf), list(ARM_JOINT_NAMES))
    fk_panel = kin_dyn.forward_kinematics_fun("panel").map(len(Q))
    fk_base = kin_dyn.forward_kinematics_fun("iiwa_link_0")
    H_World = np.eye(4)
    X_WorldBase = np.array(fk_base(H_World, np.zeros(len(ARM_JOINT_NAMES))))
    stacked = np.array(fk_panel(np.tile(H_World, (1, len(Q))), Q.T))  # 4 x 4N
    X_WorldPanel = stacked.reshape(4, len(Q), 4).transpose(1, 0, 2)
    return np.linalg.inv(X_WorldBase) @ X_WorldPanel


def _worst(a: np.ndarray, b: np.ndarray):
    position = np.max(np.linalg.norm(a[:, :3, 3] - b[:, :3, 3], axis=1))
    rotation = np.max(np.abs(a[:, :3, :3] - b[:, :3, :3]))
    return position, rotation


def test_pinocchio_and_adam_agree_on_panel_pose():
    lower, upper = _limits_from_urdf(RIG_URDF)
    Q = _random_configurations(lower, upper)
    pin_model = _Pinocchio(RIG_URDF)
    X_pin = np.array([pin_model.pose(q, "panel") for q in Q])
    X_adam = _adam_poses(RIG_URDF, Q)
    position, rotation = _worst(X_pin, X_adam)
    assert position < 1e-9 and rotation < 1e-9, (position, rotation)
    # Not a degenerate sample: the panel really moves around.
    assert np.ptp(X_pin[:, :3, 3], axis=0).min() > 1.0


def test_kdl_binding_agrees_with_pinocchio_and_adam():
    core = _core()
    model = core.RobotModel(str(RIG_URDF))
    assert model.joint_names == list(ARM_JOINT_NAMES)
    lower, upper = _limits_from_urdf(RIG_URDF)
    np.testing.assert_allclose(model.lower_limits_rad, lower, atol=0)
    np.testing.assert_allclose(model.upper_limits_rad, upper, atol=0)
    Q = _random_configurations(lower, upper)
    X_kdl = model.fk_batch(Q)
    assert X_kdl.shape == (NUM_RANDOM, 4, 4)
    np.testing.assert_allclose(model.fk(Q[17]), X_kdl[17], atol=0)
    pin_model = _Pinocchio(RIG_URDF)
    X_pin = np.array([pin_model.pose(q, "panel") for q in Q])
    X_adam = _adam_poses(RIG_URDF, Q)
    for other, name in ((X_pin, "pinocchio"), (X_adam, "adam")):
        position, rotation = _worst(X_kdl, other)
        assert position < 1e-9 and rotation < 1e-9, (name, position, rotation)


def test_kdl_binding_jacobian_agrees_with_pinocchio():
    core = _core()
    model = core.RobotModel(str(RIG_URDF))
    lower, upper = _limits_from_urdf(RIG_URDF)
    pin_model = _Pinocchio(RIG_URDF)
    for q in _random_configurations(lower, upper, n=50):
        J_kdl = model.jacobian(q)
        assert J_kdl.shape == (6, 7)
        np.testing.assert_allclose(J_kdl, pin_model.jacobian(q), atol=1e-9)


def test_kdl_binding_flange_and_errors(tmp_path):
    core = _core()
    model = core.RobotModel(str(RIG_URDF))
    X_BaseFlange = model.fk(np.zeros(7), frame="iiwa_link_ee")
    np.testing.assert_allclose(X_BaseFlange[:3, 3], [0, 0, FLANGE_HEIGHT_M], atol=1e-9)
    with pytest.raises(ValueError, match=r"shape \(7,\)"):
        model.fk(np.zeros(6))
    with pytest.raises(ValueError, match="NaN"):
        model.fk(np.full(7, np.nan))
    with pytest.raises(ValueError, match=r"\(N, 7\)"):
        model.fk_batch(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="'cart'"):
        model.fk(np.zeros(7), frame="cart")
    with pytest.raises(FileNotFoundError, match="no_such.urdf"):
        core.RobotModel(str(tmp_path / "no_such.urdf"))
    with pytest.raises(ValueError, match="'paddle'"):
        core.RobotModel(str(RIG_URDF), tip_frame="paddle")
    with pytest.raises(ValueError, match="at least 6"):
        core.RobotModel(str(RIG_URDF), tip_frame="iiwa_link_3")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='r'><link name='a'></robot", encoding="utf-8")
    with pytest.raises(ValueError, match="could not parse URDF"):
        core.RobotModel(str(bad))
