"""The web viewer (hwall_py.view) in a real browser: Debian's headless Chromium driven by
selenium. Three ways in:

- the scene fed directly (no ROS), as the ROS feed feeds it: the canvas is not blank, the
  map slice, the building and the truths are drawn, the displayed mode and force follow;
- live from ROS: `hwall view` on a private master while a scripted publisher plays a short
  session (joint states, statuses, a target, the user, the truth, the vr_world -> world tf):
  the displayed mode, force and board position change with it, the scene's building is placed;
- a replay of a small bag (`hwall view --bag`): Play in the page plays the session to its end,
  seeking shows any moment's mode and force again.

Every screenshot lands in the test's output folder (pytest's tmp_path)."""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from hwall_py.session.run import free_port

ROOT = Path(__file__).resolve().parents[2]
URDF = str(ROOT / "description" / "hwall_rig.urdf")
MAP = ROOT / "maps" / "iiwa7_board_roll_fixed.hwmap"
SCENE = ROOT / "scenes" / "test.yaml"
HOME_RAD = [0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0]
JOINTS = [f"iiwa_joint_{i}" for i in range(1, 8)]
CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                reason="Debian's chromium and chromium-driver are not installed (deps/apt-packages.txt)")
WAIT_S = 120.0  # software WebGL on a loaded machine: a wait for an event, not a timing check


@pytest.fixture
def scene():
    from hwall_py.view.scene import SessionScene

    s = SessionScene(URDF, port=free_port())
    yield s
    s.close()


@pytest.fixture
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="hwall-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
                 "--window-size=800,600",  # software WebGL: a small canvas keeps the page responsive
                 # WebGL without a GPU: ANGLE on SwiftShader (Chromium needs the opt-in since 137)
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_script_timeout(WAIT_S)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def wait_until(predicate, what):
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"not within {WAIT_S} s: {what}")


def shown_values(driver) -> list[str]:
    """The panel's values (the text of its rows' values); [] while the page is too busy to
    answer (software WebGL on a loaded machine)."""
    from selenium.common.exceptions import StaleElementReferenceException, TimeoutException, WebDriverException

    try:
        return driver.execute_script(
            "return Array.from(document.querySelectorAll('#controls .value')).map(e => e.textContent || '')")
    except (TimeoutException, StaleElementReferenceException, WebDriverException):
        return []


def wait_for_scene(driver) -> None:
    """The page connected and has drawn the rig (its board's mesh is in three.js's scene)."""
    wait_until(lambda: driver.execute_script(
        "const h = window.__hwallView; return !!(h && h.connected && h.frames > 0 && "
        "Array.from(h.byName.keys()).some(n => /\\/board_link\\/[^/]+$/.test(n)))"), "the rig drawn in the page")


def board_drawn_at(driver) -> str | None:
    """The board's pose as three.js last drew it (its world matrix's translation, mm)."""
    return driver.execute_script(
        "const h = window.__hwallView; const n = h && Array.from(h.byName.keys()).find(n => /\\/board_link$/.test(n));"
        "if (!n) return null; const e = h.byName.get(n).matrixWorld.elements;"
        "return [12, 13, 14].map(i => (1000 * e[i]).toFixed(1)).join(',');")


def board_shown(driver) -> str | None:
    from hwall_py.view.scene import BOARD_PREFIX

    return next((v for v in shown_values(driver) if v.startswith(BOARD_PREFIX)), None)


def assert_not_blank(driver, path: Path) -> None:
    """The canvas alone (the panel's text would pass a colour count by itself) is not blank; the
    whole page is saved beside it (<name>_page.png)."""
    from selenium.webdriver.common.by import By

    driver.save_screenshot(str(path.with_name(path.stem + "_page.png")))
    driver.find_element(By.TAG_NAME, "canvas").screenshot(str(path))
    assert path.is_file(), f"no screenshot at {path}"
    pixels = matplotlib.image.imread(str(path))[..., :3]
    colours = len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert pixels.std() > 0.02 and colours > 50, f"the screenshot {path} looks blank ({colours} colours)"


def canvas_pixels_differ(driver, before: Path, after: Path) -> bool:
    a = matplotlib.image.imread(str(before))[..., :3]
    b = matplotlib.image.imread(str(after))[..., :3]
    return a.shape == b.shape and float(np.abs(a - b).max()) > 0.1


