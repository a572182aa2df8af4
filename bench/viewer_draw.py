#!/usr/bin/python3
"""The browser's cost per draw of the viewer's scene, one rendering choice at a time (issue 15):
the scene fed directly (no ROS; the rig swept at --rate-hz joint states), drawn in Debian's
headless Chromium with software WebGL, counted in the page by bench/viewer.py's probe (each draw
of the board's mesh, and whether its drawn pose changed).

    .venv/bin/python bench/viewer_draw.py [--seconds 6] [--window 1280,720] [--variants a,b,..]

Variants (each a fresh viewer and a fresh browser, in the order given; `current` first is the
baseline of the run), all through the page's URL parameters (hwall_py/view/page/index.html):

  current       the viewer as it ships (antialias off, no preserveDrawingBuffer)
  idle          the same with the rig still (no joint states after the first): what the page
                draws when nothing changes (it renders on demand only)
  msaa          the renderer made with antialias on (what viser always does)
  preserve      with preserveDrawingBuffer (what viser always does; a canvas read back needs it)
  dpr-half      the canvas at half resolution (dpr=0.5)
  gpu-flags     Chromium without --disable-gpu (the GPU process runs ANGLE on SwiftShader: the
                same software rasterizer a machine without GPU uses)

Every variant but dpr-half opens the page with dpr=--dpr (default 1, the full-resolution canvas
of a 1-DPR screen); the canvas size each variant drew is printed.

Figures per variant: <variant>_page_start_s (the page opened -> the board first drawn; the viewer
was already running), <variant>_draw_hz (board draws per second), <variant>_update_hz (draws at a
new pose per second), <variant>_browser_cpu_ms_per_draw (CPU of all the browser's processes per
draw; the gpu process's and the page renderer's share beside) and the load average. The machine
may be loaded by other work: compare variants within a run, not across runs.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))

from viewer import PROBE_JS, PROBE_STATE_JS, browser_flags, cpu_s, free_port, load, probe_state  # noqa: E402

GL_STATE_JS = ("const h = window.__hwallView; if (!h) return null; const g = h.renderer.getContext(); "
               "const c = g.canvas; const a = g.getContextAttributes(); "
               "const d = g.getExtension('WEBGL_debug_renderer_info'); "
               "return [c.width, c.height, a.antialias, window.devicePixelRatio, "
               "d ? g.getParameter(d.UNMASKED_RENDERER_WEBGL) : '?'];")

# The page's start, from its navigation (s): the HTML received, its scripts (three.js and ours)
# run: DOMContentLoaded), the board first drawn (the probe).
PAGE_START_JS = ("const n = performance.getEntriesByType('navigation')[0]; const p = window.__hwallProbe; "
                 "const m = {}; for (const e of performance.getEntriesByType('mark')) m[e.name] = e.startTime / 1000; "
                 "return [n.responseEnd / 1000, n.domContentLoadedEventEnd / 1000, "
                 "p && p.firstDrawMs ? (p.firstDrawMs - performance.timeOrigin) / 1000 : null, m];")

VARIANTS = ("current", "idle", "msaa", "preserve", "dpr-half", "gpu-flags")
DEFAULT_VARIANTS = VARIANTS


def process_kind(pid: int) -> str:
    try:
        # Chromium rewrites its command line as one string (its process title): split on both.
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").split()
    except OSError:
        return "other"
    kinds = [c.split("=", 1)[1] for c in cmd if c.startswith("--type=")]
    return kinds[0] if kinds else "other"


def cpu_by_kind(root_pid: int) -> dict[str, float]:
    from viewer import _children

    children, out, pids = _children(), {}, [root_pid]
    while pids:
        p = pids.pop()
        pids.extend(children.get(p, []))
        out[process_kind(p)] = out.get(process_kind(p), 0.0) + cpu_s(p, tree=False)
    return out


def run_variant(variant: str, args) -> dict:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    from hwall_py.view.scene import SessionScene

    urdf = str(ROOT / "description" / "hwall_rig.urdf")
    scene = SessionScene(urdf, port=free_port())
    profile = tempfile.mkdtemp(prefix="hwall-bench-draw-")
    stop = threading.Event()
    driver = None

    def feed():
        home = [0.0, 0.5236, 0.0, -1.5708, 0.0, -0.5236, 0.0]
        t0 = time.monotonic()
        while not stop.is_set():
            t = time.monotonic() - t0
            q = list(home)
            q[0] = 0.4 * math.sin(2 * math.pi * 0.25 * t)
            scene.set_joints(q)
            stop.wait(1.0 / args.rate_hz)

    feeder = threading.Thread(target=feed, daemon=True)
    try:
        options = webdriver.ChromeOptions()
        options.binary_location = shutil.which("chromium")
        options.page_load_strategy = "none"
        for flag in browser_flags(profile, args.window):
            if not (variant == "gpu-flags" and flag == "--disable-gpu"):
                options.add_argument(flag)
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
        driver.set_script_timeout(120)
        driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": PROBE_JS})
        if variant != "idle":
            feeder.start()
        query = f"dpr={0.5 if variant == 'dpr-half' else args.dpr:g}"
        query += "&antialias=1" if variant == "msaa" else "&preserve=1" if variant == "preserve" else ""
        driver.get(f"{scene.url}/?{query}")
        deadline = time.monotonic() + 180
        while not ((s := probe_state(driver)) and s[0]):
            if time.monotonic() > deadline:
                raise RuntimeError(f"{variant}: the board was not drawn within 180 s")
            time.sleep(0.1)
        time.sleep(2.0)  # shader compiles and the first frames are not the rate
        a, cpu_a = probe_state(driver), cpu_by_kind(driver.service.process.pid)
        time.sleep(args.seconds)
        b, cpu_b = probe_state(driver), cpu_by_kind(driver.service.process.pid)
        gl = driver.execute_script(GL_STATE_JS)
        page = driver.execute_script(PAGE_START_JS)
        driver.save_screenshot(str(args.out_dir / f"draw_{variant}.png"))
        span_s, draws = (b[3] - a[3]) / 1000, max(b[1] - a[1], 1)
        per_kind = {k: 1000 * (cpu_b.get(k, 0.0) - cpu_a.get(k, 0.0)) / draws for k in cpu_b}
        idle_ms_per_s = 1000 * sum(cpu_b.get(k, 0.0) - cpu_a.get(k, 0.0) for k in cpu_b) / span_s
        return {"draw_hz": (b[1] - a[1]) / span_s, "update_hz": (b[2] - a[2]) / span_s, "drawn": b[1] - a[1],
                "cpu_ms": sum(per_kind.values()), "per_kind": per_kind, "cpu_ms_per_s": idle_ms_per_s, "gl": gl,
                "page": page, "load": load()}
    finally:
        stop.set()
        if driver is not None:
            driver.quit()
        scene.close()
        shutil.rmtree(profile, ignore_errors=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--rate-hz", type=float, default=1000.0)
    parser.add_argument("--window", default="1280,720", help="the browser's window, pixels W,H")
    parser.add_argument("--variants", default=",".join(DEFAULT_VARIANTS), help=f"of {', '.join(VARIANTS)}")
    parser.add_argument("--dpr", type=float, default=1.0, help="the page's dpr for all variants but dpr-half")
    parser.add_argument("--out-dir", type=Path, default=ROOT / "build" / "bench_viewer")
    args = parser.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        parser.error(f"unknown variants {unknown}; known: {', '.join(VARIANTS)}")
    if not (shutil.which("chromium") and shutil.which("chromedriver")):
        print("bench/viewer_draw.py: needs Debian's chromium and chromium-driver (deps/apt-packages.txt)",
              file=sys.stderr)
        return 2
    args.out_dir.mkdir(parents=True, exist_ok=True)
    print(f"window {args.window}; dpr {args.dpr:g}; joints at {args.rate_hz:g} Hz; {args.seconds:g} s per variant")
    for variant in variants:
        r = run_variant(variant, args)
        kinds = ", ".join(f"{k} {v:.1f}" for k, v in sorted(r["per_kind"].items()) if v >= 0.05)
        print(f"{variant}_draw_hz: {r['draw_hz']:.1f}  ({r['load']})")
        print(f"{variant}_update_hz: {r['update_hz']:.1f}")
        if r["drawn"]:
            print(f"{variant}_browser_cpu_ms_per_draw: {r['cpu_ms']:.1f}  ({kinds}; canvas w,h,antialias,dpr,renderer "
                  f"{r['gl']})")
        else:
            print(f"{variant}_browser_cpu_ms_per_s: {r['cpu_ms_per_s']:.1f}  (no draw; the browser's CPU per second)")
        html_s, scripts_s, drawn_s, marks = r["page"]
        steps = ", ".join(f"{name.split(':')[1]} {t:.2f}" for name, t in sorted(marks.items(), key=lambda m: m[1]))
        print(f"{variant}_page_start_s: {drawn_s:.2f}  (page opened -> board drawn; HTML received {html_s:.2f}, "
              f"DOMContentLoaded {scripts_s:.2f}; the page's marks: {steps})")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
