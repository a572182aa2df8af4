"""Reading, writing and validating .hwmap reachability map files (docs/map_format.md).

`MapContents` mirrors the C++ `hwall::map::MapData`; `read_map` / `write_map` mirror
`readMapFile` / `writeMapFile`. Both languages apply the same checks in the same order and
write byte-identical files for the same contents (the header JSON is canonical), so a bad
file gets the same `MapFileError.code` from either reader.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import struct
import tempfile
import zlib
from typing import Any, Sequence

import numpy as np

FORMAT_VERSION = 1
MAGIC = b"HWALLMAP"
PREFIX_BYTES = 24  # magic, u32 version, u32 header length, u64 file length
TRAILER_BYTES = 4  # u32 CRC-32
MAX_JSON_NESTING = 64
NO_URDF_SHA256 = "0" * 64  # urdf_sha256 of a map not built from a URDF (synthetic)
# The double nearest to pi is just below pi, so (-pi, pi] in doubles is (-math.pi, math.pi].
_PI = math.pi
_U32_MAX = 2**32 - 1
_I32_MIN, _I32_MAX = -(2**31), 2**31 - 1

ERROR_CODES = (
    "file_not_found",
    "io_error",
    "truncated",
    "trailing_bytes",
    "bad_magic",
    "unknown_version",
    "checksum_mismatch",
    "header_not_json",
    "header_missing_key",
    "header_unknown_key",
    "header_wrong_type",
    "non_finite",
    "bad_value",
    "bad_yaw_samples",
    "bad_grid",
    "count_mismatch",
    "size_mismatch",
    "bad_padding",
    "bad_node_begin",
    "inverted_interval",
    "unsorted_intervals",
    "write_failed",
)

_REBUILD_FIX = "rebuild the map (its writer is broken or the file was edited)"
_DATA_FIX = "fix the code that built the MapContents"


class MapFileError(ValueError):
    """A map file or a MapContents was refused.

    `code` is one of ERROR_CODES (the same names as C++ hwall::map::toString(MapFileErrorCode));
    `path` is the file concerned, or None for an in-memory map; str(error) names the file,
    the problem and the fix.
    """

    def __init__(self, code: str, message: str, path: str | None = None):
        super().__init__(message)
        self.code = code
        self.path = path


@dataclasses.dataclass(frozen=True)
class _Context:
    path: str | None
    subject: str
    fix: str

    def fail(self, code: str, problem: str) -> MapFileError:
        return MapFileError(code, f"{self.subject}: {problem}", self.path)


def _file_context(path: str) -> _Context:
    return _Context(path, f"map file '{path}'", _REBUILD_FIX)


_DATA_CONTEXT = _Context(None, "map data", _DATA_FIX)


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


def _as_float_array(values: Any) -> np.ndarray:
    return np.array(values, dtype=np.float64, copy=True)


@dataclasses.dataclass(eq=False)
class MapContents:
    """Contents of a .hwmap file; mirrors hwall::map::MapData (see map_data.hpp).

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

    def __post_init__(self) -> None:
        self.yaw_samples_rad = _as_float_array(self.yaw_samples_rad).reshape(-1)
        if self.node_begin is None:
            self.node_begin = np.zeros(self.node_count + 1, dtype=np.uint32)
        else:
            self.node_begin = _as_node_begin(self.node_begin, _DATA_CONTEXT)
        if self.intervals_m is None:
            self.intervals_m = np.zeros((0, 2), dtype=np.float64)
        else:
            self.intervals_m = _as_float_array(self.intervals_m)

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
        """Replace the intervals of node (i, j, k). They must already be sorted and strictly
        separated (use merge_intervals on raw ones). O(interval_count): to fill a whole map,
        use set_all_intervals."""
        n = self.node_index(i, j, k)
        new = _checked_node_intervals(intervals, f"intervals for node ({i}, {j}, {k})")
        begin, end = int(self.node_begin[n]), int(self.node_begin[n + 1])
        self.intervals_m = np.concatenate([self.intervals_m[:begin], new, self.intervals_m[end:]])
        counts = np.diff(self.node_begin.astype(np.int64))
        counts[n] = len(new)
        self.node_begin = _node_begin_from_counts(counts)

    def set_all_intervals(self, per_node: Sequence[Any]) -> None:
        """Replace every node's intervals; per_node[n] holds node n's (n_i, 2) intervals,
        in node_index order."""
        if len(per_node) != self.node_count:
            raise MapFileError(
                "count_mismatch",
                f"map data: set_all_intervals got {len(per_node)} nodes; the grids have "
                f"{self.node_count}",
            )
        arrays = [_checked_node_intervals(iv, f"intervals for node {n}") for n, iv in enumerate(per_node)]
        counts = np.array([len(a) for a in arrays], dtype=np.int64)
        self.node_begin = _node_begin_from_counts(counts)
        self.intervals_m = np.concatenate(arrays) if arrays else np.zeros((0, 2))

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