def test_viewer_in_headless_chromium(scene, browser, tmp_path):
    from selenium.webdriver.common.by import By

    from hwall_py.maps.reachability import ReachabilityMap
    from hwall_py.view.target_slice import TargetSlicer
    from hwall_py.vr.scene import load_scene

    scene.set_joints(HOME_RAD)
    scene.set_target(1, 0.0, (0.8047, 0.0, 0.4867), True)
    scene.set_status(1, 5, True, 0.4, 0.0, (0.8047, 0.0, 0.4867))
    browser.get(scene.url)
    wait_until(lambda: browser.find_elements(By.TAG_NAME, "canvas"), "the 3-D canvas")
    wait_for_scene(browser)
    wait_until(lambda: "APPROACH" in shown_values(browser), "the mode APPROACH in the panel")
    time.sleep(1.0)  # a few frames of the scene
    assert_not_blank(browser, tmp_path / "viewer.png")
    # The map slice, the building and the truth: drawn, and the picture changes.
    points = TargetSlicer(ReachabilityMap.load(MAP)).points_for(1, 5, 0.0, (0.8047, 0.0, 0.4867))
    assert points is not None and len(points) > 100, "the map reaches a few hundred points of this plane"
    scene.set_slice(points)
    scene.set_building(load_scene(SCENE))
    scene.place_building(1.3, 0.0, math.pi)
    scene.set_truth((1.3, 0.05, 0.9), (0.85, 0.0, 0.5))
    wait_until(lambda: "test: 5 walls, 1 doors" in shown_values(browser), "the placed building in the panel")
    time.sleep(1.0)
    assert_not_blank(browser, tmp_path / "viewer_slice_building.png")
    assert canvas_pixels_differ(browser, tmp_path / "viewer.png", tmp_path / "viewer_slice_building.png"), \
        "the slice and the building changed nothing on the screen"
    # A short session's statuses: the panel follows them.
    for mode, force in ((2, 12.3), (3, 7.5), (0, 0.0)):
        scene.set_status(mode, 5, True, force, 0.2 if mode == 3 else 0.0)
        name = {0: "IDLE", 2: "HOLD", 3: "DOOR"}[mode]
        wait_until(lambda: name in shown_values(browser) and f"{force:.1f}" in shown_values(browser),
                   f"mode {name} and force {force:.1f} N in the panel")


# ---- live from ROS ---------------------------------------------------------------------------

PUBLISHER = r'''
import math, select, sys, time
import rospy
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from hwall.msg import HapticStatus, HapticTarget, SimTruth, UserState
rospy.init_node("scripted_session")
pubs = {n: rospy.Publisher(t, c, queue_size=10) for n, t, c in (
    ("joints", "/iiwa/joint_states", JointState), ("status", "/hwall/status", HapticStatus),
    ("target", "/hwall/target", HapticTarget), ("user", "/hwall/user", UserState),
    ("truth", "/hwall/sim/truth", SimTruth), ("tf", "/tf", TFMessage))}
home = [0.0, 0.5236, 0.0, -1.5708, 0.0, -0.5236, 0.0]
# The session's (mode, normal force) phases; a line on stdin moves on to the next one (the test
# moves on once the viewer shows the current one: no race with a slow page).
phases = [(1, 0.5), (2, 11.5), (3, 6.5), (0, 0.0)]
phase = 0
start = time.monotonic()
while not rospy.is_shutdown():
    t = time.monotonic() - start
    if select.select([sys.stdin], [], [], 0)[0]:
        sys.stdin.readline()
        phase = min(phase + 1, len(phases) - 1)
    mode, force = phases[phase]
    q = list(home); q[0] = 0.3 * math.sin(t)
    js = JointState(name=[f"iiwa_joint_{i}" for i in range(1, 8)], position=q)
    js.header.stamp = rospy.Time.now(); pubs["joints"].publish(js)
    st = HapticStatus(mode=mode, target_id=5, reachable=True, normal_force_n=force, door_angle_rad=0.1 * (mode == 3))
    st.panel_reference.position.x, st.panel_reference.position.z = 0.8, 0.49
    st.panel_reference.orientation.y, st.panel_reference.orientation.w = math.sqrt(0.5), math.sqrt(0.5)
    pubs["status"].publish(st)
    tg = HapticTarget(kind=1, target_id=5, wall_yaw_rad=0.0)
    tg.header.frame_id = "iiwa_link_0"
    tg.contact_point_m.x, tg.contact_point_m.z = 0.8047, 0.4867
    pubs["target"].publish(tg)
    us = UserState(confidence=1.0); us.header.frame_id = "iiwa_link_0"
    us.head_m.x, us.head_m.z, us.palm_m.x, us.palm_m.z = 1.3, 0.9, 0.85, 0.5
    pubs["user"].publish(us)
    tr = SimTruth(); tr.head.position.x, tr.head.position.z = 1.32, 0.92
    tr.palm.position.x, tr.palm.position.z = 0.86, 0.5
    pubs["truth"].publish(tr)
    tf = TransformStamped(); tf.header.frame_id, tf.child_frame_id = "vr_world", "world"
    tf.transform.translation.x = 1.3; tf.transform.rotation.z, tf.transform.rotation.w = 1.0, 0.0
    pubs["tf"].publish(TFMessage([tf]))
    time.sleep(0.01)
'''


