#!/usr/bin/python3
"""The web viewer's speed in Debian's headless Chromium (selenium), live from ROS, as a person
sees it (issue 15): how long from launching `hwall view` until the rig is drawn, and how often
the board's pose drawn in the page changes per second while the rig moves.

    .venv/bin/python bench/viewer.py [--seconds 5] [--rate-hz 1000] [--baseline-rev main | none]

Set-up, the same for the viewer of this tree and for the baseline (the viewer of the git
revision --baseline-rev, its hwall_py and description taken with `git archive`, run in the
same venv, in the same run; main's viewer before session 11 is viser's, which needs viser in
the venv: without it there is no baseline, and the run says so): a private roscore; a publisher process plays a session's
traffic (/iiwa/joint_states at --rate-hz with the board sweeping sideways, /hwall/status,
/hwall/user and /hwall/sim/truth at 100 Hz, a target); a fresh headless Chromium (software
WebGL) is started and waits; then `hwall view` is launched (the clock starts), and the page
is opened as soon as it prints its URL.

A script in the page (registered before the page's own, through the DevTools protocol)
wraps three.js's Object3D.onAfterRender, which three.js calls each time it draws an object:
for the board's mesh (the rig's board_link geometry: in our page the three.js node named
.../board_link/<geometry>, window.__hwallView; in viser's, found through its node table
window.__viserMutable) it records the first draw and, at every draw, whether the drawn pose
(its world matrix) changed. Figures (times in s, wall clock of this run):

  <who>_url_s              launch -> the URL line printed (Python start, imports, URDF, server)
  <who>_first_frame_s      launch -> the board first drawn (page opened at the URL line)
  <who>_update_hz          board draws at a new pose per second, over --seconds while moving
  <who>_draw_hz            board draws per second (frames the page rendered)
  <who>_browser_cpu_ms_per_draw   CPU time of all the browser's processes per board draw (the
                           page's largest canvas beside it: viser's panel floats over its
                           canvas, ours stands beside it, so the canvases differ in pixels)
  <who>_viewer_cpu_pct     CPU time of the `hwall view` process, % of one core
  viewer_first_frame_s, viewer_update_hz   = this tree's (the issue's figures)

The machine may be loaded by other work: the load average is printed beside each figure.
"""
from __future__ import annotations

import argparse
import importlib.util
import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# The board's drawn pose, per draw, in the page (module docstring).
PROBE_JS = r"""
(() => {
  if (window.__hwallProbe) return;
  const probe = window.__hwallProbe = {firstDrawMs: null, draws: 0, changes: 0, last: null, patched: false};
  const isBoardOf = new WeakMap();
  function nodeName(obj) {  // the scene node an object draws: viser's node table, or our page's names
    const viser = window.__viserMutable;
    if (viser) {
      const table = viser.nodeRefFromName;
      for (let o = obj; o; o = o.parent)
        for (const name in table) if (table[name] === o) return name;
      return null;
    }
    for (let o = obj; o; o = o.parent) if (o.name) return o.name;
    return null;
  }
  function isBoard(mesh) {
    let v = isBoardOf.get(mesh);
    if (v === undefined) {
      const name = nodeName(mesh);
      if (name === null) return false;
      v = /\/board_link\/[^/]+$/.test(name);
      isBoardOf.set(mesh, v);
    }
    return v;
  }
  function patch() {
    const m = window.__viserMutable || window.__hwallView;
    if (!(m && m.scene)) return requestAnimationFrame(patch);
    let proto = m.scene;
    while (proto && !Object.prototype.hasOwnProperty.call(proto, 'onAfterRender')) proto = Object.getPrototypeOf(proto);
    const original = proto.onAfterRender;
    proto.onAfterRender = function (...args) {
      if (this.isMesh && isBoard(this)) {
        const e = this.matrixWorld.elements;
        const key = [0, 1, 2, 12, 13, 14].map(i => e[i].toFixed(5)).join(',');
        probe.draws += 1;
        if (probe.firstDrawMs === null) probe.firstDrawMs = performance.timeOrigin + performance.now();
        if (key !== probe.last) { probe.changes += 1; probe.last = key; }
      }
      return original.apply(this, args);
    };
    probe.patched = true;
  }
  requestAnimationFrame(patch);
})();
"""

PROBE_STATE_JS = ("const p = window.__hwallProbe; "
                  "return p ? [p.firstDrawMs, p.draws, p.changes, performance.now()] : null;")

