"""The web viewer's scene: everything it shows, set through plain methods, so that a
live ROS feed (ros_source), a replay and the tests drive the same code.

Shown: the rig from its URDF (hwall_py.view.rig_model: light meshes, cached on disk) at the
given joint positions, the board included; the active target (its wall as a thin plate at the
wall's yaw, the contact point green when the controller says reachable, red when not, a door's
hinge axis); the reachable region of the active wall's plane (hwall_py.viz.map_slice's points,
as RViz shows them); the board's reference pose; the tracked head and palm, and the true ones
(simulation) as wire spheres; the scene's walls and doors (hwall_py.vr.scene, in vr_world)
placed in the room through X_VrWorldWorld; and in the side panel the controller's mode, target
id, normal force, door angle and the board's position. Geometry arrives in the robot base
(iiwa_link_0) and is drawn in the URDF's root frame (world, the room) through the rig's fixed
mounting.

How updates reach the browser: the setters only keep the latest value of each kind (a ROS
callback at 1 kHz costs a dict write, nothing is sent from it). A drawing thread, update_hz
(60) times a second, takes what changed since its last turn and sends it in one batch (one
websocket message per page, hwall_py.view.web): the rig's moving joints only where their
transform changed, the markers that moved, and the panel's texts that changed, these at most
TEXT_HZ (10) times a second (no person reads faster). flush() is that turn, callable directly
(the tests).
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np

from hwall_py.view.rig_model import load_model
from hwall_py.view.web import ViewServer

BASE_FRAME = "iiwa_link_0"
PANEL_LINK = "panel"
MODES = {0: "IDLE", 1: "APPROACH", 2: "HOLD", 3: "DOOR", 4: "UNREACHABLE", 5: "SAFE_STOP"}
BOARD_PREFIX = "x "  # the panel's board position reads "x +0.805 y +0.000 z +0.487" (m, room frame)
WALL_THICKNESS_M = 0.02
UPDATE_HZ = 60.0  # drawing turns per second (a browser shows no more)
TEXT_HZ = 10.0    # panel text updates per second at most
POSE_EPS = 1e-7   # a link transform closer than this (m, and rotation-matrix entries) is unchanged


def _quat_wxyz_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    return (math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad))


def wxyz_of_matrix(R) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z, w >= 0) of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = (0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = ((R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s)
    sign = -1.0 if q[0] < 0 else 1.0
    n = sign / math.sqrt(sum(c * c for c in q))
    return tuple(float(c * n) for c in q)


class SessionScene:
    def __init__(self, urdf_path: str, host: str = "127.0.0.1", port: int = 8080, update_hz: float = UPDATE_HZ,
                 cache_dir=None, draw_thread: bool = True):
        """Starts the web server on host:port (127.0.0.1 unless asked: docs/architecture.md,
        network inputs). Raises OSError if the port is taken. cache_dir: the rig cache
        (rig_model.default_cache_dir() if None). draw_thread False: nothing is sent until
        flush() is called (tests)."""
        if not update_hz > 0:
            raise ValueError(f"SessionScene: update_hz must be > 0, got {update_hz!r}")
        self.rig, self.rig_from_cache = load_model(urdf_path, cache_dir)
        self.server = ViewServer(host=host, port=port)
        self._lock = threading.Lock()        # guards _pending
        self._draw_lock = threading.RLock()  # one drawer at a time (the thread, flush(), set_building)
        self._pending: dict[str, tuple] = {}
        self.joint_names = list(self.rig.joint_names)
        self._panel = self.rig.index(PANEL_LINK)
        X = self.rig.world_transforms(np.zeros(len(self.joint_names)))[self.rig.index(BASE_FRAME)]
        self._R_RootBase, self._p_RootBase = X[:3, :3], X[:3, 3]
        self._base_yaw = math.atan2(X[1, 0], X[0, 0])
        self._add_rig()
        self.server.add_grid("/floor", size_m=6.0, cell_m=0.5)
        # The first view (the page's camera, viewer.js): the rig and the user's side, +x of the base.
        gui = self.server.gui
        self.mode_text = gui.add_text("Mode", initial_value="no status", disabled=True)
        self.target_text = gui.add_text("Target", initial_value="none", disabled=True)
        self.force_text = gui.add_text("Normal force (N)", initial_value="-", disabled=True)
        self.door_text = gui.add_text("Door angle (deg)", initial_value="-", disabled=True)
        self.board_text = gui.add_text("Board (m)", initial_value="-", disabled=True)
        self.building_text = gui.add_text("Scene", initial_value="none", disabled=True)
        self._texts: dict[int, tuple] = {}  # id(handle) -> (handle, the value to show)
        self._shown: dict[int, str] = {}    # id(handle) -> the value sent
        self._next_text_s = 0.0
        self.updates = 0  # drawing turns that moved the rig
        self._building = None  # hwall_py.vr.scene.Scene
        self._building_frame = None
        self._door_leaves: dict[str, object] = {}
        self._nodes: dict[str, object] = {}
        self.set_joints(np.zeros(len(self.joint_names)))
        self.flush()
        self._stop = threading.Event()
        self._period_s = 1.0 / update_hz
        self._thread = None
        if draw_thread:
            self._thread = threading.Thread(target=self._run, daemon=True, name="hwall-view-draw")
            self._thread.start()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    # ---- the rig ---------------------------------------------------------------------------

    def _add_rig(self) -> None:
        server, rig = self.server, self.rig
        self._local = rig.local_transforms(np.zeros(len(rig.joint_names)))
        self._frames = []
        with server.atomic():
            for i, name in enumerate(rig.links):
                wxyz, position = self._pose(self._local[i])
                self._frames.append(server.add_frame(name, wxyz=wxyz, position=position))
            for name, v, f, rgb, opacity in zip(rig.mesh_nodes, rig.mesh_vertices, rig.mesh_faces, rig.mesh_rgb,
                                               rig.mesh_opacity):
                server.add_mesh(name, v, f, rgb=tuple(int(c) for c in rgb), opacity=float(opacity))
        self._moving = np.flatnonzero(rig.actuated >= 0)

    @staticmethod
    def _pose(T):
        return wxyz_of_matrix(T[:3, :3]), tuple(float(c) for c in T[:3, 3])

    def _root(self, p_Base) -> tuple[float, float, float]:
        return tuple(float(v) for v in self._R_RootBase @ np.asarray(p_Base, dtype=float) + self._p_RootBase)

    # ---- setters: keep the latest value; the drawing turn sends it --------------------------

    def _keep(self, kind: str, *args) -> None:
        with self._lock:
            self._pending[kind] = args

    def set_joints(self, q_rad) -> None:
        """Joint positions (rad) in joint_names' order; the panel's board position follows."""
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (len(self.joint_names),) or not np.all(np.isfinite(q)):
            raise ValueError(f"set_joints: {len(self.joint_names)} finite joint positions "
                             f"({self.joint_names}), got {q_rad!r}")
        self._keep("joints", q.copy())

    def set_status(self, mode: int, target_id: int, reachable: bool, normal_force_n: float, door_angle_rad: float,
                   p_BaseReference=None, yaw_reference_rad: float = 0.0) -> None:
        self._keep("status", mode, target_id, reachable, normal_force_n, door_angle_rad, p_BaseReference,
                   yaw_reference_rad)

    def set_target(self, kind: int, wall_yaw_rad: float, p_BaseContact, reachable: bool, p_BaseHinge=None) -> None:
        """kind: HapticTarget's NONE 0, STATIC_WALL 1, DOOR 2."""
        self._keep("target", kind, wall_yaw_rad, p_BaseContact, reachable, p_BaseHinge)

    def set_slice(self, p_BaseReachable_m) -> None:
        """The reachable points of the active wall's plane (hwall_py.viz.map_slice.PlaneSlice.
        reachable_points_m, base frame, (N, 3)); None or no points: hidden."""
        points = np.zeros((0, 3)) if p_BaseReachable_m is None else np.asarray(p_BaseReachable_m, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"set_slice: an (N, 3) array of base-frame points, got shape {points.shape}")
        self._keep("slice", points)

    def set_user(self, p_BaseHead, p_BasePalm, tracked: bool) -> None:
        """The tracked head and palm (/hwall/user)."""
        self._keep("user", p_BaseHead, p_BasePalm, tracked)

    def set_truth(self, p_BaseHead, p_BasePalm) -> None:
        """The simulated user's true head and palm (/hwall/sim/truth or /hwall/sim/user_truth):
        wire spheres, so that the tracked ones show how far off they are."""
        self._keep("truth", p_BaseHead, p_BasePalm)

    def place_building(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """X_VrWorldWorld (the tf vr_world -> world, planar): the room's pose in vr_world. The
        building is drawn at its inverse, X_WorldVrWorld."""
        if not all(math.isfinite(v) for v in (x_m, y_m, yaw_rad)):
            raise ValueError(f"place_building: finite x, y, yaw, got {(x_m, y_m, yaw_rad)!r}")
        self._keep("placement", x_m, y_m, yaw_rad)

    def set_door_angles(self, angles_rad: dict) -> None:
        """The scene's door leaves opened by these angles (door id -> rad, /hwall/vr/doors)."""
        with self._lock:
            merged = dict(self._pending.get("doors", ({},))[0])
            merged.update(angles_rad)
            self._pending["doors"] = (merged,)

    # ---- the drawing turn -------------------------------------------------------------------

    def flush(self) -> dict[str, int]:
        """Sends what changed since the last turn, in one batch. Returns what was sent:
        {"frames": rig links moved, "texts": panel texts changed, "kinds": setters applied}."""
        with self._lock:
            pending, self._pending = self._pending, {}
        sent = {"frames": 0, "texts": 0, "kinds": len(pending)}
        with self._draw_lock, self.server.atomic():
            for kind, args in pending.items():
                if kind == "joints":
                    sent["frames"] = self._draw_joints(*args)
                else:
                    getattr(self, f"_draw_{kind}")(*args)
            sent["texts"] = self._send_texts()
        return sent

    def _run(self) -> None:
        next_s = time.monotonic()
        warned = False
        while not self._stop.is_set():
            next_s += self._period_s
            try:
                self.flush()
            except Exception as e:  # a bad value must not end the drawing; said once
                if not warned:
                    print(f"hwall view: a drawing turn failed ({type(e).__name__}: {e}); drawing goes on",
                          file=sys.stderr)
                    warned = True
            delay = next_s - time.monotonic()
            if delay < 0:
                next_s = time.monotonic()  # late (a loaded machine): no burst to catch up
            self._stop.wait(max(0.0, delay))

    def _text(self, handle, value: str) -> None:
        self._texts[id(handle)] = (handle, value)

    def _send_texts(self) -> int:
        now = time.monotonic()
        changed = [(k, h, v) for k, (h, v) in self._texts.items() if self._shown.get(k) != v]
        if not changed or now < self._next_text_s:
            return 0
        self._next_text_s = now + 1.0 / TEXT_HZ
        for key, handle, value in changed:
            handle.value = value
            self._shown[key] = value
        return len(changed)

    def _draw_joints(self, q) -> int:
        local = self.rig.local_transforms(q)
        moved = 0
        for i in self._moving:
            if np.abs(local[i] - self._local[i]).max() > POSE_EPS:
                self._frames[i].wxyz, self._frames[i].position = self._pose(local[i])
                self._local[i] = local[i]
                moved += 1
        if moved:
            self.updates += 1
        world = self._local[0].copy()
        chain, i = [], self._panel
        while i >= 0:
            chain.append(i)
            i = int(self.rig.parent[i])
        for i in reversed(chain[:-1]):
            world = world @ self._local[i]
        p = world[:3, 3]
        self._text(self.board_text, f"{BOARD_PREFIX}{p[0]:+.3f} y {p[1]:+.3f} z {p[2]:+.3f}")
        return moved

    def _node(self, name: str, make, position=None, wxyz=None, visible: bool = True):
        """The scene node `name`, made by make() the first time, then only moved and shown or
        hidden (and only when that changes): a node re-made at every message makes the browser
        rebuild it (its geometry and material) each time."""
        handle = self._nodes.get(name)
        if handle is None:
            handle = self._nodes[name] = make()
        if position is not None and tuple(handle.position) != tuple(position):
            handle.position = position
        if wxyz is not None and tuple(handle.wxyz) != tuple(wxyz):
            handle.wxyz = wxyz
        if handle.visible != visible:
            handle.visible = visible
        return handle

    def _draw_status(self, mode, target_id, reachable, normal_force_n, door_angle_rad, p_BaseReference,
                     yaw_reference_rad) -> None:
        self._text(self.mode_text, MODES.get(int(mode), f"mode {mode}"))
        self._text(self.target_text, f"{target_id} ({'reachable' if reachable else 'not reachable'})")
        self._text(self.force_text, f"{normal_force_n:.1f}")
        self._text(self.door_text, f"{math.degrees(door_angle_rad):.1f}")
        if p_BaseReference is not None:
            scene = self.server
            self._node("/board_reference", lambda: scene.add_box("/board_reference", dimensions=(0.005, 0.4, 0.3),
                                                                 rgb=(240, 230, 90), opacity=0.35),
                       self._root(p_BaseReference), _quat_wxyz_yaw(self._base_yaw + yaw_reference_rad))

    def _draw_target(self, kind, wall_yaw_rad, p_BaseContact, reachable, p_BaseHinge) -> None:
        scene = self.server
        active = kind != 0
        p = self._root(p_BaseContact) if active else None
        self._node("/target/wall", lambda: scene.add_box("/target/wall", dimensions=(0.005, 0.8, 0.8),
                                                         rgb=(200, 200, 210), opacity=0.3),
                   p, _quat_wxyz_yaw(self._base_yaw + wall_yaw_rad) if active else None, active)
        self._node("/target/reachable", lambda: scene.add_sphere("/target/reachable", radius=0.02,
                                                                 rgb=(30, 220, 60), detail=1),
                   p, None, active and reachable)
        self._node("/target/unreachable", lambda: scene.add_sphere("/target/unreachable", radius=0.02,
                                                                   rgb=(230, 30, 30), detail=1),
                   p, None, active and not reachable)
        door = kind == 2 and p_BaseHinge is not None
        self._node("/target/hinge", lambda: scene.add_cylinder("/target/hinge", radius=0.01, height=0.8,
                                                               rgb=(230, 150, 30)),
                   self._root(p_BaseHinge) if door else None, None, door)

    def _draw_slice(self, points) -> None:
        if len(points) == 0:
            self.server.add_points("/map_slice", np.zeros((0, 3)), (50, 150, 255), size_m=0.015, visible=False)
            return
        p_Root = points @ self._R_RootBase.T + self._p_RootBase
        self.server.add_points("/map_slice", p_Root, (50, 150, 255), size_m=0.015)

    def _draw_user(self, p_BaseHead, p_BasePalm, tracked) -> None:
        scene = self.server
        self._node("/user/head", lambda: scene.add_sphere("/user/head", radius=0.11, rgb=(250, 205, 160), detail=2),
                   self._root(p_BaseHead), None, tracked)
        self._node("/user/palm", lambda: scene.add_sphere("/user/palm", radius=0.04, rgb=(250, 130, 80), detail=1),
                   self._root(p_BasePalm), None, tracked)

    def _draw_truth(self, p_BaseHead, p_BasePalm) -> None:
        scene = self.server
        self._node("/truth/head", lambda: scene.add_sphere("/truth/head", radius=0.11, rgb=(40, 200, 90),
                                                           wireframe=True, detail=1),
                   self._root(p_BaseHead))
        self._node("/truth/palm", lambda: scene.add_sphere("/truth/palm", radius=0.04, rgb=(40, 200, 90),
                                                           wireframe=True, detail=1),
                   self._root(p_BasePalm))

    def set_building(self, building) -> None:
        """The scene's walls and doors (a hwall_py.vr.scene.Scene, vr_world), drawn once (now)
        under the node /building, hidden until place_building gives X_VrWorldWorld."""
        with self._draw_lock, self.server.atomic():
            scene = self.server
            self._building = building
            self._building_frame = scene.add_frame("/building", visible=False)
            for wall in building.walls:
                mid, d = 0.5 * (wall.a_m + wall.b_m), wall.b_m - wall.a_m
                scene.add_box(f"/building/wall_{wall.id}", dimensions=(wall.length_m, WALL_THICKNESS_M, wall.height_m),
                              rgb=(170, 175, 190), opacity=0.45,
                              position=(float(mid[0]), float(mid[1]), 0.5 * wall.height_m),
                              wxyz=_quat_wxyz_yaw(math.atan2(d[1], d[0])))
            for door in building.doors:
                # The leaf turns about its hinge: a frame at the hinge, the leaf along its x.
                self._door_leaves[door.id] = scene.add_frame(
                    f"/building/door_{door.id}",
                    position=(float(door.hinge_m[0]), float(door.hinge_m[1]), 0.0),
                    wxyz=_quat_wxyz_yaw(door.closed_toward_rad))
                scene.add_box(f"/building/door_{door.id}/leaf", dimensions=(door.width_m, 0.04, door.height_m),
                              rgb=(190, 120, 60), opacity=0.8,
                              position=(0.5 * door.width_m, 0.0, 0.5 * door.height_m))
            self._text(self.building_text, f"{building.name}: {len(building.walls)} walls, {len(building.doors)} "
                                           f"doors (waiting for vr_world -> world)")

    def _draw_placement(self, x_m, y_m, yaw_rad) -> None:
        if self._building is None:
            return
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        # p_World = R(-yaw) (p_VrWorld - p_VrWorldWorld)
        x_w, y_w = -(c * x_m + s * y_m), -(-s * x_m + c * y_m)
        frame = self._building_frame
        frame.position, frame.wxyz, frame.visible = (x_w, y_w, 0.0), _quat_wxyz_yaw(-yaw_rad), True
        b = self._building
        self._text(self.building_text, f"{b.name}: {len(b.walls)} walls, {len(b.doors)} doors")

    def _draw_doors(self, angles_rad) -> None:
        if self._building is None:
            return
        for door in self._building.doors:
            if door.id in angles_rad and math.isfinite(angles_rad[door.id]) and door.id in self._door_leaves:
                self._door_leaves[door.id].wxyz = _quat_wxyz_yaw(
                    door.closed_toward_rad + door.opens_sign * float(angles_rad[door.id]))

    def close(self) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
        self.server.stop()


__all__ = ["BOARD_PREFIX", "MODES", "SessionScene", "TEXT_HZ", "UPDATE_HZ"]