def test_viewer_live_from_ros(ros_master, browser, tmp_path):
    port = free_port()
    log = open(tmp_path / "view.log", "w")
    view = subprocess.Popen([sys.executable, "-m", "hwall_py.cli", "view", "--port", str(port), "--map", str(MAP),
                             "--scene", str(SCENE)], env=ros_master, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    publisher = None
    try:
        url = wait_until(lambda: next((line.split("open ", 1)[1].split()[0] for line in
                                       (tmp_path / "view.log").read_text().splitlines() if "hwall view: open" in line),
                                      None) or (view.poll() is not None and pytest.fail(
                                          f"hwall view ended: {(tmp_path / 'view.log').read_text()}")),
                         "hwall view's URL line")
        assert url == f"http://127.0.0.1:{port}"
        # The publisher starts once the viewer has its port: started beside it, its outgoing
        # connections could take the free port first (the kernel hands out the same ephemeral
        # ports) and the viewer could not bind it.
        publisher_log = open(tmp_path / "publisher.log", "w")
        publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER], env=ros_master, stdout=publisher_log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.PIPE, text=True, start_new_session=True)
        browser.get(url)
        # The scripted session's phases, in the panel one after the other.
        for mode, force in (("APPROACH", "0.5"), ("HOLD", "11.5"), ("DOOR", "6.5"), ("IDLE", "0.0")):
            wait_until(lambda: mode in shown_values(browser) and force in shown_values(browser),
                       f"mode {mode} and force {force} N in the panel")
            publisher.stdin.write("next\n")
            publisher.stdin.flush()
        wait_until(lambda: "test: 5 walls, 1 doors" in shown_values(browser), "the building placed by the tf")
        first = wait_until(lambda: board_shown(browser), "the board's position")
        wait_until(lambda: (board_shown(browser) or first) != first, "the board's position moving with the joints")
        wait_for_scene(browser)
        drawn = wait_until(lambda: board_drawn_at(browser), "the board drawn")
        wait_until(lambda: (board_drawn_at(browser) or drawn) != drawn, "the board drawn at a new pose")
        assert_not_blank(browser, tmp_path / "viewer_live.png")
    finally:
        started = [process for process in (publisher, view) if process is not None]
        for process in started:
            if process.poll() is None:  # one that already ended (and failed the test) has no group left
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(process.pid, 2)
        for process in started:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(process.pid, 9)
                process.wait()
        log.close()
        if publisher is not None:
            publisher_log.close()


# ---- replay ---------------------------------------------------------------------------------

def write_small_bag(path: Path) -> None:
    """3 s of a session: APPROACH, HOLD at 9.5 N, then DOOR at 4.5 N; joints moving; a target;
    the user; the truth; the vr_world -> world tf."""
    rosbag = pytest.importorskip("rosbag")
    genpy = pytest.importorskip("genpy")
    from geometry_msgs.msg import TransformStamped
    from sensor_msgs.msg import JointState
    from tf2_msgs.msg import TFMessage

    from hwall_py.session.record import message_module

    msg = message_module()
    with rosbag.Bag(str(path), "w") as bag:
        for i in range(300):
            t = 100.0 + 0.01 * i
            stamp = genpy.Time.from_sec(t)
            q = list(HOME_RAD)
            q[0] = 0.3 * math.sin(t)
            js = JointState(name=JOINTS, position=q)
            js.header.stamp = stamp
            bag.write("/iiwa/joint_states", js, stamp)
            mode, force = (1, 0.5) if i < 100 else (2, 9.5) if i < 200 else (3, 4.5)
            st = msg.HapticStatus(mode=mode, target_id=3, reachable=True, normal_force_n=force)
            st.header.stamp = stamp
            st.panel_reference.orientation.w = 1.0
            bag.write("/hwall/status", st, stamp)
            if i % 10 == 0:
                tg = msg.HapticTarget(kind=1, target_id=3, wall_yaw_rad=0.0)
                tg.header.stamp = stamp
                tg.contact_point_m.x, tg.contact_point_m.z = 0.8047, 0.4867
                bag.write("/hwall/target", tg, stamp)
                us = msg.UserState(confidence=1.0)
                us.header.stamp = stamp
                us.head_m.x, us.head_m.z = 1.3, 0.9
                bag.write("/hwall/user", us, stamp)
                tr = msg.SimTruth()
                tr.header.stamp = stamp
                tr.head.position.x, tr.head.position.z = 1.31, 0.9
                bag.write("/hwall/sim/truth", tr, stamp)
                tf = TransformStamped()
                tf.header.stamp, tf.header.frame_id, tf.child_frame_id = stamp, "vr_world", "world"
                tf.transform.translation.x, tf.transform.rotation.w = 0.5, 1.0
                bag.write("/tf", TFMessage([tf]), stamp)


