"""The session report: per-touch figures from a Recording, a summary table and plots.

A touch is one target_id of a static wall or door target: the time from the first target
message with that id to the next target of another id (or none), stretched to the end of
any true contact that began in it. A touch the user never reached (an unreachable wall, the
board stays away) still is a row, with no contact figures.

Conventions (docs/session_report.md):
- true normal force f_true = -f_Panel.z of /hwall/sim/truth: the palm's push on the board
  along the inward normal, positive into the board, like the controller's f_perp;
- statuses count at their stamps and hold until the next one (sample and hold): "at the true
  contact onset" means the last status stamped at or before it;
- deflection d = n_ref . (p_ref - p): how far the board gave way into the wall from where the
  controller wants it, positive into the wall (p measured, p_ref reference, n_ref the
  reference's normal);
- detection delay = the controller's contact onset (status.contact_time, its state time) minus
  the first true force sample at or above the contact threshold.

`python -m hwall_py.session.report RECORDING.npz --report-dir DIR` re-runs it on a saved
recording.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hwall_py.session.record import Recording

MODE_NAMES = {0: "IDLE", 1: "APPROACH", 2: "HOLD", 3: "DOOR", 4: "UNREACHABLE", 5: "SAFE_STOP"}
MODE_HOLD, MODE_DOOR = 2, 3
KIND_NAMES = {1: "wall", 2: "door"}
DEFAULT_CONTACT_THRESHOLD_N = 3.0
# Door samples count as "the swing" once the door has opened this far at the contact point:
# before, the hand is still pressing the door's closed rest (no k*dx to compare with).
DOOR_SWING_MIN_DX_M = 1e-3
# Closing faster than this (m/s at the contact point) is the closer's work after release,
# not the door's law under the hand.
DOOR_CLOSING_RATE_MPS = 0.01
# The door target's tolerance (issue 5): |f - k dx| within 5 % of k dx, or 0.5 N.
DOOR_TOLERANCE_FRACTION = 0.05
DOOR_TOLERANCE_N = 0.5
# The true force beside the door law: its triangular-window mean over +-10 ms (as in
# bench_haptic_controller's door figures).
DOOR_FORCE_HALF_WINDOW_S = 0.010
# Quasi-static pushes for the estimators' force RMS (issue 5: 2 to 40 N, board nearly still).
QUASI_STATIC_FORCE_RANGE_N = (2.0, 40.0)
QUASI_STATIC_SPEED_MPS = 0.01
# The palm's first touch of the board is an impact: a spike of the true force lasting a
# millisecond or two, then the push builds up. The force "passes the threshold" where it
# stays at or above it for this long (the detection budget of issue 5), and the push's peak
# is that of its mean over PUSH_WINDOW_S (the status' period), beside the raw 1 kHz peak.
CROSSING_DWELL_S = 0.005
PUSH_WINDOW_S = 0.010
# A stiffness fit needs this many hold samples over this much force.
FIT_MIN_SAMPLES = 5
FIT_MIN_FORCE_SPAN_N = 3.0


@dataclass
class Touch:
    target_id: int
    kind: str                      # "wall" or "door"
    t_begin_s: float
    t_end_s: float
    reachable: bool | None         # None: no status named this target
    touched: bool                  # a true contact began within the touch
    contact_onset_s: float = math.nan
    in_place: bool | None = None   # board_arrived at the true onset (None: no contact)
    contact_speed_mps: float = math.nan
    peak_force_true_n: float = math.nan      # of the 10 ms mean: the push
    peak_force_true_raw_n: float = math.nan  # of the 1 kHz samples: impacts included
    peak_force_observer_n: float = math.nan
    peak_force_static_n: float = math.nan
    deflection_mm: float = math.nan      # at the peak true force (statuses in contact)
    deflection_max_mm: float = math.nan  # the largest over the contact (impact transients too)
    stiffness_n_per_m: float = math.nan  # walls: fitted from deflection against true force
    threshold_crossed_s: float = math.nan
    detected_s: float = math.nan
    detection_delay_ms: float = math.nan
    palm_to_contact_point_mm: float = math.nan  # closest approach of the true palm
    # Doors only.
    door_stiffness_n_per_m: float = math.nan
    door_final_deg: float = math.nan   # at the end of the last true contact
    door_max_deg: float = math.nan
    door_error_max_n: float = math.nan  # max |f_true - (k dx + b dx')| across the swing
    door_error_pct: float = math.nan   # that error in % of k dx (where 5 % of k dx > 0.5 N)
    door_within_tolerance: bool | None = None
    notes: list[str] = field(default_factory=list)


@dataclass
class SessionSummary:
    touches: list[Touch]
    contact_threshold_n: float
    threshold_source: str
    duration_s: float
    counts: dict[str, int]
    dropped: dict[str, int | None]
    longest_gap_s: dict[str, float]
    contact_speed_p99_mps: float
    detection_delay_max_ms: float
    force_rms_observer_n: float
    force_rms_static_n: float
    quasi_static_samples: int
    faults: list[list]
    meta: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        return _finite_or_none(data)


def _finite_or_none(value):
    """JSON has no NaN: non-finite numbers become null."""
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def true_normal_force_n(recording: Recording) -> np.ndarray:
    return -recording.truth["f_panel_n"][:, 2]


def _held_index(t_series: np.ndarray, t_query) -> np.ndarray:
    """Index of the last sample stamped at or before each query time (-1: none yet)."""
    return np.searchsorted(t_series, t_query, side="right") - 1


def _runs(values: np.ndarray) -> list[tuple[int, int]]:
    """[begin, end) index ranges of the runs of equal consecutive values."""
    if len(values) == 0:
        return []
    change = np.flatnonzero(values[1:] != values[:-1]) + 1
    begins = np.concatenate(([0], change))
    ends = np.concatenate((change, [len(values)]))
    return list(zip(begins.tolist(), ends.tolist()))


def contact_episodes(recording: Recording) -> list[tuple[float, float]]:
    """(onset, end) times of the true contact runs; end is the first sample out of contact
    (or the last sample when the recording ends in contact)."""
    t, contact = recording.truth["t_s"], recording.truth["in_contact"]
    episodes = []
    for begin, end in _runs(contact):
        if contact[begin]:
            episodes.append((float(t[begin]), float(t[min(end, len(t) - 1)])))
    return episodes


def touch_windows(recording: Recording) -> list[tuple[int, int, float, float]]:
    """(target_id, kind, t_begin, t_end) per touch, in order of first appearance. Runs of the
    same id (even interrupted) merge into one touch."""
    tg = recording.target
    _, t_last = recording.time_span_s()
    windows: dict[int, list] = {}
    key = tg["target_id"] * 8 + tg["kind"]
    for begin, end in _runs(key):
        kind = int(tg["kind"][begin])
        if kind not in KIND_NAMES:
            continue
        target_id = int(tg["target_id"][begin])
        t_begin = float(tg["t_s"][begin])
        t_end = float(tg["t_s"][end]) if end < len(tg["t_s"]) else t_last
        if target_id in windows:
            windows[target_id][3] = t_end
        else:
            windows[target_id] = [target_id, kind, t_begin, t_end]
    # A contact that began inside a touch belongs to it until it ends.
    for onset, end in contact_episodes(recording):
        for w in windows.values():
            if w[2] <= onset < w[3]:
                w[3] = max(w[3], end)
    return [tuple(w) for w in windows.values()]


def _moving_mean(t_s: np.ndarray, values: np.ndarray, window_s: float) -> np.ndarray:
    """Centred running mean over window_s of a regularly sampled series (the series itself
    when shorter than the window)."""
    if len(t_s) < 2:
        return values
    samples = max(1, int(round(window_s / float(np.median(np.diff(t_s))))))
    if samples <= 1 or len(values) < samples:
        return values
    return np.convolve(values, np.ones(samples) / samples, mode="valid")


def _sustained_crossing_s(t_s: np.ndarray, f_n: np.ndarray, threshold_n: float) -> float:
    """Start of the first run of samples at or above the threshold that lasts CROSSING_DWELL_S
    (NaN if none does)."""
    above = f_n >= threshold_n
    period_s = float(np.median(np.diff(t_s))) if len(t_s) > 1 else 0.0
    for begin, end in _runs(above):
        if above[begin] and t_s[end - 1] - t_s[begin] + period_s >= CROSSING_DWELL_S - 1e-9:
            return float(t_s[begin])
    return math.nan


def _fit_stiffness_n_per_m(force_n: np.ndarray, deflection_m: np.ndarray) -> float:
    """k of deflection = c + force / k, least squares; NaN without enough spread."""
    if len(force_n) < FIT_MIN_SAMPLES or np.ptp(force_n) < FIT_MIN_FORCE_SPAN_N:
        return math.nan
    slope, _ = np.polyfit(force_n, deflection_m, 1)
    return 1.0 / slope if slope > 0.0 else math.inf


def touch_statuses(recording: Recording, target_id: int, t_begin_s: float, t_end_s: float) -> np.ndarray:
    """Indices of the statuses of a touch: those naming its target, within its window (plus
    0.5 s: the status follows the target a tick late)."""
    st = recording.status
    return np.flatnonzero((st["target_id"] == target_id) & (st["t_s"] >= t_begin_s) & (st["t_s"] <= t_end_s + 0.5))


def in_true_contact(recording: Recording, status_idx: np.ndarray, f_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of the given statuses, those at which the hand truly touched the board, and the true
    normal force at each of them (interpolated between truth samples)."""
    st, tr = recording.status, recording.truth
    if not len(status_idx) or not recording.rows("truth"):
        return status_idx[:0], np.zeros(0)
    t = st["t_s"][status_idx]
    held = _held_index(tr["t_s"], t)
    contact = (held >= 0) & tr["in_contact"][np.clip(held, 0, None)]
    return status_idx[contact], np.interp(t[contact], tr["t_s"], f_true)


