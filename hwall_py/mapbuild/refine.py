"""The refinement post-pass (issue 12, part 3): finer lines in the cells where the lookup
between nodes gives workspace away (format version 2, docs/map_format.md "Refinement").

    hwall map refine maps/iiwa7_board_roll_fixed.hwmap -o /tmp/refined.hwmap
    hwall map refine IN -o OUT --subdivisions 5 --max-cells 2000 --jobs 2

A map built by `hwall map build` is read back, every cell (the square between four nodes of
one orientation) is scored by how much of its corners' reachable length the runtime lookup
refuses inside it (`cell_losses`: where the rim, a collision face or a topology change passes
between the nodes, or an end steps), and the worst cells are cut into r x r sub-cells whose
(r + 1)^2 - 4 new lines are solved by the builder's own stages: the kinematic stages
(`OrientationBuilder` on the orientation's grid cut r ways, built only on the refined cells'
sub-nodes) and the collision filter (`filter_orientation`), one run per orientation for all
of its patches, with the map's own settings (`settings_from_map`). The lookup then
answers in a refined cell from the sub-cell's nodes with the same rule (map_lookup.hpp,
step 5), so the safety argument is the one of the lookup between nodes at the finer spacing.

The base nodes are not touched: a refined map claims everything its base map claims on the
node lines, and its file holds the base map unchanged plus the refinement section.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from typing import Callable, Sequence

import numpy as np

from hwall_py.maps.mapfile import MapContents, canonical_json, merge_intervals, sub_line_slot

# Cell coordinates (u, v) where the loss is measured: the centre and the four quarter points.
_PROBES_UV = ((0.5, 0.5), (0.25, 0.25), (0.25, 0.75), (0.75, 0.25), (0.75, 0.75))

DEFAULT_SUBDIVISIONS = 5  # 50 mm cells -> 10 mm sub-cells
DEFAULT_MIN_LOST_M = 0.004  # refine a cell whose lookup refuses more than this at some probe


class RefineError(ValueError):
    """Bad input to the refinement (the message names the problem and the fix)."""


def _without_refinement(contents: MapContents) -> MapContents:
    base = dataclasses.replace(contents)
    base.set_refinement(0, {})
    return base


def cell_losses(contents: MapContents, step_m: float = 0.002) -> np.ndarray:
    """Per cell (MapContents.cell_index order), the largest length of s (metres) that the
    corners' reachable length, interpolated bilinearly to a probe point of the cell, exceeds
    what the lookup (its default rule, margin 0, the base nodes only) claims there. A proxy of
    the workspace the lookup gives away in the cell: 0 where it claims what the corners hold,
    the whole interpolated length where it claims nothing (fewer than four reachable corners)."""
    from hwall_py.maps.reachability import ReachabilityMap

    base = _without_refinement(contents)
    lookup = ReachabilityMap.from_contents(base, margin_m=0.0)
    nd, nz = base.d_grid.count, base.z_grid.count
    counts = np.diff(base.node_begin.astype(np.int64))
    iv = base.intervals_m
    losses = np.zeros(base.cell_count)
    for i in range(base.orientation_count):
        yaw = float(base.yaw_samples_rad[i])
        c, s = math.cos(yaw), math.sin(yaw)
        length = np.zeros((nd, nz))
        s_lo = np.full((nd, nz), np.inf)
        s_hi = np.full((nd, nz), -np.inf)
        for j in range(nd):
            for k in range(nz):
                n = base.node_index(i, j, k)
                if counts[n]:
                    rows = iv[base.node_begin[n] : base.node_begin[n + 1]]
                    length[j, k] = float(np.sum(rows[:, 1] - rows[:, 0]))
                    s_lo[j, k], s_hi[j, k] = rows[0, 0], rows[-1, 1]
        for j in range(nd - 1):
            for k in range(nz - 1):
                corner_len = length[j : j + 2, k : k + 2]
                if not np.any(corner_len > 0):
                    continue
                lo = float(np.min(s_lo[j : j + 2, k : k + 2]))
                hi = float(np.max(s_hi[j : j + 2, k : k + 2]))
                s_m = np.arange(lo, hi + step_m, step_m)
                worst = 0.0
                for u, v in _PROBES_UV:
                    expected = ((1 - u) * (1 - v) * corner_len[0, 0] + u * (1 - v) * corner_len[1, 0]
                                + (1 - u) * v * corner_len[0, 1] + u * v * corner_len[1, 1])
                    d_m = base.d_grid.node(j) + u * base.d_grid.spacing_m
                    z_m = base.z_grid.node(k) + v * base.z_grid.spacing_m
                    pts = np.column_stack([d_m * c - s_m * s, d_m * s + s_m * c, np.full(s_m.size, z_m)])
                    claimed = float(np.count_nonzero(lookup.reachable(yaw, pts))) * step_m
                    worst = max(worst, expected - claimed)
                losses[base.cell_index(i, j, k)] = worst
    return losses


def select_cells(losses: np.ndarray, min_lost_m: float = DEFAULT_MIN_LOST_M, max_cells: int | None = None,
                 worst_first: bool = False) -> list[int]:
    """The cells to refine: those losing more than min_lost_m, the worst first, at most
    max_cells of them; returned in increasing cell index (worst_first: in that order)."""
    order = np.argsort(-losses, kind="stable")
    chosen = [int(c) for c in order if losses[c] > min_lost_m]
    if max_cells is not None:
        chosen = chosen[: int(max_cells)]
    return chosen if worst_first else sorted(chosen)


def cell_ijk(contents: MapContents, cell: int) -> tuple[int, int, int]:
    cd, cz = contents.d_grid.count - 1, contents.z_grid.count - 1
    return cell // (cd * cz), (cell // cz) % cd, cell % cz


def patch_nodes(contents: MapContents, cell: int, subdivisions: int) -> tuple[int, np.ndarray, np.ndarray]:
    """(i, d nodes, z nodes) of the refined cell's r + 1 by r + 1 sub-grid."""
    i, j, k = cell_ijk(contents, cell)
    r = int(subdivisions)
    d = contents.d_grid.node(j) + contents.d_grid.spacing_m * np.arange(r + 1) / r
    z = contents.z_grid.node(k) + contents.z_grid.spacing_m * np.arange(r + 1) / r
    return i, d, z


