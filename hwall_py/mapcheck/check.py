"""`hwall map check`: verify a reachability map independently of the builder (docs/map_check.md).

For every orientation sample g_i of the map, with an oracle (numerical IK by default,
oracle.py):

- precision: random points of the orientation's box (d and z over the grid's node range, s over
  the orientation's intervals +- s_pad_m); of those the runtime's conservative lookup
  (ReachabilityMap, the map's lookup margin) claims reachable, the share the oracle reaches.
- map_recall: random points on stored node lines (d, z at grid nodes, s random); of those the
  oracle reaches, the share inside the node's stored intervals. This measures the builder.
- map_recall_lookup: as map_recall but through the lookup at the precision points: the price of
  conservativeness (informational). Through the runtime's rule (LookupRule.INTERPOLATED), with
  map_recall_lookup_four_corner, the four-corner rule's, on the same points as the baseline.
- boundary error: on randomly chosen node lines, every stored interval end against the oracle's
  boundary, found by bracketing and bisection along s to `tolerance_m`.
- spikes: interval ends more than spike_threshold_m from the nearest corresponding end of
  their neighbours (along z and d) AND from the oracle's boundary; and holes: stretches that
  both neighbours along an axis hold, that the node does not, and that the oracle reaches.

Each orientation is an independent task (run in parallel worker processes), with its own
random streams derived from (seed, i): the result is the same for any number of jobs.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import math
import multiprocessing
import os
import time
from typing import Any

import numpy as np

from hwall_py.maps.mapfile import MapContents, merge_intervals, read_map
from hwall_py.mapcheck.ik import IkOptions, wall_axes
from hwall_py.mapcheck.oracle import BallOracle, IkOracleSpec

# The targets of the map builder issue; check exits non-zero if one is missed.
TARGETS = {
    "map_precision": (">=", 0.999),
    "map_recall": (">=", 0.99),
    "map_boundary_p50_mm": ("<=", 2.0),
    "map_boundary_p99_mm": ("<=", 5.0),
    "spikes": ("<=", 0),
    "map_claims_collision_free": (">=", 0.999),  # only where measured (an IK oracle with a collision model)
}

# Keys a map's `build` settings may use for the keep-behind-the-wall margin (metres); the
# first one present wins. None / false / absent: no such constraint.
BEHIND_WALL_KEYS = ("behind_wall_margin_m", "keep_behind_wall_margin_m", "wall_margin_m")


@dataclasses.dataclass(frozen=True)
class CheckSettings:
    samples: int = 2000  # random points per orientation for precision (and as many on node lines)
    boundary_lines: int = 32  # node lines per orientation whose interval ends are bisected
    seed: int = 0
    tolerance_m: float = 1e-4  # bisection bracket width
    first_probe_m: float = 2e-3  # the first bracket around a stored end: this inside, 3/4 of it outside
    max_search_m: float = 0.30  # farthest an oracle boundary is looked for from a stored end
    spike_threshold_m: float = 0.020
    s_pad_m: float = 0.10
    lookup_margin_m: float | None = None  # None: the map's lookup_margin_m
    jobs: int = 1
    orientations: tuple[int, ...] | None = None  # yaw sample indices to check (None: all)

    def validate(self) -> None:
        problems = []
        if int(self.samples) < 1:
            problems.append(f"samples = {self.samples} must be >= 1")
        if int(self.boundary_lines) < 0:
            problems.append(f"boundary_lines = {self.boundary_lines} must be >= 0")
        for name in ("tolerance_m", "first_probe_m", "max_search_m", "spike_threshold_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                problems.append(f"{name} = {value!r} must be finite and > 0")
        if not (math.isfinite(self.s_pad_m) and self.s_pad_m >= 0):
            problems.append(f"s_pad_m = {self.s_pad_m!r} must be finite and >= 0")
        if self.lookup_margin_m is not None and not (math.isfinite(self.lookup_margin_m) and self.lookup_margin_m >= 0):
            problems.append(f"lookup_margin_m = {self.lookup_margin_m!r} must be finite and >= 0")
        if int(self.jobs) < 1:
            problems.append(f"jobs = {self.jobs} must be >= 1")
        if problems:
            raise ValueError("bad check settings: " + "; ".join(problems))


# ---- map access helpers ---------------------------------------------------------------------


def node_line_points(yaw_rad: float, d_m: Any, s_m: Any, z_m: Any) -> np.ndarray:
    """Panel centres p = d n + s t + z e_z (N, 3) for one yaw."""
    n, t = wall_axes(yaw_rad)
    d, s, z = (np.asarray(v, dtype=np.float64).reshape(-1) for v in np.broadcast_arrays(d_m, s_m, z_m))
    p = d[:, None] * n[0] + s[:, None] * t[0]
    p[:, 2] += z
    return p


def node_contains(contents: MapContents, node: np.ndarray, s_m: np.ndarray) -> np.ndarray:
    """bool (N,): is s_m[q] inside one of node[q]'s stored intervals (exactly, no margin)?"""
    node_begin = np.asarray(contents.node_begin, dtype=np.int64)
    iv = np.asarray(contents.intervals_m, dtype=np.float64).reshape(-1, 2)
    begin = node_begin[node]
    count = node_begin[node + 1] - begin
    inside = np.zeros(len(node), dtype=bool)
    for m in range(int(count.max(initial=0))):
        has = m < count
        row = np.where(has, begin + m, 0)
        inside |= has & (iv[row, 0] <= s_m) & (s_m <= iv[row, 1])
    return inside