def deflection_m(recording: Recording, status_idx: np.ndarray) -> np.ndarray:
    """n_ref . (p_ref - p) at the given statuses: positive when the board gave way into the wall."""
    st = recording.status
    return np.einsum("ij,ij->i", st["n_ref"][status_idx], st["p_ref_m"][status_idx] - st["p_panel_m"][status_idx])


def stiffness_samples(recording: Recording, c_idx: np.ndarray, f_n: np.ndarray, threshold_n: float) -> np.ndarray:
    """Which of the statuses in contact measure the hold's stiffness: HOLD, the force at or
    above the threshold and the board nearly still (not the impact or its ringing)."""
    st = recording.status
    return ((st["mode"][c_idx] == MODE_HOLD) & (f_n >= threshold_n)
            & (st["panel_speed_mps"][c_idx] <= QUASI_STATIC_SPEED_MPS))


def analyse_touch(recording: Recording, window: tuple[int, int, float, float], threshold_n: float,
                  f_true: np.ndarray) -> Touch:
    target_id, kind, t_begin, t_end = window
    st, tr, tg = recording.status, recording.truth, recording.target
    in_tg = (tg["target_id"] == target_id) & (tg["kind"] == kind)
    in_tr = (tr["t_s"] >= t_begin) & (tr["t_s"] <= t_end)
    s_idx = touch_statuses(recording, target_id, t_begin, t_end)
    reachable = bool(np.mean(st["reachable"][s_idx]) > 0.5) if len(s_idx) else None
    touch = Touch(target_id=target_id, kind=KIND_NAMES[kind], t_begin_s=t_begin, t_end_s=t_end,
                  reachable=reachable, touched=False)
    if not len(s_idx):
        touch.notes.append("no status refers to this target")

    # Closest approach of the true palm to the predicted contact point(s) of this target.
    tr_idx = np.flatnonzero(in_tr)
    if len(tr_idx) and np.any(in_tg):
        tg_t = tg["t_s"][in_tg]
        held = np.clip(_held_index(tg_t, tr["t_s"][tr_idx]), 0, None)
        gap = np.linalg.norm(tr["p_palm_m"][tr_idx] - tg["p_contact_m"][in_tg][held], axis=1)
        touch.palm_to_contact_point_mm = 1e3 * float(np.min(gap))

    touch.peak_force_observer_n = float(np.max(st["normal_force_n"][s_idx])) if len(s_idx) else math.nan
    touch.peak_force_static_n = float(np.max(st["normal_force_static_n"][s_idx])) if len(s_idx) else math.nan

    onsets = [onset for onset, _ in contact_episodes(recording) if t_begin <= onset < t_end]
    if not onsets:
        return touch
    touch.touched = True
    touch.contact_onset_s = onsets[0]
    touch.peak_force_true_raw_n = float(np.max(f_true[tr_idx]))
    touch.peak_force_true_n = float(np.max(_moving_mean(tr["t_s"][tr_idx], f_true[tr_idx], PUSH_WINDOW_S)))

    # Board in place and its speed: the last status before the hand arrived.
    i = int(_held_index(st["t_s"], onsets[0]))
    if i >= 0 and st["target_id"][i] == target_id:
        touch.in_place = bool(st["board_arrived"][i])
        touch.contact_speed_mps = float(st["panel_speed_mps"][i])
    else:
        touch.in_place = False
        touch.notes.append("no status of this target before the contact onset")

    # Detection delay: the true force passes the threshold (to stay), first status in contact.
    crossed = tr_idx[f_true[tr_idx] >= threshold_n]
    if len(crossed):
        touch.threshold_crossed_s = _sustained_crossing_s(tr["t_s"][tr_idx], f_true[tr_idx], threshold_n)
        if math.isnan(touch.threshold_crossed_s):
            touch.notes.append(f"the true force passed {threshold_n:g} N only in spikes shorter than "
                               f"{1e3 * CROSSING_DWELL_S:g} ms")
    detected = s_idx[st["in_contact"][s_idx]]
    if len(detected):
        j = detected[0]
        onset = st["contact_time_s"][j]
        touch.detected_s = float(onset if onset >= 0.0 else st["t_s"][j])
    elif len(crossed):
        touch.notes.append("the controller never detected the contact")
    if not len(crossed) and len(detected):
        touch.notes.append(f"contact detected but the true force never reached {threshold_n:g} N")
    touch.detection_delay_ms = 1e3 * (touch.detected_s - touch.threshold_crossed_s)

    # Deflection over the statuses in true contact.
    c_idx, f_at = in_true_contact(recording, s_idx, f_true)
    d_m = deflection_m(recording, c_idx)
    if len(c_idx):
        touch.deflection_mm = 1e3 * float(d_m[np.argmax(f_at)])
        touch.deflection_max_mm = 1e3 * float(np.max(d_m))
    if kind == 1:
        fit = stiffness_samples(recording, c_idx, f_at, threshold_n)
        touch.stiffness_n_per_m = _fit_stiffness_n_per_m(f_at[fit], d_m[fit])
    else:
        _door_figures(touch, recording, tg["door_k_n_per_m"][in_tg], tg["door_b_n_s_per_m"][in_tg], c_idx, f_true)
    return touch


