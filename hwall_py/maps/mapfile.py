"""Python face of the .hwmap map file format (docs/map_format.md).

The format has one implementation, in C++ (`hwall/map/map_file.hpp`, bound in hwall_py._core):
the reader, the writer, every validation rule and the canonical header JSON. This module
only carries maps between that code and Python: `MapContents` is hwall::map::MapData as a
dataclass of numpy arrays, `read_map` / `write_map` / `encode_map` / `decode_map` /
`validate_map_contents` call readMapFile / writeMapFile / encodeMapFile / decodeMapFile /
validateMapData. What stays here is what only Python has: refusing Python values that a
C++ field would silently coerce (True as a number, "0.01" as a margin, a string that is not
UTF-8), and conveniences for the code that fills a map (node_index, set_all_intervals,
merge_intervals, describe).

Every refusal is a `MapFileError` (a ValueError) whose `code` is the C++ MapFileErrorCode's
name and whose message, written by the C++ code, names the file, the problem and the fix.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any, Sequence

import numpy as np

from hwall_py import _core

FORMAT_VERSION: int = _core.MAP_FORMAT_VERSION
FORMAT_VERSION_REFINED: int = _core.MAP_FORMAT_VERSION_REFINED  # a map with a refinement section
ERROR_CODES: tuple[str, ...] = tuple(_core.map_file_error_codes())  # hwall::map::toString(code), in enum order
NO_URDF_SHA256 = "0" * 64  # urdf_sha256 of a map not built from a URDF (synthetic)
_I32_MIN, _I32_MAX = -(2**31), 2**31 - 1
_DATA_FIX = "fix the code that built the MapContents"


class MapFileError(ValueError):
    """A map file or a MapContents was refused (the C++ hwall::map::MapFileError, translated
    by the binding).

    `code` is one of ERROR_CODES; `path` is the file concerned, or None for an in-memory map;
    str(error) names the file, the problem and the fix.
    """

    def __init__(self, code: str, message: str, path: str | None = None):
        super().__init__(message)
        self.code = code
        self.path = path


def _data_error(code: str, problem: str) -> MapFileError:
    return MapFileError(code, f"map data: {problem}; {_DATA_FIX}")


@dataclasses.dataclass
class Grid1D:
    """A uniform 1-D grid: node k is at origin_m + k * spacing_m, k = 0 .. count-1."""

    origin_m: float
    spacing_m: float
    count: int

    def node(self, k: int) -> float:
        return self.origin_m + self.spacing_m * k

    def last(self) -> float:
        return self.node(self.count - 1)

    def nodes(self) -> np.ndarray:
        return self.origin_m + self.spacing_m * np.arange(self.count, dtype=np.float64)


@dataclasses.dataclass
class RobotIdentity:
    robot_name: str  # e.g. "kuka_lbr_iiwa_7_r800"
    tool_name: str  # e.g. "hwall_board_400x300x5"
    urdf_sha256: str  # hex SHA-256 of the URDF text; NO_URDF_SHA256 if none
    base_frame: str  # frame of the map's coordinates, e.g. "iiwa_link_0"
    panel_frame: str  # frame whose origin the intervals locate, e.g. "panel"


def _node_begin_array(values: Any) -> np.ndarray:
    """node_begin as uint32 through the binding's conversion, which refuses non-integers and
    values outside 0 .. 2^32 - 1 (bad_node_begin) instead of wrapping them."""
    scratch = _core.MapData()
    scratch.node_begin = values
    return scratch.node_begin


def sub_line_slot(a: int, b: int, r: int) -> int:
    """MapRefinement::subLineSlot: the slot of sub-node (a, b), a, b = 0 .. r, among a refined
    cell's stored sub-lines (order a (r + 1) + b, the four corners skipped); -1 for a corner."""
    return int(_core.MapData.sub_line_slot(int(a), int(b), int(r)))


