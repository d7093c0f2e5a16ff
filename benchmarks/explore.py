"""Benchmark: ``ftcontrol explore`` in headless Chromium -- slider-to-plot latency and server memory.

Starts ``ftcontrol explore manipulator`` (a subprocess, as a user would), opens it in
Debian's ``/usr/bin/chromium`` through Playwright and makes, one after the other,
``--changes`` slider changes of each kind (one ArrowRight key press on the slider
handle, waiting until the page is up to date before the next):

- ``eta``: ``trigger.eta``, a runtime gain of the compiled loop (no rebuild);
- ``k1``: ``controller.k1``, compiled into the loop (every press is a new value: a
  new loop, compiled unless the disk cache has it);
- ``dt``: ``simulation.sample_time``, also compiled in.

For each change it records, in the browser's clock (``performance.now()``): the
key-down event on the slider handle, the server's echo (the status line turns to
``computing``), the animation frame after the one at which the plots' data source
holds new data, when Bokeh has repainted (``first``: a provisional CasADi-VM result
while a compile runs, if the app shows one) and the frame at which the status line
says the shown result is final (``final``). It prints median and p90 per kind, and the
server's RSS (``psutil``) after 50 and after ``--total`` changes (the rest are more
presses cycling through the three kinds).

Run (cold compile cache, as on CI)::

    FTCONTROL_CACHE_DIR=$(mktemp -d) .venv/bin/python benchmarks/explore.py --changes 24 --total 200

``--json PATH`` also writes every sample.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "ftcontrol"))

SLIDERS = {"eta": "trigger.eta", "k1": "controller.k1", "dt": "simulation.sample_time"}

#: JavaScript: arm a watcher before a key press. Every animation frame it notes the first
#: time (``performance.now()``) the server's echo (status ``computing``), new plot data,
#: and a final status of a newer generation are on the page. Panel renders each pane in
#: a shadow root, so the status line is found through them.
ARM = """(gen) => {
  const find = (root, sel) => { const hit = root.querySelector(sel); if (hit) return hit;
    for (const el of root.querySelectorAll('*')) { if (el.shadowRoot) { const f = find(el.shadowRoot, sel); if (f) return f } }
    return null };
  const host = find(document, '.ftx-status');
  const src = Bokeh.documents[0].get_model_by_name('ftx-series');
  const old = src.data['e1-0'];
  const w = window.__w = {t0: null, echo: null, seen: false, first: null, final: null};
  document.addEventListener('keydown', () => { w.t0 = performance.now() }, {capture: true, once: true});
  const tick = () => {
    const now = performance.now();
    const el = host && host.shadowRoot ? host.shadowRoot.querySelector('[data-state]') : null;
    const st = el ? el.dataset.state : '';
    if (w.t0 !== null && w.echo === null && st !== 'ready') w.echo = now;
    if (w.first === null && w.seen) w.first = now;  // the frame after the new data: its paint is done
    if (!w.seen && src.data['e1-0'] !== old) w.seen = true;
    if (w.first !== null && st === 'ready' && Number(el.dataset.gen || 0) > gen) { w.final = now; return }
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}"""


def quantile(values: list, q: float) -> float:
    """The ``q`` quantile (linear interpolation between order statistics)."""
    xs = sorted(values)
    pos = q * (len(xs) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def generation(pg) -> int:
    el = pg.locator(".ftx-status [data-state]")
    return int(el.first.get_attribute("data-gen") or 0) if el.count() else 0


def change(pg, key: str, timeout_ms: int) -> dict:
    """One ArrowRight press on ``key``'s slider; ms from the key-down to the echo, the first and the final plot."""
    pg.evaluate(ARM, generation(pg))
    handle = pg.locator(f".ftx-slider-{key.replace('.', '-').replace('_', '-')} .noUi-handle")
    handle.focus()
    handle.press("ArrowRight")
    pg.wait_for_function("() => window.__w.final !== null", timeout=timeout_ms)
    w = pg.evaluate("window.__w")
    el = pg.locator(".ftx-status [data-state]").first
    return {"echo": (w["echo"] or w["first"]) - w["t0"], "first": w["first"] - w["t0"], "final": w["final"] - w["t0"],
            "server_s": float(el.get_attribute("data-seconds") or "nan"), "engine": el.get_attribute("data-engine") or ""}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--changes", type=int, default=24, help="changes per kind (default 24)")
    ap.add_argument("--total", type=int, default=200, help="changes in all, for the memory figure (default 200)")
    ap.add_argument("--problem", default="manipulator")
    ap.add_argument("--kinds", default=",".join(SLIDERS), help="which changes, comma-separated (default eta,k1,dt)")
    ap.add_argument("--json", help="write every sample to this file")
    args = ap.parse_args(argv)
    import psutil
    from playwright.sync_api import sync_playwright
    from test_explore_server import start_server, stop_server

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    proc, url = start_server(args.problem)
    kinds = [k for k in args.kinds.split(",") if k]
    samples: dict = {kind: [] for kind in kinds}
    rss: dict = {}
    count = 0
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, headless=True)
            pg = browser.new_page(viewport={"width": 1300, "height": 1000})
            start = time.monotonic()
            pg.goto(url, timeout=300_000)
            pg.wait_for_selector("[data-state=ready]", timeout=300_000)
            print(f"first page ready after {time.monotonic() - start:.1f} s", flush=True)
            order = [kind for kind in kinds for _ in range(args.changes)]
            order += [kinds[i % len(kinds)] for i in range(max(0, args.total - len(order)))]
            for kind in order:
                sample = change(pg, SLIDERS[kind], 300_000)
                count += 1
                if len(samples[kind]) < args.changes:
                    samples[kind].append(sample)
                if count in (50, args.total):
                    rss[count] = psutil.Process(proc.pid).memory_info().rss / 2**20
                    print(f"RSS after {count} changes: {rss[count]:.0f} MiB", flush=True)
            browser.close()
    finally:
        code, out = stop_server(proc)
    print(f"\nload average {os.getloadavg()[0]:.1f} (2 cores); server exit {code}")
    print("| change | n | first plot median | p90 | final plot median | p90 | server compute median | echo median |")
    print("|---|---|---|---|---|---|---|---|")
    for kind, rows in samples.items():
        first, final = [r["first"] for r in rows], [r["final"] for r in rows]
        server, echo = [1e3 * r["server_s"] for r in rows], [r["echo"] for r in rows]
        print(f"| {kind} | {len(rows)} | {statistics.median(first):.0f} ms | {quantile(first, 0.9):.0f} ms | "
              f"{statistics.median(final):.0f} ms | {quantile(final, 0.9):.0f} ms | {statistics.median(server):.0f} ms | "
              f"{statistics.median(echo):.0f} ms |")
    if args.json:
        Path(args.json).write_text(json.dumps({"samples": samples, "rss_mib": rss}, indent=1))
    return 0 if code == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
