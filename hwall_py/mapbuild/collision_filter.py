"""Removes from an orientation's intervals what no collision-free configuration reaches.

After `OrientationBuilder.run()` has found the kinematic intervals (joint limits only), every
interval is sampled at `step_m` (its ends included) and each sample needs an IK configuration
that the rig's collision model (hwall_py.description.collision: self-collision, cart, floor,
keep-out boxes, with the clearance margin) calls free. Configurations come, cheapest first,
from: the builder's own feasible points of the line (the nearest one, projected to the
sample's s); the free configurations of the neighbouring samples on the same line and on the
four neighbouring lines (flood fill, until nothing changes); random starts (`random_starts`
each, at the blocked samples next to a free one and at every fourth blocked sample inside a
blocked stretch), then the flood fill again; then the frontier (`FRONTIER_SEEDS` starts at
each blocked sample next to a free one, from the free neighbour's configuration moved by
N(0, 0.5 rad) per joint: other points of its self-motion, which the arm's seventh joint
leaves free, and neighbouring branches), twice, each followed by the flood fill. Each
interval is then cut into the runs of consecutive free samples; where a run ends at a
blocked sample, the boundary is bisected `refine` times (5: to step_m / 32 = 0.6 mm) from the
free side, each step from the last free configuration and `REFINE_SEEDS - 1` moved copies of
it (N(0, 0.3 rad)), so the stored end is a verified free configuration within
step_m / 2**refine of the last one found.

What this certifies: every stored end and every sample inside (at step_m) has a configuration
within the limits, on its line, whose every checked pair is at least the margin apart; between
samples the margin is the buffer. `hwall map check` measures the result with its own IK
(`map_claims_collision_free`). All random numbers come from the orientation's own generator in
a fixed order, so the result does not depend on the number of processes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hwall_py.mapbuild.projection import project


@dataclasses.dataclass
class FilterStats:
    samples: int = 0
    samples_free: int = 0
    rescued_by_neighbours: int = 0
    rescued_by_random_starts: int = 0
    rescued_at_frontier: int = 0
    intervals_in: int = 0
    intervals_out: int = 0
    length_in_m: float = 0.0
    length_out_m: float = 0.0
    checks: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _random_start_targets(free: np.ndarray, by_node: dict, S: np.ndarray, RUN: np.ndarray, every: int = 4) -> np.ndarray:
    """The blocked samples that get random starts: those next to a free sample of the same
    interval (where a blocked stretch begins: a success there spreads inward by the flood
    fill) and every `every`-th one inside a blocked stretch (islands of another branch)."""
    out = []
    for rows in by_node.values():
        f = free[rows]
        run = RUN[rows]
        if f.all():
            continue
        same_prev = np.r_[False, run[1:] == run[:-1]]
        same_next = np.r_[run[:-1] == run[1:], False]
        next_to_free = (~f) & ((same_prev & np.r_[False, f[:-1]]) | (same_next & np.r_[f[1:], False]))
        sparse = (~f) & (np.arange(rows.size) % every == 0)
        out.append(rows[next_to_free | sparse])
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


def _frontier(free: np.ndarray, by_node: dict, RUN: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(blocked, free) sample pairs next to each other in the same interval: where a blocked
    stretch begins, seen from the free side."""
    tgt, src = [], []
    for rows in by_node.values():
        f = free[rows]
        if f.all() or not f.any():
            continue
        run = RUN[rows]
        same = run[1:] == run[:-1]
        up = same & f[:-1] & ~f[1:]  # rows[i] free, rows[i + 1] blocked
        down = same & ~f[:-1] & f[1:]
        tgt += [rows[1:][up], rows[:-1][down]]
        src += [rows[:-1][up], rows[1:][down]]
    if not tgt:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    return np.concatenate(tgt), np.concatenate(src)