# solve_patch(i, yaw_rad, d_nodes, z_nodes) -> per sub-node (a, b) in order a (r + 1) + b, the
# (n, 2) intervals of that line (the corners' are ignored: the map's own nodes stay).
PatchSolver = Callable[[int, float, np.ndarray, np.ndarray], Sequence[np.ndarray]]


def refine_contents(contents: MapContents, cells: Sequence[int], subdivisions: int, solve_patch: PatchSolver,
                    progress: Callable[[int, int], None] | None = None) -> MapContents:
    """A copy of `contents` with the refinement section holding `cells` cut `subdivisions`
    ways, their sub-lines from solve_patch. Validated (MapFileError on a bad line)."""
    r = int(subdivisions)
    if not 2 <= r <= 16:
        raise RefineError(f"subdivisions {subdivisions} must be 2 .. 16")
    out = dataclasses.replace(contents)
    lines_by_cell: dict[int, list[np.ndarray]] = {}
    for done, cell in enumerate(cells):
        i, d, z = patch_nodes(contents, int(cell), r)
        per_node = solve_patch(i, float(contents.yaw_samples_rad[i]), d, z)
        if len(per_node) != (r + 1) ** 2:
            raise RefineError(f"the patch solver returned {len(per_node)} lines for {(r + 1) ** 2} sub-nodes")
        lines = [np.zeros((0, 2))] * ((r + 1) ** 2 - 4)
        for a in range(r + 1):
            for b in range(r + 1):
                slot = sub_line_slot(a, b, r)
                if slot >= 0:
                    rows = np.asarray(per_node[a * (r + 1) + b], dtype=np.float64).reshape(-1, 2)
                    lines[slot] = merge_intervals(rows) if rows.shape[0] else np.zeros((0, 2))
        lines_by_cell[int(cell)] = lines
        if progress is not None:
            progress(done + 1, len(cells))
    out.set_refinement(r, lines_by_cell)
    out.validate()
    return out


