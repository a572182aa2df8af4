"""Tests of the .hwmap format (docs/map_format.md) as Python sees it: the one implementation
(C++, hwall/map/map_file.hpp) through hwall_py.maps and the bindings. The golden file shared
with tests/cpp/test_map_file.cpp, round trips (the shipped maps too), every refusal rule,
every byte flip and truncation, the canonical header against its definition (oracles.py),
atomic writes, the MapContents helpers and the synthetic ball maps."""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from hwall_py.maps import (
    ERROR_CODES,
    NO_URDF_SHA256,
    Grid1D,
    MapContents,
    MapFileError,
    RobotIdentity,
    ball_chord,
    decode_map,
    encode_map,
    merge_intervals,
    read_map,
    sphere_map,
    validate_map_contents,
    write_map,
)
from hwall_py.maps import mapfile
from oracles import reference_canonical_json  # tests/python/oracles.py (pytest puts tests/python on sys.path)

REPO = Path(__file__).resolve().parents[2]

# ---- the golden map: the same map and bytes as tests/cpp/test_map_file.cpp ---------------

GOLDEN_BUILD_JSON = (
    '{ "solver": "ipopt", "seed": 7, "w": "\u00fc", '
    '"note": "h\\u00e9 \\u2603 \\ud83d\\ude00 \\"q\\"\\n\\t\\u007f\\\\", "tol": 1e-8, '
    '"big": 18446744073709551615, "neg": -3, "nested": {"z": [], "a": [true, false, null, 1.5e300, -0.0]}, '
    '"edges": [1e16, 1234567890123456.0, 0.0001, 0.00001234, 5e-324, 1.7976931348623157e308, 100.0, 2.5] }'
)

GOLDEN_HEX = "".join(
    [
        "4857414c4c4d4150010000000b030000ec030000000000007b226275696c64223a7b22626967223a3138343436373434",
        "3037333730393535313631352c226564676573223a5b31652b31362c313233343536373839303132333435362e302c30",
        "2e303030312c312e323334652d30352c35652d3332342c312e37393736393331333438363233313537652b3330382c31",
        "30302e302c322e355d2c226e6567223a2d332c226e6573746564223a7b2261223a5b747275652c66616c73652c6e756c",
        "6c2c312e35652b3330302c2d302e305d2c227a223a5b5d7d2c226e6f7465223a22685c7530306539205c753236303320",
        "5c75643833645c7564653030205c22715c225c6e5c745c75303037665c5c222c2273656564223a372c22736f6c766572",
        "223a2269706f7074222c22746f6c223a31652d30382c2277223a225c7530306663227d2c2267726964223a7b2264223a",
        "7b22636f756e74223a322c226f726967696e5f6d223a302e332c2273706163696e675f6d223a302e30357d2c227a223a",
        "7b22636f756e74223a332c226f726967696e5f6d223a2d302e32352c2273706163696e675f6d223a302e3132357d7d2c",
        "22696e74657276616c5f636f756e74223a372c226d617267696e73223a7b226a6f696e745f6c696d69745f6d61726769",
        "6e5f726164223a302e303334392c226c6f6f6b75705f6d617267696e5f6d223a302e30317d2c226e6f64655f636f756e",
        "74223a31382c22726f626f74223a7b22626173655f6672616d65223a22696977615f6c696e6b5f30222c226e616d6522",
        "3a226b756b615f6c62725f696977615f375f72383030222c2270616e656c5f6672616d65223a2270616e656c222c2274",
        "6f6f6c223a226877616c6c5f626f6172645f343030783330307835222c22757264665f736861323536223a2230313233",
        "343536373839616263646566303132333435363738396162636465663031323334353637383961626364656630313233",
        "343536373839616263646566227d2c22726f6c6c5f66726565223a66616c73652c227961775f73616d706c65735f7261",
        "64223a5b2d302e373835333938313633333937343438332c31652d30352c302e315d7d00000000000000000000000000",
        "010000000200000004000000040000000500000005000000050000000500000005000000060000000600000006000000",
        "060000000600000006000000060000000700000000000000000000000000e0bf000000000000e03f0000000000000080",
        "0000000000000000000000000000f4bf000000000000e8bf9a9999999999b93f0080e03779c3414376830df4f521843e",
        "8dedb5a0f7c6903e555555555555d5bf555555555555e53f00000000000000c00000000000000840e9ed9dfd",
    ]
)


def golden_map() -> MapContents:
    per_node: list[list[list[float]]] = [[] for _ in range(18)]
    per_node[1] = [[-0.5, 0.5]]
    per_node[2] = [[-0.0, 0.0]]
    per_node[3] = [[-1.25, -0.75], [0.1, 1e16]]
    per_node[5] = [[1.5e-07, 2.5e-07]]
    per_node[10] = [[-1.0 / 3.0, 2.0 / 3.0]]
    per_node[17] = [[-2.0, 3.0]]
    contents = MapContents(
        robot=RobotIdentity(
            "kuka_lbr_iiwa_7_r800", "hwall_board_400x300x5", "0123456789abcdef" * 4, "iiwa_link_0", "panel"
        ),
        yaw_samples_rad=[-0.7853981633974483, 1e-05, 0.1],
        d_grid=Grid1D(0.3, 0.05, 2),
        z_grid=Grid1D(-0.25, 0.125, 3),
        roll_free=False,
        lookup_margin_m=0.01,
        joint_limit_margin_rad=0.0349,
        build_settings_json=GOLDEN_BUILD_JSON,
    )
    contents.set_all_intervals(per_node)
    return contents


GOLDEN = bytes.fromhex(GOLDEN_HEX)


def test_golden_bytes_are_the_canonical_encoding():
    assert encode_map(golden_map()) == GOLDEN


