"""The explorer in a real browser: headless Chromium from the OS packages, driven by Playwright.

Skipped, with the reason, only outside CI when Chromium, Playwright or Panel is
missing; with ``CI`` set they must run (``.ci/run`` installs Chromium). The test
process computes every expected value on its own (``ftcontrol.check``, a fresh
simulation), so a stale plot or a wrong bound fails. Measurements (slider-to-plot
latency in the browser, the server's memory after 100 rapid changes) are printed; with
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
from ftcontrol.explore.app import css_name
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
    pg.goto(server[1], timeout=300_000)  # the session builds its page while the first loop is derived
    pg.wait_for_selector(READY, timeout=600_000)  # the first run derives and compiles the loop (cold cache on CI)
    pg.problems = problems
    yield pg
    pg.close()


@pytest.fixture(scope="module")
def base():
    return load_problem("manipulator")


#: The browser's copy of a plotted signal: a column of the plots' shared data source.
COLUMN = "Bokeh.documents[0].get_model_by_name('ftx-series').data['{}']"


def data(pg, column: str) -> np.ndarray:
    """A plotted signal as the browser holds it (``e1-0``, ``u-1``, ...; see `ftcontrol.explore.plots`)."""
    return np.asarray(pg.evaluate(COLUMN.format(column)), dtype=float)


def state(pg) -> dict:
    """The status line's ``data-state`` (ready, computing, compiling, provisional, invalid, ...) and ``data-gen``."""
    el = pg.locator(".ftx-status [data-state]")
    if el.count() == 0:
        return {}
    return {"state": el.first.get_attribute("data-state"), "gen": int(el.first.get_attribute("data-gen") or 0)}


def status(pg, name: str) -> str:
    """A ``data-*`` attribute of the status line (``engine``, ``compiles``, ``seconds``)."""
    return pg.locator(".ftx-status [data-state]").first.get_attribute(f"data-{name}") or ""


def texts_on_screen(pg, base) -> dict:
    texts = {}
    for key in initial_texts(base):
        if key == "trigger.kind":
            continue
        texts[key] = pg.locator(f".ftx-text-{css_name(key)} input").input_value()
    texts["trigger.kind"] = base.trigger.kind
    return texts


def settle(pg, quiet: float = 1.5, timeout: float = 600.0) -> None:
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
    pg.evaluate(f"window.__old = {COLUMN.format('e1-0')}")
    handle = pg.locator(f".ftx-slider-{key.replace('.', '-')} .noUi-handle")
    handle.focus()
    pg.evaluate("window.__t0 = performance.now()")
    for _ in range(presses):
        handle.press("ArrowRight")
    pg.wait_for_function("""() => { const d = """ + COLUMN.format("e1-0") + """;
                                    if (d !== window.__old) { window.__t1 = performance.now(); return true } return false }""",
                         timeout=600_000)
    return pg.evaluate("window.__t1 - window.__t0")


def test_the_page_loads_with_the_verdict_bounds_law_and_plots(page, base):
    report_bounds = evaluate.check_view(base).bounds
    assert page.locator(".ftx-T_star").inner_text() == f"{report_bounds['T_star']:.3g} s"
    assert page.locator(".ftx-T_L1").inner_text() == f"{report_bounds['T_L1']:.3g} s"
    assert page.locator("[data-verdict]").get_attribute("data-verdict") == evaluate.verdict(__import__("ftcontrol").check(base))
    e1 = data(page, "e1-0")
    assert e1.size > 100 and e1[0] == pytest.approx(base.simulation.x0[0] - np.sin(0.0))  # e1(0) = q1(0) - sin(0)
    page.locator(".ftx-latex .katex").nth(2 * 8 - 1).wait_for(state="attached", timeout=30_000)  # two channels' laws, typeset
    assert not page.problems, page.problems
    shot = os.environ.get("FTCONTROL_EXPLORE_SCREENSHOT")
    if shot:
        page.screenshot(path=shot, clip={"x": 0, "y": 0, "width": 1300, "height": 800})


