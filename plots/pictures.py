"""The arm as the paper's Fig. 1 draws it, and the tracking runs' joint paths on the map."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Arc, Circle, Rectangle

from freeswing.analysis.regions import RegionMap
from freeswing.diagrams.scenario import PlanarArmModel
from freeswing.experiments.pictures import ArmDrawing
from freeswing.plots.tracking import MAX_ROWS, plain_text
from freeswing.runner.run import Run
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

ACTIVE = "#2a73c7"
PASSIVE = "#f08a1c"


def _draw_arm(ax, drawing, title: str):
    points = drawing.points[:, :2]
    ax.plot(drawing.path[:, 0], drawing.path[:, 1], "k:", lw=1, label="desired path")
    for i in range(len(points) - 1):
        passive = drawing.passive[i]
        ax.plot(
            points[i : i + 2, 0],
            points[i : i + 2, 1],
            "-",
            color=PASSIVE if passive else ACTIVE,
            lw=6 if not passive else 5,
            solid_capstyle="round",
            zorder=2,
        )
        middle = points[i : i + 2].mean(axis=0)
        along = points[i + 1] - points[i]
        normal = np.array([-along[1], along[0]]) / max(np.linalg.norm(along), 1e-9)
        text = middle + 0.2 * normal
        ax.text(*text, f"$L_{i + 1}, m_{i + 1}$", ha="center", va="center", fontsize=9)
    for i in range(len(drawing.joints)):
        passive = drawing.passive[i]
        ax.add_patch(
            Circle(
                points[i],
                0.06,
                facecolor="white" if passive else "k",
                edgecolor="#d21f2a" if passive else "k",
                lw=2.2,
                zorder=3,
            )
        )
        label = f"joint {i + 1}" + (" (passive)" if passive else "")
        # Away from the links that meet here.
        links = [points[i + 1] - points[i]] + ([points[i - 1] - points[i]] if i else [])
        away = -sum(v / np.linalg.norm(v) for v in links)
        away = away / max(np.linalg.norm(away), 1e-9)
        ax.annotate(
            label,
            points[i],
            xytext=(26 * away[0], 26 * away[1]),
            textcoords="offset points",
            fontsize=9,
            ha="left" if away[0] > 0.3 else "right" if away[0] < -0.3 else "center",
            va="bottom" if away[1] > 0.3 else "top" if away[1] < -0.3 else "center",
            color="#d21f2a" if passive else "k",
        )
        # The joint's angle q_i from the previous link's direction (the world x at the base).
        before = np.array([1.0, 0.0]) if i == 0 else points[i] - points[i - 1]
        start = np.degrees(np.arctan2(before[1], before[0]))
        ax.add_patch(
            Arc(
                points[i],
                0.36,
                0.36,
                theta1=min(start, start + np.degrees(drawing.q[i])),
                theta2=max(start, start + np.degrees(drawing.q[i])),
                color="0.35",
                lw=1,
            )
        )
        reference = before / np.linalg.norm(before)
        ax.plot(*np.stack([points[i], points[i] + 0.3 * reference]).T, "k--", lw=0.7)
        mid = np.radians(start + 0.5 * np.degrees(drawing.q[i]))
        ax.text(
            points[i, 0] + 0.27 * np.cos(mid),
            points[i, 1] + 0.27 * np.sin(mid),
            f"$q_{i + 1}$",
            fontsize=9,
            color="0.25",
            ha="center",
            va="center",
        )
    ax.add_patch(Rectangle((points[0, 0] - 0.12, points[0, 1] - 0.1), 0.24, 0.06, color="0.3"))
    tip = points[-1]
    ax.plot(*tip, "o", color="#2ca02c", ms=8, zorder=4)
    ax.annotate(r"tip $p_e$", tip, xytext=(8, 6), textcoords="offset points", fontsize=9)
    g = drawing.gravity[:2]
    low = np.minimum(points.min(axis=0), drawing.path.min(axis=0)) - 0.45
    high = np.maximum(points.max(axis=0), drawing.path.max(axis=0)) + 0.45
    x0, y0, (x1, y1) = low[0], low[1], high
    marker = (x1 - 0.1, y1 - 0.1)
    if np.linalg.norm(g) > 0:
        ax.annotate(
            "",
            xy=(marker[0], marker[1] - 0.4),
            xytext=marker,
            arrowprops={"arrowstyle": "-|>", "lw": 1.8, "color": "k"},
        )
        ax.text(
            marker[0] - 0.06,
            marker[1] - 0.2,
            f"$g$ = {np.linalg.norm(g):g} m/s$^2$",
            fontsize=9,
            ha="right",
        )
    else:
        ax.plot(*marker, marker="o", ms=12, mfc="white", mec="k")
        ax.plot(*marker, marker="x", ms=8, color="k")
        ax.text(marker[0] - 0.12, marker[1] - 0.03, "$g$ into the page", fontsize=9, ha="right")
    corner = (x0 + 0.15, y0 + 0.15)
    ax.annotate(
        "", xy=(corner[0] + 0.35, corner[1]), xytext=corner, arrowprops={"arrowstyle": "->"}
    )
    ax.annotate(
        "", xy=(corner[0], corner[1] + 0.35), xytext=corner, arrowprops={"arrowstyle": "->"}
    )
    ax.text(corner[0] + 0.38, corner[1] - 0.03, "$x$", fontsize=9)
    ax.text(corner[0] - 0.03, corner[1] + 0.39, "$y$", fontsize=9)
    ax.set(aspect="equal", xlim=(x0, x1 + 0.1), ylim=(y0, y1 + 0.1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    ax.grid(True, alpha=0.25)


def draw_arm_figure(drawings: dict[str, ArmDrawing], title: str) -> Figure:
    """The arm at its start (the paper's Fig. 1): joints numbered from the base, the
    passive one open and red, link lengths and masses, joint angles, gravity. Each
    drawing is of a planar arm (``arm_drawing``)."""
    if not drawings:
        raise FreeswingError("draw_arm_figure(): drawings must hold at least one drawing, got {}")
    if len(drawings) > MAX_ROWS:
        raise FreeswingError(
            f"draw_arm_figure(): drawings must hold at most {MAX_ROWS} drawings (a panel each), "
            f"got {len(drawings)}"
        )
    for label, drawing in drawings.items():
        if not isinstance(drawing.scenario.model, PlanarArmModel):
            raise FreeswingError(
                f"draw_arm_figure(): drawings[{label!r}] must be a drawing of a planar arm "
                f"(PlanarArmModel), got one of a {type(drawing.scenario.model).__name__}"
            )
        if drawing.path.ndim != 2 or drawing.path.shape[1] != 2:
            raise FreeswingError(
                f"draw_arm_figure(): drawings[{label!r}] must have a path of (N, 2) points in the "
                f"arm's plane, got one of shape {drawing.path.shape}"
            )
    figure = Figure(figsize=(6.2 * len(drawings), 5.6), layout="constrained")
    axes = figure.subplots(1, len(drawings), squeeze=False)[0]
    for ax, (label, drawing) in zip(axes, drawings.items(), strict=True):
        params = drawing.scenario.model
        lengths = ", ".join(f"{x:g}" for x in params.lengths)
        masses = ", ".join(f"{x:g}" for x in params.masses)
        _draw_arm(ax, drawing, f"{plain_text(label)}\nL = ({lengths}) m, m = ({masses}) kg")
    figure.suptitle(plain_text(title))
    return figure


def _map_axis(joint):
    degrees = np.mod(np.degrees(joint.values), 360.0)
    order = np.argsort(degrees, kind="stable")
    return order, degrees[order]


# One panel per run, on a 2 x 2 grid.
JOINT_PATH_PANELS = 4


def draw_joint_paths_figure(region_map: RegionMap, runs: dict[str, Run], title: str) -> Figure:
    """Each run's path in (q2, q3), over the singularity map of the arm it runs on.

    ``runs`` maps a label to a Run of that arm (four of them: a 2 x 2 grid). The map
    is log10 det(D D^T); the singular set (red) is where the law cannot go; each path
    is drawn with each turn folded into 0..360 deg, coloured by time.
    """
    if len(runs) != JOINT_PATH_PANELS:
        raise FreeswingError(
            f"draw_joint_paths_figure(): runs must hold {JOINT_PATH_PANELS} runs (a 2 x 2 "
            f"grid), got {len(runs)}"
        )
    smap = region_map.singularity_map
    if len(smap.joints) < 2:
        raise FreeswingError(
            f"draw_joint_paths_figure(): region_map must sample two joints, got {len(smap.joints)}"
        )
    (o2, a2), (o3, a3) = (_map_axis(j) for j in smap.joints[:2])
    names = [j.name for j in smap.joints[:2]]
    for label, run in runs.items():
        if not set(names) <= set(run.summary["joint_names"]) or not len(run.log.times):
            raise FreeswingError(
                f"draw_joint_paths_figure(): runs[{label!r}] must be a run of the mapped arm "
                f"(joints {', '.join(names)}), got one of {', '.join(run.summary['joint_names'])}"
            )
    values = np.log10(np.maximum(smap.measure, 1e-300))[np.ix_(o2, o3)]
    singular = smap.singular_cells[np.ix_(o2, o3)]
    figure = Figure(figsize=(12.5, 11), layout="constrained")
    axes = figure.subplots(2, 2).ravel()
    floor = np.log10(smap.eps) - 1
    time_map = colormaps["plasma"]
    for ax, (label, run) in zip(axes, runs.items(), strict=True):
        mesh = ax.pcolormesh(
            a2,
            a3,
            np.maximum(values, floor).T,
            cmap="Greys_r",
            vmin=floor,
            vmax=float(values.max()),
            shading="nearest",
            rasterized=True,
        )
        i, j = np.nonzero(singular)
        ax.scatter(a2[i], a3[j], s=2, c="red", marker="s", linewidths=0)
        joint_names = run.summary["joint_names"]
        q = np.mod(np.degrees(run.log.q[:, [joint_names.index(n) for n in names]]), 360.0)
        jumps = np.flatnonzero(np.abs(np.diff(q, axis=0)).max(axis=1) > 180.0)
        times = run.log.times
        for start, stop in zip(np.r_[0, jumps + 1], np.r_[jumps + 1, len(q)]):
            segment = q[start:stop]
            ax.scatter(
                segment[:, 0],
                segment[:, 1],
                c=times[start:stop],
                cmap=time_map,
                vmin=0,
                vmax=times[-1],
                s=3,
                linewidths=0,
            )
        ax.plot(*q[0], "o", mfc="none", mec="lime", ms=10, mew=2)
        ax.plot(*q[-1], "s", mfc="none", mec="cyan", ms=10, mew=2)
        measure = run.summary["min_singularity_measure"]
        ax.set(
            xlim=(0, 360),
            ylim=(0, 360),
            xlabel=f"$q_2$ ({names[0]}) mod 360 (deg)",
            ylabel=f"$q_3$ ({names[1]}) mod 360 (deg)",
        )
        ax.set_title(
            f"{plain_text(label)}: smallest $\\det(D D^T)$ on the way {measure:.3f}", fontsize=10
        )
    figure.colorbar(
        mesh, ax=axes.tolist(), location="right", shrink=0.7, label=r"$\log_{10} \det(D D^T)$"
    )
    mappable = axes[0].collections[-1]
    figure.colorbar(
        mappable, ax=axes.tolist(), location="bottom", shrink=0.5, label="t (s) along the path"
    )
    # One legend for the four maps, under them all (off the maps).
    handles = [
        Line2D([], [], ls="none", marker="s", color="red", ms=5, label="singular cells"),
        Line2D([], [], ls="none", marker="o", mfc="none", mec="lime", ms=9, mew=2, label="start"),
        Line2D([], [], ls="none", marker="s", mfc="none", mec="cyan", ms=9, mew=2, label="end"),
    ]
    figure.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=9)
    figure.suptitle(plain_text(title))
    return figure


check_arguments(globals())
