"""Figures of tracking runs, for any model, drawn from the run's own data.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend choice):
the caller saves it. The arm is drawn from the chain points the run computed
with the plant's kinematics (``Run.chain``), never from a planar
closed form, so a URDF arm or a spatial one draws the same way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.container import Container
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.textpath import TextToPath
from matplotlib.transforms import ScaledTranslation
from numpy.typing import ArrayLike

from freeswing.runner.run import Run
from freeswing.systems.arguments import Array, check_arguments, check_number, check_vector, shown
from freeswing.systems.dynamics import FreeswingError

AXIS_NAMES = "xyz"
TIME_MAP = colormaps["viridis"]
STYLES = ["-", "--", "-.", ":"]
# How far below an axes' bottom edge its x tick labels and x label end (points, at the
# default font sizes): a legend drawn under the axes starts there, off the data.
BELOW_X_LABEL_PT = 34.0


def _view_axes(run) -> tuple[int, int] | None:
    """The two world axes the arm is drawn in, or None for a 3-D view."""
    axes = run.axes
    if len(axes) == 2:
        return axes
    if len(axes) == 3:
        return None
    spread = np.ptp(run.chain.reshape(-1, 3), axis=0)
    a, b = sorted(np.argsort(spread)[-2:])
    return int(a), int(b)


def _q_label(j: int, name: str, passive: bool) -> str:
    text = f"$q_{{{j + 1}}}$ ({name}{', passive' if passive else ''})"
    return text


def plain_text(text: str) -> str:
    """``text`` as matplotlib draws it literally: each ``$`` escaped, so a user's title
    or label is never parsed as math text (a text without ``$`` is unchanged)."""
    return text.replace("$", r"\$")


def _check_size(name: str, value, upper: float) -> float:
    """A width or font size in points: a number > 0, at most ``upper``."""
    size = check_number(name, value, positive=True)
    if size > upper:
        raise FreeswingError(f"{name} must be at most {upper:g} points, got {value!r}")
    return size


# The largest legend width and font size taken (points): a wall, not a figure.
MAX_WIDTH_PT = 1e5
MAX_FONTSIZE_PT = 1e3
# The most entries a legend measures (a 7-joint arm's legends have about 10).
MAX_LEGEND_ENTRIES = 1000
# The longest legend entry measured (characters): 10^6 of them take seconds to measure.
MAX_LABEL_CHARS = 10_000
# The most rows of runs a figure of rows draws (each a few inches tall).
MAX_ROWS = 16


def _text_width(measure, text: str, font) -> float:
    """The rendered width of a legend entry; a ``$`` that is not math text measured plain."""
    if "$" in text:
        try:
            return measure.get_text_width_height_descent(text, font, ismath=True)[0]
        except ValueError:  # not parseable math text: drawn as it is written
            pass
    return measure.get_text_width_height_descent(text, font, ismath=False)[0]


def legend_columns(labels: Sequence[str], width_pt: float, fontsize: float = 7.0) -> int:
    """How many columns a legend of ``labels`` may have within ``width_pt`` points.

    Each entry is its text's rendered width plus the legend's line handle and pad
    (matplotlib's defaults, in font sizes); the columns are then balanced so that the
    last row is not nearly empty.
    """
    _check_size("legend_columns(): width_pt", width_pt, MAX_WIDTH_PT)
    _check_size("legend_columns(): fontsize", fontsize, MAX_FONTSIZE_PT)
    labels = list(labels)
    if not labels:
        return 1
    if len(labels) > MAX_LEGEND_ENTRIES:
        raise FreeswingError(
            f"legend_columns(): labels must be at most {MAX_LEGEND_ENTRIES} entries, got "
            f"{len(labels)}"
        )
    longest = max(len(text) for text in labels)
    if longest > MAX_LABEL_CHARS:
        raise FreeswingError(
            f"legend_columns(): labels must be at most {MAX_LABEL_CHARS:,} characters each, got "
            f"one of {longest:,}"
        )
    measure = TextToPath()
    font = FontProperties(size=fontsize)
    widest = max(_text_width(measure, text, font) for text in labels)
    entry = widest + (2.0 + 0.8) * fontsize  # handlelength + handletextpad
    spacing = 2.0 * fontsize  # columnspacing
    room = width_pt - 2 * (0.4 + 0.5) * fontsize  # borderpad + borderaxespad, each side
    ncol = max(1, min(len(labels), int((room + spacing) // (entry + spacing))))
    rows = math.ceil(len(labels) / ncol)
    return math.ceil(len(labels) / rows)


def legend_below(
    ax: Axes,
    *,
    width_pt: float,
    fontsize: float = 7.0,
    handles: Sequence[Artist | Container] | None = None,
    **kwargs: Any,
):
    """The axes' legend under its x label (off the data), in as many columns as fit in
    ``width_pt`` (any number of entries: a 7-joint arm's fits in 2 columns of 4 rows).
    Constrained layout makes room for it. A 3-D axes' labels sit inside its box (its
    nearest tick labels a little below it), so its legend goes just under the box.
    ``kwargs`` go to matplotlib's ``Axes.legend``."""
    _check_size("legend_below(): width_pt", width_pt, MAX_WIDTH_PT)
    _check_size("legend_below(): fontsize", fontsize, MAX_FONTSIZE_PT)
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    else:
        labels = [h.get_label() for h in handles]
    ours = {"loc", "bbox_to_anchor", "bbox_transform", "ncol", "ncols", "fontsize"}
    taken = sorted(ours & set(kwargs))
    if taken:
        raise FreeswingError(
            f"legend_below(): kwargs must not set {', '.join(taken)} (the legend's place and "
            "columns are its own)"
        )
    if ax.figure is None:
        raise FreeswingError(f"legend_below(): ax must be an axes of a figure, got {shown(ax)}")
    below = 14.0 if hasattr(ax, "zaxis") else BELOW_X_LABEL_PT
    anchor = ax.transAxes + ScaledTranslation(0.0, -below / 72.0, ax.figure.dpi_scale_trans)
    ncol = legend_columns(labels, width_pt, fontsize)
    try:
        return ax.legend(
            handles,
            labels,
            loc="upper center",
            bbox_to_anchor=(0.5, 0.0),
            bbox_transform=anchor,
            ncol=ncol,
            fontsize=fontsize,
            **kwargs,
        )
    except (TypeError, ValueError, AttributeError) as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise FreeswingError(
            f"legend_below(): kwargs must be keywords and values of matplotlib's Axes.legend, "
            f"got {shown(kwargs)} ({type(error).__name__}: {reason})"
        ) from None


def _tau_label(name: str) -> str:
    return rf"$\tau$ {name}"


def draw_snapshots(
    ax: Axes, run: Run, *, gravity: ArrayLike | None = None, legend_width_pt: float = 200.0
):
    """The arm at the snapshot times, coloured by time, start and end marked (their
    legend under the axes, off the arm). ``gravity`` (3 numbers, m/s^2) draws an arrow
    in a planar view; a run in 3-D needs a 3-D ``ax``."""
    _check_size("draw_snapshots(): legend_width_pt", legend_width_pt, MAX_WIDTH_PT)
    if gravity is not None:
        gravity = check_vector("draw_snapshots(): gravity", gravity, 3)
    view = _view_axes(run)
    if view is None and not hasattr(ax, "zaxis"):
        raise FreeswingError(
            f"draw_snapshots(): the run moves in 3-D, so ax must be a 3-D axes "
            f"(projection='3d'), got {shown(ax)}"
        )
    chain, times = run.chain, run.log.times[run.snapshot_indices]
    t_end = max(float(times[-1]), 1e-9)
    for k, points in enumerate(chain):
        colour_t = TIME_MAP(times[k] / t_end)
        for i in range(points.shape[0] - 1):
            segment = points[i : i + 2]
            width = 3.0 if run.chain_passive[i] else 2.0
            style = "-" if not run.chain_passive[i] else (0, (4, 1.5))
            xy = segment.T if view is None else (segment[:, view[0]], segment[:, view[1]])
            ax.plot(*xy, linestyle=style, color=colour_t, lw=width, alpha=0.9)
        joints = points[:-1]
        xy = joints.T if view is None else (joints[:, view[0]], joints[:, view[1]])
        ax.plot(*xy, "o", color="k", ms=2.5)
    m = run.tip.shape[1]
    desired = run.log.desired[:, :m]
    tips = chain[:, -1]
    if view is None:
        ax.plot(*desired.T, "k--", lw=1)
        ax.plot(*tips[0], "o", mfc="none", mec="g", ms=9, mew=2, label="start")
        ax.plot(*tips[-1], "s", mfc="none", mec="r", ms=9, mew=2, label="end")
        # The labels a little further out than matplotlib's, off the tick labels.
        ax.set_xlabel("x (m)", labelpad=8)
        ax.set_ylabel("y (m)", labelpad=8)
        ax.set_zlabel("z (m)")
        # A 3-D axis's default ticks run into each other (no 2.5 steps: long labels).
        ax.locator_params(nbins=4, steps=[1, 2, 5, 10])
    else:
        if len(run.axes) == 2:
            ax.plot(desired[:, 0], desired[:, 1], "k--", lw=1)
        ax.plot(
            tips[0, view[0]], tips[0, view[1]], "o", mfc="none", mec="g", ms=9, mew=2, label="start"
        )
        ax.plot(
            tips[-1, view[0]], tips[-1, view[1]], "s", mfc="none", mec="r", ms=9, mew=2, label="end"
        )
        base = chain[0, 0]
        ax.plot(base[view[0]], base[view[1]], "ks", ms=6)
        ax.set(
            aspect="equal", xlabel=f"{AXIS_NAMES[view[0]]} (m)", ylabel=f"{AXIS_NAMES[view[1]]} (m)"
        )
        if gravity is not None and np.linalg.norm(gravity[list(view)]) > 0:
            g = np.asarray(gravity)[list(view)]
            g = g / np.linalg.norm(g)
            x0, x1 = ax.get_xlim()
            y0, y1 = ax.get_ylim()
            size = 0.12 * max(x1 - x0, y1 - y0)
            start = (x1 - 0.1 * (x1 - x0), y1 - 0.08 * (y1 - y0))
            ax.annotate(
                "",
                xy=(start[0] + size * g[0], start[1] + size * g[1]),
                xytext=start,
                arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5},
            )
            ax.text(start[0] + 0.02 * (x1 - x0), start[1] - 0.5 * size, "$g$", fontsize=11)
    legend_below(ax, width_pt=legend_width_pt)
    return view


