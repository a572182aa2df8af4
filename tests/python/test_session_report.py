"""The session report (hwall_py.session.report) on synthetic recordings whose answers are
known by construction, and the session runner's refusal of bad arguments.

The synthetic session: four targets in a row.
  1 static wall (yaw 30 deg), the board arrives at 1 s, the hand pushes 20 N from 2 s; the
    board gives 1 mm per 20 N (k = 20 kN/m) along its normal; the controller detects the
    contact DETECT_DELAY_S after the true force passes the threshold;
  2 static wall out of reach: the palm stops 0.1 m short of the contact point, no contact;
  3 static wall touched at 6.5 s while the board is still moving (it arrives at 7.5 s);
  4 door (k = 100 N/m): the hand swings it 0.2 m at the contact point, the true force being
    k dx plus a constant offset.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hwall_py.session import report as rp
from hwall_py.session.record import STREAMS, Recording, message_module
from hwall_py.session.run import failed_processes, find_contact_threshold, wall_timeout_s

WALL_K_N_PER_M = 20000.0
DOOR_K_N_PER_M = 100.0
DETECT_DELAY_S = 0.004
END_S = 12.0
# (target id, kind, begin, end, wall yaw deg, contact point)
TARGETS = [
    (1, 1, 0.0, 4.0, 30.0, (0.80, 0.10, 0.40)),
    (2, 1, 4.0, 6.0, 0.0, (0.50, 0.90, 0.40)),
    (3, 1, 6.0, 8.0, -15.0, (0.85, -0.20, 0.45)),
    (4, 2, 8.0, END_S, 0.0, (0.85, 0.10, 0.45)),
]


def _ramp(t, t0, t1):
    return np.clip((t - t0) / (t1 - t0), 0.0, 1.0)


IMPACT_S = (2.003, 2.005)  # between two statuses, so that only the truth sees it


def _truth_force_and_contact(t, door_offset_n, impact_spike_n=0.0):
    """True normal force (N) and contact flag at times t; with impact_spike_n, touch 1 begins
    with a 2 ms impact of that force."""
    f = np.zeros_like(t)
    contact = np.zeros(t.shape, dtype=bool)
    w1 = (t >= 2.0) & (t < 3.2)
    f[w1] = 20.0 * (_ramp(t[w1], 2.0, 2.4) - _ramp(t[w1], 2.8, 3.2))
    w3 = (t >= 6.5) & (t < 7.2)
    f[w3] = 10.0 * (_ramp(t[w3], 6.5, 6.7) - _ramp(t[w3], 7.0, 7.2))
    w4 = (t >= 8.5) & (t < 11.0)
    f[w4] = DOOR_K_N_PER_M * _door_dx(t[w4]) + door_offset_n * _ramp(t[w4], 8.5, 8.6)
    contact |= w1 | w3 | w4
    if impact_spike_n:
        f[(t >= IMPACT_S[0]) & (t < IMPACT_S[1])] = impact_spike_n
    return f, contact


def _door_dx(t):
    return 0.2 * _ramp(t, 8.6, 10.6)


def _target_at(t):
    for target_id, kind, begin, end, yaw_deg, point in TARGETS:
        if begin <= t < end or (t == end == END_S):
            return target_id, kind, math.radians(yaw_deg), np.array(point)
    raise AssertionError(t)


def synthetic_session(threshold_n=3.0, door_offset_n=1.0, meta_threshold=True, impact_spike_n=0.0) -> Recording:
    t_truth = np.round(np.arange(0.0, END_S + 1e-9, 0.001), 6)
    f_true, contact = _truth_force_and_contact(t_truth, door_offset_n, impact_spike_n)
    f_push, _ = _truth_force_and_contact(t_truth, door_offset_n)
    truth_rows = []
    for t, f, c in zip(t_truth, f_true, contact):
        target_id, _, yaw, point = _target_at(t)
        n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        gap_m = 0.0 if c else (0.1 if target_id == 2 else 0.3)
        palm = point + gap_m * n
        truth_rows.append((t, 0, 0.3, -0.2, -f, *palm, c))

    # The controller's contact onsets: DETECT_DELAY_S after the push's first sample at the threshold.
    onsets = []
    for begin, end in ((2.0, 3.2), (6.5, 7.2), (8.5, 11.0)):
        window = (t_truth >= begin) & (t_truth < end) & (f_push >= threshold_n)
        if np.any(window):  # else the controller never detects this contact
            onsets.append((t_truth[window][0] + DETECT_DELAY_S, end))

    status_rows = []
    for t in np.round(np.arange(0.0, END_S + 1e-9, 0.01), 6):
        target_id, kind, yaw, point = _target_at(t)
        n = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        f = float(np.interp(t, t_truth, f_true))
        detected = [(on, end) for on, end in onsets if on <= t < end]
        in_contact = bool(detected)
        contact_time = max([on for on, _ in onsets if on <= t], default=-1.0)
        arrived = {1: t >= 1.0, 2: False, 3: t >= 7.5, 4: t >= 8.2}[target_id]
        speed = {1: 0.2 * (t < 1.0), 2: 0.0, 3: 0.08 * (t < 7.5), 4: 0.0}[target_id]
        if kind == 2:
            mode, dx = 3, float(_door_dx(np.array(t)))
        else:
            mode, dx = (4 if target_id == 2 else (2 if in_contact else 1)), 0.0
        p_ref = point - dx * n
        deflection = f / WALL_K_N_PER_M if kind == 1 else 0.0
        p = p_ref - deflection * n
        status_rows.append((t, 0, mode, target_id, target_id != 2, 0, f + 0.1, 1.05 * f, in_contact, arrived,
                            *p, *n, *p_ref, *n, speed, dx / 0.5, dx, contact_time))

    target_rows = []
    for t in np.round(np.arange(0.0, END_S + 1e-9, 0.01), 6):
        target_id, kind, yaw, point = _target_at(t)
        door = (DOOR_K_N_PER_M, 0.0) if kind == 2 else (0.0, 0.0)  # undamped: the law is k dx
        target_rows.append((t, 0, kind, target_id, yaw, -1, *point, 0.85, -0.4, 0.45, 0.8, *door))
    meta = {"session": "synthetic", "faults": [[3.0, "target stale"], [3.5, ""]]}
    if meta_threshold:
        meta.update(contact_threshold_n=threshold_n, threshold_source="test")
    return Recording.from_rows({"status": status_rows, "truth": truth_rows, "target": target_rows}, meta)


@pytest.fixture(scope="module")
def summary():
    return rp.analyse(synthetic_session())


def _touch(summary, target_id):
    return next(t for t in summary.touches if t.target_id == target_id)


def test_touches_are_segmented_by_target_id(summary):
    assert [t.target_id for t in summary.touches] == [1, 2, 3, 4]
    assert [t.kind for t in summary.touches] == ["wall", "wall", "wall", "door"]
    assert [t.touched for t in summary.touches] == [True, False, True, True]
    assert [t.reachable for t in summary.touches] == [True, False, True, True]
    assert _touch(summary, 1).contact_onset_s == pytest.approx(2.0)
    assert _touch(summary, 4).contact_onset_s == pytest.approx(8.5)


def test_a_contact_running_past_the_target_change_stays_with_its_touch():
    recording = synthetic_session()
    # Target 1 ends while the hand still pushes (the contact lasts until 3.2 s).
    recording.target["target_id"][(recording.target["t_s"] >= 3.0) & (recording.target["t_s"] < 4.0)] = 2
    recording.target["kind"][(recording.target["t_s"] >= 3.0) & (recording.target["t_s"] < 4.0)] = 1
    touch = rp.analyse(recording).touches[0]
    assert touch.t_end_s == pytest.approx(3.2, abs=2e-3)
    assert touch.peak_force_true_n == pytest.approx(20.0)


def test_detection_delay_uses_the_recorded_threshold():
    for threshold_n in (3.0, 5.0):
        summary = rp.analyse(synthetic_session(threshold_n=threshold_n))
        for target_id in (1, 3, 4):
            touch = _touch(summary, target_id)
            assert touch.detection_delay_ms == pytest.approx(1e3 * DETECT_DELAY_S, abs=1e-6)
            assert touch.threshold_crossed_s >= touch.contact_onset_s


def test_an_impact_spike_is_not_the_threshold_crossing():
    summary = rp.analyse(synthetic_session(impact_spike_n=30.0))
    touch = _touch(summary, 1)
    assert touch.detection_delay_ms == pytest.approx(1e3 * DETECT_DELAY_S, abs=1e-6)
    assert touch.threshold_crossed_s > IMPACT_S[1]
    assert touch.peak_force_true_raw_n == pytest.approx(30.0)
    assert touch.peak_force_true_n == pytest.approx(20.0)  # the push's plateau


def test_a_touch_with_only_an_impact_above_the_threshold_says_so():
    recording = synthetic_session(impact_spike_n=30.0, threshold_n=25.0)
    touch = _touch(rp.analyse(recording), 1)
    assert math.isnan(touch.threshold_crossed_s) and math.isnan(touch.detection_delay_ms)
    assert any("only in spikes" in note for note in touch.notes)


def test_without_a_recorded_threshold_the_default_applies():
    summary = rp.analyse(synthetic_session(threshold_n=5.0, meta_threshold=False))
    assert summary.contact_threshold_n == rp.DEFAULT_CONTACT_THRESHOLD_N
    # The controller detected at 5 N, later than the 3 N default is crossed.
    assert _touch(summary, 1).detection_delay_ms > 1e3 * DETECT_DELAY_S + 5.0


def test_deflection_is_positive_into_the_wall_and_gives_the_stiffness(summary):
    touch = _touch(summary, 1)  # yaw 30 deg: the projection must use the board normal
    assert touch.deflection_mm == pytest.approx(1e3 * 20.0 / WALL_K_N_PER_M, rel=1e-6)
    assert touch.stiffness_n_per_m == pytest.approx(WALL_K_N_PER_M, rel=1e-6)
    assert touch.peak_force_true_n == pytest.approx(20.0)
    assert touch.peak_force_observer_n == pytest.approx(20.1)
    assert touch.peak_force_static_n == pytest.approx(21.0)


def test_an_impact_transient_does_not_enter_the_stiffness_fit():
    recording = synthetic_session()
    st = recording.status
    # Just after the detection the board rings: 5 mm deep while moving at 0.2 m/s.
    ring = np.flatnonzero((st["target_id"] == 1) & (st["mode"] == rp.MODE_HOLD))[:3]
    st["p_panel_m"][ring] -= 0.005 * st["n_ref"][ring]
    st["panel_speed_mps"][ring] = 0.2
    touch = rp.analyse(recording).touches[0]
    assert touch.stiffness_n_per_m == pytest.approx(WALL_K_N_PER_M, rel=1e-6)
    assert touch.deflection_mm == pytest.approx(1e3 * 20.0 / WALL_K_N_PER_M, rel=1e-6)  # at the peak force
    assert touch.deflection_max_mm > 5.0


def test_a_board_pulled_toward_the_user_has_negative_deflection():
    recording = synthetic_session()
    st = recording.status
    first = st["target_id"] == 1
    # Mirror the deflection: the board now comes out of the wall toward the hand.
    st["p_panel_m"][first] = 2.0 * st["p_ref_m"][first] - st["p_panel_m"][first]
    touch = rp.analyse(recording).touches[0]
    assert touch.deflection_mm <= 0.0
    assert touch.stiffness_n_per_m == math.inf  # deflection falls as the force rises


def test_board_in_place_and_speed_at_contact(summary):
    assert _touch(summary, 1).in_place is True and _touch(summary, 1).contact_speed_mps == 0.0
    assert _touch(summary, 3).in_place is False
    assert _touch(summary, 3).contact_speed_mps == pytest.approx(0.08)
    assert summary.contact_speed_p99_mps > 0.07


def test_unreachable_touch_has_no_contact_figures(summary):
    touch = _touch(summary, 2)
    assert not touch.reachable and not touch.touched and touch.in_place is None
    assert math.isnan(touch.peak_force_true_n) and math.isnan(touch.detection_delay_ms)
    assert touch.palm_to_contact_point_mm == pytest.approx(100.0)


def test_door_force_window_keeps_the_impulse_of_contact_flicker():
    # 20 N at 1 kHz, with DART's flicker: a contact point drops out for two steps and the
    # third makes up for it (17, 17, 0, 46 N: the same impulse). A flat 11-sample mean that
    # only half covers the event reads up to 2.4 N off (a 5-sample median 3 N); the triangular
    # window 0.51 N at most.
    t_s = np.arange(0.0, 0.2, 0.001)
    f_n = np.full(len(t_s), 20.0)
    f_n[100:104] = [17.0, 17.0, 0.0, 46.0]
    at_s = t_s[60:140]
    tri = rp._window_triangular_at(t_s, f_n, at_s, 0.010)
    assert np.max(np.abs(tri - 20.0)) < 0.6
    flat = np.array([f_n[(t_s >= a - 0.005 - 1e-9) & (t_s <= a + 0.005 + 1e-9)].mean() for a in at_s])
    assert np.max(np.abs(flat - 20.0)) > 2.0  # what the triangle is for
    # A ramp passes unchanged (the window is symmetric), and the weights are the triangle's.
    ramp = rp._window_triangular_at(t_s, 3.0 * t_s, at_s, 0.010)
    np.testing.assert_allclose(ramp, 3.0 * at_s, atol=1e-12)
    one = np.zeros(len(t_s))
    one[100] = 1.0
    weights = rp._window_triangular_at(t_s, one, np.array([t_s[100], t_s[105], t_s[110], t_s[111]]), 0.010)
    np.testing.assert_allclose(weights, np.array([11.0, 6.0, 1.0, 0.0]) / 121.0, atol=1e-12)


def test_door_force_window_without_truth_is_nan():
    t_s = np.arange(0.0, 0.1, 0.001)
    out = rp._window_triangular_at(t_s, np.ones(len(t_s)), np.array([0.05, 0.5]), 0.010)
    assert out[0] == pytest.approx(1.0) and math.isnan(out[1])


@pytest.mark.parametrize("offset_n", [1.0, 0.2])
def test_door_error_against_k_dx(offset_n):
    recording = synthetic_session(door_offset_n=offset_n)
    touch = _touch(rp.analyse(recording), 4)
    assert touch.door_stiffness_n_per_m == DOOR_K_N_PER_M
    # (the force window smooths the ramp's kinks by less than 1 % of the offset)
    assert touch.door_error_max_n == pytest.approx(offset_n, rel=1e-2)
    st = recording.status
    swing = (st["target_id"] == 4) & (st["door_displacement_m"] > rp.DOOR_SWING_MIN_DX_M) & (st["t_s"] < 11.0)
    spring_n = DOOR_K_N_PER_M * st["door_displacement_m"][swing]
    assert touch.door_error_pct == pytest.approx(100.0 * offset_n / spring_n[spring_n > 10.0].min(), rel=1e-6)
    # 0.2 N is inside the 0.5 N floor everywhere; 1 N exceeds 5 % of k dx below 20 N.
    assert touch.door_within_tolerance is (offset_n <= rp.DOOR_TOLERANCE_N)
    assert touch.door_max_deg == pytest.approx(math.degrees(0.2 / 0.5), rel=1e-6)


def test_quasi_static_force_rms(summary):
    # Observer: +0.1 N everywhere; static: +5 % of the true force.
    assert summary.force_rms_observer_n == pytest.approx(0.1, rel=1e-6)
    assert 0.1 < summary.force_rms_static_n <= 0.05 * 20.0
    assert summary.faults == [[3.0, "target stale"]]


def test_report_files_and_round_trip(tmp_path):
    recording = synthetic_session()
    recording.save(tmp_path / "rec.npz")
    loaded = Recording.load(tmp_path / "rec.npz")
    for stream in ("status", "truth", "target"):
        for name, value in getattr(recording, stream).items():
            np.testing.assert_array_equal(getattr(loaded, stream)[name], value)
    summary = rp.write_report(loaded, tmp_path / "report", quiet=True)
    for name in ("summary.txt", "summary.json", *rp.PLOTS):
        assert (tmp_path / "report" / name).stat().st_size > 0, name
    data = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert [t["target_id"] for t in data["touches"]] == [1, 2, 3, 4]
    assert data["touches"][1]["peak_force_true_n"] is None  # NaN is not JSON
    text = (tmp_path / "report" / "summary.txt").read_text()
    table = text.split("\n\n")[1].splitlines()
    assert len(table) == 3 + len(summary.touches)
    assert table[0].split()[:3] == ["touch", "kind", "reach"]
    # Right-aligned columns: every touch row ends where the header row ends.
    assert {len(line) for line in table[3:]} == {len(table[0])}


def _with_user(recording: Recording, offset_m: float, confidence: float = 1.0) -> Recording:
    """The recording with a 30 Hz user stream: the truth's palm shifted by offset_m along y."""
    t = np.round(np.arange(0.0, END_S, 1.0 / 30.0), 6)
    palm = np.stack([np.interp(t, recording.truth["t_s"], recording.truth["p_palm_m"][:, k]) for k in range(3)], axis=1)
    palm[:, 1] += offset_m
    user = {"t_s": t, "seq": np.arange(len(t)), "p_palm_m": palm, "confidence": np.full(len(t), confidence)}
    return Recording(status=recording.status, truth=recording.truth, target=recording.target, meta=recording.meta,
                     user=user)


