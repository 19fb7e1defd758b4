"""The replays of a real short run, opened in headless Chromium.

A short pick-and-place among an obstacle (two demonstrations of 4 s)
writes `replay.html` and `replay_demos.html`; Chromium (Debian's
`chromium` and `chromium-driver`, driven by selenium) renders them at
1280x800 with WebGL in software, and the screenshots are measured:
coloured scene pixels (not the grey background, the grid or the control
panel) fill at least 10% of the frame, the arm moved between two animation
times, and the page raised no JavaScript error. Skipped where no Chromium
is installed (`.ci/run` installs it).
"""

import io
import json
import time
from pathlib import Path

import numpy as np
import pytest
from chromium import chromium, page_errors

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.experiments.experiment import simulate
from drake_imitation.experiments.replay import (
    DEMO_GAP_S,
    MEAN_PATH,
    camera_pose,
)
from drake_imitation.station.loading import load_scenario

pytestmark = [
    pytest.mark.drake,  # needs pydrake (see conftest.py)
    pytest.mark.slow,  # minutes of simulation: the slow tier
]

SCENARIO = (
    Path(__file__).resolve().parent.parent
    / "scenarios"
    / "pick_and_place_obstacle.yaml"
)
# The arm's model instance (human_arm.sdf, both arms): its path in Meshcat.
ARM = "human_arm"
WIDTH, HEIGHT = 1280, 800
# A pixel is coloured where its channels differ by this much (of 255):
# Meshcat's background, its grid and the dark control panel are grey.
CHROMA = 40


@pytest.fixture(scope="module")
def browser():
    with chromium(WIDTH, HEIGHT) as driver:
        yield driver


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    scenario = load_scenario(SCENARIO)
    scenario.demonstration.num_demonstrations = 2
    scenario.demonstration.duration = [4.0, 4.0]
    out = tmp_path_factory.mktemp("replay") / "out"
    metrics = simulate(scenario, out)
    return scenario, out, metrics


class Page:
    """A replay loaded in the browser, its animation paused."""

    def __init__(self, driver, path):
        self.driver = driver
        driver.get(path.resolve().as_uri())
        # The scene and the animation arrive as data: URLs, asynchronously.
        deadline = time.monotonic() + 60
        while not self.js(
            "return typeof viewer !== 'undefined' && "
            "viewer.animator.actions.length > 0"
        ):
            assert time.monotonic() < deadline, f"{path.name} never loaded"
            time.sleep(0.2)
        self.js("viewer.animator.pause()")
        self.duration = self.js("return viewer.animator.duration")

    def js(self, script):
        return self.driver.execute_script(script)

    def seek(self, t):
        """Sets the animation time with its control (the time scrubber)."""
        self.js(f"viewer.animator.time_scrubber.setValue({float(t)})")

    def set_visible(self, path, visible):
        self.js(
            f"viewer.set_property({json.dumps(path)}, 'visible', "
            f"{json.dumps(visible)})"
        )

    def visible(self, path):
        return self.js(
            f"return viewer.scene_tree.find({json.dumps(path)}).object.visible"
        )

    def screenshot(self):
        """(HEIGHT, WIDTH, 3) uint8 of the page, rendered after two frames."""
        from PIL import Image

        self.driver.execute_async_script(
            "const done = arguments[0]; viewer.set_dirty();"
            "requestAnimationFrame(() => requestAnimationFrame(done));"
        )
        png = self.driver.get_screenshot_as_png()
        image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
        assert image.shape == (HEIGHT, WIDTH, 3), image.shape
        return image

    def panel(self):
        """(left, top, right, bottom) of Meshcat's control panel, pixels."""
        return self.js(
            "const r = viewer.gui.domElement.getBoundingClientRect();"
            "return [r.left, r.top, r.right, r.bottom];"
        )

    def errors(self):
        """The page's uncaught errors and the browser's SEVERE log lines."""
        return page_errors(self.driver)


def coloured(image, panel):
    """Mask of coloured scene pixels: channels apart by CHROMA or more,
    outside the control panel."""
    pixels = image.astype(int)
    mask = pixels.max(axis=2) - pixels.min(axis=2) >= CHROMA
    left, top, right, bottom = (int(round(v)) for v in panel)
    mask[max(top, 0) : max(bottom, 0), max(left, 0) : max(right, 0)] = False
    return mask


