"""A session's rosbag (hwall_py/session/bag.py): a bag reads back into the Recording the live
recorder builds from the same messages, its meta survives, bad bags are refused with a
reason, the launch records the report's topics, and a recorded session's report from its bag
equals the live report (the issue's bag_report_matches).

The message classes come from the build's devel space (make build); rosbag from Debian.
"""
from __future__ import annotations

import math
import os
import shlex
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest

from hwall_py.session.record import STREAMS, MessageRows, message_module

REPO = Path(__file__).resolve().parents[2]
DEVEL_SETUP = REPO / "build" / "devel" / "setup.bash"

rosbag = pytest.importorskip("rosbag", reason="Debian's python3-rosbag (make setup)")
genpy = pytest.importorskip("genpy")


def _messages(rng: np.random.Generator, count: int):
    """(topic, message, time) of a synthetic session: statuses with a fault that comes and
    goes, truths, targets; stamps out of order between the streams, as they arrive."""
    msg = message_module()
    out = []
    for i in range(count):
        t = 10.0 + 0.01 * i
        status = msg.HapticStatus()
        status.header.seq, status.header.stamp = i, genpy.Time.from_sec(t)
        status.mode = int(rng.integers(0, 5))
        status.target_id = 7
        status.normal_force_n, status.normal_force_static_n = rng.normal(size=2)
        status.in_contact = bool(i % 3 == 0)
        status.panel_pose.position.x, status.panel_pose.position.y, status.panel_pose.position.z = rng.normal(size=3)
        status.panel_pose.orientation.w = 1.0
        status.panel_reference.orientation.x = 1.0
        status.fault = "tracker lost" if 20 <= i < 30 else ""
        status.contact_time = t - 0.5
        out.append(("/hwall/status", status, t))
        for k in range(3):
            truth = msg.SimTruth()
            truth.header.seq, truth.header.stamp = 3 * i + k, genpy.Time.from_sec(t + 0.003 * k)
            truth.contact_wrench_panel.force.z = float(rng.normal())
            truth.palm.position.x = float(rng.normal())
            out.append(("/hwall/sim/truth", truth, t + 0.003 * k))
        if i % 10 == 0:
            target = msg.HapticTarget()
            target.header.seq, target.header.stamp = i // 10, genpy.Time.from_sec(t)
            target.kind, target.target_id, target.wall_yaw_rad = 1, 7, 0.25
            target.contact_point_m.x = 0.9
            target.door_width_m = math.nan
            out.append(("/hwall/target", target, t))
    return out


STREAM_OF = {"/hwall/status": "status", "/hwall/sim/truth": "truth", "/hwall/target": "target"}


def _write_bag(path: Path, messages) -> None:
    with rosbag.Bag(str(path), "w") as bag:
        for topic, message, t in messages:
            bag.write(topic, message, genpy.Time.from_sec(t))


def _assert_same(a, b) -> None:
    for stream, columns in STREAMS.items():
        for name in columns:
            np.testing.assert_array_equal(getattr(a, stream)[name], getattr(b, stream)[name],
                                          err_msg=f"{stream}.{name}")
    assert a.meta["faults"] == b.meta["faults"]


def test_a_bag_reads_back_into_the_live_recording(tmp_path):
    from hwall_py.session.bag import read_bag

    messages = _messages(np.random.default_rng(3), 60)
    live = MessageRows()
    for topic, message, _ in messages:
        live.add(STREAM_OF[topic], message)
    _write_bag(tmp_path / "s.bag", messages)
    replayed = read_bag(tmp_path / "s.bag")
    _assert_same(live.recording({}), replayed)
    assert replayed.rows("truth") == 180 and replayed.rows("target") == 6
    # The fault came and went: both changes, stamped at the statuses that carried them.
    assert [text for _, text in replayed.meta["faults"]] == ["tracker lost", ""]
    assert replayed.meta["bag"] == str(tmp_path / "s.bag")