def _node_intervals(contents: MapContents, i: int, j: int, k: int) -> np.ndarray:
    n = (i * contents.d_grid.count + j) * contents.z_grid.count + k
    b, e = int(contents.node_begin[n]), int(contents.node_begin[n + 1])
    return np.asarray(contents.intervals_m[b:e], dtype=np.float64).reshape(-1, 2)


def orientation_s_range(contents: MapContents, i: int, pad_m: float) -> tuple[float, float]:
    nd, nz = contents.d_grid.count, contents.z_grid.count
    first = i * nd * nz
    b, e = int(contents.node_begin[first]), int(contents.node_begin[first + nd * nz])
    iv = np.asarray(contents.intervals_m[b:e], dtype=np.float64).reshape(-1, 2)
    if len(iv) == 0:
        return -1.5, 1.5
    return float(iv[:, 0].min()) - pad_m, float(iv[:, 1].max()) + pad_m


# ---- boundary search --------------------------------------------------------------------


@dataclasses.dataclass
class BoundaryResult:
    boundary_s_m: np.ndarray  # the oracle's boundary nearest each stored end (NaN if not found)
    error_m: np.ndarray  # |boundary - stored end|; a lower bound where status != "ok"
    status: np.ndarray  # "ok", "nothing_inside" (no reachable point up to s_limit), "beyond" (reachable to max_search)
    q_inside: np.ndarray | None  # configuration at the last inner point (for warm starts)


def find_boundaries(oracle, yaw_rad: float, d_m: np.ndarray, z_m: np.ndarray, s_end_m: np.ndarray,
                    direction: np.ndarray, s_limit_m: np.ndarray, tolerance_m: float = 1e-4,
                    first_probe_m: float = 2e-3, max_search_m: float = 0.30) -> BoundaryResult:
    """The oracle's reachable/unreachable transition along s near each stored interval end.

    End e lies on the line (d_m[e], z_m[e]); direction[e] = +1 for an upper end (reachable
    below it, not above), -1 for a lower end. The search brackets the transition starting at
    first_probe_m inside s_end and 0.75 first_probe_m outside, widens the bracket outward (doubling) while the outer point is
    reachable, inward (never past s_limit_m[e], e.g. the interval's middle) while the inner one
    is not, then bisects to tolerance_m, warm-starting each query from the last inner solution.
    All ends advance together: one batched oracle call per step."""
    s_end = np.asarray(s_end_m, dtype=np.float64).reshape(-1)
    E = len(s_end)
    d = np.broadcast_to(np.asarray(d_m, dtype=np.float64), (E,))
    z = np.broadcast_to(np.asarray(z_m, dtype=np.float64), (E,))
    sign = np.broadcast_to(np.asarray(direction, dtype=np.float64), (E,))
    limit = np.broadcast_to(np.asarray(s_limit_m, dtype=np.float64), (E,))
    nq = int(getattr(oracle, "nq", 0) or 0)
    q_in = np.full((E, nq), np.nan) if nq else None

    def ask(idx: np.ndarray, s: np.ndarray):
        if idx.size == 0:
            return np.zeros(0, dtype=bool), None
        seeds = q_in[idx] if q_in is not None else None
        reached, q = oracle.query(yaw_rad, node_line_points(yaw_rad, d[idx], s, z[idx]), seeds=seeds)
        return np.asarray(reached, dtype=bool), q

    # u: distance from the stored end inward (along -sign); the search stays within u_max
    u_max = np.maximum((s_end - limit) * sign, 0.0)
    u = np.minimum(first_probe_m, u_max)
    everything = np.arange(E)
    # asymmetric, so that an exact stored end does not sit on a bisection midpoint
    s_in, s_out = s_end - sign * u, s_end + sign * 0.75 * first_probe_m
    r_in, q1 = ask(everything, s_in)
    r_out, q2 = ask(everything, s_out)
    # a: the outermost known reachable s; b: the innermost known unreachable s beyond it
    a = np.where(r_out, s_out, np.where(r_in, s_in, np.nan))
    b = np.where(r_out, np.nan, np.where(r_in, s_out, s_in))
    if q_in is not None:
        q_in[r_in] = q1[r_in]
        q_in[r_out] = q2[r_out]
    status = np.full(E, "ok", dtype=object)

    # widen outward while the outer point is reachable (the map is too narrow there)
    step = np.full(E, 2.0 * first_probe_m)
    while True:
        grow = np.flatnonzero(np.isnan(b) & (status == "ok"))
        if grow.size == 0:
            break
        s = a[grow] + sign[grow] * step[grow]
        beyond = np.abs(s - s_end[grow]) > max_search_m
        status[grow[beyond]] = "beyond"
        grow, s = grow[~beyond], s[~beyond]
        r, q = ask(grow, s)
        a[grow[r]] = s[r]
        if q_in is not None and r.any():
            q_in[grow[r]] = q[r]
        b[grow[~r]] = s[~r]
        step[grow] *= 2.0

    # widen inward while the inner point is unreachable (the map is too wide there)
    step = np.full(E, 2.0 * first_probe_m)
    while True:
        shrink = np.flatnonzero(np.isnan(a) & (status == "ok"))
        if shrink.size == 0:
            break
        done = u[shrink] >= u_max[shrink]
        status[shrink[done]] = "nothing_inside"
        shrink = shrink[~done]
        u[shrink] = np.minimum(u[shrink] + step[shrink], u_max[shrink])
        s = s_end[shrink] - sign[shrink] * u[shrink]
        r, q = ask(shrink, s)
        a[shrink[r]] = s[r]
        if q_in is not None and r.any():
            q_in[shrink[r]] = q[r]
        b[shrink[~r]] = s[~r]
        step[shrink] *= 2.0

    # bisect
    while True:
        live = np.flatnonzero((status == "ok") & (np.abs(b - a) > tolerance_m))
        if live.size == 0:
            break
        m = 0.5 * (a[live] + b[live])
        r, q = ask(live, m)
        a[live[r]] = m[r]
        if q_in is not None and r.any():
            q_in[live[r]] = q[r]
        b[live[~r]] = m[~r]

    boundary = np.where(status == "ok", 0.5 * (a + b), np.nan)
    error = np.abs(boundary - s_end)
    error = np.where(status == "beyond", max_search_m, error)
    error = np.where(status == "nothing_inside", u_max, error)
    return BoundaryResult(boundary, error, status, q_in)


