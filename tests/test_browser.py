"""animation.html in a real browser: headless Chromium draws the arm, plays the
recording, and makes no network request.

Each test loads a page with ``chromium --headless --screenshot`` and a
virtual-time budget (the page's clock and animation frames run on virtual
time, so the frame in the picture does not depend on the machine's speed),
with software WebGL (SwiftShader) and a net log. Skipped, with the reason,
when no Chromium-family browser is installed; CI installs Debian's chromium.
"""

import re

import numpy as np
import pytest
from replay_helpers import (
    arm_pixel_counts,
    colour_mask,
    find_browser,
    page_requests,
    read_rgb,
    record_run,
    screenshot,
    skip_unless,
    world_to_pixel,
)

from freeswing.diagrams.arm import ACTIVE_LINK_RGBA, PASSIVE_LINK_RGBA, forward_kinematics
from freeswing.diagrams.visualization import (
    PATH_RGBA,
    draw_desired_path,
    external_resources,
    make_recording_meshcat,
    set_top_down_view,
)

# Headless Chromium: the long group (.ci/run).
pytestmark = pytest.mark.long

# Enough to tell a drawn arm (about 700 active-link and 350 passive-link
# pixels at 800 x 600) from stray pixels.
MIN_ACTIVE_PIXELS = 200
MIN_PASSIVE_PIXELS = 60
# Virtual milliseconds: well past the 1 s recording, and just after load.
AFTER_THE_END_MS = 5000
JUST_AFTER_LOAD_MS = 100
LINK_TOP_Z = 0.025  # the links are 0.05 m boxes centred on z = 0


@pytest.fixture(scope="module")
def browser():
    path = find_browser()
    skip_unless(path, "no Chromium-family browser (chromium, google-chrome) on PATH")
    return path


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """A 1 s line traversed in 1 s: the arm swings far, so frames differ a lot."""
    run = record_run(t_final=2.0)
    page = tmp_path_factory.mktemp("replay") / "animation.html"
    page.write_text(run.html)
    return run, page


def link_colour(run, link: int):
    return PASSIVE_LINK_RGBA if link + 1 in run.params.passive else ACTIVE_LINK_RGBA


def link_masks(rgb) -> dict:
    """Pixels of the active and of the passive link hue, by link colour."""
    return {rgba: colour_mask(rgb, rgba) for rgba in (ACTIVE_LINK_RGBA, PASSIVE_LINK_RGBA)}


def pose_match(masks, run, q) -> float:
    """Fraction of points along the links of pose ``q`` drawn in their link's colour.

    Points at 20 %..80 % of each link (away from the joint spheres); a point
    counts when a pixel of the link's hue is within 2 pixels of it.
    """
    joints = world_to_pixel(
        forward_kinematics(run.params, q), sum(run.params.lengths), height_z=LINK_TOP_Z
    )
    hits = []
    for link, (a, b) in enumerate(zip(joints[:-1], joints[1:])):
        mask = masks[link_colour(run, link)]
        for s in np.linspace(0.2, 0.8, 7):
            x, y = np.round(a + s * (b - a)).astype(int)
            hits.append(bool(mask[y - 2 : y + 3, x - 2 : x + 3].any()))
    return float(np.mean(hits))


def frame_poses(run, fps: float = 32.0):
    """(times, q) of the recorded frames: the log at t = k / fps."""
    frames = np.arange(0.0, run.log.times[-1] + 1e-9, 1.0 / fps)
    index = [int(np.argmin(np.abs(run.log.times - t))) for t in frames]
    return frames, run.log.q[index]