def arm_mask(page, arm_path, shown):
    """Pixels the arm's moving links cover in the screenshot `shown`: those
    that change when every link but the base (the person's torso, the
    robot's pedestal) is hidden."""
    links = page.js(
        f"return Object.keys(viewer.scene_tree.find({json.dumps(arm_path)})"
        ".children).filter(name => name !== 'base')"
    )
    assert links, f"no links under {arm_path}"
    for link in links:
        page.set_visible([*arm_path, link], False)
    hidden = page.screenshot()
    for link in links:
        page.set_visible([*arm_path, link], True)
    return np.abs(shown.astype(int) - hidden.astype(int)).max(axis=2) > 30


def check_replay(page, arm_path, times):
    """The three checks at two animation times; returns what was measured
    (the coloured fractions, the arm's pixels and how many changed)."""
    fractions, masks, shots = [], [], []
    panel = page.panel()
    for t in times:
        page.seek(t)
        shots.append(page.screenshot())
        fractions.append(coloured(shots[-1], panel).mean())
        masks.append(arm_mask(page, arm_path, shots[-1]))
    arm = masks[0] | masks[1]
    moved = np.abs(shots[0].astype(int) - shots[1].astype(int)).max(axis=2)
    changed = (moved[arm] > 30).mean()
    assert min(fractions) >= 0.10, f"coloured fraction {fractions}"
    # The arm covers a different region: it moved, and it is visible.
    assert arm.mean() > 0.005, f"the arm covers {arm.mean():.4f} of the frame"
    overlap = (masks[0] & masks[1]).sum() / arm.sum()
    assert overlap < 0.7, f"the arm's pixels overlap {overlap:.2f}"
    assert changed > 0.3, f"{changed:.2f} of the arm's pixels changed"
    assert page.errors() == [], page.errors()
    return fractions, arm.mean(), changed


def test_camera_sees_every_point_of_the_work_area():
    """Every point is within 31.9 degrees of the view axis (their bounding
    sphere fills 85% of the 75 degree view of Meshcat's camera), and the
    camera is outside that sphere."""
    rng = np.random.default_rng(0)
    points = rng.uniform([-0.1, -0.4, 0.7], [0.6, 0.3, 1.2], size=(200, 3))
    camera, target = camera_pose(points)
    assert np.allclose(target, 0.5 * (points.min(0) + points.max(0)))
    axis = (target - camera) / np.linalg.norm(target - camera)
    rays = points - camera
    cosines = rays @ axis / np.linalg.norm(rays, axis=1)
    assert np.degrees(np.arccos(cosines.min())) <= 0.5 * 75 * 0.85 + 1e-9
    radius = np.linalg.norm(points - target, axis=1).max()
    assert np.linalg.norm(camera - target) > radius


def test_replay_shows_the_moving_arm_framed(browser, run):
    scenario, out, metrics = run
    assert metrics["success"] is True, metrics
    page = Page(browser, out / "replay.html")
    log = Demonstration.load(out / "reproduction.npz")
    assert page.duration == pytest.approx(log.time[-1], abs=0.1)
    assert page.js("return !viewer.gui.closed"), "the controls are closed"
    # The learned mean hand path and the obstacle are in the scene.
    assert page.visible(["drake", MEAN_PATH])
    ball = ["drake", "visualizer", "obstacle_ball"]
    assert page.visible(ball)
    fractions, arm, changed = check_replay(
        page, ["drake", "visualizer", ARM], (0.0, 0.5 * log.time[-1])
    )
    print(f"replay: coloured {fractions}, arm {arm:.3f}, changed {changed}")


def test_demonstrations_replay_one_after_another(browser, run):
    _, out, _ = run
    page = Page(browser, out / "replay_demos.html")
    first = Demonstration.load(out / "demos" / "demo_000.npz")
    second = Demonstration.load(out / "demos" / "demo_001.npz")
    total = first.time[-1] + DEMO_GAP_S + second.time[-1]
    assert page.duration == pytest.approx(total, abs=0.3)
    demo = [["drake", "demonstrations", f"demo_{k:03d}"] for k in (0, 1)]
    person = [*demo[0], ARM]
    fractions, arm, changed = check_replay(
        page, person, (0.2, 0.5 * first.time[-1])
    )
    print(f"demos: coloured {fractions}, arm {arm:.3f}, changed {changed}")
    assert page.visible(demo[0]) and not page.visible(demo[1])
    page.seek(first.time[-1] + DEMO_GAP_S + 1.0)
    page.screenshot()
    assert page.visible(demo[1]) and not page.visible(demo[0])
    assert page.errors() == []
