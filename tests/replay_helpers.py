"""What the replay tests share: a short recorded run, a msgpack reader, headless
Chromium, and screenshot analysis.

Not a test module: test_visualization.py and test_browser.py import it.
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import struct
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from freeswing.diagrams.arm import (
    ACTIVE_LINK_RGBA,
    PASSIVE_LINK_RGBA,
    make_arm_plant,
    preset,
)
from freeswing.diagrams.scenario import LinePath, Scenario
from freeswing.diagrams.visualization import (
    CAMERA_FOV_DEGREES,
    VIEW_MARGIN,
    make_recording_meshcat,
)
from freeswing.runner import run

# ---------------------------------------------------------------- a recorded run


@dataclass
class RecordedRun:
    html: str
    plant: object  # a plant of the same arm (the run's own is inside its diagram)
    arm: object
    log: object
    params: object
    run: object


def record_run(t_final: float = 1.0) -> RecordedRun:
    """The paper's line on the Table I arm, timed to ``t_final`` seconds, recorded."""
    params = preset("I")
    result = run(Scenario(path=LinePath(t_final=t_final)), meshcat=make_recording_meshcat())
    plant, arm = make_arm_plant(params)
    html = result.pictures["animation.html"].decode()
    return RecordedRun(html=html, plant=plant, arm=arm, log=result.log, params=params, run=result)


# ------------------------------------------------------------ the page's commands

_DATA_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


def page_commands(html: str) -> list:
    """The Meshcat commands inlined in a StaticHtml page, decoded."""
    return [unpack_msgpack(base64.b64decode(b64)) for b64 in _DATA_COMMAND.findall(html)]


def unpack_msgpack(data: bytes):
    """Decodes one msgpack value (the subset Meshcat writes; ext values as bytes)."""
    value, end = _unpack(memoryview(data), 0)
    if end != len(data):
        raise ValueError(f"{len(data) - end} trailing bytes after a msgpack value")
    return value


_FIXED = {0xC0: None, 0xC2: False, 0xC3: True}
# msgpack type byte -> (struct format of the length, or of the value; kind)
_SIZED = {
    0xC4: (">B", "bin"),
    0xC5: (">H", "bin"),
    0xC6: (">I", "bin"),
    0xC7: (">B", "ext"),
    0xC8: (">H", "ext"),
    0xC9: (">I", "ext"),
    0xCA: (">f", "value"),
    0xCB: (">d", "value"),
    0xCC: (">B", "value"),
    0xCD: (">H", "value"),
    0xCE: (">I", "value"),
    0xCF: (">Q", "value"),
    0xD0: (">b", "value"),
    0xD1: (">h", "value"),
    0xD2: (">i", "value"),
    0xD3: (">q", "value"),
    0xD9: (">B", "str"),
    0xDA: (">H", "str"),
    0xDB: (">I", "str"),
    0xDC: (">H", "array"),
    0xDD: (">I", "array"),
    0xDE: (">H", "map"),
    0xDF: (">I", "map"),
}


def _unpack(b, i):
    t = b[i]
    i += 1
    if t <= 0x7F:
        return t, i
    if t >= 0xE0:
        return t - 0x100, i
    if 0x80 <= t <= 0x8F:
        return _map(b, i, t & 0x0F)
    if 0x90 <= t <= 0x9F:
        return _array(b, i, t & 0x0F)
    if 0xA0 <= t <= 0xBF:
        n = t & 0x1F
        return bytes(b[i : i + n]).decode(), i + n
    if t in _FIXED:
        return _FIXED[t], i
    if 0xD4 <= t <= 0xD8:  # fixext 1, 2, 4, 8, 16
        n = 1 << (t - 0xD4)
        return bytes(b[i + 1 : i + 1 + n]), i + 1 + n
    if t not in _SIZED:
        raise ValueError(f"msgpack type byte 0x{t:02x} is not supported")
    fmt, kind = _SIZED[t]
    size = struct.calcsize(fmt)
    (n,) = struct.unpack_from(fmt, b, i)
    i += size
    if kind == "value":
        return n, i
    if kind == "bin":
        return bytes(b[i : i + n]), i + n
    if kind == "str":
        return bytes(b[i : i + n]).decode(), i + n
    if kind == "array":
        return _array(b, i, n)
    if kind == "map":
        return _map(b, i, n)
    return bytes(b[i + 1 : i + 1 + n]), i + 1 + n  # ext: skip the type byte