def test_the_browser_draws_the_arm_where_the_run_ended(browser, replay, tmp_path):
    run, page = replay
    png, netlog = tmp_path / "end.png", tmp_path / "netlog.json"
    screenshot(browser, page, png, budget_ms=AFTER_THE_END_MS, netlog=netlog)
    rgb = read_rgb(png)
    active, passive = arm_pixel_counts(rgb)
    assert active >= MIN_ACTIVE_PIXELS and passive >= MIN_PASSIVE_PIXELS, (active, passive)
    masks = link_masks(rgb)
    assert pose_match(masks, run, run.log.q[-1]) >= 0.9
    assert pose_match(masks, run, run.log.q[0]) <= 0.5
    # And the page asked the network for nothing.
    assert page_requests(netlog) == []
    assert external_resources(page.read_text()) == []


def test_the_recording_plays_from_its_first_frames(browser, replay, tmp_path):
    """Just after load the arm is in an early recorded pose, not the final one
    the scene tree holds: the recorded animation, not a still, is on screen."""
    run, page = replay
    png = tmp_path / "start.png"
    screenshot(browser, page, png, budget_ms=JUST_AFTER_LOAD_MS)
    masks = link_masks(read_rgb(png))
    times, poses = frame_poses(run)
    matches = [pose_match(masks, run, q) for q in poses]
    best = int(np.argmax(matches))
    # 0.8: the frame on screen may be between two recorded ones (three.js
    # interpolates), and the arm swings fast; the final pose scores 0.
    assert matches[best] >= 0.8, matches
    # Early in the run. How early depends a little on the machine's load (the
    # page's 2 MB of script is parsed before the clock starts; seen: 0.53 s of
    # a 1 s run on a loaded machine), so the bound is 60 % of the run.
    assert times[best] <= 0.6 * times[-1], (times[best], matches)
    assert pose_match(masks, run, run.log.q[-1]) <= 0.5


def test_the_arm_check_fails_on_a_page_without_its_script(browser, replay, tmp_path):
    """The same check on the page with meshcat.js cut out finds no arm."""
    run, page = replay
    broken = re.sub(
        r'<script type="text/javascript">.*?</script>',
        "<script></script>",
        run.html,
        count=1,
        flags=re.DOTALL,
    )
    assert len(broken) < len(run.html) / 10
    path, png = tmp_path / "no_script.html", tmp_path / "no_script.png"
    path.write_text(broken)
    screenshot(browser, path, png, budget_ms=AFTER_THE_END_MS)
    assert arm_pixel_counts(read_rgb(png)) == (0, 0)


def test_the_arm_check_fails_on_a_scene_without_the_arm(browser, replay, tmp_path):
    """A page that renders (the desired path is drawn) but has no arm: no arm found."""
    run, _ = replay
    meshcat = make_recording_meshcat()
    draw_desired_path(meshcat, [[0.5, -0.5], [-0.5, 0.5]])
    set_top_down_view(meshcat, sum(run.params.lengths))
    path, png = tmp_path / "no_arm.html", tmp_path / "no_arm.png"
    path.write_text(meshcat.StaticHtml())
    del meshcat
    screenshot(browser, path, png, budget_ms=AFTER_THE_END_MS)
    rgb = read_rgb(png)
    assert colour_mask(rgb, PATH_RGBA).sum() >= 50  # the page did render
    assert arm_pixel_counts(rgb) == (0, 0)


def test_the_network_check_sees_a_page_that_loads_from_outside(browser, tmp_path):
    """The net log check is real: a page with an image and a fetch from the web
    shows both requests (they fail: nothing resolves, the network is closed)."""
    page = tmp_path / "external.html"
    page.write_text(
        "<!DOCTYPE html><html><body>"
        '<img src="https://images.example.com/arm.png">'
        '<script>fetch("http://api.example.com/data").catch(() => null);</script>'
        "</body></html>"
    )
    png, netlog = tmp_path / "external.png", tmp_path / "external.json"
    screenshot(browser, page, png, budget_ms=500, netlog=netlog)
    requested = page_requests(netlog)
    assert "https://images.example.com/arm.png" in requested
    assert "http://api.example.com/data" in requested
    assert external_resources(page.read_text()) == [
        "https://images.example.com/arm.png",
        "http://api.example.com/data",
    ]