def _checked_node_intervals(intervals: Any, what: str) -> np.ndarray:
    iv = np.array(intervals, dtype=np.float64)
    if iv.size == 0:
        return np.zeros((0, 2), dtype=np.float64)
    if iv.ndim != 2 or iv.shape[1] != 2:
        raise MapFileError("count_mismatch", f"map data: {what} must have shape (n, 2), not {iv.shape}")
    for m, (lo, hi) in enumerate(iv):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise MapFileError("non_finite", f"map data: {what}: interval {m} [{lo!r}, {hi!r}] is not finite")
        if lo > hi:
            raise MapFileError("inverted_interval", f"map data: {what}: interval {m} [{lo!r}, {hi!r}] has lo > hi")
        if m > 0 and not lo > iv[m - 1, 1]:
            raise MapFileError(
                "unsorted_intervals",
                f"map data: {what}: interval {m} [{lo!r}, {hi!r}] does not start after the previous one "
                f"ends ({iv[m - 1, 1]!r}); sort and merge them with merge_intervals",
            )
    return iv


def _node_begin_from_counts(counts: np.ndarray) -> np.ndarray:
    node_begin = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=node_begin[1:])
    if node_begin[-1] > _U32_MAX:
        raise MapFileError("count_mismatch", "map data: more intervals than 32-bit node_begin can address")
    return node_begin.astype(np.uint32)


def _as_node_begin(values: Any, ctx: _Context) -> np.ndarray:
    """node_begin as uint32 without silent wrap-around of out-of-range integers."""
    array = np.asarray(values)
    if array.dtype == np.uint32:
        return array.reshape(-1).copy()
    if array.size and array.dtype.kind not in "iu":
        raise ctx.fail("bad_node_begin", f"node_begin must hold integers, not {array.dtype}; {ctx.fix}")
    array = array.astype(np.int64).reshape(-1)
    if array.size and (array.min() < 0 or array.max() > _U32_MAX):
        raise ctx.fail("bad_node_begin", f"node_begin holds values outside 0 .. 2^32 - 1; {ctx.fix}")
    return array.astype(np.uint32)


# ---- JSON ----------------------------------------------------------------------------------


def canonical_json(value: Any) -> str:
    """The one JSON text a header (or build object) is written as, in both languages."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


class _NumberOverflow(Exception):
    pass


def _parse_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NumberOverflow(text)
    return value


def _parse_int(text: str) -> int | float:
    # nlohmann::json keeps integers in int64 / uint64 and reads larger ones as doubles; do
    # the same, so both readers see the same types.
    try:
        value = int(text)
        if -(2**63) <= value < 2**64:
            return value
    except ValueError:  # more digits than Python converts: certainly not an int64
        pass
    return _parse_float(text)


def _refuse_constant(text: str) -> Any:
    raise json.JSONDecodeError(f"{text} is not JSON", text, 0)


def _check_parsed_json(value: Any, depth: int) -> str | None:
    """First problem that nlohmann's parser would also refuse: nesting, lone surrogates."""
    if isinstance(value, (dict, list)):
        if depth + 1 > MAX_JSON_NESTING:
            return f"it nests deeper than {MAX_JSON_NESTING} levels"
        items = value.items() if isinstance(value, dict) else enumerate(value)
        for key, element in items:
            if isinstance(key, str):
                problem = _check_string(key)
                if problem:
                    return problem
            problem = _check_parsed_json(element, depth + 1)
            if problem:
                return problem
    elif isinstance(value, str):
        return _check_string(value)
    return None


def _check_string(text: str) -> str | None:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return "a string holds an unpaired UTF-16 surrogate"
    return None


