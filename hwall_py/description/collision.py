"""The rig's collision model: which bodies may not touch, with what clearance (Pinocchio + coal).

One definition, used by the map builder (to remove from each map line what no collision-free
configuration reaches), by `hwall map check` (to measure that independently, with its own
IK) and by the description's tests. Built from the URDF's collision shapes
(`pinocchio.buildGeomFromUrdf`; coal does the geometry), plus the floor and optional
keep-out boxes the user names (a table, the room's walls; `load_keep_out`).

Pairs checked (docs/robot_description.md):
- self: every two of the moving chain's bodies (iiwa_link_0 .. iiwa_link_7, tool_link,
  board_link) except neighbours in the chain (they overlap at their joints by construction)
  and iiwa_link_7-tool_link (they touch at the flange, separated in the tree by the shape-less
  flange frame);
- environment: every body that moves (iiwa_link_1 .. board_link) against the cart, the floor
  and each keep-out box. iiwa_link_0 stands on the cart and does not move.
A configuration is *free* when every checked pair is at least `margin_m` apart (coal's
`security_margin` on every pair's request).

The identity of these settings goes into a map's header (`build.collision`, `identity()`),
and the nodes refuse a map whose settings differ from theirs (hwall/map/map_identity.hpp).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from typing import Sequence

import numpy as np

POLICY = "hwall-collision-1"  # the pair rule above; change the name when the rule changes
DEFAULT_MARGIN_M = 0.01
FLOOR_NAME = "floor"
NO_KEEP_OUT_SHA256 = "0" * 64

ARM_BODIES = tuple(f"iiwa_link_{i}" for i in range(8)) + ("tool_link", "board_link")
STATIC_BODIES = ("cart", "iiwa_link_0")
_SKIPPED_PAIRS = {("iiwa_link_7", "tool_link")}


class CollisionSettingsError(ValueError):
    """Bad collision settings or keep-out file (the message names the problem and the fix)."""


@dataclasses.dataclass(frozen=True)
class KeepOutBox:
    """An axis-aligned box of the base frame (iiwa_link_0) that no part of the rig may enter."""

    name: str
    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]

    def as_dict(self) -> dict:
        return {"name": self.name, "center_m": [float(v) for v in self.center_m], "size_m": [float(v) for v in self.size_m]}


def text_sha256(path: str | os.PathLike) -> str:
    """SHA-256 of a text file as the URDF is hashed (UTF-8, CR and CRLF read as LF): the C++
    side (hwall::map::fileSha256) hashes a keep-out file the same way."""
    with open(path, "r", encoding="utf-8", newline=None) as f:
        text = f.read()
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def load_keep_out(path: str | os.PathLike) -> tuple[KeepOutBox, ...]:
    """Keep-out boxes from a YAML file:

        keep_out:
          - name: table
            center_m: [0.9, 0.0, -0.45]   # base frame (iiwa_link_0), metres
            size_m: [0.8, 1.2, 0.05]
    """
    import yaml

    try:
        with open(path, "r", encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except FileNotFoundError:
        raise CollisionSettingsError(f"keep-out file '{os.fspath(path)}' does not exist") from None
    except yaml.YAMLError as error:
        raise CollisionSettingsError(f"keep-out file '{os.fspath(path)}' is not valid YAML: {error}") from None
    if not isinstance(data, dict) or not isinstance(data.get("keep_out"), list):
        raise CollisionSettingsError(f"keep-out file '{os.fspath(path)}' must hold a list 'keep_out:' of boxes "
                                     "(name, center_m [x, y, z], size_m [x, y, z], base frame, metres)")
    boxes = []
    for k, item in enumerate(data["keep_out"]):
        where = f"keep-out file '{os.fspath(path)}', box {k}"
        if not isinstance(item, dict) or set(item) != {"name", "center_m", "size_m"}:
            raise CollisionSettingsError(f"{where}: needs exactly the keys name, center_m, size_m")
        try:
            center = tuple(float(v) for v in item["center_m"])
            size = tuple(float(v) for v in item["size_m"])
        except (TypeError, ValueError):
            raise CollisionSettingsError(f"{where}: center_m and size_m must be lists of 3 numbers") from None
        if len(center) != 3 or len(size) != 3 or not all(math.isfinite(v) for v in center + size):
            raise CollisionSettingsError(f"{where}: center_m and size_m must be lists of 3 finite numbers")
        if not all(v > 0 for v in size):
            raise CollisionSettingsError(f"{where}: every size must be > 0 m, got {list(size)}")
        boxes.append(KeepOutBox(str(item["name"]), center, size))  # type: ignore[arg-type]
    return tuple(boxes)


@dataclasses.dataclass(frozen=True)
class CollisionSettings:
    margin_m: float = DEFAULT_MARGIN_M
    keep_out_path: str | None = None  # YAML file of keep-out boxes, or None
    # The boxes themselves (as a map's header stores them), instead of a file: for checking
    # a map against its own keep-out. Not for building (the header needs the file's hash).
    keep_out_boxes: tuple[KeepOutBox, ...] | None = None

    @classmethod
    def from_header(cls, collision: dict, margin_m: float | None = None) -> "CollisionSettings":
        """The settings a map's build.collision records (margin_m overrides its margin)."""
        boxes = tuple(KeepOutBox(b["name"], tuple(b["center_m"]), tuple(b["size_m"])) for b in collision.get("keep_out", []))
        return cls(float(collision["margin_m"]) if margin_m is None else float(margin_m), None, boxes)

    def validate(self) -> None:
        if not (isinstance(self.margin_m, (int, float)) and math.isfinite(self.margin_m) and self.margin_m >= 0):
            raise CollisionSettingsError(f"collision margin {self.margin_m!r} m must be a finite number >= 0")

    def keep_out(self) -> tuple[KeepOutBox, ...]:
        if self.keep_out_boxes is not None:
            return tuple(self.keep_out_boxes)
        return () if self.keep_out_path is None else load_keep_out(self.keep_out_path)

    def identity(self) -> dict:
        """What a map's header stores (`build.collision`), and what the nodes compare."""
        self.validate()
        if self.keep_out_boxes is not None:
            raise CollisionSettingsError("a map's collision identity needs the keep-out file (its hash), not bare boxes")
        return {
            "policy": POLICY,
            "margin_m": float(self.margin_m),
            "keep_out_sha256": NO_KEEP_OUT_SHA256 if self.keep_out_path is None else text_sha256(self.keep_out_path),
            "keep_out": [box.as_dict() for box in self.keep_out()],
            "floor_z_m": 0.0,
        }


