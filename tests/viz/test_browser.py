"""In a real browser: headless Chromium (Playwright) drives teleop and replays a recorded run.

Needs the ``chromium`` executable (Debian package ``chromium``; another path with
WRISTDRAKE_CHROMIUM) and the ``playwright`` Python package (its own browser
download is not used). Without them the tests are skipped with the reason.
"""

import io
import math
import os
import queue
import shutil
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from wristdrake.apps import teleop
from wristdrake.arms import kinematics
from wristdrake.scenarios import scenario as scen
from wristdrake.viz import operator as operator_input
from wristdrake.viz import visualization

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
WAIT_S = 120.0  # upper bound of every wait for the page or the simulation (a loaded machine
# runs the real-time loop far behind; a bound, not a timing check)


def _skip(reason):
    print(f"test_browser skipped: {reason}", file=sys.stderr)
    pytest.skip(reason, allow_module_level=True)


CHROMIUM = os.environ.get("WRISTDRAKE_CHROMIUM") or shutil.which("chromium")
if not CHROMIUM or not os.access(CHROMIUM, os.X_OK):
    _skip("no chromium executable (apt-get install chromium, or set WRISTDRAKE_CHROMIUM)")
try:
    from playwright.sync_api import sync_playwright
except ImportError:
    _skip("the playwright Python package is not installed (pip install playwright)")


@pytest.fixture(scope="module")
def browser():
    try:
        pw = sync_playwright().start()
    except Exception as e:  # noqa: BLE001 (any failure to start is a reason to skip)
        _skip(f"playwright could not start: {e}")
    try:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
    except Exception as e:  # noqa: BLE001
        pw.stop()
        _skip(f"chromium {CHROMIUM} could not be launched: {str(e).splitlines()[0]}")
    yield b
    b.close()
    pw.stop()


