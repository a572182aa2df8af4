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
  Else reachable only if s lies in every one of the four neighbouring nodes' intervals, each
  shrunk by the margin at both ends (a false "reachable" would send the board where the arm
  cannot go; a false "unreachable" only loses a little workspace).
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
from hwall_py.maps.mapfile import Grid1D, MapContents, RobotIdentity


class LookupStatus(enum.IntEnum):
    """QueryResult.status values (C++ hwall::map::LookupStatus)."""

    REACHABLE = 0  # s inside every corner node's shrunk intervals
    UNREACHABLE = 1  # in the grid, but not reachable
    OUTSIDE_GRID = 2  # d or z outside the grid: unknown, so unreachable
    INVALID_INPUT = 3  # NaN/inf input, or a pose whose normal is not horizontal


for _status in LookupStatus:  # the two enums must not drift apart
    assert int(getattr(_core.LookupStatus, _status.name)) == _status.value, _status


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


def _map_data_from_contents(contents: MapContents) -> Any:
    """The C++ MapData holding `contents` (not validated here: the lookup does that)."""
    data = _core.MapData()
    data.format_version = int(contents.format_version)
    r = contents.robot
    data.robot = _core.RobotIdentity(r.robot_name, r.tool_name, r.urdf_sha256, r.base_frame, r.panel_frame)
    data.yaw_samples_rad = contents.yaw_samples_rad
    data.d_grid = _core.Grid1D(float(contents.d_grid.origin_m), float(contents.d_grid.spacing_m), int(contents.d_grid.count))
    data.z_grid = _core.Grid1D(float(contents.z_grid.origin_m), float(contents.z_grid.spacing_m), int(contents.z_grid.count))
    data.roll_free = bool(contents.roll_free)
    data.lookup_margin_m = float(contents.lookup_margin_m)
    data.joint_limit_margin_rad = float(contents.joint_limit_margin_rad)
    data.build_settings_json = contents.build_settings_json
    data.node_begin = contents.node_begin
    data.intervals_m = contents.intervals_m
    return data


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
    def load(cls, path: str | os.PathLike, margin_m: float | None = None) -> "ReachabilityMap":
        """Reads and validates a .hwmap file (C++ reader). margin_m None: the map's lookup_margin_m.
        Raises hwall_py.maps.MapFileError naming the file, the problem and the fix."""
        p = os.fspath(path)
        return cls(_core.ReachabilityLookup(_core.read_map_file(p)), margin_m, source=p)

    @classmethod
    def from_contents(cls, contents: MapContents, margin_m: float | None = None) -> "ReachabilityMap":
        """A map from in-memory contents (e.g. a builder's or synthetic.sphere_map's), validated by
        the same C++ rules as a file (raises MapFileError)."""
        return cls(_core.ReachabilityLookup(_map_data_from_contents(contents)), margin_m, source="<contents>")

    # ---- properties --------------------------------------------------------------------

    @property
    def margin_m(self) -> float:
        """The s-margin the queries use (metres, each end of every interval)."""
        return self._margin_m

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
        d = self._data
        return MapContents(
            robot=self.robot,
            yaw_samples_rad=d.yaw_samples_rad,
            d_grid=self.d_grid,
            z_grid=self.z_grid,
            roll_free=bool(d.roll_free),
            lookup_margin_m=float(d.lookup_margin_m),
            joint_limit_margin_rad=float(d.joint_limit_margin_rad),
            build_settings_json=d.build_settings_json,
            node_begin=d.node_begin,
            intervals_m=d.intervals_m,
            format_version=int(d.format_version),
        )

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
            f"nodes, margin {self._margin_m} m)"
        )


def _wrap_to_pi(angle_rad: np.ndarray) -> np.ndarray:
    """Angles into (-pi, pi], like hwall::geometry::wrapToPi (in-range values unchanged)."""
    a = np.asarray(angle_rad, dtype=np.float64)
    two_pi = 2.0 * math.pi
    wrapped = a - two_pi * np.rint(a / two_pi)
    wrapped = np.where(wrapped <= -math.pi, wrapped + two_pi, wrapped)
    return np.where((a > -math.pi) & (a <= math.pi), a, wrapped)


def reference_reachable(contents: MapContents, yaw_rad: Any, points: Any, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The lookup rule in plain vectorised numpy, straight from the nodes (no precomputed
    cells): an independent reference for tests and the benchmark baseline. Returns
    (reachable bool (N,), sample_index int (N,), -1 where the input is not finite)."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {pts.shape}")
    n = pts.shape[0]
    yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (n,))
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    finite = np.isfinite(yaw) & np.isfinite(pts).all(axis=1) & math.isfinite(margin_m) & (margin_m >= 0.0)
    g = np.asarray(contents.yaw_samples_rad, dtype=np.float64)
    query = _wrap_to_pi(np.where(finite, yaw, 0.0))
    distance = np.abs(_wrap_to_pi(g[None, :] - query[:, None]))
    sample = np.argmin(distance, axis=1)  # the first minimum: ties go to the lower index
    cos_g, sin_g = np.cos(g)[sample], np.sin(g)[sample]
    d = cos_g * x + sin_g * y
    s = -sin_g * x + cos_g * y
    dg, zg = contents.d_grid, contents.z_grid
    with np.errstate(invalid="ignore"):
        in_grid = finite & (d >= dg.node(0)) & (d <= dg.last()) & (z >= zg.node(0)) & (z <= zg.last())
    d_safe = np.where(in_grid, d, dg.origin_m)
    z_safe = np.where(in_grid, z, zg.origin_m)
    j = np.minimum(((d_safe - dg.origin_m) * (1.0 / dg.spacing_m)).astype(np.int64), dg.count - 2)
    k = np.minimum(((z_safe - zg.origin_m) * (1.0 / zg.spacing_m)).astype(np.int64), zg.count - 2)
    node_begin = np.asarray(contents.node_begin, dtype=np.int64)
    intervals = np.asarray(contents.intervals_m, dtype=np.float64).reshape(-1, 2)
    most = int(np.diff(node_begin).max(initial=0))
    reachable = in_grid.copy()
    for dj in (0, 1):
        for dk in (0, 1):
            node = (sample * dg.count + j + dj) * zg.count + k + dk
            begin = node_begin[node]
            count = node_begin[node + 1] - begin
            inside = np.zeros(n, dtype=bool)
            for m in range(most):
                has = m < count
                row = np.where(has, begin + m, 0)
                inside |= has & (intervals[row, 0] + margin_m <= s) & (s <= intervals[row, 1] - margin_m)
            reachable &= inside
    return reachable, np.where(finite, sample, -1)


__all__ = ["LookupStatus", "QueryResult", "ReachabilityMap", "SnapResult", "reference_reachable"]