def _direction_arrow(ax, points):
    """An arrow along a closed or open planar path, a fifth of the way along."""
    if len(points) < 10:
        return
    k = len(points) // 5
    ax.annotate(
        "",
        xy=points[k + 1],
        xytext=points[k - 1],
        arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5, "mutation_scale": 16},
    )


def _check_run(run, who: str) -> None:
    if not isinstance(run, Run):
        raise FreeswingError(f"{who} needs a Run (freeswing.runner.run), got {run!r}")


def _check_range(name: str, value) -> tuple[float, float] | None:
    """An axis range: two finite numbers, the first below the second (or None)."""
    if value is None:
        return None
    low, high = check_vector(name, value, 2)
    if not low < high:
        raise FreeswingError(f"{name} must be (low, high) with low < high, got {shown(value)}")
    return float(low), float(high)


# ``run`` is checked by _check_run (its sentence: "... needs a Run").
def draw_tracking_figure(run, title: str, *, torque_range: Sequence[float] | None = None) -> Figure:
    """The paper's panels (a)-(d) and three it leaves out (e)-(g).

    (a) snapshots of the arm coloured by time, (b) actual and desired path,
    (c) joint angles (grid every turn on the first joint's axis), (d)
    actuator torques (``torque_range`` fixes the axis, to compare figures),
    (e) tracking error on a log scale, (f) joint rates, (g) det(D D^T) with
    the threshold eps; an arrow shows gravity where it acts in the drawn
    plane. ``run`` is a ``freeswing.runner.Run``; ``title`` is drawn as written (a ``$``
    is not math text).
    """
    _check_run(run, "draw_tracking_figure")
    torque_range = _check_range("draw_tracking_figure(): torque_range", torque_range)
    log, summary = run.log, run.summary
    figure = Figure(figsize=(15, 11.5), layout="constrained")
    grid = figure.add_gridspec(3, 3, height_ratios=[1.15, 1.0, 0.55])
    view = _view_axes(run)
    passive = set(summary["passive_joints"])
    joint_names = summary["joint_names"]
    m = run.tip.shape[1]
    times = log.times
    # The width a panel's legend may take (points): most of a column of the grid.
    panel_pt = 0.8 * 72.0 * figure.get_figwidth() / 3

    ax = figure.add_subplot(grid[0, 0], projection="3d" if view is None else None)
    draw_snapshots(
        ax,
        run,
        gravity=np.asarray(summary.get("gravity_m_per_s2", np.zeros(3))),
        legend_width_pt=panel_pt,
    )
    ax.set_title("(a) snapshots, coloured by time (passive links dashed)", fontsize=10)
    if len(times):
        mappable = ax.scatter([], [], c=[], cmap=TIME_MAP, vmin=0.0, vmax=float(times[-1]))
        # A 3-D axes' z tick labels and label stick out of its box: the bar further off.
        pad = 0.14 if view is None else 0.01
        figure.colorbar(mappable, ax=ax, label="t (s)", shrink=0.8, pad=pad)

    ax = figure.add_subplot(grid[0, 1])
    desired = log.desired[:, :m]
    error = summary["max_tracking_error_m"]
    error_text = "n/a" if error is None else f"{error:.1e} m"
    if m == 2:
        ax.plot(run.tip[:, 0], run.tip[:, 1], "-", label="actual", lw=2.5, color="C0")
        ax.plot(desired[:, 0], desired[:, 1], "k--", label="desired", lw=1)
        _direction_arrow(ax, desired)
        names = summary["controlled_axes"]
        ax.set(aspect="equal", xlabel=f"${names[0]}$ (m)", ylabel=f"${names[1]}$ (m)")
    else:
        for k, name in enumerate(summary["controlled_axes"]):
            ax.plot(times, run.tip[:, k], "-", lw=2.5, label=f"${name}$ actual")
            ax.plot(times, desired[:, k], "k--", lw=1, label="desired" if k == 0 else None)
        ax.set(xlabel="t (s)", ylabel="position (m)")
    ax.set_title(f"(b) end-effector path, max error {error_text}", fontsize=10)
    if m == 2:
        ax.legend(fontsize=8, loc="best")
    else:  # curves over the whole time axis: the legend under it
        legend_below(ax, width_pt=panel_pt)

    ax = figure.add_subplot(grid[0, 2])
    e = np.linalg.norm(run.tip - desired, axis=1)
    ax.semilogy(times, np.maximum(e, 1e-16), "C3-", label="position (m)")
    ax.set(xlabel="t (s)", ylabel=r"$\|p_e - p_d\|$ (m)", ylim=(1e-12, None))
    ax.set_title("(e) tracking error", fontsize=10)
    if getattr(run, "orientation_error", None) is not None:  # a pointing or pose task
        _draw_orientation_error(ax, run)

    ax = figure.add_subplot(grid[1, 0])
    for j, name in enumerate(joint_names):
        ax.plot(times, log.q[:, j], STYLES[j % 4], label=_q_label(j, name, name in passive))
    lo, hi = ax.get_ylim()
    # A line every 2 pi while they stay readable (at most 40: an angle of 1e10 rad would
    # ask for a billion).
    if 2 * np.pi < hi - lo <= 40 * 2 * np.pi:
        turns = np.arange(np.ceil(lo / (2 * np.pi)), np.floor(hi / (2 * np.pi)) + 1)
        for t in turns:
            ax.axhline(2 * np.pi * t, color="0.6", lw=0.6, ls=":")
        ax.text(
            0.99,
            0.01,
            r"dotted: every $2\pi$",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="0.4",
        )
    ax.set(xlabel="t (s)", ylabel="joint angle (rad)")
    ax.set_title("(c) joint angles", fontsize=10)
    legend_below(ax, width_pt=panel_pt)  # any number of joints, never on the curves

    ax = figure.add_subplot(grid[1, 1])
    for j, name in enumerate(joint_names):
        ax.plot(times, log.v[:, j], STYLES[j % 4], label=_q_label(j, name, name in passive))
    ax.set(xlabel="t (s)", ylabel="joint rate (rad/s)")
    ax.set_title("(f) joint rates (lines as in (c))", fontsize=10)

    ax = figure.add_subplot(grid[1, 2])
    saturated = summary.get("saturated_log_samples_per_actuator") or []
    for j, name in enumerate(summary["actuator_names"]):
        ax.plot(times, log.actuation[:, j], STYLES[j % 4], label=_tau_label(name))
        if j < len(saturated) and saturated[j]:
            clipped = np.abs(log.commanded[:, j]) > np.abs(log.actuation[:, j]) + 1e-12
            ax.plot(times[clipped], log.actuation[clipped, j], "rx", ms=3)
    if torque_range is not None:
        ax.set_ylim(*torque_range)
    ax.set(xlabel="t (s)", ylabel="torque (N m)")
    peak = summary["max_abs_torque_Nm"]
    ax.set_title(f"(d) control torques, peak {peak:.1f} N m", fontsize=10)
    legend_below(ax, width_pt=panel_pt)

    ax = figure.add_subplot(grid[2, :])
    eps = summary["singularity_threshold"]
    ax.semilogy(times, np.maximum(log.measure, 1e-30), "k-", label=r"$\det(D D^T)$")
    ax.axhline(eps, color="r", ls="--", lw=1, label=rf"$\epsilon$ = {eps:g}")
    ax.set(xlabel="t (s)", ylabel=r"$\det(D D^T)$")
    ax.set_title(r"(g) the singularity measure $\det(D D^T)$ along the run", fontsize=10)
    ax.legend(fontsize=8, loc="center right", framealpha=0.9)  # between eps and the curve

    for a in figure.axes:
        if a.get_label() != "<colorbar>" and not hasattr(a, "zaxis"):
            a.grid(True, alpha=0.3)
    if summary.get("failure"):
        _mark_failure(figure, summary["failure"])
    title = plain_text(title)
    if run.outcome != "completed":
        title = f"{title}\n[{run.outcome}] {plain_text(run.message)}"
    figure.suptitle(title)
    return figure