@dataclasses.dataclass(eq=False)
class Refinement:
    """The refinement section of a version 2 map (hwall::map::MapRefinement,
    docs/map_format.md "Refinement"): refined cell cells[c] = cell_index(i, j, k) is cut
    into r x r sub-cells, r = subdivisions; sub-line slot q of that cell (sub_line_slot)
    owns intervals_m[line_begin[c L + q] : line_begin[c L + q + 1]], L = lines_per_cell."""

    subdivisions: int
    cells: np.ndarray  # uint32 (C,), strictly increasing cell indices
    line_begin: np.ndarray  # uint32 (C L + 1,)
    intervals_m: np.ndarray  # float64 (M, 2)

    @property
    def lines_per_cell(self) -> int:
        return (int(self.subdivisions) + 1) ** 2 - 4

    def line_intervals(self, c: int, slot: int) -> np.ndarray:
        line = int(c) * self.lines_per_cell + int(slot)
        return np.asarray(self.intervals_m[self.line_begin[line] : self.line_begin[line + 1]]).copy()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Refinement):
            return NotImplemented
        return (
            int(self.subdivisions) == int(other.subdivisions)
            and np.array_equal(self.cells, other.cells)
            and np.array_equal(self.line_begin, other.line_begin)
            and np.array_equal(np.asarray(self.intervals_m).reshape(-1, 2), np.asarray(other.intervals_m).reshape(-1, 2))
        )


