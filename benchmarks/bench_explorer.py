"""Responsiveness of the explorer, browser round trip included (issue 18: <= 150 ms for a
single-turn update on a warm server).

Starts the real ``skicarve explore`` on a free loopback port, loads the page in headless
Chromium (Playwright, the system browser) and waits until the whole-turn sweep and the
carving diagram are done (warm server). Then it presses an arrow key on a slider handle
and times, inside the page, from the keydown event to the moment the displayed turn
radius changes (DOM mutation) and to the next animation frame after it (painted):
the key goes to Bokeh, the new value over the websocket to the server, which solves
the turn with ``sc.carved_turn``, redraws the figures and sends the changes back.

Cases (medians and 90th percentiles over N steps):

- traverse: the traverse slider, one degree back and forth (only the single turn and
  the markers are recomputed);
- speed: the speed slider, 0.1 m/s back and forth (the sweep restarts 0.25 s later in
  the background; each step waits until it is done);
- traverse while the carving diagram computes in a background thread (the mass is
  changed first, which restarts the diagram).

Baseline measured in the same run: ``sc.carved_turn`` for the same inputs in this
process, and the server's own compute and draw times as the page reports them.

    python benchmarks/bench_explorer.py [--n 30] [--chromium /usr/bin/chromium]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import socket
import statistics
import subprocess
import sys
import threading
import time

import skicarve as sc

ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

INSTALL = """() => {
  function deep(root) {
    if (root.querySelector('[data-q=radius]')) return root;
    for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) { const r = deep(el.shadowRoot); if (r) return r; }
    }
    return null;
  }
  const root = deep(document);
  const S = window.__sc = {root, t0: null, dom: null, paint: null, before: null};
  const text = () => { const e = root.querySelector('[data-q=radius]'); return e ? e.textContent : null; };
  window.addEventListener('keydown', () => {
    S.t0 = performance.now(); S.dom = null; S.paint = null; S.before = text();
  }, true);
  new MutationObserver(() => {
    if (S.t0 === null || S.dom !== null) return;
    if (text() !== S.before) {
      S.dom = performance.now();
      requestAnimationFrame(() => { S.paint = performance.now(); });
    }
  }).observe(root, {subtree: true, childList: true, characterData: true});
  return root !== null;
}"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(port: int):
    cmd = [sys.executable, "-m", "skicarve", "explore", "--port", str(port), "--no-browser"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ready = threading.Event()

    def reader():
        for line in proc.stdout:
            if "skicarve explorer:" in line:
                ready.set()

    threading.Thread(target=reader, daemon=True).start()
    if not ready.wait(300):
        proc.kill()
        raise SystemExit("the explorer did not start")
    return proc


def step(page, handle, key: str) -> tuple[float, float]:
    """Press ``key`` on ``handle``; (DOM update, next paint) in ms after the keydown."""
    handle.press(key)
    page.wait_for_function("() => window.__sc.paint !== null", timeout=30_000, polling=5)
    s = page.evaluate("() => window.__sc")
    return s["dom"] - s["t0"], s["paint"] - s["t0"]


def server_times(page) -> tuple[float, float]:
    txt = page.locator("[data-q=timing]").first.inner_text()
    m = re.search(r"computed in ([\d.]+) ms, drawn and sent in ([\d.]+) ms", txt)
    return (float(m.group(1)), float(m.group(2))) if m else (float("nan"), float("nan"))


def summary(name: str, dom: list[float], paint: list[float], comp: list[float], draw: list[float]) -> None:
    def q90(v):
        return sorted(v)[int(0.9 * (len(v) - 1))]

    print(
        f"{name:<34} DOM {statistics.median(dom):6.1f} ms (p90 {q90(dom):6.1f})   painted "
        f"{statistics.median(paint):6.1f} ms (p90 {q90(paint):6.1f}, max {max(paint):6.1f})   "
        f"server: compute {statistics.median(comp):5.1f} ms, draw+send {statistics.median(draw):5.1f} ms"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=30, help="steps per case")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    # baseline: the library call the page makes, in this process
    ski, snow = sc.builtin_ski("A"), sc.snow_preset("medium")
    sc.carved_turn(ski, snow, mass=80, speed=9, slope_deg=20, traverse_deg=90)
    lib = []
    for i in range(args.n):
        t = time.perf_counter()
        sc.carved_turn(ski, snow, mass=80, speed=9, slope_deg=20, traverse_deg=89 + (i % 2))
        lib.append(1e3 * (time.perf_counter() - t))

    port = free_port()
    proc = start_server(port)
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=args.chromium, headless=True, args=ARGS)
            page = b.new_page(viewport={"width": 1400, "height": 1300})
            t = time.perf_counter()
            page.goto(f"http://127.0.0.1:{port}/")
            page.wait_for_selector("[data-q=radius]", timeout=60_000)
            load = time.perf_counter() - t
            page.wait_for_selector("[data-q=sweep-done]", timeout=120_000)
            page.wait_for_selector("[data-q=diagram-done]", timeout=300_000)
            assert page.evaluate(INSTALL)
            trav = page.locator(".sc-traverse .noUi-handle")
            speed = page.locator(".sc-speed .noUi-handle")
            mass = page.locator(".sc-mass .noUi-handle")

            def run(handle, keys, wait_sweep=False, during_diagram=False):
                dom, paint, comp, draw = [], [], [], []
                for i in range(args.n):
                    d, pt = step(page, handle, keys[i % 2])
                    c, dr = server_times(page)
                    dom.append(d)
                    paint.append(pt)
                    comp.append(c)
                    draw.append(dr)
                    if wait_sweep:
                        page.wait_for_selector("[data-q=sweep-done]", timeout=120_000, state="attached")
                    if during_diagram and page.locator("[data-q=diagram-done]").count():
                        break
                    time.sleep(0.05)
                return dom, paint, comp, draw

            trav.focus()
            r_trav = run(trav, ("ArrowLeft", "ArrowRight"))
            speed.focus()
            r_speed = run(speed, ("ArrowRight", "ArrowLeft"), wait_sweep=True)
            mass.focus()
            mass.press("ArrowRight")  # restarts the carving diagram (after 0.6 s)
            page.wait_for_selector(".sc-diagram-status >> text=/diagram: \\d+\\//", timeout=30_000)
            trav.focus()
            r_diag = run(trav, ("ArrowLeft", "ArrowRight"), during_diagram=True)
            b.close()
    finally:
        proc.terminate()
        proc.wait(10)

    print(f"skicarve explorer, warm server, ski A, medium snow, 80 kg, 20°, 9 m/s, β 90° ({args.n} steps)")
    print(
        f"page load to first numbers: {load:.1f} s; load average {os.getloadavg()[0]:.1f} on "
        f"{os.cpu_count()} CPUs (the round trip is scheduling-bound on a loaded machine)"
    )
    print(f"baseline sc.carved_turn in this process: median {statistics.median(lib):.1f} ms")
    summary("traverse step (single turn)", *r_trav)
    summary("speed step (sweep restarts later)", *r_speed)
    summary(f"traverse step, diagram running ({len(r_diag[0])})", *r_diag)
    med = statistics.median(r_trav[1])
    worst = max(statistics.median(r_trav[1]), statistics.median(r_speed[1]))
    print(
        f"round trip / library call: {med / statistics.median(lib):.1f}x; target 150 ms (idle server): "
        f"{'met' if worst <= 150 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
