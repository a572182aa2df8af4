"""`hwall calibrate camera` (hwall_py/calibration): the file it writes and read back, and its
refusals: each exits 2 with the reason and writes nothing. Views are synthetic: the rig's
surfaces (hwall_py._core.sample_robot_surface) facing a known camera, in its optical frame."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

_core = pytest.importorskip("hwall_py._core", reason="hwall_py._core is built by `make build`")

from hwall_py import cli  # noqa: E402
from hwall_py.calibration import extrinsics  # noqa: E402
from hwall_py.calibration import views as views_io  # noqa: E402
from hwall_py.calibration.cli import DEFAULT_URDF, JOINT_NAMES  # noqa: E402

POSES_DEG = [[0, 30, 0, -90, 0, -30, 0], [35, 40, 0, -75, 0, -35, 0], [-35, 20, 20, -100, 0, -40, 30],
             [10, 55, -20, -60, 30, -20, -30]]


def look_at(eye, target) -> np.ndarray:
    """The optical frame (z forward, x right, y down) at eye looking at target, base frame."""
    z = np.asarray(target, float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = eye
    return X


def pose(t_m, axis, angle_deg) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    th = np.radians(angle_deg)
    X = np.eye(4)
    X[:3, :3] = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K
    X[:3, 3] = t_m
    return X


# Behind and beside the robot, as the simulated Kinect (base frame: the world's minus 0.84 m in z).
X_TRUE = look_at(np.array([-0.8, 0.7, 1.06]), [1.3, 0.0, 0.26])
X_ROOT_OPTICAL = np.eye(4)
X_ROOT_OPTICAL[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # camera_link -> optical (ROS)


def synthetic_views(n: int, robot: bool = True, seed: int = 3) -> views_io.Views:
    rng = np.random.default_rng(seed)
    v = views_io.Views(joint_names=list(JOINT_NAMES), X_RootOptical=X_ROOT_OPTICAL,
                       X_BaseCamera_guess=X_TRUE @ pose([0.03, -0.02, 0.015], [0.3, 1.0, -0.4], 2.0))
    eye = X_TRUE[:3, 3]
    for q_deg in POSES_DEG[:n]:
        q = np.radians(q_deg)
        if robot:
            p, normal = _core.sample_robot_surface(str(DEFAULT_URDF), JOINT_NAMES, q, 0.006)
            p = p[np.einsum("ij,ij->i", normal, eye - p) > 0]
        else:  # a wall 1 m beyond the robot: nothing of it near the arm
            p = np.column_stack([np.full(20000, 2.5), rng.uniform(-1, 1, 20000), rng.uniform(-0.8, 1.0, 20000)])
        p_cam = (p - X_TRUE[:3, 3]) @ X_TRUE[:3, :3]  # base -> optical frame
        p_cam = p_cam + rng.normal(0.0, 0.002, p_cam.shape)
        p_cam = np.vstack([p_cam, np.full((100, 3), np.nan)]).astype(np.float32)
        v.clouds.append(p_cam)
        v.q_rad.append(q)
        v.tau_J_Nm.append(np.zeros(7))
    return v


def calibrate(tmp_path, views: views_io.Views, *extra: str):
    path = tmp_path / "views.npz"
    views_io.save(path, views)
    out = tmp_path / "camera.yaml"
    code = cli.main(["calibrate", "camera", "-o", str(out), "--views", str(path), *extra])
    return code, out


def test_a_known_offset_is_found_and_written_as_the_camera_root_in_the_base(tmp_path, capsys):
    code, out = calibrate(tmp_path, synthetic_views(4))
    assert code == 0, capsys.readouterr().err
    assert "wrote" in capsys.readouterr().out
    parent, child, X_BaseRoot = extrinsics.read(out)
    assert (parent, child) == ("iiwa_link_0", "camera_link")
    X_BaseOptical = X_BaseRoot @ X_ROOT_OPTICAL
    assert np.linalg.norm(X_BaseOptical[:3, 3] - X_TRUE[:3, 3]) < 0.003
    cos = (np.trace(X_BaseOptical[:3, :3].T @ X_TRUE[:3, :3]) - 1) / 2
    assert np.degrees(np.arccos(min(1.0, cos))) < 0.2
    # camera_pose (x y z yaw pitch roll) is the same transform.
    import yaml

    values = [float(x) for x in yaml.safe_load(out.read_text())["camera_pose"].split()]
    yaw, pitch, roll = values[3:]
    Rz = pose([0, 0, 0], [0, 0, 1], np.degrees(yaw))[:3, :3]
    Ry = pose([0, 0, 0], [0, 1, 0], np.degrees(pitch))[:3, :3]
    Rx = pose([0, 0, 0], [1, 0, 0], np.degrees(roll))[:3, :3]
    np.testing.assert_allclose(values[:3], X_BaseRoot[:3, 3], atol=1e-6)
    np.testing.assert_allclose(Rz @ Ry @ Rx, X_BaseRoot[:3, :3], atol=1e-6)


def test_too_few_poses_are_refused_and_nothing_is_written(tmp_path, capsys):
    code, out = calibrate(tmp_path, synthetic_views(2))
    assert code == 2
    err = capsys.readouterr().err
    assert "too_few_views" in err and "at least 3" in err and "nothing written" in err
    assert not out.exists()


def test_clouds_without_the_robot_are_refused_and_an_old_file_is_kept(tmp_path, capsys):
    out = tmp_path / "camera.yaml"
    out.write_text("old calibration\n")
    code, _ = calibrate(tmp_path, synthetic_views(4, robot=False))
    assert code == 2
    assert "no_robot_points" in capsys.readouterr().err
    assert out.read_text() == "old calibration\n"


def test_a_file_that_is_not_views_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, something=np.zeros(3))
    code = cli.main(["calibrate", "camera", "-o", str(tmp_path / "c.yaml"), "--views", str(bad)])
    assert code == 2
    assert "not a views file" in capsys.readouterr().err


def test_live_without_a_ros_master_says_so(tmp_path):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    r = subprocess.run([sys.executable, "-m", "hwall_py.cli", "calibrate", "camera", "-o", str(tmp_path / "c.yaml")],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2, r.stderr
    assert "no ROS master" in r.stderr and "--views" in r.stderr
    assert not (tmp_path / "c.yaml").exists()


def test_the_calibration_file_reader_names_what_is_missing(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("parent_frame: iiwa_link_0\n")
    with pytest.raises(ValueError, match="needs the keys"):
        extrinsics.read(f)
    with pytest.raises(ValueError, match="cannot read"):
        extrinsics.read(tmp_path / "missing.yaml")


ROOT = Path(__file__).resolve().parents[2]


def test_a_real_arm_is_not_moved_without_the_explicit_option(tmp_path, ros_master):
    r = subprocess.run([sys.executable, "-m", "hwall_py.cli", "calibrate", "camera", "-o", str(tmp_path / "c.yaml")],
                       capture_output=True, text=True, timeout=120, env=ros_master)
    assert r.returncode == 2, r.stderr
    assert "MOVE THE REAL ARM" in r.stderr and "--move-real-robot" in r.stderr and "--no-move" in r.stderr
    assert not (tmp_path / "c.yaml").exists()
    import rosgraph

    publishers = rosgraph.Master("/check", master_uri=ros_master["ROS_MASTER_URI"]).getSystemState()[0]
    assert not [topic for topic, _ in publishers if topic == "/hwall/target"], "a target was advertised"
