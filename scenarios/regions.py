"""Semi-singular and nonsingular regions of the planar arm (paper Figures 2-6).

Samples det(D D^T) over the joint space of the arm (the base joint is not
sampled: the measure does not depend on it), flags the singular cells --
|det(D D^T)| <= eps or a sign change of det D between neighbouring samples --
and maps them to Cartesian space. Draws the semi-singular and nonsingular
annuli about the base beside the joint-space map, and writes the figure
(PNG), the map (NPZ) and summary.json into --out.

Example:
    freeswing regions --table III --passive 3 --paths --out out/table3
"""

from __future__ import annotations

import argparse
import sys
import time
from types import SimpleNamespace

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Wedge

from freeswing.analysis.certify import certify_source
from freeswing.analysis.regions import RegionMap, region_map_for_arm
from freeswing.analysis.singularity import (
    DEFAULT_RESOLUTION_DEG,
    check_eps,
    check_resolution,
)
from freeswing.diagrams.arm import CASES, TABLES, ArmParameters, preset
from freeswing.scenarios.common import (
    add_arm_arguments,
    add_output_arguments,
    arm_from_arguments,
    progress,
    progress_bar,
)
from freeswing.scenarios.output import (
    MARKER_KEY,
    OutputFolder,
    figure_writer,
    json_bytes,
    npz_writer,
)
from freeswing.systems.dynamics import DEFAULT_SINGULARITY_THRESHOLD, FreeswingError
from freeswing.systems.trajectories import paper_circle, paper_line


class MapProgress:
    """Adapts singularity_map's progress(rows_done, rows_total) to a tqdm bar."""

    def __init__(self, quiet: bool):
        self._quiet = quiet
        self._bar = None
        self._done = 0

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            self._bar = progress_bar(total, "regions: singularity map", quiet=self._quiet)
        self._bar.update(done - self._done)
        self._done = done

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._bar is not None:
            self._bar.close()


COMMAND = "regions"
HELP = "semi-singular and nonsingular Cartesian regions of the arm (Figures 2-6)"
DEFAULT_OUT = "out/regions"

# The paper's region figures: (figure number, table, passive joint).
PAPER_FIGURES = [(2, "I", 3), (3, "II", 3), (4, "III", 3), (5, "I", 2), (6, "I", 1)]
PAPER_CAPTIONS = {
    number: (
        "Semi-singular regions and nonsingular regions "
        f"(Case {next(c for c, j in CASES.items() if j == passive)} and Table {table})."
    )
    for number, table, passive in PAPER_FIGURES
}
# Figure 2 is the arm the paper plans its line and circle for.
_FIGURES_WITH_PATHS = (2,)

SEMI_SINGULAR_COLOR = "#e8a33d"
NONSINGULAR_COLOR = "#7cc47f"


def add_arguments(parser: argparse.ArgumentParser):
    add_arm_arguments(parser)
    parser.add_argument(
        "--resolution",
        type=float,
        default=DEFAULT_RESOLUTION_DEG,
        metavar="DEG",
        help=f"joint-space sample spacing in degrees. Default: {DEFAULT_RESOLUTION_DEG}",
    )
    parser.add_argument(
        "--eps",
        type=float,
        default=DEFAULT_SINGULARITY_THRESHOLD,
        help="singular when |det(D D^T)| <= EPS (paper Section 5.1). "
        f"Default: {DEFAULT_SINGULARITY_THRESHOLD:g}",
    )
    parser.add_argument(
        "--paths",
        action="store_true",
        help="draw the paper's line and circle and certify them against the regions",
    )
    add_output_arguments(parser, DEFAULT_OUT)


def _arm_title(params: ArmParameters) -> str:
    for table, (lengths, masses) in TABLES.items():
        if params.lengths == lengths and params.masses == masses and len(params.passive) == 1:
            case = next((c for c, j in CASES.items() if j == params.passive[0]), None)
            if case is not None:
                return f"Case {case} and Table {table}"
    lengths = ", ".join(f"{x:g}" for x in params.lengths)
    masses = ", ".join(f"{x:g}" for x in params.masses)
    passive = ", ".join(str(j) for j in params.passive)
    return f"passive joint {passive}, L = ({lengths}) m, m = ({masses}) kg"


def _intervals_text(intervals, unit: str = "") -> str:
    if not intervals:
        return "none"
    return ", ".join(f"[{lo:.3f}, {hi:.3f}]" for lo, hi in intervals) + unit