@dataclasses.dataclass(eq=False)
class MapContents:
    """Contents of a .hwmap file; hwall::map::MapData (see map_data.hpp) with numpy arrays.

    Node (i, j, k) = (yaw sample, d node, z node) owns the intervals
    intervals_m[node_begin[n] : node_begin[n + 1]] with n = node_index(i, j, k); each row
    is (lo, hi) of the panel-centre coordinate s, metres. Construction does not validate
    (so that tests can build bad maps); validate() and write_map() do.
    """

    robot: RobotIdentity
    yaw_samples_rad: np.ndarray
    d_grid: Grid1D
    z_grid: Grid1D
    roll_free: bool
    lookup_margin_m: float = 0.0
    joint_limit_margin_rad: float = 0.0
    build_settings_json: str = "{}"
    node_begin: np.ndarray | None = None  # uint32 (node_count + 1,); None: every node empty
    intervals_m: np.ndarray | None = None  # float64 (interval_count, 2); None: no intervals
    format_version: int = FORMAT_VERSION
    refinement: Refinement | None = None  # version 2 only

    def __post_init__(self) -> None:
        self.yaw_samples_rad = np.array(self.yaw_samples_rad, dtype=np.float64, copy=True).reshape(-1)
        if self.node_begin is None:
            self.node_begin = np.zeros(self.node_count + 1, dtype=np.uint32)
        else:
            self.node_begin = _node_begin_array(self.node_begin)
        if self.intervals_m is None:
            self.intervals_m = np.zeros((0, 2), dtype=np.float64)
        else:
            self.intervals_m = np.array(self.intervals_m, dtype=np.float64, copy=True)

    @classmethod
    def empty(
        cls,
        robot: RobotIdentity,
        yaw_samples_rad: Sequence[float],
        d_grid: Grid1D,
        z_grid: Grid1D,
        *,
        roll_free: bool,
        lookup_margin_m: float = 0.0,
        joint_limit_margin_rad: float = 0.0,
        build_settings: dict | None = None,
    ) -> "MapContents":
        """A map whose nodes hold no intervals yet; fill it with set_all_intervals()."""
        return cls(
            robot=robot,
            yaw_samples_rad=np.asarray(yaw_samples_rad, dtype=np.float64),
            d_grid=d_grid,
            z_grid=z_grid,
            roll_free=roll_free,
            lookup_margin_m=lookup_margin_m,
            joint_limit_margin_rad=joint_limit_margin_rad,
            build_settings_json=canonical_json(build_settings or {}),
        )

    @property
    def orientation_count(self) -> int:
        return int(len(self.yaw_samples_rad))

    @property
    def node_count(self) -> int:
        return self.orientation_count * int(self.d_grid.count) * int(self.z_grid.count)

    @property
    def interval_count(self) -> int:
        return int(len(self.intervals_m))

    @property
    def build_settings(self) -> dict:
        return json.loads(self.build_settings_json)

    def node_index(self, i: int, j: int, k: int) -> int:
        """MapData::node_index: (i, j, k) row-major, k fastest."""
        for name, value, size in (
            ("i (yaw sample)", i, self.orientation_count),
            ("j (d node)", j, self.d_grid.count),
            ("k (z node)", k, self.z_grid.count),
        ):
            if not 0 <= value < size:
                raise IndexError(f"{name} = {value} is outside 0 .. {size - 1}")
        return (int(i) * int(self.d_grid.count) + int(j)) * int(self.z_grid.count) + int(k)

    def intervals(self, i: int, j: int, k: int) -> np.ndarray:
        """A copy of the (n, 2) intervals of node (i, j, k)."""
        n = self.node_index(i, j, k)
        return self.intervals_m[self.node_begin[n] : self.node_begin[n + 1]].copy()

    def set_intervals(self, i: int, j: int, k: int, intervals: Any) -> None:
        """Replace the intervals of node (i, j, k) (sorted and strictly separated, as
        merge_intervals returns them; validate() or write_map() checks that).
        O(interval_count): to fill a whole map, use set_all_intervals."""
        n = self.node_index(i, j, k)
        new = _node_rows(intervals, f"intervals for node ({i}, {j}, {k})")
        begin, end = int(self.node_begin[n]), int(self.node_begin[n + 1])
        self.intervals_m = np.concatenate([self.intervals_m[:begin], new, self.intervals_m[end:]])
        counts = np.diff(self.node_begin.astype(np.int64))
        counts[n] = len(new)
        self.node_begin = _node_begin_from_counts(counts)

    def set_all_intervals(self, per_node: Sequence[Any]) -> None:
        """Replace every node's intervals; per_node[n] holds node n's (n_i, 2) intervals,
        in node_index order (each sorted and strictly separated: merge_intervals)."""
        if len(per_node) != self.node_count:
            raise _data_error(
                "count_mismatch", f"set_all_intervals got {len(per_node)} nodes; the grids have {self.node_count}"
            )
        arrays = [_node_rows(rows, f"intervals for node {n}") for n, rows in enumerate(per_node)]
        self.node_begin = _node_begin_from_counts(np.array([len(a) for a in arrays], dtype=np.int64))
        self.intervals_m = np.concatenate(arrays) if arrays else np.zeros((0, 2))

    @property
    def cell_count(self) -> int:
        return self.orientation_count * (int(self.d_grid.count) - 1) * (int(self.z_grid.count) - 1)

    def cell_index(self, i: int, j: int, k: int) -> int:
        """MapData::cell_index of the cell between d nodes j, j + 1 and z nodes k, k + 1."""
        for name, value, size in (
            ("i (yaw sample)", i, self.orientation_count),
            ("j (d cell)", j, self.d_grid.count - 1),
            ("k (z cell)", k, self.z_grid.count - 1),
        ):
            if not 0 <= value < size:
                raise IndexError(f"{name} = {value} is outside 0 .. {size - 1}")
        return (int(i) * (int(self.d_grid.count) - 1) + int(j)) * (int(self.z_grid.count) - 1) + int(k)

    def set_refinement(self, subdivisions: int, cells: dict[int, Sequence[Any]]) -> None:
        """Give the map a refinement section (format version 2): cells maps a cell index
        (cell_index) to its lines_per_cell sub-lines' (n, 2) intervals in slot order
        (sub_line_slot), each sorted and strictly separated (merge_intervals). An empty dict
        with subdivisions 0 removes the section (back to version 1)."""
        if not cells and int(subdivisions) == 0:
            self.refinement = None
            self.format_version = FORMAT_VERSION
            return
        per_cell = (int(subdivisions) + 1) ** 2 - 4
        order = sorted(int(c) for c in cells)
        counts, rows = [], []
        for c in order:
            lines = cells[c]
            if len(lines) != per_cell:
                raise _data_error(
                    "bad_refinement", f"refined cell {c} has {len(lines)} sub-lines; r = {subdivisions} needs {per_cell}"
                )
            for q, line in enumerate(lines):
                arr = _node_rows(line, f"refined cell {c} sub-line slot {q}")
                counts.append(len(arr))
                rows.append(arr)
        line_begin = np.zeros(len(counts) + 1, dtype=np.int64)
        np.cumsum(np.asarray(counts, dtype=np.int64), out=line_begin[1:])
        self.refinement = Refinement(
            subdivisions=int(subdivisions),
            cells=np.asarray(order, dtype=np.uint32),
            line_begin=line_begin.astype(np.uint32),
            intervals_m=np.concatenate(rows) if rows else np.zeros((0, 2)),
        )
        self.format_version = FORMAT_VERSION_REFINED

    def validate(self) -> None:
        validate_map_contents(self)

    def describe(self) -> str:
        """A few lines saying what the map holds (for `hwall map info`)."""
        yaw_deg = ", ".join(f"{math.degrees(float(y)):g}" for y in self.yaw_samples_rad)
        counts = np.diff(np.asarray(self.node_begin, dtype=np.int64))
        lines = [
            f"format version {self.format_version}",
            f"robot {self.robot.robot_name}, tool {self.robot.tool_name}, urdf sha256 {self.robot.urdf_sha256}",
            f"frames: coordinates in {self.robot.base_frame}, intervals locate {self.robot.panel_frame}",
            f"{self.orientation_count} yaw samples (deg): {yaw_deg}",
            f"d grid: {self.d_grid.count} nodes {self.d_grid.origin_m:g} .. {self.d_grid.last():g} m "
            f"step {self.d_grid.spacing_m:g} m",
            f"z grid: {self.z_grid.count} nodes {self.z_grid.origin_m:g} .. {self.z_grid.last():g} m "
            f"step {self.z_grid.spacing_m:g} m",
            f"board roll {'free' if self.roll_free else 'fixed'}; lookup margin {self.lookup_margin_m:g} m; "
            f"joint limit margin {self.joint_limit_margin_rad:g} rad",
            f"{self.node_count} nodes, {self.interval_count} intervals; "
            f"{int(np.count_nonzero(counts == 0))} empty nodes, at most {int(counts.max(initial=0))} per node",
            f"build: {self.build_settings_json}",
        ]
        if self.refinement is not None:
            ref = self.refinement
            lines.insert(
                -1,
                f"refinement: {len(ref.cells)} of {self.cell_count} cells cut {ref.subdivisions} x "
                f"{ref.subdivisions}, {len(ref.cells) * ref.lines_per_cell} sub-lines, "
                f"{len(np.asarray(ref.intervals_m).reshape(-1, 2))} intervals",
            )
        return "\n".join(lines)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MapContents):
            return NotImplemented
        return (
            self.format_version == other.format_version
            and self.robot == other.robot
            and np.array_equal(self.yaw_samples_rad, other.yaw_samples_rad)
            and self.d_grid == other.d_grid
            and self.z_grid == other.z_grid
            and self.roll_free == other.roll_free
            and self.lookup_margin_m == other.lookup_margin_m
            and self.joint_limit_margin_rad == other.joint_limit_margin_rad
            and self.build_settings_json == other.build_settings_json
            and np.array_equal(self.node_begin, other.node_begin)
            and np.array_equal(self.intervals_m, other.intervals_m)
            and (self.refinement is None) == (other.refinement is None)
            and (self.refinement is None or self.refinement == other.refinement)
        )