def test_the_appended_meta_comes_back_and_a_given_threshold_wins(tmp_path):
    from hwall_py.session.bag import append_meta, read_bag

    _write_bag(tmp_path / "s.bag", _messages(np.random.default_rng(4), 5))
    append_meta(tmp_path / "s.bag", {"session_name": "short", "contact_threshold_n": 4.5,
                                     "threshold_source": "parameter /controller/contact_threshold_N"})
    recording = read_bag(tmp_path / "s.bag")
    assert recording.meta["session_name"] == "short" and recording.meta["contact_threshold_n"] == 4.5
    overridden = read_bag(tmp_path / "s.bag", contact_threshold_n=2.0)
    assert overridden.meta["contact_threshold_n"] == 2.0
    assert overridden.meta["threshold_source"] == "given on the command line"


def test_bad_bags_are_refused_with_the_reason(tmp_path):
    from std_msgs.msg import String

    from hwall_py.session.bag import BagError, read_bag

    with pytest.raises(BagError, match="no such file"):
        read_bag(tmp_path / "missing.bag")
    (tmp_path / "cut.bag.active").write_bytes(b"")
    with pytest.raises(BagError, match="rosbag reindex"):
        read_bag(tmp_path / "cut.bag")
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all" * 10)
    with pytest.raises(BagError, match="not a readable rosbag"):
        read_bag(tmp_path / "junk.bag")
    with rosbag.Bag(str(tmp_path / "other.bag"), "w") as bag:
        bag.write("/chatter", String(data="hi"), genpy.Time.from_sec(1.0))
    with pytest.raises(BagError, match="has no /hwall/status.*topics: /chatter"):
        read_bag(tmp_path / "other.bag")
    with rosbag.Bag(str(tmp_path / "wrong_type.bag"), "w") as bag:
        bag.write("/hwall/status", String(data="hi"), genpy.Time.from_sec(1.0))
    with pytest.raises(BagError, match="holds std_msgs/String, the report needs hwall/HapticStatus"):
        read_bag(tmp_path / "wrong_type.bag")


def test_the_report_command_refuses_a_bad_bag_with_exit_2(tmp_path, capsys):
    from hwall_py.cli import main

    (tmp_path / "junk.bag").write_bytes(b"x" * 100)
    assert main(["report", "--bag", str(tmp_path / "junk.bag")]) == 2
    assert "not a readable rosbag" in capsys.readouterr().err
    assert main(["report", "--bag", str(tmp_path / "junk.bag"), "--contact-threshold-n", "-1"]) == 2
    assert "--contact-threshold-n must be a positive number" in capsys.readouterr().err


def test_the_launch_records_every_topic_the_report_reads():
    from hwall_py.session.bag import META_TOPIC, REPORT_TOPICS

    launch = ElementTree.parse(REPO / "launch_ros1" / "session.launch").getroot()
    args = {a.get("name"): a.get("default") for a in launch.iter("arg")}
    recorded = args["record_topics"].split()
    assert set(REPORT_TOPICS) <= set(recorded), f"session.launch record_topics lacks {set(REPORT_TOPICS) - set(recorded)}"
    assert META_TOPIC not in recorded  # the runner appends it after the session
    record = [n for n in launch.iter("node") if n.get("pkg") == "rosbag"]
    assert len(record) == 1 and record[0].get("if") == "$(arg record)"
    assert "$(arg record_topics)" in record[0].get("args") and "$(arg bag)" in record[0].get("args")


# A short session (about 3 s of sim time): the user reaches a wall and pushes it once. It runs
# at real time: faster, on a loaded machine, rosbag record's subscriber queue (100 messages per
# topic, fixed in rosbag) overflows and drops truth messages (the report counts them as missing).
SCENARIO = """\
name: reach_and_push
start: {x_m: 1.35, y_m: 0.05, yaw_deg: 180}
actions:
  - stand: {duration_s: 0.2}                                                   # 0
  - look: {at: [0.85, 0.05, 1.25], duration_s: 0.4}                            # 1
  - reach: {to: [0.85, 0.05, 1.25], palm_normal: [-1, 0, 0], duration_s: 0.8}  # 2
  - push: {force_N: [[0.0, 0.0], [0.3, 10.0], [0.6, 10.0]], max_travel_m: 0.10} # 3
  - release: {distance_m: 0.15, duration_s: 0.4}                               # 4
"""
SESSION = """\
name: bag_check
scenario: scenario.yaml
end_margin_s: 0.2
targets:
  - {id: 5, kind: wall, actions: [1, 2, 3, 4], yaw_deg: 0,
     point_m: [0.85, 0.05, 1.25], width_m: 0.6, height_range_m: [1.0, 1.5]}
"""