def summarize(region_map: RegionMap, wall_seconds: float, certificates=None) -> dict:
    """The headline numbers of a region map, JSON-ready."""
    smap = region_map.singularity_map
    params = region_map.params
    summary = {
        "nonsingular_radius_intervals": [list(x) for x in region_map.nonsingular],
        "semi_singular_radius_intervals": [list(x) for x in region_map.semi_singular],
        "workspace_radius": list(region_map.workspace_radius),
        "workspace_method": region_map.workspace_method,
        "radius_padding": region_map.radius_padding,
        "samples": smap.samples,
        "grid_shape": list(smap.shape),
        "sampled_joints": list(smap.sampled_joint_names),
        "sampled_joint_steps_deg": [float(np.degrees(j.step)) for j in smap.joints],
        "invariant_joints": [{"name": j.name, "reason": j.reason} for j in smap.invariant_joints],
        "resolution_deg": float(np.degrees(smap.joints[0].step)),
        "eps": smap.eps,
        "singular_cells": int(smap.singular_cells.sum()),
        "threshold_cells": int(smap.threshold_cells.sum()),
        "cells": int(smap.singular_cells.size),
        "measure_min": float(smap.measure.min()),
        "measure_max": float(smap.measure.max()),
        "map_method": smap.method,
        "map_method_note": smap.method_note,
        "map_seconds": smap.wall_seconds,
        "wall_seconds": wall_seconds,
    }
    if params is not None:
        summary["arm"] = {
            "lengths": list(params.lengths),
            "masses": list(params.masses),
            "passive": list(params.passive),
            "title": _arm_title(params),
        }
    if certificates:
        summary["paths"] = {name: cert.to_dict() for name, cert in certificates.items()}
    return summary


def _map_arrays(region_map: RegionMap) -> dict:
    smap = region_map.singularity_map
    axes = list(region_map.plane_axes)
    arrays = {
        "measure": smap.measure,
        "signed_measure": smap.signed_measure,
        "below_threshold": smap.below_threshold,
        "singular_cells": smap.singular_cells,
        "tip_radius": np.linalg.norm(smap.p_WE[..., axes] - region_map.center, axis=-1).astype(
            np.float32
        ),
        "nonsingular_radius_intervals": np.array(region_map.nonsingular).reshape(-1, 2),
        "semi_singular_radius_intervals": np.array(region_map.semi_singular).reshape(-1, 2),
        "workspace_radius": np.array(region_map.workspace_radius),
        "sampled_joints": np.array(smap.sampled_joint_names),
        "q_nominal": smap.q_nominal,
        "eps": np.array(smap.eps),
    }
    for joint in smap.joints:
        arrays[f"q_{joint.name}"] = joint.values
    return arrays


def exact_case1_bands(params: ArmParameters | None):
    """The closed-form semi-singular radii of a 3-link thin-rod arm with joint 3 passive.

    D is singular exactly where sin q2 = 0 (README, Figures 2-6), so the
    semi-singular set is the tip radii of q2 = 0 and q2 = pi:
    [|L1 + L2 - L3|, L1 + L2 + L3] and [||L1 - L2| - L3|, |L1 - L2| + L3].
    None for any other arm.
    """
    if params is None or params.n != 3 or params.passive != (3,):
        return None
    L1, L2, L3 = params.lengths
    return [(abs(L1 + L2 - L3), L1 + L2 + L3), (abs(abs(L1 - L2) - L3), abs(L1 - L2) + L3)]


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