def _draw_orientation_error(ax, run) -> None:
    """The orientation error (rad) beside the position error in panel (e)."""
    kind = run.summary.get("task", {}).get("kind", "pose")
    what = "tool axis" if kind == "pointing" else "orientation"
    angle = np.maximum(np.asarray(run.orientation_error, dtype=float), 1e-16)
    ax.semilogy(run.log.times, angle, "C4--", label=f"{what} angle (rad)")
    ax.set_ylabel(r"$\|p_e - p_d\|$ (m), angle (rad)")
    peak = run.summary.get("max_orientation_error_rad")
    peak_text = "" if peak is None else f"\n({what} angle: max {peak:.1e} rad)"
    ax.set_title(f"(e) tracking error{peak_text}", fontsize=10)
    ax.legend(fontsize=8, loc="best")


# The marks of a run's failure events: key -> (legend label, colour, line style).
FAILURE_MARKS = {
    "failure_time_s": ("the motor fails", "0.2", ":"),
    "detection_time_s": ("detected", "m", "--"),
    "switch_time_s": ("the law switches", "C0", "-."),
}


def mark_failure_events(ax: Axes, failure: dict, *, labels: bool = False) -> None:
    """Vertical lines at a run's failure, detection and switch (those that happened;
    ``failure`` is its summary's ``failure`` section)."""
    for key in FAILURE_MARKS:
        t = failure.get(key)
        if t is not None:
            check_number(f"mark_failure_events(): failure[{key!r}]", t)
    for key, (label, color, style) in FAILURE_MARKS.items():
        t = failure.get(key)
        if t is not None:
            ax.axvline(t, color=color, ls=style, lw=1.0, label=label if labels else None)


