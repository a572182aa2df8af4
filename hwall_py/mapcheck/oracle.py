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
    def __init__(self, ik: PanelIk):
        self.ik = ik
        self.queries = 0
        self.seconds = 0.0

    @property
    def nq(self) -> int:
        return self.ik.kin.nq

    def reseed(self, seed: Any) -> None:
        self.ik.reseed(np.random.SeedSequence(seed).generate_state(2).tolist()[0])

    def query(self, yaw_rad: float, points: np.ndarray, seeds: np.ndarray | None = None):
        start = time.perf_counter()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        result = self.ik.solve(yaw_rad, pts, seeds=seeds)
        self.queries += len(pts)
        self.seconds += time.perf_counter() - start
        q = np.where(result.reached[:, None], result.q, np.nan)
        return result.reached, q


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

    def build(self) -> IkOracle:
        kin = ArmKinematics.from_urdf(self.urdf_path, self.base_frame, self.tip_frame)
        if self.joint_heights_m is not None:
            kin = kin.with_joint_heights(self.joint_heights_m, self.tip_height_m)
        return IkOracle(PanelIk(kin, self.options, seed=self.seed))

    def describe(self) -> str:
        o = self.options
        arm = "" if self.joint_heights_m is None else f" with joints moved to {list(self.joint_heights_m)} m"
        return (f"IK (Pinocchio model of {self.urdf_path}{arm}; roll {'free' if o.roll_free else 'fixed'}, joint margin "
                f"{o.joint_limit_margin_rad} rad, behind-wall margin "
                f"{'none' if o.behind_wall_margin_m is None else f'{o.behind_wall_margin_m} m'}, "
                f"{o.restarts} starts)")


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
