"""Reachability oracles: what `check` and `compare` ask "can the panel be placed here?".

An oracle answers, for one wall yaw and N panel centres (base frame), which are reachable,
optionally with the joint configurations found (warm starts for the next, nearby query):

    oracle = IkOracleSpec(urdf_path, options=IkOptions(...)).build()
    reached, q = oracle.query(yaw_rad, points, seeds=None)

- `IkOracle`: numerical IK (ik.PanelIk); "reached" comes with a configuration checked by
  forward kinematics, "not reached" means every start failed.
- `BallOracle`: the union of balls, the exact answer for synthetic maps (maps.synthetic), so
  that the statistics of `check` can be tested against numbers known in advance.

Specs (`IkOracleSpec`, `BallOracle`) are small picklable values: worker processes build their
own oracle from them.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Sequence

import numpy as np

from hwall_py.mapcheck.ik import ArmKinematics, IkOptions, PanelIk


class IkOracle:
    """IK on the URDF. With collision models (issue 12): `query` answers for the map's own
    notion of reachable, a configuration free at the map's clearance margin (`map_collision`,
    when the map was built collision-aware; otherwise joint limits only), and
    `query_collision_free` whether a configuration free at the checker's margin (`claims_collision`,
    default 0: no contact) exists. A configuration that collides is not the last word: up to
    `collision_rounds` more rounds of fresh random starts look for another IK branch or
    another point of the arm's self-motion."""

    def __init__(self, ik: PanelIk, map_collision=None, claims_collision=None, collision_rounds: int = 32,
                 starts_per_round: int = 4):
        self.ik = ik
        self.map_collision = map_collision
        self.claims_collision = claims_collision
        self.collision_rounds = int(collision_rounds)
        self.starts_per_round = int(starts_per_round)
        self.queries = 0
        self.seconds = 0.0

    @property
    def nq(self) -> int:
        return self.ik.kin.nq

    def reseed(self, seed: Any) -> None:
        self.ik.reseed(np.random.SeedSequence(seed).generate_state(2).tolist()[0])

    def query_kinematic(self, yaw_rad: float, points: np.ndarray, seeds: np.ndarray | None = None):
        """Reachable within the joint limits (no collision model)."""
        start = time.perf_counter()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        result = self.ik.solve(yaw_rad, pts, seeds=seeds)
        self.queries += len(pts)
        self.seconds += time.perf_counter() - start
        q = np.where(result.reached[:, None], result.q, np.nan)
        return result.reached, q

    def query(self, yaw_rad: float, points: np.ndarray, seeds: np.ndarray | None = None):
        """The map's notion of reachable (see the class)."""
        if self.map_collision is None:
            return self.query_kinematic(yaw_rad, points, seeds)
        return self._free_query(self.map_collision, yaw_rad, points, seeds)

    def query_collision_free(self, yaw_rad: float, points: np.ndarray):
        """(free, q, colliding): a configuration free at the checker's margin exists; for the
        others that IK reaches, the pairs of bodies the last configuration found had closer
        than the margin (where the blocked claims are, and what blocks them)."""
        free, q = self._free_query(self.claims_collision, yaw_rad, points, None, keep_last=True)
        colliding = [[] for _ in range(len(free))]
        last = self._last_q
        for k in np.flatnonzero(~free & np.isfinite(last).all(axis=1)):
            colliding[k] = [(a, b, round(dist, 4)) for a, b, dist in self.claims_collision.colliding_pairs(last[k])]
        return free, q, colliding

    def _free_query(self, collision, yaw_rad, points, seeds, keep_last: bool = False):
        start = time.perf_counter()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        N = len(pts)
        result = self.ik.solve(yaw_rad, pts, seeds=seeds)
        free = np.zeros(N, dtype=bool)
        q = np.full((N, self.nq), np.nan)
        last = np.where(result.reached[:, None], result.q, np.nan)
        hit = np.flatnonzero(result.reached)
        ok = collision.free(result.q[hit])
        free[hit[ok]] = True
        q[hit[ok]] = result.q[hit[ok]]
        pending = hit[~ok]
        for _ in range(self.collision_rounds):
            if pending.size == 0:
                break
            yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (N,))[pending]
            r = self.ik.solve(yaw, pts[pending], restarts=self.starts_per_round)
            got = np.flatnonzero(r.reached)
            good = np.zeros(pending.size, dtype=bool)
            good[got] = collision.free(r.q[got])
            last[pending[got]] = r.q[got]
            free[pending[good]] = True
            q[pending[good]] = r.q[good]
            pending = pending[~good]
        self._last_q = last
        self.queries += N
        self.seconds += time.perf_counter() - start
        return free, q


