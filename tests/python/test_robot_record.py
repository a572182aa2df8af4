"""robot.launch record:=true (issue 16, part 3): the real-robot bring-up records its topics to
the bag it is given, the bag is closed when the launch stops, and `hwall report --bag` makes the
session's report from it (a real robot has no simulator truth: the report is the controller's
own view). The robot is the rostests' scripted iiwa (tests/ros/scripted_robot_node.py, the
home pose at rest), the command is the dry run's (zero), the targets are the bring-up script's.

Runs roslaunch with its own master on a free port, ROS_HOME in the test's folder."""
from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import time
from pathlib import Path

import pytest

from hwall_py.session.run import free_port

REPO = Path(__file__).resolve().parents[2]
DEVEL_SETUP = REPO / "build" / "devel" / "setup.bash"
rosbag = pytest.importorskip("rosbag", reason="Debian's python3-rosbag (make setup)")

LAUNCH = """<launch>
  <include file="$(find hwall)/launch_ros1/robot.launch">
    <arg name="camera" value="none"/>
    <arg name="record" value="true"/>
    <arg name="bag" value="{bag}"/>
  </include>
  <node pkg="hwall" type="scripted_robot_node.py" name="scripted_robot">
    <param name="urdf" value="$(find hwall)/description/hwall_rig.urdf"/>
  </node>
</launch>
"""
RECORD_S = 15.0     # of recording once the bag is open: a few targets of the bring-up script
START_WAIT_S = 120.0  # wall time the launch may take to open the bag on a busy machine


@pytest.mark.skipif(not DEVEL_SETUP.is_file(), reason="needs the build's devel space (make build)")
def test_robot_launch_records_a_bag_that_hwall_report_reports(tmp_path):
    from hwall_py.session.bag import REPORT_TOPICS, open_bag

    bag = tmp_path / "robot.bag"
    launch = tmp_path / "robot_record.launch"
    launch.write_text(LAUNCH.format(bag=bag))
    ros_home = tmp_path / "ros_home"
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}", ROS_HOME=str(ros_home),
               ROS_LOG_DIR=str(ros_home / "log"), PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("ROS_IP", None)
    command = f"source {shlex.quote(str(DEVEL_SETUP))} && exec roslaunch {shlex.quote(str(launch))}"
    process = subprocess.Popen(["bash", "-c", command], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    try:
        active = bag.with_name(bag.name + ".active")
        deadline = time.monotonic() + START_WAIT_S
        while not active.exists() and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.2)
        if active.exists():
            time.sleep(RECORD_S)
        ended_by_itself = process.poll() is not None
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)  # as Ctrl-C: roslaunch stops rosbag, which closes the bag
        try:
            output, _ = process.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            output, _ = process.communicate()
    assert not ended_by_itself, f"the launch ended by itself (rc {process.returncode}):\n{output[-4000:]}"
    assert bag.is_file() and not bag.with_name(bag.name + ".active").exists(), output[-3000:]

    with open_bag(bag) as recorded:
        topics = recorded.get_type_and_topic_info().topics
    for topic in ("/hwall/status", "/hwall/target", "/iiwa/joint_states", "/iiwa/TorqueController/command", "/tf"):
        assert topic in topics and topics[topic].message_count > 0, f"{topic} not recorded: {sorted(topics)}"
    assert "/hwall/sim/truth" not in topics  # nothing simulated on the robot's launch

    from hwall_py.cli import main

    report_dir = tmp_path / "report"
    assert main(["report", "--bag", str(bag), "--report-dir", str(report_dir)]) == 0
    summary = json.loads((report_dir / "summary.json").read_text())
    assert summary["counts"]["status"] == topics["/hwall/status"].message_count
    assert summary["counts"]["target"] == topics["/hwall/target"].message_count
    assert summary["counts"]["truth"] == 0
    # Every report stream the robot's launch has: no simulator truth, and with camera:=none no
    # tracker publishes /hwall/user (the launch records it when a camera runs).
    assert set(REPORT_TOPICS) - {"/hwall/sim/truth", "/hwall/user"} <= set(topics)