def _array(b, i, n):
    out = []
    for _ in range(n):
        value, i = _unpack(b, i)
        out.append(value)
    return out, i


def _map(b, i, n):
    out = {}
    for _ in range(n):
        key, i = _unpack(b, i)
        value, i = _unpack(b, i)
        out[key] = value
    return out, i


# --------------------------------------------------------------------- Chromium

BROWSER_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")

# Every flag is needed on a closed network with no display and no GPU:
# headless, no sandbox (containers, root), software WebGL through ANGLE's
# SwiftShader (the implicit fallback with --disable-gpu is deprecated), and
# no background traffic (updates, sync, QUIC probing).
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--mute-audio",
    # Without it a large page (a real arm's 5-10 MB of meshes) under --virtual-time-budget
    # now and then never finishes (about 1 load in 3 here; 0 in 20 with it).
    "--run-all-compositor-stages-before-draw",
    # Nothing resolves but localhost: a request that escapes fails fast.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE localhost",
)

WINDOW = (800, 600)
BROWSER_TIMEOUT_SECONDS = 60.0


# CI sets this so that a missing browser or `dot` fails the tests instead of
# skipping them silently.
REQUIRE_TOOLS_VARIABLE = "FREESWING_REQUIRE_TOOLS"


def skip_unless(found, reason: str) -> None:
    """pytest.skip(reason) when ``found`` is falsy; pytest.fail when CI requires the tool."""
    import pytest

    if found:
        return
    if os.environ.get(REQUIRE_TOOLS_VARIABLE):
        pytest.fail(f"{reason}, and {REQUIRE_TOOLS_VARIABLE} is set")
    pytest.skip(reason)


def installed(distribution: str) -> bool:
    """Whether a Python distribution (a PyPI package) is installed."""
    import importlib.metadata

    try:
        importlib.metadata.distribution(distribution)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


def skip_unless_robots(names=("example-robot-data",)) -> None:
    """Skips (or, in CI, fails) a test that needs the ``robots`` extra's ``names``."""
    for name in names:
        skip_unless(installed(name), f"{name} is not installed (pip install 'freeswing[robots]')")


def find_browser() -> str | None:
    """The path of a Chromium-family browser, or None."""
    for name in BROWSER_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    browser: str,
    page: Path,
    png: Path,
    *,
    budget_ms: int,
    netlog: Path | None = None,
    window=WINDOW,
    timeout: float = BROWSER_TIMEOUT_SECONDS,
) -> subprocess.CompletedProcess:
    """Loads ``page`` in headless Chromium and saves a screenshot.

    ``--virtual-time-budget`` lets the page run ``budget_ms`` of virtual time
    (timers and animation frames) before the picture is taken: deterministic,
    and no wall-clock sleep. A fresh profile each time.
    """
    with tempfile.TemporaryDirectory(prefix="freeswing-chromium-") as profile:
        command = [
            browser,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={window[0]},{window[1]}",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={png}",
        ]
        if netlog is not None:
            command.append(f"--log-net-log={netlog}")
        command.append(page.resolve().as_uri())
        result = subprocess.run(
            command,
            capture_output=True,
            timeout=timeout,
            check=False,
            env={**os.environ, "HOME": profile},
        )
    if result.returncode != 0 or not png.exists():
        raise AssertionError(
            f"{browser} failed (exit {result.returncode}):\n"
            + result.stderr.decode(errors="replace")[-3000:]
        )
    return result


