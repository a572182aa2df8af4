"""`hwall map compare`: our map against the H-Wall authors' published maps (docs/map_check.md).

The authors' files (../shared/reference/hwall_authors_maps/) hold, per orientation, 38 planes x
(31 minima, then 31 maxima) of the base-frame y coordinate, in mm, 0 = no entry. Read from the
data itself (the fit below reproduces every uncut chord to about 1 mm rms), they map onto our
geometry as follows:

- The point they extremise is the flange (0.126 m beyond the wrist centre: the chord centres
  sit at 0.126 sin(g) in y), not our panel; with the orientation fixed the two differ by
  flange_to_panel (0.1325 m on our rig) along the normal n: d_panel = d_flange + 0.1325, and s
  (along t, perpendicular to n) is the same for both.
- Each plane is perpendicular to the board normal (chord half-widths are cos(g) times a circle's);
  its distance along n is  d_flange(i) = c_f (0.926 - 0.05 i)  with 0.926 = 0.8 + 0.126 (the tip
  of the flange's reach ball; plane 0 is the far tip, plane index grows toward the robot) and
  c_f = cos(g) where their C_eq (p_x - tan(gamma) p_y = d_i, d_i in 50 mm steps) was applied as
  written (ori_2_f, ori_3, ori_6), c_f = 1 where 50 mm steps were taken along the normal (ori_1,
  ori_4, ori_7), and c_f = sin(|g|) for ori_5, whose d_i steps are 50 tan(15 deg) = 13.4 mm (a
  slip: its 38 planes cover only 0.49 m).
- Slice k is at z = 0.34 + 0.05 (k - 12) m in iiwa_link_0 (slice 12 is the shoulder height).
- In the data's own frame the plane normals have yaw -45, -15, -15, 0, +15, +30, +45 deg for
  ori_1, ori_2_f, ori_3, ori_4, ori_5, ori_6, ori_7: ori_2_f is a byte copy of ori_3, so the
  -30 deg map is missing. Their runtime pairs ori_1 with a tool yaw of +45 deg: their stored y is
  mirrored with respect to those quaternions; the arm is mirror-symmetric about its x-z plane, so
  the data read in its own frame is the map we compare with.
- A stored value y is converted to our in-plane coordinate s = (y - d_flange sin g) / cos g.

What cannot be aligned exactly: their arm has 0.400 m links and a 0.126 m wrist-flange offset
(ours, description A: 0.3995, 0.3995, 0.1265 m), so their reach ball is 1 mm larger (up to a few
mm on chords near the tip; their plane 0 is a single point outside our reach); their shoulder is
at 0.340 m (ours 0.3405 m); the joint-limit margin and solver tolerance they used are unknown;
and their format stores only the extremes, not the inner hole our maps hold around the shoulder.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import math
import multiprocessing
import os
import pathlib
import time
import zlib
from typing import Any

import numpy as np

from hwall_py.mapcheck.bruteforce import line_intervals
from hwall_py.mapcheck.check import find_boundaries, urdf_sha256
from hwall_py.mapcheck.ik import IkOptions, default_urdf_path
from hwall_py.mapcheck.oracle import IkOracleSpec

# The project's shared/ folder sits beside the repository (in development and in CI).
DEFAULT_AUTHORS_DIR = str(
    pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "hwall_authors_maps"
)
PLANES = 38
SLICES = 31
VALUES_PER_FILE = PLANES * 2 * SLICES  # 2356

# Alignment constants, from the data (see the module docstring and docs/map_check.md).
AUTHORS_TIP_M = 0.926  # plane 0's distance along n (their flange ball's tip: 0.8 + 0.126)
AUTHORS_PLANE_STEP_M = 0.05
AUTHORS_SLICE_STEP_M = 0.05
AUTHORS_SHOULDER_Z_M = 0.34
AUTHORS_SHOULDER_SLICE = 12
AUTHORS_REACH_M = 0.800  # their wrist ball about the shoulder
AUTHORS_FLANGE_OFFSET_M = 0.126  # their wrist centre to flange
SPIKE_JUMP_MM = 150.0
# The authors' arm (KUKA data sheet, as their ball shows): joint origins on the base z axis at
# q = 0, shoulder 0.34, elbow 0.74, wrist 1.14, flange 1.266 m (A1, A3, A5, A7 anywhere on the axis).
AUTHORS_JOINT_HEIGHTS_M = (0.1575, 0.34, 0.54, 0.74, 0.94, 1.14, 1.22)
AUTHORS_FLANGE_HEIGHT_M = 1.266  # the README's spike: > 150 mm from both neighbours along z


@dataclasses.dataclass(frozen=True)
class Alignment:
    """How one authors' file maps onto our geometry."""

    file: str
    yaw_deg: float  # plane normal's yaw in the data's frame = our yaw sample
    plane_scale: float  # c_f: d_flange(i) = c_f (AUTHORS_TIP_M - 0.05 i)
    note: str

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw_deg)

    def d_flange_m(self, plane: Any) -> np.ndarray:
        return self.plane_scale * (AUTHORS_TIP_M - AUTHORS_PLANE_STEP_M * np.asarray(plane, dtype=np.float64))

    @staticmethod
    def z_m(slice_: Any) -> np.ndarray:
        return AUTHORS_SHOULDER_Z_M + AUTHORS_SLICE_STEP_M * (np.asarray(slice_, dtype=np.float64) - AUTHORS_SHOULDER_SLICE)

    def s_from_y(self, plane: Any, y_mm: Any) -> np.ndarray:
        g = self.yaw_rad
        return (np.asarray(y_mm, dtype=np.float64) * 1e-3 - self.d_flange_m(plane) * math.sin(g)) / math.cos(g)

    def y_from_s(self, plane: Any, s_m: Any) -> np.ndarray:
        g = self.yaw_rad
        return (np.asarray(s_m, dtype=np.float64) * math.cos(g) + self.d_flange_m(plane) * math.sin(g)) * 1e3


