"""Benchmark: the refinement's sub-lines solved one orientation at a time (all its patches in
one builder run, `refine.solve_orientation_patches`, what `hwall map refine` does) against one
builder run per patch (`refine.solve_patch_with_builder`, the first version's way), on the
same cells of a shipped map, in the same process and run.

    .venv/bin/python bench/map_refine.py                          # yaw 0 of the roll-fixed map, its 24 worst cells
    .venv/bin/python bench/map_refine.py --map maps/iiwa7_board_roll_free.hwmap --cells 48

The cells are the orientation's worst (`cell_losses`, `select_cells`: what `hwall map refine`
would refine first), with the map's own settings (collision filter included). Both ways run in
this process after the builder's context (NLP, collision model) is built, so set-up common to
both is left out; the CPU time is this process's (user + system), which a machine shared with
other work inflates much less than the wall time (both printed).

Prints (one figure per line):
    refine_patch_cpu_s, refine_patch_wall_s: one builder run per patch
    refine_batched_cpu_s, refine_batched_wall_s: one builder run for all of them
    refine_batched_speedup: refine_patch_cpu_s / refine_batched_cpu_s
    refine_patch_length_m, refine_batched_length_m: the sub-lines' total interval length (the
        cells' (r + 1)^2 - 4 stored lines each): what each way finds reachable
    refine_load_average: the 1-minute load average before the first run
"""

from __future__ import annotations

import argparse
import os
import sys
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--map", default=os.path.join(ROOT, "maps", "iiwa7_board_roll_fixed.hwmap"))
    parser.add_argument("--orientation", type=int, default=None, help="yaw sample index (default: the middle one)")
    parser.add_argument("--cells", type=int, default=24, help="the orientation's worst cells (default 24)")
    parser.add_argument("--subdivisions", type=int, default=5)
    args = parser.parse_args()
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")

    import numpy as np

    from hwall_py.maps.mapfile import read_map, sub_line_slot
    from hwall_py.mapbuild import refine
    from hwall_py.mapbuild.builder import _heap_for_temporaries, _worker_context

    _heap_for_temporaries()  # as a build does
    contents = read_map(args.map)
    i = contents.orientation_count // 2 if args.orientation is None else int(args.orientation)
    if not 0 <= i < contents.orientation_count:
        print(f"map_refine: orientation {i} is outside 0 .. {contents.orientation_count - 1}", file=sys.stderr)
        return 2
    r = int(args.subdivisions)
    losses = refine.cell_losses(contents)
    per = contents.cell_count // contents.orientation_count
    keep = np.zeros(losses.size, dtype=bool)
    keep[i * per : (i + 1) * per] = True
    cells = sorted(refine.select_cells(np.where(keep, losses, 0.0), max_cells=args.cells, worst_first=True))
    if not cells:
        print("map_refine: no cell of that orientation to refine", file=sys.stderr)
        return 2
    settings = refine.settings_from_map(contents, jobs=1)
    _worker_context(settings)  # the builder's set-up, shared by both ways: not timed
    yaw = float(contents.yaw_samples_rad[i])
    load = os.getloadavg()[0]
    print(f"# {args.map}: orientation {i} (yaw {np.degrees(yaw):g} deg), {len(cells)} cells refined {r} x {r}; "
          f"load average {load:.1f} on {os.cpu_count()} CPUs", flush=True)

    def stored_length(lines_of_cell) -> float:
        total = 0.0
        for lines in lines_of_cell:
            for a in range(r + 1):
                for b in range(r + 1):
                    if sub_line_slot(a, b, r) >= 0:
                        iv = np.asarray(lines[a * (r + 1) + b]).reshape(-1, 2)
                        total += float(np.sum(iv[:, 1] - iv[:, 0]))
        return total

    t_cpu, t_wall = time.process_time(), time.perf_counter()
    patch = []
    for cell in cells:
        _, d, z = refine.patch_nodes(contents, cell, r)
        patch.append(refine.solve_patch_with_builder(settings, i, yaw, d, z))
    patch_cpu, patch_wall = time.process_time() - t_cpu, time.perf_counter() - t_wall
    print(f"# per patch: {patch_cpu:.1f} s CPU, load average now {os.getloadavg()[0]:.1f}", flush=True)

    t_cpu, t_wall = time.process_time(), time.perf_counter()
    batched = refine.solve_orientation_patches(settings, contents, i, cells, r)
    batched_cpu, batched_wall = time.process_time() - t_cpu, time.perf_counter() - t_wall

    print(f"refine_patch_cpu_s: {patch_cpu:.2f}")
    print(f"refine_patch_wall_s: {patch_wall:.2f}")
    print(f"refine_batched_cpu_s: {batched_cpu:.2f}")
    print(f"refine_batched_wall_s: {batched_wall:.2f}")
    print(f"refine_batched_speedup: {patch_cpu / batched_cpu:.2f}")
    print(f"refine_patch_length_m: {stored_length(patch):.4f}")
    print(f"refine_batched_length_m: {stored_length([batched[c] for c in cells]):.4f}")
    print(f"refine_load_average: {load:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
