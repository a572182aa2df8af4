"""Shared pytest fixtures: small synthetic maps with exactly known intervals.

two_ball_map: the exact per-plane slices of two overlapping balls, so that some lines hold
two intervals, some one merged interval, some none. Its parameters: the two_balls fixture.
two_ball_map_path: the same map written to a .hwmap file in tmp_path.
hwall_messages: the built hwall messages' Python path (skips the test without a build).
ros_master: a private roscore on a free port, answering; the environment that reaches it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from hwall_py.maps import Grid1D, MapContents, sphere_map, write_map
from hwall_py.session.run import free_port

ROOT = Path(__file__).resolve().parents[2]

TWO_BALLS = {
    "center_m": (0.55, -0.05, 0.40),
    "radius_m": 0.30,
    "second_center_m": (0.50, 0.40, 0.45),
    "second_radius_m": 0.22,
    "yaw_samples_rad": tuple(np.radians([-45.0, -15.0, 0.0, 30.0])),
    "d_grid": Grid1D(0.20, 0.05, 15),
    "z_grid": Grid1D(0.05, 0.05, 15),
}


@pytest.fixture
def two_balls() -> dict:
    """The parameters of two_ball_map."""
    return dict(TWO_BALLS)


@pytest.fixture
def two_ball_map() -> MapContents:
    return sphere_map(
        TWO_BALLS["center_m"],
        TWO_BALLS["radius_m"],
        TWO_BALLS["yaw_samples_rad"],
        TWO_BALLS["d_grid"],
        TWO_BALLS["z_grid"],
        second_center_m=TWO_BALLS["second_center_m"],
        second_radius_m=TWO_BALLS["second_radius_m"],
        lookup_margin_m=0.002,
    )


@pytest.fixture
def two_ball_map_path(tmp_path, two_ball_map):
    """two_ball_map written to a .hwmap file in the test's tmp_path."""
    path = tmp_path / "two_balls.hwmap"
    write_map(path, two_ball_map)
    return path


@pytest.fixture
def hwall_messages() -> str:
    """The devel space's Python path holding the built hwall messages; skips without a build."""
    found = sorted((ROOT / "build" / "devel" / "lib").glob("python3*/dist-packages"))
    if not found or not (found[0] / "hwall" / "msg").is_dir():
        pytest.skip("needs the built hwall messages (make build)")
    return str(found[0])


@pytest.fixture
def ros_master(tmp_path, hwall_messages):
    """A private roscore on a free port (no /use_sim_time: what a command sees beside a real
    arm); the environment that reaches it, with the hwall messages on PYTHONPATH."""
    if shutil.which("roscore") is None:
        pytest.skip("needs roscore (make setup)")
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{free_port()}", ROS_HOSTNAME="localhost",
               ROS_HOME=str(tmp_path / "ros_home"), ROS_LOG_DIR=str(tmp_path / "ros_home" / "log"))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (hwall_messages, str(ROOT), env.get("PYTHONPATH")) if p)
    master = subprocess.Popen(["roscore", "-p", env["ROS_MASTER_URI"].rsplit(":", 1)[1]], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    # roscore takes seconds to answer on a loaded machine; a node started before it answers
    # rightly refuses ("no ROS master"), so the fixture hands out the master only once it is up.
    import rosgraph

    deadline = time.monotonic() + 60.0
    while not rosgraph.is_master_online(env["ROS_MASTER_URI"]):
        if master.poll() is not None or time.monotonic() > deadline:
            if master.poll() is None:
                os.killpg(master.pid, 9)
            pytest.fail(f"roscore on {env['ROS_MASTER_URI']} did not come up (exit {master.poll()})")
        time.sleep(0.1)
    yield env
    with contextlib.suppress(ProcessLookupError):
        os.killpg(master.pid, 2)
    master.wait(timeout=30)
