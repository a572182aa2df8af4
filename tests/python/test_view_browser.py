"""The web viewer (hwall_py.view.scene) in a real browser: Debian's headless Chromium driven by
selenium. The scene is fed as the ROS feed would feed it (no ROS here); the test waits for the
3-D canvas, takes a screenshot into the test's output folder, checks that the canvas is not
blank, and that the displayed mode and normal force change when the statuses do."""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time

import matplotlib.image
import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
URDF = os.path.join(ROOT, "description", "hwall_rig.urdf")
HOME_RAD = [0.0, 0.5235987755982988, 0.0, -1.5707963267948966, 0.0, -0.5235987755982988, 0.0]
CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER),
                                reason="Debian's chromium and chromium-driver are not installed (deps/apt-packages.txt)")
WAIT_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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
    """The panel's values (its text inputs' value properties); [] while the page is too busy to
    answer (software WebGL on a loaded machine)."""
    from selenium.common.exceptions import StaleElementReferenceException, TimeoutException
    from selenium.webdriver.common.by import By

    try:
        return [e.get_property("value") or "" for e in driver.find_elements(By.TAG_NAME, "input")]
    except (TimeoutException, StaleElementReferenceException):
        return []


def test_viewer_in_headless_chromium(scene, browser, tmp_path):
    from selenium.webdriver.common.by import By

    scene.set_joints(HOME_RAD)
    scene.set_target(1, 0.0, (0.8047, 0.0, 0.4867), True)
    scene.set_status(1, 5, True, 0.4, 0.0, (0.8047, 0.0, 0.4867))
    started = time.monotonic()
    browser.get(scene.url)
    wait_until(lambda: browser.find_elements(By.TAG_NAME, "canvas"), "the 3-D canvas")
    canvas_s = time.monotonic() - started
    wait_until(lambda: "APPROACH" in shown_values(browser), "the mode APPROACH in the panel")
    first_frame_s = time.monotonic() - started
    time.sleep(1.0)  # a few frames of the scene
    shot = tmp_path / "viewer.png"
    browser.save_screenshot(str(shot))
    pixels = matplotlib.image.imread(str(shot))[..., :3]
    colours = len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert pixels.std() > 0.02 and colours > 50, f"the screenshot {shot} looks blank ({colours} colours)"
    # A short session's statuses: the panel follows them.
    for mode, force in ((2, 12.3), (3, 7.5), (0, 0.0)):
        scene.set_status(mode, 5, True, force, 0.2 if mode == 3 else 0.0)
        name = {0: "IDLE", 2: "HOLD", 3: "DOOR"}[mode]
        wait_until(lambda: name in shown_values(browser) and f"{force:.1f}" in shown_values(browser),
                   f"mode {name} and force {force:.1f} N in the panel")
    print(f"viewer_first_frame_s: {first_frame_s:.2f} (page requested -> first status shown; canvas after "
          f"{canvas_s:.2f} s; loaded machine)")