def merge_intervals(intervals: Any) -> np.ndarray:
    """Sorts (n, 2) intervals by lo and merges overlapping or touching ones, as a writer
    must (a file refuses touching pairs: [a, b], [b, c] is one interval [a, c])."""
    iv = np.array(intervals, dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(iv)):
        raise MapFileError("non_finite", "merge_intervals: an interval is not finite")
    if np.any(iv[:, 0] > iv[:, 1]):
        raise MapFileError("inverted_interval", "merge_intervals: an interval has lo > hi")
    iv = iv[np.argsort(iv[:, 0], kind="stable")]
    merged: list[list[float]] = []
    for lo, hi in iv:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return np.array(merged, dtype=np.float64).reshape(-1, 2)


def _node_rows(intervals: Any, what: str) -> np.ndarray:
    rows = np.array(intervals, dtype=np.float64)
    if rows.size == 0:
        return np.zeros((0, 2), dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != 2:
        raise _data_error("count_mismatch", f"{what} must have shape (n, 2) (rows lo, hi), not {rows.shape}")
    return rows


def _node_begin_from_counts(counts: np.ndarray) -> np.ndarray:
    node_begin = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=node_begin[1:])
    return _node_begin_array(node_begin)


def canonical_json(value: Any) -> str:
    """The canonical JSON text of `value` (a dict for build_settings_json), as the C++ writer
    stores it in a header (docs/map_format.md, "Canonical form")."""
    try:
        text = json.dumps(value, allow_nan=False)
    except ValueError as error:  # NaN or infinity: JSON has neither
        raise _data_error("non_finite", f"build settings hold a number JSON cannot store ({error})") from None
    return _core.canonical_map_json(text)