def test_the_tracked_palm_error_at_first_contact_is_the_user_stream_against_the_truth(tmp_path):
    # No user stream (an older recording): no figure.
    plain = rp.analyse(synthetic_session())
    assert all(math.isnan(t.palm_tracked_error_mm) for t in plain.touches)
    assert math.isnan(plain.palm_tracked_error_max_mm)
    # A palm tracked 25 mm off along y: 25 mm at every touch that has a contact onset.
    summary = rp.analyse(_with_user(synthetic_session(), 0.025))
    touched = [t for t in summary.touches if math.isfinite(t.contact_onset_s)]
    assert touched
    for t in touched:
        assert t.palm_tracked_error_mm == pytest.approx(25.0, abs=1e-6)
    assert summary.palm_tracked_error_max_mm == pytest.approx(25.0, abs=1e-6)
    assert "palm trk" in rp.format_summary(summary)
    # Confidence 0 (no hand: the positions are held): no figure.
    untracked = rp.analyse(_with_user(synthetic_session(), 0.025, confidence=0.0))
    assert math.isnan(untracked.palm_tracked_error_max_mm)
    # The user stream survives a save and a load.
    recording = _with_user(synthetic_session(), 0.025)
    recording.save(tmp_path / "rec.npz")
    loaded = Recording.load(tmp_path / "rec.npz")
    for name, value in recording.user.items():
        np.testing.assert_array_equal(loaded.user[name], value)


