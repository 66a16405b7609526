"""The meshcat views in a real headless Chromium (Debian's chromium + chromium-driver, through Selenium).

Install them with ``.ci/install_browser.sh``. Without them the tests skip locally,
but fail under CI (``CI`` set); a browser that is installed but cannot start
always fails.

WebGL: headless Chromium has no GPU here; ``--enable-unsafe-swiftshader`` with
``--use-angle=swiftshader`` opts into SwiftShader, the software WebGL that
three.js then draws with (Chromium's silent fallback to it is deprecated).
``--host-resolver-rules`` makes every host but this machine unresolvable, so a
page that needed the network would visibly fail.

Pixel checks, on a 800 x 600 viewport (``test-artifacts/`` keeps the screenshots):

* background: the most common colour of the four corners;
* drawn: pixels farther than 40 (of 255, any channel) from it, in the middle
  half of the width where the rig stands: at least ``MIN_DRAWN``;
* the pendulum: pixels of its mode colour's hue (orange swing_up 15-40 deg,
  green balance 100-160 deg; saturation and value > 0.35): at least ``MIN_PENDULUM``;
* two times: pixels differing by more than 40 between the two screenshots: at
  least ``MIN_CHANGED``.

Set ``FURUTA_UPDATE_DOCS_IMG=1`` to copy the replay's screenshot to
``docs/img/meshcat_view.png`` (the README's picture).
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from viz_runs import SWITCH_TIME, synthetic_run

from furuta_pin import load_model
from furuta_pin.viz.live import LiveView
from furuta_pin.viz.replay import write_html
from furuta_pin.viz.scene import FurutaScene
from furuta_pin.viz.trajectory import Sample

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = Path(os.environ.get("FURUTA_TEST_ARTIFACTS", ROOT / "test-artifacts"))
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--disable-extensions",
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost, EXCLUDE 127.0.0.1",
)
WIDTH, HEIGHT = 800, 600
MIN_DRAWN = 5000  # [px] of 120 000 in the middle half
MIN_PENDULUM = 150  # [px]; the rod is about 6 px wide and 100-150 px long
MIN_CHANGED = 1000  # [px]
PAGE_TIMEOUT = 30.0  # [s]


def _find(name: str, *candidates: str) -> str | None:
    for c in candidates:
        if Path(c).is_file() and os.access(c, os.X_OK):
            return c
    return shutil.which(name)


@pytest.fixture(scope="module")
def browser():
    chromium = _find("chromium", "/usr/bin/chromium", "/usr/bin/chromium-browser")
    driver_path = _find("chromedriver", "/usr/bin/chromedriver")
    if chromium is None or driver_path is None:
        missing = "chromium" if chromium is None else "chromedriver"
        reason = (
            f"{missing} is not installed (run .ci/install_browser.sh: Debian's chromium, chromium-driver)"
        )
        if os.environ.get("CI"):
            pytest.fail(f"CI is set and {reason}")
        pytest.skip(reason)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="furuta-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--window-size={WIDTH},{HEIGHT}"):
        options.add_argument(flag)
    try:
        driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    except Exception as exc:  # any failure to start is a failure, loudly, never a skip
        shutil.rmtree(profile, ignore_errors=True)
        pytest.fail(
            f"Chromium ({chromium}, driver {driver_path}) could not start: {type(exc).__name__}: {exc}"
        )
    driver.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride",
        {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False},
    )
    driver.set_script_timeout(PAGE_TIMEOUT)
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def model():
    return load_model("hernandez_guzman")


def _wait(driver, script: str, what: str, *args):
    deadline = time.monotonic() + PAGE_TIMEOUT
    while time.monotonic() < deadline:
        value = driver.execute_script(script, *args)
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {PAGE_TIMEOUT:g} s waiting for {what}")


def _rendered(driver) -> None:
    """Ask the viewer for a render and wait two animation frames, so the canvas shows it."""
    driver.execute_async_script(
        "var done = arguments[arguments.length - 1]; viewer.set_dirty();"
        "requestAnimationFrame(function () { requestAnimationFrame(function () { done(); }); });"
    )


def _screenshot(driver, name: str) -> np.ndarray:
    from PIL import Image

    png = driver.get_screenshot_as_png()
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / name).write_bytes(png)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _background(img: np.ndarray) -> np.ndarray:
    corners = [tuple(img[0, 0]), tuple(img[0, -1]), tuple(img[-1, 0]), tuple(img[-1, -1])]
    return np.array(Counter(corners).most_common(1)[0][0])


def _drawn(img: np.ndarray) -> int:
    """Pixels unlike the background in the middle half of the width (where the rig stands)."""
    w = img.shape[1]
    region = img[:, w // 4 : 3 * w // 4]
    return int((np.abs(region - _background(img)).max(axis=2) > 40).sum())


def _hue_pixels(img: np.ndarray, lo: float, hi: float) -> int:
    """Pixels whose hue is in [lo, hi] degrees, with saturation and value above 0.35."""
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(img / 255.0)
    hue = 360.0 * hsv[..., 0]
    return int(((hue >= lo) & (hue <= hi) & (hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.35)).sum())


def _changed(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a - b).max(axis=2) > 40).sum())


ORANGE, GREEN = (15.0, 40.0), (100.0, 160.0)


def test_html_replay_draws_the_pendulum(browser, model, tmp_path):
    """The offline replay draws the rig and its mode-coloured pendulum, differently at two times, with no network."""
    run = synthetic_run(model)
    page = write_html(model, run, tmp_path / "replay.html")
    browser.get(page.resolve().as_uri())
    _wait(browser, "return document.body && document.body.dataset.sceneReady === '1'", "the scene")
    duration = browser.execute_script("return viewer.animator.duration")
    assert abs(duration - run.duration) < 1e-6  # the clip spans the run (three.js keeps float32 times)
    shots = {}
    for name, t in (("replay_swing_up.png", 0.3), ("replay_balance.png", 1.4)):
        browser.execute_script("viewer.animator.pause(); viewer.animator.seek(arguments[0]);", t)
        _rendered(browser)
        shots[name] = _screenshot(browser, name)
    swing, balance = shots["replay_swing_up.png"], shots["replay_balance.png"]
    counts = {
        "drawn": (_drawn(swing), _drawn(balance)),
        "orange at 0.3 s": _hue_pixels(swing, *ORANGE),
        "green at 1.4 s": _hue_pixels(balance, *GREEN),
        "green at 0.3 s": _hue_pixels(swing, *GREEN),
        "changed": _changed(swing, balance),
    }
    (ARTIFACTS / "replay_counts.txt").write_text(f"{counts}\n")
    assert min(counts["drawn"]) >= MIN_DRAWN, counts
    assert counts["orange at 0.3 s"] >= MIN_PENDULUM, counts  # swing_up before SWITCH_TIME
    assert counts["green at 1.4 s"] >= MIN_PENDULUM, counts  # balance after it
    assert counts["green at 0.3 s"] < MIN_PENDULUM, counts  # not green while swinging up
    assert counts["changed"] >= MIN_CHANGED, counts
    assert 0.3 < SWITCH_TIME < 1.4
    fetched = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert fetched == []
    if os.environ.get("FURUTA_UPDATE_DOCS_IMG"):
        (ROOT / "docs" / "img").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ARTIFACTS / "replay_balance.png", ROOT / "docs" / "img" / "meshcat_view.png")


_NODE_JS = """
var node = viewer.scene_tree;
for (var name of arguments[0]) { node = node.children[name]; if (node === undefined) return null; }
var mesh = node.children["<object>"];
if (mesh === undefined || mesh.object.type !== "Mesh") return null;
var p = node.object.position;
return [p.x, p.y, p.z];
"""


def test_live_server_draws_two_poses(browser, model):
    """Two poses pushed to the live server: each arrives (pendulum at the pushed place) and is drawn differently."""
    path = ["meshcat", "furuta", "visuals", "pendulum_0"]
    with LiveView() as view:
        scene = FurutaScene(model, view.viewer)
        poses = [(0.0, 0.3, -0.05, "swing_up"), (1.2, 2.6, 0.06, "balance")]
        browser.get(view.web_url)
        shots = []
        for k, (arm, pend, tau, mode) in enumerate(poses):
            scene.show(Sample(0.1 * k, np.array([arm, pend, 0.0, 0.0]), tau, mode))
            expected = scene.visual_placements(np.array([arm, pend]))["furuta/visuals/pendulum_0"][:3, 3]
            _wait(
                browser,
                "var p = (function () {" + _NODE_JS + "}).apply(null, [arguments[0]]);"
                "return p !== null && Math.hypot(p[0] - arguments[1][0], p[1] - arguments[1][1],"
                " p[2] - arguments[1][2]) < 1e-9;",
                f"pose {k} in the browser",
                path,
                expected.tolist(),
            )
            _rendered(browser)
            shots.append(_screenshot(browser, f"live_pose_{k}.png"))
        web_url = view.web_url
    counts = {
        "drawn": (_drawn(shots[0]), _drawn(shots[1])),
        "orange pose 0": _hue_pixels(shots[0], *ORANGE),
        "green pose 1": _hue_pixels(shots[1], *GREEN),
        "changed": _changed(shots[0], shots[1]),
    }
    (ARTIFACTS / "live_counts.txt").write_text(f"{counts} ({web_url})\n")
    assert min(counts["drawn"]) >= MIN_DRAWN, counts
    assert counts["orange pose 0"] >= MIN_PENDULUM, counts
    assert counts["green pose 1"] >= MIN_PENDULUM, counts
    assert counts["changed"] >= MIN_CHANGED, counts