# ------------------------------------------------------------------ the real arms' meshes

# A 10 MB page (the Panda's meshes) loads in 8-12 s. Headless Chromium with a virtual
# time budget used to hang now and then on such a page (1 try in 3 on the UR5's), which
# --run-all-compositor-stages-before-draw ended (20 of 20); should it hang again, each
# try gets this long, and the third failure fails the test.
REAL_ARM_TIMEOUT_S = 45.0
REAL_ARM_TRIES = 3


def screenshot_with_retries(browser, page, png, **kwargs):
    import subprocess

    for attempt in range(REAL_ARM_TRIES):
        try:
            return screenshot(browser, page, png, timeout=REAL_ARM_TIMEOUT_S, **kwargs)
        except subprocess.TimeoutExpired:
            if attempt == REAL_ARM_TRIES - 1:
                raise


def real_arm_pixels(rgb) -> dict:
    """Pixels the background cannot have: the UR5's blue caps, the arms' near-black and
    near-white parts (Meshcat's background and grid are greys between), below the
    controls bar."""
    import matplotlib.colors

    body = rgb[30:]
    hsv = matplotlib.colors.rgb_to_hsv(np.clip(body, 0, 1))
    blue = (np.abs(hsv[..., 0] * 360 - 205) < 20) & (hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.4)
    return {
        "blue": int(blue.sum()),
        "dark": int((body.max(axis=2) < 0.2).sum()),
        "white": int((body.min(axis=2) > 0.93).sum()),
    }


def empty_spatial_page(path, points):
    """The replay page's scene without any arm: the path and the camera of a real arm's."""
    from unittest import mock

    from pydrake.geometry import MeshcatVisualizer

    from freeswing.diagrams.visualization import start_spatial_replay

    meshcat = make_recording_meshcat()
    no_arm = mock.create_autospec(MeshcatVisualizer, instance=True)  # records nothing
    start_spatial_replay(meshcat, no_arm, points)
    path.write_text(meshcat.StaticHtml())
    del meshcat


@pytest.mark.parametrize(
    "name, colours",
    [("ur5_line", {"blue": 300, "dark": 1000}), ("panda_pose", {"white": 1500, "dark": 100})],
)
def test_the_browser_shows_the_real_arms_meshes(browser, tmp_path, name, colours):
    """`freeswing run NAME --animate`: the page draws the arm's converted meshes (their
    colours, which the background has not), offline; the same scene without the arm has
    none of them."""
    import json

    from cli_helpers import freeswing

    from freeswing.diagrams.paths import make_source
    from freeswing.diagrams.scenario import shipped_scenario

    out = tmp_path / "run"
    result = freeswing(
        "run", name, "--animate", "--set", "path.t_final=0.5", "--set", "certify=skip",
        "--out", out, "--quiet",
    )  # fmt: skip
    assert result.code == 0, result.err
    summary = json.loads((out / "summary.json").read_text())
    assert any("shown as glTF (visual) and OBJ (collision)" in n for n in summary["notes"])
    png, netlog = tmp_path / "arm.png", tmp_path / "netlog.json"
    page = out / "animation.html"
    screenshot_with_retries(browser, page, png, budget_ms=3000, netlog=netlog)
    found = real_arm_pixels(read_rgb(png))
    assert page_requests(netlog) == []
    assert external_resources(page.read_text()) == []
    # The same camera and path without the arm (the world's axes are blue and dark too):
    # the arm's colours are what the page adds to it.
    source = make_source(shipped_scenario(name).path)
    empty = tmp_path / "empty.html"
    empty_spatial_page(empty, source.sample(np.linspace(0.0, source.t_final, 200))[0])
    screenshot_with_retries(browser, empty, tmp_path / "empty.png", budget_ms=3000)
    nothing = real_arm_pixels(read_rgb(tmp_path / "empty.png"))
    for colour, least in colours.items():
        assert found[colour] - nothing[colour] >= least, (found, nothing)