_C15, _C30, _S15 = math.cos(math.radians(15)), math.cos(math.radians(30)), math.sin(math.radians(15))
ALIGNMENTS = {
    "ori_1.txt": Alignment("ori_1.txt", -45.0, 1.0, "planes 50 mm apart along the normal"),
    "ori_2_f.txt": Alignment("ori_2_f.txt", -15.0, _C15, "byte copy of ori_3.txt: the -30 deg map is missing"),
    "ori_2.txt": Alignment("ori_2.txt", -30.0, math.cos(math.radians(30)), "the -30 deg map (absent from the published set)"),
    "ori_3.txt": Alignment("ori_3.txt", -15.0, _C15, "C_eq as written: d_i 50 mm apart"),
    "ori_4.txt": Alignment("ori_4.txt", 0.0, 1.0, "planes 50 mm apart"),
    "ori_5.txt": Alignment("ori_5.txt", 15.0, _S15, "d_i 50 tan(15 deg) = 13.4 mm apart: planes only 12.9 mm apart"),
    "ori_6.txt": Alignment("ori_6.txt", 30.0, _C30, "C_eq as written: d_i 50 mm apart"),
    "ori_7.txt": Alignment("ori_7.txt", 45.0, 1.0, "planes 50 mm apart along the normal"),
}
FILE_ORDER = ("ori_1.txt", "ori_2_f.txt", "ori_2.txt", "ori_3.txt", "ori_4.txt", "ori_5.txt", "ori_6.txt", "ori_7.txt")


def default_authors_dir() -> str:
    return os.environ.get("HWALL_AUTHORS_MAPS", DEFAULT_AUTHORS_DIR)


# ---- reading ---------------------------------------------------------------------------------


@dataclasses.dataclass
class AuthorsMap:
    name: str
    path: str
    lo_mm: np.ndarray  # (38, 31) minima of y per plane and slice, 0 = no entry
    hi_mm: np.ndarray  # (38, 31) maxima
    sha256: str

    @property
    def has_lo(self) -> np.ndarray:
        return self.lo_mm != 0.0

    @property
    def has_hi(self) -> np.ndarray:
        return self.hi_mm != 0.0


def read_authors_map(path: str) -> AuthorsMap:
    """One file: 2356 whitespace-separated numbers = 38 planes x (31 minima, 31 maxima)."""
    with open(path, "rb") as f:
        raw = f.read()
    try:
        values = np.array([float(v) for v in raw.decode("ascii").split()], dtype=np.float64)
    except (UnicodeDecodeError, ValueError) as error:
        raise ValueError(f"authors' map '{path}' is not a list of numbers ({error})") from None
    if values.size != VALUES_PER_FILE:
        raise ValueError(f"authors' map '{path}' holds {values.size} numbers; expected {VALUES_PER_FILE} "
                         f"({PLANES} planes x 2 x {SLICES} slices)")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"authors' map '{path}' holds non-finite numbers")
    a = values.reshape(PLANES, 2, SLICES)
    return AuthorsMap(os.path.basename(path), path, a[:, 0].copy(), a[:, 1].copy(), hashlib.sha256(raw).hexdigest())


def read_authors_maps(directory: str) -> list[AuthorsMap]:
    if not os.path.isdir(directory):
        raise FileNotFoundError(f"authors' maps directory '{directory}' not found; pass --authors-dir "
                                f"(the published ori_1.txt .. ori_7.txt)")
    maps = [read_authors_map(os.path.join(directory, name)) for name in FILE_ORDER
            if os.path.isfile(os.path.join(directory, name))]
    if not maps:
        raise FileNotFoundError(f"no ori_*.txt files in '{directory}'")
    return maps


# ---- the authors' defects -----------------------------------------------------------------


def duplicate_files(maps: list[AuthorsMap]) -> list[tuple[str, str]]:
    """Pairs of byte-identical files (first, later)."""
    out = []
    for a in range(len(maps)):
        for b in range(a + 1, len(maps)):
            if maps[a].sha256 == maps[b].sha256:
                out.append((maps[a].name, maps[b].name))
    return out


def readme_spikes(m: AuthorsMap, jump_mm: float = SPIKE_JUMP_MM) -> list[tuple[int, int, str]]:
    """The README's spikes: an entry, with entries on both neighbouring slices, more than
    jump_mm away from both. Returns (plane, slice, 'lo'|'hi')."""
    out = []
    for name, v in (("lo", m.lo_mm), ("hi", m.hi_mm)):
        here, below, above = v[:, 1:-1], v[:, :-2], v[:, 2:]
        hit = (here != 0) & (below != 0) & (above != 0) & (np.abs(here - below) > jump_mm) & (np.abs(here - above) > jump_mm)
        for i, k in zip(*np.nonzero(hit)):
            out.append((int(i), int(k) + 1, name))
    return sorted(out)