PUBLISHER = r'''
import math, sys, time
import rospy
from sensor_msgs.msg import JointState
from hwall.msg import HapticStatus, HapticTarget, SimTruth, UserState
rate_hz = float(sys.argv[1])
rospy.init_node("bench_viewer_session")
joints = rospy.Publisher("/iiwa/joint_states", JointState, queue_size=10)
status = rospy.Publisher("/hwall/status", HapticStatus, queue_size=10)
target = rospy.Publisher("/hwall/target", HapticTarget, queue_size=10, latch=True)
user = rospy.Publisher("/hwall/user", UserState, queue_size=10)
truth = rospy.Publisher("/hwall/sim/truth", SimTruth, queue_size=10)
tg = HapticTarget(kind=1, target_id=5, wall_yaw_rad=0.0)
tg.header.frame_id = "iiwa_link_0"
tg.contact_point_m.x, tg.contact_point_m.z = 0.8047, 0.4867
target.publish(tg)
names = [f"iiwa_joint_{i}" for i in range(1, 8)]
home = [0.0, 0.5236, 0.0, -1.5708, 0.0, -0.5236, 0.0]
start = time.monotonic()
k = 0
while not rospy.is_shutdown():
    t = k / rate_hz
    q = list(home)
    q[0] = 0.4 * math.sin(2 * math.pi * 0.25 * t)  # the board sweeps sideways, 0.4 rad at 0.25 Hz
    js = JointState(name=names, position=q)
    js.header.stamp = rospy.Time.now()
    joints.publish(js)
    if k % max(1, int(rate_hz / 100)) == 0:
        st = HapticStatus(mode=2, target_id=5, reachable=True, normal_force_n=5.0 + math.sin(t))
        st.panel_reference.position.x, st.panel_reference.position.z = 0.8, 0.49
        st.panel_reference.orientation.y, st.panel_reference.orientation.w = math.sqrt(0.5), math.sqrt(0.5)
        status.publish(st)
        us = UserState(confidence=1.0)
        us.head_m.x, us.head_m.z, us.palm_m.x, us.palm_m.z = 1.3, 0.9, 0.85 + 0.05 * math.sin(t), 0.5
        user.publish(us)
        tr = SimTruth()
        tr.head.position.x, tr.head.position.z, tr.palm.position.x, tr.palm.position.z = 1.32, 0.92, 0.86, 0.5
        truth.publish(tr)
    k += 1
    delay = start + k / rate_hz - time.monotonic()
    if delay > 0:
        time.sleep(delay)
'''


# `hwall view` of the tree argv[1]: that tree's hwall_py, not the one the venv's editable install
# points to (its import hook comes before PYTHONPATH).
LAUNCH = (
    "import runpy, sys\n"
    "sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in type(f).__module__]\n"
    "sys.path.insert(0, sys.argv[1])\n"
    "sys.argv = ['hwall'] + sys.argv[2:]\n"
    "runpy.run_module('hwall_py.cli', run_name='__main__')\n")


LAUNCH_CACHE = (
    "import sys\n"
    "sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in type(f).__module__]\n"
    "sys.path.insert(0, sys.argv[1])\n"
    "from hwall_py.view.rig_model import load_model\n"
    "assert not load_model(sys.argv[1] + '/description/hwall_rig.urdf')[1]\n")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f} (2 cores)"


def browser_flags(profile: str, window: str = "800,600") -> list[str]:
    """Debian's headless Chromium with software WebGL (the flags of tests/python/test_view_browser.py)."""
    return ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
            f"--window-size={window}", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def start_browser(profile: str, window: str = "800,600"):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    options.page_load_strategy = "none"
    for flag in browser_flags(profile, window):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    driver.set_script_timeout(120)
    driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": PROBE_JS})
    return driver


def _children() -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                ppid = int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            out.setdefault(ppid, []).append(int(entry))
    return out


def cpu_s(pid: int, tree: bool) -> float:
    """CPU time (user + system, s) of pid, and of all its descendants if tree."""
    pids, children = [pid], _children() if tree else {}
    total, tick = 0.0, os.sysconf("SC_CLK_TCK")
    while pids:
        p = pids.pop()
        pids.extend(children.get(p, []))
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError, ValueError):
            pass
    return total


def probe_state(driver):
    try:
        return driver.execute_script(PROBE_STATE_JS)
    except Exception:  # the page is being replaced, or too busy to answer in time
        return None


