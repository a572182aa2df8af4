"""python -m hwall_py.description: write the rig's URDF.

    python -m hwall_py.description -o description/hwall_rig.urdf          # the committed file
    python -m hwall_py.description --board-size 0.50x0.40x0.008 -o /tmp/rig.urdf
    python -m hwall_py.description                                         # to stdout

Bad parameters print an error naming the problem and write nothing (exit status 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .rig import RigParams, generate_urdf, parse_board_size, write_urdf_atomically


def _parser() -> argparse.ArgumentParser:
    defaults = RigParams()
    p = argparse.ArgumentParser(
        prog="python -m hwall_py.description",
        description="Generate the URDF of the H-Wall rig (iiwa 7 R800 on a cart, tool, board, panel frame).")
    p.add_argument("--board-size", metavar="WxHxT",
                   help=f"board width x height x thickness in metres (default "
                        f"{defaults.board_width_m}x{defaults.board_height_m}x{defaults.board_thickness_m})")
    p.add_argument("--board-density", type=float, metavar="KG_M3",
                   help=f"board density in kg/m^3 (default {defaults.board_density_kg_m3}, acrylic)")
    p.add_argument("--tool-mass", type=float, metavar="KG", help=f"tool mass (default {defaults.tool_mass_kg})")
    p.add_argument("--tool-length", type=float, metavar="M",
                   help=f"flange to tool centre point along the flange axis (default {defaults.tool_length_m})")
    p.add_argument("-o", "--output", metavar="FILE", help="write here (atomically) instead of to stdout")
    return p


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    changes = {}
    try:
        if args.board_size is not None:
            w, h, t = parse_board_size(args.board_size)
            changes.update(board_width_m=w, board_height_m=h, board_thickness_m=t)
        if args.board_density is not None:
            changes["board_density_kg_m3"] = args.board_density
        if args.tool_mass is not None:
            changes["tool_mass_kg"] = args.tool_mass
        if args.tool_length is not None:
            changes["tool_length_m"] = args.tool_length
        text = generate_urdf(RigParams(**changes))
        if args.output is None:
            sys.stdout.write(text)
        else:
            write_urdf_atomically(text, Path(args.output))
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