def test_a_recording_missing_a_column_is_refused():
    recording = synthetic_session()
    status = dict(recording.status)
    del status["board_arrived"]
    with pytest.raises(ValueError, match="board_arrived"):
        Recording(status=status, truth=recording.truth, target=recording.target)


def test_stream_gaps_and_missing_sequence_numbers():
    recording = synthetic_session()
    keep = np.ones(recording.rows("truth"), dtype=bool)
    keep[1000:1010] = False
    truth = {k: v[keep] for k, v in recording.truth.items()}
    gappy = Recording(status=recording.status, truth=truth, target=recording.target)
    assert gappy.longest_gap_s("truth") == pytest.approx(0.011)
    assert recording.longest_gap_s("truth") == pytest.approx(0.001)
    assert gappy.dropped("truth") is None  # seq all 0: not numbered
    truth["seq"] = np.flatnonzero(keep) + 1  # numbered by the publisher: 10 numbers missing
    assert Recording(status=recording.status, truth=truth, target=recording.target).dropped("truth") == 10


def test_modes_and_kinds_are_the_generated_messages_constants():
    msg = message_module()
    assert rp.MODE_NAMES[msg.HapticStatus.HOLD] == "HOLD" and rp.MODE_HOLD == msg.HapticStatus.HOLD
    assert rp.MODE_NAMES[msg.HapticStatus.SAFE_STOP] == "SAFE_STOP" and rp.MODE_DOOR == msg.HapticStatus.DOOR
    assert rp.KIND_NAMES == {msg.HapticTarget.STATIC_WALL: "wall", msg.HapticTarget.DOOR: "door"}


