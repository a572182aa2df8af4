"""The rig as the viewer draws it: light triangle meshes per link and the joint tree, read from
the URDF once (yourdfpy + trimesh) and then kept on disk, keyed by the URDF's SHA-256, so that
a later `hwall view` starts without yourdfpy, trimesh or any tessellation (docs/viewer.md).

A RigModel holds, in the URDF's root frame (the room, `world`):
  links       the scene's node names of the links, in the tree's order (a parent before its
              child), as viser's ViserUrdf named them (/rig/visual/cart/iiwa_link_0/...)
  joints      per link but the root: its parent's index, type, origin (4x4) and axis, and which
              actuated joint (index into joint_names) moves it, -1 for fixed
  meshes      per geometry: its node name, vertices (in its link's frame), faces, rgb, opacity
and computes the links' local transforms for joint positions (forward kinematics, the URDF's
joint semantics: revolute and continuous turn about the axis, prismatic slide along it).

The cache file is written atomically; one that cannot be read, of another format version, or
of another URDF (its key) is rebuilt from the URDF.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

CACHE_FORMAT = 1  # bump when what is cached, or how it is tessellated, changes
LIGHT_SPHERE_SUBDIVISIONS = 1  # 80 triangles, not trimesh's default 1,280
LIGHT_CYLINDER_SECTIONS = 12   # 48 triangles, not 128
JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic")
ROOT_NODE = "/rig/visual"


def default_cache_dir() -> Path:
    """$HWALL_CACHE_DIR, else the project's build/cache/view."""
    env = os.environ.get("HWALL_CACHE_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "build" / "cache" / "view"


def urdf_key(urdf_path: str | os.PathLike) -> str:
    """SHA-256 of the URDF's bytes, of the mesh files it names (when found beside it), and of
    the cache format and tessellation: any change to what is drawn changes the key."""
    path = Path(urdf_path)
    text = path.read_bytes()
    h = hashlib.sha256()
    h.update(f"format {CACHE_FORMAT} sphere {LIGHT_SPHERE_SUBDIVISIONS} cylinder {LIGHT_CYLINDER_SECTIONS}\n".encode())
    h.update(text)
    for name in sorted(set(re.findall(rb'filename\s*=\s*"([^"]+)"', text))):
        mesh = path.parent / name.decode(errors="replace").removeprefix("file://")
        h.update(name)
        if mesh.is_file():
            h.update(mesh.read_bytes())
    return h.hexdigest()


@dataclasses.dataclass
class RigModel:
    key: str
    joint_names: list[str]       # actuated joints, the order of set_joints' positions
    links: list[str]             # the scene's node names, parents first
    link_names: list[str]        # the URDF's link names, same order
    parent: np.ndarray           # (L,) int, -1 for the root
    joint_type: np.ndarray       # (L,) int, JOINT_TYPES index (the root's: fixed)
    origin: np.ndarray           # (L, 4, 4) the joint's origin in its parent link
    axis: np.ndarray             # (L, 3)
    actuated: np.ndarray         # (L,) int, index into joint_names, -1 if not moved
    mesh_nodes: list[str]
    mesh_vertices: list[np.ndarray]  # float32 (V, 3), in the link frame
    mesh_faces: list[np.ndarray]     # uint32 (F, 3)
    mesh_rgb: np.ndarray         # (M, 3) uint8
    mesh_opacity: np.ndarray     # (M,) float, 1 opaque

    def local_transforms(self, q) -> np.ndarray:
        """(L, 4, 4): each link in its parent link, at joint positions q (joint_names' order)."""
        q = np.asarray(q, dtype=float)
        out = self.origin.copy()
        for i in np.flatnonzero(self.actuated >= 0):
            value, axis, kind = q[self.actuated[i]], self.axis[i], JOINT_TYPES[self.joint_type[i]]
            motion = np.eye(4)
            if kind == "prismatic":
                motion[:3, 3] = axis * value
            else:
                motion[:3, :3] = _rotation(axis, value)
            out[i] = self.origin[i] @ motion
        return out

    def world_transforms(self, q) -> np.ndarray:
        """(L, 4, 4): each link in the root frame."""
        local = self.local_transforms(q)
        out = np.empty_like(local)
        for i, p in enumerate(self.parent):
            out[i] = local[i] if p < 0 else out[p] @ local[i]
        return out

    def index(self, link_name: str) -> int:
        try:
            return self.link_names.index(link_name)
        except ValueError:
            raise KeyError(f"the rig's URDF has no link {link_name!r} (links: {self.link_names})") from None


def _rotation(axis, angle_rad: float) -> np.ndarray:
    x, y, z = axis
    c, s, t = np.cos(angle_rad), np.sin(angle_rad), 1 - np.cos(angle_rad)
    return np.array([[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, t * z * z + c]])


def lighten_primitives(urdf) -> int:
    """The URDF's spheres and cylinders with fewer triangles (their colours kept): software
    WebGL's frame time grows with the triangles (docs/viewer.md). Returns the triangles saved."""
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


def build_model(urdf_path: str | os.PathLike, key: str | None = None) -> RigModel:
    """The RigModel of a URDF, through yourdfpy (the slow path: imports and tessellation)."""
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(urdf_path))
    lighten_primitives(urdf)
    scene = urdf.scene
    graph = scene.graph

    def node(frame: str) -> str:  # ViserUrdf's naming (the viewer's first): the frames from the root, joined
        frames = []
        while frame != graph.base_frame:
            frames.append(frame)
            frame = graph.transforms.parents[frame]
        return "/".join([ROOT_NODE, *frames[::-1]])

    joint_names = list(urdf.actuated_joint_names)
    joint_of_child = {j.child: j for j in urdf.joint_map.values()}
    order, todo = [], [urdf.base_link]
    while todo:  # parents first
        link = todo.pop(0)
        order.append(link)
        todo.extend(j.child for j in urdf.joint_map.values() if j.parent == link)
    L = len(order)
    parent, joint_type, actuated = np.full(L, -1), np.zeros(L, dtype=int), np.full(L, -1)
    origin, axis = np.tile(np.eye(4), (L, 1, 1)), np.tile([0.0, 0.0, 1.0], (L, 1))
    for i, link in enumerate(order):
        j = joint_of_child.get(link)
        if j is None:
            continue
        if j.type not in JOINT_TYPES:
            raise ValueError(f"{urdf_path}: joint {j.name!r} is of type {j.type!r}; the viewer draws "
                             f"{', '.join(JOINT_TYPES)} joints only")
        if j.mimic is not None:
            raise ValueError(f"{urdf_path}: joint {j.name!r} mimics another; the viewer does not draw mimic joints")
        parent[i] = order.index(j.parent)
        joint_type[i] = JOINT_TYPES.index(j.type)
        origin[i] = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        if j.axis is not None:
            a = np.asarray(j.axis, dtype=float)
            axis[i] = a / np.linalg.norm(a)
        if j.name in joint_names:
            actuated[i] = joint_names.index(j.name)
    nodes, vertices, faces, rgb, opacity = [], [], [], [], []
    for geometry_name, mesh in scene.geometry.items():
        link = graph.transforms.parents[geometry_name]
        T_LinkGeometry = np.asarray(urdf.get_transform(geometry_name, link), dtype=float)
        v = np.asarray(mesh.vertices, dtype=float) @ T_LinkGeometry[:3, :3].T + T_LinkGeometry[:3, 3]
        colour = np.array([200, 200, 200, 255])
        if mesh.visual is not None and getattr(mesh.visual, "kind", None) == "face":
            colour = np.asarray(mesh.visual.face_colors[0])
        nodes.append(node(geometry_name))
        vertices.append(v.astype(np.float32))
        faces.append(np.asarray(mesh.faces, dtype=np.uint32))
        rgb.append(colour[:3].astype(np.uint8))
        opacity.append(float(colour[3]) / 255.0)
    return RigModel(key or urdf_key(urdf_path), joint_names, [node(link) for link in order], order, parent,
                    joint_type, origin, axis, actuated, nodes, vertices, faces,
                    np.array(rgb, dtype=np.uint8).reshape(-1, 3), np.array(opacity, dtype=float))