def _mark_failure(figure, failure: dict) -> None:
    """The failure events on every time panel of a tracking figure, named on one of them."""
    timed = [a for a in figure.axes if a.get_xlabel() == "t (s)" and not hasattr(a, "zaxis")]
    for a in timed:
        mark_failure_events(a, failure)
    if timed:
        mark_failure_events(timed[-1], failure, labels=True)
        timed[-1].legend(fontsize=7, loc="center right", framealpha=0.9)


def draw_error_dynamics_figure(
    run: Run, exact: tuple[Array("N"), Array("N", "m")], title: str
) -> Figure:
    """Theorem 1 from an initial error: the simulated e(t) against the exact solution.

    ``exact`` is (times, e_exact (N, m)), at the run's log times; the figure shows |e|
    per axis on a log scale, their difference, and the torque the correction costs.
    """
    log, summary = run.log, run.summary
    m = run.tip.shape[1]
    e = run.tip - log.desired[:, :m]
    times, e_exact = (np.asarray(x, dtype=float) for x in exact)
    if times.shape != log.times.shape or e_exact.shape != e.shape:
        raise FreeswingError(
            f"draw_error_dynamics_figure(): exact must be (times, e_exact) at the run's "
            f"{len(log.times)} log times, shapes {log.times.shape} and {e.shape}, got "
            f"{times.shape} and {e_exact.shape}"
        )
    if not np.allclose(times, log.times, rtol=1e-9, atol=1e-12):
        k = int(np.argmax(~np.isclose(times, log.times, rtol=1e-9, atol=1e-12)))
        raise FreeswingError(
            f"draw_error_dynamics_figure(): exact's times must be the run's log times, got "
            f"{times[k]:g} s for the log's {log.times[k]:g} s (sample {k})"
        )
    figure = Figure(figsize=(15, 4.6), layout="constrained")
    axes = figure.subplots(1, 3)
    ax = axes[0]
    for k, name in enumerate(summary["controlled_axes"]):
        ax.semilogy(
            times,
            np.maximum(np.abs(e[:, k]), 1e-16),
            f"C{k}-",
            lw=2,
            label=f"$|e_{name}|$ simulated",
        )
        ax.semilogy(
            times,
            np.maximum(np.abs(e_exact[:, k]), 1e-16),
            "k--",
            lw=1,
            label="exact" if k == 0 else None,
        )
    ax.set(
        xlabel="t (s)",
        ylabel="m",
        ylim=(1e-14, 1.0),
        title=r"$e(t)$ against $(1 + \sqrt{K_p}\,t)\,e^{-\sqrt{K_p} t} e_0$",
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.semilogy(times, np.maximum(np.abs(e - e_exact).max(axis=1), 1e-17), "C3-")
    ax.set(xlabel="t (s)", ylabel="m", title="|simulated - exact|, largest axis")
    ax = axes[2]
    for j, name in enumerate(summary["actuator_names"]):
        ax.plot(times, log.actuation[:, j], STYLES[j % 4], label=_tau_label(name))
    ax.set(xlabel="t (s)", ylabel="N m", title="the torque the correction costs")
    ax.legend(fontsize=8)
    for a in axes:
        a.grid(True, alpha=0.3)
    figure.suptitle(plain_text(title))
    return figure


def draw_off_region_figure(rows: list[tuple[str, Run, Run]], title: str) -> Figure:
    """Paths off the safe region: where the exact law stops, and the damped law.

    ``rows`` is a list of (label, stopped_run, damped_run) (``OffRegionStudy.rows``).
    Per row: the arm where the exact law stopped (its last logged pose) on the desired
    path, det(D D^T) in time for both, and the torques of both.
    """
    if not rows:
        raise FreeswingError("draw_off_region_figure(): rows must hold at least one row, got []")
    if len(rows) > MAX_ROWS:
        raise FreeswingError(
            f"draw_off_region_figure(): rows must hold at most {MAX_ROWS} rows, got {len(rows)}"
        )
    figure = Figure(figsize=(16, 4.2 * len(rows) + 0.6), layout="constrained")
    axes = figure.subplots(len(rows), 3, squeeze=False)
    for row, (label, stopped, damped) in zip(axes, rows, strict=True):
        ax = row[0]
        last = stopped.chain[-1]
        ax.plot(last[:, 0], last[:, 1], "-o", color="C3", lw=2.5, ms=4, label="where it stopped")
        ax.plot(stopped.log.desired[:, 0], stopped.log.desired[:, 1], "k:", lw=1)
        full = damped.log.desired
        ax.plot(full[:, 0], full[:, 1], "k--", lw=1, label="desired path")
        ax.plot(damped.tip[:, 0], damped.tip[:, 1], "C0-", lw=1.2, label="damped law's tip")
        ax.plot(0, 0, "ks", ms=6)
        stop = stopped.stop or {}
        where = (
            f"t = {stop['time_s']:.3f} s, det = {stop['singularity_measure']:.1e}"
            if "singularity_measure" in stop
            else stopped.outcome
        )
        ax.set(
            aspect="equal",
            xlabel="$x$ (m)",
            ylabel="$y$ (m)",
            title=f"{plain_text(label)}: {where}",
        )
        legend_below(ax, width_pt=0.8 * 72.0 * figure.get_figwidth() / 3)  # off the tip's path
        ax = row[1]
        ax.semilogy(
            stopped.log.times,
            np.maximum(stopped.log.measure, 1e-30),
            "C3-",
            label="exact law (stops)",
        )
        ax.semilogy(
            damped.log.times,
            np.maximum(damped.log.measure, 1e-30),
            "C0-",
            label=f"damped, lambda_max = {damped.summary['damping']:g}",
        )
        ax.axhline(
            stopped.summary["singularity_threshold"], color="r", ls="--", lw=1, label=r"$\epsilon$"
        )
        ax.set(xlabel="t (s)", ylabel=r"$\det(D D^T)$", title="the singularity measure")
        ax.set_ylim(1e-8, 1e2)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
        ax = row[2]
        for j, name in enumerate(damped.summary["actuator_names"]):
            ax.plot(
                damped.log.times,
                damped.log.actuation[:, j],
                STYLES[j % 4],
                label=f"{_tau_label(name)} damped",
            )
            ax.plot(
                stopped.log.times,
                stopped.log.actuation[:, j],
                "C3" + STYLES[j % 4],
                lw=0.8,
                label=f"{_tau_label(name)} exact" if j == 0 else None,
            )
        err = damped.summary["max_tracking_error_m"]
        limits = damped.scenario.controller.torque_limits
        share = (
            float(np.mean((np.abs(damped.log.commanded) > limits[0]).any(axis=1)))
            if limits
            else 0.0
        )
        ax.set(xlabel="t (s)", ylabel="N m")
        ax.set_title(
            f"torques. Damped: saturated {100 * share:.0f} % of the time, max error {err:.2g} m"
            f"\nexact: peak {stopped.summary['max_abs_torque_Nm']:.1e} N m over the steps "
            f"({np.abs(stopped.log.actuation).max():.0f} N m logged)",
            fontsize=9,
        )
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + 0.25 * (high - low))
        ax.legend(fontsize=7, loc="upper right", ncol=3)
        for a in row:
            a.grid(True, alpha=0.3)
    figure.suptitle(plain_text(title))
    return figure