def test_colocation_is_the_board_before_the_hand(summary):
    # The synthetic board sits at its reference, the contact point, before the push.
    touch = _touch(summary, 1)
    assert touch.colocation_mm == pytest.approx(0.0, abs=1e-9)
    assert _touch(summary, 2).colocation_mm != _touch(summary, 2).colocation_mm  # NaN: never touched


# ------------------------------------------------------------------ benchmark = report

BENCH = Path(__file__).resolve().parents[2] / "build" / "bench" / "bench_haptic_controller"


def _csv_recording(folder: Path, threshold_n: float) -> Recording:
    """A recording written by bench_haptic_controller --recording (hwall::sim::LoopRecording)."""
    rows = {}
    for stream, columns in STREAMS.items():
        lines = (folder / f"{stream}.csv").read_text().splitlines()
        expected = [name if width == 1 else f"{name}*{width}" for name, width in columns.items()]
        assert lines[0].split(",") == expected, f"{stream}.csv columns"
        rows[stream] = [tuple(float(v) for v in line.split(",")) for line in lines[1:]]
    return Recording.from_rows(rows, {"contact_threshold_n": threshold_n, "threshold_source": "bench"})


def _assert_same(report_value, bench_value, name):
    if isinstance(bench_value, float) and math.isnan(bench_value):
        assert isinstance(report_value, float) and math.isnan(report_value), name
    else:
        assert report_value == bench_value, f"{name}: report {report_value!r}, benchmark {bench_value!r}"