# ---- spikes ---------------------------------------------------------------------------------


def _matching_end(neighbour: np.ndarray, lo: float, hi: float, end: int) -> float | None:
    """The neighbour's end (0 lo, 1 hi) of its interval that overlaps [lo, hi] most (or is
    nearest to it)."""
    if len(neighbour) == 0:
        return None
    overlap = np.minimum(neighbour[:, 1], hi) - np.maximum(neighbour[:, 0], lo)
    return float(neighbour[int(np.argmax(overlap)), end])


def spike_candidates(contents: MapContents, i: int, threshold_m: float) -> list[dict]:
    """Interval ends of orientation i farther than threshold_m from the corresponding end of
    every neighbour along z and d (isolated nodes included), and holes: stretches longer than
    2 threshold_m that both neighbours along z (or along d) hold and the node does not."""
    nd, nz = contents.d_grid.count, contents.z_grid.count
    nodes = [[_node_intervals(contents, i, j, k) for k in range(nz)] for j in range(nd)]
    out = []
    for j in range(nd):
        for k in range(nz):
            here = nodes[j][k]
            neighbours = [nodes[jj][kk] for jj, kk in ((j - 1, k), (j + 1, k), (j, k - 1), (j, k + 1))
                          if 0 <= jj < nd and 0 <= kk < nz]
            for m, (lo, hi) in enumerate(here):
                for end, value in ((0, lo), (1, hi)):
                    others = [_matching_end(nb, lo, hi, end) for nb in neighbours]
                    others = [v for v in others if v is not None]
                    deviation = min((abs(value - v) for v in others), default=math.inf)
                    if deviation > threshold_m:
                        out.append({"kind": "end", "j": j, "k": k, "interval": m, "end": "lo" if end == 0 else "hi",
                                    "s_m": float(value), "other_end_m": float(hi if end == 0 else lo),
                                    "neighbour_deviation_m": deviation})
            for pair in (((j, k - 1), (j, k + 1)), ((j - 1, k), (j + 1, k))):
                if not all(0 <= jj < nd and 0 <= kk < nz for jj, kk in pair):
                    continue
                covered = _intersect(nodes[pair[0][0]][pair[0][1]], nodes[pair[1][0]][pair[1][1]])
                for lo, hi in _subtract(covered, here):
                    # a gap at the outside of the node's outermost interval is an end's
                    # business (above); a hole is a node without intervals or a gap between two
                    inner = len(here) == 0 or (np.any(np.isclose(here[:, 1], lo, rtol=0, atol=1e-12)) and
                                               np.any(np.isclose(here[:, 0], hi, rtol=0, atol=1e-12)))
                    if inner and hi - lo > 2.0 * threshold_m:
                        out.append({"kind": "hole", "j": j, "k": k, "s_lo_m": float(lo), "s_hi_m": float(hi),
                                    "neighbour_deviation_m": float(hi - lo)})
    # one hole entry per node and stretch even if both axes find it (overlapping stretches merge)
    ends = [c for c in out if c["kind"] == "end"]
    holes: dict = {}
    for c in out:
        if c["kind"] == "hole":
            holes.setdefault((c["j"], c["k"]), []).append((c["s_lo_m"], c["s_hi_m"]))
    for (j, k), pieces in sorted(holes.items()):
        for lo, hi in merge_intervals(pieces):
            ends.append({"kind": "hole", "j": j, "k": k, "s_lo_m": float(lo), "s_hi_m": float(hi),
                         "neighbour_deviation_m": float(hi - lo)})
    return ends


def _intersect(a: np.ndarray, b: np.ndarray) -> list[tuple[float, float]]:
    out = []
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            lo, hi = max(lo1, lo2), min(hi1, hi2)
            if lo < hi:
                out.append((lo, hi))
    return sorted(out)


def _subtract(pieces: list[tuple[float, float]], intervals: np.ndarray) -> list[tuple[float, float]]:
    out = []
    for lo, hi in pieces:
        parts = [(lo, hi)]
        for a, b in intervals:
            nxt = []
            for x, y in parts:
                if b <= x or a >= y:
                    nxt.append((x, y))
                    continue
                if a > x:
                    nxt.append((x, a))
                if b < y:
                    nxt.append((b, y))
            parts = nxt
        out += parts
    return out


# ---- one orientation ------------------------------------------------------------------------


