"""The paper's region figures (2-6) as data: a region map, its certified paths, its summary.

``region_study`` computes what a region figure shows for any planar arm: the
singularity map, the Cartesian regions and (when asked) the paper's line and
circle certified against them; ``paper_region_study`` does it for one of the
paper's Figures 2-6 (``paper.REGION_FIGURES``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from freeswing.analysis.certify import PathCertificate, certify_source
from freeswing.analysis.regions import RegionCache, RegionMap, region_map_for_arm
from freeswing.analysis.singularity import DEFAULT_RESOLUTION_DEG, check_eps, check_resolution
from freeswing.diagrams.arm import CASES, TABLES, ArmParameters, preset
from freeswing.experiments.paper import REGION_CAPTIONS, REGION_FIGURES
from freeswing.systems.arguments import (
    NonNegative,
    PositiveCount,
    check_arguments,
    check_number,
    shown,
)
from freeswing.systems.dynamics import DEFAULT_SINGULARITY_THRESHOLD, FreeswingError
from freeswing.systems.trajectories import paper_circle, paper_line

# The figure folder's data.csv samples the map every this many samples (4 deg at 0.5 deg).
MAP_TABLE_STRIDE = 8
# Figure 2 is the arm the paper plans its line and circle for.
FIGURES_WITH_PATHS = (2,)


@dataclass(frozen=True)
class RegionStudy:
    """What a region figure shows.

    Attributes:
        region_map: the singularity map and the Cartesian regions.
        title: the arm's name ("Case 1 and Table I", or its parameters).
        summary: the headline numbers (``summarize``), JSON-ready.
        certificates: name -> PathCertificate of the paper's paths (when asked).
        path_points: label -> (N, 2) points of those paths, for the figure.
    """

    region_map: RegionMap
    title: str
    summary: dict
    certificates: dict = field(default_factory=dict)
    path_points: dict = field(default_factory=dict)

    @property
    def arrays(self) -> dict:
        """The map and the regions as arrays (the figure folder's data.npz)."""
        return map_arrays(self.region_map)

    def table(self, stride: PositiveCount = MAP_TABLE_STRIDE) -> dict:
        """The joint-space map every ``stride``-th sample (4 deg at the default 0.5), as
        columns: the two sampled joints (deg), log10 det(D D^T) (the minimum over any
        further joints) and whether the sample's cell is singular (the figure folder's
        data.csv; the full map is in data.npz)."""
        smap = self.region_map.singularity_map
        joints = smap.joints[:2]
        measure, singular = smap.measure, smap.singular_cells
        extra = tuple(range(2, measure.ndim))
        if extra:
            measure, singular = measure.min(axis=extra), singular.any(axis=extra)
        measure, singular = measure[::stride, ::stride], singular[::stride, ::stride]
        a, b = (np.degrees(j.values[::stride]) for j in joints)
        grid_a, grid_b = np.meshgrid(a, b, indexing="ij")
        return {
            f"q_{joints[0].name}_deg": grid_a.ravel(),
            f"q_{joints[1].name}_deg": grid_b.ravel(),
            "log10_det_DDt": np.log10(np.maximum(measure, 1e-300)).ravel(),
            "singular_cell": singular.astype(float).ravel(),
        }


def arm_title(params: ArmParameters) -> str:
    """The paper's name of the arm ("Case 1 and Table I"), else its parameters."""
    for table, (lengths, masses) in TABLES.items():
        if params.lengths == lengths and params.masses == masses and len(params.passive) == 1:
            case = next((c for c, j in CASES.items() if j == params.passive[0]), None)
            if case is not None:
                return f"Case {case} and Table {table}"
    lengths = ", ".join(f"{x:g}" for x in params.lengths)
    masses = ", ".join(f"{x:g}" for x in params.masses)
    passive = ", ".join(str(j) for j in params.passive)
    return f"passive joint {passive}, L = ({lengths}) m, m = ({masses}) kg"


def intervals_text(intervals: Sequence[Sequence[float]], unit: str = "") -> str:
    """Radius intervals ``[[lo, hi], ...]`` (0 <= lo <= hi) as text: "[0.000, 0.531] m",
    or "none"."""
    for interval in intervals:
        if len(interval) != 2:
            raise FreeswingError(
                f"intervals_text(): each interval must be [low, high], got {shown(interval)}"
            )
        if not 0.0 <= interval[0] <= interval[1]:
            raise FreeswingError(
                f"intervals_text(): each interval must be radii [low, high] with 0 <= low <= "
                f"high, got {shown(interval)}"
            )
    if not intervals:
        return "none"
    return ", ".join(f"[{lo:.3f}, {hi:.3f}]" for lo, hi in intervals) + unit


def summarize(
    region_map: RegionMap,
    wall_seconds: NonNegative,
    certificates: dict[str, PathCertificate] | None = None,
) -> dict:
    """The headline numbers of a region map, JSON-ready (``certificates``: name ->
    PathCertificate)."""
    check_number("summarize(): wall_seconds", wall_seconds, nonnegative=True)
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
            "title": arm_title(params),
        }
    if certificates:
        summary["paths"] = {name: cert.to_dict() for name, cert in certificates.items()}
    return summary


