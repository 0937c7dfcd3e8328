"""Semi-singular and nonsingular regions in Cartesian space (Section 4, step 2).

A Cartesian point is *semi-singular* when some configuration reaching it is
singular, *nonsingular* when every configuration reaching it is nonsingular.
When the measure does not depend on a base joint whose axis is normal to the
controlled plane (a planar arm, see ``singularity``), turning that joint
turns the whole singular set rigidly about the base, so both regions are
unions of annuli about the base: they are reported as intervals of the
distance r of the end-effector from the base axis.

Every singular cell of the joint-space map (see ``SingularityMap``) marks the
whole range of tip radii over the cell as semi-singular: the range over its
corners, widened on both sides by ``radius_padding`` = sum_k (step_k / 2)
max |J_task[:, k]|, a bound on how far the tip moves from the nearest corner
inside a cell. So a configuration anywhere in a singular cell lies in the
semi-singular set, and the nonsingular set (the workspace minus that union)
only holds radii all of whose configurations lie in nonsingular cells. What
no grid can promise: a singular set that enters and leaves a cell through
the same edge, with no corner below eps, is not seen.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant

from freeswing.analysis.singularity import (
    DEFAULT_RESOLUTION_DEG,
    MaxSamples,
    SingularityMap,
    cell_reduce,
    check_eps,
    check_resolution,
    singularity_map,
)
from freeswing.diagrams.arm import GRAVITY, ArmParameters, make_arm_plant
from freeswing.systems.arguments import (
    Array,
    NonNegative,
    Of,
    Positive,
    Range,
    check_arguments,
    check_fields,
    check_vector,
    result_record,
    shown,
)
from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    EndEffector,
    FreeswingError,
    calc_decoupling_terms,
    check_number,
)
from freeswing.systems.trajectories import MAX_PATH_COORDINATE_M

NONSINGULAR, SEMI_SINGULAR, UNREACHABLE = 0, 1, 2


@result_record("freeswing.analysis.cartesian_regions()")
class RegionMap:
    """Cartesian regions of an arm whose measure is invariant about its base.

    Attributes:
        singularity_map: the joint-space map the regions come from.
        plane_axes: the two world coordinates of the plane (the controlled
            axes), e.g. (0, 1) for x-y.
        center: the base axis' point in that plane (m), the centre of the
            annuli.
        workspace_radius: (r_min, r_max) reachable distances from the base.
        workspace_method: how the workspace was obtained, one sentence.
        semi_singular: disjoint, sorted [r_lo, r_hi] intervals (m).
        nonsingular: disjoint, sorted [r_lo, r_hi] intervals (m).
        radius_padding: the widening of each singular cell's radius range (m).
        params: the arm's parameters when built by ``region_map_for_arm``.
    """

    singularity_map: SingularityMap = dataclasses.field(repr=False)
    plane_axes: tuple[int, int]
    center: np.ndarray
    workspace_radius: tuple[float, float]
    workspace_method: str
    semi_singular: tuple[tuple[float, float], ...]
    nonsingular: tuple[tuple[float, float], ...]
    radius_padding: float
    params: ArmParameters | None = None

    def __post_init__(self):
        check_fields(self)
        if not isinstance(self.singularity_map, SingularityMap):
            raise FreeswingError(
                f"RegionMap(): singularity_map must be a SingularityMap, got "
                f"{shown(self.singularity_map)}"
            )
        if not all(a in (0, 1, 2) for a in self.plane_axes) or len(set(self.plane_axes)) != 2:
            raise FreeswingError(
                f"RegionMap(): plane_axes must be two distinct world axes among 0, 1, 2, got "
                f"{shown(self.plane_axes)}"
            )
        check_vector("RegionMap(): center", self.center, 2)
        reach = self.workspace_radius
        if not (0.0 <= reach[0] <= reach[1] < math.inf):
            raise FreeswingError(
                f"RegionMap(): workspace_radius must be finite distances (r_min, r_max) with "
                f"0 <= r_min <= r_max, got {shown(reach)}"
            )
        for name in ("semi_singular", "nonsingular"):
            intervals = getattr(self, name)
            _checked_intervals(name, intervals)
            for lo, hi in intervals:
                if lo < reach[0] or hi > reach[1]:
                    raise FreeswingError(
                        f"RegionMap(): {name} must lie within the workspace_radius "
                        f"{reach[0]:g}..{reach[1]:g} m, got ({lo!r}, {hi!r})"
                    )
        check_number("RegionMap(): radius_padding", self.radius_padding, nonnegative=True)
        if self.params is not None:
            _check_params_of_map(self.singularity_map, self.params)

    def classify_radius(self, radius: ArrayLike) -> np.ndarray:
        """NONSINGULAR, SEMI_SINGULAR or UNREACHABLE for each radius (>= 0, m)."""
        r = np.asarray(radius, dtype=float)
        if np.any(r < 0.0):
            raise FreeswingError(
                f"RegionMap.classify_radius(): radius must be distances >= 0 m, got {shown(radius)}"
            )
        out = np.full(r.shape, UNREACHABLE, dtype=int)
        reach_lo, reach_hi = self.workspace_radius
        out[(r >= reach_lo) & (r <= reach_hi)] = SEMI_SINGULAR
        for lo, hi in self.nonsingular:
            out[(r >= lo) & (r <= hi)] = NONSINGULAR
        return out

    def radius_of(self, points: Array("...", 2)) -> np.ndarray:
        """Distance of plane points (..., 2) from the base axis."""
        points = np.asarray(points, dtype=float)
        return np.linalg.norm(points - self.center, axis=-1)

    def nonsingular_interval_of(self, radius: NonNegative) -> tuple[float, float] | None:
        """The nonsingular interval holding ``radius``, or None."""
        for lo, hi in self.nonsingular:
            if lo <= radius <= hi:
                return (lo, hi)
        return None


def _checked_intervals(name: str, intervals) -> None:
    """A RegionMap's ``intervals``: (lo, hi) pairs of finite numbers, lo <= hi, sorted
    and disjoint (as ``merge_intervals`` returns them); else one sentence naming it."""
    previous = -np.inf
    for k, interval in enumerate(intervals):
        lo, hi = interval
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise FreeswingError(
                f"RegionMap(): {name} must hold intervals (lo, hi) of finite numbers with "
                f"lo <= hi, got {shown(interval)}"
            )
        if lo < previous:
            raise FreeswingError(
                f"RegionMap(): {name} must be sorted, disjoint intervals, got {shown(interval)} "
                f"(its interval {k}) after one ending at {previous!r}"
            )
        previous = hi


def merge_intervals(lo: np.ndarray, hi: np.ndarray) -> list[tuple[float, float]]:
    """The union of the closed intervals [lo_i, hi_i], as sorted disjoint intervals.

    ``lo`` and ``hi`` are as many finite numbers each (none: no interval), lo_i <= hi_i.
    """
    lo = check_vector("lo", np.ravel(lo) if isinstance(lo, np.ndarray) else lo)
    hi = check_vector("hi", np.ravel(hi) if isinstance(hi, np.ndarray) else hi)
    if hi.size != lo.size:
        raise FreeswingError(
            f"lo and hi must hold as many numbers (one interval each), got {lo.size} and {hi.size}"
        )
    if lo.size == 0:
        return []
    reversed_ = np.flatnonzero(lo > hi)
    if reversed_.size:
        k = int(reversed_[0])
        raise FreeswingError(
            f"interval {k} is reversed: lo must be <= hi, got lo = {float(lo[k])!r} > "
            f"hi = {float(hi[k])!r}"
        )
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    reach = np.maximum.accumulate(hi)
    starts = np.flatnonzero(np.concatenate([[True], lo[1:] > reach[:-1]]))
    ends = np.concatenate([starts[1:] - 1, [lo.size - 1]])
    return [(float(lo[s]), float(reach[e])) for s, e in zip(starts, ends, strict=True)]


def complement_intervals(
    outer: tuple[float, float], intervals: Sequence[tuple[float, float]]
) -> list[tuple[float, float]]:
    """[outer] minus the union of sorted disjoint ``intervals`` (closures kept).

    ``outer`` is (lo, hi) with lo <= hi; each interval is (lo, hi) with lo <= hi, in
    increasing order of lo (as ``merge_intervals`` returns them).
    """
    _check_interval("outer", outer)
    previous = -np.inf
    for k, interval in enumerate(intervals):
        _check_interval(f"intervals[{k}]", interval)
        if interval[0] < previous:
            raise FreeswingError(
                f"intervals must be sorted by their lower ends, got {interval!r} after one "
                f"starting at {previous!r}"
            )
        previous = interval[0]
    out = []
    cursor = outer[0]
    for lo, hi in intervals:
        if lo > cursor:
            out.append((cursor, min(lo, outer[1])))
        cursor = max(cursor, hi)
        if cursor >= outer[1]:
            break
    if cursor < outer[1]:
        out.append((cursor, outer[1]))
    return [(a, b) for a, b in out if b > a]


def _check_interval(name: str, interval) -> None:
    """An interval (lo, hi) of finite numbers with lo <= hi, or one sentence naming it."""
    lo, hi = interval
    if not lo <= hi:
        raise FreeswingError(f"{name} must be an interval (lo, hi) with lo <= hi, got {interval!r}")


def cartesian_regions(
    smap: SingularityMap,
    *,
    workspace_radius: tuple[NonNegative, NonNegative] | None = None,
    workspace_method: str | None = None,
    params: ArmParameters | None = None,
) -> RegionMap:
    """Semi-singular and nonsingular radius intervals from a joint-space map.

    Args:
        smap: a map of a plant with two controlled axes whose base joint was
            found invariant (normal to the controlled plane).
        workspace_radius: the reachable (r_min, r_max), 0 <= r_min <= r_max;
            by default the range of tip radii over the map's cells (corners
            +- radius_padding).
        workspace_method: a sentence on where a given ``workspace_radius``
            comes from (only with one: the default says its own).
        params: the arm's parameters, kept in the result.

    Raises:
        FreeswingError: when the regions are not annuli (no invariant base
            joint normal to a controlled plane).
    """
    if len(smap.axes) != 2 or len(smap.invariant_joints) != 1:
        raise FreeswingError(
            "Cartesian regions are annuli only for a planar task (two controlled axes) "
            "whose measure does not depend on one base joint normal to that plane; "
            f"this map controls axes {smap.axes} and has "
            f"{len(smap.invariant_joints)} such joints"
        )
    if workspace_radius is not None:
        _check_interval("workspace_radius", workspace_radius)
    elif workspace_method is not None:
        raise FreeswingError(
            f"workspace_method says where a given workspace_radius comes from; got "
            f"{shown(workspace_method)} without a workspace_radius"
        )
    if workspace_method is not None and not workspace_method.strip():
        raise FreeswingError("workspace_method must be a sentence, got an empty one")
    base = smap.invariant_joints[0]
    axes = list(smap.axes)
    center = np.asarray(base.origin_W, dtype=float)[axes]
    center.flags.writeable = False
    radius = np.linalg.norm(smap.p_WE[..., axes] - center, axis=-1)
    periodic = [j.periodic for j in smap.joints]
    steps = np.array([j.step for j in smap.joints])
    padding = float(0.5 * np.sum(steps * smap.task_speed_bound))
    cell_lo = cell_reduce(radius, periodic, np.minimum) - padding
    cell_hi = cell_reduce(radius, periodic, np.maximum) + padding
    sampled = (max(0.0, float(cell_lo.min())), float(cell_hi.max()))
    if workspace_radius is None:
        workspace_radius = sampled
        workspace_method = "range of the tip radius over the map's cells, widened by the padding"
    elif workspace_radius[0] < sampled[0] - 1e-9 or workspace_radius[1] > sampled[1] + 1e-9:
        # A reach wider than the map's cells would call points nonsingular that no
        # configuration the map sampled reaches (beyond the arm's reach, say).
        raise FreeswingError(
            f"cartesian_regions(): workspace_radius {shown(tuple(workspace_radius))} m must lie "
            f"within the tip radii the map reaches, {sampled[0]:.6g}..{sampled[1]:.6g} m (its "
            "cells, widened by the padding)"
        )
    reach_lo, reach_hi = (float(x) for x in workspace_radius)
    singular = smap.singular_cells
    merged = merge_intervals(cell_lo[singular], cell_hi[singular])
    semi = [
        (max(lo, reach_lo), min(hi, reach_hi))
        for lo, hi in merged
        if hi >= reach_lo and lo <= reach_hi
    ]
    nonsingular = complement_intervals((reach_lo, reach_hi), semi)
    return RegionMap._make(
        singularity_map=smap,
        plane_axes=(axes[0], axes[1]),
        center=center,
        workspace_radius=(reach_lo, reach_hi),
        workspace_method=workspace_method or "given",
        semi_singular=tuple(semi),
        nonsingular=tuple(nonsingular),
        radius_padding=padding,
        params=params,
    )


def planar_chain_workspace(lengths: ArrayLike) -> tuple[float, float]:
    """Exact reachable radii of a planar revolute chain without joint limits.

    r_max = sum L, r_min = max(0, 2 max L - sum L); ``lengths`` are one or more
    positive numbers (m), each at most 1e6 m.
    """
    try:
        one_axis = np.ndim(lengths) == 1 and np.size(lengths) > 0
    except ValueError:  # a ragged list
        one_axis = False
    if isinstance(lengths, str | bytes) or not one_axis:
        raise FreeswingError(f"lengths must be the links' lengths (m), got {shown(lengths)}")
    if isinstance(lengths, np.ndarray):
        lengths = lengths.tolist()
    lengths = np.array([check_number("a link's length", x, positive=True) for x in lengths])
    if lengths.max() > MAX_PATH_COORDINATE_M:
        raise FreeswingError(
            f"a link's length must be at most {MAX_PATH_COORDINATE_M:g} m (a path's reach), "
            f"got {float(lengths.max())!r}"
        )
    total = float(lengths.sum())
    return (max(0.0, 2.0 * float(lengths.max()) - total), total)


def _normalized(params: ArmParameters) -> ArmParameters:
    # D = J M^-1 B involves neither gravity nor damping nor the plane.
    return dataclasses.replace(params, plane="horizontal", damping=0.0, gravity=GRAVITY)


# The most maps a RegionCache keeps (each may hold up to DEFAULT_MAX_SAMPLES samples).
MAX_KEPT = 1000


class RegionCache:
    """Region maps already computed, per (arm, resolution, eps); an explicit object.

    Pass one to ``region_map_for_arm`` (or ``freeswing.analysis.certify``) to
    share maps between calls, e.g. across the figures of ``freeswing
    reproduce``; nothing is cached between calls without one.
    """

    def __init__(self, kept: Annotated[int, Range(1, MAX_KEPT)] = 32):
        self._maps: dict = {}
        self._kept = int(kept)

    def get(self, key: collections.abc.Hashable, compute: Callable):
        """The value kept under ``key``, else ``compute()``'s (then kept, the oldest
        dropped beyond ``kept``)."""
        if key not in self._maps:
            if len(self._maps) >= self._kept:
                self._maps.pop(next(iter(self._maps)))  # the oldest
            self._maps[key] = compute()
        return self._maps[key]


def _check_params_of_map(smap: SingularityMap, params: ArmParameters) -> None:
    """``params`` is the arm ``smap`` maps: its measure, recomputed from the parameters at
    the grid's first, middle and last samples, is the map's (the plane, gravity and
    damping do not enter D, so arms differing only in those share a map)."""
    from freeswing.diagrams.arm import make_arm_plant

    plant, arm = make_arm_plant(params)
    if plant.num_positions() != smap.q_nominal.size:
        raise FreeswingError(
            f"RegionMap(): params are of an arm of {plant.num_positions()} joints, the map's "
            f"has {smap.q_nominal.size}"
        )
    shape = tuple(len(joint.values) for joint in smap.joints)
    context = plant.CreateDefaultContext()
    for index in {
        tuple(0 for _ in shape),
        tuple(n // 2 for n in shape),
        tuple(n - 1 for n in shape),
    }:
        plant.SetPositions(context, smap.sample_q(index))
        measure = calc_decoupling_terms(plant, context, arm.end_effector).measure
        if not math.isclose(measure, float(smap.measure[index]), rel_tol=1e-6, abs_tol=1e-12):
            raise FreeswingError(
                f"RegionMap(): params {params} are not the arm of the singularity map: at "
                f"q = {shown(smap.sample_q(index))} its det(D D^T) is {measure:.6g}, the map's "
                f"{float(smap.measure[index]):.6g}"
            )


def region_map_for_arm(
    params: ArmParameters,
    *,
    resolution_deg: float = DEFAULT_RESOLUTION_DEG,
    eps: Positive = DEFAULT_SINGULARITY_THRESHOLD,
    progress: Callable | None = None,
    cache: RegionCache | None = None,
) -> RegionMap:
    """The Cartesian regions of a planar thin-rod arm.

    The plane, gravity and joint damping do not enter D, so arms that differ
    only in those share one map (in a ``cache``). The workspace is the exact
    one of a planar revolute chain (``planar_chain_workspace``).

    Args:
        params: the arm.
        resolution_deg: spacing of the joint-space samples (deg).
        eps: the threshold of |det(D D^T)| <= eps.
        progress: passed to ``singularity_map`` when the map is computed
            (not when it comes from the cache).
        cache: a RegionCache to look the map up in and keep it.

    Raises:
        FreeswingError: on a bad resolution or eps, an arm without a passive
            joint, or r < m.
    """
    if not isinstance(params, ArmParameters):
        raise FreeswingError(f"expected ArmParameters, got {type(params).__name__}")
    key = (_normalized(params), check_resolution(resolution_deg), check_eps(eps))
    if cache is None:
        return _compute_region_map(*key, progress=progress)
    return cache.get(key, lambda: _compute_region_map(*key, progress=progress))


def region_map_for_plant(
    plant: MultibodyPlant,
    end_effector: Annotated[EndEffector, Of("plant")],
    *,
    resolution_deg: float = DEFAULT_RESOLUTION_DEG,
    eps: Positive = DEFAULT_SINGULARITY_THRESHOLD,
    progress: Callable | None = None,
    max_samples: MaxSamples | None = None,
) -> RegionMap:
    """The Cartesian regions of any planar-task plant (e.g. a URDF arm).

    The plant's base joint must leave the measure invariant (a revolute
    joint on the world, or on a body welded to it, with its axis normal to
    the two controlled axes); the workspace is the range of tip radii over
    the map's cells.
    """
    kwargs = {} if max_samples is None else {"max_samples": max_samples}
    smap = singularity_map(
        plant, end_effector, resolution_deg=resolution_deg, eps=eps, progress=progress, **kwargs
    )
    return cartesian_regions(smap)


def _compute_region_map(
    params: ArmParameters, resolution_deg: float, eps: float, progress=None
) -> RegionMap:
    if not params.passive:
        raise FreeswingError(
            f"the arm has no passive joint (passive = {params.passive!r}); the "
            "dynamic singularities are those of an underactuated arm"
        )
    plant, arm = make_arm_plant(params)
    smap = singularity_map(
        plant, arm.end_effector, resolution_deg=resolution_deg, eps=eps, progress=progress
    )
    return cartesian_regions(
        smap,
        workspace_radius=planar_chain_workspace(params.lengths),
        workspace_method="exact for a planar revolute chain: r_max = sum L, "
        "r_min = max(0, 2 max L - sum L)",
        params=params,
    )


check_arguments(globals())