# ---- MapContents <-> hwall::map::MapData -----------------------------------------------------


def _string(value: Any, name: str) -> str:
    if not isinstance(value, str):
        raise _data_error("bad_value", f"{name} must be a str, not {type(value).__name__}")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise _data_error("bad_value", f"{name} is not valid UTF-8 (it holds an unpaired surrogate)") from None
    return value


def _real(value: Any, name: str) -> float:
    """A Python/numpy real number as float; str, bool, None are refused rather than converted."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _data_error("bad_value", f"{name} must be a real number, not {type(value).__name__}")
    return float(value)


def _grid_to_core(grid: Grid1D, name: str) -> Any:
    origin = _real(grid.origin_m, f"{name} grid origin_m")
    spacing = _real(grid.spacing_m, f"{name} grid spacing_m")
    count = grid.count
    is_int = isinstance(count, (int, np.integer)) and not isinstance(count, (bool, np.bool_))
    if not is_int or not _I32_MIN <= count <= _I32_MAX:
        raise _data_error("bad_grid", f"{name} grid count {count!r} is not a 32-bit integer")
    return _core.Grid1D(origin, spacing, int(count))


def contents_to_core(contents: MapContents) -> Any:
    """The _core.MapData holding `contents` (not validated here: the C++ callee does that)."""
    c = contents
    version = c.format_version
    is_int = isinstance(version, (int, np.integer)) and not isinstance(version, (bool, np.bool_))
    if not is_int or not 0 <= version < 2**32:
        raise _data_error(
            "unknown_version", f"format_version {version!r} is not a format version; this code knows {FORMAT_VERSION}"
        )
    if not isinstance(c.roll_free, (bool, np.bool_)):
        raise _data_error("bad_value", f"roll_free must be a bool, not {type(c.roll_free).__name__}")
    if not isinstance(c.build_settings_json, str):
        raise _data_error("header_wrong_type", "build_settings_json must be a str holding a JSON object")
    r = c.robot
    data = _core.MapData()
    data.format_version = int(version)
    data.robot = _core.RobotIdentity(
        _string(r.robot_name, "robot.name"),
        _string(r.tool_name, "robot.tool"),
        _string(r.urdf_sha256, "robot.urdf_sha256"),
        _string(r.base_frame, "robot.base_frame"),
        _string(r.panel_frame, "robot.panel_frame"),
    )
    data.yaw_samples_rad = np.asarray(c.yaw_samples_rad, dtype=np.float64).reshape(-1)
    data.d_grid = _grid_to_core(c.d_grid, "d")
    data.z_grid = _grid_to_core(c.z_grid, "z")
    data.roll_free = bool(c.roll_free)
    data.lookup_margin_m = _real(c.lookup_margin_m, "margins.lookup_margin_m")
    data.joint_limit_margin_rad = _real(c.joint_limit_margin_rad, "margins.joint_limit_margin_rad")
    data.build_settings_json = _string(c.build_settings_json, "build_settings_json")
    data.node_begin = c.node_begin
    data.intervals_m = c.intervals_m
    if c.refinement is not None:
        ref = c.refinement
        if not isinstance(ref.subdivisions, (int, np.integer)) or isinstance(ref.subdivisions, (bool, np.bool_)):
            raise _data_error("bad_refinement", f"refinement.subdivisions must be an int, not {ref.subdivisions!r}")
        if not -(2**31) <= int(ref.subdivisions) < 2**31:
            raise _data_error("bad_refinement", f"refinement.subdivisions {ref.subdivisions} is out of range")
        data.refinement_subdivisions = int(ref.subdivisions)
        data.refined_cells = ref.cells
        data.refinement_line_begin = ref.line_begin
        data.refinement_intervals_m = np.asarray(ref.intervals_m, dtype=np.float64).reshape(-1, 2)
    return data


def contents_from_core(data: Any) -> MapContents:
    """A MapContents copy of a _core.MapData."""
    r = data.robot
    grid = lambda g: Grid1D(float(g.origin_m), float(g.spacing_m), int(g.count))  # noqa: E731
    refinement = None
    if int(data.refinement_subdivisions) != 0 or len(data.refinement_line_begin) > 0:
        refinement = Refinement(
            subdivisions=int(data.refinement_subdivisions),
            cells=data.refined_cells,
            line_begin=data.refinement_line_begin,
            intervals_m=data.refinement_intervals_m,
        )
    return MapContents(
        robot=RobotIdentity(r.robot_name, r.tool_name, r.urdf_sha256, r.base_frame, r.panel_frame),
        yaw_samples_rad=data.yaw_samples_rad,
        d_grid=grid(data.d_grid),
        z_grid=grid(data.z_grid),
        roll_free=bool(data.roll_free),
        lookup_margin_m=float(data.lookup_margin_m),
        joint_limit_margin_rad=float(data.joint_limit_margin_rad),
        build_settings_json=data.build_settings_json,
        node_begin=data.node_begin,
        intervals_m=data.intervals_m,
        format_version=int(data.format_version),
        refinement=refinement,
    )


# ---- the format's operations (C++) ---------------------------------------------------------


def validate_map_contents(contents: MapContents) -> None:
    """Every rule a file's contents must satisfy (C++ validateMapData). Raises MapFileError."""
    _core.validate_map_data(contents_to_core(contents))


