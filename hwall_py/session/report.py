"""The session report: per-touch figures from a Recording, a summary table and plots.

Every figure comes from hwall_py._core.eval, the C++ implementation of the touch metrics
(cpp/core/include/hwall/eval/touch_metrics.hpp) that bench_haptic_controller uses too, so
that the report and the benchmark agree on the same recording. The definitions are in
docs/session_report.md ("Definitions"); in short:
- a touch is one target_id of a static wall or door target: from its first message to the
  next target of another id (or none), stretched to the end of a true contact that began in it;
- true normal force f_true = -f_Panel.z of /hwall/sim/truth, judged through a centred
  5-sample median (DART's palm contact flickers);
- statuses count at their stamps and hold until the next one (sample and hold);
- deflection d = n_ref . (p_ref - p), positive into the wall;
- detection delay = the controller's contact onset (status.contact_time, its state time) minus
  the first truth sample whose median is at or above the contact threshold.
This module keeps the presentation: the table, the summary text and the plots. The mode and
kind values come from the generated messages (hwall.msg.HapticStatus, HapticTarget).

`hwall report RECORDING.npz [--report-dir DIR]` re-runs it on a saved recording, and
`hwall report --bag SESSION.bag` on a rosbag of the session (hwall_py.session.bag).
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hwall_py import _core
from hwall_py.session.record import Recording, message_module
from hwall_py.session.report_cli import DEFAULT_CONTACT_THRESHOLD_N

_msg = message_module()
HapticStatus, HapticTarget = _msg.HapticStatus, _msg.HapticTarget
# The controller's modes by their message constants (HapticStatus.HOLD, ...).
MODE_NAMES = {getattr(HapticStatus, name): name
              for name in ("IDLE", "APPROACH", "HOLD", "DOOR", "UNREACHABLE", "SAFE_STOP")}
MODE_HOLD, MODE_DOOR = HapticStatus.HOLD, HapticStatus.DOOR
KIND_NAMES = {HapticTarget.STATIC_WALL: "wall", HapticTarget.DOOR: "door"}


def metrics_params(threshold_n: float = DEFAULT_CONTACT_THRESHOLD_N) -> "_core.eval.MetricsParams":
    """The metric definitions' parameters (their defaults are the C++ ones) for a threshold."""
    return _core.eval.MetricsParams(hold_mode=MODE_HOLD, door_mode=MODE_DOOR, wall_kind=HapticTarget.STATIC_WALL,
                                    door_kind=HapticTarget.DOOR, contact_threshold_n=threshold_n)


_DEFAULTS = metrics_params()
# The tolerances of the definitions, for the text and the tests (read from the C++ defaults).
DOOR_SWING_MIN_DX_M = _DEFAULTS.door_swing_min_dx_m
DOOR_CLOSING_RATE_MPS = _DEFAULTS.door_closing_rate_mps
DOOR_TOLERANCE_FRACTION = _DEFAULTS.door_tolerance_fraction
DOOR_TOLERANCE_N = _DEFAULTS.door_tolerance_n
DOOR_FORCE_HALF_WINDOW_S = _DEFAULTS.door_half_window_s
FORCE_MEDIAN_SAMPLES = _DEFAULTS.force_median_samples
QUASI_STATIC_SPEED_MPS = _DEFAULTS.quasi_static_speed_mps
FIT_MAX_SPEED_MPS = _DEFAULTS.fit_max_speed_mps


@dataclass
class Touch:
    target_id: int
    kind: str                      # "wall" or "door"
    t_begin_s: float
    t_end_s: float
    reachable: bool | None         # None: no status named this target
    touched: bool                  # a true contact began within the touch
    contact_onset_s: float = math.nan
    in_place: bool | None = None   # board_arrived in the last status before the true onset (None: no contact)
    contact_speed_mps: float = math.nan
    colocation_mm: float = math.nan           # board centre - contact point, last status before the onset
    colocation_normal_mm: float = math.nan    # its part along n_ref (> 0: in front of the wall)
    colocation_inplane_mm: float = math.nan
    peak_force_true_n: float = math.nan      # of the median-filtered truth: the push
    peak_force_true_raw_n: float = math.nan  # of the 1 kHz samples: impacts included
    peak_force_observer_n: float = math.nan
    peak_force_static_n: float = math.nan
    deflection_mm: float = math.nan      # at the peak true force (statuses in contact)
    deflection_max_mm: float = math.nan  # the largest over the contact (impact transients too)
    stiffness_n_per_m: float = math.nan  # walls: fitted from deflection against true force
    threshold_crossed_s: float = math.nan
    threshold_crossed_raw_s: float = math.nan
    detected_s: float = math.nan
    detection_delay_ms: float = math.nan
    palm_to_contact_point_mm: float = math.nan  # closest approach of the true palm
    # The last /hwall/user palm before the true onset (what the controller and the target source
    # had) against the true palm at that message's stamp; nan: no user stream, or confidence 0 then.
    palm_tracked_error_mm: float = math.nan
    # Doors only.
    door_stiffness_n_per_m: float = math.nan
    door_final_deg: float = math.nan   # at the end of the last true contact
    door_max_deg: float = math.nan
    door_error_max_n: float = math.nan  # max |f_true - (k dx + b dx')| across the swing
    door_error_pct: float = math.nan   # that error in % of k dx (where 5 % of k dx > 0.5 N)
    door_within_tolerance: bool | None = None
    notes: list[str] = field(default_factory=list)


