"""The passive-joint studies of the real arms: which joint may be the passive one, and why."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from freeswing.experiments.real_arms import PassiveJointStudy, PostureComparison
from freeswing.plots.tracking import MAX_ROWS, plain_text
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

OUTCOME_COLOURS = {
    "completed": "C2",
    "tracking_lost": "C4",
    "singularity": "C3",
    "limit": "C1",
    "stalled": "0.5",
    "integrator_failure": "0.3",
    "refused": "0.7",
}
# Where a bar of a quantity that was never measured (a refused start) sits on a log axis.
TINY = 1e-30
# A value's label on a white box, so that a reference line passing behind it leaves it legible.
ON_WHITE = {"facecolor": "w", "edgecolor": "none", "pad": 0.5}
# The most bars (candidate joints) the figure draws, over all its studies.
MAX_BARS = 128


def _label(joint: str, chosen: bool) -> str:
    name = joint.removeprefix("panda_").removesuffix("_joint")
    return f"{name} (chosen)" if chosen else name


def draw_passive_joint_studies(studies: dict[str, PassiveJointStudy], title: str) -> Figure:
    """One row per study (name -> ``PassiveJointStudy``), one bar per candidate joint:

    (a) how far along the path the run got, coloured by its outcome; (b) the smallest
    det(D D^T) over the run against the threshold eps, with its ratio to the start; (c)
    the largest |tau| / rating (1: at the rating). The chosen joint is marked.
    """
    empty = [name for name, study in studies.items() if not study.rows]
    if not studies or empty:
        raise FreeswingError(
            "draw_passive_joint_studies(): studies must hold at least one study, each of at "
            f"least one joint, got {len(studies)} studies"
            + (f" ({', '.join(map(repr, empty))} without a row)" if empty else "")
        )
    if len(studies) > MAX_ROWS or sum(len(s.rows) for s in studies.values()) > MAX_BARS:
        raise FreeswingError(
            f"draw_passive_joint_studies(): studies must hold at most {MAX_ROWS} studies (a row "
            f"each) of {MAX_BARS} joints in all, got {len(studies)} of "
            f"{sum(len(s.rows) for s in studies.values())}"
        )
    figure = Figure(figsize=(15, 2.2 + 0.55 * sum(len(s.rows) for s in studies.values())))
    heights = [len(s.rows) + 1.5 for s in studies.values()]
    grid = figure.add_gridspec(len(studies), 3, height_ratios=heights, hspace=0.55, wspace=0.12)
    for row, (name, study) in enumerate(studies.items()):
        rows = study.rows
        y = np.arange(len(rows))[::-1]
        labels = [_label(r["passive_joint"], r["passive_joint"] == study.chosen) for r in rows]
        colours = [OUTCOME_COLOURS.get(r["outcome"], "k") for r in rows]
        t_final = study.scenario.path.t_final

        ax = figure.add_subplot(grid[row, 0])
        reached = [(r["reached_s"] or 0.0) / t_final for r in rows]
        ax.barh(y, reached, color=colours, height=0.6)
        for k, r in enumerate(rows):
            ax.text(min(reached[k], 1.0) + 0.02, y[k], r["outcome"], va="center", fontsize=8)
        ax.set(xlim=(0, 1.55), xlabel=f"fraction of the path reached (of {t_final:g} s)")
        ax.set_yticks(y, labels)
        ax.set_title(f"{plain_text(name)}: (a) how far each run got, and how it ended", fontsize=10)

        ax = figure.add_subplot(grid[row, 1])
        smallest = [r["min_singularity_measure"] or TINY for r in rows]
        ax.barh(y, smallest, color=colours, height=0.6, log=True)
        eps = study.scenario.controller.singularity_threshold
        ax.axvline(eps, color="r", ls="--", lw=1, label=rf"$\epsilon$ = {eps:g}")
        ax.set_xlim(1e-32, 1e18)
        ax.set_yticks(y, [""] * len(rows))
        ax.set_xlabel(r"smallest $\det(DD^T)$ over the run")
        for k, r in enumerate(rows):
            if r["start_singularity_measure"] is not None and r["start_singularity_measure"] <= eps:
                text = "singular at the start"
            elif r["min_measure_to_start"] is not None:
                text = f"{r['min_measure_to_start']:.2g} of its start"
            else:
                continue
            if smallest[k] > 1e-12:  # a long bar: the text inside it
                ax.text(2e-31, y[k], text, va="center", fontsize=8, color="w")
            else:
                ax.text(
                    smallest[k] * 30,
                    y[k],
                    text,
                    va="center",
                    fontsize=8,
                    bbox={"facecolor": "w", "edgecolor": "none", "pad": 1},
                )
        ax.set_title(r"(b) the smallest $\det(DD^T)$ (and relative to the start)", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")

        ax = figure.add_subplot(grid[row, 2])
        torque = [r["max_torque_to_rating"] or TINY for r in rows]
        ax.barh(y, torque, color=colours, height=0.6, log=True)
        ax.axvline(1.0, color="k", ls="--", lw=1, label="the rating")
        ax.set_xlim(1e-2, 1e6)
        ax.set_yticks(y, [""] * len(rows))
        ax.set_xlabel(r"largest $|\tau|$ / rating")
        for k, value in enumerate(torque):
            if value > TINY:  # on white: the rating's line may pass behind it
                ax.text(value * 1.3, y[k], f"{value:.2g}", va="center", fontsize=8, bbox=ON_WHITE)
        ax.set_title(r"(c) the largest $|\tau|$ / rating over the run", fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
        for a in figure.axes[-3:]:
            a.grid(True, axis="x", alpha=0.3)
            for tick in a.get_yticklabels():
                if "(chosen)" in tick.get_text():
                    tick.set_fontweight("bold")
    figure.suptitle(plain_text(title), fontsize=11)
    return figure


# One panel per case, on a 2 x 2 grid.
POSTURE_PANELS = 4


def draw_posture_figure(comparison: PostureComparison, title: str) -> Figure:
    """Each joint's largest travel from the start, per case, under each law (grouped bars);
    each panel's title gives both laws' outcome and largest tip error (at most four cases)."""
    cases = list(comparison.summary)
    if not 1 <= len(cases) <= POSTURE_PANELS or not all(comparison.summary.values()):
        raise FreeswingError(
            f"draw_posture_figure(): comparison must have 1 to {POSTURE_PANELS} cases, each "
            f"under at least one law, got {len(cases)} cases"
        )
    figure = Figure(figsize=(15, 8.5), layout="constrained")
    axes = figure.subplots(2, 2, squeeze=False).flat
    for ax, case in zip(axes, cases, strict=False):
        laws = comparison.summary[case]
        names = next(iter(laws.values()))["joint_names"]
        x = np.arange(len(names))
        width = 0.8 / len(laws)
        lines = []
        for k, (law, entry) in enumerate(laws.items()):
            travel = entry["joint_max_travel_rad"]
            bars = ax.bar(x + (k - (len(laws) - 1) / 2) * width, travel, width, label=law)
            # On white: the 1 rad line may pass behind a label.
            ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1, bbox=ON_WHITE)
            ended = "" if entry["outcome"] == "completed" else f" [{entry['outcome']}]"
            lines.append(f"{law.split(' (')[0]}: max error {entry['max_tracking_error_m']:.1e} m")
            lines[-1] += ended
        ax.axhline(1.0, color="k", ls=":", lw=1)
        ax.set_xticks(x, [n.removesuffix("_joint") for n in names], fontsize=8)
        ax.set_ylabel("largest travel from the start (rad)")
        ax.set_title(f"{plain_text(case)}\n" + plain_text("; ".join(lines)), fontsize=9)
        top = max(max(e["joint_max_travel_rad"]) for e in laws.values())
        ax.set_ylim(0, 1.2 * max(top, 1.2))
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    figure.suptitle(plain_text(title), fontsize=11)
    return figure


check_arguments(globals())