@pytest.mark.parametrize("run", [["--touches", "2", "--session-only"], ["--door-only"]], ids=["walls", "door"])
def test_benchmark_and_report_agree_on_the_same_recording(tmp_path, run):
    """A closed-loop run of the benchmark (the demo's rig, hwall::sim::ClosedLoop) written as a
    recording: the report's figures from it equal the benchmark's, exactly."""
    assert BENCH.is_file(), f"{BENCH} is missing: `make build` builds it"
    out = subprocess.run([str(BENCH), *run, "--recording", str(tmp_path)], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "# rig (touch session and door): " in out.stdout and "sim.yaml (the demo's rig, unchanged)" in out.stdout
    bench = json.loads((tmp_path / "figures.json").read_text())
    summary = rp.analyse(_csv_recording(tmp_path, bench["contact_threshold_n"]))
    assert len(summary.touches) == len(bench["touches"]) >= 1
    assert any(t.touched for t in summary.touches)
    for name in ("contact_speed_p99_mps", "detection_delay_max_ms", "force_rms_observer_n", "force_rms_static_n",
                 "quasi_static_samples"):
        _assert_same(getattr(summary, name), bench[name], name)
    for touch, figures in zip(summary.touches, bench["touches"]):
        assert touch.target_id == figures["target_id"]
        for name, value in figures.items():
            if name in ("in_place", "reachable", "door_within_tolerance"):
                _assert_same(getattr(touch, name), None if value < 0 else bool(value), name)
            elif name != "target_id":
                _assert_same(getattr(touch, name), value, f"touch {touch.target_id} {name}")


def test_runner_refuses_a_missing_session_file(tmp_path):
    missing = tmp_path / "no_such_session.yaml"
    run = subprocess.run([sys.executable, "-m", "hwall_py.session.run", "--session", str(missing),
                          "--report-dir", str(tmp_path / "report")], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert "no such file" in run.stderr and str(missing) in run.stderr
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "report").exists()


def test_runner_refuses_a_session_that_is_not_a_mapping(tmp_path):
    bad = tmp_path / "list.yaml"
    bad.write_text("- just\n- a list\n")
    run = subprocess.run([sys.executable, "-m", "hwall_py.session.run", "--session", str(bad),
                          "--report-dir", str(tmp_path / "report")], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "YAML mapping" in run.stderr and "Traceback" not in run.stderr


def test_runner_helpers():
    log = ("[sim-1] process has died [pid 12, exit code -11, cmd hwall_sim_node].\n"
           "[targets-3] process has died [pid 14, exit code 0, cmd targets].\n"
           "=====REQUIRED process [controller-2] has died!\n"
           "process has died [pid 13, exit code 1, cmd hwall_controller_node].\n")
    assert failed_processes(log) == ["sim-1 (exit code -11)", "controller-2 (exit code 1)"]
    assert failed_processes(log.replace("exit code 1,", "exit code 0,").replace("-11", "0")) == []
    params = {"/sim/contact_threshold_N": 9.0, "/hwall_controller/contact_threshold_N": 4.0, "/x": 1}
    assert find_contact_threshold(list(params), params.get) == (4.0, "parameter /hwall_controller/contact_threshold_N")
    assert find_contact_threshold(["/x"], params.get)[0] is None
    assert wall_timeout_s(40.0, 1.0) == 40.0 * 3 + 60
    assert wall_timeout_s(40.0, 0.5) == 40.0 * 2 * 3 + 60
    assert wall_timeout_s(40.0, 0.0) == 40.0 * 3 + 60
