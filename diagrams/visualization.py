"""Seeing a run: a recorded Meshcat replay as one HTML page, and the diagram as SVG.

Replay. A Meshcat (pydrake.geometry.Meshcat) is made only when an animation
is asked for (``make_recording_meshcat``); it serves on localhost while it
lives, but nothing connects to it. ``start_replay`` draws the desired path
as a line, turns the view into a top-down 2D view of the plane the arm moves
in, and starts recording on the MeshcatVisualizer; after the simulation
``finish_replay`` publishes the recording and returns Drake's
``Meshcat.StaticHtml()`` page.

What that page holds (drake 1.51.1, checked): meshcat.js (three.js and
msgpack bundled in it) is inlined in a ``<script>`` element, the scene and
the recorded animation are inlined as ``fetch("data:...;base64,...")``
commands, and the live-server connection block of meshcat.html is cut out,
so the page needs no server and no network. The animation autoplays once on
load and stays at its last frame (MeshcatAnimation defaults: autoplay,
clamp when finished); "Open Controls" -> Animations replays it. The only
absolute URLs in the page are inert: links in comments and console
messages, and the CDN of WebXR controller models, which meshcat.js fetches
only in VR controller mode, never enabled here. ``external_resources``
checks the page for anything it would load from outside itself;
``finish_replay`` refuses a page that has any.

Diagram. ``diagram_svg`` renders ``Diagram.GetGraphvizString`` with the
Graphviz ``dot`` program when it is installed, and returns None otherwise.
"""

from __future__ import annotations

import logging
import re
import shutil
import subprocess
import warnings
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.geometry import Meshcat, MeshcatVisualizer, Rgba
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import System

from freeswing.systems.arguments import Array, Range, check_arguments
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import CartesianPathSource

# The desired path in the replay: green, distinct from the links (blue, orange)
# and joints (near-black, red) of diagrams/arm.py.
PATH_RGBA = (0.05, 0.65, 0.25, 1.0)
# Meshcat's line width; WebGL draws lines 1 px wide whatever it says, so the
# line is thin in a browser. Kept for viewers that honour it.
PATH_LINE_WIDTH = 3.0
# Meshcat path of the desired-path line (outside /drake, which the visualizer owns).
PATH_MESHCAT_PATH = "/freeswing/desired_path"
# The line is drawn just above the links' top faces (links are 0.05 m boxes
# centred on z = 0), so the top-down view shows it over the arm.
PATH_HEIGHT = 0.03
# Margin around the arm's reach in the top-down view, and the camera's
# vertical field of view (narrow: little perspective on the 5 cm thick links).
VIEW_MARGIN = 1.1
CAMERA_FOV_DEGREES = 30.0

# Default Graphviz depth: the tracking diagram's children (plant, scene graph,
# controller, path source, loggers, visualizer) are all leaf systems at depth 1.
DIAGRAM_MAX_DEPTH = 1
DOT_TIMEOUT_SECONDS = 60.0


def make_recording_meshcat():
    """A Meshcat server used only to record an animation.

    Call it only when an animation is asked for: constructing it starts a
    web server on localhost (the first free port from 7000), which nothing
    needs to connect to. Drake's "Meshcat listening for connections at ..."
    line is held back (the drake logger is at WARNING while it is made), as
    it would invite the user to a server that is only recording.

    The server keeps its port until the process exits once a diagram holds
    a MeshcatVisualizer of it (pydrake keeps it alive), so a long-lived
    process that animates many runs uses a port per run of Meshcat's range.

    Returns:
        pydrake.geometry.Meshcat, with the stats plot hidden.
    """
    from pydrake.geometry import Meshcat, MeshcatParams

    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(logging.WARNING, logger.getEffectiveLevel()))
    try:
        return Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))
    finally:
        logger.setLevel(level)


# The largest reach (m) a view frames and height (m) a path is drawn at: a planar arm's
# most links (100) of its longest length (1e4 m).
MAX_REACH_M = 1e6
Reach = Annotated[float, Range(0.0, MAX_REACH_M, low_open=True)]
# The most points a drawn path (or a replay's frames) takes.
MAX_PATH_POINTS = 1_000_000
MAX_REPLAY_FRAMES = 1_000_000


