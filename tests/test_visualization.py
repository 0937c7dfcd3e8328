"""The replay page, the diagram picture, and no Meshcat unless one is asked for."""

import os
import re
import shutil
import warnings

import numpy as np
import pydrake.geometry
import pytest
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from replay_helpers import page_commands, record_run, skip_unless

from freeswing.diagrams.closed_loop import add_closed_loop
from freeswing.diagrams.scenario import Scenario
from freeswing.diagrams.visualization import (
    PATH_MESHCAT_PATH,
    PATH_RGBA,
    diagram_svg,
    draw_desired_path,
    external_resources,
    make_recording_meshcat,
)
from freeswing.systems.dynamics import FreeswingError

CONTROLLER_PORTS = (
    "estimated_state",
    "desired_state",
    "desired_acceleration",
    "actuation",
    "singularity_measure",
)


@pytest.fixture(scope="module")
def run():
    """The paper line on the Table I arm, timed to one second, recorded."""
    return record_run(t_final=1.0)


def test_replay_is_one_page_with_no_external_resources(run):
    html = run.html
    assert html.lstrip().lower().startswith("<!doctype html>")
    assert len(re.findall(r"<html\b", html, re.IGNORECASE)) == 1
    assert len(re.findall(r"</html\s*>", html, re.IGNORECASE)) == 1
    assert external_resources(html) == []
    # meshcat.js (about 2 MB, three.js inside) is inlined, not referenced.
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.IGNORECASE)
    assert "MeshCat.Viewer" in html and len(html) > 1_000_000
    # The live-server connection of meshcat.html is cut out.
    assert "new WebSocket" not in html.split("</script>", 1)[1]
    assert "make_connection" not in html


def test_recorded_animation_is_in_the_page_and_ends_where_the_arm_ended(run):
    commands = page_commands(run.html)
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    assert animation["options"]["play"] is True  # autoplays on load
    tracks = {a["path"]: a["clip"] for a in animation["animations"]}
    plant = run.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, run.log.q[-1])
    assert run.log.times[-1] == pytest.approx(1.0)
    for body in run.arm.bodies:
        clip = tracks[f"/drake/visualizer/freeswing_arm/{body.name()}"]
        assert clip["fps"] == pytest.approx(32.0)
        by_name = {track["name"]: track["keys"] for track in clip["tracks"]}
        position, quaternion = by_name[".position"], by_name[".quaternion"]
        assert len(position) == 33  # frames 0..32: t = 0, 1/32, ..., 1 s
        assert position[-1]["time"] == 32
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        np.testing.assert_allclose(position[-1]["value"], X_WB.translation(), atol=1e-9)
        x, y, z, w = quaternion[-1]["value"]  # three.js order
        yaw = RollPitchYaw(X_WB.rotation()).yaw_angle()
        assert np.angle(np.exp(1j * (2 * np.arctan2(z, w) - yaw))) == pytest.approx(0, abs=1e-9)
        assert abs(x) < 1e-12 and abs(y) < 1e-12
        # The arm really moves during the second.
        assert position[0]["value"] != position[-1]["value"] or body.name() == "link1"


def test_desired_path_is_drawn_as_a_line_in_its_colour(run):
    (line,) = [
        c
        for c in page_commands(run.html)
        if c["type"] == "set_object" and c["path"] == PATH_MESHCAT_PATH
    ]
    text = repr(line)
    assert "Line" in text
    colour = line["object"]["materials"][0]["color"]  # 0xRRGGBB
    drawn = np.array([(colour >> 16) & 0xFF, (colour >> 8) & 0xFF, colour & 0xFF])
    np.testing.assert_allclose(drawn, 255 * np.array(PATH_RGBA[:3]), atol=1.0)


def test_top_down_view_hides_background_grid_and_axes(run):
    hidden = {
        c["path"]
        for c in page_commands(run.html)
        if c["type"] == "set_property" and c["property"] == "visible" and c["value"] is False
    }
    assert {"/Background", "/Grid", "/Axes"} <= hidden


def test_draw_desired_path_refuses_bad_points():
    from unittest import mock

    from pydrake.geometry import Meshcat

    meshcat = mock.create_autospec(Meshcat, instance=True)  # a Meshcat that draws nothing
    with pytest.raises(FreeswingError, match="N >= 2 points"):
        draw_desired_path(meshcat, [[0.0, 1.0, 2.0]])
    with pytest.raises(FreeswingError, match="points_xy must be finite numbers"):
        draw_desired_path(meshcat, [[0.0, 0.0], [np.nan, 1.0]])
    meshcat.SetLine.assert_not_called()


def test_external_resources_finds_what_a_page_would_load():
    page = """<!DOCTYPE html><html><head>
      <script src="https://cdn.example.com/three.js"></script>
      <link rel="stylesheet" href="//fonts.example.com/a.css">
      <script src="meshcat.js"></script>
      <style>body { background: url('http://img.example.com/bg.png') }</style>
      </head><body>
      <img src="data:image/png;base64,AAAA"> <a href="#top">top</a>
      <!-- <script src="https://commented.example.com/x.js"></script> -->
      <script>
        // see https://docs.example.com/ (a comment, not a load)
        const message = "help at https://help.example.com";
        fetch("data:application/octet-binary;base64,AAAA");
        fetch("https://api.example.com/data");
        new WebSocket("ws://localhost:7000/");
      </script></body></html>"""
    assert external_resources(page) == [
        "https://cdn.example.com/three.js",
        "//fonts.example.com/a.css",
        "meshcat.js",
        "http://img.example.com/bg.png",
        "https://api.example.com/data",
        "ws://localhost:7000/",
    ]


