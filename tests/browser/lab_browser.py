"""Browser test of ``make lab``: JupyterLab driven by Debian's Chromium through Playwright.

Run with ``make test-browser`` (not collected by pytest: the file name does not match
``test_*.py`` / ``*_test.py``, so ``make test`` needs no browser). For each notebook it

1. copies ``notebooks/`` into a temporary root (the run writes into ``<root>/results``, never into
   the repository), with fresh, empty JupyterLab user settings, runtime and config folders;
2. starts ``make lab`` on a free 127.0.0.1 port with a random token (so the test exercises the
   real recipe: no ``MPLBACKEND`` for the kernel, the venv's news/update overrides);
3. opens ``/lab/tree/notebooks/<name>.ipynb`` in headless Chromium, runs Run > Run All Cells and
   waits until every code cell has an execution count and the kernel is idle;
4. checks: at least ``min_images`` rendered images, no error output and no stderr with
   "Error"/"Traceback"/"Warning", a tqdm progress bar rendered as an ipywidget (not the
   "IProgress not found" text) when asked, no notification toast (the news prompt); then runs the
   notebook-specific ``checks`` callbacks (e.g. move the ``w_h`` slider, the figure must change);
5. saves screenshots and always stops the browser and the whole lab process group.

Usage: ``python tests/browser/lab_browser.py --screenshots DIR [--jupyter PATH] [NAME ...]``.
``--jupyter PATH`` runs ``PATH lab`` with the options of the ``make lab`` recipe instead of
``make lab`` (for a virtual environment that make did not build here): the same command line
without ``MPLBACKEND``, and ``etc/jupyterlab-overrides.json`` given to JupyterLab as
``labconfig/default_setting_overrides.json`` of the fresh config folder (where ``make lab``
installs it as the venv's ``overrides.json``).
"""

from __future__ import annotations

import argparse
import base64
import json
import math
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from playwright.sync_api import Locator, Page, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeout

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic"]
ERROR_WORDS = ("Error", "Traceback", "Warning")
Check = Callable[[Page, Path], None]


@dataclass
class Expect:
    """What a notebook must show after Run All.

    Attributes
    ----------
    min_images : int
        Rendered images (matplotlib figures) at least.
    progress_bar : bool
        A tqdm progress bar must render as an ipywidget.
    checks : list of callables
        ``check(page, shots_dir)`` run after the generic checks; raise AssertionError to fail.
    """

    min_images: int = 1
    progress_bar: bool = False
    checks: list[Check] = field(default_factory=list)


def log(msg: str) -> None:
    print(f"[lab_browser] {msg}", flush=True)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def lab_command(root_dir: Path, home: Path, args: str, jupyter: str | None) -> list[str]:
    """``make lab`` with ``LAB_DIR`` and ``LAB_ARGS``; with ``jupyter``, the recipe's command
    itself (see the module docstring), its overrides in ``home/jupyter-config/labconfig``."""
    if jupyter is None:
        return ["make", "--no-print-directory", "-C", str(ROOT), "lab", f"LAB_DIR={root_dir}",
                f"LAB_ARGS={args}"]
    overrides = json.loads((ROOT / "etc" / "jupyterlab-overrides.json").read_text())
    labconfig = home / "jupyter-config" / "labconfig"
    labconfig.mkdir(parents=True, exist_ok=True)
    (labconfig / "default_setting_overrides.json").write_text(json.dumps(overrides, indent=1))
    return ["env", "-u", "MPLBACKEND", jupyter, "lab", "--ip=127.0.0.1", "--no-browser",
            "--allow-root", f"--config={ROOT / 'etc' / 'jupyter_server_config.py'}",
            f"--ServerApp.root_dir={root_dir}", *args.split()]


