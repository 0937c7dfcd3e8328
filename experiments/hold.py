"""After the path: the tip held at its end while the internal dynamics go on (Figs. 7-10)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from freeswing.diagrams.scenario import shipped_scenario
from freeswing.runner import run

HOLD_SECONDS = 20.0
FIGURES = (7, 8, 9, 10)


@dataclass(frozen=True)
class HoldStudy:
    """Each paper run followed by a hold.

    Attributes:
        runs: label ("Fig. 9 (line, vertical)") -> Run.
        summary: hold_seconds, and per scenario its outcome and ``hold`` numbers.
        arrays: per scenario its log (t, q, v, actuation).
    """

    runs: dict
    summary: dict
    arrays: dict


def hold_after_paths(hold_seconds: float = HOLD_SECONDS, figures=FIGURES) -> HoldStudy:
    """The shipped scenarios of ``figures``, each with ``hold_seconds`` of hold after the path."""
    runs, summary, arrays = {}, {"hold_seconds": hold_seconds, "runs": {}}, {}
    for number in figures:
        base = shipped_scenario(f"figure{number}")
        scenario = dataclasses.replace(base, name=f"{base.name}_hold", hold_time=hold_seconds)
        result = run(scenario)
        label = f"Fig. {number} ({result.summary['path']}, {result.summary['plane']})"
        runs[label] = result
        summary["runs"][scenario.name] = {"outcome": result.outcome, **result.summary["hold"]}
        arrays[f"{scenario.name}_t"] = result.log.times
        arrays[f"{scenario.name}_q"] = result.log.q
        arrays[f"{scenario.name}_v"] = result.log.v
        arrays[f"{scenario.name}_actuation"] = result.log.actuation
    return HoldStudy(runs, summary, arrays)
