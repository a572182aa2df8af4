"""The figures the issue-11 benchmarks print (bench_faults, bench_quick_users, bench_soak and
bench_haptic_controller's realistic/ideal pairs): short runs of each, checking that every
figure the issue names is printed as a `name: number` line (scripts/run-benchmarks collects
those), the realistic rig's beside the ideal rig's, and that the runs describe the rigs they
say (sim.yaml and sim_ideal.yaml unchanged)."""

import re
import subprocess
from pathlib import Path

import pytest

BUILD = Path(__file__).resolve().parents[2] / "build" / "bench"
FIGURE = re.compile(r"^([a-z0-9_]+): ([-+0-9.eE]+|nan|inf)(\s|$)", re.MULTILINE)


def _run(name, *args, timeout=900):
    exe = BUILD / name
    assert exe.is_file(), f"{exe} is missing: `make build` builds it"
    out = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out.stdout, {m.group(1): float(m.group(2)) for m in FIGURE.finditer(out.stdout)}


def test_bench_faults_prints_a_row_per_fault_on_both_rigs():
    stdout, figures = _run("bench_faults", "--only", "state_dropout_5ms")
    assert "sim.yaml (the demo's rig, unchanged)" in stdout
    assert "sim_ideal.yaml (the ideal rig, unchanged)" in stdout
    for name in ("faults_handled_pct", "ideal_faults_handled_pct", "fault_state_dropout_5ms_handled",
                 "fault_state_dropout_5ms_peak_contact_n", "fault_state_dropout_5ms_peak_board_speed_mps",
                 "ideal_fault_state_dropout_5ms_handled"):
        assert name in figures, f"{name} not printed"
    assert 0.0 <= figures["faults_handled_pct"] <= 100.0
    # The layer withheld the 5 states of the 5 ms dropout on each rig.
    assert stdout.count("5 states dropped") == 2


def test_bench_faults_refuses_an_unknown_option():
    exe = BUILD / "bench_faults"
    out = subprocess.run([str(exe), "--rig-only", "both"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--rig-only wants real or ideal" in out.stderr


def test_bench_quick_users_prints_both_rigs_and_per_user_rows():
    stdout, figures = _run("bench_quick_users", "--users", "2")
    for prefix in ("", "ideal_"):
        for name in ("quick_contact_speed_max_mps", "quick_board_in_place_first_pct", "quick_never_touched"):
            assert prefix + name in figures, f"{prefix + name} not printed"
    assert 0.0 <= figures["quick_board_in_place_first_pct"] <= 100.0
    rows = [line for line in stdout.splitlines() if re.match(r"^#\s+\d+ ", line)]
    assert len(rows) == 2 and all(r.count("|") == 2 for r in rows)  # the realistic and the ideal cells
    # The first user (every fifth) stands at a hip-height wall at base z 0.04 m.
    assert rows[0].split()[8] == "0.040" and rows[0].split()[9] == "yes"


def test_bench_soak_prints_its_figures():
    stdout, figures = _run("bench_soak", "--duration-s", "15")
    for name in ("soak_missed_deadlines", "soak_unplanned_safe_stops", "soak_sim_per_wall", "soak_vmrss_start_kb",
                 "soak_vmrss_10pct_kb", "soak_vmrss_end_kb", "soak_bad_state_periods"):
        assert name in figures, f"{name} not printed"
    assert figures["soak_sim_s"] >= 15.0
    assert figures["soak_bad_state_periods"] == 0.0
    assert figures["soak_vmrss_start_kb"] > 0


@pytest.mark.parametrize("run", [["--touches", "1", "--session-only"], ["--door-only"]], ids=["walls", "door"])
def test_bench_haptic_controller_prints_realistic_beside_ideal(run):
    stdout, figures = _run("bench_haptic_controller", *run)
    assert "# rig (touch session and door): " in stdout and "sim.yaml (the demo's rig, unchanged)" in stdout
    assert "sim_ideal.yaml (the ideal rig, unchanged)" in stdout
    if "--door-only" in run:
        names = ["door_force_error_pct"]
    else:
        names = ["hold_stiffness_n_per_m", "contact_detect_ms", "contact_speed_p99_mps", "colocation_mm"]
        assert "real_force_rms_n_observer" in figures and "ideal_force_rms_n_observer" in figures
    for name in names:
        assert "real_" + name in figures, f"real_{name} not printed"
        assert name in figures, f"{name} (the ideal rig's) not printed"