def _parse_json_strict(text: str | bytes, ctx: _Context, what: str) -> Any:
    """Strict parse: UTF-8, no duplicate keys, no NaN/Infinity, nesting <= 64; a number
    too large for a double is non-finite."""
    duplicates: list[str] = []

    def pairs_hook(pairs: list[tuple[str, Any]]) -> dict:
        result: dict = {}
        for key, value in pairs:
            if key in result and not duplicates:
                duplicates.append(f'key "{key}" appears twice in one object')
            result[key] = value
        return result

    try:
        if isinstance(text, bytes):
            if text.startswith(b"\xef\xbb\xbf"):
                raise ValueError("it starts with a byte-order mark")
            text = text.decode("utf-8")
        value = json.loads(
            text,
            object_pairs_hook=pairs_hook,
            parse_float=_parse_float,
            parse_int=_parse_int,
            parse_constant=_refuse_constant,
        )
    except _NumberOverflow as error:
        raise ctx.fail("non_finite", f"{what} holds a number too large for a double ({error}); {ctx.fix}") from None
    except (ValueError, RecursionError) as error:  # JSONDecodeError, UnicodeDecodeError
        raise ctx.fail("header_not_json", f"{what} is not valid JSON ({error}); {ctx.fix}") from None
    problem = duplicates[0] if duplicates else _check_parsed_json(value, 0)
    if problem:
        raise ctx.fail("header_not_json", f"{what} is not acceptable JSON: {problem}; {ctx.fix}")
    return value


# ---- header schema ------------------------------------------------------------------------

_GRID_SCHEMA = (("origin_m", "number", None), ("spacing_m", "number", None), ("count", "integer", None))
_HEADER_SCHEMA = (
    (
        "robot",
        "object",
        (
            ("name", "string", None),
            ("tool", "string", None),
            ("urdf_sha256", "string", None),
            ("base_frame", "string", None),
            ("panel_frame", "string", None),
        ),
    ),
    ("yaw_samples_rad", "number_array", None),
    ("grid", "object", (("d", "object", _GRID_SCHEMA), ("z", "object", _GRID_SCHEMA))),
    ("roll_free", "boolean", None),
    ("margins", "object", (("lookup_margin_m", "number", None), ("joint_limit_margin_rad", "number", None))),
    ("node_count", "integer", None),
    ("interval_count", "integer", None),
    ("build", "any_object", None),
)

_KIND_NAMES = {
    "object": "an object",
    "any_object": "an object",
    "string": "a string",
    "boolean": "true or false",
    "number": "a number",
    "integer": "an integer",
    "number_array": "an array of numbers",
}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _has_kind(value: Any, kind: str) -> bool:
    if kind in ("object", "any_object"):
        return isinstance(value, dict)
    if kind == "string":
        return isinstance(value, str)
    if kind == "boolean":
        return isinstance(value, bool)
    if kind == "number":
        return _is_number(value)
    if kind == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "number_array":
        return isinstance(value, list)
    raise AssertionError(kind)


def _json_type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, float):
        return "a non-integer number"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "an object"
    return "null"


def _check_schema(obj: dict, fields: tuple, prefix: str, ctx: _Context) -> None:
    """Keys in schema order: missing, then wrong type (recursing), then unknown keys."""
    for key, kind, children in fields:
        name = prefix + key
        if key not in obj:
            raise ctx.fail("header_missing_key", f'header key "{name}" is missing; {ctx.fix}')
        value = obj[key]
        if not _has_kind(value, kind):
            raise ctx.fail(
                "header_wrong_type",
                f'header key "{name}" must be {_KIND_NAMES[kind]}, not {_json_type_name(value)}; {ctx.fix}',
            )
        if kind == "number_array":
            for q, element in enumerate(value):
                if not _is_number(element):
                    raise ctx.fail(
                        "header_wrong_type",
                        f'header key "{name}[{q}]" must be a number, not {_json_type_name(element)}; {ctx.fix}',
                    )
        if kind == "object":
            _check_schema(value, children, name + ".", ctx)
    known = {key for key, _, _ in fields}
    for key in sorted(obj):  # C++ iterates its std::map in this (code-point) order
        if key not in known:
            raise ctx.fail(
                "header_unknown_key",
                f'header key "{prefix}{key}" is not part of format version 1 (a typo, or a file '
                f"from another writer); {ctx.fix}",
            )


# ---- validation ---------------------------------------------------------------------------


def _check_name(value: Any, name: str, ctx: _Context) -> None:
    if not isinstance(value, str):
        raise ctx.fail("bad_value", f"{name} must be a str, not {type(value).__name__}; {ctx.fix}")
    if not value:
        raise ctx.fail("bad_value", f"{name} is empty; {ctx.fix}")
    if _check_string(value):
        raise ctx.fail("bad_value", f"{name} is not valid UTF-8; {ctx.fix}")