@pytest.mark.skipif(not DEVEL_SETUP.is_file(), reason="needs the build's devel space (make build)")
def test_a_recorded_sessions_report_from_its_bag_equals_the_live_one(tmp_path):
    import json

    from hwall_py.cli import main
    from hwall_py.session.bag import bag_report_differences, read_bag
    from hwall_py.session.record import Recording

    (tmp_path / "scenario.yaml").write_text(SCENARIO)
    (tmp_path / "session.yaml").write_text(SESSION)
    live_dir, bag_dir = tmp_path / "live", tmp_path / "from_bag"
    command = (f"source {shlex.quote(str(DEVEL_SETUP))} && exec {shlex.quote(sys.executable)} -m hwall_py.session.run "
               f"--session {tmp_path / 'session.yaml'} --report-dir {live_dir} --real-time-factor 1 "
               f"--wall-timeout-s 180 --record")
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run(["bash", "-c", command], capture_output=True, text=True, timeout=300, env=env)
    assert run.returncode == 0, f"stdout:\n{run.stdout}\nstderr:\n{run.stderr}"
    bag = live_dir / "session.bag"
    assert bag.is_file() and not bag.with_name("session.bag.active").exists()
    assert main(["report", "--bag", str(bag), "--report-dir", str(bag_dir)]) == 0
    live = json.loads((live_dir / "summary.json").read_text())
    replayed = json.loads((bag_dir / "summary.json").read_text())
    assert live["touches"] and len(live["touches"]) == len(replayed["touches"])
    assert replayed["meta"]["session_name"] == "bag_check"
    assert replayed["contact_threshold_n"] == live["contact_threshold_n"]
    # Message for message over the time both recorders listened: only the first and last few
    # milliseconds (rosbag starts with the launch and stops with it) may be in one alone.
    differences, outside = bag_report_differences(bag, live_dir / "recording.npz")
    assert differences == []
    live_span = Recording.load(live_dir / "recording.npz").time_span_s()
    bag_span = read_bag(bag).time_span_s()
    assert abs(live_span[0] - bag_span[0]) < 0.1 and abs(live_span[1] - bag_span[1]) < 0.1
    assert sum(outside.values()) < 0.02 * sum(live["counts"].values())
    for plot in ("force_time.png", "board_path.png"):
        assert (bag_dir / plot).stat().st_size > 1000


def test_the_common_window_cuts_only_the_edges_and_finds_a_dropped_message(tmp_path):
    from hwall_py.session.bag import common_window, report_differences
    from hwall_py.session.report import analyse

    messages = _messages(np.random.default_rng(5), 80)
    full, late = MessageRows(), MessageRows()
    for index, (topic, message, t) in enumerate(messages):
        full.add(STREAM_OF[topic], message)
        if t >= 10.05:  # the second recorder starts 50 ms late
            late.add(STREAM_OF[topic], message)
    a, b, outside = common_window(full.recording({}), late.recording({}))
    assert outside == {"status": 5, "truth": 15, "target": 1}
    assert report_differences(analyse(a).to_json(), analyse(b).to_json()) == []
    # One status lost in the middle is a difference, not an edge.
    holed = MessageRows()
    for topic, message, t in messages:
        if not (topic == "/hwall/status" and abs(t - 10.4) < 1e-9):
            holed.add(STREAM_OF[topic], message)
    a, b, outside = common_window(full.recording({}), holed.recording({}))
    assert outside["status"] == 0
    assert "counts.status: 80 != 79" in report_differences(analyse(a).to_json(), analyse(b).to_json())