def measure(who: str, pythonpath: str, env: dict, args, out_dir: Path) -> dict:
    """Launches that tree's `hwall view` against the running session; the figures (docstring)."""
    profile = tempfile.mkdtemp(prefix="hwall-bench-chromium-")
    driver, view = None, None
    log_path = out_dir / f"{who}_view.log"
    try:
        started = time.monotonic()
        driver = start_browser(profile, args.window)
        browser_s = time.monotonic() - started
        port = free_port()
        view_env = dict(env)
        log = open(log_path, "w")
        t0 = time.time()
        view = subprocess.Popen([sys.executable, "-c", LAUNCH, pythonpath, "view", "--port", str(port)],
                                env=view_env, cwd=pythonpath, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        deadline = time.monotonic() + 180
        url = None
        while url is None:
            if time.monotonic() > deadline or view.poll() is not None:
                raise RuntimeError(f"{who}: hwall view printed no URL: {log_path.read_text()}")
            url = next((line.split("open ", 1)[1].split()[0] for line in log_path.read_text().splitlines()
                        if "hwall view: open" in line), None)
            time.sleep(0.01)
        url_s = time.time() - t0
        url_line = next(line for line in log_path.read_text().splitlines() if "hwall view: open" in line)
        driver.get(url)
        while True:
            state = probe_state(driver)
            if state and state[0]:
                first_s = state[0] / 1000 - t0
                break
            if time.monotonic() > deadline:
                raise RuntimeError(f"{who}: the board was not drawn within 180 s of the launch")
            time.sleep(0.05)
        first_load = load()
        time.sleep(1.0)  # the page settles: the first frames' shader compiles are not the rate
        a = probe_state(driver)
        cpu_a = cpu_s(driver.service.process.pid, tree=True), cpu_s(view.pid, tree=False)
        time.sleep(args.seconds)
        b = probe_state(driver)
        cpu_b = cpu_s(driver.service.process.pid, tree=True), cpu_s(view.pid, tree=False)
        span_s = (b[3] - a[3]) / 1000
        draws, changes = b[1] - a[1], b[2] - a[2]
        driver.save_screenshot(str(out_dir / f"{who}.png"))
        canvas = driver.execute_script("const c = Array.from(document.querySelectorAll('canvas'))"
                                       ".sort((a, b) => b.width * b.height - a.width * a.height)[0];"
                                       "return c ? [c.width, c.height] : null;")
        return {"canvas": canvas, "browser_start_s": browser_s, "url_s": url_s, "url_line": url_line, "first_frame_s": first_s,
                "first_load": first_load,
                "update_hz": changes / span_s, "draw_hz": draws / span_s, "changes": changes, "span_s": span_s,
                "browser_cpu_ms_per_draw": 1000 * (cpu_b[0] - cpu_a[0]) / max(draws, 1),
                "viewer_cpu_pct": 100 * (cpu_b[1] - cpu_a[1]) / span_s, "rate_load": load()}
    finally:
        if view is not None and view.poll() is None:
            os.killpg(view.pid, signal.SIGINT)
            try:
                view.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(view.pid, signal.SIGKILL)
                view.wait()
        if driver is not None:
            driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def baseline_tree(rev: str, into: Path) -> Path | None:
    """The hwall_py and description of git revision rev (None if there is no such revision)."""
    done = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "hwall_py", "description"], capture_output=True)
    if done.returncode != 0:
        print(f"baseline: no git revision {rev!r} here ({done.stderr.decode().strip()}); no baseline", file=sys.stderr)
        return None
    with tarfile.open(fileobj=io.BytesIO(done.stdout)) as tar:
        tar.extractall(into)  # our own repository's files
    for core in (ROOT / "hwall_py").glob("_core*.so"):  # the CLI imports the compiled core (not in git)
        shutil.copy2(core, into / "hwall_py" / core.name)
    return into


