"""Theorem 1's reach: the starts from which the approach stays in the nonsingular disc."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from freeswing.experiments.reach import ReachStudy
from freeswing.plots.tracking import plain_text
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

OUTCOME_MARKERS = {True: ("o", "C2"), False: ("X", "C3")}


# One panel per scenario, on a 2 x 2 grid.
REACH_PANELS = 4


def draw_reach_figure(study: ReachStudy, title: str) -> Figure:
    """Per scenario: the disc, the path, the predicted reach around the start (a polygon
    through the largest safe start in each direction), the simulated starts just inside and
    beyond it (filled circle: converged with the tip in the disc; cross: not), their tip
    paths. ``study`` has four scenarios (``reach_study``'s default figures)."""
    numbers = list(study.paths)
    if len(numbers) != REACH_PANELS:
        raise FreeswingError(
            f"draw_reach_figure(): study must be of {REACH_PANELS} scenarios (a 2 x 2 grid), "
            f"got {len(numbers)}: {numbers}"
        )
    figure = Figure(figsize=(12.5, 11.5), layout="constrained")
    axes = figure.subplots(2, 2).ravel()
    radius = study.radius
    for ax, number in zip(axes, numbers, strict=True):
        entry = study.summary["figures"][f"figure{number}"]
        start = np.array(entry["start_point_m"])
        ax.add_patch(Circle((0, 0), radius, color="#7cc47f", alpha=0.35, lw=0))
        ax.add_patch(Circle((0, 0), radius, fill=False, color="k", lw=1))
        path = study.paths[number]
        ax.plot(path[:, 0], path[:, 1], "k--", lw=1)
        reach = entry["reach_by_direction_m"]
        corners = [
            start + r * np.array([np.cos(np.radians(float(a))), np.sin(np.radians(float(a)))])
            for a, r in reach.items()
        ]
        ax.add_patch(Polygon(corners, closed=True, fill=False, ec="C0", lw=1.5))
        extent = 1.35  # the axes' half width: at least the disc, and every start marked whole
        for row in (r for r in study.rows if r["figure"] == number):
            key = (number, row["direction_deg"], row["factor"])
            good = row["converged"] and row["max_tip_radius_m"] <= radius
            marker, color = OUTCOME_MARKERS[bool(good)]
            if key in study.tips:
                tip = study.tips[key]
                ax.plot(tip[:200, 0], tip[:200, 1], "-", color=color, lw=0.8, alpha=0.8)
                ax.plot(*tip[0], marker, color=color, ms=7)
                extent = max(extent, float(np.abs(tip[0]).max()) + 0.1)
            else:
                angle = np.radians(row["direction_deg"])
                point = start + row["error_m"] * np.array([np.cos(angle), np.sin(angle)])
                ax.plot(*point, marker, color="k", ms=7)
                extent = max(extent, float(np.abs(point).max()) + 0.1)
        ax.plot(*start, "k*", ms=12)
        ax.plot(0, 0, "ks", ms=5)
        ax.set(aspect="equal", xlim=(-extent, extent), ylim=(-extent, extent), xlabel="x (m)")
        ax.set_ylabel("y (m)")
        scenario = study.scenarios[number]
        ax.set_title(
            f"Fig. {number} ({type(scenario.path).__name__[:-4].lower()}, "
            f"{scenario.model.plane}): reach {entry['smallest_reach_m']:.3f}-"
            f"{entry['largest_reach_m']:.3f} m",
            fontsize=10,
        )
        ax.grid(True, alpha=0.3)
    handles = [
        Line2D([], [], color="k", ls="--", label="desired path"),
        Line2D([], [], ls="none", marker="*", color="k", ms=10, label="path start"),
        Line2D([], [], color="C0", label="predicted reach (Theorem 1, the disc)"),
        Line2D(
            [], [], ls="none", marker="o", color="C2", label="converged, tip stayed in the disc"
        ),
        Line2D(
            [], [], ls="none", marker="X", color="C3", label="left the disc or did not converge"
        ),
    ]
    if any(row["outcome"] == "refused" for row in study.rows):
        handles.append(
            Line2D(
                [],
                [],
                ls="none",
                marker="X",
                color="k",
                label="refused: no configuration reaches the start",
            )
        )
    figure.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=9)
    figure.suptitle(plain_text(title))
    return figure


check_arguments(globals())
