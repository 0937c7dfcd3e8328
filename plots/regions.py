"""The region figures: Cartesian regions beside the joint-space map of det(D D^T)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Wedge

from freeswing.analysis.regions import RegionMap
from freeswing.experiments.regions import exact_case1_bands, intervals_text
from freeswing.plots.tracking import plain_text
from freeswing.systems.arguments import Array, check_arguments
from freeswing.systems.dynamics import FreeswingError

SEMI_SINGULAR_COLOR = "#e8a33d"
NONSINGULAR_COLOR = "#7cc47f"


def _shifted_axis(joint):
    """Sample order and values (deg) of a joint's axis, a full turn shown as 0..360.

    The folded configuration (180 deg) then sits in the middle, not on the border.
    """
    degrees = np.degrees(joint.values)
    if not joint.periodic:
        return np.arange(degrees.size), degrees
    shown = np.mod(degrees, 360.0)
    order = np.argsort(shown, kind="stable")
    return order, shown[order]


def _draw_annuli(ax, region_map: RegionMap, *, exact=None):
    center = tuple(region_map.center)
    for intervals, color, hatch in (
        (region_map.semi_singular, SEMI_SINGULAR_COLOR, "///"),
        (region_map.nonsingular, NONSINGULAR_COLOR, None),
    ):
        for lo, hi in intervals:
            ax.add_patch(
                Wedge(
                    center,
                    hi,
                    0,
                    360,
                    width=hi - lo,
                    facecolor=color,
                    edgecolor="none",
                    hatch=hatch,
                    alpha=0.85,
                )
            )
    for r in region_map.workspace_radius:
        if r > 0:
            ax.add_patch(Circle(center, r, fill=False, color="k", lw=1.2))
    for lo, hi in exact or []:
        for r in (lo, hi):
            if r > 0:
                ax.add_patch(Circle(center, r, fill=False, color="k", lw=1.0, ls="--"))
    ax.plot(*center, "k+", ms=10, mew=1.5)


# The paths a region figure draws, each in its own style.
PATH_STYLES = ("b-", "m--")


def draw_regions_figure(
    region_map: RegionMap, title: str, paths: dict[str, Array("N", 2)] | None = None
) -> Figure:
    """The figure: Cartesian regions (left) beside the joint-space map (right).

    Args:
        region_map: the regions to draw.
        title: the figure's title.
        paths: optional {label: (N, 2) points} drawn on the Cartesian plot (at most
            two: ``PATH_STYLES``).

    Returns:
        A matplotlib Figure (not registered with pyplot; no display needed).
    """
    paths = _check_paths(paths)
    figure = Figure(figsize=(13.5, 6.6), layout="constrained")
    cart, joint_ax = figure.subplots(1, 2)
    _draw_cartesian(cart, region_map, paths)
    _draw_joint_map(figure, joint_ax, region_map.singularity_map)
    figure.suptitle(f"Semi-singular and nonsingular regions ({plain_text(title)})")
    return figure


def _check_paths(paths) -> dict:
    """Each path (N, 2) finite numbers, N >= 1 (the planar arm's plane); at most two."""
    if paths and len(paths) > len(PATH_STYLES):
        raise FreeswingError(
            f"draw_regions_figure(): paths must hold at most {len(PATH_STYLES)} paths, got "
            f"{len(paths)}"
        )
    checked = {}
    for label, points in (paths or {}).items():
        array = np.asarray(points, dtype=float)
        if array.ndim != 2 or array.shape[1] != 2 or not len(array):
            raise FreeswingError(
                f"draw_regions_figure(): paths[{label!r}] must be (N, 2) points, got an array "
                f"of shape {array.shape}"
            )
        checked[label] = array
    return checked


def _draw_cartesian(cart, region_map: RegionMap, paths) -> None:
    """The regions as annuli about the base, the workspace, the exact bands, the paths."""
    exact = exact_case1_bands(region_map.params)
    _draw_annuli(cart, region_map, exact=exact)
    center = tuple(region_map.center)
    handles = [
        Patch(
            facecolor=NONSINGULAR_COLOR,
            label="nonsingular: " + intervals_text(region_map.nonsingular, " m"),
        ),
        Patch(
            facecolor=SEMI_SINGULAR_COLOR,
            hatch="///",
            label="semi-singular: " + intervals_text(region_map.semi_singular, " m"),
        ),
        Line2D([], [], color="k", lw=1.2, label="workspace boundary"),
    ]
    if exact:
        handles.append(
            Line2D([], [], color="k", lw=1.0, ls="--", label=r"exact boundaries ($\sin q_2 = 0$)")
        )
    for (label, points), style in zip((paths or {}).items(), PATH_STYLES, strict=False):
        (line,) = cart.plot(points[:, 0], points[:, 1], style, lw=2, label=plain_text(label))
        handles.append(line)
    r_max = region_map.workspace_radius[1]
    span = 1.08 * r_max
    cart.set_xlim(center[0] - span, center[0] + span)
    cart.set_ylim(center[1] - span, center[1] + span)
    cart.set_aspect("equal")
    names = "xyz"
    cart.set_xlabel(f"${names[region_map.plane_axes[0]]}$ (m)")
    cart.set_ylabel(f"${names[region_map.plane_axes[1]]}$ (m)")
    cart.set_title("Cartesian space")
    # The legend below the plot, off the data.
    cart.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        fontsize=8,
        ncol=2,
        framealpha=0.9,
    )
    small = [hi for lo, hi in region_map.nonsingular if lo <= 0.0 and hi < 0.15 * r_max]
    if small:  # a small disc about the base would hide under the base marker: zoom in
        inset = cart.inset_axes([0.68, 0.64, 0.3, 0.3])  # its title inside the frame
        _draw_annuli(inset, region_map, exact=exact)
        zoom = 1.6 * small[0]
        inset.set(
            xlim=(center[0] - zoom, center[0] + zoom),
            ylim=(center[1] - zoom, center[1] + zoom),
            aspect="equal",
        )
        # No tick labels (over the hatching they were unreadable): the title gives the scale.
        inset.set_title(f"zoom: disc of {small[0]:.3f} m", fontsize=7, pad=3)
        inset.set(xticks=[], yticks=[])