def devel_python_path() -> str | None:
    found = sorted((ROOT / "build" / "devel" / "lib").glob("python3*/dist-packages"))
    return str(found[0]) if found and (found[0] / "hwall" / "msg").is_dir() else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="how long the update rate is counted")
    parser.add_argument("--rate-hz", type=float, default=1000.0, help="joint states published per second")
    parser.add_argument("--window", default="800,600", help="the browser's window, pixels W,H")
    parser.add_argument("--baseline-rev", default="main", help="git revision whose viewer is the baseline ('none')")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "build" / "bench_viewer", help="screenshots, logs")
    args = parser.parse_args(argv)
    missing = [what for what, ok in (("Debian's chromium and chromium-driver (deps/apt-packages.txt; make setup)",
                                      shutil.which("chromium") and shutil.which("chromedriver")),
                                     ("roscore (ROS Noetic)", shutil.which("roscore")),
                                     ("the built hwall messages (make build)", devel_python_path())) if not ok]
    if missing:
        print(f"bench/viewer.py: needs {', '.join(missing)}", file=sys.stderr)
        return 2
    args.out_dir.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix="hwall-bench-viewer-"))
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{free_port()}", ROS_HOSTNAME="localhost",
               ROS_HOME=str(scratch / "ros_home"), ROS_LOG_DIR=str(scratch / "ros_home" / "log"),
               PYTHONPATH=os.pathsep.join(p for p in (devel_python_path(), os.environ.get("PYTHONPATH")) if p))
    master = subprocess.Popen(["roscore", "-p", env["ROS_MASTER_URI"].rsplit(":", 1)[1]], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    publisher = None
    try:
        import rosgraph

        os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
        deadline = time.monotonic() + 60
        while not rosgraph.is_master_online(env["ROS_MASTER_URI"]):
            if time.monotonic() > deadline:
                raise RuntimeError("the private roscore did not come up within 60 s")
            time.sleep(0.2)
        publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(args.rate_hz)], env=env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        runs, uses_viser = [], False
        if args.baseline_rev != "none":
            tree = baseline_tree(args.baseline_rev, scratch / "baseline")
            uses_viser = tree is not None and "import viser" in (tree / "hwall_py/view/scene.py").read_text()
            if uses_viser and importlib.util.find_spec("viser") is None:
                print(f"baseline: {args.baseline_rev}'s viewer draws with viser, which this venv does not have "
                      f"(pip install viser==1.1.1 for it); no baseline", file=sys.stderr)
                tree, uses_viser = None, False
            if tree is not None:
                runs.append((f"baseline ({args.baseline_rev})", "baseline", str(tree)))
        runs.append(("this tree", "viewer", str(ROOT)))
        # Both launches find the libraries in the page cache (the first would pay the disk).
        subprocess.run([sys.executable, "-c", "import websockets.asyncio.server, yourdfpy, rospy"
                        + (", viser" if uses_viser else "")], env=env, check=True)
        # This tree's rig cache, built once as a first `hwall view` would (timed), then read.
        env["HWALL_CACHE_DIR"] = str(scratch / "rig_cache")
        started = time.monotonic()
        subprocess.run([sys.executable, "-c", LAUNCH_CACHE, str(ROOT)], env=env, check=True)
        cache_build_s = time.monotonic() - started
        results = {}
        for title, who, path in runs:
            r = results[who] = measure(who, path, env, args, args.out_dir)
            print(f"== {title}: {path}")
            print(f"{who}_browser_start_s: {r['browser_start_s']:.2f}  (not in the figures)")
            print(f"{who}_url_s: {r['url_s']:.2f}  ({r['url_line']})")
            print(f"{who}_first_frame_s: {r['first_frame_s']:.2f}  ({r['first_load']})")
            print(f"{who}_update_hz: {r['update_hz']:.1f}  ({r['changes']} new board poses drawn in "
                  f"{r['span_s']:.1f} s; joints at {args.rate_hz:g} Hz; {r['rate_load']})")
            print(f"{who}_draw_hz: {r['draw_hz']:.1f}")
            print(f"{who}_browser_cpu_ms_per_draw: {r['browser_cpu_ms_per_draw']:.1f}  (canvas w,h {r['canvas']})")
            print(f"{who}_viewer_cpu_pct: {r['viewer_cpu_pct']:.0f}")
        print(f"viewer_rig_cache_build_s: {cache_build_s:.2f}  (a first start's URDF read and tessellation, "
              f"then cached; {load()})")
        r, base = results["viewer"], results.get("baseline")
        beside = (lambda key: f"; baseline {base[key]:.2f}") if base else (lambda key: "")
        print(f"viewer_first_frame_s: {r['first_frame_s']:.2f}  (goal <= 3; launch of hwall view -> the board drawn "
              f"in the page; {r['first_load']}{beside('first_frame_s')})")
        print(f"viewer_update_hz: {r['update_hz']:.1f}  (goal >= 30; new board poses drawn per second; "
              f"{r['rate_load']}{beside('update_hz')})")
        print(f"screenshots and logs: {args.out_dir}")
    finally:
        for process in (publisher, master):
            if process is not None:
                os.killpg(process.pid, signal.SIGINT)
                try:
                    process.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    os.killpg(process.pid, signal.SIGKILL)
                    process.wait()
        shutil.rmtree(scratch, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
