"""A session laid out as a new user would write it: a session file in a folder of its own,
beside its own scenario under another name (not sessions/<name>.yaml with
scenarios/session_<name>.yaml). The session file alone names the scenario, so
`python -m hwall_py.session.run --session my.yaml` must run it end to end: the simulator
plays that scenario's user, the target source sends that session's target, and the report
is written. Also the runner's refusal of a missing or wrong `scenario:` before it starts
anything.

The run uses the build's ROS environment (build/devel/setup.bash, which `make test` builds
first) and its own master on a free port (the runner picks one), so it does not need the
rostest lock. It is short: about 1.6 s of sim time, as fast as the machine allows.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DEVEL_SETUP = REPO / "build" / "devel" / "setup.bash"

# The user stands, looks at the wall's spot and reaches for it (no push: the run stays short).
SCENARIO = """\
name: walk_up_and_reach
start: {x_m: 1.35, y_m: 0.05, yaw_deg: 180}
actions:
  - stand: {duration_s: 0.2}                                                 # 0
  - look: {at: [0.85, 0.05, 1.25], duration_s: 0.3}                          # 1
  - reach: {to: [0.85, 0.05, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.6}  # 2
  - stand: {duration_s: 0.3}                                                 # 3
"""

SESSION = """\
name: my_first_session
scenario: {scenario}
end_margin_s: 0.2
targets:
  - {{id: 3, kind: wall, actions: [1, 2, 3], yaw_deg: 0,
     point_m: [0.85, 0.05, 1.25], width_m: 0.6, height_range_m: [1.0, 1.5]}}
"""


def _run(session: Path, report_dir: Path, timeout_s: float = 240.0) -> subprocess.CompletedProcess:
    command = (f"source {shlex.quote(str(DEVEL_SETUP))} && exec {shlex.quote(sys.executable)} -m hwall_py.session.run "
               f"--session {shlex.quote(str(session))} --report-dir {shlex.quote(str(report_dir))} "
               f"--real-time-factor 0 --wall-timeout-s 180")
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(["bash", "-c", command], capture_output=True, text=True, timeout=timeout_s, env=env,
                          cwd=session.parent)


def _runner(session: Path, report_dir: Path) -> subprocess.CompletedProcess:
    """The runner alone (no ROS environment): enough for the checks before anything starts."""
    return subprocess.run([sys.executable, "-m", "hwall_py.session.run", "--session", str(session),
                           "--report-dir", str(report_dir)], capture_output=True, text=True, timeout=60)


@pytest.mark.skipif(not DEVEL_SETUP.is_file(), reason="needs the build's devel space (make build)")
def test_a_session_beside_its_own_scenario_runs(tmp_path):
    folder = tmp_path / "my_sessions"
    folder.mkdir()
    scenario = folder / "reach_once.yaml"
    scenario.write_text(SCENARIO)
    session = folder / "my.yaml"
    session.write_text(SESSION.format(scenario="reach_once.yaml"))
    report_dir = tmp_path / "report"
    run = _run(session, report_dir)
    assert run.returncode == 0, f"stdout:\n{run.stdout}\nstderr:\n{run.stderr}"

    from hwall_py.session.record import Recording

    recording = Recording.load(report_dir / "recording.npz")
    # The target source resolved the scenario from the session file: this folder's, not a
    # scenarios/session_<name>.yaml.
    assert Path(recording.meta["launch_scenario"]).resolve() == scenario.resolve()
    assert recording.meta["session_name"] == "my_first_session"
    # The simulator played that scenario's user (truth is published only with a user) ...
    assert recording.rows("truth") > 100
    palm_start = recording.truth["p_palm_m"][0]
    assert np.all(np.isfinite(palm_start))
    # ... and the target source sent the session's target while its actions ran.
    assert 3 in set(recording.target["target_id"].tolist())
    assert recording.rows("status") > 0
    assert (report_dir / "summary.txt").is_file()


def test_runner_refuses_a_session_without_a_scenario(tmp_path):
    session = tmp_path / "no_scenario.yaml"
    session.write_text("name: x\ntargets: []\n")
    run = _runner(session, tmp_path / "report")
    assert run.returncode == 2
    assert str(session) in run.stderr and "has no 'scenario:'" in run.stderr and "relative to the session file" in run.stderr
    assert not (tmp_path / "report").exists()  # nothing started


def test_runner_refuses_a_scenario_that_is_not_there(tmp_path):
    session = tmp_path / "my.yaml"
    session.write_text(SESSION.format(scenario="typo.yaml"))
    run = _runner(session, tmp_path / "report")
    assert run.returncode == 2
    assert "names scenario 'typo.yaml'" in run.stderr and str(tmp_path / "typo.yaml") in run.stderr
    assert not (tmp_path / "report").exists()