@dataclasses.dataclass
class OrientationReport:
    index: int
    yaw_rad: float
    samples: int
    claimed: int  # lookup says reachable
    claimed_reached: int  # ... and the oracle reaches it
    reached: int  # oracle reaches (precision points)
    node_samples: int
    node_reached: int  # oracle reaches (node-line points)
    node_reached_claimed: int  # ... and inside the node's intervals
    node_claimed: int
    boundary_errors_m: list
    boundary_not_found: int
    spikes: list
    spike_candidates: int
    refuted: list  # a few claimed points the oracle does not reach (for the report)
    missed: list  # a few node-line points reached but not stored
    oracle_queries: int
    oracle_seconds: float
    seconds: float
    claimed_reached_map: int = 0  # claimed and reached in the map's own sense (for recall_lookup)
    claimed_reached_map_four_corner: int = 0  # the same through the four-corner rule (the baseline)
    claimed_four_corner: int = 0
    claimed_reached_four_corner: int = 0
    # A refined map (format version 2): the same points through the map without its refinement
    # section (the before of `hwall map refine`, on the same points); -1 if not refined.
    claimed_unrefined: int = -1
    claimed_reached_unrefined: int = -1
    claimed_reached_map_unrefined: int = -1
    claims_checked: int = 0  # claimed points checked for a collision-free configuration
    claims_free: int = 0
    blocked: list = dataclasses.field(default_factory=list)  # every blocked claim: where, and what touched

    @property
    def precision(self) -> float:
        return self.claimed_reached / self.claimed if self.claimed else math.nan

    @property
    def recall(self) -> float:
        return self.node_reached_claimed / self.node_reached if self.node_reached else math.nan

    @property
    def recall_lookup(self) -> float:
        return self.claimed_reached_map / self.reached if self.reached else math.nan

    @property
    def claims_collision_free(self) -> float:
        return self.claims_free / self.claims_checked if self.claims_checked else math.nan