VARIANT_STYLES = {
    "no_failure": ("k", "-", "no failure"),
    "no_switch": ("C3", "-", "failure, no switch"),
    "brake": ("C1", "--", "failure, then brake: joint locked at its angle at detection"),
    "switch": ("C0", "-", "failure, detect, switch (this paper)"),
    "switch_plain": ("C4", ":", "switch, plain minimum-norm law before (no null-space damping)"),
}


def _variant_label(variant: str, run) -> str:
    """The legend entry: what the variant does, its outcome, its largest and final error."""
    _, _, label = VARIANT_STYLES[variant]
    s = run.summary
    ended = "" if run.outcome == "completed" else f" [{run.outcome}]"
    return (
        f"{label}{ended}: max {s['max_tracking_error_m']:.1e} m, "
        f"final {s['final_tracking_error_m']:.1e} m"
    )


def draw_failure_figure(runs: dict, title: str) -> Figure:
    """The four-way comparison of a joint failing mid-task.

    ``runs`` maps a variant (``VARIANT_STYLES``) to its Run. Panels:
    (a) tracking error on a log scale, (b) the largest actuator torque, (c)
    the failed joint's angle, (d) det(D D^T) of the law in use; the failure
    and the switch are marked.
    """
    if not runs:
        raise FreeswingError(
            f"draw_failure_figure needs a mapping of variants to Runs, got {runs!r}"
        )
    for variant, result in runs.items():
        if variant not in VARIANT_STYLES:
            raise FreeswingError(
                f"draw_failure_figure(): runs' keys must be variants "
                f"({', '.join(VARIANT_STYLES)}), got {variant!r}"
            )
        _check_run(result, "draw_failure_figure")
        if not isinstance(result.summary.get("failure"), dict):
            raise FreeswingError(
                f"draw_failure_figure(): the {variant} run has no failure (its scenario "
                "needs a failure: section)"
            )
    figure = Figure(figsize=(15, 9), layout="constrained")
    axes = figure.subplots(2, 2)
    any_run = runs.get("switch", next(iter(runs.values())))
    failure = any_run.summary["failure"]
    names = any_run.summary["joint_names"]
    actuators = any_run.summary["actuator_names"]
    failed_joint = actuators.index(failure["actuator"]) if failure["actuator"] in actuators else 0
    marks = []
    for variant, run in runs.items():
        f = run.summary["failure"]
        if f["failure_time_s"] is not None:
            marks.append(("failure", f["failure_time_s"], "0.3", ":"))
        if f["switch_time_s"] is not None and variant == "switch":
            marks.append(("switch", f["switch_time_s"], "C0", "-."))
    for variant, run in runs.items():
        color, style, label = VARIANT_STYLES[variant]
        log = run.log
        m = run.tip.shape[1]
        error = np.linalg.norm(run.tip - log.desired[:, :m], axis=1)
        axes[0, 0].semilogy(
            log.times,
            np.maximum(error, 1e-16),
            color=color,
            ls=style,
            label=_variant_label(variant, run),
        )
        axes[0, 1].semilogy(
            log.times,
            np.maximum(np.abs(log.actuation).max(axis=1), 1e-6),
            color=color,
            ls=style,
            label=label,
        )
        axes[1, 0].plot(log.times, log.q[:, failed_joint], color=color, ls=style, label=label)
        axes[1, 1].semilogy(
            log.times, np.maximum(log.measure, 1e-30), color=color, ls=style, label=label
        )
    eps = any_run.summary["singularity_threshold"]
    axes[1, 1].axhline(eps, color="r", lw=1, ls="--", label=rf"$\epsilon$ = {eps:g}")
    for ax in axes.flat:
        for _, t, color, style in dict.fromkeys(marks):
            ax.axvline(t, color=color, ls=style, lw=1)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t (s)")
    axes[0, 0].set(ylabel="m", title="(a) tracking error")
    axes[0, 1].set(ylabel="N m", title=r"(b) the largest actuator torque $|\tau|$")
    axes[1, 0].set(
        ylabel="rad",
        title=f"(c) the failed joint's angle $q_{{{failed_joint + 1}}}$ ({names[failed_joint]})",
    )
    axes[1, 1].set(ylabel=r"$\det(D D^T)$", title=r"(d) $\det(D D^T)$ of the law in use")
    axes[0, 0].set_ylim(1e-17, 1e3)
    axes[1, 1].set_ylim(1e-8, 1e3)
    # One legend for every panel (the variants are drawn alike in each), under them all:
    # panel (a)'s entries, with each variant's errors, and panel (d)'s threshold.
    threshold = axes[1, 1].get_legend_handles_labels()[0][-1]  # labelled last
    handles = [*axes[0, 0].get_legend_handles_labels()[0], threshold]
    figure.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8)
    delay = failure.get("detection_delay_s")
    null = any_run.scenario.controller.null_space_damping
    figure.suptitle(
        f"{plain_text(title)}\n{failure['actuator']} fails ({failure['mode']}) at "
        f"t = {failure['failure_time_s'] or 0:g} s; detected by the {failure['detection']}"
        + (f" {delay * 1e3:.0f} ms later" if delay is not None else "")
        + " (dotted: the failure; dash-dotted: the switch).\nBefore the failure (3 motors for "
        f"2 coordinates) the minimum-norm law damps its self-motion, K = {null:g} N m s/rad, "
        "except the purple run (K = 0)"
    )
    return figure


check_arguments(globals())
