"""After the path: the hold (the link swinging on) and the rest phase (the link brought to rest)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from freeswing.plots.tracking import MAX_ROWS, plain_text
from freeswing.runner.run import Run
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

STYLES = ["-", "--", "-.", ":"]


def _tau_label(name: str) -> str:
    return rf"$\tau$ {name}"


def _after(run):
    hold = run.hold
    return hold["times"], hold["link_angle_rad"], hold["link_rate_rad_per_s"]


def _wrapped(angle):
    """The angle in [-pi/2, 3 pi/2): one turn centred on the hanging rest, pi / 2."""
    return np.mod(angle + 0.5 * np.pi, 2 * np.pi) - 0.5 * np.pi


def _check_after(who: str, runs: dict, name: str, mode: str | None = None) -> None:
    """``runs`` not empty, each a Run with a hold (of ``mode`` if given) after its path,
    in which the passive link's motion was read."""
    if not runs:
        raise FreeswingError(f"{who}(): {name} must hold at least one run, got {{}}")
    if len(runs) > MAX_ROWS:
        raise FreeswingError(
            f"{who}(): {name} must hold at most {MAX_ROWS} runs (a row each), got {len(runs)}"
        )
    for label, run in runs.items():
        hold = run.hold
        if "link_angle_rad" not in hold or (mode is not None and hold.get("mode") != mode):
            raise FreeswingError(
                f"{who}(): {name}[{label!r}] must be a run with a {mode or 'hold'} phase after "
                f"its path and a passive link (hold_scenario), got the run of "
                f"{run.scenario.name!r}"
            )


def draw_hold_figure(runs: dict[str, Run], title: str) -> Figure:
    """The tip held after the path; the passive link's absolute angle is a pendulum's.

    ``runs`` maps a label to a Run with a hold. Per run (one row): the
    passive link's absolute angle theta and rate, its phase portrait (theta
    mod 2 pi), the kinetic energy of the motion the law leaves free, and the
    torques while holding.
    """
    _check_after("draw_hold_figure", runs, "runs")
    figure = Figure(figsize=(16, 3.3 * len(runs) + 0.7), layout="constrained")
    axes = figure.subplots(len(runs), 4, squeeze=False)
    for row, (label, run) in zip(axes, runs.items(), strict=True):
        summary, hold = run.summary, run.hold
        times, angle, rate = _after(run)
        period = hold.get("period_s")
        ax = row[0]
        ax.plot(
            times, np.mod(angle, 2 * np.pi), "C1-", lw=1.2, label=r"$\theta_3$ mod $2\pi$ (rad)"
        )
        ax.plot(times, rate, "C0-", lw=0.8, label=r"$\dot\theta_3$ (rad/s)")
        ax.set_xlabel("t (s)")
        ax.set_title(
            f"{plain_text(label)}: the passive link's absolute angle\n"
            + (f"period {period:.3f} s" if period else "no full period"),
            fontsize=9,
        )
        # Room above the curves (the angle reaches 2 pi) for the legend's one row.
        low = min(rate.min(), 0.0) - 0.5
        high = max(rate.max(), 2 * np.pi)
        ax.set_ylim(low, high + 0.3 * (high - low))
        ax.legend(fontsize=7, loc="upper right", ncol=2, framealpha=0.9)
        ax = row[1]
        ax.plot(_wrapped(angle), rate, "C1.", ms=1.5, rasterized=True)
        ax.set(xlabel=r"$\theta_3$ (rad, one turn)", ylabel=r"$\dot\theta_3$ (rad/s)")
        ax.set_xlim(-0.5 * np.pi, 1.5 * np.pi)
        if np.ptp(rate) < 0.5:  # a steady turn: show it as a line, not its rounding noise
            ax.set_ylim(rate.mean() - 1.0, rate.mean() + 1.0)
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_title("phase portrait while holding", fontsize=9)
        ax = row[2]
        ax.plot(hold["times"], hold["kinetic_energy_J"], "C2-")
        ax.set(xlabel="t (s)", ylabel="J")
        ax.set_title(r"kinetic energy $\frac{1}{2} \dot q^T M \dot q$ (tip still)", fontsize=9)
        ax = row[3]
        after = run.log.times > run.scenario.path.t_final
        for j, name in enumerate(summary["actuator_names"]):
            ax.plot(
                run.log.times[after],
                run.log.actuation[after, j],
                STYLES[j % 4],
                lw=1,
                label=_tau_label(name),
            )
        growth = hold.get("peak_torque_growth")
        ax.set(xlabel="t (s)", ylabel="N m")
        ax.set_title(
            f"torques while holding, peak {hold['peak_abs_torque_Nm']:.1f} N m"
            + (f"\nlast third's peak / first third's {growth:.4f}" if growth else ""),
            fontsize=9,
        )
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + 0.3 * (high - low))
        ax.legend(fontsize=7, loc="upper right", ncol=2, framealpha=0.9)
        for a in row:
            a.grid(True, alpha=0.3)
    figure.suptitle(plain_text(title))
    return figure


