"""The explorer in a real browser: headless Chromium from the OS packages, driven by Playwright.

Skipped, with the reason, only outside CI when Chromium, Playwright or Panel is
missing; with ``CI`` set they must run (``.ci/run`` installs Chromium). The test
process computes every expected value on its own (``ftcontrol.check``, a fresh
simulation), so a stale plot or a wrong bound fails. Measurements (slider-to-plot
latency in the browser, the server's memory after 50 changes) are printed; with
``FTCONTROL_EXPLORE_SCREENSHOT=path.png`` the main view is saved there.
"""
from __future__ import annotations

import os
import shutil
import statistics
import time

import numpy as np
import pytest

from ftcontrol.explore import evaluate
from ftcontrol.explore.state import build, initial_texts
from symbolic.problem.file import load_problem

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _unavailable(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"{reason}: the browser tests must run in CI (.ci/run installs chromium)")
    pytest.skip(reason)


if CHROMIUM is None:
    _unavailable("no chromium on PATH (apt-get install chromium)")
try:
    from playwright.sync_api import sync_playwright
except ImportError:
    _unavailable("playwright is not installed (pip install -e '.[test]')")
try:
    import panel  # noqa: F401
except ImportError:
    _unavailable("panel is not installed (pip install -e '.[explore]')")

from test_explore_server import start_server, stop_server  # noqa: E402  (same folder)

pytestmark = pytest.mark.slow
READY = "[data-state=ready]"


@pytest.fixture(scope="module")
def server():
    proc, url = start_server("manipulator")
    yield proc, url
    code, out = stop_server(proc)  # SIGTERM after the whole module: a clean stop, exit 0
    assert code == 0 and "Traceback" not in out, out


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(server, browser):
    pg = browser.new_page(viewport={"width": 1300, "height": 1000}, permissions=["clipboard-read", "clipboard-write"])
    problems = []
    pg.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    pg.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    pg.goto(server[1])
    pg.wait_for_selector(READY, timeout=120_000)  # the first run builds the loop
    pg.problems = problems
    yield pg
    pg.close()


@pytest.fixture(scope="module")
def base():
    return load_problem("manipulator")


def data(pg, name: str) -> np.ndarray:
    return np.asarray(pg.evaluate(f"Bokeh.documents[0].get_model_by_name('{name}').data.v"), dtype=float)


def state(pg) -> dict:
    """The status line's ``data-state`` (ready, computing, invalid, ...) and ``data-gen``."""
    el = pg.locator(".ftx-status [data-state]")
    if el.count() == 0:
        return {}
    return {"state": el.first.get_attribute("data-state"), "gen": int(el.first.get_attribute("data-gen") or 0)}


def texts_on_screen(pg, base) -> dict:
    texts = {}
    for key in initial_texts(base):
        if key == "trigger.kind":
            continue
        texts[key] = pg.locator(f".ftx-text-{key.replace('.', '-').replace('_', '-')} input").input_value()
    texts["trigger.kind"] = base.trigger.kind
    return texts


def settle(pg, quiet: float = 1.5, timeout: float = 90.0) -> None:
    """Wait until the page shows an up-to-date run and nothing changes for ``quiet`` seconds."""
    end = time.monotonic() + timeout
    last, since = None, time.monotonic()
    while time.monotonic() < end:
        now = state(pg)
        if now != last:
            last, since = now, time.monotonic()
        elif now.get("state") == "ready" and time.monotonic() - since >= quiet:
            return
        time.sleep(0.1)
    raise AssertionError(f"the page did not settle: {last}")


def computed_ms(pg) -> float:
    """The server's own time for the shown result (validate, simulate, check), from the status line."""
    seconds = pg.locator(".ftx-status [data-state]").first.get_attribute("data-seconds")
    return 1e3 * float(seconds) if seconds else float("nan")


def slider_step(pg, key: str, presses: int = 1) -> float:
    """Press ArrowRight on a field's slider handle; return the ms until the error plot's data changed."""
    pg.evaluate("window.__old = Bokeh.documents[0].get_model_by_name('ftx-e1-0').data.v")
    handle = pg.locator(f".ftx-slider-{key.replace('.', '-')} .noUi-handle")
    handle.focus()
    pg.evaluate("window.__t0 = performance.now()")
    for _ in range(presses):
        handle.press("ArrowRight")
    pg.wait_for_function("""() => { const d = Bokeh.documents[0].get_model_by_name('ftx-e1-0').data.v;
                                    if (d !== window.__old) { window.__t1 = performance.now(); return true } return false }""",
                         timeout=60_000)
    return pg.evaluate("window.__t1 - window.__t0")


def test_the_page_loads_with_the_verdict_bounds_law_and_plots(page, base):
    report_bounds = evaluate.check_view(base).bounds
    assert page.locator(".ftx-T_star").inner_text() == f"{report_bounds['T_star']:.3g} s"
    assert page.locator(".ftx-T_L1").inner_text() == f"{report_bounds['T_L1']:.3g} s"
    assert page.locator("[data-verdict]").get_attribute("data-verdict") == evaluate.verdict(__import__("ftcontrol").check(base))
    e1 = data(page, "ftx-e1-0")
    assert e1.size > 100 and e1[0] == pytest.approx(base.simulation.x0[0] - np.sin(0.0))  # e1(0) = q1(0) - sin(0)
    page.locator(".ftx-latex .katex").nth(2 * 8 - 1).wait_for(state="attached", timeout=30_000)  # two channels' laws, typeset
    assert not page.problems, page.problems
    shot = os.environ.get("FTCONTROL_EXPLORE_SCREENSHOT")
    if shot:
        page.screenshot(path=shot, clip={"x": 0, "y": 0, "width": 1300, "height": 800})