# ---- the builder's stages as a patch solver --------------------------------------------------


def settings_from_map(contents: MapContents, urdf_path: str | None = None, keep_out_path: str | None = None,
                      jobs: int | None = None):
    """The BuildSettings a map was built with, from its header (`build`), so that the
    sub-lines are solved exactly as the node lines were. Refuses a map the builder did not
    make, a URDF whose hash differs from the map's, and keep-out boxes without their file."""
    from hwall_py.description import DEFAULT_URDF_PATH
    from hwall_py.description.collision import CollisionSettings, text_sha256
    from hwall_py.mapbuild.builder import BuildSettings

    build = contents.build_settings
    if build.get("builder") != "hwall_py.mapbuild":
        raise RefineError(f"the map was not built by hwall_py.mapbuild (build.builder {build.get('builder')!r}); "
                          "refine a map made by `hwall map build`")
    urdf = urdf_path or str(DEFAULT_URDF_PATH)
    sha = text_sha256(urdf)
    if sha != contents.robot.urdf_sha256:
        raise RefineError(f"URDF '{urdf}' has SHA-256 {sha}, the map was built from {contents.robot.urdf_sha256}; "
                          "pass the map's URDF with --urdf")
    collision = build.get("collision")
    collision_settings = None
    if collision is not None:
        if collision.get("keep_out") and keep_out_path is None:
            raise RefineError("the map was built with keep-out boxes; pass their file with --keep-out")
        collision_settings = CollisionSettings(float(collision["margin_m"]), keep_out_path)
        if collision_settings.identity()["keep_out_sha256"] != collision["keep_out_sha256"]:
            raise RefineError("the keep-out file differs from the one the map was built with (keep_out_sha256); "
                              "pass the map's keep-out file")
    return BuildSettings(
        urdf_path=urdf,
        base_frame=contents.robot.base_frame,
        panel_frame=contents.robot.panel_frame,
        yaw_samples_deg=tuple(float(v) for v in build["yaw_samples_deg"]),
        d_grid=contents.d_grid,
        z_grid=contents.z_grid,
        roll_free=bool(contents.roll_free),
        joint_margin_rad=float(build["joint_margin_rad"]),
        behind_wall_margin_m=build.get("behind_wall_margin_m"),
        seed=int(build["seed"]),
        jobs=jobs,
        collision=collision_settings,
        collision_step_m=float(collision["sample_step_m"]) if collision else 0.02,
        collision_random_starts=int(collision["random_starts"]) if collision else 4,
    )


def fine_nodes(grid, subdivisions: int) -> np.ndarray:
    """The nodes of `grid` with every step cut `subdivisions` ways: node(j) + spacing a / r
    for j < count - 1 and a < r, then the last node: patch_nodes' values, except that a cell's
    far edge is the next node itself (node(j + 1), not node(j) + spacing: they can differ in
    the last bit)."""
    r = int(subdivisions)
    m = np.arange((grid.count - 1) * r + 1)
    j, a = m // r, m % r
    out = np.array([grid.node(int(jj)) for jj in j]) + grid.spacing_m * a / r
    out[-1] = grid.node(grid.count - 1)
    return out


def _orientation_seed(seed: int, yaw_rad: float) -> np.random.SeedSequence:
    # From the seed and the orientation's yaw (micro-degrees): any order, any jobs.
    return np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0x5EF1, int(round(math.degrees(yaw_rad) * 1e6)) & 0xFFFFFFFF])