def start_lab(root_dir: Path, home: Path, port: int, token: str, log_path: Path,
              timeout: float = 120.0, jupyter: str | None = None) -> subprocess.Popen:
    """Start ``make lab`` (or ``jupyter lab``, :func:`lab_command`) in its own process group
    and wait until the server answers."""
    env = dict(os.environ)
    env.update(JUPYTERLAB_SETTINGS_DIR=str(home / "lab-user-settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(home / "lab-workspaces"),
               JUPYTER_CONFIG_DIR=str(home / "jupyter-config"),
               JUPYTER_RUNTIME_DIR=str(home / "jupyter-runtime"),
               IPYTHONDIR=str(home / "ipython"))
    env.setdefault("MPLBACKEND", "Agg")  # as under make: the lab recipe must drop it
    args = f"--port={port} --ServerApp.port_retries=0 --IdentityProvider.token={token}"
    cmd = lab_command(root_dir, home, args, jupyter)
    with open(log_path, "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
    url = f"http://127.0.0.1:{port}/api/status?token={token}"
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        if proc.poll() is not None:
            raise RuntimeError(f"make lab exited with {proc.returncode}; log:\n"
                               f"{log_path.read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                if r.status == 200:
                    log(f"lab answers on port {port} after {time.perf_counter() - t0:.1f} s")
                    return proc
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            pass
        time.sleep(0.5)
    stop_lab(proc)
    raise RuntimeError(f"lab did not answer within {timeout} s; log:\n"
                       f"{log_path.read_text()[-3000:]}")


def stop_lab(proc: subprocess.Popen) -> None:
    """SIGTERM the lab's process group (make, jupyter, kernels); SIGKILL after 10 s."""
    if proc.poll() is not None:
        return
    for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 5)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(wait)
            break
        except subprocess.TimeoutExpired:
            continue
    # kernels are in the same session; make sure none survived the server
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def run_all_cells(page: Page, timeout_s: float) -> float:
    """Run > Run All Cells, then wait for every code cell's execution count; returns seconds."""
    kernel_idle(page, 90.0)  # the kernel is connected
    prompts = page.locator(".jp-Notebook .jp-CodeCell .jp-InputArea-prompt")
    t0 = time.perf_counter()
    for _attempt in range(3):
        page.locator(".lm-MenuBar-itemLabel:text-is('Run')").click()
        page.locator(".lm-Menu-itemLabel:text-is('Run All Cells')").click()
        try:  # Run All has started once a prompt shows [*] or a count
            page.wait_for_function(
                "() => [...document.querySelectorAll('.jp-Notebook .jp-CodeCell "
                ".jp-InputArea-prompt')].some(p => /\\[(\\*|\\d+)\\]/.test(p.textContent))",
                timeout=10_000, polling=100)
            break
        except PlaywrightTimeout:
            log(f"Run All did not start (prompts {prompts.all_inner_texts()}); again")
    else:
        raise AssertionError("Run > Run All Cells started no cell in 3 tries")
    page.wait_for_function(
        """() => {
            const cells = [...document.querySelectorAll('.jp-Notebook .jp-CodeCell')];
            if (!cells.length) return false;
            const done = cells.every(c => /^\\[\\d+\\]:$/.test(
                (c.querySelector('.jp-InputArea-prompt')?.textContent || '').trim()));
            const st = document.querySelector('.jp-Notebook-ExecutionIndicator')
                ?.getAttribute('data-status');
            return done && st === 'idle';
        }""", timeout=timeout_s * 1000, polling=500)
    return time.perf_counter() - t0


def images(page: Page) -> Locator:
    return page.locator(".jp-OutputArea .jp-RenderedImage img")


def check_outputs(page: Page, expect: Expect) -> None:
    """Generic checks after Run All: figures, no error text, widgets, no toast."""
    n_img = images(page).count()
    assert n_img >= expect.min_images, f"{n_img} rendered images, expected >= {expect.min_images}"
    n_err = page.locator('.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.error"]'
                         ).count()
    assert n_err == 0, f"{n_err} error outputs"
    stderr = page.locator('.jp-OutputArea-output[data-mime-type='
                          '"application/vnd.jupyter.stderr"]').all_inner_texts()
    bad = [t for t in stderr if any(w in t for w in ERROR_WORDS)]
    assert not bad, f"stderr output with an error or warning: {bad[:3]}"
    body = page.locator(".jp-Notebook").inner_text()
    for text in ("IProgress not found", "Error displaying widget", "Loading widget..."):
        assert text not in body, f"notebook shows {text!r}"
    if expect.progress_bar:
        n_bar = page.locator(".jp-OutputArea .widget-hprogress").count()
        assert n_bar >= 1, "no tqdm progress bar rendered as an ipywidget"
    toasts = page.locator(".Toastify__toast").all_inner_texts()
    assert not toasts, f"notification toast(s) visible: {toasts}"


def find_slider(page: Page, description: str) -> Locator:
    """The ipywidgets slider (``.widget-slider``) whose description label is ``description``."""
    sliders = page.locator(".widget-slider").filter(
        has=page.locator(f'.widget-label:text-is("{description}")'))
    assert sliders.count() == 1, f"{sliders.count()} sliders described {description!r}"
    return sliders.first


def slider_value(slider: Locator) -> str:
    return slider.locator(".widget-readout").inner_text().strip()


def move_slider(page: Page, description: str, steps: int) -> str:
    """Press ArrowRight (steps > 0) or ArrowLeft on the slider's handle; returns the readout."""
    slider = find_slider(page, description)
    handle = slider.locator(".noUi-handle").first
    handle.focus()
    for _ in range(abs(steps)):
        handle.press("ArrowRight" if steps > 0 else "ArrowLeft")
    return slider_value(slider)


def image_bytes(img: Locator) -> bytes:
    """Decoded bytes of a rendered image (its ``data:`` URL or, for a blob URL, a fetch)."""
    src = img.get_attribute("src") or ""
    if src.startswith("data:"):
        return base64.b64decode(src.split(",", 1)[1])
    b64 = img.evaluate("""async (el) => {
        const buf = await (await fetch(el.src)).arrayBuffer();
        let s = ''; for (const b of new Uint8Array(buf)) s += String.fromCharCode(b);
        return btoa(s); }""")
    return base64.b64decode(b64)


def kernel_idle(page: Page, timeout_s: float = 60.0) -> None:
    """Wait until the status bar reads "<kernel> | Idle"."""
    page.wait_for_function(
        "() => /\\|\\s*Idle/.test(document.querySelector('#jp-main-statusbar')"
        "?.textContent || '')", timeout=timeout_s * 1000, polling=100)


def settled_image(page: Page, img_index: int, timeout_s: float = 30.0,
                  quiet_s: float = 1.0) -> bytes:
    """Bytes of image ``img_index`` once the kernel is idle and they stay the same ``quiet_s``."""
    t0 = time.perf_counter()
    last, since = b"", time.perf_counter()
    while time.perf_counter() - t0 < timeout_s:
        kernel_idle(page, timeout_s)
        imgs = images(page)
        now = image_bytes(imgs.nth(img_index)) if imgs.count() > img_index else b""
        if now != last:
            last, since = now, time.perf_counter()
        elif now and time.perf_counter() - since >= quiet_s:
            return now
        page.wait_for_timeout(200)
    raise AssertionError(f"figure {img_index} did not settle within {timeout_s} s")


def slider_moves_figure(description: str, steps: int, expect_readout: str | None,
                        img_index: int = 0) -> Check:
    """Check: moving slider ``description`` by ``steps`` changes figure ``img_index``, and
    moving it back restores the very same bytes (the figure is a function of the slider).
    ``expect_readout=None``: the readout must only differ from the start."""

    def check(page: Page, shots: Path) -> None:
        before = settled_image(page, img_index)
        start = slider_value(find_slider(page, description))
        readout = move_slider(page, description, steps)
        if expect_readout is None:
            assert readout != start, f"{description} still reads {start!r}"
        else:
            assert readout == expect_readout, (f"{description} reads {readout!r}, "
                                               f"expected {expect_readout!r}")
        after = settled_image(page, img_index)
        page.screenshot(path=str(shots / f"slider_{description}_moved.png"))
        assert after != before, f"figure {img_index} unchanged after {description} -> {readout}"
        # one key press at a time: fast presses can leave the kernel one value behind the
        # readout (seen with ipywidgets 8.1.9 when nothing observes the slider)
        for _ in range(abs(steps)):
            back = move_slider(page, description, -1 if steps > 0 else 1)
            page.wait_for_timeout(400)
        assert back == start, f"{description} reads {back!r} after moving back, not {start!r}"
        again = settled_image(page, img_index)
        assert again == before, f"figure {img_index} differs after {description} returned " \
                                f"to {start}"
        log(f"{description} {start} -> {readout} -> {back}: figure {img_index} changed "
            f"({len(before)} -> {len(after)} bytes) and came back identical")

    return check


def slider_leaves_figure(description: str, steps: int, img_index: int = 0) -> Check:
    """Negative control: moving a slider not wired to the figure leaves its bytes unchanged."""

    def check(page: Page, shots: Path) -> None:
        before = settled_image(page, img_index)
        move_slider(page, description, steps)
        page.wait_for_timeout(2000)
        after = settled_image(page, img_index)
        assert after == before, f"figure {img_index} changed when {description!r} moved"

    return check


def click_button(page: Page, text: str) -> None:
    """Click the one ipywidgets button whose text is ``text``."""
    btn = page.locator(".jupyter-widgets.widget-button").filter(has_text=text)
    assert btn.count() == 1, f"{btn.count()} buttons labelled {text!r}"
    btn.first.click()


def new_image(page: Page, img_index: int, old: bytes, timeout_s: float = 90.0) -> bytes:
    """Bytes of image ``img_index`` once they differ from ``old`` and have settled."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout_s:
        imgs = images(page)
        if imgs.count() > img_index and image_bytes(imgs.nth(img_index)) != old:
            return settled_image(page, img_index, timeout_s)
        page.wait_for_timeout(200)
    raise AssertionError(f"figure {img_index} did not change within {timeout_s} s")


def slider_then_button_moves_figure(description: str, steps: int, button: str,
                                    img_index: int = 0) -> Check:
    """Check: move slider ``description`` by ``steps``, click ``button``: figure ``img_index``
    changes; move it back, click again: the very same bytes as before (a seeded rerun)."""

    def check(page: Page, shots: Path) -> None:
        before = settled_image(page, img_index)
        start = slider_value(find_slider(page, description))
        for _ in range(abs(steps)):
            readout = move_slider(page, description, 1 if steps > 0 else -1)
            page.wait_for_timeout(400)
        assert readout != start, f"{description} still reads {start!r}"
        page.wait_for_timeout(1500)  # the slider's state reaches the kernel (see below)
        assert settled_image(page, img_index) == before, \
            f"figure {img_index} changed before {button!r} was clicked"
        t0 = time.perf_counter()
        click_button(page, button)
        after = new_image(page, img_index, before)
        log(f"{description} {start} -> {readout}, {button!r}: new figure after "
            f"{time.perf_counter() - t0:.1f} s")
        page.screenshot(path=str(shots / f"slider_{description}_moved.png"))
        # one key press at a time: fast presses can leave the kernel one value behind the
        # readout (seen with ipywidgets 8.1.9 when nothing observes the slider)
        for _ in range(abs(steps)):
            back = move_slider(page, description, -1 if steps > 0 else 1)
            page.wait_for_timeout(400)
        assert back == start, f"{description} reads {back!r} after moving back, not {start!r}"
        # ipywidgets holds back a state update while one is unacknowledged, but sends a button
        # click at once: let the slider's last value reach the kernel before clicking
        page.wait_for_timeout(1500)
        kernel_idle(page)
        click_button(page, button)
        again = new_image(page, img_index, after)
        if again != before:
            for tag, b in (("before", before), ("after", after), ("again", again)):
                (shots / f"figure_{img_index}_{tag}.png").write_bytes(b)
        assert again == before, f"figure {img_index} differs after {description} returned " \
                                f"to {start} and {button!r} (see figure_{img_index}_*.png)"
        log(f"{description} back to {back}: figure {img_index} identical to the first run")

    return check


def screenshot_output(button: str, file_name: str) -> Check:
    """Save a screenshot of the outputs of the code cell that shows the button ``button``
    (the explorer: ``docs/explore.png`` is a copy of it)."""

    def check(page: Page, shots: Path) -> None:
        cell = page.locator(".jp-Notebook .jp-CodeCell").filter(
            has=page.locator(".jupyter-widgets.widget-button", has_text=button))
        assert cell.count() == 1, f"{cell.count()} cells show a button {button!r}"
        out = cell.first.locator(".jp-Cell-outputArea")
        out.scroll_into_view_if_needed()
        page.wait_for_timeout(500)
        out.screenshot(path=str(shots / file_name))
        log(f"screenshot {shots / file_name}")

    return check


def float_box(page: Page, description: str) -> Locator:
    """The ``<input>`` of the one ipywidgets FloatText described ``description``."""
    box = page.locator(".widget-text").filter(
        has=page.locator(f'.widget-label:text-is("{description}")'))
    assert box.count() == 1, f"{box.count()} text boxes described {description!r}"
    return box.first.locator("input")


def wait_value(page: Page, description: str, old: str, timeout_s: float = 20.0) -> str:
    """The value of text box ``description`` once it differs from ``old``."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout_s:
        now = float_box(page, description).input_value()
        if now != old:
            return now
        page.wait_for_timeout(100)
    raise AssertionError(f"{description!r} still reads {old!r} after {timeout_s} s")


def click_places_start_and_goal(start: tuple[float, float], goal: tuple[float, float],
                                map_spec: str = "synthetic") -> Check:
    """Check: a click on the explorer's place map (the ipympl canvas) off the map is refused;
    a click at the pixel of ``start`` [m] (:func:`magnav.viz.explore_app.place_fraction`)
    writes it into the start boxes, the toggle moves to "goal", a click at ``goal`` writes the
    goal boxes (within two pixels); then **Run episode** runs from there: the status line's
    first recorded truth is within 2 V dt + two pixels of the clicked start, its last within
    0.5 m of the clicked goal, and the run ended at the goal."""

    def check(page: Page, shots: Path) -> None:
        from magnav.io.datasets import load_field
        from magnav.viz.explore_app import place_fraction

        field = load_field(map_spec)
        canvas = page.locator(".jupyter-matplotlib-canvas-div canvas").first
        canvas.scroll_into_view_if_needed()
        box = canvas.bounding_box()
        assert box and box["width"] > 100, f"no ipympl canvas drawn (bounding box {box})"
        x0, x1, _, _ = field.extent
        tol = 2.0 * (x1 - x0) / box["width"]  # two pixels [m]
        page.locator(".widget-toggle-button", has_text="start").click()  # the first click
        # a click on the margin (the tick labels' corner) is refused and changes nothing
        boxes = [float_box(page, d).input_value() for d in ("start x", "start y")]
        page.mouse.click(box["x"] + 0.02 * box["width"], box["y"] + 0.98 * box["height"])
        refusal = page.locator(".widget-html", has_text="off the map")
        refusal.wait_for(timeout=20_000)
        assert [float_box(page, d).input_value() for d in ("start x", "start y")] == boxes
        log(f"a click off the map: {refusal.inner_text()!r}")
        placed = {}
        for which, (x, y), nxt in (("start", start, "goal"), ("goal", goal, "start")):
            old = float_box(page, f"{which} x").input_value()
            fx, fy = place_fraction(field, x, y)
            page.mouse.click(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
            got_x = float(wait_value(page, f"{which} x", old))
            page.wait_for_timeout(300)  # y follows x in the same message
            got_y = float(float_box(page, f"{which} y").input_value())
            assert abs(got_x - x) <= tol and abs(got_y - y) <= tol, \
                f"clicked the {which} at ({x}, {y}), the boxes read ({got_x}, {got_y})"
            active = page.locator(".widget-toggle-button.mod-active").inner_text().strip()
            assert active == nxt, f"after the {which} click the toggle reads {active!r}"
            placed[which] = (got_x, got_y)
            log(f"clicked the {which} at ({x}, {y}) m: boxes ({got_x}, {got_y})")
        kernel_idle(page)
        page.wait_for_timeout(1000)  # the markers' redraw
        canvas.screenshot(path=str(shots / "place_map_clicked.png"))
        status = page.locator(".widget-html", has_text="steps in").last
        before = status.inner_text()
        click_button(page, "Run episode")
        t0 = time.perf_counter()
        while status.inner_text() == before and time.perf_counter() - t0 < 90.0:
            page.wait_for_timeout(200)
        text = status.inner_text()
        m = re.search(r"truth from \(([-\d.]+), ([-\d.]+)\) to \(([-\d.]+), ([-\d.]+)\)", text)
        assert m, f"the status after the run reads {text!r}"
        fx0, fy0, ex, ey = map(float, m.groups())
        sx, sy = placed["start"]
        gx, gy = placed["goal"]
        assert math.hypot(fx0 - sx, fy0 - sy) <= 0.04 + tol, \
            f"the run's first truth ({fx0}, {fy0}) is not near the clicked start ({sx}, {sy})"
        assert math.hypot(ex - gx, ey - gy) <= 0.5, \
            f"the run's last truth ({ex}, {ey}) is not near the clicked goal ({gx}, {gy})"
        assert (float(float_box(page, "goal x").input_value()),
                float(float_box(page, "goal y").input_value())) == (gx, gy)
        summary = page.locator(".widget-html", has_text="termination").last.inner_text()
        assert "goal" in summary.split("\n")[-1], f"the run did not end at the goal: {summary!r}"
        kernel_idle(page)
        page.wait_for_timeout(1000)
        page.screenshot(path=str(shots / "clicked_run.png"))
        log(f"run from the clicks: {text}")

    return check


def run_notebook_in_lab(name: str, notebooks_dir: Path, shots: Path, expect: Expect,
                        timeout_s: float = 300.0, jupyter: str | None = None
                        ) -> dict[str, float]:
    """Run notebook ``name`` (without .ipynb) of a copy of ``notebooks_dir`` in ``make lab``.

    Returns the measured times [s] ``lab_start`` and ``run_all``. Raises AssertionError (or
    a Playwright error) when a check fails; the lab and the browser are stopped in any case.
    """
    shots = shots / name
    shutil.rmtree(shots, ignore_errors=True)
    shots.mkdir(parents=True)
    times: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix=f"lab-{name}-") as tmp:
        tmp_p = Path(tmp)
        root = tmp_p / "root"
        shutil.copytree(notebooks_dir, root / "notebooks",
                        ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        port, token = free_port(), secrets.token_hex(16)
        t0 = time.perf_counter()
        proc = start_lab(root, tmp_p, port, token, shots / "lab.log", jupyter=jupyter)
        times["lab_start"] = time.perf_counter() - t0
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=shutil.which("chromium"),
                                             args=CHROMIUM_ARGS)
                try:
                    page = browser.new_page(viewport={"width": 1400, "height": 1800})
                    _drive(page, name, port, token, shots, expect, timeout_s, times)
                finally:
                    browser.close()
        finally:
            stop_lab(proc)
    return times


def _drive(page: Page, name: str, port: int, token: str, shots: Path, expect: Expect,
           timeout_s: float, times: dict[str, float]) -> None:
    """Open the notebook, Run All, check; a screenshot ``FAILED.png`` on failure."""
    try:
        page.goto(f"http://127.0.0.1:{port}/lab/tree/notebooks/{name}.ipynb?token={token}")
        times["run_all"] = run_all_cells(page, timeout_s)
        log(f"{name}: Run All took {times['run_all']:.1f} s")
        page.wait_for_timeout(1500)  # late toasts and widget views
        page.screenshot(path=str(shots / "run_all.png"))
        check_outputs(page, expect)
        for i in range(min(images(page).count(), 6)):  # each figure as the user sees it
            images(page).nth(i).screenshot(path=str(shots / f"figure_{i}.png"))
        for check in expect.checks:
            check(page, shots)
    except Exception:
        page.screenshot(path=str(shots / "FAILED.png"))
        raise


def widget_notebook(path: Path) -> None:
    """Write a small notebook: slider ``w_h`` drives the slope of a line; ``other`` drives
    nothing (the negative control)."""
    src = [
        "import ipywidgets as widgets\nimport matplotlib.pyplot as plt\nimport numpy as np\n"
        "from IPython.display import display",
        "x = np.linspace(0.0, 1.0, 11)\n"
        "w_h = widgets.FloatSlider(value=1.0, min=0.0, max=10.0, step=0.5, description='w_h')\n"
        "other = widgets.IntSlider(value=0, min=0, max=10, description='other')\n\n\n"
        "def draw(w_h):\n"
        "    fig, ax = plt.subplots(figsize=(4, 3))\n"
        "    ax.plot(x, w_h * x)\n"
        "    ax.set_ylim(0.0, 10.0)\n"
        "    plt.show()\n\n\n"
        "out = widgets.interactive_output(draw, {'w_h': w_h})\n"
        "display(w_h, other, out)",
    ]
    cells = [{"cell_type": "code", "execution_count": None, "id": f"c{i}", "metadata": {},
              "outputs": [], "source": s} for i, s in enumerate(src)]
    nb = {"cells": cells, "nbformat": 4, "nbformat_minor": 5,
          "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3 (magnav)",
                                      "language": "python"}}}
    path.write_text(json.dumps(nb, indent=1))