def path_points_xy(
    source: CartesianPathSource, count: Annotated[int, Range(1, MAX_PATH_POINTS)] = 200
) -> np.ndarray:
    """(count, 2) points of a path source's desired position, from t = 0 to t_final.

    Args:
        source: a CartesianPathSource with 2 coordinates (world x, y).
        count: number of points, 1..MAX_PATH_POINTS.
    """
    if source.m != 2:
        raise FreeswingError(
            f"path_points_xy(): source must be a path of 2 coordinates (world x, y), got one "
            f"of {source.m}"
        )
    times = np.linspace(0.0, source.t_final, count)
    return source.sample(times)[0]


def draw_desired_path(
    meshcat: Meshcat,
    points_xy: ArrayLike,
    *,
    height: Annotated[float, Range(-MAX_REACH_M, MAX_REACH_M)] = PATH_HEIGHT,
) -> None:
    """Draws the desired path as a line in the plane of the arm.

    Args:
        meshcat: the pydrake.geometry.Meshcat to draw in.
        points_xy: (N, 2) or (2, N) points of the path in world x, y (m),
            N >= 2.
        height: world z of the line (m).

    Raises:
        FreeswingError: when the points are not N >= 2 finite (x, y) pairs.
    """
    points = np.asarray(points_xy, dtype=float)
    if points.ndim == 2 and points.shape[1] != 2 and points.shape[0] == 2:
        points = points.T
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise FreeswingError(
            f"the path to draw must be N >= 2 points (x, y), got an array of shape "
            f"{np.shape(points_xy)}"
        )
    if not np.all(np.isfinite(points)):
        raise FreeswingError("the path to draw has a non-finite point")
    if len(points) > MAX_PATH_POINTS:
        raise FreeswingError(
            f"the path to draw must be at most {MAX_PATH_POINTS:,} points, got {len(points):,}"
        )
    vertices = np.vstack([points.T, np.full(len(points), height)])
    meshcat.SetLine(
        PATH_MESHCAT_PATH,
        np.asfortranarray(vertices),
        line_width=PATH_LINE_WIDTH,
        rgba=Rgba(*PATH_RGBA),
    )


def set_top_down_view(meshcat: Meshcat, reach: Reach) -> None:
    """A view of the world x-y plane from above (+z): x to the right, y up.

    Hides the background, grid and axes (as Meshcat.Set2dRenderMode does)
    and puts a narrow perspective camera high above the origin, looking
    down. Not Set2dRenderMode's orthographic camera: meshcat.js keeps that
    camera's left edge fixed when the window is resized, so the arm would
    sit left of centre in a wide window; a perspective camera stays centred
    and keeps the whole reach in view vertically, whatever the window.

    Args:
        meshcat: the pydrake.geometry.Meshcat.
        reach: the arm's reach (m); the view spans the disc it can reach.
    """
    from pydrake.geometry import Meshcat

    if not np.isfinite(reach) or reach <= 0:
        raise FreeswingError(f"the view's reach must be positive, got {reach!r} m")
    for path in ("/Background", "/Grid", "/Axes"):
        meshcat.SetProperty(path, "visible", False)
    half_height = VIEW_MARGIN * reach
    height = half_height / np.tan(np.radians(CAMERA_FOV_DEGREES / 2))
    meshcat.SetCamera(
        Meshcat.PerspectiveCamera(fov=CAMERA_FOV_DEGREES, near=0.1 * height, far=10.0 * height)
    )
    # A hair towards -y, so "up as much as +Wz" turns the picture's up to +Wy.
    meshcat.SetCameraPose([0.0, -1e-4 * height, height], [0.0, 0.0, 0.0])


def start_replay(
    meshcat: Meshcat, visualizer: MeshcatVisualizer, points_xy: ArrayLike, *, reach: Reach
) -> None:
    """Draws the path, sets the top-down view and starts recording.

    Call before the simulation (before Simulator.Initialize, so the first
    frame is recorded).

    Args:
        meshcat: the pydrake.geometry.Meshcat the visualizer publishes to.
        visualizer: the MeshcatVisualizer of the diagram (e.g.
            ``add_closed_loop(builder, scenario, meshcat=meshcat).visualizer``).
        points_xy: (N, 2) desired path in world x, y (m).
        reach: the arm's reach (m), sum of its link lengths.
    """
    if visualizer is None:
        raise FreeswingError("no MeshcatVisualizer: build the diagram with a meshcat")
    draw_desired_path(meshcat, points_xy)
    set_top_down_view(meshcat, reach)
    visualizer.StartRecording()


# The camera of a spatial arm's replay: looking at the middle of base and path, from this
# direction (front right, above), at this many times the path's largest distance from
# the base.
SPATIAL_VIEW_DIRECTION = (1.0, -1.0, 0.7)
SPATIAL_VIEW_DISTANCE = 2.2


