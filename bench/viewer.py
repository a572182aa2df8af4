#!/usr/bin/python3
"""The web viewer's speed in Debian's headless Chromium (selenium): how long until the first
frame, and how often the board's pose is shown per second (issue 15).

    .venv/bin/python bench/viewer.py [--seconds 5] [--rate-hz 100] [--out-dir DIR]

No ROS: the scene (hwall_py.view.scene) is fed directly, as hwall_py.view.ros_source feeds it.
Where the first frame's time goes is printed piece by piece (all in seconds):

  viewer_server_start_s        SessionScene(): the URDF read (yourdfpy) and the viser server up
  chromium_start_s             webdriver.Chrome(): chromedriver and the headless browser started
  *_html_s                     page requested -> its HTML received (the browser's navigation timing)
  *_dom_s                      -> the document parsed (DOMContentLoaded)
  *_ws_s                       -> the viewer's websocket connected (the server's on_client_connect)
  *_canvas_s                   -> the 3-D canvas in the page
  *_first_frame_s              -> the panel shows the scene's first status AND two animation frames
                                  have been drawn after it (the initial scene, the rig included, comes
                                  before the panel's values in the same message stream)
  (cold_: the browser's first page, a fresh profile; warm_: the same browser, a new page load)

  viewer_first_frame_s         = warm_first_frame_s: a running browser opens the viewer (the
                                 browser's own start, chromium_start_s, is not in it; the cold
                                 figure is printed beside it)
  viewer_update_hz             the board pose as displayed: while the scene's joints move at
                               --rate-hz, a script in the page counts, at every animation frame,
                               whether the panel's board position (1 mm digits, updated with each
                               joint state) changed; changes per second over --seconds
  viewer_frame_hz              animation frames per second in that time (the display's own rate)
  viewer_idle_frame_hz         the same before the joints move (the page's own load)

The machine may be loaded by other work: the figures are wall-clock times of this run.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

URDF = ROOT / "description" / "hwall_rig.urdf"
HOME_RAD = [0.0, math.radians(30), 0.0, math.radians(-90), 0.0, math.radians(-30), 0.0]

STATE_JS = """
const inputs = Array.from(document.querySelectorAll('input')).map(e => e.value || '');
const nav = performance.getEntriesByType('navigation')[0];
return [performance.now(), document.readyState, !!document.querySelector('canvas'), inputs,
        nav ? nav.responseEnd : -1, nav ? nav.domContentLoadedEventEnd : -1];