def encode_map(contents: MapContents) -> bytes:
    """The bytes of a .hwmap file holding `contents` (validated first; C++ encodeMapFile)."""
    return _core.encode_map_file(contents_to_core(contents))


def decode_map(data: bytes, source_name: str = "<bytes>") -> MapContents:
    """Validates and decodes the bytes of a .hwmap file; source_name names them in errors."""
    return contents_from_core(_core.decode_map_file(bytes(data), source_name))


def read_map(path: str | os.PathLike) -> MapContents:
    """Reads and fully validates a .hwmap file (docs/map_format.md). Raises MapFileError."""
    return contents_from_core(_core.read_map_file(os.fspath(path)))


def write_map(path: str | os.PathLike, contents: MapContents) -> None:
    """Validates `contents`, then writes it atomically (C++ writeMapFile): a temporary file in
    the target's directory, fsync, rename over the target, fsync of the directory. On any
    failure the target is left as it was and the temporary removed. The write runs in C++
    without returning to Python, so a Ctrl-C takes effect only after it (old or new file)."""
    _core.write_map_file(os.fspath(path), contents_to_core(contents))


__all__ = [
    "ERROR_CODES",
    "FORMAT_VERSION",
    "FORMAT_VERSION_REFINED",
    "NO_URDF_SHA256",
    "Grid1D",
    "MapContents",
    "MapFileError",
    "Refinement",
    "RobotIdentity",
    "canonical_json",
    "contents_from_core",
    "contents_to_core",
    "decode_map",
    "encode_map",
    "merge_intervals",
    "read_map",
    "sub_line_slot",
    "validate_map_contents",
    "write_map",
]