def _window_triangular_at(t_s: np.ndarray, values: np.ndarray, at_s: np.ndarray, half_window_s: float) -> np.ndarray:
    """Triangular-window mean of values about each time in at_s: weight 1 - |t - at| /
    (half_window_s + one sample) within half_window_s. Like a mean it keeps the impulse of
    DART's contact flicker; its small end weights keep an event the window only half covers
    from moving the result (bench_haptic_controller's door figures use the same window)."""
    step_s = float(np.median(np.diff(t_s))) if len(t_s) > 1 else 1.0
    out = np.empty(len(at_s))
    # Edges half a sample wide of the window, so that rounding of the sample times does not
    # take a sample on one side and drop its mirror on the other.
    lo = np.searchsorted(t_s, at_s - half_window_s - 0.5 * step_s, side="left")
    hi = np.searchsorted(t_s, at_s + half_window_s + 0.5 * step_s, side="right")
    for i, (a, b) in enumerate(zip(lo, hi)):
        if b <= a:
            out[i] = np.nan
            continue
        w = np.clip(1.0 - np.abs(t_s[a:b] - at_s[i]) / (half_window_s + step_s), 0.0, None)
        out[i] = float(np.dot(w, values[a:b]) / np.sum(w))
    return out


def _door_figures(touch: Touch, recording: Recording, k_values: np.ndarray, b_values: np.ndarray,
                  c_idx: np.ndarray, f_true: np.ndarray) -> None:
    """The door's law is f = k dx + b dx' (the paper's f = k dx plus the door's damper),
    compared over the swing: while the door opens or rests under the hand, not while the
    closer shuts it after the hand lets go (the closer, not the law, sets that speed). The
    true force is its triangular-window mean over +-10 ms: DART's palm contact alternates
    between zero and double impulses from one step to the next, which averages out."""
    st = recording.status
    if len(k_values):
        touch.door_stiffness_n_per_m = float(np.median(k_values))
    damping = float(np.median(b_values)) if len(b_values) else 0.0
    if len(c_idx):
        touch.door_final_deg = math.degrees(float(st["door_angle_rad"][c_idx[-1]]))
        touch.door_max_deg = math.degrees(float(np.max(st["door_angle_rad"][c_idx])))
    dx = st["door_displacement_m"][c_idx]
    swing = (st["mode"][c_idx] == MODE_DOOR) & (dx > DOOR_SWING_MIN_DX_M)
    if not np.any(swing):
        touch.notes.append("the door did not swing while touched")
        return
    t_s = st["t_s"][c_idx]
    rate_mps = np.gradient(dx, t_s) if len(dx) > 1 else np.zeros_like(dx)
    swing &= rate_mps > -DOOR_CLOSING_RATE_MPS
    if not np.any(swing):
        touch.notes.append("the door did not open while touched")
        return
    f_n = _window_triangular_at(recording.truth["t_s"], f_true, t_s, DOOR_FORCE_HALF_WINDOW_S)
    no_truth = swing & ~np.isfinite(f_n)
    if np.any(no_truth):
        touch.notes.append(f"{int(np.sum(no_truth))} door swing statuses had no truth samples within "
                           f"{1e3 * DOOR_FORCE_HALF_WINDOW_S:g} ms and were left out")
        swing &= np.isfinite(f_n)
        if not np.any(swing):
            return
    spring_n = touch.door_stiffness_n_per_m * dx[swing]
    law_n = spring_n + damping * rate_mps[swing]
    error_n = np.abs(f_n[swing] - law_n)
    touch.door_error_max_n = float(np.max(error_n))
    relative = spring_n * DOOR_TOLERANCE_FRACTION > DOOR_TOLERANCE_N
    if np.any(relative):
        touch.door_error_pct = 100.0 * float(np.max(error_n[relative] / spring_n[relative]))
    allowed = np.maximum(DOOR_TOLERANCE_FRACTION * spring_n, DOOR_TOLERANCE_N)
    touch.door_within_tolerance = bool(np.all(error_n <= allowed))


