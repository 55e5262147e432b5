"""A real browser: headless Chromium (SwiftShader WebGL) draws the ground and the robot where the
camera model says they are, both from the static HTML recording and from the live server.

Skipped only when no Chromium is installed and $CI is unset; in CI a missing Chromium fails.
"""
from __future__ import annotations

import os

import matplotlib.image
import numpy as np
import pytest

from bid_wbc.viz import (DEFAULT_CAMERA, DEFAULT_LOOK_HEIGHT, Scene, Style, frame_indices, log_row,
                         start_server, stop_server, write_html)
from bid_wbc.viz.browser import find_chromium, screenshot
from bid_wbc.viz.style import CAMERA_FOV_DEG, rgb
from conftest import cached_run

MASS, G, FPS = 50.0, 9.81, 30
WIDTH, HEIGHT = 1024, 768
STYLE = Style()


@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
            pytest.fail("CI is set but no Chromium was found: apt-get install -y chromium")
        pytest.skip("no Chromium installed (apt-get install -y chromium)")
    return path


def project(point, camera, look_at=(0.0, 0.0, 0.0), width=WIDTH, height=HEIGHT, fov_deg=CAMERA_FOV_DEG):
    """Pixel (column, row) of a world point seen by a z-up perspective camera looking at look_at."""
    camera, look_at = np.asarray(camera, float), np.asarray(look_at, float)
    forward = (look_at - camera) / np.linalg.norm(look_at - camera)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    v = np.asarray(point, float) - camera
    depth = v @ forward
    tan_half = np.tan(np.radians(fov_deg) / 2)
    x_ndc = (v @ right) / (depth * tan_half * width / height)
    y_ndc = (v @ up) / (depth * tan_half)
    return (x_ndc + 1) / 2 * width, (1 - y_ndc) / 2 * height


def pixels(png) -> np.ndarray:
    image = matplotlib.image.imread(png)
    return np.round(image[..., :3] * 255).astype(int)


@pytest.fixture(scope="module", params=["html", "live"])
def shot(request, chromium, tmp_path_factory):
    """(pixels, log, tick) of a screenshot of the HTML recording paused at a frame, or of the live
    viewer after ``Scene.update`` with that frame's row."""
    log = cached_run("qp", 2.0, 2.0, 0.0, 0.0, record_plan=True).log
    indices = frame_indices(log["t"], FPS)
    stance = log["stance_leg"][indices]
    force = np.linalg.norm(log["f_leg"][indices], axis=1)
    # a frame in mid-stance (same stance leg on both neighbouring frames), leg force > 1.5 m g
    frame = next(i for i in range(1, len(indices) - 1)
                 if stance[i - 1] == stance[i] == stance[i + 1] >= 0 and force[i] > 1.5 * MASS * G)
    k = int(indices[frame])
    directory = tmp_path_factory.mktemp(f"browser-{request.param}")
    if request.param == "html":
        html = write_html(log, directory / "run.html", MASS, fps=FPS)
        png = screenshot(html, directory / "run.png", time=frame / FPS + 1e-4, size=(WIDTH, HEIGHT),
                         chromium=chromium)
    else:
        vis, url = start_server()
        try:
            scene = Scene(vis, MASS, gravity=G)
            scene.setup()
            scene.update(log_row(log, k))
            png = screenshot(url, directory / "live.png", size=(WIDTH, HEIGHT), chromium=chromium)
        finally:
            stop_server(vis)
    return pixels(png), log, k


def test_screenshot_is_not_blank(shot):
    image, _, _ = shot
    assert image.shape == (HEIGHT, WIDTH, 3)
    assert image.reshape(-1, 3).std(axis=0).max() > 20


def test_ground_is_drawn_below_the_horizon(shot):
    image, _, _ = shot
    ground = np.all(np.abs(image - rgb(STYLE.ground)) <= 6, axis=2)   # unlit: its exact colour
    assert ground.mean() > 0.25
    assert ground[-150:].mean() > 0.8          # the bottom of the picture is ground
    assert ground[:100].mean() < 0.01          # the top is sky


def test_robot_is_drawn_where_the_camera_sees_it(shot):
    image, log, k = shot
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    # in the followed view the CoM's xy sits at the origin, look_height below the scene origin
    com = log["com_pos"][k]
    offset = np.array([com[0], com[1], DEFAULT_LOOK_HEIGHT])

    crimson = (r > 120) & (r > 2 * g) & (r > 1.6 * b)        # the lit CoM sphere
    rows, cols = np.nonzero(crimson)
    assert len(rows) > 150
    col, row = project(com - offset, DEFAULT_CAMERA)
    assert abs(cols.mean() - col) < 15 and abs(rows.mean() - row) < 15

    # stance leg (yellow) around the middle of the segment CoM -> stance foot
    leg = int(log["stance_leg"][k])
    assert leg in (0, 1)
    yellow = (r > 150) & (g > 120) & (b < 70) & (np.abs(r - g) < 80)
    col, row = project((com + log["foot_pos"][k, leg]) / 2 - offset, DEFAULT_CAMERA)
    window = yellow[int(row) - 25:int(row) + 25, int(col) - 25:int(col) + 25]
    assert window.sum() > 15

    # leg force arrow (green) from the CoM along f_leg: look 0.6 m along it
    green = (g > r + 40) & (g > b + 30)
    f_leg = log["f_leg"][k]
    col, row = project(com + 0.6 * f_leg / np.linalg.norm(f_leg) - offset, DEFAULT_CAMERA)
    window = green[int(row) - 25:int(row) + 25, int(col) - 25:int(col) + 25]
    assert window.sum() > 15


def test_live_run_finishes_while_a_browser_connects_and_leaves(chromium, tmp_path):
    """`bid-wbc run --view`: the loop waits for a browser, streams frames while it is connected
    and keeps going after it has gone (meshcat 0.3.2's bridge used to stop answering here)."""
    import subprocess
    import threading
    import time

    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.scenario import JoystickSchedule, Scenario
    from bid_wbc.viz import LiveView

    vis, url = start_server()
    browser = None
    try:
        view = LiveView(vis, mass=MASS, dt=1e-3, wait=True)
        result = {}
        scenario = Scenario(duration=3.0, joystick=JoystickSchedule.constant(1.0, 0.0, 0.0))
        run = threading.Thread(target=lambda: result.update(
            summary=simulate("paper", scenario, RunOptions(tracker="projection", record_plan=True),
                             on_tick=view.on_tick).summary), daemon=True)
        run.start()
        browser = subprocess.Popen(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
             "--enable-unsafe-swiftshader", "--window-size=400,300", "--remote-debugging-port=0",
             url], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(600):  # until the browser has connected and the loop runs
            if view.frames_drawn > 5:
                break
            time.sleep(0.1)
        assert view.frames_drawn > 5, "no browser connected to the live viewer"
        browser.kill()  # the browser goes away in the middle of the run
        browser.wait()
        run.join(120)  # a deadlock guard, not a timing assertion
        assert not run.is_alive(), "the live run is stuck talking to the Meshcat server"
        assert result["summary"]["status"] == "ok" and result["summary"]["ticks"] == 3000
        assert view.frames_drawn > 60  # it kept drawing (30 fps) after the browser had left
    finally:
        if browser is not None and browser.poll() is None:
            browser.kill()
        stop_server(vis)
