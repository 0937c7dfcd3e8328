"""The run figure's legends stay off the data, for a 3-joint arm and a 7-joint one.

Each legend's drawn box is compared with what matplotlib drew: every curve of its
panel (as a path in display coordinates), the panel's x label and tick labels, and
the other panels. A legend under its panel must fit in the width it was given.
"""

from __future__ import annotations

import dataclasses

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from freeswing.diagrams.scenario import shipped_scenario
from freeswing.plots.tracking import draw_tracking_figure, legend_below
from freeswing.runner import run as run_scenario


def _short(name: str, t_final: float):
    scenario = shipped_scenario(name)
    path = dataclasses.replace(scenario.path, t_final=t_final)
    return dataclasses.replace(scenario, path=path, certify="skip")


def _overlaps(a, b) -> bool:
    """Whether two display boxes share more than a pixel."""
    return min(a.x1, b.x1) - max(a.x0, b.x0) > 1 and min(a.y1, b.y1) - max(a.y0, b.y0) > 1


def _legend_clashes(figure) -> list[str]:
    """What each legend of ``figure`` sits on: curves, labels, other panels."""
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    panels = [a for a in figure.axes if a.get_label() != "<colorbar>"]
    clashes = []
    for ax in panels:
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent(renderer)
        name = ax.get_title() or ax.get_ylabel()
        for line in ax.get_lines():
            if len(line.get_xdata()) == 0:
                continue
            path = line.get_transform().transform_path(line.get_path())
            if path.intersects_bbox(box, filled=False):
                clashes.append(f"{name}: on the curve {line.get_label()!r}")
        if not hasattr(ax, "zaxis"):
            texts = [ax.xaxis.label, *ax.get_xticklabels()]
            for text in (t for t in texts if t.get_visible() and t.get_text()):
                if _overlaps(box, text.get_window_extent(renderer)):
                    clashes.append(f"{name}: on the x label or tick {text.get_text()!r}")
        for other in panels:
            if other is not ax and _overlaps(box, other.get_window_extent(renderer)):
                clashes.append(f"{name}: on the panel {other.get_title()!r}")
    return clashes


@pytest.mark.parametrize(
    ("name", "t_final", "joints"), [("figure8", 5.0, 3), ("panda_pose", 0.6, 7)]
)
def test_run_figure_legends_stay_off_the_data(name, t_final, joints):
    run = run_scenario(_short(name, t_final))
    assert run.outcome == "completed", run.message
    assert len(run.summary["joint_names"]) == joints
    figure = draw_tracking_figure(run, f"{name}, {joints} joints")
    assert _legend_clashes(figure) == []
    # Every joint is named once, in the joint-angle panel's legend.
    (angles,) = [a for a in figure.axes if a.get_title() == "(c) joint angles"]
    labels = [t.get_text() for t in angles.get_legend().get_texts()]
    assert len(labels) == joints
    assert all(
        joint in text for joint, text in zip(run.summary["joint_names"], labels, strict=True)
    )


@pytest.mark.parametrize("count", [2, 3, 5, 7, 9])
def test_legend_below_fits_its_width(count):
    figure = Figure(figsize=(5, 4), layout="constrained")
    ax = figure.subplots()
    for k in range(count):
        ax.plot([0, 1], [k, k + 1], label=f"$q_{{{k + 1}}}$ (panda_joint{k + 1}, passive)")
    ax.set_xlabel("t (s)")
    width_pt = 250.0
    legend = legend_below(ax, width_pt=width_pt)
    assert _legend_clashes(figure) == []
    drawn = legend.get_window_extent(figure.canvas.get_renderer()).width * 72.0 / figure.dpi
    assert drawn <= width_pt
    # Below the axes: its top under the axes' bottom edge.
    box = ax.get_window_extent(figure.canvas.get_renderer())
    assert legend.get_window_extent(figure.canvas.get_renderer()).y1 < box.y0