def test_a_slider_change_updates_the_verdict_and_the_plot(page, base, capsys):
    latencies, server_side = [], []
    for _ in range(4):
        before = data(page, "e1-0")
        latencies.append(slider_step(page, "controller.k1"))
        settle(page, quiet=0.5)
        assert not np.array_equal(data(page, "e1-0"), before)
        server_side.append(computed_ms(page))
    texts = texts_on_screen(page, base)
    assert float(texts["controller.k1"]) == pytest.approx(float(base.controller.k1[0]) + 0.4)
    expected = evaluate.check_view(build(base, texts).problem).bounds
    assert page.locator(".ftx-T_star").inner_text() == f"{expected['T_star']:.3g} s"
    assert expected["T_star"] != evaluate.check_view(base).bounds["T_star"]  # the bound moved with the gain
    runtime = []  # trigger and observer gains are runtime inputs of the compiled loop: nothing is compiled
    kernels = status(page, "compiles")
    for key in ("trigger.eta", "observer.l1"):
        runtime.append(slider_step(page, key))
        settle(page, quiet=0.5)
        server_side.append(computed_ms(page))
        assert status(page, "engine") == "compiled" and status(page, "compiles") == kernels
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


def test_an_initial_state_field_per_state_moves_the_start_of_the_plot(page, base):
    field = page.locator(".ftx-text-simulation-x0-0 input")
    assert field.input_value() == "-1.5" and page.get_by_text("q1(0) [rad]").count() == 1
    field.fill("abc")
    field.press("Enter")
    message = build(base, dict(initial_texts(base), **{"simulation.x0[0]": "abc"})).errors["simulation.x0[0]"]
    page.locator(".ftx-error-simulation-x0-0").get_by_text(message).wait_for(timeout=60_000)
    field.fill("-1")
    field.press("Enter")
    settle(page)
    assert page.locator(".ftx-error-simulation-x0-0").inner_text().strip() == ""
    assert data(page, "e1-0")[0] == pytest.approx(-1.0 - np.sin(0.0))  # e1(0) = q1(0) - sin(0), the new start
    assert status(page, "engine") == "compiled"


def assert_newest_plot(pg, base) -> dict:
    """The plots on the page are the compiled run of the texts on the page (computed here, independently)."""
    texts = texts_on_screen(pg, base)
    assert status(pg, "engine") == "compiled"
    expected = evaluate.run_view(build(base, texts).problem, wait=float("inf")).series  # the same compiled loop
    np.testing.assert_allclose(data(pg, "e1-0"), expected["e1"][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(data(pg, "u-1"), expected["u"][1], rtol=0, atol=1e-9)
    assert not pg.problems, pg.problems
    assert "internal error" not in pg.locator(".ftx-status").inner_text()
    return texts


def test_fifty_rapid_changes_end_on_the_newest_plot(page, base, server, capsys):
    psutil = pytest.importorskip("psutil")
    kernels = status(page, "compiles")
    eta = float(texts_on_screen(page, base)["trigger.eta"])
    slider_step(page, "trigger.eta", presses=50)  # a runtime gain: the compiled loop runs 50 values, nothing is compiled
    settle(page, quiet=2.0)
    assert float(assert_newest_plot(page, base)["trigger.eta"]) == pytest.approx(min(1.0, eta + 0.5))
    assert status(page, "compiles") == kernels
    slider_step(page, "controller.k3", presses=50)  # compiled in: only the newest of the 50 loops has to be built
    settle(page, quiet=2.0)
    assert float(assert_newest_plot(page, base)["controller.k3"]) == pytest.approx(float(base.controller.k3[0]) + 5.0)
    rss = psutil.Process(server[0].pid).memory_info().rss / 2**20
    with capsys.disabled():
        print(f"explore: server memory (RSS) after 100 rapid changes: {rss:.0f} MiB; compiled kernels {kernels} -> "
              f"{status(page, 'compiles')}")
    assert rss < 4096  # a leak guard, not a goal (benchmarks/explore.py measures 50 and 200 changes)


def test_save_never_overwrites_and_the_command_is_copied(page, base, tmp_path):
    page.get_by_text("Save / CLI").click()
    target = tmp_path / "explored.toml"
    path = page.locator(".ftx-save-path input")
    path.fill(str(target))
    path.press("Enter")
    page.locator(".ftx-save button").click()
    page.locator(".ftx-saved").wait_for(timeout=30_000)
    saved = load_problem(target)
    on_screen = build(base, texts_on_screen(page, base)).problem
    assert saved.controller.k3 == on_screen.controller.k3 and saved.simulation.x0 == on_screen.simulation.x0 == (-1.0, 0.0, 2.0, 0.0)
    before = target.read_bytes()
    page.locator(".ftx-save button").click()
    page.locator(".ftx-save-error").get_by_text("exists; tick 'overwrite'").wait_for(timeout=30_000)
    assert target.read_bytes() == before
    page.locator(".ftx-copy button").click()
    copied = page.evaluate("navigator.clipboard.readText()")
    assert copied == f"ftcontrol check {target}\nftcontrol simulate {target} --plot\n"  # the file now holds the screen
