"""The web viewer's scene (viser): everything it shows, set through plain methods, so that a
live ROS feed (ros_source) and the tests drive the same code.

Shown: the rig from its URDF (yourdfpy; primitives only) at the given joint positions, the
board included; the active target (its wall as a thin plate at the wall's yaw, the contact
point green when the controller says reachable, red when not, a door's hinge axis); the
board's reference pose; the tracked head and palm; and in the side panel the controller's
mode, target id, normal force and door angle. Geometry arrives in the robot base
(iiwa_link_0) and is drawn in the URDF's root frame (world) through the rig's fixed mounting.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import viser
import yourdfpy
from viser.extras import ViserUrdf

BASE_FRAME = "iiwa_link_0"
MODES = {0: "IDLE", 1: "APPROACH", 2: "HOLD", 3: "DOOR", 4: "UNREACHABLE", 5: "SAFE_STOP"}


def _quat_wxyz_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    return (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))


class SessionScene:
    def __init__(self, urdf_path: str, host: str = "127.0.0.1", port: int = 8080):
        """Starts the web server on host:port (127.0.0.1 unless asked: docs/architecture.md,
        network inputs). Raises OSError if the port is taken."""
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._lock = threading.Lock()
        urdf = yourdfpy.URDF.load(urdf_path)
        self._rig = ViserUrdf(self.server, urdf, root_node_name="/rig")
        self.joint_names = list(self._rig.get_actuated_joint_names())
        X = np.asarray(urdf.get_transform(BASE_FRAME, urdf.base_link), dtype=float)  # base in the root
        self._R_RootBase, self._p_RootBase = X[:3, :3], X[:3, 3]
        self._base_yaw = math.atan2(X[1, 0], X[0, 0])
        self.server.scene.add_grid("/floor", width=4.0, height=4.0, cell_size=0.5)
        gui = self.server.gui
        self.mode_text = gui.add_text("Mode", initial_value="no status", disabled=True)
        self.target_text = gui.add_text("Target", initial_value="none", disabled=True)
        self.force_text = gui.add_text("Normal force (N)", initial_value="-", disabled=True)
        self.door_text = gui.add_text("Door angle (deg)", initial_value="-", disabled=True)
        self.updates = 0
        self.set_joints(np.zeros(len(self.joint_names)))

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    def _root(self, p_Base) -> tuple[float, float, float]:
        return tuple(float(v) for v in self._R_RootBase @ np.asarray(p_Base, dtype=float) + self._p_RootBase)

    def set_joints(self, q_rad) -> None:
        """Joint positions (rad) in joint_names' order."""
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (len(self.joint_names),) or not np.all(np.isfinite(q)):
            raise ValueError(f"set_joints: {len(self.joint_names)} finite joint positions "
                             f"({self.joint_names}), got {q_rad!r}")
        with self._lock:
            self._rig.update_cfg(q)
            self.updates += 1

    def set_status(self, mode: int, target_id: int, reachable: bool, normal_force_n: float, door_angle_rad: float,
                   p_BaseReference=None, yaw_reference_rad: float = 0.0) -> None:
        with self._lock:
            self.mode_text.value = MODES.get(int(mode), f"mode {mode}")
            self.target_text.value = f"{target_id} ({'reachable' if reachable else 'not reachable'})"
            self.force_text.value = f"{normal_force_n:.1f}"
            self.door_text.value = f"{math.degrees(door_angle_rad):.1f}"
            if p_BaseReference is not None:
                self.server.scene.add_box("/board_reference", dimensions=(0.005, 0.4, 0.3), color=(240, 230, 90),
                                          opacity=0.35, position=self._root(p_BaseReference),
                                          wxyz=_quat_wxyz_yaw(self._base_yaw + yaw_reference_rad))

    def set_target(self, kind: int, wall_yaw_rad: float, p_BaseContact, reachable: bool, p_BaseHinge=None) -> None:
        """kind: HapticTarget's NONE 0, STATIC_WALL 1, DOOR 2."""
        with self._lock:
            scene = self.server.scene
            if kind == 0:
                for name in ("/target/wall", "/target/point", "/target/hinge"):
                    scene.add_box(name, dimensions=(1e-4, 1e-4, 1e-4), visible=False)
                return
            yaw = self._base_yaw + wall_yaw_rad
            scene.add_box("/target/wall", dimensions=(0.005, 0.8, 0.8), color=(200, 200, 210), opacity=0.3,
                          position=self._root(p_BaseContact), wxyz=_quat_wxyz_yaw(yaw))
            scene.add_icosphere("/target/point", radius=0.02, color=(30, 220, 60) if reachable else (230, 30, 30),
                                position=self._root(p_BaseContact))
            if kind == 2 and p_BaseHinge is not None:
                scene.add_cylinder("/target/hinge", radius=0.01, height=0.8, color=(230, 150, 30),
                                   position=self._root(p_BaseHinge))
            else:
                scene.add_box("/target/hinge", dimensions=(1e-4, 1e-4, 1e-4), visible=False)

    def set_user(self, p_BaseHead, p_BasePalm, tracked: bool) -> None:
        with self._lock:
            scene = self.server.scene
            scene.add_icosphere("/user/head", radius=0.11, color=(250, 205, 160), visible=tracked,
                                position=self._root(p_BaseHead))
            scene.add_icosphere("/user/palm", radius=0.04, color=(250, 130, 80), visible=tracked,
                                position=self._root(p_BasePalm))

    def close(self) -> None:
        self.server.stop()


__all__ = ["MODES", "SessionScene"]