def map_arrays(region_map: RegionMap) -> dict:
    """The map and the regions as arrays (a figure folder's data.npz)."""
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


def exact_case1_bands(params: ArmParameters | None) -> list[tuple[float, float]] | None:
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


def region_study(
    params: ArmParameters,
    *,
    title: str | None = None,
    resolution_deg: float = DEFAULT_RESOLUTION_DEG,
    eps: float = DEFAULT_SINGULARITY_THRESHOLD,
    paths: bool = False,
    progress: Callable | None = None,
    cache: RegionCache | None = None,
    extra: dict | None = None,
) -> RegionStudy:
    """The regions of a planar arm, and with ``paths`` the paper's line and circle certified.

    ``progress(done, total)`` is called as the map's rows are computed; ``extra``
    keys are added to the summary.
    """
    start = time.perf_counter()
    resolution_deg = check_resolution(resolution_deg)
    eps = check_eps(eps)
    region_map = region_map_for_arm(
        params, resolution_deg=resolution_deg, eps=eps, progress=progress, cache=cache
    )
    path_points, certificates = {}, {}
    if paths:
        for name, source in (("line", paper_line()), ("circle", paper_circle())):
            certificates[name] = certify_source(region_map, source)
            path_points[f"paper {name}"] = source.sample(np.linspace(0, source.t_final, 401))[0]
    summary = {"outcome": "completed"}
    summary.update(summarize(region_map, 0.0, certificates))
    summary.update(extra or {})
    summary["wall_seconds"] = time.perf_counter() - start
    return RegionStudy(
        region_map=region_map,
        title=arm_title(params) if title is None else title,
        summary=summary,
        certificates=certificates,
        path_points=path_points,
    )


def paper_region_study(
    number: int,
    *,
    resolution_deg: float = DEFAULT_RESOLUTION_DEG,
    eps: float = DEFAULT_SINGULARITY_THRESHOLD,
    paths: bool | None = None,
    progress: Callable | None = None,
    cache: RegionCache | None = None,
) -> RegionStudy:
    """The paper's Figure ``number`` (2-6); its line and circle are certified on Figure 2."""
    entry = next((f for f in REGION_FIGURES if f[0] == number), None)
    if entry is None:
        known = ", ".join(str(f[0]) for f in REGION_FIGURES)
        raise FreeswingError(f"unknown region figure {number!r}: the paper's are {known}")
    _, table, passive = entry
    return region_study(
        preset(table, passive=passive, plane="horizontal"),
        title=f"Case {next(c for c, j in CASES.items() if j == passive)} and Table {table}",
        resolution_deg=resolution_deg,
        eps=eps,
        paths=number in FIGURES_WITH_PATHS if paths is None else paths,
        progress=progress,
        cache=cache,
        extra={"figure": number, "caption": REGION_CAPTIONS[number]},
    )


check_arguments(globals())