def page_requests(netlog: Path) -> list[str]:
    """URLs of the network requests the page made, from a Chromium net log.

    A request is the page's when its network isolation key is the page's
    site (``file://``); the browser's own background requests (updates,
    accounts), which the flags above mostly stop and the resolver rules
    fail, have other keys.
    """
    text = netlog.read_text()
    try:
        log = json.loads(text)
    except json.JSONDecodeError:  # a log cut short by exit lacks its closing "]}"
        log = json.loads(text.rstrip().rstrip(",") + "]}")
    types = log["constants"]["logEventTypes"]
    start_job = types["URL_REQUEST_START_JOB"]
    urls = []
    for event in log["events"]:
        params = event.get("params", {})
        if event["type"] != start_job or "url" not in params:
            continue
        key = str(params.get("network_isolation_key", ""))
        if key.startswith("file://") or params.get("initiator") == "null":
            if not params["url"].startswith(("file:", "data:", "blob:")):
                urls.append(params["url"])
    return urls


# ----------------------------------------------------------- reading the picture


def read_rgb(png: Path) -> np.ndarray:
    """(H, W, 3) floats in [0, 1]."""
    import matplotlib.image

    return matplotlib.image.imread(png)[..., :3].astype(float)


def _hue_degrees(rgb) -> np.ndarray:
    import matplotlib.colors

    return matplotlib.colors.rgb_to_hsv(np.clip(rgb, 0, 1))


def colour_mask(rgb: np.ndarray, rgba, hue_tolerance_degrees: float = 15.0) -> np.ndarray:
    """Pixels of the hue of ``rgba`` (any shading), saturated and not dark.

    Lighting changes the brightness of a link's faces, not their hue: the
    active link (0.16, 0.45, 0.78) renders as about (0.25, 0.58, 0.85).
    """
    hsv = _hue_degrees(rgb)
    target = _hue_degrees(np.asarray(rgba[:3], dtype=float)[None, None, :])[0, 0]
    difference = np.abs(hsv[..., 0] - target[0])
    difference = np.minimum(difference, 1.0 - difference) * 360.0
    return (difference <= hue_tolerance_degrees) & (hsv[..., 1] >= 0.4) & (hsv[..., 2] >= 0.3)


def middle(mask: np.ndarray, fraction: float = 0.6) -> np.ndarray:
    """The central ``fraction`` of the picture in each direction."""
    h, w = mask.shape
    dh, dw = int(h * (1 - fraction) / 2), int(w * (1 - fraction) / 2)
    return mask[dh : h - dh, dw : w - dw]


def arm_pixel_counts(rgb: np.ndarray) -> tuple[int, int]:
    """(active-link, passive-link) coloured pixels in the middle of the view."""
    return (
        int(middle(colour_mask(rgb, ACTIVE_LINK_RGBA)).sum()),
        int(middle(colour_mask(rgb, PASSIVE_LINK_RGBA)).sum()),
    )


def world_to_pixel(p_xy, reach: float, window=WINDOW, height_z: float = 0.0) -> np.ndarray:
    """Where a world point of the x-y plane lands in the top-down view.

    The camera of ``set_top_down_view``: above the origin at H = half / tan(fov/2)
    with half = VIEW_MARGIN * reach spanning the window's height.
    """
    half = VIEW_MARGIN * reach
    camera_height = half / np.tan(np.radians(CAMERA_FOV_DEGREES / 2))
    pixels_per_metre = (window[1] / 2) / half * camera_height / (camera_height - height_z)
    p = np.asarray(p_xy, dtype=float)
    return np.stack(
        [
            window[0] / 2 + p[..., 0] * pixels_per_metre,
            window[1] / 2 - p[..., 1] * pixels_per_metre,
        ],
        axis=-1,
    )