@pytest.fixture
def small_bag(tmp_path, hwall_messages):
    path = tmp_path / "small.bag"
    write_small_bag(path)
    return path


def test_tape_reads_the_bag_and_shows_the_last_message(small_bag):
    from hwall_py.view.replay import read_tape
    from hwall_py.view.scene import MODES

    tape = read_tape(small_bag, JOINTS)
    assert tape.counts() == {"joints": 300, "status": 300, "target": 30, "user": 30, "truth": 30, "placement": 30,
                             "doors": 0}
    assert tape.span_s == pytest.approx((100.0, 102.99))
    assert MODES[tape.status.at(100.5)[0]] == "APPROACH" and MODES[tape.status.at(101.5)[0]] == "HOLD"
    assert tape.status.at(99.0) is None, "nothing before the first message"
    assert tape.joints.at(101.234)[0] == pytest.approx(0.3 * math.sin(101.23))
    assert tape.placement.at(102.0) == pytest.approx((0.5, 0.0, 0.0))


def test_tape_refuses_a_bag_without_joint_states(tmp_path, hwall_messages):
    rosbag = pytest.importorskip("rosbag")
    genpy = pytest.importorskip("genpy")
    from hwall_py.session.bag import BagError
    from hwall_py.session.record import message_module
    from hwall_py.view.replay import read_tape

    path = tmp_path / "status_only.bag"
    with rosbag.Bag(str(path), "w") as bag:
        st = message_module().HapticStatus()
        st.header.stamp = genpy.Time.from_sec(1.0)
        bag.write("/hwall/status", st, st.header.stamp)
    with pytest.raises(BagError, match="no /iiwa/joint_states"):
        read_tape(path, JOINTS)
    with pytest.raises(BagError, match="no such file"):
        read_tape(tmp_path / "missing.bag", JOINTS)


def test_replay_in_headless_chromium(scene, browser, small_bag, tmp_path):
    from selenium.webdriver.common.by import By

    from hwall_py.maps.reachability import ReachabilityMap
    from hwall_py.view.replay import Player, read_tape
    from hwall_py.view.target_slice import TargetSlicer

    player = Player(scene, read_tape(small_bag, scene.joint_names), TargetSlicer(ReachabilityMap.load(MAP)))
    try:
        browser.get(scene.url)
        wait_for_scene(browser)
        wait_until(lambda: "APPROACH" in shown_values(browser), "the replay's first status (APPROACH)")
        assert_not_blank(browser, tmp_path / "replay_start.png")
        play = wait_until(lambda: [b for b in browser.find_elements(By.TAG_NAME, "button") if b.text == "Play"],
                          "the Play button")
        play[0].click()
        # The page's Play plays the session to its end (its last phase, DOOR at 4.5 N, stays shown);
        # the slider (here its callback, seek) shows any moment again.
        wait_until(lambda: player.playing or player.t_s > player.t0_s, "the replay playing after Play was clicked")
        wait_until(lambda: not player.playing and player.t_s == player.t1_s, "the replay's end")
        wait_until(lambda: "DOOR" in shown_values(browser) and "4.5" in shown_values(browser), "DOOR at 4.5 N at the end")
        assert_not_blank(browser, tmp_path / "replay_end.png")
        player.seek(101.5)
        wait_until(lambda: "HOLD" in shown_values(browser) and "9.5" in shown_values(browser), "HOLD at 9.5 N at 1.5 s")
        player.seek(100.5)
        wait_until(lambda: "APPROACH" in shown_values(browser), "APPROACH again at 0.5 s")
    finally:
        player.close()