def test_golden_file_decodes_to_the_golden_map():
    decoded = decode_map(GOLDEN)
    expected = golden_map()
    assert decoded.robot == expected.robot
    assert decoded.yaw_samples_rad.tolist() == [-0.7853981633974483, 1e-05, 0.1]
    assert decoded.node_begin.dtype == np.uint32
    assert decoded.intervals_m.dtype == np.float64 and decoded.intervals_m.shape == (7, 2)
    np.testing.assert_array_equal(decoded.intervals(0, 1, 0), [[-1.25, -0.75], [0.1, 1e16]])
    assert math.copysign(1.0, decoded.intervals(0, 0, 2)[0, 0]) == -1.0  # -0.0 survives
    assert decoded.build_settings == json.loads(GOLDEN_BUILD_JSON)
    # Stored canonical: sorted keys, no spaces, ASCII escapes.
    assert decoded.build_settings_json.startswith(
        '{"big":18446744073709551615,"edges":[1e+16,1234567890123456.0,0.0001,1.234e-05,5e-324,'
        '1.7976931348623157e+308,100.0,2.5],"neg":-3,'
    )
    assert '"w":"\\u00fc"' in decoded.build_settings_json
    # Everything but the (canonicalised) build string is as built.
    expected.build_settings_json = decoded.build_settings_json
    assert decoded == expected


# ---- round trips ---------------------------------------------------------------------------


def test_round_trip_is_exact_and_byte_identical(tmp_path, two_ball_map, two_ball_map_path):
    read_back = read_map(two_ball_map_path)
    assert read_back == two_ball_map
    rewritten = tmp_path / "again.hwmap"
    write_map(rewritten, read_back)
    assert rewritten.read_bytes() == two_ball_map_path.read_bytes()
    write_map(str(rewritten), read_map(str(rewritten)))  # str paths too
    assert rewritten.read_bytes() == two_ball_map_path.read_bytes()


def test_layout_matches_the_documented_offsets(two_ball_map):
    data = encode_map(two_ball_map)
    assert data[:8] == b"HWALLMAP"
    version, header_length, file_length = struct.unpack_from("<IIQ", data, 8)
    assert (version, file_length) == (1, len(data))
    header = json.loads(data[24 : 24 + header_length])
    n, m = header["node_count"], header["interval_count"]
    assert n == two_ball_map.node_count and m == two_ball_map.interval_count
    a = (24 + header_length + 7) // 8 * 8
    b = (a + 4 * (n + 1) + 7) // 8 * 8
    assert len(data) == b + 16 * m + 4
    np.testing.assert_array_equal(np.frombuffer(data, "<u4", n + 1, a), two_ball_map.node_begin)
    np.testing.assert_array_equal(np.frombuffer(data, "<f8", 2 * m, b).reshape(m, 2), two_ball_map.intervals_m)
    assert struct.unpack_from("<I", data, len(data) - 4)[0] == zlib.crc32(data[:-4])
    assert data[24 : 24 + header_length].isascii()
    assert b" " not in data[24 : 24 + header_length]


def test_yaw_pi_is_allowed_and_minus_pi_is_not(two_ball_map):
    two_ball_map.yaw_samples_rad = np.array([-1.0, 0.0, 1.0, math.pi])
    assert decode_map(encode_map(two_ball_map)).yaw_samples_rad[-1] == math.pi
    two_ball_map.yaw_samples_rad = np.array([-math.pi, 0.0, 1.0, 2.0])
    with pytest.raises(MapFileError) as error:
        validate_map_contents(two_ball_map)
    assert error.value.code == "bad_yaw_samples"


# ---- building corrupt files ----------------------------------------------------------------


def _align8(n: int) -> int:
    return (n + 7) // 8 * 8


def _split(data: bytes) -> tuple[dict, bytes, bytes]:
    """(header, node_begin bytes, interval bytes) of a valid file."""
    _, h, _ = struct.unpack_from("<IIQ", data, 8)
    header = json.loads(data[24 : 24 + h])
    a = _align8(24 + h)
    nb = data[a : a + 4 * (header["node_count"] + 1)]
    b = _align8(a + len(nb))
    return header, nb, data[b:-4]


def assemble(
    header: dict | bytes,
    node_begin: bytes | np.ndarray,
    intervals: bytes | np.ndarray,
    *,
    version: int = 1,
    magic: bytes = b"HWALLMAP",
    header_pad: int = 0,
    array_pad: int = 0,
    header_length: int | None = None,
) -> bytes:
    """A file with the given parts and a correct length field and checksum, so that the
    check under test (not the CRC) is what refuses it."""
    text = header if isinstance(header, bytes) else json.dumps(header).encode()
    nb = node_begin if isinstance(node_begin, bytes) else np.asarray(node_begin, "<u4").tobytes()
    iv = intervals if isinstance(intervals, bytes) else np.asarray(intervals, "<f8").tobytes()
    out = bytearray(magic + struct.pack("<IIQ", version, len(text) if header_length is None else header_length, 0))
    out += text
    out += bytes([header_pad]) * (_align8(len(out)) - len(out))
    out += nb
    out += bytes([array_pad]) * (_align8(len(out)) - len(out))
    out += iv
    struct.pack_into("<Q", out, 16, len(out) + 4)
    return bytes(out) + struct.pack("<I", zlib.crc32(out))


def _edited(edit) -> bytes:
    header, nb, iv = _split(GOLDEN)
    edit(header)
    return assemble(header, nb, iv)


def _set(path: str, value):
    def edit(header):
        *parents, last = path.split(".")
        obj = header
        for key in parents:
            obj = obj[key]
        obj[last] = value

    return edit


def _delete(path: str):
    def edit(header):
        *parents, last = path.split(".")
        obj = header
        for key in parents:
            obj = obj[key]
        del obj[last]

    return edit


def _raw_header(transform) -> bytes:
    header, nb, iv = _split(GOLDEN)
    return assemble(transform(mapfile.canonical_json(header).encode()), nb, iv)