def check_orientation(contents: MapContents, i: int, oracle, settings: CheckSettings) -> OrientationReport:
    from hwall_py.maps.reachability import ReachabilityMap

    start = time.perf_counter()
    q0, t0 = oracle.queries, oracle.seconds
    yaw = float(contents.yaw_samples_rad[i])
    dg, zg = contents.d_grid, contents.z_grid
    rng = np.random.default_rng([settings.seed, i, 7])
    oracle.reseed([settings.seed, i, 11])
    s_lo, s_hi = orientation_s_range(contents, i, settings.s_pad_m)
    lookup = ReachabilityMap.from_contents(contents, margin_m=settings.lookup_margin_m)
    four_corner = ReachabilityMap.from_contents(contents, margin_m=settings.lookup_margin_m, rule="four_corner")

    # precision and recall through the lookup: uniform points of the orientation's box
    N = int(settings.samples)
    d = rng.uniform(dg.node(0), dg.last(), N)
    z = rng.uniform(zg.node(0), zg.last(), N)
    s = rng.uniform(s_lo, s_hi, N)
    pts = node_line_points(yaw, d, s, z)
    claimed = lookup.reachable(yaw, pts)
    claimed_four = four_corner.reachable(yaw, pts)
    claimed_base = None
    if contents.refinement is not None:
        base = dataclasses.replace(contents)
        base.set_refinement(0, {})
        claimed_base = ReachabilityMap.from_contents(base, margin_m=settings.lookup_margin_m).reachable(yaw, pts)
    # precision against IK on the joint limits; recall_lookup against the map's own notion
    # (collision-free at its margin, if it was built so)
    kinematic = getattr(oracle, "query_kinematic", oracle.query)
    reached, _ = kinematic(yaw, pts)
    reached_map = reached if getattr(oracle, "map_collision", None) is None else oracle.query(yaw, pts)[0]
    claims_checked = claims_free = 0
    blocked = []
    if getattr(oracle, "claims_collision", None) is not None:
        idx = np.flatnonzero(claimed)
        free, _, colliding = oracle.query_collision_free(yaw, pts[idx])
        claims_checked, claims_free = int(idx.size), int(free.sum())
        for k in np.flatnonzero(~free):
            q = idx[k]
            blocked.append({"d_m": float(d[q]), "s_m": float(s[q]), "z_m": float(z[q]),
                            "p_base_m": [round(float(v), 4) for v in pts[q]],
                            "pairs": [list(p) for p in colliding[k]],
                            "ik_reached": bool(reached[q])})
    refuted_idx = np.flatnonzero(claimed & ~reached)
    refuted = [{"d_m": float(d[q]), "s_m": float(s[q]), "z_m": float(z[q])} for q in refuted_idx[:20]]

    # recall on the node lines: the builder's own answer
    j = rng.integers(0, dg.count, N)
    k = rng.integers(0, zg.count, N)
    s2 = rng.uniform(s_lo, s_hi, N)
    node = (i * dg.count + j) * zg.count + k
    stored = node_contains(contents, node, s2)
    reached2, _ = oracle.query(yaw, node_line_points(yaw, dg.origin_m + dg.spacing_m * j, s2, zg.origin_m + zg.spacing_m * k))
    missed_idx = np.flatnonzero(reached2 & ~stored)
    missed = [{"j": int(j[q]), "k": int(k[q]), "s_m": float(s2[q])} for q in missed_idx[:20]]

    # boundary error on random node lines with intervals
    lines = [(jj, kk) for jj in range(dg.count) for kk in range(zg.count) if len(_node_intervals(contents, i, jj, kk))]
    chosen = rng.permutation(len(lines))[: int(settings.boundary_lines)] if lines else []
    ends = []
    for q in chosen:
        jj, kk = lines[q]
        for lo, hi in _node_intervals(contents, i, jj, kk):
            mid = 0.5 * (lo + hi)
            ends.append((jj, kk, lo, -1.0, mid))
            ends.append((jj, kk, hi, +1.0, mid))
    errors: list = []
    not_found = 0
    if ends:
        e = np.array(ends)
        br = find_boundaries(oracle, yaw, dg.origin_m + dg.spacing_m * e[:, 0], zg.origin_m + zg.spacing_m * e[:, 1],
                             e[:, 2], e[:, 3], e[:, 4], settings.tolerance_m, settings.first_probe_m, settings.max_search_m)
        errors = br.error_m.tolist()
        not_found = int(np.sum(br.status != "ok"))

    # spikes: candidates from the neighbours, confirmed (or not) by the oracle
    candidates = spike_candidates(contents, i, settings.spike_threshold_m)
    spikes = []
    end_c = [c for c in candidates if c["kind"] == "end"]
    if end_c:
        sign = np.array([1.0 if c["end"] == "hi" else -1.0 for c in end_c])
        s_end = np.array([c["s_m"] for c in end_c])
        mid = 0.5 * (s_end + np.array([c["other_end_m"] for c in end_c]))
        dd = np.array([dg.node(c["j"]) for c in end_c])
        zz = np.array([zg.node(c["k"]) for c in end_c])
        # cheap first: reachable spike_threshold inside the end (not past the interval's middle)
        # and unreachable spike_threshold outside it put the oracle's boundary within the
        # threshold; only the others get a full boundary search
        inner = s_end - sign * np.minimum(settings.spike_threshold_m, np.abs(s_end - mid))
        outer = s_end + sign * settings.spike_threshold_m
        r_in, _ = oracle.query(yaw, node_line_points(yaw, dd, inner, zz))
        r_out, _ = oracle.query(yaw, node_line_points(yaw, dd, outer, zz))
        doubt = np.flatnonzero(~r_in | r_out)
        if doubt.size:
            br = find_boundaries(oracle, yaw, dd[doubt], zz[doubt], s_end[doubt], sign[doubt], mid[doubt],
                                 settings.tolerance_m, settings.first_probe_m, settings.max_search_m)
            for q, err, b, st in zip(doubt, br.error_m, br.boundary_s_m, br.status):
                if err > settings.spike_threshold_m:
                    spikes.append(_spike_record(contents, i, end_c[q], oracle_s=b, error=err, status=st))
    hole_c = [c for c in candidates if c["kind"] == "hole"]
    if hole_c:
        probe_s = np.array([[c["s_lo_m"] + f * (c["s_hi_m"] - c["s_lo_m"]) for f in (0.25, 0.5, 0.75)] for c in hole_c])
        dd = np.repeat([dg.node(c["j"]) for c in hole_c], 3)
        zz = np.repeat([zg.node(c["k"]) for c in hole_c], 3)
        r, _ = oracle.query(yaw, node_line_points(yaw, dd, probe_s.reshape(-1), zz))
        r = r.reshape(-1, 3)
        for c, hit, ps in zip(hole_c, r, probe_s):
            if hit.any():
                spikes.append(_spike_record(contents, i, c, oracle_s=float(ps[np.argmax(hit)]),
                                            error=c["s_hi_m"] - c["s_lo_m"], status="reached_inside_hole"))

    return OrientationReport(
        index=i, yaw_rad=yaw, samples=N, claimed=int(claimed.sum()), claimed_reached=int((claimed & reached).sum()),
        reached=int(reached_map.sum()), node_samples=N, node_reached=int(reached2.sum()),
        node_reached_claimed=int((reached2 & stored).sum()), node_claimed=int(stored.sum()),
        boundary_errors_m=errors, boundary_not_found=not_found, spikes=spikes, spike_candidates=len(candidates),
        refuted=refuted, missed=missed, oracle_queries=oracle.queries - q0, oracle_seconds=oracle.seconds - t0,
        seconds=time.perf_counter() - start, claims_checked=claims_checked, claims_free=claims_free, blocked=blocked,
        claimed_reached_map=int((claimed & reached_map).sum()),
        claimed_reached_map_four_corner=int((claimed_four & reached_map).sum()),
        claimed_four_corner=int(claimed_four.sum()), claimed_reached_four_corner=int((claimed_four & reached).sum()),
        **({} if claimed_base is None else {
            "claimed_unrefined": int(claimed_base.sum()),
            "claimed_reached_unrefined": int((claimed_base & reached).sum()),
            "claimed_reached_map_unrefined": int((claimed_base & reached_map).sum())}))


def _spike_record(contents, i, c, oracle_s, error, status) -> dict:
    rec = {
        "orientation": i,
        "yaw_deg": round(math.degrees(float(contents.yaw_samples_rad[i])), 9),
        "j": c["j"], "k": c["k"],
        "d_m": contents.d_grid.node(c["j"]), "z_m": contents.z_grid.node(c["k"]),
        "kind": c["kind"],
        "error_mm": float(error) * 1e3,
        "neighbour_deviation_mm": float(c["neighbour_deviation_m"]) * 1e3,
        "oracle_s_m": None if oracle_s is None or not np.isfinite(oracle_s) else float(oracle_s),
        "oracle_status": str(status),
    }
    if c["kind"] == "end":
        rec["end"] = c["end"]
        rec["map_s_m"] = c["s_m"]
    else:
        rec["map_gap_m"] = [c["s_lo_m"], c["s_hi_m"]]
    return rec