def registry() -> dict[str, Expect]:
    """The notebooks to run and what each must show (explore.ipynb when it exists)."""
    return {
        "_widget_probe": Expect(min_images=1, checks=[
            slider_leaves_figure("other", 3),
            slider_moves_figure("w_h", 4, expect_readout="3.00"),
        ]),
        # figure 0: the run (changes only with a new run), figure 1: the decision at "step"
        "explore": Expect(min_images=2, progress_bar=False, checks=[
            screenshot_output("Run episode", "explorer.png"),  # the default run
            slider_then_button_moves_figure("w_h", 2, "Run episode", img_index=0),
            slider_leaves_figure("step", -3, img_index=0),
            slider_moves_figure("step", -5, expect_readout=None, img_index=1),
            click_places_start_and_goal(start=(1.0, 2.0), goal=(4.0, 3.0)),
        ]),
        "fig05_07_weight_sweep": Expect(min_images=3, progress_bar=True),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--screenshots", type=Path, required=True, help="folder for PNGs and logs")
    ap.add_argument("--timeout", type=float, default=300.0, help="Run All limit per notebook [s]")
    ap.add_argument("--jupyter", default=None,
                    help="run this jupyter's lab with make lab's options instead of make lab")
    ap.add_argument("names", nargs="*", help="notebooks to run (default: all in the registry)")
    args = ap.parse_args(argv)
    if shutil.which("chromium") is None:
        ap.error("chromium is not on PATH (Debian: apt-get install chromium)")
    reg = registry()
    names = args.names or list(reg)
    unknown = [n for n in names if n not in reg]
    if unknown:
        ap.error(f"names not in the registry: {unknown!r}; known: {sorted(reg)!r}")
    t_all = time.perf_counter()
    passed, failed = 0, 0
    with tempfile.TemporaryDirectory(prefix="lab-nbs-") as tmp:
        nbs = Path(tmp) / "notebooks"
        shutil.copytree(ROOT / "notebooks", nbs,
                        ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
        widget_notebook(nbs / "_widget_probe.ipynb")
        for name in names:
            if not (nbs / f"{name}.ipynb").is_file():
                log(f"{name}.ipynb is not in notebooks/ (yet): skipped")
                continue
            try:
                t = run_notebook_in_lab(name, nbs, args.screenshots, reg[name], args.timeout,
                                        jupyter=args.jupyter)
                log(f"PASS {name}: lab start {t['lab_start']:.1f} s, run all {t['run_all']:.1f} s")
                passed += 1
            except Exception as exc:  # report every notebook, fail at the end
                log(f"FAIL {name}: {type(exc).__name__}: {exc}")
                failed += 1
    log(f"total {time.perf_counter() - t_all:.1f} s")
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or not passed else 0


if __name__ == "__main__":
    sys.exit(main())
