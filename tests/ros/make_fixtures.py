"""Writes the rostest fixtures into a folder: sphere.hwmap, the exact per-plane map of a
ball, and sphere.json, the ball and samples it was made from (what the tests check against).
For the nodes' map identity check (hwall/map/map_identity.hpp) also:
  sphere_for_rig.hwmap  the same ball map declared built from description/hwall_rig.urdf (its
                        robot.urdf_sha256 is that file's): the one the map node test serves;
                        sphere.hwmap keeps the synthetic all-zero hash, which nodes refuse;
  other_robot.hwmap     the ball map of "another robot" (a made-up URDF hash);
  long_tool.urdf        the rig's URDF with the board 0.4 m from the flange instead of 0.13 m
                        (the shipped maps do not belong to it).

Usage: make_fixtures.py FOLDER
"""
import dataclasses
import hashlib
import json
import math
import sys
from pathlib import Path

from hwall_py.description.collision import CollisionSettings
from hwall_py.maps.mapfile import Grid1D, canonical_json, write_map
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

    rig_urdf = Path(__file__).resolve().parents[2] / "description" / "hwall_rig.urdf"
    text = rig_urdf.read_text(encoding="utf-8")
    rig_sha = hashlib.sha256(text.encode("utf-8")).hexdigest()  # as hwall_py.mapbuild hashes it
    # Declared built with the default collision settings (build.collision), as the nodes require.
    collision = canonical_json({"builder": "make_fixtures.py", "collision": CollisionSettings().identity()})
    for name, sha in (("sphere_for_rig.hwmap", rig_sha), ("other_robot.hwmap", hashlib.sha256(b"another robot").hexdigest())):
        write_map(folder / name, dataclasses.replace(contents, robot=dataclasses.replace(contents.robot, urdf_sha256=sha),
                                                     build_settings_json=collision))
    board = '<origin xyz="0 0 0.13" rpy="0 0 1.5707963267948966"/>'
    if board not in text:
        raise SystemExit(f"{rig_urdf}: the board's origin changed; update make_fixtures.py")
    (folder / "long_tool.urdf").write_text(text.replace(board, '<origin xyz="0 0 0.4" rpy="0 0 1.5707963267948966"/>'),
                                           encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