def test_a_slider_change_updates_the_verdict_and_the_plot(page, base, capsys):
    latencies, server_side = [], []
    for _ in range(4):
        before = data(page, "ftx-e1-0")
        latencies.append(slider_step(page, "controller.k1"))
        settle(page, quiet=0.5)
        assert not np.array_equal(data(page, "ftx-e1-0"), before)
        server_side.append(computed_ms(page))
    texts = texts_on_screen(page, base)
    assert float(texts["controller.k1"]) == pytest.approx(float(base.controller.k1[0]) + 0.4)
    expected = evaluate.check_view(build(base, texts).problem).bounds
    assert page.locator(".ftx-T_star").inner_text() == f"{expected['T_star']:.3g} s"
    assert expected["T_star"] != evaluate.check_view(base).bounds["T_star"]  # the bound moved with the gain
    runtime = []  # trigger and observer gains are runtime inputs of the loop: no rebuild
    for key in ("trigger.eta", "observer.l1"):
        runtime.append(slider_step(page, key))
        settle(page, quiet=0.5)
        server_side.append(computed_ms(page))
    with capsys.disabled():
        print(f"\nexplore: slider change -> updated plot in the browser: k1 (loop rebuilt) {', '.join(f'{x:.0f}' for x in latencies)} ms "
              f"(median {statistics.median(latencies):.0f} ms); eta, l1 (runtime gains) {', '.join(f'{x:.0f}' for x in runtime)} ms; "
              f"of which the server computed {', '.join(f'{x:.0f}' for x in server_side)} ms")
    # a gain that breaks a necessary condition: verdict and failing row
    field = page.locator(".ftx-text-controller-gamma1 input")
    field.fill("1.2")
    field.press("Enter")
    page.wait_for_selector("[data-verdict=failed]", timeout=60_000)
    page.locator(".ftx-rows").get_by_text("C1.gamma1").wait_for(timeout=30_000)  # the failing row, beside the verdict
    field.fill("0.6")
    field.press("Enter")
    settle(page)
    assert page.locator("[data-verdict]").get_attribute("data-verdict") != "failed"


def test_a_bad_value_shows_the_cli_message_next_to_the_field(page, base):
    message = build(base, dict(initial_texts(base), **{"simulation.sample_time": "-0.001"})).errors["simulation.sample_time"]
    assert message == "simulation.sample_time: must be > 0, got -0.001"  # the loader's words (tied to the CLI in test_explore_state)
    field = page.locator(".ftx-text-simulation-sample-time input")
    field.fill("-0.001")
    field.press("Enter")
    error = page.locator(".ftx-error-simulation-sample-time")
    error.get_by_text(message).wait_for(timeout=60_000)
    box, err_box = field.bounding_box(), error.bounding_box()
    assert 0 <= err_box["y"] - (box["y"] + box["height"]) < 40 and abs(err_box["x"] - box["x"]) < 40  # right below the field
    assert state(page)["state"] == "invalid"
    field.fill("0.001")
    field.press("Enter")
    settle(page)
    assert error.inner_text().strip() == ""
    assert not page.problems, page.problems


def test_fifty_rapid_changes_end_on_the_newest_plot(page, base, server, capsys):
    psutil = pytest.importorskip("psutil")
    slider_step(page, "controller.k3", presses=50)
    settle(page, quiet=2.0)
    texts = texts_on_screen(page, base)
    assert float(texts["controller.k3"]) == pytest.approx(float(base.controller.k3[0]) + 5.0)
    expected = evaluate.run_view(build(base, texts).problem).series
    np.testing.assert_allclose(data(page, "ftx-e1-0"), expected["e1"][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(data(page, "ftx-u-1"), expected["u"][1], rtol=0, atol=1e-9)
    assert not page.problems, page.problems
    assert "internal error" not in page.locator(".ftx-status").inner_text()
    rss = psutil.Process(server[0].pid).memory_info().rss / 2**20
    with capsys.disabled():
        print(f"explore: server memory (RSS) after 50 rapid changes: {rss:.0f} MiB")
    assert rss < 4096  # a leak guard, not a goal


def test_save_never_overwrites_and_the_command_is_copied(page, base, tmp_path):
    page.get_by_text("Save / CLI").click()
    target = tmp_path / "explored.toml"
    path = page.locator(".ftx-save-path input")
    path.fill(str(target))
    path.press("Enter")
    page.locator(".ftx-save button").click()
    page.locator(".ftx-saved").wait_for(timeout=30_000)
    saved = load_problem(target)
    assert saved.controller.k3 == build(base, texts_on_screen(page, base)).problem.controller.k3
    before = target.read_bytes()
    page.locator(".ftx-save button").click()
    page.locator(".ftx-save-error").get_by_text("exists; tick 'overwrite'").wait_for(timeout=30_000)
    assert target.read_bytes() == before
    page.locator(".ftx-copy button").click()
    copied = page.evaluate("navigator.clipboard.readText()")
    assert copied == f"ftcontrol check {target}\nftcontrol simulate {target} --plot\n"  # the file now holds the screen