# ---- the whole map --------------------------------------------------------------------------


@dataclasses.dataclass
class CheckReport:
    map_path: str | None
    oracle: str
    settings: CheckSettings
    orientations: list  # OrientationReport, in index order
    seconds: float

    def figures(self) -> dict:
        o = self.orientations
        claimed = sum(r.claimed for r in o)
        claimed_reached = sum(r.claimed_reached for r in o)
        reached = sum(r.reached for r in o)
        claimed_reached_map = sum(r.claimed_reached_map for r in o)
        checked = sum(r.claims_checked for r in o)
        node_reached = sum(r.node_reached for r in o)
        node_hit = sum(r.node_reached_claimed for r in o)
        errors = np.array([e for r in o for e in r.boundary_errors_m], dtype=np.float64)
        queries = sum(r.oracle_queries for r in o)
        seconds = sum(r.oracle_seconds for r in o)
        refined = {}
        if o and all(r.claimed_unrefined >= 0 for r in o):
            base = sum(r.claimed_unrefined for r in o)
            refined = {
                "map_recall_lookup_unrefined": (sum(r.claimed_reached_map_unrefined for r in o) / reached
                                                if reached else math.nan),
                "map_precision_unrefined": sum(r.claimed_reached_unrefined for r in o) / base if base else math.nan,
            }
        return {
            **refined,
            "map_precision": claimed_reached / claimed if claimed else math.nan,
            "map_recall": node_hit / node_reached if node_reached else math.nan,
            "map_recall_lookup": claimed_reached_map / reached if reached else math.nan,
            "map_recall_lookup_four_corner": (sum(r.claimed_reached_map_four_corner for r in o) / reached
                                              if reached else math.nan),
            "map_precision_four_corner": (sum(r.claimed_reached_four_corner for r in o) / four
                                          if (four := sum(r.claimed_four_corner for r in o)) else math.nan),
            "map_claims_collision_free": sum(r.claims_free for r in o) / checked if checked else math.nan,
            "map_claims_blocked": sum(len(r.blocked) for r in o),
            "map_boundary_p50_mm": float(np.percentile(errors, 50)) * 1e3 if errors.size else math.nan,
            "map_boundary_p99_mm": float(np.percentile(errors, 99)) * 1e3 if errors.size else math.nan,
            "map_boundary_max_mm": float(errors.max()) * 1e3 if errors.size else math.nan,
            "spikes": sum(len(r.spikes) for r in o),
            "ik_solve_ms": seconds / queries * 1e3 if queries else math.nan,
            "oracle_queries": queries,
            "check_seconds": self.seconds,
        }

    def targets(self) -> dict:
        f = self.figures()
        out = {}
        for name, (op, target) in TARGETS.items():
            value = f[name]
            if name == "map_claims_collision_free" and not np.isfinite(value):
                continue  # not measured (a synthetic map, or --no-collision-check)
            ok = bool(np.isfinite(value)) and (value >= target if op == ">=" else value <= target)
            out[name] = {"value": _json_number(value), "target": f"{op} {target}", "ok": ok}
        return out

    @property
    def passed(self) -> bool:
        return all(t["ok"] for t in self.targets().values())

    def to_json(self) -> dict:
        fig = self.figures()
        return {
            "map": self.map_path,
            "oracle": self.oracle,
            "figures": {k: _json_number(v) for k, v in fig.items()},
            "targets": self.targets(),
            "passed": self.passed,
            "orientations": [
                {
                    "index": r.index, "yaw_deg": math.degrees(r.yaw_rad), "samples": r.samples,
                    "claimed": r.claimed, "claimed_reached": r.claimed_reached, "reached": r.reached,
                    "precision": _json_number(r.precision), "recall": _json_number(r.recall),
                    "recall_lookup": _json_number(r.recall_lookup),
                    "claims_checked": r.claims_checked, "claims_free": r.claims_free,
                    "claims_collision_free": _json_number(r.claims_collision_free),
                    "node_samples": r.node_samples, "node_reached": r.node_reached,
                    "node_reached_claimed": r.node_reached_claimed,
                    "boundary_ends": len(r.boundary_errors_m),
                    "boundary_p50_mm": _json_number(_pct(r.boundary_errors_m, 50)),
                    "boundary_p99_mm": _json_number(_pct(r.boundary_errors_m, 99)),
                    "boundary_not_found": r.boundary_not_found,
                    "spike_candidates": r.spike_candidates, "spikes": len(r.spikes),
                    "refuted_examples": r.refuted, "missed_examples": r.missed,
                    "oracle_queries": r.oracle_queries, "seconds": r.seconds,
                }
                for r in self.orientations
            ],
            "spikes": [s for r in self.orientations for s in r.spikes],
            "blocked_claims": [dict(b, yaw_deg=math.degrees(r.yaw_rad)) for r in self.orientations for b in r.blocked],
            "settings": dataclasses.asdict(self.settings),
            "seconds": self.seconds,
        }

    def table(self) -> str:
        head = (f"{'yaw_deg':>8} {'claimed':>8} {'refuted':>8} {'precision':>10} {'reached':>8} {'missed':>7} "
                f"{'recall':>8} {'recall_lk':>9} {'ends':>5} {'bnd_p50':>8} {'bnd_p99':>8} {'spikes':>6}")
        lines = [head]
        for r in self.orientations:
            lines.append(
                f"{math.degrees(r.yaw_rad):8.2f} {r.claimed:8d} {r.claimed - r.claimed_reached:8d} {_pc(r.precision):>10} "
                f"{r.node_reached:8d} {r.node_reached - r.node_reached_claimed:7d} {_pc(r.recall):>8} "
                f"{_pc(r.recall_lookup):>9} {len(r.boundary_errors_m):5d} {_mm(_pct(r.boundary_errors_m, 50)):>8} "
                f"{_mm(_pct(r.boundary_errors_m, 99)):>8} {len(r.spikes):6d}")
        f = self.figures()
        lines.append(
            f"{'all':>8} {sum(r.claimed for r in self.orientations):8d} "
            f"{sum(r.claimed - r.claimed_reached for r in self.orientations):8d} {_pc(f['map_precision']):>10} "
            f"{sum(r.node_reached for r in self.orientations):8d} "
            f"{sum(r.node_reached - r.node_reached_claimed for r in self.orientations):7d} {_pc(f['map_recall']):>8} "
            f"{_pc(f['map_recall_lookup']):>9} {sum(len(r.boundary_errors_m) for r in self.orientations):5d} "
            f"{_num(f['map_boundary_p50_mm']):>8} {_num(f['map_boundary_p99_mm']):>8} {f['spikes']:6d}")
        lines.append(f"four-corner lookup on the same points (the baseline): recall {_pc(f['map_recall_lookup_four_corner'])}, "
                     f"precision {_pc(f['map_precision_four_corner'])}")
        if "map_recall_lookup_unrefined" in f:
            lines.append(f"the map without its refinement section, same points: recall {_pc(f['map_recall_lookup_unrefined'])}, "
                         f"precision {_pc(f['map_precision_unrefined'])}")
        lines.append("(claimed/refuted: lookup points the map claims / the oracle refutes; reached/missed: node-line points "
                     "the oracle reaches / the map does not store; recall_lk: through the interpolated lookup; boundary "
                     "errors in mm)")
        spikes = [s for r in self.orientations for s in r.spikes]
        for s in spikes[:40]:
            where = f"yaw {s['yaw_deg']:.2f} deg, d {s['d_m']:.4f} m, z {s['z_m']:.4f} m"
            if s["kind"] == "end":
                found = "not found" if s["oracle_s_m"] is None else f"{s['oracle_s_m']:.4f} m"
                lines.append(f"spike: {where}: {s['end']} end s = {s['map_s_m']:.4f} m, oracle boundary {found}, "
                             f"off by {s['error_mm']:.1f} mm")
            else:
                lines.append(f"hole: {where}: s {s['map_gap_m'][0]:.4f} .. {s['map_gap_m'][1]:.4f} m held by both "
                             f"neighbours, not stored, reached at s = {s['oracle_s_m']:.4f} m")
        if len(spikes) > 40:
            lines.append(f"... and {len(spikes) - 40} more spikes (see --json)")
        lines += self.blocked_summary()
        for name, t in self.targets().items():
            lines.append(f"target {name} {t['target']}: {_num(t['value']) if t['value'] is not None else 'n/a'} "
                         f"{'ok' if t['ok'] else 'MISSED'}")
        return "\n".join(lines)


    def blocked_summary(self) -> list[str]:
        """Where the claims without a collision-free configuration are, and what touches."""
        o = self.orientations
        checked = sum(r.claims_checked for r in o)
        if not checked:
            return []
        blocked = [(r, b) for r in o for b in r.blocked]
        lines = [f"claims with a collision-free configuration: {sum(r.claims_free for r in o)} of {checked} "
                 f"({_pc(self.figures()['map_claims_collision_free'])}); per yaw: "
                 + ", ".join(f"{math.degrees(r.yaw_rad):g} deg {r.claims_checked - r.claims_free}" for r in o)]
        if not blocked:
            return lines
        P = np.array([b["p_base_m"] for _, b in blocked])
        lines.append(f"blocked claims: {len(blocked)}, base frame x {P[:, 0].min():.3f} .. {P[:, 0].max():.3f} m, "
                     f"y {P[:, 1].min():.3f} .. {P[:, 1].max():.3f} m, z {P[:, 2].min():.3f} .. {P[:, 2].max():.3f} m")
        counts: dict = {}
        for _, b in blocked:
            for pair in {tuple(p[:2]) for p in b["pairs"]} or {("(IK found no configuration at all)", "")}:
                counts[pair] = counts.get(pair, 0) + 1
        lines.append("blocked by (claims whose last configuration had the pair closer than the margin): " + ", ".join(
            f"{a}-{b_} {n}" if b_ else f"{a} {n}" for (a, b_), n in sorted(counts.items(), key=lambda kv: -kv[1])))
        for r, b in blocked[:20]:
            lines.append(f"blocked: yaw {math.degrees(r.yaw_rad):.2f} deg, d {b['d_m']:.4f} s {b['s_m']:.4f} z {b['z_m']:.4f} m "
                         f"(base {b['p_base_m']}): " + (", ".join(f"{p[0]}-{p[1]} {1000 * p[2]:.1f} mm" for p in b["pairs"])
                                                       or "no configuration"))
        if len(blocked) > 20:
            lines.append(f"... and {len(blocked) - 20} more (see --json: blocked_claims)")
        return lines