def wrong_signs(m: AuthorsMap, alignment: Alignment) -> list[tuple[int, int, str]]:
    """Ends on the wrong side of the line's centre: the arm is mirror-symmetric, so every true
    reachable set on a line is symmetric about s = 0 (A1's limits aside, far behind the robot),
    and a minimum above s = 0 or a maximum below it is a solver failure. For ori_4 (g = 0) this
    is the README's 'minimum above zero or maximum below it'."""
    planes = np.arange(PLANES)[:, None]
    s_lo = alignment.s_from_y(planes, m.lo_mm)
    s_hi = alignment.s_from_y(planes, m.hi_mm)
    out = []
    for name, has, bad in (("lo", m.has_lo, s_lo > 0), ("hi", m.has_hi, s_hi < 0)):
        for i, k in zip(*np.nonzero(has & bad)):
            out.append((int(i), int(k), name))
    return sorted(out)


def interior_zeros(m: AuthorsMap) -> dict[str, list[tuple[int, int, str]]]:
    """Zeros inside reachable regions: 'between' a zero end whose neighbours along z both hold
    an entry; 'half' a zero end of a cell whose other end holds one."""
    between, half = [], []
    for name, v, other in (("lo", m.lo_mm, m.hi_mm), ("hi", m.hi_mm, m.lo_mm)):
        hit = (v[:, 1:-1] == 0) & (v[:, :-2] != 0) & (v[:, 2:] != 0)
        between += [(int(i), int(k) + 1, name) for i, k in zip(*np.nonzero(hit))]
        half += [(int(i), int(k), name) for i, k in zip(*np.nonzero((v == 0) & (other != 0)))]
    return {"between": sorted(between), "half": sorted(half)}


# ---- fitting the alignment to the data ------------------------------------------------------


def fit_alignment(m: AuthorsMap, yaw_deg: float, max_plane: int = 12) -> dict:
    """Least-squares fit of a ball's chords to the uncut side of the map (planes 0..max_plane,
    toward the tip, where no joint limit cuts the reach): plane step along n, the plane and
    slice of the ball's centre, its radius and the flange offset L (centre = shoulder + L n).
    Robust: cells more than 10 mm off are dropped and the fit repeated. Evidence for the
    alignment constants; not used by the comparison itself."""
    g = math.radians(yaw_deg)
    I, K = np.meshgrid(np.arange(PLANES), np.arange(SLICES), indexing="ij")
    lo, hi = m.lo_mm * 1e-3, m.hi_mm * 1e-3
    ok = m.has_lo & m.has_hi & (lo < hi) & (I <= max_plane)

    def model(p):
        step, ic, kc, R, L = p
        d = L + step * (ic - I)
        z = AUTHORS_SLICE_STEP_M * (K - kc)
        rad = R**2 - (d - L) ** 2 - z**2
        half = np.sqrt(np.clip(rad, 0.0, None))
        return d * math.sin(g) - half * math.cos(g), d * math.sin(g) + half * math.cos(g), rad

    scale = ALIGNMENTS[m.name].plane_scale if m.name in ALIGNMENTS else 1.0
    centre_plane = (AUTHORS_TIP_M - AUTHORS_FLANGE_OFFSET_M / scale) / AUTHORS_PLANE_STEP_M  # nominal
    p = np.array([AUTHORS_PLANE_STEP_M * scale, centre_plane, AUTHORS_SHOULDER_SLICE, AUTHORS_REACH_M,
                  AUTHORS_FLANGE_OFFSET_M])
    sel = ok.copy()
    for _ in range(4):
        if sel.sum() < 8:
            break
        for _ in range(30):  # Gauss-Newton with a numerical Jacobian
            l, h, _ = model(p)
            r = np.concatenate([(l - lo)[sel], (h - hi)[sel]])
            J = np.zeros((r.size, 5))
            # with g = 0 the chords do not depend on L (the centres sit at y = 0): keep it nominal
            for c in range(5 if abs(math.sin(g)) > 1e-9 else 4):
                dp = np.zeros(5)
                dp[c] = 1e-7 * max(1.0, abs(p[c]))
                l2, h2, _ = model(p + dp)
                J[:, c] = (np.concatenate([(l2 - lo)[sel], (h2 - hi)[sel]]) - r) / dp[c]
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            p = p + step
            if np.abs(step).max() < 1e-10:
                break
        l, h, rad = model(p)
        err = np.maximum(np.abs(l - lo), np.abs(h - hi))
        sel = ok & (err < 0.010) & (rad > 0.02**2)
        if sel.sum() < 8:  # too few uncut cells to say anything
            nan = math.nan
            return {"plane_step_mm": nan, "centre_plane": nan, "centre_slice": nan, "ball_radius_mm": nan,
                    "flange_offset_mm": nan, "tip_distance_mm": nan, "cells": int(sel.sum()), "rms_mm": nan,
                    "max_mm": nan}
    l, h, _ = model(p)
    res = np.concatenate([(l - lo)[sel], (h - hi)[sel]]) * 1e3
    return {"plane_step_mm": p[0] * 1e3, "centre_plane": p[1], "centre_slice": p[2], "ball_radius_mm": p[3] * 1e3,
            "flange_offset_mm": p[4] * 1e3, "tip_distance_mm": (p[4] + p[0] * p[1]) * 1e3,
            "cells": int(sel.sum()), "rms_mm": float(np.sqrt(np.mean(res**2))) if res.size else math.nan,
            "max_mm": float(np.abs(res).max()) if res.size else math.nan}