def contact_threshold(recording: Recording) -> tuple[float, str]:
    value = recording.meta.get("contact_threshold_n")
    if value is not None and math.isfinite(float(value)) and float(value) > 0.0:
        return float(value), str(recording.meta.get("threshold_source", "recording meta"))
    return DEFAULT_CONTACT_THRESHOLD_N, f"default {DEFAULT_CONTACT_THRESHOLD_N:g} N (not in the recording)"


def analyse(recording: Recording) -> SessionSummary:
    threshold_n, source = contact_threshold(recording)
    f_true = true_normal_force_n(recording)
    touches = [analyse_touch(recording, w, threshold_n, f_true) for w in touch_windows(recording)]
    speeds = [t.contact_speed_mps for t in touches if t.touched and math.isfinite(t.contact_speed_mps)]
    delays = [t.detection_delay_ms for t in touches if math.isfinite(t.detection_delay_ms)]
    rms_observer, rms_static, samples = _quasi_static_force_rms(recording, f_true)
    t0, t1 = recording.time_span_s()
    return SessionSummary(
        touches=touches, contact_threshold_n=threshold_n, threshold_source=source, duration_s=t1 - t0,
        counts={s: recording.rows(s) for s in ("status", "truth", "target")},
        dropped={s: recording.dropped(s) for s in ("status", "truth", "target")},
        longest_gap_s={s: recording.longest_gap_s(s) for s in ("status", "truth", "target")},
        contact_speed_p99_mps=float(np.percentile(speeds, 99)) if speeds else math.nan,
        detection_delay_max_ms=float(np.max(delays)) if delays else math.nan,
        force_rms_observer_n=rms_observer, force_rms_static_n=rms_static, quasi_static_samples=samples,
        faults=[list(f) for f in recording.meta.get("faults", []) if f[1]],
        meta={k: v for k, v in recording.meta.items() if k != "faults"})