def solve_orientation_patches(settings, contents: MapContents, i: int, cells: Sequence[int],
                              subdivisions: int) -> dict[int, list[np.ndarray]]:
    """The builder's kinematic stages and collision filter on all of orientation i's patches
    at once: one OrientationBuilder on the orientation's fine grid (spacing h / r), built only
    on the refined cells' sub-nodes (node_mask), then filter_orientation on its lines. A
    sub-line shared by two neighbouring patches is solved once, and the patches seed each
    other across their edges as the lines of a map do. Returns per cell the (r + 1)^2 lines
    of its sub-nodes, in order a (r + 1) + b (the corners included: the map keeps its own)."""
    from hwall_py.mapbuild.builder import _worker_context
    from hwall_py.mapbuild.collision_filter import filter_orientation
    from hwall_py.mapbuild.orientation import OrientationBuilder

    r = int(subdivisions)
    spec, solver, ring, ball, _, _, _, collision = _worker_context(settings)
    yaw = float(contents.yaw_samples_rad[i])
    d_fine = fine_nodes(contents.d_grid, r)
    z_fine = fine_nodes(contents.z_grid, r)
    nzf = z_fine.size
    mask = np.zeros((d_fine.size, nzf), dtype=bool)
    ijk = [cell_ijk(contents, int(cell)) for cell in cells]
    for ci, j, k in ijk:
        if ci != i:
            raise RefineError(f"cell {ci, j, k} is not of orientation {i}")
        mask[j * r : j * r + r + 1, k * r : k * r + r + 1] = True
    seq = _orientation_seed(settings.seed, yaw)
    builder = OrientationBuilder(spec, solver, ring, ball, yaw, d_fine, z_fine, settings.params,
                                 np.random.default_rng(seq), node_mask=mask)
    intervals = builder.run()
    if collision is not None:
        crng = np.random.default_rng([*seq.entropy, 12])
        intervals, _ = filter_orientation(builder, intervals, collision, crng, settings.collision_step_m,
                                          settings.collision_random_starts)
    out: dict[int, list[np.ndarray]] = {}
    for cell, (_, j, k) in zip(cells, ijk):
        lines = []
        for a in range(r + 1):
            for b in range(r + 1):
                iv = intervals[(j * r + a) * nzf + (k * r + b)]
                lines.append(merge_intervals(iv) if np.asarray(iv).shape[0] else np.zeros((0, 2)))
        out[int(cell)] = lines
    return out


def _patch_seed(seed: int, yaw_rad: float, d0: float, z0: float) -> np.random.SeedSequence:
    # From the seed and the patch's place (micro-degrees, micrometres): any order, any jobs.
    return np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0x5EF1, int(round(math.degrees(yaw_rad) * 1e6)) & 0xFFFFFFFF,
                                   int(round(d0 * 1e6)) & 0xFFFFFFFF, int(round(z0 * 1e6)) & 0xFFFFFFFF])


def solve_patch_with_builder(settings, i: int, yaw_rad: float, d_nodes: np.ndarray, z_nodes: np.ndarray) -> list[np.ndarray]:
    """The builder's kinematic stages and collision filter on one patch's sub-grid alone (a
    PatchSolver for refine_contents): the first version's way, which pays a builder run per
    cell and solves a shared edge once per cell; bench/map_refine.py measures it beside
    solve_orientation_patches."""
    from hwall_py.mapbuild.builder import _worker_context
    from hwall_py.mapbuild.collision_filter import filter_orientation
    from hwall_py.mapbuild.orientation import OrientationBuilder

    spec, solver, ring, ball, _, _, _, collision = _worker_context(settings)
    seq = _patch_seed(settings.seed, yaw_rad, float(d_nodes[0]), float(z_nodes[0]))
    builder = OrientationBuilder(spec, solver, ring, ball, yaw_rad, d_nodes, z_nodes, settings.params,
                                 np.random.default_rng(seq))
    intervals = builder.run()
    if collision is not None:
        crng = np.random.default_rng([*seq.entropy, 12])
        intervals, _ = filter_orientation(builder, intervals, collision, crng, settings.collision_step_m,
                                          settings.collision_random_starts)
    return [merge_intervals(iv) if np.asarray(iv).shape[0] else np.zeros((0, 2)) for iv in intervals]


def _pool_task(payload):
    settings, contents, i, cells, r = payload
    return i, solve_orientation_patches(settings, contents, i, cells, r)


