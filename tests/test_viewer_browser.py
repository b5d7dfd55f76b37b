"""End to end: ``eyehand view`` in a subprocess, opened in headless Chromium (the Debian browser,
never a downloaded one) through Playwright."""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from test_viewer import SCENARIO, free_port

sync_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs the Debian chromium package")
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    # two tabs at once: keep the one behind from being throttled (its DOM would lag)
    "--disable-background-timer-throttling",
    "--disable-renderer-backgrounding",
    "--disable-backgrounding-occluded-windows",
]


def _sim_time(page) -> float:
    m = re.search(r"t = (\d+\.\d+) s", page.locator("body").inner_text())
    assert m, "no simulation time in the page"
    return float(m.group(1))


@contextlib.contextmanager
def serving(scen):
    """``eyehand view SCEN`` in a subprocess, once it prints its tokened URL (``proc.url``); its
    output is drained (never blocking its prints) into ``proc.output``; stopped at the end."""
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "eyehand.cli", "view", str(scen), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        lines = []
        deadline = time.time() + 90
        while time.time() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "eyehand view: serving" in line:
                break
        assert any("serving" in x for x in lines), "".join(lines)
        m = re.search(rf"http://127\.0\.0\.1:{port}/\?token=[A-Za-z0-9_-]{{24,}}", lines[-1])
        assert m, lines[-1]  # the printed URL carries the token
        threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()
        proc.output, proc.url, proc.port = lines, m.group(0), port
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:  # pragma: no cover
                proc.kill()
                proc.wait()


@pytest.fixture
def viewer(tmp_path):
    scen = tmp_path / "table.toml"
    scen.write_text(SCENARIO, encoding="utf-8")
    with serving(scen) as proc:
        yield proc, proc.port


def test_browser_shows_the_scene_and_drives_a_reach(viewer, tmp_path):
    from PIL import Image

    proc, port = viewer
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            bare = browser.new_page()
            assert bare.goto(f"http://127.0.0.1:{port}/").status == 403  # no token, no page
            bare.close()
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(proc.url)
            page.get_by_text(re.compile(r"alice phase: idle")).wait_for(timeout=60_000)
            page.locator("canvas").first.wait_for(timeout=30_000)
            time.sleep(4.0)  # let the meshes and the eye images arrive and render
            shot = tmp_path / "viewer.png"
            page.screenshot(path=str(shot))
            img = np.asarray(Image.open(io.BytesIO(shot.read_bytes())).convert("RGB")).astype(int)
            scene = img[:, :900]  # left of the control panel
            assert scene.std() > 10.0  # not blank
            assert len(np.unique(scene.reshape(-1, 3), axis=0)) > 200
            r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
            body = (r > g + 40) & (r > b + 60)  # the agent's orange capsules
            assert body.mean() > 0.003

            other = browser.new_page(viewport={"width": 1280, "height": 800})
            other.goto(proc.url)
            other.get_by_text(re.compile(r"alice phase: idle")).wait_for(timeout=60_000)

            page.bring_to_front()
            # pause, ask for the reach, step one tick: the first phase stays on the page until resumed
            page.get_by_text("Paused", exact=True).click()
            page.get_by_text(re.compile(r"t = [0-9.]+ s of 3 s, paused")).wait_for(timeout=20_000)
            page.get_by_role("button", name="Reach for object").click()
            page.get_by_text("alice: reach for glass").wait_for(timeout=20_000)
            page.get_by_role("button", name="Step one tick").click()
            try:
                page.get_by_text(re.compile(r"alice phase: look, status: running, target: glass")).wait_for(
                    timeout=20_000
                )
            except sync_api.TimeoutError:  # pragma: no cover - say what the page showed instead
                pytest.fail(
                    "no reach phase in the page:\n"
                    + page.locator("body").inner_text()[:800]
                    + "\n--- viewer output:\n"
                    + "".join(proc.output)[-2000:]
                )
            other.get_by_text(re.compile(r"alice phase: look, status: running")).wait_for(timeout=20_000)
            page.get_by_text("Paused", exact=True).click()  # resume: the reach runs to its end
            for pg in (page, other):
                pg.get_by_text(
                    re.compile(
                        r"alice reach glass \(right hand\) at [0-9.]+ s: look [0-9.]+ > "
                        r"visual_reach [0-9.]+ > correction [0-9.]+ > done [0-9.]+ = reached"
                    )
                ).wait_for(timeout=30_000)
            assert re.search(r"running x1\.0", page.locator("body").inner_text())

            page.close()  # one browser leaves mid-run
            t0 = _sim_time(other)
            time.sleep(2.0)
            t1 = _sim_time(other)
            assert t1 > t0 + 1.0  # the simulation runs on, in real time, for the one still there
            assert proc.poll() is None
        finally:
            browser.close()
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(20) == 0


def test_browser_shows_a_sound(tmp_path):
    """A long clink in the page: while it rings, the panel names it (its ring is in the scene)."""
    scen = tmp_path / "clink.toml"
    scen.write_text(
        SCENARIO
        + '\n[[events]]\nat = 0.5\ndo = "sound"\nsource = "glass"\nlevel_db = 70.0\nduration = 60.0\nkind = "impact"\n',
        encoding="utf-8",
    )
    with serving(scen) as proc:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.goto(proc.url)  # the simulation starts now; the sound comes at 0.5 s and lasts 60 s
                page.get_by_text("sound: impact glass 70 dB").wait_for(timeout=60_000)
                assert _sim_time(page) >= 0.5
            finally:
                browser.close()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(20) == 0