class RigCollisionModel:
    """Pinocchio's model and geometry of the rig with the pairs above, for batches of arm
    configurations (`free`, `distances`). q is the 7 arm joints in chain order (the URDF's
    only movable joints)."""

    def __init__(self, urdf_path: str | os.PathLike, settings: CollisionSettings = CollisionSettings(),
                 base_frame: str = "iiwa_link_0"):
        import pinocchio as pin

        settings.validate()
        self.settings = settings
        urdf_path = os.fspath(urdf_path)
        self.model = pin.buildModelFromUrdf(urdf_path)
        self.geom = pin.buildGeomFromUrdf(self.model, urdf_path, pin.GeometryType.COLLISION)
        self.nq = self.model.nq
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        if not self.model.existFrame(base_frame):
            raise CollisionSettingsError(f"the URDF '{urdf_path}' has no frame '{base_frame}'")
        X_WorldBase = data.oMf[self.model.getFrameId(base_frame)]
        self.world_z_of_base_m = float(X_WorldBase.translation[2])
        body_of = {}
        for gid, obj in enumerate(self.geom.geometryObjects):
            body_of[gid] = self.model.frames[obj.parentFrame].name
        import coal

        def add_static_box(name: str, center_world, size) -> int:
            obj = pin.GeometryObject(name, 0, 0, pin.SE3(np.eye(3), np.asarray(center_world, dtype=float)),
                                     coal.Box(*[float(v) for v in size]))
            gid = self.geom.addGeometryObject(obj)
            body_of[gid] = name
            return gid

        # The floor: a slab whose top is z = 0 of the world (the URDF's root, on the floor).
        add_static_box(FLOOR_NAME, (0.0, 0.0, -0.5), (20.0, 20.0, 1.0))
        for box in settings.keep_out():
            center_world = X_WorldBase.act(np.asarray(box.center_m, dtype=float))
            add_static_box(f"keep_out:{box.name}", center_world, box.size_m)
        self.body_of = body_of
        chain_index = {name: k for k, name in enumerate(ARM_BODIES)}
        environment = {FLOOR_NAME, "cart"} | {b for b in body_of.values() if b.startswith("keep_out:")}
        pairs = []
        for a in range(len(body_of)):
            for b in range(a + 1, len(body_of)):
                A, B = body_of[a], body_of[b]
                if A == B:
                    continue
                if A in chain_index and B in chain_index:
                    if abs(chain_index[A] - chain_index[B]) <= 1 or (A, B) in _SKIPPED_PAIRS or (B, A) in _SKIPPED_PAIRS:
                        continue
                    pairs.append((a, b))
                elif (A in environment) != (B in environment):
                    moving = B if A in environment else A
                    if moving in chain_index and moving not in STATIC_BODIES:
                        pairs.append((a, b))
        # Checked in this order, and a batch query stops at a configuration's first contact:
        # the pairs that collide most often on the rig first (the cart against the board, the
        # tool and the wrist, then the other environment pairs, then self-collision, the far
        # end of the chain first). The verdicts do not depend on the order; only the time does.
        def order(pair):
            A, B = body_of[pair[0]], body_of[pair[1]]
            env = A in environment or B in environment
            cart = "cart" in (A, B)
            reach = max(chain_index.get(A, -1), chain_index.get(B, -1))
            return (not cart, not env, -reach, pair)

        pairs.sort(key=order)
        for a, b in pairs:
            self.geom.addCollisionPair(pin.CollisionPair(a, b))
        self.pair_bodies = [(body_of[a], body_of[b]) for a, b in pairs]
        self.gdata = self.geom.createData()
        for request in self.gdata.collisionRequests:
            request.security_margin = float(settings.margin_m)
        self.data = self.model.createData()
        self._pool = None
        self._pin = pin

    def _pool_for_batch(self):
        if self._pool is None:
            pool = self._pin.GeometryPool(self.model, self.geom, 1)
            for gdata in pool.getGeometryDatas():
                for request in gdata.collisionRequests:
                    request.security_margin = float(self.settings.margin_m)
            self._pool = pool
        return self._pool

    def free(self, Q: np.ndarray) -> np.ndarray:
        """(N,) bool: configuration free (every checked pair >= margin apart). One C++ loop."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        colliding = self._pin.computeCollisionsInParallel(1, self._pool_for_batch(), np.asfortranarray(Q.T), True, False)
        return ~np.asarray(colliding, dtype=bool).reshape(-1)

    def colliding_pairs(self, q: Sequence[float]) -> list[tuple[str, str, float]]:
        """(body, body, distance m) of every checked pair closer than the margin at q."""
        pin = self._pin
        q = np.asarray(q, dtype=float)
        pin.computeDistances(self.model, self.data, self.geom, self.gdata, q)
        out = []
        for k, (A, B) in enumerate(self.pair_bodies):
            dist = float(self.gdata.distanceResults[k].min_distance)
            if dist < self.settings.margin_m:
                out.append((A, B, dist))
        return out

    def min_distances(self, q: Sequence[float]) -> dict[tuple[str, str], float]:
        """The smallest distance (m) per pair of bodies at q."""
        pin = self._pin
        pin.computeDistances(self.model, self.data, self.geom, self.gdata, np.asarray(q, dtype=float))
        out: dict[tuple[str, str], float] = {}
        for k, key in enumerate(self.pair_bodies):
            dist = float(self.gdata.distanceResults[k].min_distance)
            out[key] = min(out.get(key, math.inf), dist)
        return out
