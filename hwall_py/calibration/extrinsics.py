"""The camera calibration file: where the camera's tf root is in the robot's base frame.

Written by `hwall calibrate camera`; read by scripts/hwall_camera_pose, which the launch files
start with camera_calibration:=FILE to publish it as a static transform (parent_frame ->
child_frame). The same transform is also written as the launch files' camera_pose string
("x y z yaw pitch roll", tf2's static_transform_publisher order), for camera_pose:="...".
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

KEYS = ("parent_frame", "child_frame", "translation_m", "rotation_xyzw")


def quaternion_xyzw(R: np.ndarray) -> list[float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (w >= 0)."""
    m = np.asarray(R, dtype=float)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0
    y = math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0
    z = math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0
    x = math.copysign(x, m[2, 1] - m[1, 2])
    y = math.copysign(y, m[0, 2] - m[2, 0])
    z = math.copysign(z, m[1, 0] - m[0, 1])
    q = np.array([x, y, z, w])
    return list(q / np.linalg.norm(q))


def rotation_from_xyzw(q) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def yaw_pitch_roll(R: np.ndarray) -> tuple[float, float, float]:
    """R = Rz(yaw) Ry(pitch) Rx(roll): static_transform_publisher's 'x y z yaw pitch roll'."""
    yaw = math.atan2(R[1, 0], R[0, 0])
    pitch = math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2]))
    roll = math.atan2(R[2, 1], R[2, 2])
    return yaw, pitch, roll


def write(path: Path, X_BaseRoot: np.ndarray, parent_frame: str, child_frame: str, header: list[str],
          fit: dict) -> None:
    """Writes the file (a temporary one first, renamed: a failure leaves no half file)."""
    t = X_BaseRoot[:3, 3]
    q = quaternion_xyzw(X_BaseRoot[:3, :3])
    yaw, pitch, roll = yaw_pitch_roll(X_BaseRoot[:3, :3])
    lines = [f"# {h}" for h in header]
    lines += [
        f"parent_frame: {parent_frame}",
        f"child_frame: {child_frame}",
        f"translation_m: [{t[0]:.6f}, {t[1]:.6f}, {t[2]:.6f}]",
        f"rotation_xyzw: [{q[0]:.8f}, {q[1]:.8f}, {q[2]:.8f}, {q[3]:.8f}]",
        "# the same transform as the launch files' camera_pose argument (x y z yaw pitch roll, m and rad):",
        f'camera_pose: "{t[0]:.6f} {t[1]:.6f} {t[2]:.6f} {yaw:.8f} {pitch:.8f} {roll:.8f}"',
        "fit:",
    ]
    lines += [f"  {k}: {v}" for k, v in fit.items()]
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def read(path: Path) -> tuple[str, str, np.ndarray]:
    """(parent_frame, child_frame, X_ParentChild 4 x 4); ValueError naming what is wrong."""
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as e:
        raise ValueError(f"{path}: cannot read the camera calibration ({e.strerror}); run `hwall calibrate camera -o {path}`")
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not YAML ({e})")
    if not isinstance(data, dict) or any(k not in data for k in KEYS):
        raise ValueError(f"{path}: a camera calibration needs the keys {', '.join(KEYS)} "
                         f"(written by `hwall calibrate camera`)")
    t = np.asarray(data["translation_m"], dtype=float)
    q = np.asarray(data["rotation_xyzw"], dtype=float)
    if t.shape != (3,) or q.shape != (4,) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(q)) \
            or abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise ValueError(f"{path}: translation_m must be 3 numbers and rotation_xyzw a unit quaternion (4 numbers)")
    X = np.eye(4)
    X[:3, :3] = rotation_from_xyzw(q)
    X[:3, 3] = t
    return str(data["parent_frame"]), str(data["child_frame"]), X