def _quasi_static_force_rms(recording: Recording, f_true: np.ndarray) -> tuple[float, float, int]:
    """RMS of each estimator's f_perp minus the true force over the statuses of a static hold
    in true contact with 2..40 N and the board nearly still."""
    st = recording.status
    c_idx, f_at = in_true_contact(recording, np.arange(recording.rows("status")), f_true)
    lo, hi = QUASI_STATIC_FORCE_RANGE_N
    use = ((st["mode"][c_idx] == MODE_HOLD) & (f_at >= lo) & (f_at <= hi)
           & (st["panel_speed_mps"][c_idx] <= QUASI_STATIC_SPEED_MPS))
    if not np.any(use):
        return math.nan, math.nan, 0

    def rms(estimate):
        return float(np.sqrt(np.mean((estimate[c_idx[use]] - f_at[use]) ** 2)))

    return rms(st["normal_force_n"]), rms(st["normal_force_static_n"]), int(np.sum(use))


# ----------------------------------------------------------------------------- the table

def _num(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "inf" if value == math.inf else "-"
    return format(value, fmt)


def _yes(value) -> str:
    return "-" if value is None else ("yes" if value else "NO")


# (header, unit, cell of a Touch)
_COLUMNS = [
    ("touch", "", lambda t: str(t.target_id)),
    ("kind", "", lambda t: t.kind),
    ("reach", "", lambda t: "-" if t.reachable is None else ("yes" if t.reachable else "no")),
    ("touched", "", lambda t: "yes" if t.touched else "no"),
    ("in place", "", lambda t: _yes(t.in_place)),
    ("speed", "mm/s", lambda t: _num(1e3 * t.contact_speed_mps, ".1f")),
    ("F true", "N", lambda t: _num(t.peak_force_true_n, ".1f")),
    ("F spike", "N", lambda t: _num(t.peak_force_true_raw_n, ".1f")),
    ("F obs", "N", lambda t: _num(t.peak_force_observer_n, ".1f")),
    ("F stat", "N", lambda t: _num(t.peak_force_static_n, ".1f")),
    ("defl", "mm", lambda t: _num(t.deflection_mm, ".2f")),
    ("k fit", "kN/m", lambda t: _num(t.stiffness_n_per_m / 1e3, ".1f")),
    ("delay", "ms", lambda t: _num(t.detection_delay_ms, ".1f")),
    ("palm gap", "mm", lambda t: _num(t.palm_to_contact_point_mm, ".0f")),
    ("door", "deg", lambda t: _num(t.door_final_deg, ".1f")),
    ("door err", "N", lambda t: _num(t.door_error_max_n, ".2f")),
    ("door err", "%", lambda t: _num(t.door_error_pct, ".1f")),
]


def format_table(summary: SessionSummary) -> str:
    rows = [[h for h, _, _ in _COLUMNS], [u for _, u, _ in _COLUMNS]]
    rows += [[cell(t) for _, _, cell in _COLUMNS] for t in summary.touches]
    widths = [max(len(r[i]) for r in rows) for i in range(len(_COLUMNS))]
    lines = []
    for n, r in enumerate(rows):
        cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1])] + [c.rjust(w) for c, w in zip(r[2:], widths[2:])]
        lines.append("  ".join(cells).rstrip())
        if n == 1:
            lines.append("-" * len(lines[0]))
    return "\n".join(lines)