def refine_with_builder(contents: MapContents, cells: Sequence[int], subdivisions: int, settings,
                        jobs: int = 1, progress: Callable[[int, int], None] | None = None,
                        budget_s: float | None = None) -> MapContents:
    """refine_contents with the builder's stages: one task per orientation holding all of its
    cells (solve_orientation_patches), in `jobs` worker processes (fork, the builder's context
    built once before), the orientations with the most cells first. With budget_s, no
    orientation is started after that many seconds and those solved by then are the
    refinement (any subset of cells is a valid one). progress(cells done, cells)."""
    t0 = time.perf_counter()
    by_orientation: dict[int, list[int]] = {}
    for cell in cells:
        by_orientation.setdefault(cell_ijk(contents, int(cell))[0], []).append(int(cell))
    order = sorted(by_orientation, key=lambda i: (-len(by_orientation[i]), i))
    tasks = [(settings, contents, i, sorted(by_orientation[i]), int(subdivisions)) for i in order]
    total = sum(len(c) for c in by_orientation.values())
    solved: dict[int, list[np.ndarray]] = {}

    def over_budget() -> bool:
        return budget_s is not None and time.perf_counter() - t0 > budget_s

    def take(lines_by_cell) -> None:
        solved.update(lines_by_cell)
        if progress is not None:
            progress(len(solved), total)

    jobs = max(1, min(int(jobs), len(tasks)))
    if jobs <= 1:
        for task in tasks:
            if over_budget():
                break
            take(_pool_task(task)[1])
    else:
        import multiprocessing

        from hwall_py.mapbuild.builder import _worker_context, _worker_init

        # As the builder does (_run_in_pool): the context (the NLP, the collision model) is
        # built here once and inherited by the forked workers.
        _worker_context(settings)
        context = multiprocessing.get_context("fork")
        pool = context.Pool(jobs, initializer=_worker_init, initargs=(settings, None))
        try:
            # One orientation per worker in flight; past the budget no new one starts and those
            # in flight finish (no worker is killed mid-write).
            pending: list = []
            queue = list(reversed(tasks))
            while queue or pending:
                while queue and len(pending) < jobs and not over_budget():
                    pending.append(pool.apply_async(_pool_task, (queue.pop(),)))
                if over_budget():
                    queue.clear()
                if not pending:
                    break
                while not any(p.ready() for p in pending):
                    time.sleep(0.05)
                ready = next(p for p in pending if p.ready())
                pending.remove(ready)
                take(ready.get()[1])
            pool.close()
            pool.join()
        except BaseException:
            pool.terminate()
            pool.join()
            raise

    def from_solved(i, yaw, d, z):
        return solved[_cell_of(contents, i, float(d[0]), float(z[0]))]

    return refine_contents(contents, sorted(solved), subdivisions, from_solved)


def _cell_of(contents: MapContents, i: int, d0: float, z0: float) -> int:
    j = int(round((d0 - contents.d_grid.origin_m) / contents.d_grid.spacing_m))
    k = int(round((z0 - contents.z_grid.origin_m) / contents.z_grid.spacing_m))
    return contents.cell_index(i, j, k)


def refinement_record(contents_before: MapContents, cells: Sequence[int], subdivisions: int, min_lost_m: float,
                      seconds: float, jobs: int) -> dict:
    """What goes into build.refinement: how the section was made."""
    return {
        "tool": "hwall_py.mapbuild.refine",
        "subdivisions": int(subdivisions),
        "cells": len(cells),
        "of_cells": int(contents_before.cell_count),
        "min_lost_m": float(min_lost_m),
        "seconds": round(float(seconds), 3),
        "jobs": int(jobs),
    }