def draw_rest_figure(held: dict[str, Run], rested: dict[str, Run], title: str) -> Figure:
    """Hold against rest for each path: the link's rate, the tip's excursion, the torques.

    ``held`` and ``rested`` map the same labels to Runs with a hold and with
    a rest phase. Per row: |theta3'| on a log scale (the tolerance and the
    time to rest marked), the tip's distance from the path's end against the
    bound, the torques of both.
    """
    _check_after("draw_rest_figure", rested, "rested", "rest")
    _check_after("draw_rest_figure", held, "held")
    missing = [label for label in rested if label not in held]
    if missing:
        raise FreeswingError(
            f"draw_rest_figure(): held must hold the labels of rested, got no "
            f"{', '.join(map(repr, missing))}"
        )
    figure = Figure(figsize=(16, 3.2 * len(rested) + 0.8), layout="constrained")
    axes = figure.subplots(len(rested), 3, squeeze=False)
    for row, label in zip(axes, rested, strict=True):
        hold_run, rest_run = held[label], rested[label]
        rest = rest_run.hold
        t_f = rest_run.scenario.path.t_final
        tolerance = rest["rest_tolerance_rad_per_s"]
        to_rest = rest["time_to_rest_s"]
        ax = row[0]
        for run, color, name in ((hold_run, "0.55", "hold"), (rest_run, "C0", "rest")):
            times, _, rate = _after(run)
            ax.semilogy(times, np.maximum(np.abs(rate), 1e-16), color=color, lw=1, label=name)
        ax.axhline(tolerance, color="r", ls="--", lw=1, label=f"{tolerance:g} rad/s")
        if to_rest is not None:
            ax.axvline(t_f + to_rest, color="C0", ls=":", lw=1.2)
        ax.set(xlabel="t (s)", ylabel=r"$|\dot\theta_3|$ (rad/s)", ylim=(1e-12, 1e2))
        rest_text = "not at rest" if to_rest is None else f"at rest {to_rest:.2f} s after the path"
        ax.set_title(f"{plain_text(label)}: the passive link's rate\n{rest_text}", fontsize=9)
        ax.legend(fontsize=7, loc="lower left", framealpha=0.9)
        ax = row[1]
        bound = rest["max_tip_excursion_bound_m"]
        end = rest_run.log.desired[np.searchsorted(rest_run.log.times, t_f), :2]
        after = rest_run.log.times > t_f
        distance = np.linalg.norm(rest_run.tip[after] - end, axis=1)
        ax.plot(rest_run.log.times[after], 1e3 * distance, "C0-", lw=1, label="rest")
        ax.axhline(1e3 * bound, color="r", ls="--", lw=1, label=f"bound {1e3 * bound:g} mm")
        ax.set(xlabel="t (s)", ylabel="mm", ylim=(0, 1.35e3 * bound))
        ax.set_title(
            "the tip's distance from the path's end\n"
            f"largest {1e3 * rest['max_tip_excursion_m']:.1f} mm (hold: "
            f"{hold_run.hold['max_tip_excursion_m']:.0e} m)",
            fontsize=9,
        )
        ax.legend(fontsize=7, loc="upper right", ncol=2, framealpha=0.9)
        ax = row[2]
        for run, color, name in ((hold_run, "0.6", "hold"), (rest_run, "C0", "rest")):
            after = run.log.times > t_f
            peak = np.abs(run.log.actuation[after]).max(axis=1)
            ax.plot(run.log.times[after], peak, color=color, lw=0.9, label=name)
        ax.set(xlabel="t (s)", ylabel="N m")
        ax.set_title(
            "the largest torque: peak "
            f"{rest['peak_abs_torque_Nm']:.0f} N m (rest), "
            f"{hold_run.hold['peak_abs_torque_Nm']:.0f} N m (hold)",
            fontsize=9,
        )
        low, high = ax.get_ylim()
        ax.set_ylim(0, high * 1.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2, framealpha=0.9)
        for a in row:
            a.grid(True, alpha=0.3)
    figure.suptitle(plain_text(title))
    return figure


check_arguments(globals())