def format_summary(summary: SessionSummary) -> str:
    touches = summary.touches
    walls = [t for t in touches if t.kind == "wall"]
    reached = [t for t in touches if t.touched]
    lines = [
        f"session {summary.meta.get('session_name', summary.meta.get('session', '?'))}: {summary.duration_s:.1f} s sim time; "
        f"{len(touches)} touches ({len(walls)} wall, {len(touches) - len(walls)} door), "
        f"{sum(bool(t.reachable) for t in touches)} reachable, {len(reached)} touched, "
        f"{sum(bool(t.in_place) for t in reached)} with the board in place first",
        f"contact threshold {summary.contact_threshold_n:g} N ({summary.threshold_source}); messages "
        + ", ".join(_stream_text(summary, s) for s in summary.counts),
        "",
        format_table(summary),
        "",
        f"contact_speed_p99_mps: {_num(summary.contact_speed_p99_mps, '.4f')}",
        f"contact_detect_ms (max): {_num(summary.detection_delay_max_ms, '.1f')}",
        f"force_rms_n_observer: {_num(summary.force_rms_observer_n, '.3f')}  "
        f"force_rms_n_static: {_num(summary.force_rms_static_n, '.3f')}  "
        f"(static holds 2..40 N, {summary.quasi_static_samples} status samples)",
    ]
    doors = [t for t in touches if t.door_within_tolerance is not None]
    if doors:
        lines.append("door within 5 % (or 0.5 N) of k dx + b dx' across the swing: "
                     + ", ".join(f"touch {t.target_id} {_yes(t.door_within_tolerance)}" for t in doors))
    for t in touches:
        for note in t.notes:
            lines.append(f"note: touch {t.target_id}: {note}")
    for time_s, text in summary.faults:
        lines.append(f"fault at {time_s:.3f} s: {text}")
    return "\n".join(lines)


def _stream_text(summary: SessionSummary, stream: str) -> str:
    missing = summary.dropped[stream]
    return (f"{stream} {summary.counts[stream]} (longest gap {1e3 * summary.longest_gap_s[stream]:.0f} ms"
            + (f", {missing} missing" if missing is not None else "") + ")")


# ----------------------------------------------------------------------------- plots