def run_refine(input_path: str, output_path: str, subdivisions: int = DEFAULT_SUBDIVISIONS,
               min_lost_m: float = DEFAULT_MIN_LOST_M, max_cells: int | None = None, jobs: int = 1,
               urdf_path: str | None = None, keep_out_path: str | None = None, stream=None,
               budget_s: float | None = None, orientations: Sequence[int] | None = None) -> MapContents:
    """`hwall map refine`: read, score, solve, write (atomically). orientations: refine only
    cells of these yaw sample indices (None: all)."""
    import json

    from hwall_py.maps.mapfile import read_map, write_map

    t0 = time.perf_counter()
    contents = read_map(input_path)
    if contents.refinement is not None:
        raise RefineError(f"'{input_path}' is refined already; refine the map `hwall map build` wrote")
    settings = settings_from_map(contents, urdf_path, keep_out_path, jobs)
    losses = cell_losses(contents)
    if orientations is not None:
        per = contents.cell_count // contents.orientation_count
        keep = np.zeros(losses.size, dtype=bool)
        for i in orientations:
            if not 0 <= int(i) < contents.orientation_count:
                raise RefineError(f"orientation index {i} is outside 0 .. {contents.orientation_count - 1}")
            keep[int(i) * per : (int(i) + 1) * per] = True
        losses = np.where(keep, losses, 0.0)
    cells = select_cells(losses, min_lost_m, max_cells, worst_first=True)
    if stream is not None:
        print(f"refining {len(cells)} of {contents.cell_count} cells ({subdivisions} x {subdivisions}, "
              f"{len(cells) * ((subdivisions + 1) ** 2 - 4)} sub-lines)", file=stream)

    def progress(done: int, total: int) -> None:
        if stream is not None:
            print(f"  {done} / {total} cells ({time.perf_counter() - t0:.0f} s)", file=stream)

    refined = refine_with_builder(contents, cells, subdivisions, settings, jobs=max(1, int(jobs)), progress=progress,
                                  budget_s=budget_s)
    build = json.loads(refined.build_settings_json)
    build["refinement"] = refinement_record(contents, refined.refinement.cells, subdivisions, min_lost_m,
                                            time.perf_counter() - t0, jobs)
    build["refinement"]["candidates"] = len(cells)
    build["refinement"]["budget_s"] = None if budget_s is None else float(budget_s)
    refined.build_settings_json = canonical_json(build)
    write_map(output_path, refined)
    return refined


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="hwall map refine", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    return run(parser.parse_args(argv))


def add_arguments(parser) -> None:
    parser.add_argument("input", help="the .hwmap file `hwall map build` wrote")
    parser.add_argument("-o", "--output", required=True, help="the refined .hwmap file to write (atomically)")
    parser.add_argument("--subdivisions", type=int, default=DEFAULT_SUBDIVISIONS,
                        help=f"cut each refined cell r x r ways (default {DEFAULT_SUBDIVISIONS}: 10 mm on the 50 mm grid)")
    parser.add_argument("--min-lost-mm", type=float, default=DEFAULT_MIN_LOST_M * 1000,
                        help="refine cells where the lookup refuses more than this much of the corners' length (default 4)")
    parser.add_argument("--max-cells", type=int, default=None, help="refine at most this many cells, the worst first")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes, each refining one orientation at a time (default 1)")
    parser.add_argument("--budget-s", type=float, default=None,
                        help="start no orientation after this many seconds; the cells of the orientations solved by then are kept")
    parser.add_argument("--orientations", default=None,
                        help="refine only cells of these yaw sample indices, a comma list (default: all)")
    parser.add_argument("--urdf", default=None, help="the map's URDF (default: description/hwall_rig.urdf)")
    parser.add_argument("--keep-out", default=None, help="the map's keep-out file, if it was built with one")


def run(args) -> int:
    import sys

    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    from hwall_py.maps.mapfile import MapFileError

    try:
        refined = run_refine(args.input, args.output, args.subdivisions, args.min_lost_mm / 1000.0, args.max_cells,
                             args.jobs, args.urdf, args.keep_out, stream=sys.stderr, budget_s=args.budget_s,
                             orientations=None if args.orientations is None
                             else [int(v) for v in args.orientations.split(",")])
    except (RefineError, MapFileError) as error:
        print(f"hwall map refine: error: {error} (nothing written)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nhwall map refine: interrupted; nothing written", file=sys.stderr)
        return 130
    ref = refined.refinement
    print(f"wrote {args.output}: {len(ref.cells)} refined cells, {len(ref.cells) * ref.lines_per_cell} sub-lines, "
          f"{len(ref.intervals_m)} intervals")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())
