"""Figures of tracking runs, for any model, drawn from the run's own data.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend choice):
the caller saves or shows the figure. The arm is drawn from the chain points
the run computed with the plant's kinematics (``TrackingRun.chain``), never
from a planar closed form, so a URDF arm or a spatial one draws the same way.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

ACTIVE = (0.16, 0.45, 0.78)
PASSIVE = (0.95, 0.50, 0.10)
AXIS_NAMES = "xyz"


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


def draw_tracking_figure(run, title: str) -> Figure:
    """Four panels: (a) snapshots of the arm, (b) actual and desired path,
    (c) joint angles, (d) actuator torques.

    ``run`` is a ``freeswing.diagrams.tracking.TrackingRun``.
    """
    log, summary = run.log, run.summary
    figure = Figure(figsize=(11, 9), layout="constrained")
    grid = figure.add_gridspec(2, 2)
    view = _view_axes(run)
    passive = set(summary["passive_joints"])
    joint_names = summary["joint_names"]
    m = run.tip.shape[1]

    # (a) snapshots
    if view is None:
        ax = figure.add_subplot(grid[0, 0], projection="3d")
    else:
        ax = figure.add_subplot(grid[0, 0])
    chain = run.chain
    links_passive = run.chain_passive
    count = len(chain)
    for k, points in enumerate(chain):
        shade = 0.25 + 0.75 * k / max(1, count - 1)
        for i in range(points.shape[0] - 1):
            color = PASSIVE if links_passive[i] else ACTIVE
            segment = points[i : i + 2]
            if view is None:
                ax.plot(*segment.T, "-", color=color, alpha=shade, lw=2)
            else:
                ax.plot(
                    segment[:, view[0]], segment[:, view[1]], "-", color=color, alpha=shade, lw=2
                )
        joints = points[:-1]
        if view is None:
            ax.plot(*joints.T, "o", color="k", ms=3, alpha=shade)
        else:
            ax.plot(joints[:, view[0]], joints[:, view[1]], "o", color="k", ms=3, alpha=shade)
    desired = log.desired[:, :m]
    if view is not None and len(run.axes) == 2:
        ax.plot(desired[:, 0], desired[:, 1], "k--", lw=1)
    if view is None:
        ax.plot(*desired.T, "k--", lw=1)
        ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    else:
        base = chain[0, 0]
        ax.plot(base[view[0]], base[view[1]], "ks", ms=6)
        ax.set(
            aspect="equal",
            xlabel=f"{AXIS_NAMES[view[0]]} (m)",
            ylabel=f"{AXIS_NAMES[view[1]]} (m)",
        )
    ax.set_title("(a) snapshots of the arm (passive links orange)")

    # (b) the controlled coordinates
    ax = figure.add_subplot(grid[0, 1])
    error = summary["max_tracking_error_m"]
    error_text = "n/a" if error is None else f"{error:.1e} m"
    if m == 2:
        ax.plot(run.tip[:, 0], run.tip[:, 1], "-", label="actual", lw=2)
        ax.plot(desired[:, 0], desired[:, 1], "k--", label="desired", lw=1)
        names = summary["controlled_axes"]
        ax.set(aspect="equal", xlabel=f"{names[0]} (m)", ylabel=f"{names[1]} (m)")
    else:
        for k, name in enumerate(summary["controlled_axes"]):
            ax.plot(log.times, run.tip[:, k], "-", lw=2, label=f"{name} actual")
            ax.plot(
                log.times, desired[:, k], "k--", lw=1, label=f"{name} desired" if k == 0 else None
            )
        ax.set(xlabel="time (s)", ylabel="position (m)")
    ax.set_title(f"(b) end-effector path, max error {error_text}")
    ax.legend(fontsize=8)

    # (c) joint angles
    ax = figure.add_subplot(grid[1, 0])
    styles = ["-", "--", "-.", ":"]
    for j, name in enumerate(joint_names):
        label = f"{name} (passive)" if name in passive else name
        ax.plot(log.times, log.q[:, j], styles[j % 4], label=label)
    ax.set(xlabel="time (s)", ylabel="joint angle (rad)", title="(c) joint angles")
    ax.legend(fontsize=8)

    # (d) torques
    ax = figure.add_subplot(grid[1, 1])
    for j, name in enumerate(summary["actuator_names"]):
        ax.plot(log.times, log.actuation[:, j], styles[j % 4], label=name)
    ax.set(xlabel="time (s)", ylabel="torque (N m)", title="(d) control torques")
    ax.legend(fontsize=8)
    for a in figure.axes:
        if hasattr(a, "grid"):
            a.grid(True, alpha=0.3)
    if run.outcome != "completed":
        title = f"{title}\n[{run.outcome}] {run.message}"
    figure.suptitle(title)
    return figure