def _draw_joint_map(figure, joint_ax, smap) -> None:
    """log10 det(D D^T) over the first two sampled joints (the minimum over any others)."""
    floor = np.log10(smap.eps) - 4.0
    log_measure = np.log10(np.maximum(smap.measure, 10.0**floor))
    flagged = smap.singular_samples
    below = smap.below_threshold
    while log_measure.ndim > 2:
        log_measure = log_measure.min(axis=-1)
        flagged = flagged.any(axis=-1)
        below = below.any(axis=-1)
    orders, degrees = zip(*(_shifted_axis(j) for j in smap.joints[:2]), strict=True)
    names_q = [f"$q_{{{j.position_index + 1}}}$ ({j.name})" for j in smap.joints[:2]]
    if log_measure.ndim == 1:
        joint_ax.plot(degrees[0], log_measure[orders[0]], "k-")
        joint_ax.axhline(np.log10(smap.eps), color="r", lw=1)
        joint_ax.set_xlabel(f"{names_q[0]} (deg)")
        joint_ax.set_ylabel(r"$\log_{10} \det(D D^T)$")
    else:
        log_measure = log_measure[np.ix_(*orders)]
        flagged, below = flagged[np.ix_(*orders)], below[np.ix_(*orders)]
        half = [0.5 * np.degrees(j.step) for j in smap.joints[:2]]
        mesh = joint_ax.imshow(
            log_measure.T,
            origin="lower",
            extent=(
                degrees[0][0] - half[0],
                degrees[0][-1] + half[0],
                degrees[1][0] - half[1],
                degrees[1][-1] + half[1],
            ),
            cmap="viridis",
            interpolation="nearest",
            aspect="equal",
            vmin=floor,
        )
        bar = figure.colorbar(mesh, ax=joint_ax, label=r"$\log_{10} \det(D D^T)$")
        bar.ax.axhline(np.log10(smap.eps), color="r", lw=2)
        # Labels on the bar's left, clear of its tick labels on the right.
        bar.ax.text(
            -0.25,
            np.log10(smap.eps),
            r"$\epsilon$",
            color="r",
            ha="right",
            va="center",
            transform=bar.ax.get_yaxis_transform(),
        )
        bar.ax.text(
            -0.25,
            floor,
            "clipped",
            fontsize=7,
            ha="right",
            va="bottom",
            rotation=90,
            transform=bar.ax.get_yaxis_transform(),
        )
        crossing_only = flagged & ~below
        marks = []
        for mask, color, label in (
            (crossing_only, "magenta", r"$\det D = 0$ between neighbours (sign change)"),
            (below, "red", rf"$|\det(D D^T)| \leq$ {smap.eps:g}"),
        ):
            i, j = np.nonzero(mask)
            if i.size:
                joint_ax.scatter(
                    degrees[0][i], degrees[1][j], s=4, c=color, marker="s", linewidths=0
                )
                marks.append(Line2D([], [], ls="none", marker="s", ms=6, color=color, label=label))
        if marks:
            joint_ax.legend(
                handles=marks,
                loc="upper center",
                bbox_to_anchor=(0.5, -0.1),
                fontsize=8,
                framealpha=0.9,
            )
        joint_ax.set_xlabel(f"{names_q[0]} (deg)")
        joint_ax.set_ylabel(f"{names_q[1]} (deg)")
    step = np.degrees(smap.joints[0].step)
    skipped = ", ".join(j.name for j in smap.invariant_joints) or "none"
    extra = ""
    if len(smap.joints) > 2:
        others = ", ".join(j.name for j in smap.joints[2:])
        extra = f"\nthe map shows the minimum over {others}"
    joint_ax.set_title(
        f"joint space: {smap.samples:,} samples, step {step:g} deg "
        f"({skipped} not sampled: invariant){extra}",
        fontsize=10,
    )


check_arguments(globals())
