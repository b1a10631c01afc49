"""`rcube bench-view` / `make bench`: the 3D view's figures, measured in one run.

- The servo loop (10 kHz, pinned, serving on loopback) without a viewer and with `rcube view`'s
  page on it and a headless Chromium showing the page, in interleaved pairs of runs: late
  release points, skipped ones, lateness p99, medians side by side.
- In the runs with a viewer: the rate at which the page's server sent scene updates (goal ≥ 30
  Hz), and the rate at which the browser drew frames (SwiftShader on the machine's CPU: the
  frames in which the page's WebGL context was cleared and drawn, counted per animation frame).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

from .bench_service import SERVO_CPU, _loop_figures, _service
from .device import Device

VIEWPORT = {"width": 1000, "height": 640}
# The viewer takes about 5 s to start (the page, the browser) and measures the run's middle.
MIN_SECONDS = 15.0
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]
# Counts the WebGL clears (three.js clears once a frame it draws) and the animation frames in which
# there was one: the frames the browser drew.
COUNT_FRAMES = """
window.__clears = 0;
const getContext = HTMLCanvasElement.prototype.getContext;
HTMLCanvasElement.prototype.getContext = function (type, attrs) {
  const ctx = getContext.call(this, type, attrs);
  if (ctx && (type === 'webgl2' || type === 'webgl') && !ctx.__counted) {
    const clear = ctx.clear.bind(ctx);
    ctx.clear = (mask) => { window.__clears++; return clear(mask); };
    ctx.__counted = true;
  }
  return ctx;
};
"""
MEASURE_FPS = """(seconds) => new Promise((done) => {
  let drawn = 0, last = window.__clears; const t0 = performance.now();
  function frame() {
    if (window.__clears !== last) { drawn++; last = window.__clears; }
    if (performance.now() - t0 < seconds * 1000) requestAnimationFrame(frame);
    else done(drawn * 1000 / (performance.now() - t0));
  }
  requestAnimationFrame(frame);
})"""


def viewer(name: str, endpoint: str, seconds: float, avoid: int | None) -> dict:
    """The viewer's side (another process, off the servo's CPU): the page on the service and a
    headless Chromium on the page; its rates over `seconds` once the page is drawn."""
    from playwright.sync_api import sync_playwright

    from . import view
    from .client import Client

    if avoid is not None:
        os.sched_setaffinity(0, os.sched_getaffinity(0) - {avoid})
    server = view.pages.start("bench", port=0)
    client = Client(name, endpoint, timeout=10.0, keys=["view", "status"])
    page = view.LiveView(server, client).start()
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
            tab = b.new_page(viewport=VIEWPORT)
            tab.add_init_script(COUNT_FRAMES)
            tab.goto(view.pages.url(server))
            tab.get_by_role("button", name="Clear faults").wait_for(timeout=30_000)
            time.sleep(2.0)
            f0, r0, t0 = page.stats()["frames"], client.received.get("view", 0), time.monotonic()
            fps = tab.evaluate(MEASURE_FPS, seconds)
            dt = time.monotonic() - t0
            sent = (page.stats()["frames"] - f0) / dt
            received = (client.received.get("view", 0) - r0) / dt
            b.close()
    finally:
        page.stop()
        client.close()
        view.pages.stop(server)
    return {"updates_hz": sent, "view_received_hz": received, "browser_fps": fps,
            "viewport": f"{VIEWPORT['width']}x{VIEWPORT['height']}"}


def _viewer_process(name: str, ep: str, seconds: float):
    code = ("import json, sys; from rcube.bench_view import viewer; "
            "a = None if sys.argv[4] == '-' else int(sys.argv[4]); "
            "print(json.dumps(viewer(sys.argv[1], sys.argv[2], float(sys.argv[3]), a)))")
    avoid = "-" if SERVO_CPU is None else str(SERVO_CPU)
    return subprocess.Popen([sys.executable, "-c", code, name, ep, str(seconds), avoid],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def run(dev: Device, seconds: float = 20.0, pairs: int = 3) -> dict:
    """Each run `seconds` long; the viewer measures over the middle of its run."""
    without, with_view, views = [], [], []
    for i in range(pairs):
        for viewed in (False, True):
            svc, ep = _service(dev, seconds, "bench-view", True)
            try:
                if viewed:
                    p = _viewer_process("bench-view", ep, max(seconds - 12.0, 3.0))
                    out, err = p.communicate(timeout=seconds + 120)
                    if p.returncode != 0:
                        raise RuntimeError(f"the bench viewer failed: {err[-2000:]}")
                    views.append(json.loads(out))
                while not svc.finished():
                    time.sleep(0.05)
            finally:
                stopped = svc.stop()
            (with_view if viewed else without).append(_loop_figures(stopped["summary"]))
            print(f"bench-view: pair {i + 1}: {'with   ' if viewed else 'without'} {(with_view if viewed else without)[-1]}"
                  + (f" {views[-1]}" if viewed else ""), file=sys.stderr, flush=True)
    med = lambda runs, k: statistics.median(r[k] for r in runs)  # noqa: E731
    return {"seconds": seconds, "pairs": pairs, "servo_cpu": SERVO_CPU, "without": without, "with": with_view,
            "views": views,
            "median": {k: {"without": med(without, k), "with": med(with_view, k)}
                       for k in ("late", "skipped", "lateness_p99_us")},
            "updates_hz": statistics.median(v["updates_hz"] for v in views),
            "browser_fps": statistics.median(v["browser_fps"] for v in views)}


def format_results(r: dict) -> str:
    lines = [
        f"3D view: rcube view's page on a 10 kHz service (servo pinned to CPU {r['servo_cpu']}), headless Chromium "
        f"({r['views'][0]['viewport']}, SwiftShader) on it, medians of {r['pairs']} runs:",
        f"  scene updates sent by the page's server   {r['updates_hz']:.1f} Hz   (goal ≥ 30; each run "
        + ", ".join(f"{v['updates_hz']:.1f}" for v in r["views"]) + ")",
        f"  view messages the page received           {statistics.median(v['view_received_hz'] for v in r['views']):.1f} Hz"
        " (the service sends up to 60 Hz)",
        f"  frames drawn by the browser               {r['browser_fps']:.1f} fps (each run "
        + ", ".join(f"{v['browser_fps']:.1f}" for v in r["views"]) + ")",
        f"servo loop 10 kHz, {r['seconds']:g} s runs, {r['pairs']} interleaved pairs (with: the page and the browser), medians:",
        f"  {'':<26}{'without':>12}{'with':>12}",
    ]
    for k, label in (("late", "late release points"), ("skipped", "skipped release points"),
                     ("lateness_p99_us", "lateness p99 (µs)")):
        m = r["median"][k]
        lines.append(f"  {label:<26}{m['without']:>12.1f}{m['with']:>12.1f}")
    lines.append("  each run: " + "; ".join(
        f"{a['late']}/{a['skipped']}/{a['lateness_p99_us']:.1f} vs {b['late']}/{b['skipped']}/{b['lateness_p99_us']:.1f}"
        for a, b in zip(r["without"], r["with"])) + "  (late/skipped/p99 µs, without vs with)")
    return "\n".join(lines)