def _with_intervals(rows) -> bytes:
    header, nb, _ = _split(GOLDEN)
    return assemble(header, nb, np.asarray(rows, dtype=np.float64))


def _with_node_begin(values) -> bytes:
    header, _, iv = _split(GOLDEN)
    return assemble(header, np.asarray(values, dtype=np.uint32), iv)


def _flip(offset: int) -> bytes:
    data = bytearray(GOLDEN)
    data[offset] ^= 0xFF
    return bytes(data)


GOLDEN_IV = golden_map().intervals_m  # rows 2, 3 are node 3's two intervals, row 4 node 5's
GOLDEN_NB = golden_map().node_begin
_H = struct.unpack_from("<I", GOLDEN, 12)[0]
_A = _align8(24 + _H)
_B = _align8(_A + 4 * 19)


def _iv(edit):
    rows = GOLDEN_IV.copy()
    edit(rows)
    return _with_intervals(rows)


def _nb(edit):
    values = GOLDEN_NB.astype(np.int64)
    edit(values)
    return _with_node_begin(values)


SCHEMA_PATHS = [
    "robot",
    "robot.name",
    "robot.tool",
    "robot.urdf_sha256",
    "robot.base_frame",
    "robot.panel_frame",
    "yaw_samples_rad",
    "grid",
    "grid.d",
    "grid.d.origin_m",
    "grid.d.spacing_m",
    "grid.d.count",
    "grid.z",
    "grid.z.origin_m",
    "grid.z.spacing_m",
    "grid.z.count",
    "roll_free",
    "margins",
    "margins.lookup_margin_m",
    "margins.joint_limit_margin_rad",
    "node_count",
    "interval_count",
    "build",
]

WRONG_TYPES = {
    "robot": [], "robot.name": 1, "robot.tool": None, "robot.urdf_sha256": ["a"], "robot.base_frame": True,
    "robot.panel_frame": {}, "yaw_samples_rad": {"0": 1.0}, "grid": "grid", "grid.d": [1, 2, 3],
    "grid.d.origin_m": "0.3", "grid.d.spacing_m": True, "grid.d.count": 2.0, "grid.z": None,
    "grid.z.origin_m": [0.0], "grid.z.spacing_m": None, "grid.z.count": "3", "roll_free": 0,
    "margins": 0.01, "margins.lookup_margin_m": False, "margins.joint_limit_margin_rad": "0",
    "node_count": 18.0, "interval_count": True, "build": "{}",
}  # fmt: skip