# The Touch fields copied from the binding's TouchMetrics (all but kind, a name here).
_FIGURES = [name for name in Touch.__dataclass_fields__ if name not in ("kind", "palm_tracked_error_mm")]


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
    palm_tracked_error_max_mm: float  # over the touches (nan: none has one)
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


def session_series(recording: Recording) -> "_core.eval.SessionSeries":
    """The recording's three streams as the C++ metrics' input."""
    return _core.eval.SessionSeries(status=recording.status, truth=recording.truth, target=recording.target)


def true_normal_force_n(recording: Recording) -> np.ndarray:
    """-f_Panel.z per truth sample, raw (for the force plot)."""
    return -recording.truth["f_panel_n"][:, 2]


def _runs(values: np.ndarray) -> list[tuple[int, int]]:
    """[begin, end) index ranges of the runs of equal consecutive values (mode shading)."""
    if len(values) == 0:
        return []
    change = np.flatnonzero(values[1:] != values[:-1]) + 1
    begins = np.concatenate(([0], change))
    ends = np.concatenate((change, [len(values)]))
    return list(zip(begins.tolist(), ends.tolist()))


def _window_triangular_at(t_s: np.ndarray, values: np.ndarray, at_s: np.ndarray, half_window_s: float) -> np.ndarray:
    """Triangular-window mean of values about each time in at_s (the door's true force; C++
    hwall::eval::triangularMeanAt)."""
    return _core.eval.triangular_mean_at(np.asarray(t_s, dtype=float), np.asarray(values, dtype=float),
                                         np.asarray(at_s, dtype=float), float(half_window_s))


def _touch_of(metrics) -> Touch:
    touch = Touch(kind=KIND_NAMES.get(metrics.kind, str(metrics.kind)),
                  **{name: getattr(metrics, name) for name in _FIGURES})
    touch.notes = list(touch.notes)
    return touch


def contact_threshold(recording: Recording) -> tuple[float, str]:
    value = recording.meta.get("contact_threshold_n")
    if value is not None and math.isfinite(float(value)) and float(value) > 0.0:
        return float(value), str(recording.meta.get("threshold_source", "recording meta"))
    return DEFAULT_CONTACT_THRESHOLD_N, f"default {DEFAULT_CONTACT_THRESHOLD_N:g} N (not in the recording)"


def palm_tracked_error_mm(recording: Recording, t_s: float) -> float:
    """The last user-stream palm at or before t_s against the truth's palm at that message's
    stamp (linear between the truth's samples), in mm; nan when there is no such message, its
    confidence is 0 (no hand: the positions are held) or the truth does not cover its stamp."""
    user, truth = recording.user, recording.truth
    i = int(np.searchsorted(user["t_s"], t_s, side="right")) - 1
    if i < 0 or not user["confidence"][i] > 0.0 or len(truth["t_s"]) < 2:
        return math.nan
    t_u = float(user["t_s"][i])
    if not truth["t_s"][0] <= t_u <= truth["t_s"][-1]:
        return math.nan
    p_true = np.array([np.interp(t_u, truth["t_s"], truth["p_palm_m"][:, k]) for k in range(3)])
    return float(1e3 * np.linalg.norm(user["p_palm_m"][i] - p_true))


