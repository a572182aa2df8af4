"""Removes from an orientation's intervals what no collision-free configuration reaches.

After `OrientationBuilder.run()` has found the kinematic intervals (joint limits only), every
interval is sampled at `step_m` (its ends included) and each sample needs an IK configuration
that the rig's collision model (hwall_py.description.collision: self-collision, cart, floor,
keep-out boxes, with the clearance margin) calls free. Configurations come, cheapest first,
from: the builder's own feasible points of the line (the nearest one, projected to the
sample's s); the free configurations of the neighbouring samples on the same line and on the
four neighbouring lines (flood fill, until nothing changes); random starts (`random_starts`
each, at the blocked samples next to a free one and at every fourth blocked sample inside a
blocked stretch), then the flood fill again. Each interval is then cut into the
runs of consecutive free samples; where a run ends at a blocked sample, the boundary is
bisected `refine` times from the free side, so the stored end is a verified free
configuration within step_m / 2**refine of the last one found.

What this certifies: every stored end and every sample inside (at step_m) has a configuration
within the limits, on its line, whose every checked pair is at least the margin apart; between
samples the margin is the buffer. `hwall map check` measures the result with its own IK
(`map_claims_collision_free`).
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


def filter_orientation(builder, intervals: list[np.ndarray], collision, rng: np.random.Generator,
                       step_m: float = 0.02, random_starts: int = 8, refine: int = 2) -> tuple[list[np.ndarray], FilterStats]:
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
        for _ in range(refine):
            mid = 0.5 * (s_free + s_blocked)
            Qp, _, ok = project(spec, q, yaw, D[rows], Z[rows], s_target_m=mid, iterations=8, local=True)
            good = ok.copy()
            stats.checks += int(ok.sum())
            good[ok] = collision.free(Qp[ok])
            s_free[good], q[good] = mid[good], Qp[good]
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