_MODE_COLOURS = {1: "#cfe2f3", 2: "#fce5cd", 3: "#d9ead3", 4: "#e0e0e0", 5: "#f4cccc"}


def _figure(rows: int = 1, height_in: float = 5.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, height_in), dpi=110)
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _shade_modes(ax, recording: Recording, t0: float) -> list:
    from matplotlib.patches import Patch

    st = recording.status
    seen = set()
    for begin, end in _runs(st["mode"]):
        mode = int(st["mode"][begin])
        if mode not in _MODE_COLOURS:
            continue
        t_end = st["t_s"][end] if end < len(st["t_s"]) else st["t_s"][-1]
        ax.axvspan(st["t_s"][begin] - t0, t_end - t0, color=_MODE_COLOURS[mode], lw=0, zorder=0)
        seen.add(mode)
    return [Patch(color=_MODE_COLOURS[m], label=MODE_NAMES[m]) for m in sorted(seen)]


def plot_force_time(recording: Recording, summary: SessionSummary, path: Path) -> None:
    fig, (ax,) = _figure(height_in=5.5)
    t0, _ = recording.time_span_s()
    st, tr = recording.status, recording.truth
    patches = _shade_modes(ax, recording, t0)
    ax.plot(tr["t_s"] - t0, true_normal_force_n(recording), color="k", lw=1.0, label="true (simulator)")
    ax.plot(st["t_s"] - t0, st["normal_force_n"], color="tab:blue", lw=1.0, label="momentum observer")
    ax.plot(st["t_s"] - t0, st["normal_force_static_n"], color="tab:red", lw=0.8, ls="--", label="static pinv(J^T)")
    ax.axhline(summary.contact_threshold_n, color="grey", lw=0.6, ls=":", label="contact threshold")
    for t in summary.touches:
        ax.annotate(f"{t.kind} {t.target_id}", (t.t_begin_s - t0, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(2, -10), textcoords="offset points", fontsize=8)
    ax.set_xlabel("time (s, sim)")
    ax.set_ylabel("normal force into the board (N)")
    ax.set_title("Normal force on the board: truth and the two estimates; shading: controller mode")
    ax.legend(handles=ax.get_legend_handles_labels()[0] + patches, loc="upper right", fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path)


def _contact_samples(recording: Recording, touch: Touch, mode: int) -> tuple[np.ndarray, np.ndarray]:
    """The touch's statuses in true contact and in the given mode, and the true force at them."""
    s_idx = touch_statuses(recording, touch.target_id, touch.t_begin_s, touch.t_end_s)
    c_idx, f = in_true_contact(recording, s_idx, true_normal_force_n(recording))
    keep = recording.status["mode"][c_idx] == mode
    return c_idx[keep], f[keep]


def plot_deflection(recording: Recording, summary: SessionSummary, path: Path) -> None:
    fig, (ax,) = _figure()
    drawn = False
    for t in summary.touches:
        if t.kind != "wall" or not t.touched:
            continue
        c_idx, f = _contact_samples(recording, t, MODE_HOLD)
        if not len(c_idx):
            continue
        d = deflection_m(recording, c_idx)
        fit = stiffness_samples(recording, c_idx, f, summary.contact_threshold_n)
        label = f"touch {t.target_id}"
        if math.isfinite(t.stiffness_n_per_m):
            label += f": k = {t.stiffness_n_per_m / 1e3:.1f} kN/m"
        points = ax.plot(f[fit], 1e3 * d[fit], ".", ms=4, label=label)
        colour = points[0].get_color()
        ax.plot(f[~fit], 1e3 * d[~fit], "o", ms=3, mfc="none", color=colour, alpha=0.5)
        if math.isfinite(t.stiffness_n_per_m) and t.stiffness_n_per_m > 0:
            slope, offset = np.polyfit(f[fit], d[fit], 1)
            line_f = np.array([f[fit].min(), f[fit].max()])
            ax.plot(line_f, 1e3 * (offset + slope * line_f), color=colour, lw=1.0)
        drawn = True
    if not drawn:
        ax.text(0.5, 0.5, "no static wall held in contact", ha="center", transform=ax.transAxes)
    ax.set_xlabel("true normal force (N)")
    ax.set_ylabel("deflection n . (p_ref - p) (mm)")
    ax.set_title("Static walls: board deflection against force in HOLD; dots: board still (< 10 mm/s), "
                 "fitted; rings: moving")
    if drawn:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)


