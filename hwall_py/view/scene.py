"""The web viewer's scene (viser): everything it shows, set through plain methods, so that a
live ROS feed (ros_source) and the tests drive the same code.

Shown: the rig from its URDF (yourdfpy; primitives only) at the given joint positions, the
board included; the active target (its wall as a thin plate at the wall's yaw, the contact
point green when the controller says reachable, red when not, a door's hinge axis); the
reachable region of the active wall's plane (hwall_py.viz.map_slice's points, as RViz shows
them); the board's reference pose; the tracked head and palm, and the true ones (simulation)
as wire spheres; the scene's walls and doors (hwall_py.vr.scene, in vr_world) placed in the
room through X_VrWorldWorld; and in the side panel the controller's mode, target id, normal
force, door angle and the board's position. Geometry arrives in the robot base (iiwa_link_0)
and is drawn in the URDF's root frame (world, the room) through the rig's fixed mounting.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import viser
import yourdfpy
from viser.extras import ViserUrdf

BASE_FRAME = "iiwa_link_0"
PANEL_LINK = "panel"
MODES = {0: "IDLE", 1: "APPROACH", 2: "HOLD", 3: "DOOR", 4: "UNREACHABLE", 5: "SAFE_STOP"}
BOARD_PREFIX = "x "  # the panel's board position reads "x +0.805 y +0.000 z +0.487" (m, room frame)
WALL_THICKNESS_M = 0.02


LIGHT_SPHERE_SUBDIVISIONS = 1  # 80 triangles, not trimesh's default 1,280
LIGHT_CYLINDER_SECTIONS = 12   # 48 triangles, not 128


def lighten_primitives(urdf) -> int:
    """The URDF's spheres and cylinders with fewer triangles (their colours kept): software
    WebGL's frame time grows with the triangles (docs/viewer.md, what the time is spent on).
    Returns the triangles saved."""
    import trimesh

    saved = 0
    for key, g in list(urdf.scene.geometry.items()):
        if isinstance(g, trimesh.primitives.Sphere):
            light = trimesh.primitives.Sphere(radius=g.primitive.radius, subdivisions=LIGHT_SPHERE_SUBDIVISIONS,
                                              transform=g.primitive.transform)
        elif isinstance(g, trimesh.primitives.Cylinder):
            light = trimesh.primitives.Cylinder(radius=g.primitive.radius, height=g.primitive.height,
                                                sections=LIGHT_CYLINDER_SECTIONS, transform=g.primitive.transform)
        else:
            continue
        if g.visual is not None and getattr(g.visual, "kind", None) == "face":
            light.visual.face_colors = g.visual.face_colors[0]
        saved += len(g.faces) - len(light.faces)
        urdf.scene.geometry[key] = light
    return saved


def _quat_wxyz_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    return (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))


class SessionScene:
    def __init__(self, urdf_path: str, host: str = "127.0.0.1", port: int = 8080, light_rendering: bool = True):
        """Starts the web server on host:port (127.0.0.1 unless asked: docs/architecture.md,
        network inputs). Raises OSError if the port is taken. light_rendering: no environment
        map, no shadows and the rig's round parts with fewer triangles (software WebGL draws a
        frame several times faster; docs/viewer.md)."""
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._lock = threading.Lock()
        if light_rendering:
            self.server.scene.configure_environment_map(None)
            self.server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        self._urdf = yourdfpy.URDF.load(urdf_path)
        if light_rendering:
            lighten_primitives(self._urdf)
        self._rig = ViserUrdf(self.server, self._urdf, root_node_name="/rig")
        self.joint_names = list(self._rig.get_actuated_joint_names())
        X = np.asarray(self._urdf.get_transform(BASE_FRAME, self._urdf.base_link), dtype=float)  # base in the root
        self._R_RootBase, self._p_RootBase = X[:3, :3], X[:3, 3]
        self._base_yaw = math.atan2(X[1, 0], X[0, 0])
        self.server.scene.add_grid("/floor", width=6.0, height=6.0, cell_size=0.5)
        # The first view: the rig and the space in front of it (the user's side, +x of the base).
        self.server.initial_camera.position = (3.2, -2.6, 2.4)
        self.server.initial_camera.look_at = (0.6, 0.0, 0.9)
        gui = self.server.gui
        self.mode_text = gui.add_text("Mode", initial_value="no status", disabled=True)
        self.target_text = gui.add_text("Target", initial_value="none", disabled=True)
        self.force_text = gui.add_text("Normal force (N)", initial_value="-", disabled=True)
        self.door_text = gui.add_text("Door angle (deg)", initial_value="-", disabled=True)
        self.board_text = gui.add_text("Board (m)", initial_value="-", disabled=True)
        self.building_text = gui.add_text("Scene", initial_value="none", disabled=True)
        self.updates = 0
        self._building = None  # hwall_py.vr.scene.Scene
        self._door_leaves: dict[str, object] = {}
        self._nodes: dict[str, object] = {}
        self.set_joints(np.zeros(len(self.joint_names)))

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    def _root(self, p_Base) -> tuple[float, float, float]:
        return tuple(float(v) for v in self._R_RootBase @ np.asarray(p_Base, dtype=float) + self._p_RootBase)

    def set_joints(self, q_rad) -> None:
        """Joint positions (rad) in joint_names' order; the panel's board position follows."""
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (len(self.joint_names),) or not np.all(np.isfinite(q)):
            raise ValueError(f"set_joints: {len(self.joint_names)} finite joint positions "
                             f"({self.joint_names}), got {q_rad!r}")
        with self._lock:
            self._rig.update_cfg(q)
            p = np.asarray(self._urdf.get_transform(PANEL_LINK, self._urdf.base_link))[:3, 3]
            self.board_text.value = f"{BOARD_PREFIX}{p[0]:+.3f} y {p[1]:+.3f} z {p[2]:+.3f}"
            self.updates += 1

    def _node(self, name: str, make, position=None, wxyz=None, visible: bool = True):
        """The scene node `name`, made by make() the first time, then only moved and shown or
        hidden: a node re-made at every message makes the browser rebuild it (its geometry
        and material) each time, which a 100 Hz topic turns into a stalled page."""
        handle = self._nodes.get(name)
        if handle is None:
            handle = self._nodes[name] = make()
        if position is not None:
            handle.position = position
        if wxyz is not None:
            handle.wxyz = wxyz
        if handle.visible != visible:
            handle.visible = visible
        return handle

    def set_status(self, mode: int, target_id: int, reachable: bool, normal_force_n: float, door_angle_rad: float,
                   p_BaseReference=None, yaw_reference_rad: float = 0.0) -> None:
        with self._lock:
            self.mode_text.value = MODES.get(int(mode), f"mode {mode}")
            self.target_text.value = f"{target_id} ({'reachable' if reachable else 'not reachable'})"
            self.force_text.value = f"{normal_force_n:.1f}"
            self.door_text.value = f"{math.degrees(door_angle_rad):.1f}"
            if p_BaseReference is not None:
                scene = self.server.scene
                self._node("/board_reference", lambda: scene.add_box("/board_reference", dimensions=(0.005, 0.4, 0.3),
                                                                     color=(240, 230, 90), opacity=0.35),
                           self._root(p_BaseReference), _quat_wxyz_yaw(self._base_yaw + yaw_reference_rad))

    def set_target(self, kind: int, wall_yaw_rad: float, p_BaseContact, reachable: bool, p_BaseHinge=None) -> None:
        """kind: HapticTarget's NONE 0, STATIC_WALL 1, DOOR 2."""
        with self._lock:
            scene = self.server.scene
            active = kind != 0
            p = self._root(p_BaseContact) if active else None
            self._node("/target/wall", lambda: scene.add_box("/target/wall", dimensions=(0.005, 0.8, 0.8),
                                                             color=(200, 200, 210), opacity=0.3),
                       p, _quat_wxyz_yaw(self._base_yaw + wall_yaw_rad) if active else None, active)
            self._node("/target/reachable", lambda: scene.add_icosphere("/target/reachable", radius=0.02,
                                                                        color=(30, 220, 60), subdivisions=1),
                       p, None, active and reachable)
            self._node("/target/unreachable", lambda: scene.add_icosphere("/target/unreachable", radius=0.02,
                                                                          color=(230, 30, 30), subdivisions=1),
                       p, None, active and not reachable)
            door = kind == 2 and p_BaseHinge is not None
            self._node("/target/hinge", lambda: scene.add_cylinder("/target/hinge", radius=0.01, height=0.8,
                                                                   color=(230, 150, 30)),
                       self._root(p_BaseHinge) if door else None, None, door)

    def set_slice(self, p_BaseReachable_m) -> None:
        """The reachable points of the active wall's plane (hwall_py.viz.map_slice.PlaneSlice.
        reachable_points_m, base frame, (N, 3)); None or no points: hidden."""
        with self._lock:
            points = np.zeros((0, 3)) if p_BaseReachable_m is None else np.asarray(p_BaseReachable_m, dtype=float)
            if points.ndim != 2 or points.shape[1] != 3:
                raise ValueError(f"set_slice: an (N, 3) array of base-frame points, got shape {points.shape}")
            if len(points) == 0:
                self.server.scene.add_point_cloud("/map_slice", np.zeros((1, 3), np.float32), (50, 150, 255),
                                                  visible=False)
                return
            p_Root = points @ self._R_RootBase.T + self._p_RootBase
            self.server.scene.add_point_cloud("/map_slice", p_Root.astype(np.float32), (50, 150, 255),
                                              point_size=0.015, point_shape="square")

    def set_user(self, p_BaseHead, p_BasePalm, tracked: bool) -> None:
        """The tracked head and palm (/hwall/user)."""
        with self._lock:
            scene = self.server.scene
            self._node("/user/head", lambda: scene.add_icosphere("/user/head", radius=0.11, color=(250, 205, 160),
                                                                 subdivisions=2),
                       self._root(p_BaseHead), None, tracked)
            self._node("/user/palm", lambda: scene.add_icosphere("/user/palm", radius=0.04, color=(250, 130, 80),
                                                                 subdivisions=1),
                       self._root(p_BasePalm), None, tracked)

    def set_truth(self, p_BaseHead, p_BasePalm) -> None:
        """The simulated user's true head and palm (/hwall/sim/truth or /hwall/sim/user_truth):
        wire spheres, so that the tracked ones show how far off they are."""
        with self._lock:
            scene = self.server.scene
            self._node("/truth/head", lambda: scene.add_icosphere("/truth/head", radius=0.11, color=(40, 200, 90),
                                                                  wireframe=True, subdivisions=1),
                       self._root(p_BaseHead))
            self._node("/truth/palm", lambda: scene.add_icosphere("/truth/palm", radius=0.04, color=(40, 200, 90),
                                                                  wireframe=True, subdivisions=1),
                       self._root(p_BasePalm))

    def set_building(self, building) -> None:
        """The scene's walls and doors (a hwall_py.vr.scene.Scene, vr_world), drawn once under
        the node /building, hidden until place_building gives X_VrWorldWorld."""
        with self._lock:
            scene = self.server.scene
            self._building = building
            self._building_frame = scene.add_frame("/building", show_axes=False, visible=False)
            for wall in building.walls:
                mid, d = 0.5 * (wall.a_m + wall.b_m), wall.b_m - wall.a_m
                scene.add_box(f"/building/wall_{wall.id}", dimensions=(wall.length_m, WALL_THICKNESS_M, wall.height_m),
                              color=(170, 175, 190), opacity=0.45,
                              position=(float(mid[0]), float(mid[1]), 0.5 * wall.height_m),
                              wxyz=_quat_wxyz_yaw(math.atan2(d[1], d[0])))
            for door in building.doors:
                # The leaf turns about its hinge: a frame at the hinge, the leaf along its x.
                self._door_leaves[door.id] = scene.add_frame(
                    f"/building/door_{door.id}", show_axes=False,
                    position=(float(door.hinge_m[0]), float(door.hinge_m[1]), 0.0),
                    wxyz=_quat_wxyz_yaw(door.closed_toward_rad))
                scene.add_box(f"/building/door_{door.id}/leaf", dimensions=(door.width_m, 0.04, door.height_m),
                              color=(190, 120, 60), opacity=0.8,
                              position=(0.5 * door.width_m, 0.0, 0.5 * door.height_m))
            self.building_text.value = (f"{building.name}: {len(building.walls)} walls, {len(building.doors)} doors "
                                        f"(waiting for vr_world -> world)")

    def place_building(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """X_VrWorldWorld (the tf vr_world -> world, planar): the room's pose in vr_world. The
        building is drawn at its inverse, X_WorldVrWorld."""
        if not all(math.isfinite(v) for v in (x_m, y_m, yaw_rad)):
            raise ValueError(f"place_building: finite x, y, yaw, got {(x_m, y_m, yaw_rad)!r}")
        with self._lock:
            if self._building is None:
                return
            c, s = math.cos(yaw_rad), math.sin(yaw_rad)
            # p_World = R(-yaw) (p_VrWorld - p_VrWorldWorld)
            x_w, y_w = -(c * x_m + s * y_m), -(-s * x_m + c * y_m)
            frame = self._building_frame
            frame.position, frame.wxyz, frame.visible = (x_w, y_w, 0.0), _quat_wxyz_yaw(-yaw_rad), True
            b = self._building
            self.building_text.value = f"{b.name}: {len(b.walls)} walls, {len(b.doors)} doors"

    def set_door_angles(self, angles_rad: dict) -> None:
        """The scene's door leaves opened by these angles (door id -> rad, /hwall/vr/doors)."""
        with self._lock:
            if self._building is None:
                return
            for door in self._building.doors:
                if door.id in angles_rad and math.isfinite(angles_rad[door.id]) and door.id in self._door_leaves:
                    self._door_leaves[door.id].wxyz = _quat_wxyz_yaw(
                        door.closed_toward_rad + door.opens_sign * float(angles_rad[door.id]))

    def close(self) -> None:
        self.server.stop()


__all__ = ["BOARD_PREFIX", "MODES", "SessionScene"]