def _pct(values, q):
    return float(np.percentile(values, q)) * 1e3 if len(values) else math.nan


def _pc(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{100.0 * x:.2f}%"


def _mm(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.2f}"


def _num(x) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return "n/a" if not np.isfinite(x) else f"{x:.6g}"


def _json_number(x):
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return int(x)
    x = float(x)
    return x if math.isfinite(x) else None


# ---- drivers ----------------------------------------------------------------------------------


def behind_wall_margin_from_build(build: dict) -> float | None:
    """The keep-behind-the-wall margin (m) recorded in a map's build settings, or None."""
    containers = [build] + [v for v in build.values() if isinstance(v, dict)]
    for c in containers:
        for key in BEHIND_WALL_KEYS:
            if key in c:
                value = c[key]
                if value is None or value is False:
                    return None
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ValueError(f"the map's build setting {key} = {value!r} is not a margin in metres")
                return float(value)
    return None


def urdf_sha256(path: str) -> str:
    with open(path, encoding="utf-8") as f:
        return hashlib.sha256(f.read().encode("utf-8")).hexdigest()


def oracle_for_map(contents: MapContents, urdf_path: str | None = None, *, behind_wall_margin_m: Any = "auto",
                   ik_restarts: int = 48, allow_urdf_mismatch: bool = False, collision_check: bool = True,
                   claims_margin_m: float = 0.0):
    """The oracle a map is checked with: the analytic balls of a synthetic map, else IK on
    the URDF with the map's roll mode, joint-limit margin and behind-the-wall margin."""
    from hwall_py.mapcheck.ik import default_urdf_path

    build = contents.build_settings
    if contents.robot.robot_name == "synthetic" and build.get("balls"):
        return BallOracle.of([(b["center_m"], b["radius_m"]) for b in build["balls"]])
    path = urdf_path or default_urdf_path()
    if not os.path.isfile(path):
        raise FileNotFoundError(f"URDF '{path}' not found; pass --urdf with the URDF the map was built from")
    sha = urdf_sha256(path)
    if sha != contents.robot.urdf_sha256 and not allow_urdf_mismatch:
        raise ValueError(
            f"the map was built from a URDF with SHA-256 {contents.robot.urdf_sha256}, but '{path}' has {sha}: "
            f"pass the URDF the map was built from (--urdf), or --allow-urdf-mismatch to check it anyway")
    margin = behind_wall_margin_from_build(build) if behind_wall_margin_m == "auto" else behind_wall_margin_m
    options = IkOptions(roll_free=bool(contents.roll_free), joint_limit_margin_rad=float(contents.joint_limit_margin_rad),
                        behind_wall_margin_m=margin, restarts=int(ik_restarts))
    from hwall_py.description.collision import CollisionSettings

    recorded = build.get("collision")
    map_collision = CollisionSettings.from_header(recorded) if isinstance(recorded, dict) else None
    claims = None
    if collision_check:
        claims = (CollisionSettings.from_header(recorded, margin_m=claims_margin_m) if isinstance(recorded, dict)
                  else CollisionSettings(margin_m=float(claims_margin_m)))
    return IkOracleSpec(path, contents.robot.base_frame, contents.robot.panel_frame, options,
                        map_collision=map_collision, claims_collision=claims)


_WORKER: dict = {}


def _worker_init(contents: MapContents, spec, settings: CheckSettings) -> None:
    _WORKER["contents"] = contents
    _WORKER["oracle"] = spec.build()
    _WORKER["settings"] = settings


def _worker_run(i: int) -> OrientationReport:
    return check_orientation(_WORKER["contents"], i, _WORKER["oracle"], _WORKER["settings"])


def run_check(contents: MapContents, spec, settings: CheckSettings = CheckSettings(), *, map_path: str | None = None,
              progress=None) -> CheckReport:
    """Checks every orientation of `contents` with the oracle `spec` (IkOracleSpec or
    BallOracle). progress(i, report) is called as orientations finish."""
    settings.validate()
    contents.validate()
    start = time.perf_counter()
    indices = list(range(contents.orientation_count))
    if settings.orientations is not None:
        bad = [i for i in settings.orientations if not 0 <= int(i) < contents.orientation_count]
        if bad or not settings.orientations:
            raise ValueError(f"orientations {list(settings.orientations)}: each must be a yaw sample index 0 .. "
                             f"{contents.orientation_count - 1} (at least one)")
        indices = sorted({int(i) for i in settings.orientations})
    reports: dict[int, OrientationReport] = {}
    jobs = min(int(settings.jobs), len(indices))
    if jobs <= 1:
        oracle = spec.build()
        for i in indices:
            reports[i] = check_orientation(contents, i, oracle, settings)
            if progress:
                progress(i, reports[i])
    else:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        with concurrent.futures.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context(method),
                                                    initializer=_worker_init, initargs=(contents, spec, settings)) as pool:
            futures = {pool.submit(_worker_run, i): i for i in indices}
            for future in concurrent.futures.as_completed(futures):
                i = futures[future]
                reports[i] = future.result()
                if progress:
                    progress(i, reports[i])
    return CheckReport(map_path, spec.describe(), settings, [reports[i] for i in indices], time.perf_counter() - start)


def check_map_file(path: str, settings: CheckSettings = CheckSettings(), **oracle_args) -> CheckReport:
    contents = read_map(path)
    spec = oracle_for_map(contents, **oracle_args)
    return run_check(contents, spec, settings, map_path=path)


__all__ = ["BEHIND_WALL_KEYS", "BoundaryResult", "CheckReport", "CheckSettings", "OrientationReport", "TARGETS",
           "behind_wall_margin_from_build", "check_map_file", "check_orientation", "find_boundaries", "node_contains",
           "node_line_points", "oracle_for_map", "run_check", "spike_candidates"]
