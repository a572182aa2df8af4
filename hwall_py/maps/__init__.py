"""Reachability map files (.hwmap) and maps with known answers.

mapfile: the file format (docs/map_format.md), implemented in C++ (hwall/map/map_file.hpp) and
  wrapped for Python: MapContents, read_map, write_map, validation.
reachability: the conservative lookup (C++ ReachabilityLookup) over numpy arrays.
synthetic: exact per-plane slices of balls, maps whose every interval is known analytically.
"""

from hwall_py.maps.mapfile import (
    ERROR_CODES,
    FORMAT_VERSION,
    FORMAT_VERSION_REFINED,
    NO_URDF_SHA256,
    Grid1D,
    MapContents,
    MapFileError,
    Refinement,
    RobotIdentity,
    decode_map,
    encode_map,
    merge_intervals,
    read_map,
    sub_line_slot,
    validate_map_contents,
    write_map,
)
from hwall_py.maps.synthetic import ball_chord, sphere_map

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
    "ball_chord",
    "decode_map",
    "encode_map",
    "merge_intervals",
    "read_map",
    "sphere_map",
    "sub_line_slot",
    "validate_map_contents",
    "write_map",
]