def _as_float(value: Any, name: str, ctx: _Context) -> float:
    """A Python/numpy real number as float; anything else (str, bool, None) is refused
    rather than converted."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ctx.fail("bad_value", f"{name} must be a real number, not {type(value).__name__}; {ctx.fix}")
    return float(value)


def _check_grid(grid: Grid1D, name: str, ctx: _Context) -> None:
    origin = _as_float(grid.origin_m, f"{name} grid origin_m", ctx)
    spacing = _as_float(grid.spacing_m, f"{name} grid spacing_m", ctx)
    if not (math.isfinite(origin) and math.isfinite(spacing)):
        raise ctx.fail(
            "non_finite",
            f"{name} grid has origin_m = {origin!r}, spacing_m = {spacing!r}; both must be finite; {ctx.fix}",
        )
    if not spacing > 0.0:
        raise ctx.fail("bad_grid", f"{name} grid spacing_m = {spacing!r} m; it must be > 0; {ctx.fix}")
    count = grid.count
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not _I32_MIN <= count <= _I32_MAX:
        raise ctx.fail("bad_grid", f"{name} grid count {count!r} is not a 32-bit integer; {ctx.fix}")
    if count < 2:
        raise ctx.fail(
            "bad_grid",
            f"{name} grid count = {count}; it must be >= 2 (a lookup interpolates between nodes); {ctx.fix}",
        )
    if not math.isfinite(origin + spacing * float(count - 1)):
        raise ctx.fail(
            "bad_grid", f"{name} grid's last node origin_m + spacing_m * (count - 1) is not finite; {ctx.fix}"
        )


def _validate_header_fields(c: MapContents, ctx: _Context) -> None:
    if c.format_version != FORMAT_VERSION:
        raise ctx.fail(
            "unknown_version",
            f"format_version is {c.format_version}; this code knows version {FORMAT_VERSION} only "
            f"(set format_version = {FORMAT_VERSION})",
        )
    robot = c.robot
    _check_name(robot.robot_name, "robot.name", ctx)
    _check_name(robot.tool_name, "robot.tool", ctx)
    _check_name(robot.urdf_sha256, "robot.urdf_sha256", ctx)
    sha = robot.urdf_sha256
    if len(sha) != 64 or any(ch not in "0123456789abcdef" for ch in sha):
        raise ctx.fail(
            "bad_value",
            f'robot.urdf_sha256 "{sha}" is not 64 lowercase hex digits (the SHA-256 of the URDF text; '
            f"64 zeros for a map not built from a URDF); {ctx.fix}",
        )
    _check_name(robot.base_frame, "robot.base_frame", ctx)
    _check_name(robot.panel_frame, "robot.panel_frame", ctx)

    yaw = np.asarray(c.yaw_samples_rad, dtype=np.float64).reshape(-1)
    if yaw.size == 0:
        raise ctx.fail("bad_yaw_samples", f"yaw_samples_rad is empty; a map needs at least one orientation; {ctx.fix}")
    bad = np.flatnonzero(~np.isfinite(yaw))
    if bad.size:
        i = int(bad[0])
        raise ctx.fail("non_finite", f"yaw_samples_rad[{i}] = {float(yaw[i])!r}; {ctx.fix}")
    for i, value in enumerate(yaw.tolist()):
        if not -_PI < value <= _PI:
            raise ctx.fail(
                "bad_yaw_samples",
                f"yaw_samples_rad[{i}] = {value!r} rad is outside (-pi, pi]; wrap it into (-pi, pi]; {ctx.fix}",
            )
        if i > 0 and not value > yaw[i - 1]:
            raise ctx.fail(
                "bad_yaw_samples",
                f"yaw_samples_rad[{i}] = {value!r} is not greater than [{i - 1}] = {float(yaw[i - 1])!r}; "
                f"the samples must be strictly increasing; {ctx.fix}",
            )
    _check_grid(c.d_grid, "d", ctx)
    _check_grid(c.z_grid, "z", ctx)

    for value, name in (
        (c.lookup_margin_m, "margins.lookup_margin_m"),
        (c.joint_limit_margin_rad, "margins.joint_limit_margin_rad"),
    ):
        value = _as_float(value, name, ctx)
        if not math.isfinite(value):
            raise ctx.fail("non_finite", f"{name} = {value!r}; {ctx.fix}")
        if value < 0.0:
            raise ctx.fail("bad_value", f"{name} = {value!r}; a margin must be >= 0; {ctx.fix}")

    if not isinstance(c.roll_free, (bool, np.bool_)):
        raise ctx.fail("bad_value", f"roll_free must be a bool, not {type(c.roll_free).__name__}; {ctx.fix}")
    if not isinstance(c.build_settings_json, str):
        raise ctx.fail("header_wrong_type", f"build_settings_json must be a str holding a JSON object; {ctx.fix}")
    build = _parse_json_strict(c.build_settings_json, ctx, "build_settings_json")
    if not isinstance(build, dict):
        raise ctx.fail(
            "header_wrong_type",
            f'build_settings_json must be a JSON object ("{{}}" if there is nothing to record), not '
            f"{_json_type_name(build)}; {ctx.fix}",
        )


def _describe_node(c: MapContents, n: int) -> str:
    nz, nd = int(c.z_grid.count), int(c.d_grid.count)
    i, j, k = n // (nd * nz), (n // nz) % nd, n % nz
    return (
        f"node (i, j, k) = ({i}, {j}, {k}) (yaw {float(c.yaw_samples_rad[i])!r} rad, "
        f"d {c.d_grid.node(j)!r} m, z {c.z_grid.node(k)!r} m)"
    )


def _validate_arrays(c: MapContents, ctx: _Context) -> None:
    node_count = c.node_count
    node_begin = _as_node_begin(c.node_begin, ctx)
    if node_begin.size != node_count + 1:
        raise ctx.fail(
            "count_mismatch",
            f"node_begin has {node_begin.size} entries; the grids ({c.orientation_count} yaw x "
            f"{c.d_grid.count} d x {c.z_grid.count} z = {node_count} nodes) need node_count + 1 = "
            f"{node_count + 1}; {ctx.fix}",
        )
    iv = np.asarray(c.intervals_m)
    if iv.ndim != 2 or iv.shape[1] != 2:
        raise ctx.fail(
            "count_mismatch", f"intervals_m has shape {iv.shape}; it must be (interval_count, 2); {ctx.fix}"
        )
    if iv.dtype != np.float64:
        if iv.size and iv.dtype.kind not in "fiu":
            raise ctx.fail("bad_value", f"intervals_m must hold float64, not {iv.dtype}; {ctx.fix}")
        iv = iv.astype(np.float64)
    interval_count = len(iv)
    if interval_count > _U32_MAX:
        raise ctx.fail(
            "count_mismatch",
            f"intervals_m holds {interval_count} intervals, more than node_begin's 32-bit indices can "
            f"address; {ctx.fix}",
        )
    nb = node_begin.astype(np.int64)
    if nb[0] != 0:
        raise ctx.fail("bad_node_begin", f"node_begin[0] = {nb[0]}; it must be 0; {ctx.fix}")
    decreasing = np.flatnonzero(nb[1:] < nb[:-1])
    if decreasing.size:
        q = int(decreasing[0]) + 1
        raise ctx.fail(
            "bad_node_begin",
            f"node_begin decreases at entry {q} ({nb[q - 1]} then {nb[q]}); it must be non-decreasing; {ctx.fix}",
        )
    if nb[-1] != interval_count:
        raise ctx.fail(
            "bad_node_begin",
            f"node_begin ends at {nb[-1]} but there are {interval_count} intervals; it must end at the "
            f"interval count; {ctx.fix}",
        )
    if interval_count == 0:
        return
    lo, hi = iv[:, 0], iv[:, 1]
    starts = np.zeros(interval_count, dtype=bool)
    nonempty = nb[:-1] < nb[1:]
    starts[nb[:-1][nonempty]] = True
    previous_hi = np.concatenate([[np.nan], hi[:-1]])
    with np.errstate(invalid="ignore"):
        bad_finite = ~(np.isfinite(lo) & np.isfinite(hi))
        bad_inverted = lo > hi
        bad_order = ~starts & ~(lo > previous_hi)
    bad = bad_finite | bad_inverted | bad_order
    if not bad.any():
        return
    m = int(np.argmax(bad))
    n = int(np.searchsorted(nb, m, side="right")) - 1
    which = (
        f"{_describe_node(c, n)}, interval {m - nb[n]} [{float(lo[m])!r}, {float(hi[m])!r}] m"
    )
    if bad_finite[m]:
        raise ctx.fail("non_finite", f"{which} is not finite; {ctx.fix}")
    if bad_inverted[m]:
        raise ctx.fail(
            "inverted_interval", f"{which} has lo > hi; an interval is stored as [lo, hi] with lo <= hi; {ctx.fix}"
        )
    raise ctx.fail(
        "unsorted_intervals",
        f"{which} does not start after the previous one ends ({float(hi[m - 1])!r} m); a node's intervals "
        f"must be sorted and strictly separated: sort them and merge overlapping or touching ones "
        f"(hwall_py.maps.merge_intervals); {ctx.fix}",
    )


def _validate(c: MapContents, ctx: _Context) -> None:
    _validate_header_fields(c, ctx)
    _validate_arrays(c, ctx)


def validate_map_contents(contents: MapContents) -> None:
    """Every rule a file's contents must satisfy (C++ validateMapData). Raises MapFileError."""
    _validate(contents, _DATA_CONTEXT)


