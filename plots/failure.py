"""The failure on a real arm: the four variants, the observer, and the controller's rate.

``draw_real_failure_figure(comparison, title)`` draws a ``FailureComparison``
of any model (``freeswing.experiments.failure.compare``): per variant the
position and orientation errors, the largest torque over its rating, the
failed joint's angle and det(D D^T); the observer's residual as a multiple
of its threshold (healthy runs with the controller's masses off, and the run
that detects); and, when the comparison has them, the switch at each
controller rate. The failure, the detection and the switch are marked in
every time panel. Built on ``matplotlib.figure.Figure`` (no pyplot).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from freeswing.experiments.failure import FailureComparison
from freeswing.plots.tracking import VARIANT_STYLES, mark_failure_events, plain_text
from freeswing.runner.run import Run
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

RATE_STYLES = {"continuous": ("k", "-"), "1 kHz": ("C0", "-"), "500 Hz": ("C1", "--")}
ERROR_STYLES = ("C2", "C4", "C5", "C6")
# The smallest error drawn on the log scales (an exact zero would vanish).
FLOOR = 1e-16


def _torque_ratio(run) -> np.ndarray:
    """max over actuators of |tau| / rating at each logged sample (rated actuators)."""
    ratings = np.array(
        [np.inf if r is None else r for r in run.summary["torque_ratings_Nm"]], dtype=float
    )
    return (np.abs(run.log.actuation) / ratings[None, :]).max(axis=1)


def _residual_ratio(run) -> np.ndarray | None:
    """max over actuated coordinates of |r| / threshold at each logged sample."""
    log = run.log
    if log.residual is None or log.threshold is None:
        return None
    actuated = np.isfinite(log.threshold[0])
    return (np.abs(log.residual[:, actuated]) / log.threshold[:, actuated]).max(axis=1)


def _label(name: str, run) -> str:
    s = run.summary
    ended = "" if run.outcome == "completed" else f" [{run.outcome}]"
    text = f"{name}{ended}: final {s['final_tracking_error_m']:.0e} m"
    if "final_orientation_error_rad" in s:
        text += f", {s['final_orientation_error_rad']:.0e} rad"
    return text


def draw_real_failure_figure(comparison: FailureComparison, title: str) -> Figure:
    """The comparison of a motor failing mid-task on any arm (see the module)."""
    runs = comparison.runs
    missing = [v for v in ("switch", "no_failure") if v not in runs]
    unknown = [v for v in runs if v not in VARIANT_STYLES]
    if missing or unknown:
        raise FreeswingError(
            f"draw_real_failure_figure(): comparison.runs must hold the switch and no_failure "
            f"variants (of {', '.join(VARIANT_STYLES)}), got {', '.join(map(repr, runs))}"
        )
    switch = runs["switch"]
    s = switch.summary
    failure = s["failure"]
    actuators, joints = s["actuator_names"], s["joint_names"]
    failed_joint = joints.index(failure["joint"])
    oriented = "max_orientation_error_rad" in s
    rows = 4 if comparison.rates else 3
    figure = Figure(figsize=(15, 4.1 * rows + 0.8), layout="constrained")
    axes = figure.subplots(rows, 2, squeeze=False)

    for variant, run in runs.items():
        color, style, label = VARIANT_STYLES[variant]
        log = run.log
        axes[0, 0].semilogy(
            log.times,
            np.maximum(run.tracking_error, FLOOR),
            color=color,
            ls=style,
            label=_label(label, run),
        )
        if oriented:
            axes[0, 1].semilogy(
                log.times, np.maximum(run.orientation_error, FLOOR), color=color, ls=style
            )
        axes[1, 0].plot(log.times, _torque_ratio(run), color=color, ls=style)
        axes[1, 1].plot(log.times, log.q[:, failed_joint], color=color, ls=style)
        axes[2, 0].semilogy(log.times, np.maximum(log.measure, 1e-300), color=color, ls=style)
    axes[0, 0].set(ylabel="m", title="(a) position error of the tool")
    axes[0, 0].set_ylim(1e-12, 1.0)
    axes[0, 0].legend(fontsize=7, loc="lower right", framealpha=0.92)
    if oriented:
        axes[0, 1].set_ylim(1e-12, 3.0)
        axes[0, 1].set(ylabel="rad", title=f"(b) orientation error ({s['task']['kind']} task)")
    else:
        axes[0, 1].set_axis_off()
    axes[1, 0].axhline(1.0, color="r", lw=1, ls="--", label="rating")
    axes[1, 0].set(
        ylabel=r"max$_k |\tau_k|$ / rating$_k$",
        title="(c) the largest torque over its rating (the URDF's effort limit)",
    )
    axes[1, 0].legend(fontsize=7, loc="upper left")
    axes[1, 1].set(
        ylabel="rad",
        title=f"(d) the failed joint's angle, {joints[failed_joint]} ({failure['actuator']})",
    )
    axes[2, 0].set(ylabel=r"$\det(D D^T)$", title=r"(e) $\det(D D^T)$ of the law in use")

    ax = axes[2, 1]
    ratio = _residual_ratio(switch)
    if ratio is not None:
        ax.semilogy(
            switch.log.times, np.maximum(ratio, 1e-6), color="C0", lw=1.2, label="switch run"
        )
        healthy = _residual_ratio(runs["no_failure"])
        ax.semilogy(
            runs["no_failure"].log.times,
            np.maximum(healthy, 1e-6),
            color="k",
            lw=0.9,
            label=f"no failure (exact model), peak {healthy.max():.2f}",
        )
        for k, (label, run) in enumerate(comparison.model_errors.items()):
            color = ERROR_STYLES[k % len(ERROR_STYLES)]
            error_ratio = _residual_ratio(run)
            ax.semilogy(
                run.log.times,
                np.maximum(error_ratio, 1e-6),
                color=color,
                lw=0.9,
                label=f"no failure, controller's {label}, peak {error_ratio.max():.2f}",
            )
        ax.axhline(1.0, color="r", lw=1, ls="--", label="threshold")
        ax.set_ylim(1e-3, 30.0)
        ax.legend(fontsize=7, loc="upper left", framealpha=0.92)
        ax.set(
            ylabel=r"max$_k |r_k|$ / threshold$_k$",
            title="(f) the observer's residual over its threshold (the 10 ms log)",
        )
    else:
        ax.set_axis_off()

    if comparison.rates:
        for label, run in comparison.rates.items():
            color, style = RATE_STYLES.get(label, ("C5", ":"))
            period = run.scenario.controller.period
            text = "continuous law, exact state" if period == 0 else f"{label}, with noise"
            axes[3, 0].semilogy(
                run.log.times,
                np.maximum(run.tracking_error, FLOOR),
                color=color,
                ls=style,
                label=_label(text, run),
            )
            if oriented:
                axes[3, 1].semilogy(
                    run.log.times, np.maximum(run.orientation_error, FLOOR), color=color, ls=style
                )
        axes[3, 0].set(ylabel="m", title="(g) the switch at each controller rate: position error")
        axes[3, 0].set_ylim(1e-12, 1.0)
        # Above the curves (the errors stay under 1e-3 m): the continuous law's error
        # falls through the lower right.
        axes[3, 0].legend(fontsize=7, loc="upper right", framealpha=0.92)
        if oriented:
            axes[3, 1].set_ylim(1e-12, 3.0)
            axes[3, 1].set(ylabel="rad", title="(h) and orientation error")
        else:
            axes[3, 1].set_axis_off()

    for ax in axes.flat:
        if not ax.axison:
            continue
        mark_failure_events(ax, failure)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t (s)")
    mark_failure_events(axes[1, 1], failure, labels=True)
    axes[1, 1].legend(fontsize=7, loc="best")
    delay = comparison.summary["detection_delay_s"]
    period = comparison.scenario.controller.period
    rate = "the continuous law" if period == 0 else f"a {_rate_label(period)} loop"
    figure.suptitle(
        f"{plain_text(title)}\n{failure['actuator']} fails at "
        f"t = {failure['failure_time_s']:g} s; the "
        f"observer names {comparison.summary['detected_actuator'] or 'nothing'}"
        + (f" {delay * 1e3:.0f} ms later" if delay is not None else "")
        + f" ({rate}). {len(actuators)} motors before, {len(actuators) - 1} after, for "
        f"m = {s['task']['m']} task coordinates"
    )
    return figure


def failure_columns(run: Run) -> dict[str, np.ndarray]:
    """What the figure draws of one run (of a scenario with a failure), as named columns
    with their units."""
    log, s = run.log, run.summary
    if not isinstance(s.get("failure"), dict):
        raise FreeswingError(
            f"failure_columns(): run must be a run with a failure, got the run of "
            f"{run.scenario.name!r} (its scenario has no failure: section)"
        )
    joint = s["failure"]["joint"]
    columns = {
        "t_s": log.times,
        "tracking_error_m": run.tracking_error,
        "max_torque_to_rating": _torque_ratio(run),
        f"q_{joint}_rad": log.q[:, s["joint_names"].index(joint)],
        "det_DDt": log.measure,
        "supervisor_mode": log.mode,
    }
    if run.orientation_error is not None:
        columns["orientation_error_rad"] = run.orientation_error
    ratio = _residual_ratio(run)
    if ratio is not None:
        columns["max_residual_to_threshold"] = ratio
    return columns


def _rate_label(period: float) -> str:
    """ "1 kHz" for 0.001 s, "500 Hz" for 0.002 s."""
    rate = 1.0 / period
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


__all__ = ["draw_real_failure_figure", "failure_columns"]


check_arguments(globals())