def analyse(recording: Recording) -> SessionSummary:
    threshold_n, source = contact_threshold(recording)
    metrics = _core.eval.analyse_session(session_series(recording), metrics_params(threshold_n))
    t0, t1 = recording.time_span_s()
    touches = [_touch_of(m) for m in metrics.touches]
    for t in touches:
        if math.isfinite(t.contact_onset_s):
            t.palm_tracked_error_mm = palm_tracked_error_mm(recording, t.contact_onset_s)
    errors = [t.palm_tracked_error_mm for t in touches if math.isfinite(t.palm_tracked_error_mm)]
    return SessionSummary(
        touches=touches, contact_threshold_n=threshold_n, threshold_source=source,
        palm_tracked_error_max_mm=max(errors) if errors else math.nan,
        duration_s=t1 - t0,
        counts={s: recording.rows(s) for s in ("status", "truth", "target")},
        dropped={s: recording.dropped(s) for s in ("status", "truth", "target")},
        longest_gap_s={s: recording.longest_gap_s(s) for s in ("status", "truth", "target")},
        contact_speed_p99_mps=metrics.contact_speed_p99_mps,
        detection_delay_max_ms=metrics.detection_delay_max_ms,
        force_rms_observer_n=metrics.force_rms_observer_n, force_rms_static_n=metrics.force_rms_static_n,
        quasi_static_samples=metrics.quasi_static_samples,
        faults=[list(f) for f in recording.meta.get("faults", []) if f[1]],
        meta={k: v for k, v in recording.meta.items() if k != "faults"})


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
    ("coloc", "mm", lambda t: _num(t.colocation_mm, ".1f")),
    ("F true", "N", lambda t: _num(t.peak_force_true_n, ".1f")),
    ("F spike", "N", lambda t: _num(t.peak_force_true_raw_n, ".1f")),
    ("F obs", "N", lambda t: _num(t.peak_force_observer_n, ".1f")),
    ("F stat", "N", lambda t: _num(t.peak_force_static_n, ".1f")),
    ("defl", "mm", lambda t: _num(t.deflection_mm, ".2f")),
    ("k fit", "kN/m", lambda t: _num(t.stiffness_n_per_m / 1e3, ".1f")),
    ("delay", "ms", lambda t: _num(t.detection_delay_ms, ".1f")),
    ("palm gap", "mm", lambda t: _num(t.palm_to_contact_point_mm, ".0f")),
    ("palm trk", "mm", lambda t: _num(t.palm_tracked_error_mm, ".0f")),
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
        f"palm_tracked_contact_error_mm (max): {_num(summary.palm_tracked_error_max_mm, '.1f')}  "
        f"(/hwall/user's palm at the true onset vs the true palm; {summary.meta.get('tracking', '?')} tracking)",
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


class _PlotData:
    """What the plots draw, from the same C++ definitions as the figures."""

    def __init__(self, recording: Recording, threshold_n: float):
        series = session_series(recording)
        params = metrics_params(threshold_n)
        self.recording = recording
        self.f_at_status_n = _core.eval.true_force_at_statuses(series, params)
        self.contact = _core.eval.true_contact_at_statuses(series)
        self.deflection_m = _core.eval.deflection_m(series)
        self.fit = _core.eval.stiffness_sample_mask(series, self.f_at_status_n, self.contact.astype(np.int64), params)

    def contact_samples(self, touch: Touch, mode: int) -> np.ndarray:
        """Indices of the touch's statuses in true contact and in the given mode."""
        st = self.recording.status
        lag_s = _DEFAULTS.status_lag_s
        return np.flatnonzero((st["target_id"] == touch.target_id) & (st["t_s"] >= touch.t_begin_s)
                              & (st["t_s"] <= touch.t_end_s + lag_s) & self.contact & (st["mode"] == mode))


def plot_deflection(recording: Recording, summary: SessionSummary, path: Path) -> None:
    fig, (ax,) = _figure()
    drawn = False
    data = _PlotData(recording, summary.contact_threshold_n)
    for t in summary.touches:
        if t.kind != "wall" or not t.touched:
            continue
        c_idx = data.contact_samples(t, MODE_HOLD)
        if not len(c_idx):
            continue
        f, d, fit = data.f_at_status_n[c_idx], data.deflection_m[c_idx], data.fit[c_idx]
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
    data = _PlotData(recording, summary.contact_threshold_n)
    for t in summary.touches:
        if t.kind != "door" or not t.touched:
            continue
        c_idx = data.contact_samples(t, MODE_DOOR)
        if not len(c_idx):
            continue
        dx = recording.status["door_displacement_m"][c_idx]
        # The same window as the door's figures: no contact flicker.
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
    from hwall_py.session.report_cli import main as cli_main

    return cli_main(argv)


if __name__ == "__main__":
    sys.exit(main())