# ---- encode / decode -----------------------------------------------------------------------


def _align8(n: int) -> int:
    return (n + 7) & ~7


def _layout(header_length: int, node_count: int, interval_count: int) -> tuple[int, int, int]:
    node_begin_offset = _align8(PREFIX_BYTES + header_length)
    intervals_offset = _align8(node_begin_offset + 4 * (node_count + 1))
    return node_begin_offset, intervals_offset, intervals_offset + 16 * interval_count + TRAILER_BYTES


def _encode(c: MapContents, ctx: _Context) -> bytes:
    _validate(c, ctx)
    node_begin = _as_node_begin(c.node_begin, ctx)
    intervals = np.asarray(c.intervals_m, dtype=np.float64)
    header = {
        "robot": {
            "name": c.robot.robot_name,
            "tool": c.robot.tool_name,
            "urdf_sha256": c.robot.urdf_sha256,
            "base_frame": c.robot.base_frame,
            "panel_frame": c.robot.panel_frame,
        },
        "yaw_samples_rad": [float(y) for y in np.asarray(c.yaw_samples_rad, dtype=np.float64).reshape(-1)],
        "grid": {
            name: {"origin_m": float(g.origin_m), "spacing_m": float(g.spacing_m), "count": int(g.count)}
            for name, g in (("d", c.d_grid), ("z", c.z_grid))
        },
        "roll_free": bool(c.roll_free),
        "margins": {
            "lookup_margin_m": float(c.lookup_margin_m),
            "joint_limit_margin_rad": float(c.joint_limit_margin_rad),
        },
        "node_count": int(node_begin.size - 1),
        "interval_count": int(len(intervals)),
        "build": _parse_json_strict(c.build_settings_json, ctx, "build_settings_json"),
    }
    text = canonical_json(header).encode("ascii")
    node_begin_offset, intervals_offset, file_length = _layout(len(text), node_begin.size - 1, len(intervals))
    if len(text) > _U32_MAX:
        raise ctx.fail("count_mismatch", f"the header is too large for the format; {ctx.fix}")
    buffer = bytearray(file_length - TRAILER_BYTES)
    buffer[0:8] = MAGIC
    struct.pack_into("<IIQ", buffer, 8, FORMAT_VERSION, len(text), file_length)
    buffer[PREFIX_BYTES : PREFIX_BYTES + len(text)] = text
    buffer[node_begin_offset : node_begin_offset + 4 * node_begin.size] = node_begin.astype("<u4").tobytes()
    buffer[intervals_offset : intervals_offset + 16 * len(intervals)] = intervals.astype("<f8").tobytes()
    return bytes(buffer) + struct.pack("<I", zlib.crc32(buffer) & 0xFFFFFFFF)