def test_drakes_live_meshcat_page_is_not_self_contained():
    """The server's page (meshcat.html) loads meshcat.js: the check must say so."""
    page = os.path.join(os.path.dirname(pydrake.__file__), "share/drake/geometry/meshcat.html")
    with open(page) as stream:
        assert "meshcat.js" in external_resources(stream.read())


# ---------------------------------------------------------------- diagram.svg


@pytest.fixture(scope="module")
def tracking_diagram():
    builder = DiagramBuilder()
    add_closed_loop(builder, Scenario())
    return builder.Build()


def test_diagram_svg_names_the_controller_ports(tracking_diagram):
    skip_unless(shutil.which("dot"), "Graphviz `dot` is not installed")
    svg = diagram_svg(tracking_diagram)
    assert svg is not None and svg.lstrip().startswith((b"<?xml", b"<svg"))
    assert b"</svg>" in svg
    text = svg.decode()
    for port in CONTROLLER_PORTS:
        assert port in text, port
    for system in ("cartesian_controller", "desired_path", "plant", "state_logger"):
        assert system in text, system


def test_diagram_svg_is_none_without_dot(tracking_diagram, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert diagram_svg(tracking_diagram) is None


def test_diagram_svg_warns_and_gives_none_when_dot_fails(tracking_diagram, monkeypatch, tmp_path):
    failing = tmp_path / "dot"
    failing.write_text("#!/bin/sh\necho 'dot: broken' >&2\nexit 3\n")
    failing.chmod(0o755)
    monkeypatch.setattr(shutil, "which", lambda name: str(failing))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert diagram_svg(tracking_diagram) is None
    assert any("exit 3" in str(w.message) and "broken" in str(w.message) for w in caught)


# ----------------------------------------------------- no Meshcat unless asked


def listening_sockets() -> set[int]:
    """Inodes of the TCP sockets this process listens on (Linux /proc)."""
    mine = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            mine.add(int(target[len("socket:[") : -1]))
    listening = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as stream:
            for line in stream.readlines()[1:]:
                fields = line.split()
                if fields[3] == "0A" and int(fields[9]) in mine:  # 0A: TCP_LISTEN
                    listening.add(int(fields[9]))
    return listening


needs_proc = pytest.mark.skipif(
    not os.path.exists("/proc/self/fd") or not os.path.exists("/proc/net/tcp"),
    reason="counting listening sockets needs Linux /proc",
)


@needs_proc
def test_a_recording_meshcat_listens_on_localhost():
    """The positive control of the check below: a Meshcat is a listening server."""
    before = listening_sockets()
    meshcat = make_recording_meshcat()
    try:
        assert listening_sockets() - before
        assert meshcat.web_url().startswith("http://localhost:")
    finally:
        del meshcat


@needs_proc
def test_a_run_without_meshcat_starts_no_meshcat(monkeypatch):
    """A run without a meshcat (the CLI without --animate): none made, none listening."""
    from freeswing.diagrams.scenario import Scenario
    from freeswing.runner import run as run_scenario

    def forbidden(*args, **kwargs):
        raise AssertionError("a Meshcat was made in a run without --animate")

    for name in ("Meshcat", "MeshcatVisualizer"):
        monkeypatch.setattr(pydrake.geometry, name, forbidden)
    before = listening_sockets()
    run = run_scenario(Scenario())
    assert run.outcome == "completed" and "animation.html" not in run.pictures
    names = [type(system).__name__ for system in run.diagram.GetSystems()]
    assert not [name for name in names if "Meshcat" in name or "SceneGraph" in name], names
    assert listening_sockets() - before == set()


def test_the_closed_loop_without_meshcat_has_no_visualizer():
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, Scenario())
    assert loop.visualizer is None and loop.model.scene_graph is None
    names = [type(system).__name__ for system in builder.Build().GetSystems()]
    assert not [name for name in names if "Meshcat" in name], names


def test_passive_link_and_joint_have_colours_of_their_own(run):
    """The replay colours the passive link and its joint apart from the active ones."""
    from freeswing.diagrams.arm import (
        ACTIVE_JOINT_RGBA,
        ACTIVE_LINK_RGBA,
        PASSIVE_JOINT_RGBA,
        PASSIVE_LINK_RGBA,
    )

    def rgb(colour):
        return np.array([(colour >> 16) & 0xFF, (colour >> 8) & 0xFF, colour & 0xFF])

    drawn = {
        c["path"].rsplit("/", 1)[-1]: rgb(c["object"]["materials"][0]["color"])
        for c in page_commands(run.html)
        if c["type"] == "set_object" and c["path"].startswith("/drake/visualizer/freeswing_arm")
    }
    passive = run.arm.params.passive
    assert passive == (3,)
    for i in (1, 2, 3):
        link, joint = (
            (PASSIVE_LINK_RGBA, PASSIVE_JOINT_RGBA)
            if i in passive
            else (ACTIVE_LINK_RGBA, ACTIVE_JOINT_RGBA)
        )
        np.testing.assert_allclose(drawn[f"link{i}_visual"], 255 * np.array(link[:3]), atol=1.0)
        np.testing.assert_allclose(
            drawn[f"link{i}_joint_visual"], 255 * np.array(joint[:3]), atol=1.0
        )
    assert np.abs(drawn["link3_joint_visual"] - drawn["link2_joint_visual"]).max() > 100