def _perturbed(rng: np.random.Generator, Q: np.ndarray, count: int, sigma_rad: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Each row of Q, then count - 1 copies moved by N(0, sigma) per joint (clipped to the
    limits): starts near a free configuration on the other points of its self-motion (the
    7th joint's redundancy) and on neighbouring branches, where the first one collides."""
    out = np.repeat(Q, count, axis=0)
    moved = np.ones(out.shape[0], dtype=bool)
    moved[::count] = False
    out[moved] = np.clip(out[moved] + rng.normal(0.0, sigma_rad, (int(moved.sum()), Q.shape[1])), lo, hi)
    return out


FRONTIER_SEEDS = 8  # per blocked sample next to a free one: the free configuration, moved
FRONTIER_SIGMA_RAD = 0.5
FRONTIER_ROUNDS = 2
REFINE_SEEDS = 4  # per bisection step: the last free configuration and 3 moved copies
REFINE_SIGMA_RAD = 0.3


def filter_orientation(builder, intervals: list[np.ndarray], collision, rng: np.random.Generator,
                       step_m: float = 0.02, random_starts: int = 8, refine: int = 5) -> tuple[list[np.ndarray], FilterStats]:
    import time

    t0 = time.perf_counter()
    spec = builder.spec
    yaw = builder.yaw
    stats = FilterStats()
    nz = builder.nz
    # ---- samples ----
    s_list, node_list, run_list = [], [], []  # run: (node, interval index) id
    run_of = []
    for node, iv in enumerate(intervals):
        for k, (lo, hi) in enumerate(np.asarray(iv, dtype=float).reshape(-1, 2)):
            stats.intervals_in += 1
            stats.length_in_m += hi - lo
            count = max(1, int(math.ceil((hi - lo) / step_m - 1e-9)))
            s = np.linspace(lo, hi, count + 1) if hi > lo else np.array([lo])
            s_list.append(s)
            node_list.append(np.full(s.size, node))
            run_of.append(np.full(s.size, len(run_list)))
            run_list.append((node, k))
    out = [np.zeros((0, 2)) for _ in intervals]
    if not s_list:
        stats.seconds = time.perf_counter() - t0
        return out, stats
    S = np.concatenate(s_list)
    NODE = np.concatenate(node_list)
    RUN = np.concatenate(run_of)
    N = S.size
    stats.samples = N
    LINE = np.array([builder.line_of_node[int(n)] for n in NODE])
    D, Z = builder.D[LINE], builder.Z[LINE]
    dof = spec.arm.dof
    Qfree = np.full((N, dof), np.nan)
    free = np.zeros(N, dtype=bool)

    def attempt(idx: np.ndarray, seeds: np.ndarray, local: bool, iterations: int) -> np.ndarray:
        """Projects seeds onto the samples idx; marks the free ones. Returns the newly free idx."""
        if idx.size == 0:
            return idx
        Qp, _, ok = project(spec, seeds, yaw, D[idx], Z[idx], s_target_m=S[idx], iterations=iterations, local=local)
        cand = np.flatnonzero(ok & ~free[idx])
        if cand.size == 0:
            return cand
        stats.checks += cand.size
        good = collision.free(Qp[cand])
        new = idx[cand[good]]
        # Several seeds can land on the same sample: keep the first free one.
        new, first = np.unique(new, return_index=True)
        Qfree[new] = Qp[cand[good]][first]
        free[new] = True
        return new

    # Round 1: the builder's nearest feasible point of the line.
    seeds = np.empty((N, dof))
    for li in np.unique(LINE):
        rows = np.flatnonzero(LINE == li)
        ps, pq = builder.points_s[li], builder.points_q[li]
        if ps.size == 0:
            seeds[rows] = rng.uniform(spec.lower_rad, spec.upper_rad, (rows.size, dof))
            continue
        order = np.argsort(ps)
        ps, pq = ps[order], pq[order]
        j = np.clip(np.searchsorted(ps, S[rows]), 1, max(ps.size - 1, 1)) if ps.size > 1 else np.zeros(rows.size, dtype=int)
        if ps.size > 1:
            left = np.abs(S[rows] - ps[j - 1]) <= np.abs(S[rows] - ps[j])
            j = np.where(left, j - 1, j)
        seeds[rows] = pq[j]
    attempt(np.arange(N), seeds, local=True, iterations=10)

    # Neighbour structure: per node, the sorted sample indices.
    by_node: dict[int, np.ndarray] = {}
    for node in np.unique(NODE):
        rows = np.flatnonzero(NODE == node)
        by_node[int(node)] = rows[np.argsort(S[rows], kind="stable")]

    def neighbours(node: int) -> tuple[int, ...]:
        j, k = divmod(node, nz)
        return (node, (j - 1) * nz + k if j > 0 else -1, (j + 1) * nz + k, node - 1 if k > 0 else -1,
                node + 1 if k + 1 < nz else -1)

    def flood() -> int:
        """Seeds blocked samples from free ones at most 1.6 steps away in s on the same line
        or a neighbouring one, round after round; a round looks only at the lines next to
        those that gained a free sample in the round before."""
        gained = 0
        dirty = set(by_node)
        for _ in range(200):
            look = {m for node in dirty for m in neighbours(node)} & set(by_node)
            tgt, src = [], []
            for node in sorted(look):
                rows = by_node[node]
                mine = rows[~free[rows]]
                if mine.size == 0:
                    continue
                for other in neighbours(node):
                    orows = by_node.get(other)
                    if orows is None:
                        continue
                    ofree = orows[free[orows]]
                    if ofree.size == 0:
                        continue
                    pos = np.clip(np.searchsorted(S[ofree], S[mine]), 0, ofree.size - 1)
                    for cand in (pos, np.maximum(pos - 1, 0)):
                        near = np.abs(S[ofree[cand]] - S[mine]) <= 1.6 * step_m
                        tgt.append(mine[near])
                        src.append(ofree[cand[near]])
            tgt_a = np.concatenate(tgt) if tgt else np.zeros(0, dtype=int)
            if tgt_a.size == 0:
                break
            new = attempt(tgt_a, Qfree[np.concatenate(src)], local=True, iterations=8)
            gained += new.size
            if new.size == 0:
                break
            dirty = {int(n) for n in np.unique(NODE[new])}
        return gained

    stats.rescued_by_neighbours += flood()
    blocked = _random_start_targets(free, by_node, S, RUN)
    if blocked.size and random_starts > 0:
        idx = np.repeat(blocked, random_starts)
        seeds = rng.uniform(spec.lower_rad, spec.upper_rad, (idx.size, dof))
        stats.rescued_by_random_starts += attempt(idx, seeds, local=False, iterations=15).size
        stats.rescued_by_neighbours += flood()
    # The frontier: starts near the free configuration next door, moved along the joints.
    for _ in range(FRONTIER_ROUNDS):
        tgt, src = _frontier(free, by_node, RUN)
        if tgt.size == 0:
            break
        seeds = _perturbed(rng, Qfree[src], FRONTIER_SEEDS, FRONTIER_SIGMA_RAD, spec.lower_rad, spec.upper_rad)
        gained = attempt(np.repeat(tgt, FRONTIER_SEEDS), seeds, local=False, iterations=12).size
        stats.rescued_at_frontier += gained
        if gained == 0:
            break
        stats.rescued_by_neighbours += flood()
    stats.samples_free = int(free.sum())

    # ---- runs, then their cut ends bisected (all at once) ----
    runs = []  # [node, lo, hi]
    cuts = []  # (run index, 0 lo / 1 hi, free sample row, blocked s)
    for run_id, (node, _) in enumerate(run_list):
        rows = np.flatnonzero(RUN == run_id)
        rows = rows[np.argsort(S[rows], kind="stable")]
        f = free[rows]
        a = 0
        while a < rows.size:
            if not f[a]:
                a += 1
                continue
            b = a
            while b + 1 < rows.size and f[b + 1]:
                b += 1
            if a > 0:
                cuts.append((len(runs), 0, rows[a], float(S[rows[a - 1]])))
            if b + 1 < rows.size:
                cuts.append((len(runs), 1, rows[b], float(S[rows[b + 1]])))
            runs.append([node, float(S[rows[a]]), float(S[rows[b]])])
            a = b + 1
    if cuts:
        rows = np.array([c[2] for c in cuts])
        s_free = S[rows].copy()
        s_blocked = np.array([c[3] for c in cuts])
        q = Qfree[rows].copy()
        K = REFINE_SEEDS
        for _ in range(refine):
            mid = 0.5 * (s_free + s_blocked)
            seeds = _perturbed(rng, q, K, REFINE_SIGMA_RAD, spec.lower_rad, spec.upper_rad)
            local = np.tile(np.r_[True, np.zeros(K - 1, dtype=bool)], rows.size)
            Qp = np.empty_like(seeds)
            ok = np.zeros(seeds.shape[0], dtype=bool)
            for flag, its in ((True, 8), (False, 12)):
                sel = np.flatnonzero(local == flag)
                Qp[sel], _, ok[sel] = project(spec, seeds[sel], yaw, np.repeat(D[rows], K)[sel], np.repeat(Z[rows], K)[sel],
                                              s_target_m=np.repeat(mid, K)[sel], iterations=its, local=flag)
            hit = ok.copy()
            stats.checks += int(ok.sum())
            hit[ok] = collision.free(Qp[ok])
            hit = hit.reshape(-1, K)
            good = hit.any(axis=1)
            first = np.argmax(hit, axis=1)  # the first free seed of each cut
            pick = np.arange(rows.size) * K + first
            s_free[good], q[good] = mid[good], Qp[pick[good]]
            s_blocked[~good] = mid[~good]
        for (run, side, _, _), value in zip(cuts, s_free):
            runs[run][1 + side] = float(value)
    pieces: dict[int, list[list[float]]] = {}
    for node, lo, hi in runs:
        pieces.setdefault(node, []).append([lo, hi])
    for node, rows in pieces.items():
        iv = np.array(sorted(rows), dtype=float).reshape(-1, 2)
        out[node] = iv
        stats.intervals_out += iv.shape[0]
        stats.length_out_m += float(np.sum(iv[:, 1] - iv[:, 0]))
    stats.seconds = time.perf_counter() - t0
    return out, stats