def start_spatial_replay(
    meshcat: Meshcat, visualizer: MeshcatVisualizer, points_xyz: Array("k", 3)
) -> None:
    """Draws a spatial path (N, 3; world, m), points the camera at it and starts recording.

    For a model file's arm: the view from front right and above, the base at
    the world origin; the path is the green line. Call before the simulation.
    """
    if visualizer is None:
        raise FreeswingError("no MeshcatVisualizer: build the diagram with a meshcat")
    points = np.asarray(points_xyz, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2:
        raise FreeswingError(
            f"a spatial path to draw is N >= 2 points (x, y, z), got an array of {points.shape}"
        )
    if not np.all(np.isfinite(points)) or len(points) > MAX_PATH_POINTS:
        raise FreeswingError(
            f"the spatial path to draw must be at most {MAX_PATH_POINTS:,} finite points, got "
            f"{len(points):,} (or a non-finite one)"
        )
    meshcat.SetLine(
        PATH_MESHCAT_PATH,
        np.asfortranarray(points.T),
        line_width=PATH_LINE_WIDTH,
        rgba=Rgba(*PATH_RGBA),
    )
    target = 0.5 * points.mean(axis=0)
    extent = max(float(np.linalg.norm(points, axis=1).max()), 0.3)
    direction = np.asarray(SPATIAL_VIEW_DIRECTION) / np.linalg.norm(SPATIAL_VIEW_DIRECTION)
    meshcat.SetCameraPose(target + SPATIAL_VIEW_DISTANCE * extent * direction, target)
    visualizer.StartRecording()


def finish_replay(meshcat: Meshcat, visualizer: MeshcatVisualizer) -> str:
    """Stops recording, publishes the animation and returns the page.

    Returns:
        One self-contained HTML page (str) that plays the recorded run in a
        browser with no server and no network.

    Raises:
        FreeswingError: if the page would load anything from outside itself.
    """
    visualizer.StopRecording()
    visualizer.PublishRecording()
    html = meshcat.StaticHtml()
    external = external_resources(html)
    if external:
        raise FreeswingError(
            f"the animation page is not self-contained: it would load {external[:3]}"
        )
    return html


# Every pattern below runs in time linear in the page: no quantifier that can scan to
# the end of the page from each of many starts (an unclosed "<script" repeated 30,000
# times took 40 s with ``<script\b[^>]*>(.*?)</script>``). Elements and comments are
# found by ``_elements``; an unclosed tag runs to the end of the page.
_SCRIPT = (re.compile(r"<script\b", re.IGNORECASE), re.compile(r"</script\s*>", re.IGNORECASE))
_STYLE = (re.compile(r"<style\b", re.IGNORECASE), re.compile(r"</style\s*>", re.IGNORECASE))
_TAG = re.compile(r"<[a-zA-Z][^>]*+(?:>|\Z)")
# Attributes whose value a browser fetches (src, href of <link>/<a> alike).
_URL_ATTRIBUTE = re.compile(
    r"""\s(?:src|href|data|poster|background|action|formaction|srcset)\s*=\s*"""
    r"""(?:"([^"]*)"|'([^']*)'|([^\s>]+))""",
    re.IGNORECASE,
)
# A CSS URL: quoted (anything but its quote), or bare (no quote, parenthesis or space).
_CSS_URL = re.compile(
    r"""url\(\s*+"([^"]++)"\s*\)|url\(\s*+'([^']++)'\s*\)|url\(\s*+([^"'()\s]++)\s*\)"""
    r"""|@import\s+["']([^"']+)["']"""
)
# In script text: calls that load a literal URL at run time.
_SCRIPT_LOAD = re.compile(
    r"""(?:\bfetch|\bimportScripts|\bimport|new\s+(?:WebSocket|EventSource|Worker))"""
    r"""\s*\(\s*["'`]([^"'`]+)["'`]"""
    r"""|\.open\(\s*["'][A-Z]+["']\s*,\s*["'`]([^"'`]+)["'`]"""
    r"""|\.src\s*=\s*["'`]([^"'`]+)["'`]""",
)
_INLINE_SCHEMES = ("data:", "blob:", "javascript:", "about:", "#", "mailto:")


def external_resources(html: str) -> list[str]:
    """Resource URLs the page would load from outside itself, in page order.

    Looks where a browser loads from: URL attributes of tags (``src``,
    ``href``, ...; a ``<script src>`` included), CSS ``url()`` and
    ``@import``, and literal URLs given to ``fetch``, ``import``,
    ``WebSocket``, ``XMLHttpRequest.open`` or ``.src =`` in inline scripts.
    ``data:``, ``blob:`` and fragment URLs are inline; anything else
    (``http(s)://``, protocol-relative ``//host``, ``ws://``, ``file:``, or a
    relative path such as ``meshcat.js``, which a saved page cannot find)
    is listed. URLs that only appear in text, comments or string constants
    are not loads and are not listed.

    Args:
        html: the page.

    Returns:
        The URLs, without duplicates.
    """
    found, seen = [], set()

    def add(url):
        if url and not url.strip().lower().startswith(_INLINE_SCHEMES) and url not in seen:
            seen.add(url)
            found.append(url)

    without_comments = _without_comments(html)
    markup, scripts = _elements(without_comments, *_SCRIPT)
    for tag in _TAG.findall(markup):
        for groups in _URL_ATTRIBUTE.findall(tag):
            add(next(g for g in groups if g) if any(groups) else "")
    for css in _elements(markup, *_STYLE)[1]:
        for groups in _CSS_URL.findall(css):
            add(next((g for g in groups if g), ""))
    for match in _TAG.finditer(markup):
        style = re.search(r"""\sstyle\s*=\s*"([^"]*)\"""", match.group(0), re.IGNORECASE)
        if style:
            for groups in _CSS_URL.findall(style.group(1)):
                add(next((g for g in groups if g), ""))
    for script in scripts:
        for groups in _SCRIPT_LOAD.findall(script):
            add(next((g for g in groups if g), ""))
    return found


def _without_comments(html: str) -> str:
    """``html`` without its comments (an unclosed one runs to the end), in linear time."""
    kept, position = [], 0
    while (start := html.find("<!--", position)) >= 0:
        kept.append(html[position:start])
        end = html.find("-->", start + 4)
        if end < 0:
            return "".join(kept)
        position = end + 3
    kept.append(html[position:])
    return "".join(kept)


def _elements(html: str, opening, closing) -> tuple[str, list[str]]:
    """(``html`` with the contents of the elements ``opening`` ... ``closing`` taken out,
    their tags kept; the contents), in linear time. An element left open runs to the end
    of the page; an opening tag without its ``>`` ends the search."""
    kept, contents, position = [], [], 0
    while (start := opening.search(html, position)) is not None:
        tag_end = html.find(">", start.end())
        if tag_end < 0:
            break
        kept.append(html[position : tag_end + 1])
        close = closing.search(html, tag_end + 1)
        if close is None:
            contents.append(html[tag_end + 1 :])
            return "".join(kept), contents
        contents.append(html[tag_end + 1 : close.start()])
        kept.append(close.group(0))
        position = close.end()
    kept.append(html[position:])
    return "".join(kept), contents


def _sorted_edges(dot_source: str) -> str:
    """The same graph with each run of edge lines sorted, so the SVG is the same every time.

    Drake lists a diagram's edges in an order that can change from run to run;
    Graphviz numbers them in the order it reads them.
    """
    lines = dot_source.splitlines()
    out, run = [], []
    for line in lines:
        if "->" in line:
            run.append(line)
            continue
        out.extend(sorted(run))
        run = []
        out.append(line)
    out.extend(sorted(run))
    return "\n".join(out) + "\n"


def diagram_svg(
    diagram: System,
    *,
    max_depth: Annotated[int, Range(1, 100)] = DIAGRAM_MAX_DEPTH,
    timeout: Annotated[float, Range(0.0, 1e9, low_open=True)] = DOT_TIMEOUT_SECONDS,
) -> bytes | None:
    """The diagram drawn by Graphviz as SVG, with its named ports.

    The plant is split into an input node and an output node (Drake's
    ``"plant/split": "I/O"`` option), so the feedback loop through the
    controller reads left to right.

    Args:
        diagram: a built pydrake Diagram (e.g. ``TrackingDiagram.diagram``).
        max_depth: depth of nested diagrams drawn.
        timeout: seconds ``dot`` may take.

    Returns:
        The SVG document, or None when the ``dot`` program is not installed
        (and None, with a RuntimeWarning saying why, when ``dot`` fails or
        times out: a picture of the diagram never fails a run).
    """
    if not 1 <= max_depth <= 100:
        raise FreeswingError(f"max_depth must lie within 1..100, got {max_depth!r}")
    if not 0 < timeout <= 1e9:
        raise FreeswingError(f"timeout must lie within 0..1e9 s, got {timeout!r}")
    dot = shutil.which("dot")
    if dot is None:
        return None
    source = _sorted_edges(
        diagram.GetGraphvizString(max_depth=max_depth, options={"plant/split": "I/O"})
    )
    try:
        result = subprocess.run(
            [dot, "-Tsvg"],
            input=source.encode(),
            capture_output=True,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        warnings.warn(f"Graphviz dot took more than {timeout:g} s", RuntimeWarning, stacklevel=2)
        return None
    if result.returncode != 0 or b"<svg" not in result.stdout:
        message = result.stderr.decode(errors="replace").strip().splitlines()
        warnings.warn(
            f"Graphviz dot failed (exit {result.returncode}): "
            f"{message[-1] if message else 'no SVG output'}",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    return result.stdout


# The failed joint in a replay: a red sphere on it, shown from the failure on.
FAILED_JOINT_PATH = "/freeswing/failed_joint"
FAILED_JOINT_RGBA = (0.9, 0.05, 0.05, 0.85)


def mark_failed_joint(
    meshcat: Meshcat,
    visualizer: MeshcatVisualizer,
    plant: MultibodyPlant,
    joint_name: str,
    times: Array("k"),
    q: Array("k", "n"),
    t_fail: float,
):
    """Marks the failed joint in a recorded replay: a red sphere on it from ``t_fail`` on.

    Call after the simulation and before ``finish_replay``. The sphere is a
    Meshcat object of its own (outside the visualizer's tree, so it works
    for any model's geometry); its pose at each recorded frame is the
    joint's origin in the world, computed from the plant's kinematics at the
    logged configuration, and it is hidden before the failure (the
    recording's keyframes: the page plays it offline).

    Args:
        meshcat: the Meshcat the visualizer records in.
        visualizer: the MeshcatVisualizer (recording).
        plant: the simulated MultibodyPlant.
        joint_name: the failed actuator's joint.
        times: (N,) logged times (s); q: (N, nq) logged positions.
        t_fail: when the motor failed (s).
    """
    from pydrake.geometry import Sphere
    from pydrake.math import RigidTransform

    if not plant.HasJointNamed(joint_name):
        raise FreeswingError(f"mark_failed_joint(): the plant has no joint {joint_name!r}")
    joint = plant.GetJointByName(joint_name)
    times, q = np.asarray(times, dtype=float), np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (len(times), plant.num_positions()):
        raise FreeswingError(
            f"mark_failed_joint(): q must be one row of {plant.num_positions()} joint positions "
            f"per time ({len(times)}), got shape {q.shape}"
        )
    if np.any(np.diff(times) < 0.0):
        raise FreeswingError("mark_failed_joint(): times must not decrease")
    if len(times) < 2:
        return
    context = plant.CreateDefaultContext()
    reach = []
    for row in (q[0], q[-1]):
        plant.SetPositions(context, row)
        reach.append(np.abs(joint.frame_on_child().CalcPoseInWorld(context).translation()).max())
    # About a tenth of the arm's scale: 8 cm on the paper's arm, 4 cm on a UR5.
    meshcat.SetObject(
        FAILED_JOINT_PATH,
        Sphere(float(np.clip(0.06 * max(reach), 0.02, 0.1))),
        Rgba(*FAILED_JOINT_RGBA),
    )
    animation = visualizer.get_mutable_recording()
    frames_per_second = animation.frames_per_second()
    start = animation.start_time()  # frame k shows the time start + k / frames_per_second
    if (float(times[-1]) - start) * frames_per_second > MAX_REPLAY_FRAMES:
        raise FreeswingError(
            f"mark_failed_joint(): times up to {float(times[-1]):g} s make more than "
            f"{MAX_REPLAY_FRAMES:,} frames at {frames_per_second:g} per second"
        )
    for frame in range(animation.frame(max(start, float(times[-1]))) + 1):
        t = start + frame / frames_per_second
        row = np.array([np.interp(t, times, q[:, j]) for j in range(q.shape[1])])
        plant.SetPositions(context, row)
        X_WJ = joint.frame_on_child().CalcPoseInWorld(context)
        animation.SetTransform(frame, FAILED_JOINT_PATH, RigidTransform(X_WJ.translation()))
        animation.SetProperty(frame, FAILED_JOINT_PATH, "visible", bool(t >= t_fail))


check_arguments(globals())
