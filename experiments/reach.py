"""Theorem 1's reach: the largest initial tip error from which the approach stays inside
the nonsingular region and converges, on the paper's four scenarios.

With D nonsingular the error obeys e'' + Kv e' + Kp e = 0 exactly (Theorem 1);
with Kv = 2 sqrt(Kp) and e'(0) = 0 it is e(t) = s(t) e0,
s(t) = (1 + w t) e^(-w t), w = sqrt(Kp): it shrinks along e0 without
overshoot. The tip is then at p_d(t) + s(t) e0, so the approach stays in the
nonsingular disc |p| <= R (Figure 2's certified interval) exactly when
|p_d(t) + s(t) e0| <= R for all t: per direction of e0, a largest |e0|, the
reach. Each predicted reach is checked by simulation just inside it (the run
completes, its tip stays in the disc, the error vanishes) and beyond it (the
tip leaves the certified region: what then happens is measured, not assumed).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike

from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.experiments.error_dynamics import check_times
from freeswing.experiments.regions import paper_region_study
from freeswing.runner import run
from freeswing.systems.arguments import (
    Positive,
    Range,
    check_arguments,
    check_count,
    check_number,
    shown,
)
from freeswing.systems.dynamics import FreeswingError

FIGURES = (7, 8, 9, 10)
DIRECTIONS = 8
# The most directions a study takes (two runs each, per figure): one a degree.
MAX_DIRECTIONS = 360
# The simulated starts: just inside the predicted reach, and beyond it.
INSIDE, BEYOND = 0.97, 1.25
CONVERGED_M = 1e-4


def approach_factor(times: ArrayLike, kp: Positive) -> np.ndarray:
    """s(t) = (1 + w t) e^(-w t), w = sqrt(Kp): the error's shrinking factor (Theorem 1), at
    ``times`` (s, 0..1e9: the error's clock starts at 0)."""
    times = check_times("approach_factor", times)
    kp = check_number("approach_factor(): kp", kp, positive=True)
    w = np.sqrt(kp)
    return (1.0 + w * times) * np.exp(-w * times)


# The largest disc radius (m) a reach is computed for.
MAX_RADIUS_M = 1e6


def predicted_reach(
    path_points: ArrayLike,
    factor: ArrayLike,
    direction: ArrayLike,
    radius: Annotated[float, Range(0.0, MAX_RADIUS_M, low_open=True)],
) -> float:
    """The largest |e0| along ``direction`` with |p_d(t) + s(t) e0| <= radius for all t:
    ``path_points`` (N, m) the path, inside the disc; ``factor`` (N,) s(t), not all 0;
    ``direction`` (m,) any nonzero vector (its length does not matter)."""
    path_points = np.asarray(path_points, dtype=float)
    factor = np.asarray(factor, dtype=float)
    direction = np.asarray(direction, dtype=float)
    if (
        path_points.ndim != 2
        or not len(path_points)
        or factor.shape != path_points.shape[:1]
        or direction.shape != path_points.shape[1:]
    ):
        raise FreeswingError(
            "predicted_reach(): path_points must be (N, m), factor (N,) and direction (m,), "
            f"got shapes {path_points.shape}, {factor.shape} and {direction.shape}"
        )
    radius = check_number("predicted_reach(): radius", radius, positive=True)
    length = float(np.linalg.norm(direction))
    if not length > 0.0:
        raise FreeswingError(
            "predicted_reach(): direction must be a nonzero vector, got "
            f"{shown(direction.tolist())}"
        )
    direction = direction / length
    farthest = float(np.linalg.norm(path_points, axis=1).max())
    if not farthest <= radius:
        raise FreeswingError(
            f"predicted_reach(): path_points must lie in the disc of radius {radius:g}, got a "
            f"point {farthest:.6g} from its center"
        )
    largest = float(np.abs(factor).max())
    if not largest > 0.0:
        raise FreeswingError(
            "predicted_reach(): factor must not be all 0 (s(t) = 1 at the start), got "
            f"{shown(factor.tolist())}"
        )

    def inside(scale):
        tips = path_points + scale * factor[:, None] * direction[None, :]
        return np.linalg.norm(tips, axis=1).max() <= radius

    lo, hi = 0.0, 2.0 * radius + float(np.linalg.norm(path_points[0]))
    if inside(hi):  # s(t) below 1 throughout: past the largest |s| e0 the tip leaves
        hi = 2.0 * (radius + farthest) / largest
        if not np.isfinite(hi):
            raise FreeswingError(
                f"predicted_reach(): factor's largest value {largest:g} is too small for a "
                "reach (s(0) = 1)"
            )
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if inside(mid):
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class ReachStudy:
    """Per scenario: the predicted reach per direction, and the simulated starts.

    Attributes:
        radius: the nonsingular disc's radius (m).
        rows: one dict per simulated start (figure, direction_deg, factor,
            error_m, outcome, final_error_m, max_tip_radius_m, ...).
        summary: per figure the reach per direction and its smallest and
            largest value, and the simulated outcomes.
        tips: (figure, direction_deg, factor) -> (N, 2) simulated tip path.
        paths: figure -> (N, 2) desired path.
        scenarios: figure -> the base scenario.
    """

    radius: Positive
    rows: list
    summary: dict
    tips: dict
    paths: dict
    scenarios: dict

    def table(self) -> dict:
        """The simulated starts as columns (the folder's data.csv)."""
        keys = ("figure", "direction_deg", "factor", "error_m", "predicted_reach_m")
        numbers = ("final_error_m", "max_error_m", "max_tip_radius_m", "max_abs_torque_Nm")
        columns = {k: [r[k] for r in self.rows] for k in keys + numbers}
        columns["completed"] = [float(r["outcome"] == "completed") for r in self.rows]
        columns["converged"] = [float(r["converged"]) for r in self.rows]
        return {k: np.asarray(v, dtype=float) for k, v in columns.items()}


def reach_study(
    figures: Sequence[int] = FIGURES,
    directions: Annotated[int, Range(1, MAX_DIRECTIONS)] = DIRECTIONS,
    cache: RegionCache | None = None,
) -> ReachStudy:
    """The paper's scenarios (``figures``, of 7-10, each once) from initial errors around
    Theorem 1's predicted reach, in ``directions`` directions (1-360)."""
    if not figures or any(number not in FIGURES for number in figures):
        raise FreeswingError(
            f"reach_study(): figures must be some of {', '.join(map(str, FIGURES))}, "
            f"got {shown(figures)}"
        )
    if len(set(figures)) != len(figures):
        raise FreeswingError(
            f"reach_study(): figures must name each figure once, got {shown(figures)}"
        )
    directions = check_count("reach_study(): directions", directions, minimum=1)
    if directions > MAX_DIRECTIONS:
        raise FreeswingError(
            f"reach_study(): directions must be at most {MAX_DIRECTIONS}, got {directions}"
        )
    regions = paper_region_study(2, cache=cache).summary["nonsingular_radius_intervals"]
    if not regions or regions[0][0] != 0.0:
        raise FreeswingError("the reach study needs a nonsingular disc about the base")
    radius = float(regions[0][1])
    angles = np.arange(directions) * 360.0 / directions
    rows, tips, paths, scenarios = [], {}, {}, {}
    summary = {"nonsingular_radius_m": radius, "figures": {}}
    for number in figures:
        base = shipped_scenario(f"figure{number}")
        scenarios[number] = base
        source = make_source(base.path)
        times = np.linspace(0.0, source.t_final, 5001)
        points = source.sample(times)[0]
        paths[number] = points
        factor = approach_factor(times, base.controller.kp[0])
        reach = {}
        for angle in angles:
            direction = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
            reach[angle] = predicted_reach(points, factor, direction, radius)
            for scale in (INSIDE, BEYOND):
                offset = scale * reach[angle] * direction
                scenario = dataclasses.replace(
                    base,
                    name=f"figure{number}_e{angle:g}_x{scale:g}",
                    initial=dataclasses.replace(base.initial, tip_offset=offset.tolist()),
                    certify="skip",
                )
                row = {
                    "figure": number,
                    "direction_deg": float(angle),
                    "factor": scale,
                    "error_m": float(np.linalg.norm(offset)),
                    "predicted_reach_m": reach[angle],
                }
                try:
                    result = run(scenario)
                except FreeswingError as error:  # no configuration reaches the start
                    row.update(
                        outcome="refused",
                        message=str(error),
                        final_error_m=np.nan,
                        max_error_m=np.nan,
                        max_tip_radius_m=np.nan,
                        max_abs_torque_Nm=np.nan,
                        converged=False,
                    )
                    rows.append(row)
                    continue
                s = result.summary
                row.update(
                    outcome=result.outcome,
                    message=result.message,
                    final_error_m=s["final_tracking_error_m"],
                    max_error_m=s["max_tracking_error_m"],
                    max_tip_radius_m=float(np.linalg.norm(result.tip, axis=1).max()),
                    max_abs_torque_Nm=s["max_abs_torque_Nm"],
                    converged=bool(
                        result.outcome in ("completed", "tracking_lost")
                        and s["final_tracking_error_m"] < CONVERGED_M
                    ),
                )
                rows.append(row)
                tips[(number, float(angle), scale)] = result.tip
        values = list(reach.values())
        mine = [r for r in rows if r["figure"] == number]
        summary["figures"][f"figure{number}"] = {
            "start_point_m": points[0].tolist(),
            "reach_by_direction_m": {f"{a:g}": v for a, v in reach.items()},
            "smallest_reach_m": min(values),
            "largest_reach_m": max(values),
            "inside_all_converged_in_disc": all(
                r["converged"] and r["max_tip_radius_m"] <= radius
                for r in mine
                if r["factor"] == INSIDE
            ),
            "beyond_converged": sum(r["converged"] for r in mine if r["factor"] == BEYOND),
            "beyond_outcomes": {
                o: sum(r["outcome"] == o for r in mine if r["factor"] == BEYOND)
                for o in sorted({r["outcome"] for r in mine})
            },
            "beyond_max_torque_Nm": max(
                (r["max_abs_torque_Nm"] for r in mine if r["factor"] == BEYOND),
                default=None,
            ),
        }
    summary["directions"] = int(directions)
    summary["inside_factor"], summary["beyond_factor"] = INSIDE, BEYOND
    return ReachStudy(radius, rows, summary, tips, paths, scenarios)


check_arguments(globals())
