"""The reachable intervals of every line of one orientation sample (one yaw g).

Stages, each batched over all lines of the orientation (numpy) except the IPOPT solves
(docs/map_builder.md has the full story):

1. Ring: lines the arm's ring bound (kinematics.RingBound) misses are empty without a solve;
   on the others the ring bounds s and, where the wrist line passes within r_min of the
   shoulder, splits the line into two pieces around the hole, each with its own ends.
2. Seeds: random configurations projected onto each line (projection.project), then the
   feasible points of each line's four neighbours projected onto it, a few rounds; lines
   still without a point get more random starts. With a previous yaw sample (a chain), its
   points turned by the base joint seed the lines instead, plus a few random starts. Every
   kept point is a certificate that its s is reachable.
3. Ends: for each piece and each end (lowest / highest s) the most extreme point is walked
   along s toward the ring's bound (projection.push). A walk that reaches the bound has
   found the end (nothing lies beyond the ring; within RING_EPS_M at the outer ring, whose
   stretched-arm singularity IPOPT converges on slowly). Otherwise the most extreme points
   of other branches are walked too and IPOPT (problem.LineSolver) extremises from the
   best; a previous yaw's IPOPT optimum turned by the base joint is kept as one.
4. Consensus: each end's neighbours' end configurations are projected onto the line and
   walked; one that gets further proves a local optimum, and IPOPT restarts from it.
   Repeated until no end improves: no end stays below what a neighbour's solution reaches.
5. Gaps: coverage between the ends is certified at the probe spacing: probes inside every
   wider hole between known points, from the neighbouring points, the neighbouring lines
   and random starts; probes nothing reaches form a gap, whose two ends both sides walk to
   and IPOPT refines; the interval is split there.

Determinism: all randomness comes from the numpy Generator passed in; the stages visit
lines in a fixed order; IPOPT is deterministic. The result does not depend on how many
processes build the other orientations.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

import numpy as np

from hwall_py.mapbuild.kinematics import RingBound
from hwall_py.mapbuild.problem import LineSolver
from hwall_py.mapbuild.projection import LineSpec, directions, project, push

RING_EPS_M = 1e-4  # outer ring ends are sought this far inside the ring (see stage 3)
HOLE_EPS_M = 1e-7  # hole ends: just outside the ring's inner sphere
CERTIFY_TOL_M = 1e-7  # a feasible point this close to the ring bound is the end


@dataclasses.dataclass(frozen=True)
class AlgorithmParams:
    random_starts: int = 24  # per line, stage 2
    transfer_random_starts: int = 8  # per line, when a neighbouring yaw's points seed the line
    extra_random_starts: int = 96  # per line still without a point
    propagation_rounds: int = 2
    keep_spacing_m: float = 0.01  # points kept per line: at least this far apart in s
    summary_points: int = 6  # interior points a line passes to its neighbours (plus its extremes)
    end_candidates: int = 3  # extreme points pushed per end
    consensus_rounds: int = 30
    probe_spacing_m: float = 0.02  # gap detection resolution along s
    gap_random_starts: int = 64  # per probe that no neighbouring point reaches
    min_gap_m: float = 1e-3  # narrower gaps are not split out (below the map's accuracy)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class OrientationStats:
    lines: int = 0
    ring_lines: int = 0
    feasible_lines: int = 0
    ends: int = 0
    ends_certified_by_ring: int = 0
    ends_turned_optima: int = 0
    ipopt_solves: int = 0
    ipopt_iterations: int = 0
    ipopt_failures: int = 0
    consensus_improvements: int = 0
    holes_marched: int = 0
    probes: int = 0
    probes_random: int = 0
    gap_candidates: int = 0
    gaps: int = 0
    gaps_reopened: int = 0  # probes inside a first-look gap that a second, finer look reached
    seconds: dict = dataclasses.field(default_factory=dict)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


# End kinds: which end of which piece. A line without a hole has one piece whose ends are
# OUTER_LO and OUTER_HI; a hole line's left piece ends at OUTER_LO and HOLE_LO, its right
# piece at HOLE_HI and OUTER_HI. Consensus compares ends of the same kind.
OUTER_LO, HOLE_LO, HOLE_HI, OUTER_HI = range(4)


@dataclasses.dataclass
class _End:
    line: int
    piece: int
    kind: int
    sign: int  # +1: this end is the lowest s of its piece (minimise s); -1: the highest
    bound: float  # the piece's bound on this side (the ring's)
    s: float = math.nan
    q: np.ndarray | None = None
    certified: bool = False  # at the ring's bound: nothing lies beyond
    kkt: bool = False  # an IPOPT optimum (locally optimal), here or turned from the previous yaw


class OrientationBuilder:
    """Builds the lines of one yaw sample. `run()` returns, per (j, k) node in row-major
    order (k fastest), an (n, 2) array of sorted disjoint intervals."""

    def __init__(
        self,
        spec: LineSpec,
        solver: LineSolver,
        ring: RingBound | None,
        reach_ball: tuple[np.ndarray, float],
        yaw_rad: float,
        d_nodes: np.ndarray,
        z_nodes: np.ndarray,
        params: AlgorithmParams,
        rng: np.random.Generator,
        progress: Callable[[str, float], None] | None = None,
        previous: "OrientationBuilder | None" = None,
        base_turn_sign: float | None = None,
        node_mask: np.ndarray | None = None,
    ):
        """previous: the builder of a neighbouring yaw sample on the same grid, whose points
        seed this one; base_turn_sign: +1 or -1 if the first joint turns the whole arm about
        the base z axis (through the origin), so that a configuration of yaw g becomes one of
        yaw g' with q_1 + sign (g' - g) (exactly, unless the joint limit is in the way);
        None: the previous points are used as they are. node_mask: a bool per (j, k) node
        (row-major, k fastest); only the lines where it is True are built, the others are
        left empty as if the ring missed them (the refinement's patches on a fine grid)."""
        self.spec = spec
        self.solver = solver
        self.yaw = float(yaw_rad)
        n, t = directions(np.array([self.yaw]))
        self.n, self.t = n[0], t[0]
        self.d_nodes = np.asarray(d_nodes, dtype=float)
        self.z_nodes = np.asarray(z_nodes, dtype=float)
        self.params = params
        self.rng = rng
        self.progress = progress or (lambda stage, fraction: None)
        self.stats = OrientationStats()
        self.previous = previous
        self.base_turn_sign = base_turn_sign
        self.node_mask = None if node_mask is None else np.asarray(node_mask, dtype=bool).ravel()
        if self.node_mask is not None and self.node_mask.size != len(self.d_nodes) * len(self.z_nodes):
            raise ValueError(f"node_mask has {self.node_mask.size} entries for {len(self.d_nodes) * len(self.z_nodes)} nodes")
        self._lines(ring, reach_ball)

    # ---- stage 1: lines and ring pieces ------------------------------------------------------

    def _lines(self, ring: RingBound | None, reach_ball) -> None:
        nd, nz = len(self.d_nodes), len(self.z_nodes)
        self.stats.lines = nd * nz if self.node_mask is None else int(np.count_nonzero(self.node_mask))
        J, K = np.meshgrid(np.arange(nd), np.arange(nz), indexing="ij")
        J, K = J.ravel(), K.ravel()
        D, Z = self.d_nodes[J], self.z_nodes[K]
        pieces: list[list[tuple[float, float]]] = []
        keep = []
        up = np.array([0.0, 0.0, 1.0])
        for li in range(J.size):
            if self.node_mask is not None and not self.node_mask[li]:
                continue
            if ring is not None:
                # Wrist centre w = p + R w_panel; with the roll fixed R = [t, up, n], so w
                # lies on the line (d + w_z, z + w_y) shifted by w_x along t. With the roll
                # free only the normal part is certain: the ring widens by the off-axis part.
                w = ring.wrist_in_panel_m
                if self.spec.roll_free:
                    base = D[li] * self.n + Z[li] * up + w[2] * self.n
                    widen = ring.off_axis_m
                    s_shift = 0.0
                else:
                    base = (D[li] + w[2]) * self.n + (Z[li] + w[1]) * up
                    widen = 0.0
                    s_shift = w[0]
                rel = base - ring.shoulder_m
                along = float(rel @ self.t)
                rho2 = float(rel @ rel - along**2)
                r_max = ring.r_max_m + widen
                r_min = max(ring.r_min_m - widen, 0.0)
                if rho2 > r_max**2:
                    continue
                a = math.sqrt(r_max**2 - rho2)
                s_c = -along - s_shift  # s of the wrist line's point nearest the shoulder
                if widen > 0.0:
                    # The widened ring's outer end is not attained by a stretched arm: no eps.
                    outer = (s_c - a, s_c + a)
                else:
                    outer = (s_c - a + RING_EPS_M, s_c + a - RING_EPS_M)
                if outer[0] > outer[1]:
                    continue
                if rho2 < r_min**2:
                    b = math.sqrt(r_min**2 - rho2) + HOLE_EPS_M
                    pieces.append([(outer[0], s_c - b), (s_c + b, outer[1])])
                else:
                    pieces.append([outer])
            else:
                centre, radius = reach_ball
                rel = D[li] * self.n + Z[li] * up - centre
                along = float(rel @ self.t)
                rho2 = float(rel @ rel - along**2)
                if rho2 > radius**2:
                    continue
                a = math.sqrt(radius**2 - rho2)
                pieces.append([(-along - a, -along + a)])
            keep.append(li)
        keep = np.array(keep, dtype=int)
        # A ring's bound is attained by the arm (stretched, or the elbow at its limit): a point
        # there is the end. A reach ball's is not a certificate of anything: IPOPT decides.
        self.certifiable = ring is not None
        self.node_of_line = keep  # node index (j * nz + k) of each candidate line
        self.J, self.K, self.D, self.Z = J[keep], K[keep], D[keep], Z[keep]
        self.pieces = pieces
        self.stats.ring_lines = int(keep.size)
        self.line_of_node = {int(node): li for li, node in enumerate(keep)}
        self.nz = nz
        self.points_s: list[np.ndarray] = [np.zeros(0) for _ in keep]
        self.points_q: list[np.ndarray] = [np.zeros((0, self.spec.arm.dof)) for _ in keep]

    def _neighbours(self, li: int, diagonal: bool = False) -> list[int]:
        j, k = int(self.J[li]), int(self.K[li])
        steps = [(-1, 0), (1, 0), (0, -1), (0, 1)]
        if diagonal:
            steps += [(-1, -1), (-1, 1), (1, -1), (1, 1)]
        out = []
        for dj, dk in steps:
            jj, kk = j + dj, k + dk
            if 0 <= kk < self.nz and jj >= 0:
                other = self.line_of_node.get(jj * self.nz + kk)
                if other is not None:
                    out.append(other)
        return out

    def _piece_of(self, li: int, s: np.ndarray) -> np.ndarray:
        """Index of the piece holding each s (-1: none)."""
        out = np.full(s.shape, -1)
        for pi, (lo, hi) in enumerate(self.pieces[li]):
            out[(s >= lo - 1e-12) & (s <= hi + 1e-12)] = pi
        return out

    # ---- stage 2: seeds ------------------------------------------------------------------------

    def _add_points(self, lines: np.ndarray, s: np.ndarray, Q: np.ndarray, ok: np.ndarray) -> None:
        lines, s, Q = lines[ok], s[ok], Q[ok]
        if lines.size == 0:
            return
        order = np.argsort(lines, kind="stable")
        lines, s, Q = lines[order], s[order], Q[order]
        starts = np.flatnonzero(np.r_[True, lines[1:] != lines[:-1]])
        ends = np.r_[starts[1:], lines.size]
        for a, b in zip(starts, ends):
            li = int(lines[a])
            self._merge(li, s[a:b], Q[a:b])

    def _merge(self, li: int, s_new: np.ndarray, Q_new: np.ndarray) -> None:
        """Adds feasible points to line li, keeping per piece its extremes and otherwise
        at most one point per keep_spacing_m bin of s."""
        s_all = np.concatenate([self.points_s[li], s_new])
        Q_all = np.concatenate([self.points_q[li], Q_new])
        piece = self._piece_of(li, s_all)
        inside = piece >= 0
        s_all, Q_all, piece = s_all[inside], Q_all[inside], piece[inside]
        order = np.lexsort((s_all, piece))
        s_all, Q_all, piece = s_all[order], Q_all[order], piece[order]
        keep = np.zeros(s_all.size, dtype=bool)
        for pi in np.unique(piece):
            idx = np.flatnonzero(piece == pi)
            keep[idx[0]] = keep[idx[-1]] = True
            bins = np.floor(s_all[idx] / self.params.keep_spacing_m).astype(np.int64)
            _, first = np.unique(bins, return_index=True)
            keep[idx[first]] = True
        self.points_s[li] = s_all[keep]
        self.points_q[li] = Q_all[keep]

    def _summary(self, li: int) -> np.ndarray:
        """Indices of the points line li hands to its neighbours: each piece's extremes and
        a few spread between them."""
        s = self.points_s[li]
        if s.size == 0:
            return np.zeros(0, dtype=int)
        piece = self._piece_of(li, s)
        out = []
        for pi in np.unique(piece):
            idx = np.flatnonzero(piece == pi)
            out += [idx[0], idx[-1]]
            if idx.size > 2:
                sel = np.linspace(1, idx.size - 2, min(self.params.summary_points, idx.size - 2)).round().astype(int)
                out += list(idx[sel])
        return np.unique(np.array(out, dtype=int))

    def _random_round(self, lines: np.ndarray, per_line: int) -> None:
        if lines.size == 0:
            return
        li = np.repeat(lines, per_line)
        Q = self.rng.uniform(self.spec.lower_rad, self.spec.upper_rad, (li.size, self.spec.arm.dof))
        Qp, s, ok = project(self.spec, Q, self.yaw, self.D[li], self.Z[li], iterations=12)
        self._add_points(li, s, Qp, ok)

    def _propagation_round(self, targets: np.ndarray) -> None:
        rows_q, rows_l = [], []
        for li in targets:
            for nb in self._neighbours(int(li)):
                sel = self._summary(nb)
                if sel.size:
                    rows_q.append(self.points_q[nb][sel])
                    rows_l.append(np.full(sel.size, li))
        if not rows_q:
            return
        Q = np.concatenate(rows_q)
        li = np.concatenate(rows_l)
        Qp, s, ok = project(self.spec, Q, self.yaw, self.D[li], self.Z[li], iterations=8)
        self._add_points(li, s, Qp, ok)

    def _transfer(self) -> None:
        """The previous yaw sample's points (turned by the base joint), projected here."""
        prev = self.previous
        turn = 0.0 if self.base_turn_sign is None else self.base_turn_sign * (self.yaw - prev.yaw)
        rows_q, rows_l = [], []
        for li in range(self.J.size):
            other = prev.line_of_node.get(int(self.node_of_line[li]))
            if other is None or prev.points_s[other].size == 0:
                continue
            Q = prev.points_q[other].copy()
            Q[:, 0] += turn
            rows_q.append(Q)
            rows_l.append(np.full(Q.shape[0], li))
        if rows_q:
            li = np.concatenate(rows_l)
            Qp, s, ok = project(self.spec, np.concatenate(rows_q), self.yaw, self.D[li], self.Z[li], iterations=8)
            self._add_points(li, s, Qp, ok)

    def _seed(self) -> None:
        every = np.arange(self.J.size)
        if self.previous is not None:
            # The turned points cover the lines already; random starts look for branches the
            # previous yaw did not have (where the base joint's limit cut it off there).
            self._transfer()
            self._random_round(every, self.params.transfer_random_starts)
            rounds = 0
        else:
            self._random_round(every, self.params.random_starts)
            rounds = self.params.propagation_rounds
        for _ in range(rounds):
            self._propagation_round(every)
        for _ in range(3):
            empty = np.array([li for li in every if self.points_s[li].size == 0], dtype=int)
            if empty.size == 0:
                break
            self._random_round(empty, self.params.extra_random_starts)
            found = np.array([li for li in empty if self.points_s[li].size > 0], dtype=int)
            if found.size == 0:
                break
            # Carry what was found into the remaining empty lines next to it.
            near = np.array(sorted({nb for li in found for nb in self._neighbours(int(li))
                                    if self.points_s[nb].size == 0}), dtype=int)
            if near.size:
                self._propagation_round(near)

    # ---- stage 3: ends -------------------------------------------------------------------------

    def _make_ends(self) -> list[_End]:
        ends = []
        for li in range(self.J.size):
            s = self.points_s[li]
            if s.size == 0:
                continue
            piece = self._piece_of(li, s)
            two = len(self.pieces[li]) == 2
            for pi, (lo, hi) in enumerate(self.pieces[li]):
                if not np.any(piece == pi):
                    continue
                kinds = ((OUTER_LO, HOLE_LO) if pi == 0 else (HOLE_HI, OUTER_HI)) if two else (OUTER_LO, OUTER_HI)
                ends.append(_End(li, pi, kinds[0], +1, lo))
                ends.append(_End(li, pi, kinds[1], -1, hi))
        return ends

    def _push_many(self, items: list[tuple[_End, np.ndarray, float]], max_step: float = 0.05):
        """Pushes each (end, q, s) start toward its end's bound; returns the pushed (Q, s)."""
        if not items:
            return np.zeros((0, self.spec.arm.dof)), np.zeros(0)
        li = np.array([e.line for e, _, _ in items])
        Q = np.array([q for _, q, _ in items])
        s = np.array([v for _, _, v in items])
        direction = np.array([-e.sign for e, _, _ in items], dtype=float)
        bound = np.array([e.bound for e, _, _ in items])
        return push(self.spec, Q, s, self.yaw, self.D[li], self.Z[li], direction, bound, max_step_m=max_step)

    def _improve(self, end: _End, q: np.ndarray, s: float) -> bool:
        """Offers a feasible point (q, s) as this end's new best; returns True if it was taken."""
        if end.q is None or end.sign * s < end.sign * end.s - 1e-10:
            end.q, end.s = q, s
            end.certified = self.certifiable and abs(s - end.bound) <= CERTIFY_TOL_M
            end.kkt = False
            return True
        return False

    def _solve_end(self, end: _End) -> None:
        """IPOPT from the end's current point; keeps the answer if it is better."""
        if end.certified or end.kkt:
            return
        lo, hi = self.pieces[end.line][end.piece]
        result = self.solver.extremise(end.q, self.yaw, self.D[end.line], self.Z[end.line], end.sign, lo, hi)
        self.stats.ipopt_solves += 1
        self.stats.ipopt_iterations += result.iterations
        if not result.ok:
            self.stats.ipopt_failures += 1
            return
        self._improve(end, result.q, result.s_m)
        # The end is an IPOPT optimum if IPOPT ended there (or confirmed where it stood).
        end.kkt = abs(result.s_m - end.s) <= 1e-9

    def _turned_previous_ends(self, ends: list[_End]) -> dict[int, tuple[np.ndarray, float]]:
        """For each end (by index) the previous yaw's end of the same node and kind, turned by
        the base joint and verified on this line, if that end was an IPOPT optimum there and
        the base joint is clear of its limits (then it is one here as well: the two problems
        differ by that joint's bounds only)."""
        prev = self.previous
        if prev is None or self.base_turn_sign is None:
            return {}
        turn = self.base_turn_sign * (self.yaw - prev.yaw)
        rows, Q = [], []
        for i, end in enumerate(ends):
            record = prev.end_records.get((int(self.node_of_line[end.line]), end.kind))
            if record is None or not record[2]:
                continue
            q = record[1].copy()
            q[0] += turn
            if not self.spec.lower_rad[0] + 1e-6 < q[0] < self.spec.upper_rad[0] - 1e-6:
                continue
            rows.append(i)
            Q.append(q)
        if not rows:
            return {}
        li = np.array([ends[i].line for i in rows])
        Qp, s, ok = project(self.spec, np.array(Q), self.yaw, self.D[li], self.Z[li], iterations=2)
        out = {}
        for i, q0, q, v, good in zip(rows, Q, Qp, s, ok):
            lo, hi = self.pieces[ends[i].line][ends[i].piece]
            if good and np.max(np.abs(q - q0)) <= 1e-9 and lo <= v <= hi:
                out[i] = (q, float(v))
        return out

    def _ends(self) -> list[_End]:
        ends = self._make_ends()
        turned = self._turned_previous_ends(ends)
        # First the most extreme point of each end (and the turned optimum), pushed; where that
        # does not reach the ring, the next candidates: the most extreme points on other
        # branches (joint-space distance above 0.5 rad from those already taken).
        candidates = []
        for i, end in enumerate(ends):
            s = self.points_s[end.line]
            idx = np.flatnonzero(self._piece_of(end.line, s) == end.piece)
            order = idx[np.argsort(end.sign * s[idx], kind="stable")]
            Qs = self.points_q[end.line]
            picked = [order[0]]
            for k in order[1:]:
                if len(picked) >= self.params.end_candidates:
                    break
                if np.min(np.max(np.abs(Qs[picked] - Qs[k]), axis=1)) > 0.5:
                    picked.append(k)
            candidates.append([(Qs[k], float(s[k])) for k in picked])
        for round_ in (0, 1):
            items = []
            for i, end in enumerate(ends):
                if round_ == 0:
                    items.append((end,) + candidates[i][0])
                    if i in turned:
                        items.append((end,) + turned[i])
                elif not end.certified:
                    items += [(end,) + c for c in candidates[i][1:]]
            Q, s = self._push_many(items)
            for (end, _, _), q, v in zip(items, Q, s):
                self._improve(end, q, float(v))
        for i, (q, v) in turned.items():
            end = ends[i]
            if not end.certified and abs(end.s - v) <= 1e-9:
                end.kkt = True  # nothing got further than the turned optimum
        self.stats.ends = len(ends)
        self.stats.ends_turned_optima = sum(1 for e in ends if e.kkt)
        for count, end in enumerate(ends):
            self._solve_end(end)
            if count % 64 == 0:
                self.progress("ends", count / max(len(ends), 1))
        return ends

    # ---- stage 4: consensus --------------------------------------------------------------------

    def _consensus(self, ends: list[_End]) -> None:
        by_key = {(e.line, e.kind): e for e in ends}
        dirty = set(range(len(ends)))
        index = {id(e): i for i, e in enumerate(ends)}
        for _ in range(self.params.consensus_rounds):
            if not dirty:
                break
            items = []
            for i in sorted(dirty):
                end = ends[i]
                if end.certified:
                    continue
                for nb in self._neighbours(end.line, diagonal=True):
                    other = by_key.get((nb, end.kind))
                    if other is not None and other.q is not None:
                        items.append((end, other.q))
            dirty = set()
            if not items:
                break
            li = np.array([e.line for e, _ in items])
            Qp, s, ok = project(self.spec, np.array([q for _, q in items]), self.yaw, self.D[li], self.Z[li], iterations=8)
            in_piece = np.array([self.pieces[e.line][e.piece][0] - 1e-12 <= v <= self.pieces[e.line][e.piece][1] + 1e-12
                                 for (e, _), v in zip(items, s)])
            ok &= in_piece
            pushed_items = [(e, q, float(v)) for (e, _), q, v, o in zip(items, Qp, s, ok) if o]
            Q2, s2 = self._push_many(pushed_items)
            better: dict[int, tuple[np.ndarray, float]] = {}
            for (end, _, _), q, v in zip(pushed_items, Q2, s2):
                if end.sign * v < end.sign * end.s - 1e-7:
                    i = index[id(end)]
                    if i not in better or end.sign * v < end.sign * better[i][1]:
                        better[i] = (q, float(v))
            for i, (q, v) in sorted(better.items()):
                end = ends[i]
                self._improve(end, q, v)
                self._solve_end(end)
                self.stats.consensus_improvements += 1
                for nb in self._neighbours(end.line, diagonal=True):
                    other = by_key.get((nb, end.kind))
                    if other is not None:
                        dirty.add(index[id(other)])

    # ---- stage 5: gaps -------------------------------------------------------------------------

    def _holes(self, spans) -> list[tuple]:
        """(line, piece, s_left, q_left, s_right, q_right) for every pair of consecutive known
        points of an interval (its ends included) further apart than the probe spacing."""
        h = self.params.probe_spacing_m
        holes = []
        for (li, pi), (lo_end, hi_end) in sorted(spans.items()):
            a, b = lo_end.s, hi_end.s
            s = self.points_s[li]
            inside = (s > a) & (s < b)
            s_k = np.concatenate([[a], s[inside], [b]])
            Q_k = np.concatenate([lo_end.q[None], self.points_q[li][inside], hi_end.q[None]])
            order = np.argsort(s_k, kind="stable")
            s_k, Q_k = s_k[order], Q_k[order]
            for w in np.flatnonzero(np.diff(s_k) > h):
                holes.append((li, pi, float(s_k[w]), Q_k[w], float(s_k[w + 1]), Q_k[w + 1]))
        return holes

    def _probe_holes(self, holes: list[tuple], spacing_m: float | None = None):
        """Probes at spacing <= spacing_m (default: the probe spacing h) inside each hole:
        projected from the nearer side's point, then from the other side's, then (still
        failing) from random starts. Adds every feasible probe to its line's points.
        Returns (hole index, s, ok) of all probes."""
        h = self.params.probe_spacing_m if spacing_m is None else spacing_m
        p_hole, p_s, p_near, p_far = [], [], [], []
        for m, (li, pi, sL, qL, sR, qR) in enumerate(holes):
            count = int(math.ceil((sR - sL) / h))
            for u in range(1, count):
                sigma = sL + (sR - sL) * u / count
                near_left = sigma - sL <= sR - sigma
                p_hole.append(m)
                p_s.append(sigma)
                p_near.append(qL if near_left else qR)
                p_far.append(qR if near_left else qL)
        p_hole = np.array(p_hole, dtype=int)
        p_s = np.array(p_s)
        if p_s.size == 0:
            return p_hole, p_s, np.zeros(0, dtype=bool)
        p_li = np.array([holes[m][0] for m in p_hole], dtype=int)
        Qp, _, ok = project(self.spec, np.array(p_near), self.yaw, self.D[p_li], self.Z[p_li], s_target_m=p_s, iterations=10)
        retry = np.flatnonzero(~ok)
        if retry.size:
            Qr, _, ok_r = project(self.spec, np.array(p_far)[retry], self.yaw, self.D[p_li[retry]], self.Z[p_li[retry]],
                                  s_target_m=p_s[retry], iterations=14)
            ok[retry] = ok_r
            Qp[retry[ok_r]] = Qr[ok_r]
        retry = np.flatnonzero(~ok)
        if retry.size:
            # The neighbouring lines' known points nearest in s: the same branch of the arm
            # is usually there one line over.
            rows, starts = [], []
            for r in retry:
                li = int(p_li[r])
                for nb in self._neighbours(li, diagonal=True):
                    s_nb = self.points_s[nb]
                    if s_nb.size:
                        rows.append(r)
                        starts.append(self.points_q[nb][int(np.argmin(np.abs(s_nb - p_s[r])))])
            if rows:
                rows = np.array(rows, dtype=int)
                Qr, _, ok_r = project(self.spec, np.array(starts), self.yaw, self.D[p_li[rows]], self.Z[p_li[rows]],
                                      s_target_m=p_s[rows], iterations=14)
                for row, good in zip(np.flatnonzero(ok_r), rows[ok_r]):
                    if not ok[good]:
                        ok[good] = True
                        Qp[good] = Qr[row]
        retry = np.flatnonzero(~ok)
        if retry.size:
            # Only the outermost failed probes of each hole: a gap is found from its edges
            # inward (the next look marches on from any new point); a reachable island deep
            # inside a gap may be given up, which only loses workspace.
            edge = []
            for m in np.unique(p_hole[retry]):
                bad = retry[p_hole[retry] == m]
                edge += [int(bad[0]), int(bad[-1])]
            retry = np.unique(np.array(edge, dtype=int))
        if retry.size:
            # Configurations at joint limits (thin feasible sets) are often out of the reach of
            # a local walk from the neighbours; random starts find them.
            k = self.params.gap_random_starts
            self.stats.probes_random += int(retry.size)
            rows = np.repeat(retry, k)
            Q0 = self.rng.uniform(self.spec.lower_rad, self.spec.upper_rad, (rows.size, self.spec.arm.dof))
            Qr, _, ok_r = project(self.spec, Q0, self.yaw, self.D[p_li[rows]], self.Z[p_li[rows]], s_target_m=p_s[rows],
                                  iterations=16)
            first = {}
            for row, good in zip(np.flatnonzero(ok_r), rows[ok_r]):
                first.setdefault(int(good), int(row))
            for good, row in first.items():
                ok[good] = True
                Qp[good] = Qr[row]
        self.stats.probes += int(p_s.size)
        self._add_points(p_li, p_s, Qp, ok)
        return p_hole, p_s, ok

    def _gaps(self, ends: list[_End], depth: int = 0) -> dict[tuple[int, int], list[tuple[float, float]]]:
        """Per (line, piece): the interval(s) after splitting at confirmed gaps.

        Coverage is certified at the probe spacing h: every hole in the known points gets
        probes (see _probe_holes); feasible probes become known points and the holes are
        looked at again, until only probes that fail from the neighbours and from random
        starts remain. Each run of those is a gap: both sides march toward it in steps of
        h / 4 and IPOPT takes each side to its local end."""
        h = self.params.probe_spacing_m
        spans: dict[tuple[int, int], tuple[_End, _End]] = {}
        for end in ends:
            key = (end.line, end.piece)
            lo_end, hi_end = spans.get(key, (None, None))
            if end.sign > 0:
                lo_end = end
            else:
                hi_end = end
            spans[key] = (lo_end, hi_end)
        result = {key: [(lo_end.s, hi_end.s)] for key, (lo_end, hi_end) in spans.items()}
        failed_runs = []  # (line, piece, sL, qL, sR, qR) around probes nothing could reach
        for _ in range(4):
            holes = self._holes(spans)
            self.stats.holes_marched += len(holes)
            if not holes:
                break
            p_hole, p_s, ok = self._probe_holes(holes)
            if np.all(ok):
                continue  # the new points leave no hole wider than h after the next look
            # Holes with a failed probe but also new successes: look again next round.
            failed_runs = []
            again = False
            for m in np.unique(p_hole[~ok]):
                idx = np.flatnonzero(p_hole == m)
                if np.any(ok[idx]):
                    again = True
                    continue
                li, pi, sL, qL, sR, qR = holes[int(m)]
                failed_runs.append((li, pi, sL, qL, sR, qR))
            if not again:
                break
        if not failed_runs:
            return result
        n_h = len(failed_runs)
        self.stats.gap_candidates = n_h
        li = np.array([c[0] for c in failed_runs], dtype=int)
        sL = np.array([c[2] for c in failed_runs])
        sR = np.array([c[4] for c in failed_runs])
        both_li = np.concatenate([li, li])
        Q_all, s_all = push(
            self.spec, np.concatenate([np.array([c[3] for c in failed_runs]), np.array([c[5] for c in failed_runs])]),
            np.concatenate([sL, sR]), self.yaw, self.D[both_li], self.Z[both_li],
            np.concatenate([np.ones(n_h), -np.ones(n_h)]), np.concatenate([sR, sL]),
            max_step_m=h / 4, first_step_m=h / 4,
        )
        reachL, reachR = s_all[:n_h], s_all[n_h:]
        qL, qR = Q_all[:n_h], Q_all[n_h:]
        splits: dict[tuple[int, int], list[tuple[float, float]]] = {}
        verify = []
        for m, (line, piece, *_rest) in enumerate(failed_runs):
            if reachL[m] >= reachR[m] - h / 4:
                continue  # the marches met: covered at spacing h / 4
            # IPOPT takes each side to its local end (at most the middle). If both reach the
            # middle there is no gap; else the gap is what neither side reaches.
            mid = 0.5 * (reachL[m] + reachR[m])
            D, Z = self.D[line], self.Z[line]
            left = self.solver.extremise(qL[m], self.yaw, D, Z, -1, -math.inf, mid)
            right = self.solver.extremise(qR[m], self.yaw, D, Z, +1, mid, math.inf)
            self.stats.ipopt_solves += 2
            self.stats.ipopt_iterations += left.iterations + right.iterations
            gap_lo = max(reachL[m], left.s_m) if left.ok else reachL[m]
            gap_hi = min(reachR[m], right.s_m) if right.ok else reachR[m]
            if gap_hi - gap_lo < self.params.min_gap_m:
                continue
            splits.setdefault((line, piece), []).append((gap_lo, gap_hi))
            verify.append((line, piece, gap_lo, qL[m], gap_hi, qR[m]))
        # A gap is only as good as the probes that failed inside it: the first look may have
        # put a single probe where the reachable set is pinched, beside a sliver of another
        # branch of the arm. Probe every gap again at h / 4 before it is stored; if anything
        # is reached, the new points split the gap and the whole look runs again.
        if verify and depth < 2:
            _, _, ok_v = self._probe_holes(verify, spacing_m=h / 4)
            if np.any(ok_v):
                self.stats.gaps_reopened += int(np.sum(ok_v))
                return self._gaps(ends, depth + 1)
        self.stats.gaps += sum(len(g) for g in splits.values())
        for key, gaps in splits.items():
            a, b = result[key][0]
            pieces = []
            cursor = a
            for g_lo, g_hi in sorted(gaps):
                if g_lo > cursor:
                    pieces.append((cursor, g_lo))
                cursor = max(cursor, g_hi)
            if b >= cursor:
                pieces.append((cursor, b))
            result[key] = pieces
        return result

    # ---- all ------------------------------------------------------------------------------------

    def run(self) -> list[np.ndarray]:
        clock = time.perf_counter
        t0 = clock()
        self._seed()
        t1 = clock()
        self.progress("seeds", 1.0)
        ends = self._ends()
        t2 = clock()
        self._consensus(ends)
        t3 = clock()
        self.progress("consensus", 1.0)
        spans = self._gaps(ends)
        t4 = clock()
        # Keep the ends among the points, and as records: the next yaw sample starts from them.
        self.end_records = {}
        for end in ends:
            self._merge(end.line, np.array([end.s]), end.q[None, :])
            self.end_records[(int(self.node_of_line[end.line]), end.kind)] = (end.s, end.q, end.kkt)
        self.previous = None  # the chain holds one builder back at most
        self.stats.seconds = {"seeds": t1 - t0, "ends": t2 - t1, "consensus": t3 - t2, "gaps": t4 - t3}
        self.stats.ends_certified_by_ring = sum(1 for e in ends if e.certified)
        out = [np.zeros((0, 2)) for _ in range(len(self.d_nodes) * self.nz)]
        feasible = set()
        for (li, pi), intervals in sorted(spans.items()):
            node = int(self.node_of_line[li])
            out[node] = np.concatenate([out[node], np.array(intervals, dtype=float).reshape(-1, 2)])
            feasible.add(li)
        self.stats.feasible_lines = len(feasible)
        for node, iv in enumerate(out):
            if iv.shape[0] > 1:
                iv = iv[np.argsort(iv[:, 0], kind="stable")]
                out[node] = _merge_sorted(iv)
        return out


def _merge_sorted(iv: np.ndarray) -> np.ndarray:
    merged = [list(iv[0])]
    for lo, hi in iv[1:]:
        if lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return np.array(merged, dtype=float)