def corrupt_cases() -> list[tuple[str, bytes, str]]:
    """(name, file bytes, expected error code): every refusal rule of docs/map_format.md."""
    cases: list[tuple[str, bytes, str]] = []
    add = lambda name, data, code: cases.append((name, data, code))  # noqa: E731

    # A flipped byte in each region.
    add("flip_magic", _flip(3), "bad_magic")
    add("flip_version", _flip(9), "unknown_version")
    add("flip_header_length", _flip(13), "checksum_mismatch")
    add("flip_file_length_up", _flip(17), "truncated")  # 0x03 -> 0xfc: declares more
    data = bytearray(GOLDEN)
    data[17] ^= 0x01  # 0x038c -> 0x028c: declares less
    add("flip_file_length_down", bytes(data), "trailing_bytes")
    add("flip_header", _flip(24 + _H // 2), "checksum_mismatch")
    add("flip_header_padding", _flip(24 + _H), "checksum_mismatch")
    add("flip_node_begin", _flip(_A + 8), "checksum_mismatch")
    add("flip_array_padding", _flip(_B - 1), "checksum_mismatch")
    add("flip_interval", _flip(_B + 20), "checksum_mismatch")
    add("flip_checksum", _flip(len(GOLDEN) - 2), "checksum_mismatch")
    add("trailing_byte", GOLDEN + b"\0", "trailing_bytes")
    add("trailing_copy", GOLDEN + GOLDEN, "trailing_bytes")
    add("other_file", b"\x89PNG\r\n\x1a\n" + bytes(100), "bad_magic")
    add("short_garbage", b"HW!", "bad_magic")
    add("empty", b"", "truncated")
    add("magic_only", b"HWALLMAP", "truncated")

    # Prefix rules, with a correct checksum.
    header, nb, iv = _split(GOLDEN)
    add("version_3", assemble(header, nb, iv, version=3), "unknown_version")
    add("version_2_without_refinement_key", assemble(header, nb, iv, version=2), "header_missing_key")
    add("version_0", assemble(header, nb, iv, version=0), "unknown_version")
    add("wrong_magic_good_crc", assemble(header, nb, iv, magic=b"HWALLMAQ"), "bad_magic")
    add("header_past_end", assemble(header, nb, iv, header_length=2**31), "size_mismatch")
    tiny = bytearray(b"HWALLMAP" + struct.pack("<IIQ", 1, 0, 24))
    add("length_too_short_for_crc", bytes(tiny), "size_mismatch")
    add("header_padding_nonzero", assemble(header, nb, iv, header_pad=0x20), "bad_padding")
    add("array_padding_nonzero", assemble(header, nb, iv, array_pad=1), "bad_padding")
    add("extra_interval_bytes", assemble(header, nb, iv + bytes(16)), "size_mismatch")
    add("missing_interval_bytes", assemble(header, nb, iv[:-16]), "size_mismatch")

    # Header JSON.
    add("header_garbage", _raw_header(lambda t: b"{not json"), "header_not_json")
    add("header_bom", _raw_header(lambda t: b"\xef\xbb\xbf" + t), "header_not_json")
    add("header_bad_utf8", _raw_header(lambda t: t.replace(b'"ipopt"', b'"ip\xffpt"')), "header_not_json")
    add("header_lone_surrogate", _raw_header(lambda t: t.replace(b'"ipopt"', b'"\\ud800"')), "header_not_json")
    add("header_duplicate_key", _raw_header(lambda t: t.replace(b'{"big"', b'{"neg":1,"big"')), "header_not_json")
    add("header_nan_literal", _raw_header(lambda t: t.replace(b'"seed":7', b'"seed":NaN')), "header_not_json")
    add("header_infinity", _raw_header(lambda t: t.replace(b'"seed":7', b'"seed":-Infinity')), "header_not_json")
    add("header_comment", _raw_header(lambda t: b"/* c */" + t), "header_not_json")
    add("header_extra_data", _raw_header(lambda t: t + b" {}"), "header_not_json")
    deep = b"[" * 65 + b"]" * 65
    add("header_too_deep", _raw_header(lambda t: t.replace(b'"seed":7', b'"seed":' + deep)), "header_not_json")
    add("header_array", _raw_header(lambda t: b"[" + t + b"]"), "header_wrong_type")
    add("yaw_overflow", _raw_header(lambda t: t.replace(b'_rad":[', b'_rad":[1e400,')), "non_finite")
    add("build_overflow", _raw_header(lambda t: t.replace(b'"seed":7', b'"seed":-1e999')), "non_finite")
    add("build_huge_integer", _raw_header(lambda t: t.replace(b'"seed":7', b'"seed":1' + b"0" * 400)), "non_finite")
    # Non-canonical but valid JSON is accepted: whitespace around the header.
    add("header_with_whitespace_ok", _raw_header(lambda t: b"\n " + t + b" \t"), "ok")

    # Schema: every key missing, every key of the wrong type, unknown keys.
    for path in SCHEMA_PATHS:
        add(f"missing_{path}", _edited(_delete(path)), "header_missing_key")
        add(f"wrong_type_{path}", _edited(_set(path, WRONG_TYPES[path])), "header_wrong_type")
    add("yaw_element_string", _edited(_set("yaw_samples_rad", [-0.5, "0", 0.1])), "header_wrong_type")
    add("yaw_element_bool", _edited(_set("yaw_samples_rad", [-0.5, True, 0.1])), "header_wrong_type")
    add("unknown_top_key", _edited(_set("created_utc", "2025-01-01T00:00:00Z")), "header_unknown_key")
    add("unknown_robot_key", _edited(_set("robot.colour", "orange")), "header_unknown_key")
    add("unknown_grid_key", _edited(_set("grid.d.unit", "m")), "header_unknown_key")
    add("integer_yaw_ok", _edited(_set("yaw_samples_rad", [-1, 0, 1])), "ok")

    # Values.
    add("empty_robot_name", _edited(_set("robot.name", "")), "bad_value")
    add("empty_tool", _edited(_set("robot.tool", "")), "bad_value")
    add("empty_panel_frame", _edited(_set("robot.panel_frame", "")), "bad_value")
    add("sha_uppercase", _edited(_set("robot.urdf_sha256", "0123456789ABCDEF" * 4)), "bad_value")
    add("sha_short", _edited(_set("robot.urdf_sha256", "0" * 63)), "bad_value")
    add("negative_lookup_margin", _edited(_set("margins.lookup_margin_m", -0.001)), "bad_value")
    add("negative_joint_margin", _edited(_set("margins.joint_limit_margin_rad", -1e-9)), "bad_value")
    add("yaw_empty", _edited(_set("yaw_samples_rad", [])), "bad_yaw_samples")
    add("yaw_above_pi", _edited(_set("yaw_samples_rad", [-0.5, 0.0, 3.2])), "bad_yaw_samples")
    add("yaw_minus_pi", _edited(_set("yaw_samples_rad", [-math.pi, 0.0, 0.1])), "bad_yaw_samples")
    add("yaw_repeated", _edited(_set("yaw_samples_rad", [-0.5, 0.1, 0.1])), "bad_yaw_samples")
    add("yaw_decreasing", _edited(_set("yaw_samples_rad", [0.2, 0.1, 0.3])), "bad_yaw_samples")
    add("yaw_pi_ok", _edited(_set("yaw_samples_rad", [0.0, 1.0, math.pi])), "ok")
    add("grid_spacing_zero", _edited(_set("grid.d.spacing_m", 0.0)), "bad_grid")
    add("grid_spacing_negative", _edited(_set("grid.z.spacing_m", -0.125)), "bad_grid")
    add("grid_count_one", _edited(_set("grid.d.count", 1)), "bad_grid")
    add("grid_count_negative", _edited(_set("grid.z.count", -3)), "bad_grid")
    add("grid_count_huge", _edited(_set("grid.z.count", 2**31)), "bad_grid")
    add("grid_count_very_negative", _edited(_set("grid.z.count", -(2**31) - 1)), "bad_grid")
    add("grid_last_node_inf", _edited(lambda h: h["grid"]["z"].update(origin_m=1e308, spacing_m=1e308)), "bad_grid")
    add("build_not_object_in_data", _edited(_set("build", [])), "header_wrong_type")

    # Counts and arrays.
    add("node_count_wrong", _edited(_set("node_count", 17)), "count_mismatch")
    add("node_count_negative", _edited(_set("node_count", -18)), "count_mismatch")
    add("interval_count_negative", _edited(_set("interval_count", -1)), "count_mismatch")
    add("interval_count_too_big", _edited(_set("interval_count", 2**32)), "count_mismatch")
    add("interval_count_off_by_one", _edited(_set("interval_count", 8)), "size_mismatch")
    add("node_begin_not_zero", _nb(lambda v: v.__setitem__(0, 1)), "bad_node_begin")
    add("node_begin_decreasing", _nb(lambda v: v.__setitem__(4, 1)), "bad_node_begin")
    add("node_begin_wrong_end", _nb(lambda v: v.__setitem__(18, 6)), "bad_node_begin")
    add("node_begin_past_end", _nb(lambda v: v.__setitem__(18, 8)), "bad_node_begin")
    add("interval_nan", _iv(lambda r: r.__setitem__((1, 0), np.nan)), "non_finite")
    add("interval_inf", _iv(lambda r: r.__setitem__((2, 1), np.inf)), "non_finite")
    add("interval_minus_inf", _iv(lambda r: r.__setitem__((0, 0), -np.inf)), "non_finite")
    add("interval_inverted", _iv(lambda r: r.__setitem__(4, [2.5e-07, 1.5e-07])), "inverted_interval")
    add("intervals_unsorted", _iv(lambda r: r.__setitem__(slice(2, 4), r[[3, 2]])), "unsorted_intervals")
    add("intervals_overlapping", _iv(lambda r: r.__setitem__((2, 1), 0.2)), "unsorted_intervals")
    add("intervals_touching", _iv(lambda r: r.__setitem__((2, 1), 0.1)), "unsorted_intervals")
    add("point_interval_ok", _iv(lambda r: r.__setitem__(4, [2.0e-07, 2.0e-07])), "ok")
    first_wins = _iv(lambda r: (r.__setitem__((0, 0), 9.0), r.__setitem__((1, 0), np.nan)))
    add("first_error_wins", first_wins, "inverted_interval")
    return cases


CASES = corrupt_cases()


@pytest.mark.parametrize("name,data,code", CASES, ids=[c[0] for c in CASES])
def test_reader_refuses_each_bad_file(tmp_path, name, data, code):
    path = tmp_path / f"{name}.hwmap"
    path.write_bytes(data)
    if code == "ok":
        read_map(path).validate()
        return
    with pytest.raises(MapFileError) as error:
        read_map(path)
    assert error.value.code == code, str(error.value)
    assert error.value.path == str(path)
    assert str(path) in str(error.value)  # the message names the file


def test_truncation_at_every_offset_is_reported_as_truncation():
    for size in range(len(GOLDEN)):
        with pytest.raises(MapFileError) as error:
            decode_map(GOLDEN[:size], "cut.hwmap")
        assert error.value.code == "truncated", (size, str(error.value))
        assert "cut.hwmap" in str(error.value)


def test_every_single_byte_flip_is_refused():
    # Exhaustive over the golden file: no corruption of one byte reads silently.
    for offset in range(len(GOLDEN)):
        for mask in (0x01, 0x80):
            data = bytearray(GOLDEN)
            data[offset] ^= mask
            with pytest.raises(MapFileError):
                decode_map(bytes(data))


def test_messages_name_the_problem_and_the_fix(tmp_path):
    with pytest.raises(MapFileError) as error:
        decode_map(GOLDEN[:500], "x.hwmap")
    message = str(error.value)
    assert "500 bytes" in message and str(len(GOLDEN)) in message and "copy it again" in message
    with pytest.raises(MapFileError) as error:
        decode_map(_iv(lambda r: r.__setitem__((2, 1), 0.1)), "x.hwmap")
    message = str(error.value)
    assert "node (i, j, k) = (0, 1, 0)" in message and "merge" in message
    missing = tmp_path / "nope.hwmap"
    with pytest.raises(MapFileError) as error:
        read_map(missing)
    assert error.value.code == "file_not_found" and str(missing) in str(error.value)
    with pytest.raises(MapFileError) as error:
        read_map(tmp_path)
    assert error.value.code == "io_error"
    with pytest.raises(MapFileError) as error:
        decode_map(assemble(*_split(GOLDEN), version=7))
    assert "update hwall" in str(error.value)


def test_map_file_error_is_a_value_error():
    with pytest.raises(ValueError):
        decode_map(b"nope")
    assert set(code for _, _, code in CASES) - {"ok"} <= set(ERROR_CODES)


# ---- in-memory validation ----------------------------------------------------------------


def _mutated(mutate) -> MapContents:
    contents = golden_map()
    mutate(contents)
    return contents


DATA_CASES = [
    ("format_version", lambda c: setattr(c, "format_version", 0), "unknown_version"),
    ("format_version_negative", lambda c: setattr(c, "format_version", -1), "unknown_version"),
    ("empty_name", lambda c: setattr(c.robot, "robot_name", ""), "bad_value"),
    ("surrogate_name", lambda c: setattr(c.robot, "base_frame", "a\udc80"), "bad_value"),
    ("sha", lambda c: setattr(c.robot, "urdf_sha256", "xyz"), "bad_value"),
    ("yaw_nan", lambda c: setattr(c, "yaw_samples_rad", np.array([0.0, np.nan, 1.0])), "non_finite"),
    ("yaw_order", lambda c: setattr(c, "yaw_samples_rad", np.array([0.0, 2.0, 1.0])), "bad_yaw_samples"),
    ("grid_nan", lambda c: setattr(c.d_grid, "origin_m", np.nan), "non_finite"),
    ("grid_spacing", lambda c: setattr(c.z_grid, "spacing_m", 0.0), "bad_grid"),
    ("grid_count", lambda c: setattr(c.z_grid, "count", 1), "bad_grid"),
    ("margin_inf", lambda c: setattr(c, "lookup_margin_m", np.inf), "non_finite"),
    ("margin_negative", lambda c: setattr(c, "joint_limit_margin_rad", -0.1), "bad_value"),
    ("build_not_json", lambda c: setattr(c, "build_settings_json", "{'a': 1}"), "header_not_json"),
    ("build_empty_string", lambda c: setattr(c, "build_settings_json", ""), "header_not_json"),
    ("build_not_object", lambda c: setattr(c, "build_settings_json", "[1]"), "header_wrong_type"),
    ("build_duplicate", lambda c: setattr(c, "build_settings_json", '{"a":1,"a":2}'), "header_not_json"),
    ("build_nan", lambda c: setattr(c, "build_settings_json", '{"a":NaN}'), "header_not_json"),
    ("node_begin_size", lambda c: setattr(c, "node_begin", c.node_begin[:-1]), "count_mismatch"),
    ("intervals_shape", lambda c: setattr(c, "intervals_m", c.intervals_m.reshape(-1)), "count_mismatch"),
    ("node_begin_end", lambda c: setattr(c, "intervals_m", c.intervals_m[:-1]), "bad_node_begin"),
    ("interval_nan", lambda c: c.intervals_m.__setitem__((4, 1), np.nan), "non_finite"),
    ("interval_inverted", lambda c: c.intervals_m.__setitem__(0, [1.0, -1.0]), "inverted_interval"),
    ("interval_touching", lambda c: c.intervals_m.__setitem__((2, 1), 0.1), "unsorted_intervals"),
]


@pytest.mark.parametrize("name,mutate,code", DATA_CASES, ids=[c[0] for c in DATA_CASES])
def test_validate_and_encode_refuse_bad_contents(name, mutate, code):
    contents = _mutated(mutate)
    with pytest.raises(MapFileError) as error:
        validate_map_contents(contents)
    assert error.value.code == code, str(error.value)
    assert error.value.path is None
    with pytest.raises(MapFileError) as error:
        encode_map(contents)
    assert error.value.code == code


@pytest.mark.parametrize(
    "mutate",
    [
        lambda c: setattr(c, "roll_free", "yes"),
        lambda c: setattr(c, "lookup_margin_m", "0.01"),
        lambda c: setattr(c.d_grid, "spacing_m", None),
        lambda c: setattr(c.z_grid, "origin_m", True),
    ],
)
def test_python_values_are_not_coerced_silently(mutate):
    with pytest.raises(MapFileError) as error:
        validate_map_contents(_mutated(mutate))
    assert error.value.code == "bad_value"


def test_node_begin_never_wraps_silently():
    with pytest.raises(MapFileError) as error:
        MapContents(**{**golden_map().__dict__, "node_begin": np.array([-1] + [0] * 18)})
    assert error.value.code == "bad_node_begin"
    contents = golden_map()
    contents.node_begin = np.array([0] * 18 + [2**32], dtype=np.int64)
    with pytest.raises(MapFileError) as error:
        contents.validate()
    assert error.value.code == "bad_node_begin"


# ---- MapContents helpers ------------------------------------------------------------------


def test_node_index_is_row_major_with_k_fastest():
    contents = golden_map()  # 3 yaw x 2 d x 3 z
    assert contents.node_index(0, 0, 0) == 0
    assert contents.node_index(0, 0, 1) == 1
    assert contents.node_index(0, 1, 0) == 3
    assert contents.node_index(1, 0, 0) == 6
    assert contents.node_index(2, 1, 2) == 17
    with pytest.raises(IndexError):
        contents.node_index(3, 0, 0)
    with pytest.raises(IndexError):
        contents.node_index(0, 0, -1)


def test_set_and_get_intervals():
    contents = golden_map()
    contents.set_intervals(1, 1, 1, [[0.0, 0.1], [0.2, 0.3]])  # node 10, had one interval
    np.testing.assert_array_equal(contents.intervals(1, 1, 1), [[0.0, 0.1], [0.2, 0.3]])
    np.testing.assert_array_equal(contents.intervals(2, 1, 2), [[-2.0, 3.0]])  # later nodes intact
    np.testing.assert_array_equal(contents.intervals(0, 1, 0), [[-1.25, -0.75], [0.1, 1e16]])
    assert contents.interval_count == 8
    contents.set_intervals(0, 1, 0, [])
    assert contents.intervals(0, 1, 0).shape == (0, 2)
    contents.validate()
    contents.set_intervals(0, 0, 0, [[0.0, 1.0], [1.0, 2.0]])  # touching: the validator's job
    with pytest.raises(MapFileError) as error:
        contents.validate()
    assert error.value.code == "unsorted_intervals" and "node (i, j, k) = (0, 0, 0)" in str(error.value)
    with pytest.raises(MapFileError) as error:
        contents.set_intervals(0, 0, 0, [0.0, 1.0])
    assert error.value.code == "count_mismatch"
    with pytest.raises(MapFileError) as error:
        contents.set_all_intervals([[]] * 17)
    assert error.value.code == "count_mismatch"


def test_merge_intervals_sorts_and_merges_touching_and_overlapping():
    merged = merge_intervals([[3.0, 4.0], [0.0, 1.0], [1.0, 2.0], [0.5, 0.7], [5.0, 5.0], [3.5, 6.0]])
    np.testing.assert_array_equal(merged, [[0.0, 2.0], [3.0, 6.0]])
    assert merge_intervals([]).shape == (0, 2)
    with pytest.raises(MapFileError):
        merge_intervals([[1.0, 0.0]])
    with pytest.raises(MapFileError):
        merge_intervals([[np.nan, 0.0]])


def test_describe_names_the_key_facts(two_ball_map):
    text = two_ball_map.describe()
    assert "synthetic_two_balls" in text and "4 yaw samples" in text and f"{two_ball_map.node_count} nodes" in text


# ---- atomic writes ------------------------------------------------------------------------


def _dir_listing(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir())


def test_invalid_map_leaves_the_target_untouched(tmp_path, two_ball_map):
    target = tmp_path / "map.hwmap"
    target.write_bytes(b"previous contents")
    two_ball_map.intervals_m[0, 0] = np.nan
    with pytest.raises(MapFileError) as error:
        write_map(target, two_ball_map)
    assert error.value.code == "non_finite" and "nothing was written" in str(error.value)
    assert target.read_bytes() == b"previous contents"
    assert _dir_listing(tmp_path) == ["map.hwmap"]


def test_write_into_missing_directory_or_onto_a_directory_fails_cleanly(tmp_path, two_ball_map):
    with pytest.raises(MapFileError) as error:
        write_map(tmp_path / "no" / "such" / "dir" / "m.hwmap", two_ball_map)
    assert error.value.code == "write_failed"
    (tmp_path / "m.hwmap").mkdir()
    (tmp_path / "m.hwmap" / "keep").write_bytes(b"123")
    with pytest.raises(MapFileError) as error:
        write_map(tmp_path / "m.hwmap", two_ball_map)
    assert error.value.code == "write_failed"
    assert _dir_listing(tmp_path) == ["m.hwmap"] and (tmp_path / "m.hwmap" / "keep").read_bytes() == b"123"


def test_file_modes(tmp_path, two_ball_map):
    fresh = tmp_path / "fresh.hwmap"
    write_map(fresh, two_ball_map)
    umask = os.umask(0o022)
    os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask
    fresh.chmod(0o600)
    write_map(fresh, golden_map())
    assert fresh.stat().st_mode & 0o777 == 0o600
    assert fresh.read_bytes() == GOLDEN


# ---- synthetic balls -----------------------------------------------------------------------


def _line_point(yaw: float, d: float, s: float, z: float) -> np.ndarray:
    n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    t = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    return d * n + s * t + np.array([0.0, 0.0, z])


def _distance_to_line(center, yaw, d, z) -> float:
    """Distance from a centre to line (yaw, d, z), from the 3-D geometry alone."""
    p0 = _line_point(yaw, d, 0.0, z)
    direction = _line_point(yaw, d, 1.0, z) - p0
    offset = np.asarray(center) - p0
    return float(np.linalg.norm(offset - offset.dot(direction) * direction))


def test_one_ball_map_holds_the_exact_chords():
    center, radius = (0.6, 0.1, 0.35), 0.25
    yaws = np.radians([-45.0, -15.0, 0.0, 15.0, 45.0])
    d_grid, z_grid = Grid1D(0.25, 0.05, 16), Grid1D(0.05, 0.04, 16)
    contents = sphere_map(center, radius, yaws, d_grid, z_grid)
    assert contents.robot.robot_name == "synthetic" and contents.robot.tool_name == "synthetic_ball"
    assert contents.robot.urdf_sha256 == NO_URDF_SHA256
    assert contents.build_settings["synthetic"] is True
    assert contents.build_settings["balls"] == [{"center_m": list(center), "radius_m": radius}]
    checked = 0
    for i, yaw in enumerate(yaws):
        for j in range(d_grid.count):
            for k in range(z_grid.count):
                d, z = d_grid.node(j), z_grid.node(k)
                intervals = contents.intervals(i, j, k)
                reaches = _distance_to_line(center, yaw, d, z) <= radius
                assert len(intervals) == (1 if reaches else 0), (i, j, k)
                if not reaches:
                    continue
                lo, hi = intervals[0]
                assert (lo, hi) == ball_chord(center, radius, yaw, d, z)
                # The ends are on the sphere, the middle inside, just beyond outside.
                for s in (lo, hi):
                    assert np.linalg.norm(_line_point(yaw, d, s, z) - center) == pytest.approx(radius, abs=1e-9)
                assert np.linalg.norm(_line_point(yaw, d, 0.5 * (lo + hi), z) - center) <= radius
                for s in (lo - 1e-6, hi + 1e-6):
                    assert np.linalg.norm(_line_point(yaw, d, s, z) - center) > radius
                checked += 1
    assert checked > 100


def test_two_ball_map_holds_the_union_of_both_chords(two_ball_map, two_balls):
    balls = [
        (two_balls["center_m"], two_balls["radius_m"]),
        (two_balls["second_center_m"], two_balls["second_radius_m"]),
    ]
    assert two_ball_map.robot.tool_name == "synthetic_two_balls"
    counts = np.diff(two_ball_map.node_begin.astype(np.int64))
    assert (counts == 2).any() and (counts == 1).any() and (counts == 0).any()
    rng = np.random.default_rng(5)
    merged_seen = False
    for n in range(two_ball_map.node_count):
        i, rest = divmod(n, two_ball_map.d_grid.count * two_ball_map.z_grid.count)
        j, k = divmod(rest, two_ball_map.z_grid.count)
        yaw, d, z = float(two_ball_map.yaw_samples_rad[i]), two_ball_map.d_grid.node(j), two_ball_map.z_grid.node(k)
        chords = [ball_chord(c, r, yaw, d, z) for c, r in balls]
        chords = [c for c in chords if c is not None]
        intervals = two_ball_map.intervals(i, j, k)
        if len(chords) == 2 and len(intervals) == 1:
            merged_seen = True
        # Membership of random points of the line: in a stored interval iff in a ball.
        for s in rng.uniform(-1.0, 1.5, 40):
            p = _line_point(yaw, d, s, z)
            in_ball = any(np.linalg.norm(p - np.asarray(c)) <= r for c, r in balls)
            in_map = any(lo <= s <= hi for lo, hi in intervals)
            assert in_ball == in_map, (n, s)
        # The bounds are chord ends.
        ends = {e for chord in chords for e in chord}
        assert set(intervals.reshape(-1).tolist()) <= ends
    assert merged_seen


def test_synthetic_map_refuses_bad_input():
    with pytest.raises(ValueError):
        sphere_map((0, 0, 0), -1.0, [0.0], Grid1D(0, 1, 2), Grid1D(0, 1, 2))
    with pytest.raises(ValueError):
        sphere_map((0, 0, 0), 1.0, [0.0], Grid1D(0, 1, 2), Grid1D(0, 1, 2), second_radius_m=0.5)
    with pytest.raises(MapFileError) as error:
        sphere_map((0, 0, 0), 1.0, [0.5, 0.0], Grid1D(0, 1, 2), Grid1D(0, 1, 2))
    assert error.value.code == "bad_yaw_samples"


# ---- the canonical header, against its definition ---------------------------------------

def _random_unicode(rng: np.random.Generator, length: int) -> str:
    pools = [(0x00, 0x7F), (0x80, 0x7FF), (0x800, 0xD7FF), (0xE000, 0xFFFF), (0x10000, 0x10FFFF)]
    chars = []
    for _ in range(length):
        lo, hi = pools[int(rng.integers(len(pools)))]
        chars.append(chr(int(rng.integers(lo, hi + 1))))
    return "".join(chars)


SPECIAL_DOUBLES = [
    0.0, -0.0, 1e16, 1e15, 9999999999999998.0, 1e-4, 1e-5, 0.0001234, 123456789012345678.0, 5e-324,
    2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 1.0 / 3.0, 2.0 / 3.0, 100.0, 1e22, 1e23,
    -1.5e-7, 4.35, 0.3, 2**53, 2**53 + 2, 1e300 * 1.7, 123.456,
]  # fmt: skip


def _random_map(rng: np.random.Generator) -> MapContents:
    wide = lambda size: rng.standard_normal(size) * 10.0 ** rng.integers(-12, 20, size)  # noqa: E731
    yaw = np.unique(rng.uniform(-math.pi, math.pi, int(rng.integers(1, 30))))
    d_grid = Grid1D(float(wide(1)[0]), float(10.0 ** rng.uniform(-6, 2)), int(rng.integers(2, 5)))
    z_grid = Grid1D(float(wide(1)[0]), float(10.0 ** rng.uniform(-6, 2)), int(rng.integers(2, 4)))
    build = {
        "values": SPECIAL_DOUBLES + [float(v) for v in wide(40)] + [float(v) for v in rng.uniform(-1, 1, 20)],
        "ints": [int(v) for v in rng.integers(-(2**62), 2**62, 5)] + [2**64 - 1, -(2**63), 0],
        "text": _random_unicode(rng, 60),
        _random_unicode(rng, 5): {"nested": [None, True, False, []]},
    }
    contents = MapContents.empty(
        RobotIdentity(_random_unicode(rng, 8), "tool \u00e9\U0001f600", "ab" * 32, "base", "panel"),
        yaw, d_grid, z_grid,
        roll_free=bool(rng.integers(2)),
        lookup_margin_m=float(abs(wide(1)[0])),
        joint_limit_margin_rad=float(rng.uniform(0, 0.1)),
        build_settings=build,
    )  # fmt: skip
    per_node = []
    for _ in range(contents.node_count):
        ends = np.unique(wide(2 * int(rng.integers(0, 4))))
        if len(ends) % 2:
            ends = ends[:-1]
        per_node.append(ends.reshape(-1, 2))
    contents.set_all_intervals(per_node)
    return contents


def _expected_header(c: MapContents) -> dict:
    """The header docs/map_format.md says a file of `c` holds."""
    r = c.robot
    def grid(g: Grid1D) -> dict:
        return {"origin_m": float(g.origin_m), "spacing_m": float(g.spacing_m), "count": int(g.count)}

    return {
        "robot": {"name": r.robot_name, "tool": r.tool_name, "urdf_sha256": r.urdf_sha256,
                  "base_frame": r.base_frame, "panel_frame": r.panel_frame},
        "yaw_samples_rad": [float(y) for y in c.yaw_samples_rad],
        "grid": {"d": grid(c.d_grid), "z": grid(c.z_grid)},
        "roll_free": bool(c.roll_free),
        "margins": {"lookup_margin_m": float(c.lookup_margin_m),
                    "joint_limit_margin_rad": float(c.joint_limit_margin_rad)},
        "node_count": c.node_count,
        "interval_count": c.interval_count,
        "build": json.loads(c.build_settings_json),
    }  # fmt: skip


def test_written_header_is_the_documented_canonical_json_for_random_maps():
    # The C++ writer's number and string forms (repr-like floats, ASCII escapes, sorted keys)
    # against the definition, over edge-case doubles, wide random ones and random Unicode.
    rng = np.random.default_rng(2024)
    for trial in range(25):
        contents = _random_map(rng)
        data = encode_map(contents)
        (header_length,) = struct.unpack_from("<I", data, 12)
        header = data[24 : 24 + header_length].decode("ascii")
        assert header == reference_canonical_json(_expected_header(contents)), f"trial {trial}"
        assert decode_map(data) == contents, f"trial {trial}"
        assert encode_map(decode_map(data)) == data


def test_canonical_json_is_the_form_a_file_reads_back_in():
    value = {"b": [1.0, 1e16, 1e-05, -0.0, 2**64 - 1], "a": "\u00fc\U0001f600", "c": {"y": None, "x": True}}
    assert mapfile.canonical_json(value) == reference_canonical_json(value)
    with pytest.raises(MapFileError) as error:
        mapfile.canonical_json({"x": math.nan})
    assert error.value.code == "non_finite"
    with pytest.raises(MapFileError) as error:
        deep: list = []
        for _ in range(70):
            deep = [deep]
        mapfile.canonical_json({"deep": deep})
    assert error.value.code == "header_not_json" and "64" in str(error.value)


# ---- the shipped maps ----------------------------------------------------------------------

SHIPPED_MAPS = sorted((REPO / "maps").glob("*.hwmap"))


def test_maps_are_shipped():
    assert len(SHIPPED_MAPS) >= 2, "maps/*.hwmap missing"


@pytest.mark.parametrize("path", SHIPPED_MAPS, ids=[p.name for p in SHIPPED_MAPS])
def test_shipped_map_reads_and_rewrites_to_identical_bytes(tmp_path, path):
    contents = read_map(path)
    contents.validate()
    assert contents.interval_count > 0 and contents.robot.urdf_sha256 != NO_URDF_SHA256
    assert encode_map(contents) == path.read_bytes()
    rewritten = tmp_path / path.name
    write_map(rewritten, contents)
    assert rewritten.read_bytes() == path.read_bytes()
