"""Writes the rostest fixtures into a folder: sphere.hwmap, the exact per-plane map of a
ball, and sphere.json, the ball and samples it was made from (what the tests check against).

Usage: make_fixtures.py FOLDER
"""
import json
import math
import sys
from pathlib import Path

from hwall_py.maps.mapfile import Grid1D, write_map
from hwall_py.maps.synthetic import sphere_map

BALL = {
    "center_m": [0.05, -0.02, 0.34],
    "radius_m": 0.8,
    "yaw_samples_rad": [math.radians(a) for a in range(-45, 46, 15)],
}


def main() -> int:
    folder = Path(sys.argv[1])
    folder.mkdir(parents=True, exist_ok=True)
    contents = sphere_map(BALL["center_m"], BALL["radius_m"], BALL["yaw_samples_rad"],
                          d_grid=Grid1D(origin_m=-0.9, spacing_m=0.05, count=37),
                          z_grid=Grid1D(origin_m=-0.55, spacing_m=0.05, count=37))
    write_map(folder / "sphere.hwmap", contents)
    (folder / "sphere.json").write_text(json.dumps(BALL, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