def plot_door(recording: Recording, summary: SessionSummary, path: Path) -> None:
    fig, (ax,) = _figure()
    drawn = False
    for t in summary.touches:
        if t.kind != "door" or not t.touched:
            continue
        c_idx, f = _contact_samples(recording, t, MODE_DOOR)
        if not len(c_idx):
            continue
        dx = recording.status["door_displacement_m"][c_idx]
        # The same window as the door's figures (_door_figures): no contact flicker.
        f = _window_triangular_at(recording.truth["t_s"], true_normal_force_n(recording),
                                  recording.status["t_s"][c_idx], DOOR_FORCE_HALF_WINDOW_S)
        points = ax.plot(1e3 * dx, f, ".", ms=3, label=f"door {t.target_id}: true force (+-10 ms triangular mean)")
        if math.isfinite(t.door_stiffness_n_per_m):
            line = np.array([0.0, max(dx.max(), 0.0)])
            ax.plot(1e3 * line, t.door_stiffness_n_per_m * line, color=points[0].get_color(), lw=1.0,
                    label=f"k dx, k = {t.door_stiffness_n_per_m:g} N/m")
        drawn = True
    if not drawn:
        ax.text(0.5, 0.5, "no door touched", ha="center", transform=ax.transAxes)
    else:
        ax.legend(fontsize=8)
    ax.set_xlabel("door displacement dx at the contact point (mm)")
    ax.set_ylabel("true normal force (N)")
    ax.set_title("Doors: force against displacement and the door's spring f = k dx")
    fig.tight_layout()
    fig.savefig(path)


def plot_board_path(recording: Recording, summary: SessionSummary, path: Path) -> None:
    fig, axes = _figure(rows=3, height_in=8.0)
    t0, _ = recording.time_span_s()
    st, tr, tg = recording.status, recording.truth, recording.target
    active = np.isin(tg["kind"], list(KIND_NAMES))
    for axis, ax in enumerate(axes):
        _shade_modes(ax, recording, t0)
        ax.plot(st["t_s"] - t0, st["p_panel_m"][:, axis], color="tab:blue", lw=1.2, label="board (measured)")
        ax.plot(st["t_s"] - t0, st["p_ref_m"][:, axis], color="tab:cyan", lw=0.8, ls="--", label="board reference")
        contact = np.where(active, tg["p_contact_m"][:, axis], np.nan)
        ax.step(tg["t_s"] - t0, contact, where="post", color="tab:orange", lw=1.0, label="predicted contact point")
        ax.plot(tr["t_s"] - t0, tr["p_palm_m"][:, axis], color="k", lw=0.6, ls=":", label="palm (true)")
        for t in summary.touches:
            if t.touched:
                ax.axvline(t.contact_onset_s - t0, color="tab:red", lw=0.6)
        ax.set_ylabel(f"{'xyz'[axis]} in iiwa_link_0 (m)")
    axes[0].set_title("Board path against the predicted contact point (red lines: true contact onsets)")
    axes[0].legend(fontsize=8, loc="upper right", ncol=2)
    axes[-1].set_xlabel("time (s, sim)")
    fig.tight_layout()
    fig.savefig(path)


PLOTS = {
    "force_time.png": plot_force_time,
    "deflection_force.png": plot_deflection,
    "door_force.png": plot_door,
    "board_path.png": plot_board_path,
}


def write_report(recording: Recording, report_dir: Path, quiet: bool = False) -> SessionSummary:
    """Analyses, prints the summary, writes summary.txt, summary.json and the plots."""
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    summary = analyse(recording)
    text = format_summary(summary)
    (report_dir / "summary.txt").write_text(text + "\n")
    (report_dir / "summary.json").write_text(json.dumps(summary.to_json(), indent=1) + "\n")
    for name, plot in PLOTS.items():
        plot(recording, summary, report_dir / name)
    if not quiet:
        print(text)
        print(f"report: {report_dir.resolve()} (summary.txt, summary.json, {', '.join(PLOTS)})")
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Report of a recorded hwall session (recording.npz).")
    parser.add_argument("recording", type=Path)
    parser.add_argument("--report-dir", type=Path, help="default: the recording's folder")
    args = parser.parse_args(argv)
    try:
        recording = Recording.load(args.recording)
    except (FileNotFoundError, ValueError) as error:
        print(f"report: {error}", file=sys.stderr)
        return 2
    write_report(recording, args.report_dir or args.recording.parent)
    return 0


if __name__ == "__main__":
    sys.exit(main())