def draw(region_map: RegionMap, title: str, paths=None):
    """The figure: Cartesian regions (left) beside the joint-space map (right).

    Args:
        region_map: the regions to draw.
        title: the figure's title.
        paths: optional {label: (N, 2) points} drawn on the Cartesian plot.

    Returns:
        A matplotlib Figure (not registered with pyplot; no display needed).
    """
    smap = region_map.singularity_map
    figure = Figure(figsize=(13.5, 6.6), layout="constrained")
    cart, joint_ax = figure.subplots(1, 2)
    exact = exact_case1_bands(region_map.params)

    _draw_annuli(cart, region_map, exact=exact)
    center = tuple(region_map.center)
    handles = [
        Patch(
            facecolor=NONSINGULAR_COLOR,
            label="nonsingular: " + _intervals_text(region_map.nonsingular, " m"),
        ),
        Patch(
            facecolor=SEMI_SINGULAR_COLOR,
            hatch="///",
            label="semi-singular: " + _intervals_text(region_map.semi_singular, " m"),
        ),
        Line2D([], [], color="k", lw=1.2, label="workspace boundary"),
    ]
    if exact:
        handles.append(
            Line2D([], [], color="k", lw=1.0, ls="--", label=r"exact boundaries ($\sin q_2 = 0$)")
        )
    for (label, points), style in zip((paths or {}).items(), ("b-", "m--"), strict=False):
        (line,) = cart.plot(points[:, 0], points[:, 1], style, lw=2, label=label)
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
        inset = cart.inset_axes([0.68, 0.68, 0.3, 0.3])
        _draw_annuli(inset, region_map, exact=exact)
        zoom = 1.6 * small[0]
        inset.set(
            xlim=(center[0] - zoom, center[0] + zoom),
            ylim=(center[1] - zoom, center[1] + zoom),
            aspect="equal",
        )
        inset.set_title(f"zoom: disc of {small[0]:.3f} m", fontsize=7)
        inset.tick_params(labelsize=6)

    # Joint-space map: log10 det(D D^T) over the first two sampled joints
    # (the minimum over any further ones).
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
        bar.ax.text(
            1.6,
            np.log10(smap.eps),
            r"$\epsilon$",
            color="r",
            va="center",
            transform=bar.ax.get_yaxis_transform(),
        )
        bar.ax.text(
            1.6, floor, "clipped", fontsize=7, va="bottom", transform=bar.ax.get_yaxis_transform()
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
    figure.suptitle(f"Semi-singular and nonsingular regions ({title})")
    return figure


def _produce(
    params: ArmParameters,
    *,
    title: str,
    resolution_deg: float,
    eps: float,
    paths: bool,
    args,
    command: str,
    extra: dict | None = None,
    cache=None,
) -> tuple[dict, dict]:
    """Computes one region figure; returns (summary, files of its folder)."""
    start = time.perf_counter()
    resolution_deg = check_resolution(resolution_deg)
    eps = check_eps(eps)
    with MapProgress(quiet=getattr(args, "quiet", False)) as map_progress:
        region_map = region_map_for_arm(
            params, resolution_deg=resolution_deg, eps=eps, progress=map_progress, cache=cache
        )
    smap = region_map.singularity_map
    progress(
        args,
        f"regions: {title}: {smap.samples:,} samples of "
        f"{', '.join(smap.sampled_joint_names)} at {resolution_deg:g} deg "
        f"({smap.method}, {smap.wall_seconds:.2f} s)",
    )
    path_points, certificates = {}, {}
    if paths:
        for name, source in (("line", paper_line()), ("circle", paper_circle())):
            certificate = certify_source(region_map, source)
            certificates[name] = certificate
            path_points[f"paper {name}"] = source.sample(np.linspace(0, source.t_final, 401))[0]
            progress(args, f"regions: paper {name}: {certificate.message}")
    figure = draw(region_map, title, path_points)
    summary = {MARKER_KEY: command, "outcome": "completed"}
    summary.update(summarize(region_map, 0.0, certificates))
    summary.update(extra or {})
    summary["wall_seconds"] = time.perf_counter() - start
    files = {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(_map_arrays(region_map)),
        "summary.json": json_bytes(summary),
    }
    progress(
        args,
        f"regions: nonsingular r: {_intervals_text(region_map.nonsingular)} (m), "
        f"semi-singular r: {_intervals_text(region_map.semi_singular)} (m) "
        f"({summary['wall_seconds']:.2f} s)",
    )
    return summary, files


def run(args) -> int:
    out = OutputFolder(args.out, COMMAND)
    params = arm_from_arguments(args, plane="horizontal")
    _, files = _produce(
        params,
        title=_arm_title(params),
        resolution_deg=args.resolution,
        eps=args.eps,
        paths=args.paths,
        args=args,
        command=COMMAND,
    )
    progress(args, f"regions: -> {out.write(files)}")
    return 0


def run_figure(
    number: int,
    *,
    resolution_deg: float = DEFAULT_RESOLUTION_DEG,
    eps: float = DEFAULT_SINGULARITY_THRESHOLD,
    paths: bool | None = None,
    quiet: bool = False,
    command: str = COMMAND,
    cache=None,
) -> tuple[dict, dict]:
    """Paper Figure ``number`` (2-6): returns (summary, files of its folder).

    Files: figure.png, figure.svg, data.npz (the map) and summary.json. The
    paper's line and circle are drawn (and certified) on Figure 2 unless
    ``paths`` says otherwise.
    """
    entry = next((f for f in PAPER_FIGURES if f[0] == number), None)
    if entry is None:
        known = ", ".join(str(f[0]) for f in PAPER_FIGURES)
        raise FreeswingError(f"unknown region figure {number!r}: the paper's are {known}")
    _, table, passive = entry
    return _produce(
        preset(table, passive=passive, plane="horizontal"),
        title=f"Case {next(c for c, j in CASES.items() if j == passive)} and Table {table}",
        resolution_deg=resolution_deg,
        eps=eps,
        paths=number in _FIGURES_WITH_PATHS if paths is None else paths,
        args=SimpleNamespace(quiet=quiet),
        command=command,
        extra={"figure": number, "caption": PAPER_CAPTIONS[number]},
        cache=cache,
    )


def main(argv=None) -> int:
    """Runs this scenario as a plain script (same errors and exit codes as the CLI)."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except FreeswingError as error:
        print(f"freeswing: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
