"""After the path (Figs. 7-10): the tip held while the internal dynamics go on, or the
passive link brought to rest first (``hold: rest``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np

from freeswing.diagrams.scenario import Scenario, shipped_scenario, with_value
from freeswing.runner import Run, data_columns, run
from freeswing.systems.arguments import (
    PositiveCount,
    Range,
    check_arguments,
    check_count,
    check_number,
    shown,
)
from freeswing.systems.dynamics import FreeswingError

HOLD_SECONDS = 20.0
# The longest hold a study simulates (s): ten minutes of an arm swinging is ample.
MAX_HOLD_SECONDS = 600.0
HoldSeconds = Annotated[float, Range(0.0, MAX_HOLD_SECONDS, low_open=True)]
FIGURES = (7, 8, 9, 10)
MODES = ("hold", "rest")


@dataclass(frozen=True)
class HoldStudy:
    """Each paper run followed by a hold (or a rest phase).

    Attributes:
        mode: "hold" or "rest".
        runs: label ("Fig. 9 (line, vertical)") -> Run.
        summary: hold_seconds, mode, and per scenario its outcome and ``hold`` numbers.
        scenarios: scenario name -> the Scenario run.
    """

    mode: str
    runs: dict
    summary: dict
    scenarios: dict

    @property
    def tables(self) -> dict:
        """Scenario name -> the logged columns of its run (the folder's data.csv)."""
        return {run.scenario.name: hold_columns(run) for run in self.runs.values()}


# The folder's data.csv keeps every other logged sample (20 ms): the figure's resolution.
TABLE_STRIDE = 2
_TABLE_PREFIXES = ("t_", "q_", "v_", "tau_", "tip_", "tracking_error", "link_")


def hold_columns(result: Run, stride: PositiveCount = TABLE_STRIDE) -> dict:
    """A run's logged columns (time, joints, torques, tip, error), with the passive link's
    absolute angle and rate after the path, every ``stride``-th sample."""
    stride = check_count("hold_columns(): stride", stride, minimum=1)
    columns = data_columns(result)
    hold = result.hold
    if "link_angle_rad" in hold:
        n = len(result.log.times) - len(hold["times"])
        columns["link_angle_rad"] = np.r_[np.full(n, np.nan), hold["link_angle_rad"]]
        columns["link_rate_rad_per_s"] = np.r_[np.full(n, np.nan), hold["link_rate_rad_per_s"]]
    return {
        name: np.asarray(values)[::stride]
        for name, values in columns.items()
        if name.startswith(_TABLE_PREFIXES)
    }


def _check_hold(who: str, number: int, hold_seconds: float) -> None:
    if number not in FIGURES:
        raise FreeswingError(
            f"{who}(): the figure must be one of {', '.join(map(str, FIGURES))}, got {number!r}"
        )
    check_number(f"{who}(): hold_seconds", hold_seconds, positive=True)


def hold_scenario(
    number: int, hold_seconds: HoldSeconds = HOLD_SECONDS, mode: Literal["hold", "rest"] = "hold"
) -> Scenario:
    """Figure ``number``'s shipped scenario with ``hold_seconds`` of ``mode`` after the path."""
    _check_hold("hold_scenario", number, hold_seconds)
    base = shipped_scenario(f"figure{number}")
    scenario = dataclasses.replace(base, name=f"{base.name}_{mode}", hold_time=hold_seconds)
    return with_value(scenario, "hold.mode", mode)


def hold_after_paths(
    hold_seconds: HoldSeconds = HOLD_SECONDS,
    figures: Sequence[int] = FIGURES,
    mode: Literal["hold", "rest"] = "hold",
) -> HoldStudy:
    """The shipped scenarios of ``figures`` (each once), each with ``hold_seconds`` of
    ``mode`` after it."""
    if not figures:
        raise FreeswingError("hold_after_paths(): figures must hold at least one figure, got []")
    if len(set(figures)) != len(figures):
        raise FreeswingError(
            f"hold_after_paths(): figures must name each figure once, got {shown(figures)}"
        )
    for number in figures:
        _check_hold("hold_after_paths", number, hold_seconds)
    runs, scenarios = {}, {}
    summary = {"hold_seconds": hold_seconds, "mode": mode, "runs": {}}
    for number in figures:
        scenario = hold_scenario(number, hold_seconds, mode)
        result = run(scenario)
        label = f"Fig. {number} ({result.summary['path']}, {result.summary['plane']})"
        runs[label] = result
        scenarios[scenario.name] = scenario
        summary["runs"][scenario.name] = {"outcome": result.outcome, **result.summary["hold"]}
    return HoldStudy(mode, runs, summary, scenarios)


check_arguments(globals())