def encode_map(contents: MapContents) -> bytes:
    """The bytes of a .hwmap file holding `contents` (validated first)."""
    return _encode(contents, _DATA_CONTEXT)


def _decode(data: bytes, ctx: _Context) -> MapContents:
    size = len(data)
    # 1. Prefix: magic, version, declared length. Nothing else is read before the checksum.
    magic_bytes = min(size, len(MAGIC))
    if data[:magic_bytes] != MAGIC[:magic_bytes]:
        raise ctx.fail(
            "bad_magic",
            f'does not start with "HWALLMAP" (first bytes, hex: {data[:magic_bytes].hex()}); it is not a '
            f"hwall map file: give the path of a .hwmap file",
        )
    if size < PREFIX_BYTES:
        raise ctx.fail(
            "truncated",
            "the file is empty; copy it again or rebuild the map"
            if size == 0
            else f"truncated: only {size} bytes, less than the {PREFIX_BYTES}-byte prefix; copy it again or "
            f"rebuild the map",
        )
    version, header_length, declared_length = struct.unpack_from("<IIQ", data, 8)
    if version != FORMAT_VERSION:
        advice = (
            "the map was written by a newer hwall: update hwall or rebuild the map with this one"
            if version > FORMAT_VERSION
            else "version 0 does not exist: the file is corrupt; copy it again or rebuild the map"
        )
        raise ctx.fail(
            "unknown_version",
            f"format version {version} is not known to this reader (it reads version {FORMAT_VERSION}); {advice}",
        )
    if size < declared_length:
        raise ctx.fail(
            "truncated",
            f"truncated: the file has {size} bytes but its prefix declares {declared_length} (cut short by an "
            f"interrupted copy or write, or a corrupt length field); copy it again or rebuild the map",
        )
    if size > declared_length:
        raise ctx.fail(
            "trailing_bytes",
            f"{size - declared_length} trailing bytes: the file has {size} bytes but its prefix declares "
            f"{declared_length} (data appended, a bad copy, or a corrupt length field); copy it again or "
            f"rebuild the map",
        )
    if size < PREFIX_BYTES + TRAILER_BYTES:
        raise ctx.fail(
            "size_mismatch", f"declares a length of {size} bytes, too short to hold a checksum; {ctx.fix}"
        )
    # 2. Checksum over every byte before the trailer.
    (stored_crc,) = struct.unpack_from("<I", data, size - TRAILER_BYTES)
    computed_crc = zlib.crc32(memoryview(data)[: size - TRAILER_BYTES]) & 0xFFFFFFFF
    if stored_crc != computed_crc:
        raise ctx.fail(
            "checksum_mismatch",
            f"checksum mismatch (stored 0x{stored_crc:08x}, computed 0x{computed_crc:08x}): the file is corrupt "
            f"(disk or transfer error, or edited by hand); copy it again or rebuild the map",
        )
    # 3. Header: JSON, schema, values.
    if header_length > size - PREFIX_BYTES - TRAILER_BYTES:
        raise ctx.fail("size_mismatch", f"header length {header_length} runs past the end of the file; {ctx.fix}")
    header = _parse_json_strict(bytes(data[PREFIX_BYTES : PREFIX_BYTES + header_length]), ctx, "the header")
    if not isinstance(header, dict):
        raise ctx.fail(
            "header_wrong_type", f"the header must be a JSON object, not {_json_type_name(header)}; {ctx.fix}"
        )
    _check_schema(header, _HEADER_SCHEMA, "", ctx)

    robot = header["robot"]
    grids = {}
    for name in ("d", "z"):
        g = header["grid"][name]
        if not _I32_MIN <= g["count"] <= _I32_MAX:
            raise ctx.fail("bad_grid", f"{name} grid count {g['count']} is out of the 32-bit range; {ctx.fix}")
        grids[name] = Grid1D(float(g["origin_m"]), float(g["spacing_m"]), int(g["count"]))
    contents = MapContents(
        robot=RobotIdentity(
            robot_name=robot["name"],
            tool_name=robot["tool"],
            urdf_sha256=robot["urdf_sha256"],
            base_frame=robot["base_frame"],
            panel_frame=robot["panel_frame"],
        ),
        yaw_samples_rad=np.array([float(y) for y in header["yaw_samples_rad"]], dtype=np.float64),
        d_grid=grids["d"],
        z_grid=grids["z"],
        roll_free=header["roll_free"],
        lookup_margin_m=float(header["margins"]["lookup_margin_m"]),
        joint_limit_margin_rad=float(header["margins"]["joint_limit_margin_rad"]),
        build_settings_json=canonical_json(header["build"]),
        node_begin=np.zeros(1, dtype=np.uint32),  # placeholders until the counts are checked
        intervals_m=np.zeros((0, 2)),
        format_version=version,
    )
    _validate_header_fields(contents, ctx)

    # 4. Counts and layout.
    node_count = contents.node_count
    header_nodes = header["node_count"]
    if header_nodes < 0 or header_nodes != node_count:
        raise ctx.fail(
            "count_mismatch",
            f"header node_count {header_nodes} is not yaw samples x d count x z count = "
            f"{contents.orientation_count} x {contents.d_grid.count} x {contents.z_grid.count} = {node_count}; "
            f"{ctx.fix}",
        )
    interval_count = header["interval_count"]
    if not 0 <= interval_count <= _U32_MAX:
        raise ctx.fail(
            "count_mismatch",
            f"header interval_count {interval_count} is not in 0 .. 2^32 - 1 (node_begin holds 32-bit "
            f"indices); {ctx.fix}",
        )
    node_begin_offset, intervals_offset, file_length = _layout(header_length, node_count, interval_count)
    if file_length != size:
        raise ctx.fail(
            "size_mismatch",
            f"the file has {size} bytes but its header ({node_count} nodes, {interval_count} intervals) implies "
            f"{file_length}; {ctx.fix}",
        )
    for begin, end in (
        (PREFIX_BYTES + header_length, node_begin_offset),
        (node_begin_offset + 4 * (node_count + 1), intervals_offset),
    ):
        for q in range(begin, end):
            if data[q] != 0:
                raise ctx.fail("bad_padding", f"padding byte at offset {q} is {data[q]}, not 0; {ctx.fix}")

    # 5. Arrays.
    contents.node_begin = np.frombuffer(data, dtype="<u4", count=node_count + 1, offset=node_begin_offset).astype(
        np.uint32
    )
    contents.intervals_m = (
        np.frombuffer(data, dtype="<f8", count=2 * interval_count, offset=intervals_offset)
        .astype(np.float64)
        .reshape(interval_count, 2)
    )
    _validate_arrays(contents, ctx)
    return contents