"""

TWO_FRAMES_JS = """
const done = arguments[arguments.length - 1];
requestAnimationFrame(() => requestAnimationFrame(() => done(performance.now())));
"""

# Counts, per animation frame, whether the panel input labelled `board` changed.
COUNT_JS = """
const [label, seconds, done] = [arguments[0], arguments[1], arguments[arguments.length - 1]];
function boardValue() {
  for (const e of document.querySelectorAll('input')) {
    if ((e.value || '').startsWith(label)) return e.value;
  }
  return null;
}
let last = boardValue(), changes = 0, frames = 0;
const start = performance.now();
function tick(now) {
  frames += 1;
  const v = boardValue();
  if (v !== null && v !== last) { changes += 1; last = v; }
  if (now - start < seconds * 1000) requestAnimationFrame(tick);
  else done([changes, frames, (now - start) / 1000]);
}
requestAnimationFrame(tick);
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_browser(profile: str, window: str = "800,600", page_load_strategy: str = "none"):
    """Debian's headless Chromium with software WebGL (the flags of tests/python/test_view_browser.py)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    options.page_load_strategy = page_load_strategy
    for flag in browser_flags(profile, window):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    driver.set_script_timeout(120)
    return driver


def browser_flags(profile: str, window: str = "800,600") -> list[str]:
    return ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
            f"--window-size={window}", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def load_page(driver, url: str, connected: list, marker: str, timeout_s: float = 120.0) -> dict:
    """Opens the viewer; the times (s after the request) of its HTML, DOM, websocket, canvas and
    first frame (module docstring)."""
    connected.clear()
    requested = time.monotonic()
    driver.get(url)
    out = {"html_s": math.nan, "dom_s": math.nan, "canvas_s": math.nan}
    deadline = requested + timeout_s
    while time.monotonic() < deadline:
        try:
            now_ms, state, canvas, inputs, response_ms, dom_ms = driver.execute_script(STATE_JS)
        except Exception:  # the page is being replaced or too busy to answer
            time.sleep(0.05)
            continue
        if response_ms > 0:
            out["html_s"] = response_ms / 1000
        if dom_ms > 0:
            out["dom_s"] = dom_ms / 1000
        if canvas and math.isnan(out["canvas_s"]):
            out["canvas_s"] = now_ms / 1000
        if canvas and any(marker in v for v in inputs):
            out["first_frame_s"] = driver.execute_async_script(TWO_FRAMES_JS) / 1000
            break
        time.sleep(0.02)
    else:
        raise RuntimeError(f"the viewer's first frame did not come within {timeout_s} s")
    out["ws_s"] = (connected[0] - requested) if connected else math.nan
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="how long the update rate is counted")
    parser.add_argument("--rate-hz", type=float, default=100.0, help="joint states fed to the scene per second")
    parser.add_argument("--window", default="800,600", help="the browser's window, pixels W,H")
    parser.add_argument("--query", default="", help="the viewer URL's query, e.g. fixedDpr=0.5 (viser's client)")
    parser.add_argument("--full-rendering", action="store_true",
                        help="viser's default environment map and shadows (the viewer's light_rendering off)")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "build" / "bench_viewer", help="the screenshot")
    args = parser.parse_args(argv)
    if not (shutil.which("chromium") and shutil.which("chromedriver")):
        print("bench/viewer.py: Debian's chromium and chromium-driver are not installed "
              "(deps/apt-packages.txt; `make setup`)", file=sys.stderr)
        return 2
    from hwall_py.view.scene import BOARD_PREFIX, SessionScene

    started = time.monotonic()
    scene = SessionScene(str(URDF), port=free_port(), light_rendering=not args.full_rendering)
    url = scene.url + (f"/?{args.query}" if args.query else "")
    server_s = time.monotonic() - started
    connected: list[float] = []
    scene.server.on_client_connect(lambda client: connected.append(time.monotonic()))
    scene.set_joints(HOME_RAD)
    scene.set_target(1, 0.0, (0.8047, 0.0, 0.4867), True)
    scene.set_status(1, 5, True, 0.4, 0.0, (0.8047, 0.0, 0.4867))
    profile = tempfile.mkdtemp(prefix="hwall-bench-chromium-")
    driver = None
    try:
        started = time.monotonic()
        driver = start_browser(profile, args.window)
        chromium_s = time.monotonic() - started
        cold = load_page(driver, url, connected, "APPROACH")
        warm = load_page(driver, url, connected, "APPROACH")
        print(f"setup: window {args.window}, query '{args.query}', "
              f"{'full' if args.full_rendering else 'light'} rendering; load average "
              f"{' '.join(f'{v:.1f}' for v in os.getloadavg())} (2 cores)")
        print(f"viewer_server_start_s: {server_s:.2f}")
        print(f"chromium_start_s: {chromium_s:.2f}")
        for name, figures in (("cold", cold), ("warm", warm)):
            for key in ("html_s", "dom_s", "ws_s", "canvas_s", "first_frame_s"):
                print(f"{name}_{key}: {figures[key]:.2f}")
        print(f"viewer_first_frame_s: {warm['first_frame_s']:.2f}  (goal <= 3; a running browser opens the page -> "
              f"first status shown and two frames drawn; cold browser incl. its start: "
              f"{chromium_s + cold['first_frame_s']:.2f}; SwiftShader WebGL, 2 cores shared with other work)")
        _, idle_frames, idle_s = driver.execute_async_script(COUNT_JS, BOARD_PREFIX, min(args.seconds, 3.0))
        print(f"viewer_idle_frame_hz: {idle_frames / idle_s:.1f}  (animation frames per second, nothing changing)")
        stop = threading.Event()

        def feed():
            period_s, k = 1.0 / args.rate_hz, 0
            next_s = time.monotonic()
            while not stop.is_set():
                q = list(HOME_RAD)
                q[0] = 0.4 * math.sin(2 * math.pi * 0.25 * k * period_s)  # the board sweeps sideways
                scene.set_joints(q)
                k += 1
                next_s += period_s
                stop.wait(max(0.0, next_s - time.monotonic()))

        feeder = threading.Thread(target=feed, daemon=True)
        feeder.start()
        time.sleep(0.5)
        changes, frames, span_s = driver.execute_async_script(COUNT_JS, BOARD_PREFIX, args.seconds)
        stop.set()
        feeder.join()
        args.out_dir.mkdir(parents=True, exist_ok=True)
        driver.save_screenshot(str(args.out_dir / "viewer.png"))
        print(f"viewer_update_hz: {changes / span_s:.1f}  (goal >= 30; board pose changes seen at animation frames "
              f"in the page, {changes} in {span_s:.1f} s, joints fed at {args.rate_hz:g} Hz)")
        print(f"viewer_frame_hz: {frames / span_s:.1f}")
        print(f"screenshot: {args.out_dir / 'viewer.png'}")
    finally:
        if driver is not None:
            driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
        scene.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
