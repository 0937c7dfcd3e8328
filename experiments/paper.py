"""The paper's figures: which arm, path and plane each one shows, and its caption."""

from __future__ import annotations

import dataclasses
from typing import Literal

from freeswing.diagrams.arm import CASES
from freeswing.diagrams.scenario import CirclePath, LinePath, PlanarArmModel, Scenario
from freeswing.systems.arguments import check_arguments

# The region figures: (figure number, table, passive joint).
REGION_FIGURES = [(2, "I", 3), (3, "II", 3), (4, "III", 3), (5, "I", 2), (6, "I", 1)]
REGION_CAPTIONS = {
    number: (
        "Semi-singular regions and nonsingular regions "
        f"(Case {next(c for c, j in CASES.items() if j == passive)} and Table {table})."
    )
    for number, table, passive in REGION_FIGURES
}

# The tracking figures: (path, plane) -> (figure number, caption).
TRACKING_FIGURES = {
    ("line", "horizontal"): (
        7,
        "Dynamic control results when G(q) = 0 and the desired trajectory is the "
        "straight line motion.",
    ),
    ("circle", "horizontal"): (
        8,
        "Dynamic control results when G(q) = 0 and the desired trajectory is the circular motion.",
    ),
    ("line", "vertical"): (
        9,
        "Dynamic control results when G(q) != 0 and the desired trajectory is the "
        "straight line motion.",
    ),
    ("circle", "vertical"): (
        10,
        "Dynamic control results when G(q) != 0 and the desired trajectory is the circular motion.",
    ),
}

# The tracking figures in pairs that share one torque axis: the same path in the
# horizontal and the vertical plane.
TORQUE_PAIRS = {7: 9, 9: 7, 8: 10, 10: 8}


def paper_scenario(
    path: Literal["line", "circle"], plane: Literal["horizontal", "vertical"]
) -> Scenario:
    """The scenario of one of the paper's Figures 7-10."""
    number, _ = TRACKING_FIGURES[(path, plane)]
    return Scenario(
        name=f"figure{number}",
        model=PlanarArmModel(plane=plane),
        path=(LinePath() if path == "line" else CirclePath()),
    )


def same_run(a: Scenario, b: Scenario) -> bool:
    """Equal but for the name."""
    return dataclasses.replace(a, name="-") == dataclasses.replace(b, name="-")


def paper_figure_number(scenario: Scenario) -> int | None:
    """The number of the paper's Figure 7-10 that ``scenario`` is, else None."""
    for (path, plane), (number, _) in TRACKING_FIGURES.items():
        if same_run(scenario, paper_scenario(path, plane)):
            return number
    return None


def scenario_title(scenario: Scenario) -> str:
    """The paper's caption for its own scenarios, else the scenario's name."""
    for (path, plane), (number, caption) in TRACKING_FIGURES.items():
        if same_run(scenario, paper_scenario(path, plane)):
            return f"Fig. {number}. {caption}"
    return scenario.name


check_arguments(globals())