# ---- our side ----------------------------------------------------------------------------


def flange_to_panel_m(urdf_path: str, flange_frame: str = "iiwa_link_ee", panel_frame: str = "panel") -> float:
    """Distance from the flange to the panel along the flange's z axis (they must share z)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(urdf_path)
    for frame in (flange_frame, panel_frame):
        if not model.existFrame(frame):
            raise ValueError(f"URDF '{urdf_path}' has no frame '{frame}'; the comparison needs the flange and the panel")
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    X = data.oMf[model.getFrameId(flange_frame)].inverse() * data.oMf[model.getFrameId(panel_frame)]
    p, R = np.array(X.translation), np.array(X.rotation)
    if np.linalg.norm(p[:2]) > 1e-9 or abs(R[2, 2] - 1.0) > 1e-9:
        raise ValueError(f"the panel is not on the flange's z axis in '{urdf_path}'; the authors' flange point cannot "
                         f"be translated to it")
    return float(p[2])


def _our_map_ends(contents, yaw_rad: float, d_panel: np.ndarray, z: np.ndarray):
    """Our map's outermost ends (s_lo, s_hi; NaN if none) on lines (d_panel, z) of one yaw, and
    how they were obtained ('node' on a grid node, 'interpolated' bilinearly from the four
    nodes around, 'outside' the grid, 'edge' a corner without intervals)."""
    yaws = np.asarray(contents.yaw_samples_rad)
    i = int(np.argmin(np.abs(yaws - yaw_rad)))
    dg, zg = contents.d_grid, contents.z_grid
    nb = np.asarray(contents.node_begin, dtype=np.int64)
    iv = np.asarray(contents.intervals_m).reshape(-1, 2)

    def ends(j, k):
        n = (i * dg.count + j) * zg.count + k
        if nb[n + 1] == nb[n]:
            return math.nan, math.nan
        return iv[nb[n], 0], iv[nb[n + 1] - 1, 1]

    lo = np.full(len(d_panel), np.nan)
    hi = np.full(len(d_panel), np.nan)
    how = np.full(len(d_panel), "outside", dtype=object)
    for q, (d, zz) in enumerate(zip(d_panel, z)):
        u = (d - dg.origin_m) / dg.spacing_m
        v = (zz - zg.origin_m) / zg.spacing_m
        if not (-1e-6 <= u <= dg.count - 1 + 1e-6 and -1e-6 <= v <= zg.count - 1 + 1e-6):
            continue
        ju, kv = round(u), round(v)
        # within 1 mm of a node: the node (their shoulder is 0.5 mm below ours; lines 0.5 mm
        # apart differ by far less than the comparison's tolerance except at a tangency)
        if abs(u - ju) * dg.spacing_m <= 1e-3 and abs(v - kv) * zg.spacing_m <= 1e-3:
            lo[q], hi[q] = ends(int(ju), int(kv))
            how[q] = "node"
            continue
        j0, k0 = min(int(u), dg.count - 2), min(int(v), zg.count - 2)
        fu, fv = u - j0, v - k0
        corners = [ends(j0 + a, k0 + b) for a in (0, 1) for b in (0, 1)]
        if any(math.isnan(c[0]) for c in corners):
            how[q] = "edge"
            continue
        w = [(1 - fu) * (1 - fv), (1 - fu) * fv, fu * (1 - fv), fu * fv]
        lo[q] = sum(wi * c[0] for wi, c in zip(w, corners))
        hi[q] = sum(wi * c[1] for wi, c in zip(w, corners))
        how[q] = "interpolated"
    return lo, hi, how, i


@dataclasses.dataclass(frozen=True)
class CompareSettings:
    tolerance_m: float = 0.005
    seed: int = 0
    jobs: int = 1
    restarts: int = 48
    tolerance_ik_m: float = 2.5e-4  # bisection bracket of the IK boundary
    arm: str = "urdf"  # "urdf": IK on our description; "authors": on the KUKA data-sheet lengths

    def validate(self) -> None:
        if self.arm not in ("urdf", "authors"):
            raise ValueError(f"arm = {self.arm!r}: use 'urdf' (our description) or 'authors' (data-sheet lengths)")
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m >= 0):
            raise ValueError(f"tolerance_m = {self.tolerance_m!r} must be finite and >= 0")


@dataclasses.dataclass
class FileReport:
    name: str
    alignment: Alignment
    compared: bool
    reason: str  # why not compared
    fit: dict
    cells_authors: int  # cells with an entry
    cells_compared: int  # cells where our map gives a value (a node, or all four nodes around)
    cells_agree: int  # ... both ends within the tolerance (or both sides without an entry)
    ends_disputed: list  # dicts, one per end outside the tolerance, with the IK verdict
    verdicts: dict  # "ours" / "authors" / "both" / "neither" -> count (IK mode: "authors" / "ik")
    cells_ik_only: int  # authors' cells our map cannot speak for (between a node with and one
    cells_ik_only_agree: int  # without intervals, or outside our grid): authors against IK alone
    spikes: list
    wrong_signs: list
    interior_zeros: dict
    ik_queries: int
    seconds: float
    our_source: str  # "map", "ik" (no map given) or "none"


def _ik_boundaries(oracle, g, d, z, start_s, sign, tolerance_m):
    """The IK's outermost boundary on each line near start_s (upper end for sign +1, lower for
    -1), and a status: the boundary search from start_s, and where it finds no transition near
    it (a start inside the inner hole, say) the outermost end of the whole line sampled densely."""
    br = find_boundaries(oracle, g, d, z, start_s, sign, np.zeros(len(sign)), tolerance_m)
    boundary = br.boundary_s_m.copy()
    status = br.status.copy()
    redo = np.flatnonzero(status != "ok")
    if redo.size:
        keys = sorted({(float(d[q]), float(z[q])) for q in redo})
        found = line_intervals(oracle, g, np.array([k[0] for k in keys]), np.array([k[1] for k in keys]), -1.2, 1.2,
                               0.02, tolerance_m)
        by_line = dict(zip(keys, found))
        for q in redo:
            iv = by_line[(float(d[q]), float(z[q]))]
            if len(iv):
                boundary[q] = iv[0, 0] if sign[q] < 0 else iv[-1, 1]
                status[q] = "ok"
            else:
                boundary[q] = math.nan
                status[q] = "nothing_reachable"
    return boundary, status


def _compare_file(m: AuthorsMap, alignment: Alignment, contents, spec: IkOracleSpec, settings: CompareSettings,
                  offset_m: float) -> FileReport:
    start = time.perf_counter()
    oracle = spec.build()
    oracle.reseed([settings.seed, zlib.crc32(m.name.encode())])
    g = alignment.yaw_rad
    tol = settings.tolerance_m
    planes, slices = np.meshgrid(np.arange(PLANES), np.arange(SLICES), indexing="ij")
    planes, slices = planes.ravel(), slices.ravel()
    has = {"lo": m.lo_mm.ravel() != 0, "hi": m.hi_mm.ravel() != 0}
    d_panel = alignment.d_flange_m(planes) + offset_m
    z = alignment.z_m(slices)
    s_a = {"lo": alignment.s_from_y(planes, m.lo_mm.ravel()), "hi": alignment.s_from_y(planes, m.hi_mm.ravel())}
    spikes, signs, zeros = readme_spikes(m), wrong_signs(m, alignment), interior_zeros(m)
    flags: dict = {}
    for kind, items in (("spike", spikes), ("wrong_sign", signs), ("zero_between", zeros["between"]),
                        ("half_entry", zeros["half"])):
        for i, k, end in items:
            flags.setdefault((i, k, end), []).append(kind)

    if contents is not None:
        o_lo, o_hi, how, _ = _our_map_ends(contents, g, d_panel, z)
        s_o = {"lo": o_lo, "hi": o_hi}
        source = "map"
    else:
        how = np.full(len(planes), "ik", dtype=object)
        s_o = None
        source = "ik"

    # ends to settle with IK: (cell, end, authors s or nan, ours s or nan, "map" or "ik")
    ends = []
    cells_map = agree_map = cells_ik = 0
    for c in range(len(planes)):
        authors_entry = has["lo"][c] or has["hi"][c]
        if how[c] in ("node", "interpolated"):
            ours_entry = not math.isnan(s_o["lo"][c])
            if not (authors_entry or ours_entry):
                continue
            cells_map += 1
            cell_ok = True
            for end in ("lo", "hi"):
                a = s_a[end][c] if has[end][c] else math.nan
                o = s_o[end][c] if ours_entry else math.nan
                if (np.isnan(a) and np.isnan(o)) or abs(a - o) <= tol:
                    continue
                cell_ok = False
                ends.append((c, end, a, o, "map"))
            agree_map += cell_ok
        elif authors_entry:  # our map cannot speak for this line: the authors against IK alone
            cells_ik += 1
            for end in ("lo", "hi"):
                ends.append((c, end, s_a[end][c] if has[end][c] else math.nan, math.nan, "ik"))

    records = []
    if ends:
        cell = np.array([t[0] for t in ends])
        sign = np.array([-1.0 if t[1] == "lo" else 1.0 for t in ends])
        sa = np.array([t[2] for t in ends])
        so = np.array([t[3] for t in ends])
        # start between the two claims, or at the one there is, or (neither) at the mirror of
        # the cell's other end: the true sets are symmetric about s = 0
        other = np.where(sign < 0, s_a["hi"][cell], s_a["lo"][cell])
        start_s = np.where(np.isnan(sa), so, np.where(np.isnan(so), sa, 0.5 * (sa + so)))
        start_s = np.where(np.isnan(start_s), -other, start_s)
        boundary, status = _ik_boundaries(oracle, g, d_panel[cell], z[cell], start_s, sign, settings.tolerance_ik_m)
        for q, (c, end, a, o, kind) in enumerate(ends):
            b = boundary[q]
            ea = abs(a - b) if np.isfinite(a) and np.isfinite(b) else math.nan
            eo = abs(o - b) if np.isfinite(o) and np.isfinite(b) else math.nan
            if status[q] == "ok":
                a_ok, o_ok = bool(ea <= tol), bool(eo <= tol)  # False for NaN
            else:  # nothing reachable on the whole line: "no entry" is right
                a_ok, o_ok = bool(np.isnan(a)), bool(np.isnan(o))
            if kind == "ik":
                verdict = "authors" if a_ok else "ik"
            else:
                verdict = "both" if a_ok and o_ok else "authors" if a_ok else "ours" if o_ok else "neither"
            i, k = int(planes[c]), int(slices[c])
            records.append({
                "plane": i, "slice": k, "end": end, "kind": kind,
                "d_panel_m": float(d_panel[c]), "z_m": float(z[c]),
                "authors_y_mm": None if np.isnan(a) else float(alignment.y_from_s(i, a)),
                "authors_s_m": None if np.isnan(a) else float(a),
                "ours_s_m": None if np.isnan(o) else float(o),
                "ours_from": str(how[c]),
                "ik_s_m": None if not np.isfinite(b) else float(b),
                "ik_status": str(status[q]),
                "authors_error_mm": None if np.isnan(ea) else ea * 1e3,
                "ours_error_mm": None if np.isnan(eo) else eo * 1e3,
                "verdict": verdict,
                "authors_defects": flags.get((i, k, end), []),
            })
    # IK-only cells agree when each end is within tolerance of IK (an absent end: IK finds none)
    by_cell: dict = {}
    for r in records:
        if r["kind"] == "ik":
            by_cell.setdefault((r["plane"], r["slice"]), []).append(r["verdict"] == "authors")
    agree_ik = sum(all(v) for v in by_cell.values())
    disputed = [r for r in records if not (r["kind"] == "ik" and r["verdict"] == "authors")]
    verdicts: dict = {}
    for r in disputed:
        key = r["verdict"] if r["kind"] == "map" else "ik_only_" + r["verdict"]
        verdicts[key] = verdicts.get(key, 0) + 1
    return FileReport(m.name, alignment, True, "", fit_alignment(m, alignment.yaw_deg),
                      int(np.sum(has["lo"] | has["hi"])), cells_map, agree_map, disputed, verdicts, cells_ik, agree_ik,
                      spikes, signs, zeros, oracle.queries, time.perf_counter() - start, source)


def _skipped_file(m: AuthorsMap, alignment: Alignment, reason: str) -> FileReport:
    return FileReport(m.name, alignment, False, reason, fit_alignment(m, alignment.yaw_deg),
                      int(np.sum(m.has_lo | m.has_hi)), 0, 0, [], {}, 0, 0, readme_spikes(m), wrong_signs(m, alignment),
                      interior_zeros(m), 0, 0.0, "none")


@dataclasses.dataclass
class CompareReport:
    map_path: str | None
    authors_dir: str
    settings: CompareSettings
    oracle: str
    flange_to_panel_m: float
    duplicates: list
    files: list
    seconds: float

    def totals(self) -> dict:
        f = [r for r in self.files if r.compared]
        verdicts: dict = {}
        for r in f:
            for key, value in r.verdicts.items():
                verdicts[key] = verdicts.get(key, 0) + value
        compared = sum(r.cells_compared for r in f)
        agree = sum(r.cells_agree for r in f)
        ik_cells = sum(r.cells_ik_only for r in f)
        ik_agree = sum(r.cells_ik_only_agree for r in f)
        return {"cells_authors": sum(r.cells_authors for r in f), "cells_compared": compared, "cells_agree": agree,
                "agree_fraction": agree / compared if compared else None,
                "cells_ik_only": ik_cells, "cells_ik_only_agree": ik_agree,
                "ik_only_agree_fraction": ik_agree / ik_cells if ik_cells else None,
                "ends_disputed": sum(len(r.ends_disputed) for r in f), "verdicts": verdicts,
                "authors_spikes": sum(len(r.spikes) for r in self.files),
                "authors_wrong_signs": sum(len(r.wrong_signs) for r in self.files),
                "authors_zeros_between": sum(len(r.interior_zeros["between"]) for r in self.files),
                "authors_half_entries": sum(len(r.interior_zeros["half"]) for r in self.files),
                "duplicates": [list(p) for p in self.duplicates]}

    def to_json(self) -> dict:
        def clean(value):
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, (list, tuple)):
                return [clean(v) for v in value]
            if isinstance(value, np.floating):
                return clean(float(value))
            if isinstance(value, np.integer):
                return int(value)
            return value

        return clean({
            "map": self.map_path, "authors_dir": self.authors_dir, "oracle": self.oracle, "arm": self.settings.arm,
            "tolerance_mm": self.settings.tolerance_m * 1e3,
            "flange_to_panel_m": self.flange_to_panel_m,
            "alignment": {
                "point": "flange", "tip_distance_m": AUTHORS_TIP_M, "plane_step_m": AUTHORS_PLANE_STEP_M,
                "d_flange_m": "plane_scale * (tip_distance_m - plane_step_m * plane)",
                "z_m": f"{AUTHORS_SHOULDER_Z_M} + {AUTHORS_SLICE_STEP_M} * (slice - {AUTHORS_SHOULDER_SLICE})",
                "s_m": "(y_mm / 1000 - d_flange_m * sin(yaw)) / cos(yaw)",
                "files": {r.name: dataclasses.asdict(r.alignment) for r in self.files},
                "fits": {r.name: r.fit for r in self.files},
            },
            "totals": self.totals(),
            "files": [
                {"name": r.name, "yaw_deg": r.alignment.yaw_deg, "compared": r.compared, "reason": r.reason,
                 "our_source": r.our_source, "cells_authors": r.cells_authors, "cells_compared": r.cells_compared,
                 "cells_agree": r.cells_agree, "cells_ik_only": r.cells_ik_only,
                 "cells_ik_only_agree": r.cells_ik_only_agree, "verdicts": r.verdicts, "disputed": r.ends_disputed,
                 "spikes": [list(x) for x in r.spikes], "wrong_signs": [list(x) for x in r.wrong_signs],
                 "zeros_between": [list(x) for x in r.interior_zeros["between"]],
                 "half_entries": [list(x) for x in r.interior_zeros["half"]],
                 "ik_queries": r.ik_queries, "seconds": r.seconds}
                for r in self.files
            ],
            "seconds": self.seconds,
        })

    def table(self) -> str:
        ours = "our map " + str(self.map_path) if self.map_path else "IK boundaries (no map given)"
        lines = [f"authors' maps in {self.authors_dir} against {ours}; agreement within "
                 f"{self.settings.tolerance_m * 1e3:g} mm; their flange point + {self.flange_to_panel_m:.4f} m = our panel",
                 f"oracle: {self.oracle}"]
        lines.append("alignment (fit of a ball's chords to each file's uncut planes 0..12; nominal: plane 0 at "
                     f"{AUTHORS_TIP_M} m, slice 12 at z = {AUTHORS_SHOULDER_Z_M} m, radius 800 mm, flange 126 mm):")
        lines.append(f"{'file':>12} {'yaw_deg':>8} {'c_f':>7} {'step_mm':>8} {'fit_step':>8} {'ctr_plane':>9} "
                     f"{'ctr_slice':>9} {'R_mm':>7} {'L_mm':>6} {'rms_mm':>6}")
        for r in self.files:
            a, f = r.alignment, r.fit
            lines.append(f"{r.name:>12} {a.yaw_deg:8.1f} {a.plane_scale:7.4f} {50 * a.plane_scale:8.2f} "
                         f"{f['plane_step_mm']:8.2f} {f['centre_plane']:9.2f} {f['centre_slice']:9.2f} "
                         f"{f['ball_radius_mm']:7.1f} {f['flange_offset_mm']:6.1f} {f['rms_mm']:6.2f}")
        lines.append("")
        lines.append(f"{'file':>12} {'yaw_deg':>7} {'cells':>6} {'on_map':>6} {'agree':>6} {'agree%':>7} {'disp':>5} "
                     f"{'ours':>5} {'them':>5} {'both':>4} {'nthr':>4} {'ik_only':>7} {'agree%':>7} {'spike':>5} "
                     f"{'sign':>4} {'zero':>4} {'half':>4}")
        for r in self.files:
            v = r.verdicts
            if not r.compared:
                lines.append(f"{r.name:>12} {r.alignment.yaw_deg:7.1f} {r.cells_authors:6d}  not compared: {r.reason} "
                             f"(spikes {len(r.spikes)}, wrong signs {len(r.wrong_signs)}, zeros "
                             f"{len(r.interior_zeros['between'])}, half entries {len(r.interior_zeros['half'])})")
                continue
            disp = sum(1 for x in r.ends_disputed if x["kind"] == "map")
            lines.append(f"{r.name:>12} {r.alignment.yaw_deg:7.1f} {r.cells_authors:6d} {r.cells_compared:6d} "
                         f"{r.cells_agree:6d} {_pct(r.cells_agree, r.cells_compared):>7} {disp:5d} {v.get('ours', 0):5d} "
                         f"{v.get('authors', 0):5d} {v.get('both', 0):4d} {v.get('neither', 0):4d} {r.cells_ik_only:7d} "
                         f"{_pct(r.cells_ik_only_agree, r.cells_ik_only):>7} {len(r.spikes):5d} {len(r.wrong_signs):4d} "
                         f"{len(r.interior_zeros['between']):4d} {len(r.interior_zeros['half']):4d}")
        t = self.totals()
        lines.append(f"{'all':>12} {'':>7} {t['cells_authors']:6d} {t['cells_compared']:6d} {t['cells_agree']:6d} "
                     f"{_pct(t['cells_agree'], t['cells_compared']):>7} {'':>5} {t['verdicts'].get('ours', 0):5d} "
                     f"{t['verdicts'].get('authors', 0):5d} {t['verdicts'].get('both', 0):4d} "
                     f"{t['verdicts'].get('neither', 0):4d} {t['cells_ik_only']:7d} "
                     f"{_pct(t['cells_ik_only_agree'], t['cells_ik_only']):>7} {t['authors_spikes']:5d} "
                     f"{t['authors_wrong_signs']:4d} {t['authors_zeros_between']:4d} {t['authors_half_entries']:4d}")
        if self.duplicates:
            lines.append("byte-identical files: " + ", ".join(f"{a} = {b}" for a, b in self.duplicates))
        lines.append("(cells: the authors' cells with an entry; on_map: cells where our map has a value (a node within 1 "
                     "mm, or all four nodes around); agree: both ends within the tolerance; disp: ends outside it, "
                     "settled by an IK boundary search on the line: ours / them / both / nthr(neither) = the side IK "
                     "confirms; ik_only: the authors' cells our map cannot speak for (between a node with and one "
                     "without intervals, or off our grid), and the share IK confirms; spike: the README's > 150 mm "
                     "jumps; sign: ends on the wrong side of the line's centre; zero: zero ends between entries along "
                     "z; half: cells with one end zero)")
        shown = 0
        total = sum(len(r.ends_disputed) for r in self.files)
        for r in self.files:
            for rec in r.ends_disputed:
                if shown >= 25:
                    break
                defects = ",".join(rec["authors_defects"]) or "-"
                a = "none" if rec["authors_s_m"] is None else f"{rec['authors_s_m']:+.4f}"
                o = "none" if rec["ours_s_m"] is None else f"{rec['ours_s_m']:+.4f}"
                b = "none" if rec["ik_s_m"] is None else f"{rec['ik_s_m']:+.4f}"
                lines.append(f"  {r.name} plane {rec['plane']:2d} slice {rec['slice']:2d} {rec['end']}: authors s {a} m, "
                             f"ours {o} ({rec['ours_from']}), IK {b} ({rec['ik_status']}) -> {rec['verdict']}; "
                             f"authors' defects: {defects}")
                shown += 1
        if total > shown:
            lines.append(f"  ... {total - shown} more disputed ends in --json")
        return "\n".join(lines)


def _pct(a: int, b: int) -> str:
    return f"{100.0 * a / b:.1f}%" if b else "n/a"


_WORKER: dict = {}


def _init(contents, spec, settings, offset):
    _WORKER.update(contents=contents, spec=spec, settings=settings, offset=offset)


def _run_one(job):
    m, alignment = job
    w = _WORKER
    return _compare_file(m, alignment, w["contents"], w["spec"], w["settings"], w["offset"])


def compare_with_authors(map_path: str | None, authors_dir: str, *, urdf_path: str | None = None,
                         settings: CompareSettings = CompareSettings(), allow_urdf_mismatch: bool = False,
                         contents=None) -> CompareReport:
    """Compares (see the module docstring). With a map (path or contents): the map's outermost
    interval ends on each of the authors' lines (a node, or bilinear between nodes), IK settling
    each end that differs by more than the tolerance. Without: every authors' end against IK."""
    from hwall_py.maps.mapfile import read_map

    start = time.perf_counter()
    settings.validate()
    maps = read_authors_maps(authors_dir)
    path = urdf_path or default_urdf_path()
    if contents is None and map_path is not None:
        contents = read_map(map_path)
    if contents is not None:
        if contents.roll_free:
            raise ValueError("the authors' maps hold the board's roll fixed; compare a roll-fixed map (roll_free false)")
        sha = urdf_sha256(path)
        if sha != contents.robot.urdf_sha256 and not allow_urdf_mismatch:
            raise ValueError(f"the map was built from a URDF with SHA-256 {contents.robot.urdf_sha256}, but '{path}' "
                             f"has {sha}: pass the URDF the map was built from (--urdf)")
        from hwall_py.mapcheck.check import behind_wall_margin_from_build
        options = IkOptions(roll_free=False, joint_limit_margin_rad=float(contents.joint_limit_margin_rad),
                            behind_wall_margin_m=behind_wall_margin_from_build(contents.build_settings),
                            restarts=settings.restarts)
    else:
        options = IkOptions(roll_free=False, restarts=settings.restarts)
    offset = flange_to_panel_m(path)
    if settings.arm == "authors":
        spec = IkOracleSpec(path, options=options, seed=settings.seed, joint_heights_m=AUTHORS_JOINT_HEIGHTS_M,
                            tip_height_m=AUTHORS_FLANGE_HEIGHT_M + offset)
    else:
        spec = IkOracleSpec(path, options=options, seed=settings.seed)
    duplicates = duplicate_files(maps)
    copies = {}  # file -> the file it copies; ori_2_f is the known stand-in, so it is the copy
    for first, second in duplicates:
        copy, original = (first, second) if first == "ori_2_f.txt" else (second, first)
        copies.setdefault(copy, original)
    jobs, skipped = [], []
    for m in maps:
        alignment = ALIGNMENTS[m.name]
        if m.name in copies:
            skipped.append(_skipped_file(m, alignment, f"byte copy of {copies[m.name]}; the -30 deg map is missing"))
            continue
        if contents is not None and np.min(np.abs(np.asarray(contents.yaw_samples_rad) - alignment.yaw_rad)) > 1e-6:
            skipped.append(_skipped_file(m, alignment, f"our map has no {alignment.yaw_deg:g} deg sample"))
            continue
        jobs.append((m, alignment))
    results: dict = {}
    n_jobs = min(int(settings.jobs), len(jobs))
    if n_jobs <= 1:
        _init(contents, spec, settings, offset)
        for job in jobs:
            results[job[0].name] = _run_one(job)
    else:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        with concurrent.futures.ProcessPoolExecutor(n_jobs, mp_context=multiprocessing.get_context(method),
                                                    initializer=_init, initargs=(contents, spec, settings, offset)) as pool:
            for report in pool.map(_run_one, jobs):
                results[report.name] = report
    files = [results.get(m.name) or next(s for s in skipped if s.name == m.name) for m in maps]
    return CompareReport(map_path, authors_dir, settings, spec.describe(), offset, duplicates, files,
                         time.perf_counter() - start)


__all__ = ["ALIGNMENTS", "Alignment", "AuthorsMap", "CompareReport", "CompareSettings", "compare_with_authors",
           "default_authors_dir", "duplicate_files", "fit_alignment", "flange_to_panel_m", "interior_zeros",
           "read_authors_map", "read_authors_maps", "readme_spikes", "wrong_signs"]