def wait_for(predicate, what, timeout=WAIT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def gui_row(page, name):
    return page.locator(f"li.cr:has(> div > span.property-name:text-is('{name}'))")


def open_controls(page, control):
    page.wait_for_function(
        "window.viewer && viewer.connection && viewer.connection.readyState === 1",
        timeout=WAIT_S * 1000,
    )
    page.wait_for_function(f"{control!r} in viewer.gui_controllers", timeout=WAIT_S * 1000)
    if page.locator(".dg.main > ul.closed").count():
        page.locator(".dg.main > .close-button").click()


def press(page, key):
    page.evaluate("document.activeElement && document.activeElement.blur()")
    page.keyboard.press(key)


def press_until(page, key, predicate, what, tries=5, each=6.0):
    """Press ``key`` until ``predicate()`` holds: a press the page sends while it is
    still applying the server's echo of the previous value can be lost, so a press
    that changed nothing is sent again (never one that did: the value is checked)."""
    for _ in range(tries):
        press(page, key)
        try:
            return wait_for(predicate, what, timeout=each)
        except AssertionError:
            continue
    raise AssertionError(f"{key!r} pressed {tries} times, still waiting for {what}")


def screenshot_colours(png):
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return pixels, len(np.unique(pixels, axis=0))


class SessionThread:
    """A teleop session in its own thread (Meshcat is used from the thread that made it).

    Every step's snapshot is kept (:meth:`first_since`), so a check of the motion looks
    at the first step past a threshold, however late this thread polls under load."""

    def __init__(self, scenario):
        self._urls = queue.Queue()
        self._stop = threading.Event()
        self.session = None
        self.error = None
        self.history = []
        self._thread = threading.Thread(target=self._serve, args=(scenario,), daemon=True)
        self._thread.start()
        self.url = self._urls.get(timeout=WAIT_S)
        if self.url is None:
            raise self.error

    def _serve(self, scenario):
        try:
            meshcat = visualization.start_meshcat()
            self.session = teleop.TeleopSession(meshcat, scenario, realtime=1.0)
        except Exception as e:  # noqa: BLE001 (handed to the test thread)
            self.error = e
            self._urls.put(None)
            return
        self._urls.put(meshcat.web_url())
        try:
            while not self._stop.is_set() and self.session.snapshot().t < 600.0:
                self.session.step()
                self.history.append(self.session.snapshot())
        finally:
            self.session.close()

    def snapshot(self):
        return self.session.snapshot()

    def first_since(self, start, predicate, what):
        """The first step's snapshot from ``history[start:]`` for which ``predicate`` holds."""

        def found():
            return next((s for s in self.history[start:] if predicate(s)), None)

        return wait_for(found, what)

    def close(self):
        self._stop.set()
        self._thread.join(timeout=WAIT_S)


def relative_rotation_axis_angle(R0, R1):
    """Axis (in the frame of R0) and angle of R0^T R1."""
    M = R0.T @ R1
    angle = math.acos(max(-1.0, min(1.0, (np.trace(M) - 1.0) / 2.0)))
    axis = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    norm = np.linalg.norm(axis)
    return (axis / norm if norm > 0 else axis), angle


def test_teleop_slider_and_keys_drive_the_arm(browser, tmp_path):
    # theta5 = 30 deg: away from the wrist singularity, so the hand moves at once.
    scenario = scen.load_scenario(text="initial_positions_deg: [0, 30, 60, 0, 30, 0]\n")
    server = SessionThread(scenario)
    page = browser.new_page(viewport={"width": 1280, "height": 760})
    try:
        page.goto(server.url, wait_until="load")
        wx = operator_input.TWIST_SLIDERS[0][0]
        open_controls(page, wx)

        # Slider: wx = 0.2 rad/s. The hand must turn about its own X6 axis
        # (constant hand-axes twist: R(t) = R0 exp([X6] phi)), the arm joints
        # 1-3 staying put (the wrist centre does not move).
        start = server.snapshot()
        box = gui_row(page, wx).locator("input[type=text]")
        box.fill("0.2")
        box.press("Enter")
        wait_for(lambda: server.snapshot().twist[0] == pytest.approx(0.2), "wx = 0.2")
        R0 = kinematics.hand_rotation(start.q)
        moved = server.first_since(
            0,
            lambda s: relative_rotation_axis_angle(R0, kinematics.hand_rotation(s.q))[1] > 0.2,
            "the hand to turn 0.2 rad",
        )
        axis, _ = relative_rotation_axis_angle(R0, kinematics.hand_rotation(moved.q))
        assert axis @ [1.0, 0.0, 0.0] > 0.999, axis
        np.testing.assert_array_equal(moved.q[:3], start.q[:3])
        assert moved.q[3] < start.q[3] and moved.q[5] > start.q[5]  # eqs. 4-5 signs

        # Space zeroes the twist; the arm then holds still.
        press(page, "Space")
        wait_for(lambda: not np.any(server.snapshot().twist), "the zero twist")
        held = wait_for(
            lambda: (lambda s: s if not np.any(s.rates) else None)(server.snapshot()), "zero rates"
        )

        # Keys: L five times = vz - 5 x 0.02 m/s (towards the base, away from the
        # elbow's reach limit). The wrist centre must move along -Z6 (back along
        # the probe), the hand keeping its orientation (w = 0 commanded).
        # (One press at a time: the page takes the server's echo of each value.)
        # The motion is measured from the held pose, before the first press: the arm
        # moves from that press on, however long the page takes over the others.
        since = len(server.history)
        begin = server.snapshot()
        for i in range(1, 6):
            press_until(
                page,
                "l",
                lambda: server.snapshot().twist[5] == pytest.approx(-0.02 * i),  # noqa: B023
                f"vz = {-0.02 * i:.2f} m/s",
            )
        np.testing.assert_array_equal(server.snapshot().twist[:5], np.zeros(5))
        p0 = kinematics.wrist_centre_position(begin.q)
        moved = server.first_since(
            since,
            lambda s: np.linalg.norm(kinematics.wrist_centre_position(s.q) - p0) > 0.03,
            "the wrist centre to move 3 cm",
        )
        R_held = kinematics.hand_rotation(held.q)
        d = R_held.T @ (kinematics.wrist_centre_position(moved.q) - p0)
        assert -d[2] / np.linalg.norm(d) > 0.999, d
        _, turned = relative_rotation_axis_angle(R_held, kinematics.hand_rotation(moved.q))
        assert turned < 1e-3  # rad

        png = page.screenshot(path=str(tmp_path / "teleop.png"))
        pixels, colours = screenshot_colours(png)
        assert colours > 100, f"screenshot looks blank ({colours} colours)"
        # The arm's blue links are drawn (SDF diffuse colour, shaded).
        blue = (pixels[:, 2] > 150) & (pixels[:, 0] < 120)
        assert blue.sum() > 500
    finally:
        page.close()
        server.close()


def test_recorded_page_replays_offline_with_the_trail(browser, tmp_path):
    # Paper's basic maneuver with the coordinated movement (fig. 7): 257 samples
    # at 1/32 s; the recording spans the run, t = 0 ... 8.03125 s.
    scenario = scen.load_scenario(EXAMPLES / "basic_coordinated.yaml")
    meshcat = visualization.start_meshcat()
    html = tmp_path / "run.html"
    log = visualization.simulate_with_meshcat(scenario, meshcat, html=html)
    page = browser.new_page(viewport={"width": 1000, "height": 700})
    outside = []
    page.on(
        "request",
        lambda r: None if r.url.startswith(("file:", "data:", "blob:")) else outside.append(r.url),
    )
    try:
        page.goto(html.as_uri(), wait_until="load")
        page.wait_for_function("window.viewer && viewer.animator", timeout=WAIT_S * 1000)
        duration = page.evaluate("viewer.animator.duration")
        end = (len(log.t)) * scenario.controller.period  # the run goes one period past 8 s
        assert abs(duration - end) <= 1.0 / 64.0 + 1e-9, duration

        # Sample k of the trail appears at t_k: hidden before, shown after.
        k = 200  # t = 6.25 s
        visible = f"""(t) => {{ viewer.animator.pause(); viewer.animator.seek(t);
            return viewer.scene_tree.find(["wristdrake", "tip_trail", "{k:06d}"])
                   .object.visible; }}"""
        assert page.evaluate(visible, float(log.t[k]) - 0.1) is False
        assert page.evaluate(visible, float(log.t[k]) + 0.1) is True

        page.evaluate("viewer.animator.seek(5.0)")
        time.sleep(0.3)
        pixels, colours = screenshot_colours(page.screenshot())
        assert colours > 100, f"screenshot looks blank ({colours} colours)"
        assert outside == [], f"the page fetched {outside}"
    finally:
        page.close()
