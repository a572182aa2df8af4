"""Conservative reachability queries on a per-plane map (.hwmap), vectorised over numpy.

`ReachabilityMap` wraps the C++ lookup (hwall_py._core.ReachabilityLookup; the semantics
are written out in cpp/core/include/hwall/map/map_lookup.hpp). In short:

- A query is a wall yaw (rad, any real value; yaw = atan2(n_y, n_x) of the wall's outward
  normal) and the panel centre p (m, base frame), or a panel pose X_BasePanel whose z axis
  is the board normal (it must be horizontal: vertical walls only).
- The yaw snaps to the nearest yaw sample g_i across the +-pi wrap (ties: lower index);
  redirection_rad = wrap(g_i - yaw) in (-pi, pi] is the turn about world z to give the
  virtual scene (the avatar) so that the wall's normal becomes the sample's normal.
- d = n_i . p, s = t_i . p, z = p_z. Outside the grid's node range in d or z: OUTSIDE_GRID.
  Else the cell between the four neighbouring nodes decides (map_lookup.hpp step 5; the
  safety argument in docs/map_format.md, "The lookup between nodes"). LookupRule.INTERPOLATED
  (the default): the interval ends are interpolated between the nodes with a margin from
  their measured curvature, falling back to the four-corner claim where the ends step,
  merge or split. LookupRule.FOUR_CORNER (the rule before issue 12, the baseline): s must
  lie in every one of the four nodes' intervals. Either way each end is shrunk by the margin
  (a false "reachable" would send the board where the arm cannot go; a false "unreachable"
  only loses a little workspace).
- boundary_distance_m: signed distance along s (the plane's horizontal only) to the nearest
  end of the cell's shrunk set; >= 0 exactly when reachable, -inf when there is no set.
- NaN or inf anywhere in a query: INVALID_INPUT, unreachable.

    m = ReachabilityMap.load("maps/iiwa7.hwmap")
    ok = m.reachable(np.radians(10.0), points)      # bool (N,)
    result = m.query(yaws, points)                   # QueryResult of (N,) arrays
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
from typing import Any

import numpy as np

from hwall_py import _core
from hwall_py.maps.mapfile import Grid1D, MapContents, RobotIdentity, contents_from_core, contents_to_core


class LookupStatus(enum.IntEnum):
    """QueryResult.status values (C++ hwall::map::LookupStatus)."""

    REACHABLE = 0  # s inside every corner node's shrunk intervals
    UNREACHABLE = 1  # in the grid, but not reachable
    OUTSIDE_GRID = 2  # d or z outside the grid: unknown, so unreachable
    INVALID_INPUT = 3  # NaN/inf input, or a pose whose normal is not horizontal


for _status in LookupStatus:  # the two enums must not drift apart
    assert int(getattr(_core.LookupStatus, _status.name)) == _status.value, _status


class LookupRule(enum.Enum):
    """Which claim a cell makes between its nodes (C++ hwall::map::LookupRule)."""

    INTERPOLATED = "interpolated"  # interval ends interpolated with a curvature margin (default)
    FOUR_CORNER = "four_corner"  # s inside all four corner nodes' intervals (the rule before issue 12)

    @classmethod
    def parse(cls, rule: "LookupRule | str") -> "LookupRule":
        if isinstance(rule, cls):
            return rule
        try:
            return cls(rule)
        except ValueError:
            raise ValueError(f"unknown lookup rule {rule!r}; use one of {[r.value for r in cls]}") from None

    def core(self) -> Any:
        return getattr(_core.LookupRule, self.name)


assert {r.name for r in LookupRule} == set(_core.LookupRule.__members__), "LookupRule drifted from C++"


@dataclasses.dataclass(frozen=True)
class QueryResult:
    """Answers to N queries, one (N,) array per field (see the module docstring)."""

    status: np.ndarray  # uint8, LookupStatus values
    reachable: np.ndarray  # bool
    sample_index: np.ndarray  # int32, -1 for invalid input
    sample_yaw_rad: np.ndarray
    redirection_rad: np.ndarray  # turn the avatar by this about world z
    d_m: np.ndarray
    s_m: np.ndarray
    z_m: np.ndarray
    boundary_distance_m: np.ndarray  # >= 0 exactly when reachable

    def __len__(self) -> int:
        return int(self.reachable.shape[0])


@dataclasses.dataclass(frozen=True)
class SnapResult:
    """Nearest yaw sample: scalars for a scalar yaw, (N,) arrays for an array of yaws."""

    sample_index: Any  # int (-1 for a non-finite yaw) or int32 array
    sample_yaw_rad: Any
    redirection_rad: Any


def _grid(g: Any) -> Grid1D:
    return Grid1D(float(g.origin_m), float(g.spacing_m), int(g.count))


class ReachabilityMap:
    """A validated map and its conservative lookup. Thread-safe for queries."""

    def __init__(self, lookup: Any, margin_m: float | None = None, source: str | None = None):
        """Wraps a _core.ReachabilityLookup; prefer load() or from_contents()."""
        self._lookup = lookup
        self._data = lookup.map  # one copy of the MapData, for the properties
        if margin_m is None:
            margin_m = lookup.default_margin_m
        margin_m = float(margin_m)
        if not (math.isfinite(margin_m) and margin_m >= 0.0):
            raise ValueError(
                f"margin_m must be finite and >= 0 (metres shaved off each end of every interval), got {margin_m!r}; "
                f"pass None for the map's lookup_margin_m ({lookup.default_margin_m!r})"
            )
        self._margin_m = margin_m
        self._source = source

    @classmethod
    def load(cls, path: str | os.PathLike, margin_m: float | None = None,
             rule: LookupRule | str = LookupRule.INTERPOLATED) -> "ReachabilityMap":
        """Reads and validates a .hwmap file (C++ reader). margin_m None: the map's lookup_margin_m.
        Raises hwall_py.maps.MapFileError naming the file, the problem and the fix."""
        p = os.fspath(path)
        return cls(_core.ReachabilityLookup(_core.read_map_file(p), LookupRule.parse(rule).core()), margin_m, source=p)

    @classmethod
    def from_contents(cls, contents: MapContents, margin_m: float | None = None,
                      rule: LookupRule | str = LookupRule.INTERPOLATED) -> "ReachabilityMap":
        """A map from in-memory contents (e.g. a builder's or synthetic.sphere_map's), validated by
        the same C++ rules as a file (raises MapFileError)."""
        return cls(_core.ReachabilityLookup(contents_to_core(contents), LookupRule.parse(rule).core()), margin_m,
                   source="<contents>")

    # ---- properties --------------------------------------------------------------------

    @property
    def margin_m(self) -> float:
        """The s-margin the queries use (metres, each end of every interval)."""
        return self._margin_m

    @property
    def rule(self) -> LookupRule:
        """The claim between nodes (LookupRule)."""
        return LookupRule[self._lookup.rule.name]

    @property
    def lookup_margin_m(self) -> float:
        """The margin the map recommends (its header's lookup_margin_m)."""
        return float(self._data.lookup_margin_m)

    @property
    def yaw_samples_rad(self) -> np.ndarray:
        return self._data.yaw_samples_rad

    @property
    def d_grid(self) -> Grid1D:
        return _grid(self._data.d_grid)

    @property
    def z_grid(self) -> Grid1D:
        return _grid(self._data.z_grid)

    @property
    def robot(self) -> RobotIdentity:
        r = self._data.robot
        return RobotIdentity(r.robot_name, r.tool_name, r.urdf_sha256, r.base_frame, r.panel_frame)

    @property
    def roll_free(self) -> bool:
        """True: the board's roll about its normal was left free when building the map; False:
        the map holds only the fixed roll (panel x axis horizontal)."""
        return bool(self._data.roll_free)

    @property
    def joint_limit_margin_rad(self) -> float:
        return float(self._data.joint_limit_margin_rad)

    @property
    def build_settings(self) -> dict:
        return json.loads(self._data.build_settings_json)

    def contents(self) -> MapContents:
        """A MapContents copy of the map (e.g. to write it with mapfile.write_map)."""
        return contents_from_core(self._data)

    # ---- queries -----------------------------------------------------------------------

    def reachable(self, yaw_rad: Any, points: Any) -> np.ndarray:
        """bool (N,): can the panel centre be placed at points[q] (N, 3), base frame, facing a
        wall of yaw yaw_rad (a scalar, or (N,) one per point)? The fast path."""
        return self._lookup.reachable_batch(yaw_rad, points, self._margin_m)

    def query(self, yaw_rad: Any, points: Any) -> QueryResult:
        """Every field of the answer for each point (N, 3); yaw_rad a scalar or (N,)."""
        return QueryResult(**self._lookup.lookup_batch(yaw_rad, points, self._margin_m))

    def query_pose(self, X_BasePanel: Any) -> QueryResult:
        """Answers for panel poses (N, 4, 4) or one pose (4, 4) (a batch of one: (1,) arrays).
        The yaw is atan2(n_y, n_x) of each pose's z axis n, which must be horizontal (within
        about 1e-6) and unit length, and the bottom row (0, 0, 0, 1); else INVALID_INPUT. The
        roll about n is not looked at (see roll_free)."""
        return QueryResult(**self._lookup.lookup_pose_batch(X_BasePanel, self._margin_m))

    def snap(self, yaw_rad: Any) -> SnapResult:
        """The nearest yaw sample of yaw_rad (scalar or 1-D) and the redirection to apply to the
        virtual scene: sample_yaw_rad == yaw_rad + redirection_rad (mod 2 pi)."""
        index, sample, redirection = self._lookup.snap_batch(yaw_rad)
        if np.ndim(yaw_rad) == 0:
            return SnapResult(int(index[0]), float(sample[0]), float(redirection[0]))
        return SnapResult(index, sample, redirection)

    def __repr__(self) -> str:
        return (
            f"ReachabilityMap({self._source or ''!s}: robot {self._data.robot.robot_name!r}, "
            f"{len(self.yaw_samples_rad)} yaw samples, d {self._data.d_grid.count} x z {self._data.z_grid.count} "
            f"nodes, margin {self._margin_m} m, rule {self.rule.value})"
        )


__all__ = ["LookupRule", "LookupStatus", "QueryResult", "ReachabilityMap", "SnapResult"]