def decode_map(data: bytes, source_name: str = "<bytes>") -> MapContents:
    """Validates and decodes the bytes of a .hwmap file; source_name names them in errors."""
    return _decode(bytes(data), _file_context(source_name))


def read_map(path: str | os.PathLike) -> MapContents:
    """Reads and fully validates a .hwmap file (docs/map_format.md). Raises MapFileError."""
    p = os.fspath(path)
    try:
        with open(p, "rb") as f:
            data = f.read()
    except (FileNotFoundError, NotADirectoryError):
        raise MapFileError(
            "file_not_found",
            f"map file '{p}': no such file; check the path (relative paths start at the working directory "
            f"{os.getcwd()}) or build the map first",
            p,
        ) from None
    except IsADirectoryError:
        raise MapFileError("io_error", f"map file '{p}': is a directory; give the path of a .hwmap file", p) from None
    except OSError as error:
        message = f"map file '{p}': cannot read: {error}; check the file's permissions"
        raise MapFileError("io_error", message, p) from None
    return _decode(data, _file_context(p))


# ---- atomic write ------------------------------------------------------------------------


def _new_file_mode() -> int:
    """What open(..., 0o666) would give under the process umask, read from /proc (os.umask
    can only be read by changing it, which races other threads)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o644


def write_map(path: str | os.PathLike, contents: MapContents) -> None:
    """Validates `contents`, then writes it atomically: a temporary file in the target's
    directory, fsync, os.replace over the target, fsync of the directory. On any failure,
    including KeyboardInterrupt, the target is left as it was and the temporary removed."""
    p = os.fspath(path)
    data = _encode(contents, _Context(p, f"map data to write to '{p}' (nothing was written)", _DATA_FIX))
    directory = os.path.dirname(os.path.abspath(p))

    def failure(step: str, error: OSError) -> MapFileError:
        return MapFileError(
            "write_failed",
            f"cannot write map file '{p}': {step}: {error.strerror or error}; check that the directory exists "
            f"and is writable and the disk is not full (the target was not changed)",
            p,
        )

    try:
        fd, temp = tempfile.mkstemp(prefix=f".{os.path.basename(p)}.tmp-", dir=directory)
    except OSError as error:
        raise failure(f"cannot create a temporary file in '{directory}'", error) from error
    step = f"cannot write {temp}"
    try:
        try:
            existing = os.stat(p)
            mode = existing.st_mode & 0o7777 if os.path.isfile(p) else _new_file_mode()
        except FileNotFoundError:
            mode = _new_file_mode()
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            fd = -1  # owned by f now
            f.write(data)
            f.flush()
            step = f"cannot fsync {temp}"
            os.fsync(f.fileno())
        step = f"cannot rename {temp} to the target"
        os.replace(temp, p)
    except BaseException as error:
        if fd >= 0:
            os.close(fd)
        try:
            os.unlink(temp)
        except FileNotFoundError:
            pass
        if isinstance(error, OSError):
            raise failure(step, error) from error
        raise
    # Make the rename itself durable; the file is already complete either way.
    try:
        dir_fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


__all__ = [
    "ERROR_CODES",
    "FORMAT_VERSION",
    "MAGIC",
    "NO_URDF_SHA256",
    "Grid1D",
    "MapContents",
    "MapFileError",
    "RobotIdentity",
    "canonical_json",
    "decode_map",
    "encode_map",
    "merge_intervals",
    "read_map",
    "validate_map_contents",
    "write_map",
]