def _save(model: RigModel, path: Path) -> None:
    arrays = {"format": np.array(CACHE_FORMAT), "key": np.array(model.key),
              "joint_names": np.array(model.joint_names, dtype=str), "links": np.array(model.links, dtype=str),
              "link_names": np.array(model.link_names, dtype=str), "parent": model.parent,
              "joint_type": model.joint_type, "origin": model.origin, "axis": model.axis, "actuated": model.actuated,
              "mesh_nodes": np.array(model.mesh_nodes, dtype=str), "mesh_rgb": model.mesh_rgb,
              "mesh_opacity": model.mesh_opacity}
    for i, (v, f) in enumerate(zip(model.mesh_vertices, model.mesh_faces)):
        arrays[f"v{i}"], arrays[f"f{i}"] = v, f
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as out:
            np.savez(out, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read(path: Path, key: str) -> RigModel | None:
    """The cached model, or None when the file is missing, unreadable, of another format or key."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if int(z["format"]) != CACHE_FORMAT or str(z["key"]) != key:
                return None
            n = len(z["mesh_nodes"])
            return RigModel(key, [str(s) for s in z["joint_names"]], [str(s) for s in z["links"]],
                            [str(s) for s in z["link_names"]], z["parent"], z["joint_type"], z["origin"], z["axis"],
                            z["actuated"], [str(s) for s in z["mesh_nodes"]], [z[f"v{i}"] for i in range(n)],
                            [z[f"f{i}"] for i in range(n)], z["mesh_rgb"], z["mesh_opacity"])
    except FileNotFoundError:
        return None
    except Exception as e:  # a truncated or foreign file: rebuilt, and said so
        print(f"hwall view: the rig cache {path} is unreadable ({type(e).__name__}: {e}); rebuilding it",
              file=sys.stderr)
        return None


def load_model(urdf_path: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> tuple[RigModel, bool]:
    """The URDF's RigModel from the cache (cache_dir, default default_cache_dir()), built and
    cached on a miss. Returns (model, whether it came from the cache). A cache directory that
    cannot be written costs the cache, not the viewer."""
    key = urdf_key(urdf_path)
    path = Path(cache_dir if cache_dir is not None else default_cache_dir()) / f"rig-{key[:24]}.npz"
    model = _read(path, key)
    if model is not None:
        return model, True
    model = build_model(urdf_path, key)
    try:
        _save(model, path)
    except OSError as e:
        print(f"hwall view: cannot write the rig cache {path} ({e}); the next start reads the URDF again",
              file=sys.stderr)
    return model, False


__all__ = ["CACHE_FORMAT", "RigModel", "build_model", "default_cache_dir", "lighten_primitives", "load_model",
           "urdf_key"]