@dataclasses.dataclass(frozen=True)
class IkOracleSpec:
    urdf_path: str
    base_frame: str = "iiwa_link_0"
    tip_frame: str = "panel"
    options: IkOptions = IkOptions()
    seed: int = 0
    # optional: move the joints along the base z axis (ArmKinematics.with_joint_heights)
    joint_heights_m: tuple | None = None
    tip_height_m: float | None = None
    # Collision settings (hwall_py.description.collision.CollisionSettings): the map's own
    # (None: the map was built for joint limits only), and the checker's for the claims
    # (None: no collision figure).
    map_collision: Any = None
    claims_collision: Any = None

    def build(self) -> IkOracle:
        from hwall_py.description.collision import RigCollisionModel

        kin = ArmKinematics.from_urdf(self.urdf_path, self.base_frame, self.tip_frame)
        if self.joint_heights_m is not None:
            kin = kin.with_joint_heights(self.joint_heights_m, self.tip_height_m)
        map_c = None if self.map_collision is None else RigCollisionModel(self.urdf_path, self.map_collision, self.base_frame)
        claims_c = None if self.claims_collision is None else RigCollisionModel(self.urdf_path, self.claims_collision,
                                                                                self.base_frame)
        return IkOracle(PanelIk(kin, self.options, seed=self.seed), map_c, claims_c)

    def describe(self) -> str:
        o = self.options
        arm = "" if self.joint_heights_m is None else f" with joints moved to {list(self.joint_heights_m)} m"
        return (f"IK (Pinocchio model of {self.urdf_path}{arm}; roll {'free' if o.roll_free else 'fixed'}, joint margin "
                f"{o.joint_limit_margin_rad} rad, behind-wall margin "
                f"{'none' if o.behind_wall_margin_m is None else f'{o.behind_wall_margin_m} m'}, "
                f"{o.restarts} starts; map's collisions: "
                f"{'none' if self.map_collision is None else f'margin {self.map_collision.margin_m} m'}; claims checked "
                f"{'without collisions' if self.claims_collision is None else f'at margin {self.claims_collision.margin_m} m'})")


@dataclasses.dataclass(frozen=True)
class BallOracle:
    """Reachable = inside one of the balls ((centre (3,), radius), ...), any orientation."""

    balls: tuple

    @classmethod
    def of(cls, balls: Sequence[tuple[Sequence[float], float]]) -> "BallOracle":
        return cls(tuple((tuple(float(v) for v in c), float(r)) for c, r in balls))

    def build(self) -> "BallOracle":
        return _CountingBallOracle(self.balls)

    def describe(self) -> str:
        return "balls " + ", ".join(f"centre {list(c)} m radius {r} m" for c, r in self.balls)


class _CountingBallOracle:
    map_collision = None
    claims_collision = None

    def query_kinematic(self, yaw_rad, points, seeds=None):
        return self.query(yaw_rad, points, seeds)

    def __init__(self, balls):
        self.balls = balls
        self.queries = 0
        self.seconds = 0.0
        self.nq = 0

    def reseed(self, seed: Any) -> None:
        pass

    def query(self, yaw_rad: float, points: np.ndarray, seeds: np.ndarray | None = None):
        start = time.perf_counter()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        inside = np.zeros(len(pts), dtype=bool)
        for center, radius in self.balls:
            inside |= np.linalg.norm(pts - np.asarray(center), axis=1) <= radius
        self.queries += len(pts)
        self.seconds += time.perf_counter() - start
        return inside, None


__all__ = ["BallOracle", "IkOracle", "IkOracleSpec"]
