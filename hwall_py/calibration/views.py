"""Captured calibration views as one .npz (`hwall calibrate camera --save-views / --views`).

Arrays: cloud_<k> (N x 3 float32, the camera's optical frame, NaN allowed), q_rad (K x J),
tau_J_Nm (K x J: the measured joint torques, the joint states' effort), joint_names (J), X_BaseCamera_guess (4 x 4: the optical frame in the base frame, as tf had it),
X_RootOptical (4 x 4: the optical frame in the camera's tf root), base_frame, root_frame,
optical_frame.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Views:
    clouds: list[np.ndarray] = field(default_factory=list)
    q_rad: list[np.ndarray] = field(default_factory=list)
    tau_J_Nm: list[np.ndarray] = field(default_factory=list)
    joint_names: list[str] = field(default_factory=list)
    X_BaseCamera_guess: np.ndarray = field(default_factory=lambda: np.eye(4))
    X_RootOptical: np.ndarray = field(default_factory=lambda: np.eye(4))
    base_frame: str = "iiwa_link_0"
    root_frame: str = "camera_link"
    optical_frame: str = "camera_depth_optical_frame"


def save(path: Path, v: Views) -> None:
    arrays = {f"cloud_{k}": np.asarray(c, dtype=np.float32) for k, c in enumerate(v.clouds)}
    np.savez_compressed(path, q_rad=np.asarray(v.q_rad, dtype=float).reshape(len(v.q_rad), -1),
                        tau_J_Nm=np.asarray(v.tau_J_Nm, dtype=float).reshape(len(v.tau_J_Nm), -1),
                        joint_names=np.asarray(v.joint_names), X_BaseCamera_guess=v.X_BaseCamera_guess,
                        X_RootOptical=v.X_RootOptical, base_frame=v.base_frame, root_frame=v.root_frame,
                        optical_frame=v.optical_frame, **arrays)


def load(path: Path) -> Views:
    try:
        data = np.load(path, allow_pickle=False)
    except OSError as e:
        raise ValueError(f"{path}: cannot read the views ({e}); give a file written by --save-views")
    need = ("q_rad", "tau_J_Nm", "joint_names", "X_BaseCamera_guess", "X_RootOptical")
    missing = [k for k in need if k not in data.files]
    if missing:
        raise ValueError(f"{path}: not a views file (lacks {', '.join(missing)}; written by --save-views)")
    q = data["q_rad"]
    clouds = []
    for k in range(q.shape[0]):
        if f"cloud_{k}" not in data.files:
            raise ValueError(f"{path}: {q.shape[0]} joint states but no cloud_{k}")
        clouds.append(data[f"cloud_{k}"])
    return Views(clouds=clouds, q_rad=list(q), tau_J_Nm=list(data["tau_J_Nm"]), joint_names=[str(n) for n in data["joint_names"]],
                 X_BaseCamera_guess=data["X_BaseCamera_guess"], X_RootOptical=data["X_RootOptical"],
                 base_frame=str(data["base_frame"]), root_frame=str(data["root_frame"]),
                 optical_frame=str(data["optical_frame"]))
