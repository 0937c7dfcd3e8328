"""Certification of desired paths against the nonsingular region (Section 4, step 3).

A desired end-effector path avoids the dynamic singularities for every
configuration the arm may be in when it lies inside the nonsingular region
of Cartesian space. ``certify_path`` checks a sampled path: every sample
and every straight segment between consecutive samples must stay inside one
nonsingular annulus (the distance of a segment from the base ranges from
its closest point to its farther end point).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

from freeswing.analysis.regions import (
    NONSINGULAR,
    SEMI_SINGULAR,
    RegionCache,
    RegionMap,
    region_map_for_arm,
    region_map_for_plant,
)
from freeswing.analysis.singularity import (
    DEFAULT_RESOLUTION_DEG,
    check_resolution,
    joints_to_sample,
)
from freeswing.diagrams.arm import ArmParameters
from freeswing.diagrams.initial import ik_configuration, rotation_array
from freeswing.diagrams.models import make_model_plant, task_positions
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import (
    MAX_DURATION_S,
    PlanarArmModel,
    Scenario,
    check_scenario_argument,
)
from freeswing.systems.arguments import (
    MAX_COUNT,
    Array,
    Of,
    Range,
    check_arguments,
    check_fields,
    check_vector,
    result_record,
    shown,
)
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
    calc_task_jacobian,
    check_assumption_1,
    check_count,
)
from freeswing.systems.trajectories import CartesianPathSource

DEFAULT_PATH_SAMPLES = 1001
# The most path samples a certificate takes (each is a point of the path and its radius).
MAX_PATH_SAMPLES = 1_000_000


@result_record("freeswing.analysis.certify_path()")
class PathCertificate:
    """Whether a desired path lies inside the nonsingular region.

    Attributes:
        certified: True when the whole path lies inside one nonsingular annulus.
        message: one sentence saying so, or naming the first offending point.
        radius_range: (min, max) distance of the path from the base (m).
        nonsingular_interval: the nonsingular [r_lo, r_hi] holding the path
            (None when not certified).
        first_violation_index: the sample at (or just before, for a
            violation between samples) which the path first leaves.
        first_violation_time: the time of the first offending point (s), or
            the sample index when no times were given.
        first_violation_point: the first offending point (2,) in the plane.
        first_violation_radius: its distance from the base (m).
        first_violation_region: "semi-singular" or "unreachable".
        first_violation_interval: the semi-singular band (or the workspace
            interval, when unreachable) the point lies against (m).
    """

    certified: bool
    message: str
    radius_range: tuple[float, float]
    nonsingular_interval: tuple[float, float] | None = None
    first_violation_index: int | None = None
    first_violation_time: float | None = None
    first_violation_point: np.ndarray | None = field(default=None, repr=False)
    first_violation_radius: float | None = None
    first_violation_region: str | None = None
    first_violation_interval: tuple[float, float] | None = None

    def __post_init__(self):
        check_fields(self)
        for name in ("radius_range", "nonsingular_interval", "first_violation_interval"):
            interval = getattr(self, name)
            if interval is not None and not 0.0 <= interval[0] <= interval[1]:
                raise FreeswingError(
                    f"PathCertificate(): {name} must be distances (lo, hi) with 0 <= lo <= hi, "
                    f"got {shown(interval)}"
                )
        index = self.first_violation_index
        if index is not None and index < 0:
            raise FreeswingError(
                f"PathCertificate(): first_violation_index must be a sample index >= 0, got "
                f"{index!r}"
            )
        region = self.first_violation_region
        if region not in (None, "semi-singular", "unreachable"):
            raise FreeswingError(
                f"PathCertificate(): first_violation_region must be 'semi-singular', "
                f"'unreachable' or None, got {shown(region)}"
            )
        point = self.first_violation_point
        if point is not None:
            check_vector("PathCertificate(): first_violation_point", point, 2)
        if self.first_violation_radius is not None and self.first_violation_radius < 0.0:
            raise FreeswingError(
                f"PathCertificate(): first_violation_radius must be a distance >= 0, got "
                f"{self.first_violation_radius!r}"
            )
        given = [v is not None for v in (index, point, region)]
        if self.certified and (self.nonsingular_interval is None or any(given)):
            raise FreeswingError(
                "PathCertificate(): a certified path has a nonsingular_interval and no "
                "first_violation_index, point or region"
            )
        if self.certified:
            (r_min, r_max), (lo, hi) = self.radius_range, self.nonsingular_interval
            if not (lo <= r_min and r_max <= hi):
                raise FreeswingError(
                    f"PathCertificate(): a certified path's radius_range "
                    f"{shown(self.radius_range)} lies inside its nonsingular_interval, got "
                    f"{shown(self.nonsingular_interval)}"
                )
        if not self.certified and (self.nonsingular_interval is not None or not all(given)):
            raise FreeswingError(
                "PathCertificate(): a path not certified has a first_violation_index, point and "
                "region, and no nonsingular_interval"
            )

    def to_dict(self) -> dict:
        """A JSON-friendly summary."""
        point = self.first_violation_point
        return {
            "certified": self.certified,
            "message": self.message,
            "radius_range": list(self.radius_range),
            "nonsingular_interval": None
            if self.nonsingular_interval is None
            else list(self.nonsingular_interval),
            "first_violation_index": self.first_violation_index,
            "first_violation_time": self.first_violation_time,
            "first_violation_point": None if point is None else [float(x) for x in point],
            "first_violation_radius": self.first_violation_radius,
            "first_violation_region": self.first_violation_region,
        }


def _exit_parameter(a, w, lo: float, hi: float) -> float:
    """Smallest s in [0, 1] where |a + s w| leaves [lo, hi] (a inside)."""
    ww = float(w @ w)
    if ww == 0.0:
        return 0.0
    aw, aa = float(a @ w), float(a @ a)
    roots = []
    for bound in (lo, hi):
        disc = aw * aw - ww * (aa - bound * bound)
        if disc >= 0.0:
            for s in ((-aw - np.sqrt(disc)) / ww, (-aw + np.sqrt(disc)) / ww):
                if 0.0 <= s <= 1.0:
                    roots.append(s)
    return min(roots) if roots else 0.0


def _band_of(region_map: RegionMap, radius: float):
    for lo, hi in region_map.semi_singular:
        if lo <= radius <= hi:
            return (lo, hi)
    return None


def certify_path(
    region_map: RegionMap,
    points: ArrayLike,
    times: ArrayLike | None = None,
    *,
    tolerance: float = 0.0,
) -> PathCertificate:
    """Says whether a sampled path lies inside the nonsingular region.

    Args:
        region_map: the arm's regions (``region_map_for_arm``).
        points: the path, (N, 2) coordinates in the plane of the region map
            (world x, y for the planar arm), in time order.
        times: (N,) sample times (s); the sample indices when omitted.
        tolerance: how far (m) the true path may stray from the straight
            chords between its samples; every sample and chord must stay
            this far inside the nonsingular annulus (``certify_source``
            bounds it by max|pddot| dt^2 / 8).

    Returns:
        A PathCertificate; when not certified its message names the first
        offending point, its time and distance from the base.

    Raises:
        FreeswingError: on points or times of the wrong shape or not finite.
    """
    points, times, tolerance, unit, time_name = _checked_path(points, times, tolerance)
    rel = points - region_map.center
    radius = np.linalg.norm(rel, axis=-1)
    radius_range = (float(radius.min()), float(radius.max()))
    classes = region_map.classify_radius(radius)
    if tolerance > 0.0:  # the band of width 2 tolerance about each sample stays inside
        inner = region_map.classify_radius(np.maximum(radius - tolerance, 0.0))
        outer = region_map.classify_radius(radius + tolerance)
        same = np.array(
            [
                region_map.nonsingular_interval_of(float(max(r - tolerance, 0.0)))
                == region_map.nonsingular_interval_of(float(r + tolerance))
                for r in radius
            ]
        )
        classes = np.where((inner == NONSINGULAR) & (outer == NONSINGULAR) & same, classes, -1)

    violation = _first_violation(region_map, points, times, rel, radius, classes, tolerance)
    if violation is None:
        interval = region_map.nonsingular_interval_of(radius_range[0])
        return PathCertificate._make(
            certified=True,
            message=(
                f"the path is certified: its distance from the base stays within "
                f"{radius_range[0]:.3f}..{radius_range[1]:.3f} m, inside the "
                f"nonsingular annulus {interval[0]:.3f}..{interval[1]:.3f} m"
            ),
            radius_range=radius_range,
            nonsingular_interval=interval,
        )

    index, when, point = violation
    r, region, band, message = _violation_sentence(region_map, when, point, unit, time_name)
    return PathCertificate._make(
        certified=False,
        message=message,
        radius_range=radius_range,
        first_violation_index=int(index),
        first_violation_time=when,
        first_violation_point=np.array(point, dtype=float),
        first_violation_radius=r,
        first_violation_region=region,
        first_violation_interval=(float(band[0]), float(band[1])),
    )


def _checked_path(points, times, tolerance):
    """(points, times, tolerance, the time unit, the time's name), refusing a bad shape."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] == 0:
        raise FreeswingError(
            f"the path must be an (N, 2) array of plane points, got shape {points.shape}"
        )
    if not np.all(np.isfinite(points)):
        raise FreeswingError("the path has points that are not finite numbers")
    if points.shape[0] > MAX_PATH_SAMPLES:
        raise FreeswingError(
            f"the path must be at most {MAX_PATH_SAMPLES:,} points, got {points.shape[0]:,}"
        )
    tolerance = float(tolerance)
    if not np.isfinite(tolerance) or tolerance < 0.0:
        raise FreeswingError(f"tolerance must be a length >= 0, got {tolerance!r}")
    if times is None:
        times = np.arange(points.shape[0], dtype=float)
        unit = ""
        time_name = "sample"
    else:
        times = np.asarray(times, dtype=float).reshape(-1)
        unit = " s"
        time_name = "t ="
        if times.shape[0] != points.shape[0] or not np.all(np.isfinite(times)):
            raise FreeswingError(
                f"the path has {points.shape[0]} points but {times.shape[0]} times "
                "(or times that are not finite)"
            )
        if np.any(np.diff(times) < 0.0):
            k = int(np.flatnonzero(np.diff(times) < 0.0)[0])
            raise FreeswingError(
                f"the path's times must not decrease, got t = {times[k]:g} then {times[k + 1]:g} s"
            )

    return points, times, tolerance, unit, time_name


def _first_violation(region_map, points, times, rel, radius, classes, tolerance):
    """(sample index, time, point) where the path first leaves its annulus, or None."""
    bad = np.flatnonzero(classes != NONSINGULAR)
    first_bad = int(bad[0]) if bad.size else points.shape[0]
    violation = None
    for k in range(min(first_bad, points.shape[0] - 1)):
        interval = region_map.nonsingular_interval_of(float(radius[k]))
        a, w = rel[k], rel[k + 1] - rel[k]
        s_exit = _exit_parameter(a, w, *interval)
        lo, hi = interval
        ww = float(w @ w)
        s_near = 0.0 if ww == 0.0 else float(np.clip(-(a @ w) / ww, 0.0, 1.0))
        # A chord's largest radius is at an end (checked with the samples); its
        # smallest may lie between them.
        nearest = float(np.linalg.norm(a + s_near * w))
        inner_ok = lo <= 0.0 or nearest - tolerance >= lo
        leaves = (
            not inner_ok or region_map.nonsingular_interval_of(float(radius[k + 1])) != interval
        )
        if leaves and k + 1 <= first_bad:
            # Step just beyond the boundary so the reported point is outside.
            s = min(1.0, s_exit + 1e-9)
            point = points[k] + s * (points[k + 1] - points[k])
            violation = (k, float(times[k] + s * (times[k + 1] - times[k])), point)
            break
    if violation is None and bad.size:
        violation = (first_bad, float(times[first_bad]), points[first_bad])

    return violation


def _violation_sentence(region_map, when, point, unit, time_name):
    """(radius, region, band, the refusal's sentence) of the path's first offending point."""
    r = float(region_map.radius_of(point))
    region_class = int(region_map.classify_radius(r))
    if region_class == SEMI_SINGULAR:
        region = "semi-singular"
        band = _band_of(region_map, r) or (r, r)
        where = f"lies in the semi-singular band {band[0]:.3f}..{band[1]:.3f} m"
    elif region_class == NONSINGULAR:  # within the tolerance of a boundary, or by rounding
        region = "semi-singular"
        band = (r, r)
        where = "lies on the boundary of the nonsingular region"
    else:
        region = "unreachable"
        band = region_map.workspace_radius
        where = f"lies outside the workspace {band[0]:.3f}..{band[1]:.3f} m"
    when_text = f"{when:.3f}{unit}" if unit else f"{when:g}"
    message = (
        f"the desired path leaves the nonsingular region at {time_name} {when_text}: "
        f"point ({point[0]:.3f}, {point[1]:.3f}) m, at {r:.3f} m from the base, {where}"
    )
    if not region_map.nonsingular:
        message += " (this arm has no nonsingular region)"
    return r, region, band, message


def certify_source(
    region_map: RegionMap | ArmParameters,
    source: CartesianPathSource,
    *,
    num_samples: Annotated[int, Range(2, MAX_PATH_SAMPLES)] = DEFAULT_PATH_SAMPLES,
) -> PathCertificate:
    """certify_path on a path source (``CartesianPathSource.sample``) over [0, t_final].

    Args:
        region_map: the regions, or an ArmParameters whose regions are built
            (and cached) by ``region_map_for_arm`` at its default resolution.
        source: a path source with ``sample(times)`` and ``t_final``.
        num_samples: number of evenly spaced times on [0, t_final].
    """
    if check_count("num_samples", num_samples, minimum=2) > MAX_PATH_SAMPLES:
        raise FreeswingError(
            f"num_samples must be at most {MAX_PATH_SAMPLES:,}, got {num_samples!r}"
        )
    if isinstance(region_map, ArmParameters):
        region_map = region_map_for_arm(region_map)
    times = np.linspace(0.0, source.t_final, int(num_samples))
    points = source.sample(times)[0]
    # A curve strays from its chord by at most max|pddot| dt^2 / 8 between samples;
    # the max over each interval is taken on a grid 4 times finer.
    pddot = source.sample(np.linspace(0.0, source.t_final, 4 * int(num_samples)))[2]
    bulge = float(np.linalg.norm(pddot, axis=1).max()) * (times[1] - times[0]) ** 2 / 8
    return certify_path(region_map, points, times, tolerance=bulge)


# ---------------------------------------------------------------------------
# Scenarios: the grid certificate where it exists, sampled evidence elsewhere.
# ---------------------------------------------------------------------------

# Paths whose map would sample more joints than this are checked by sampling.
MAX_GRID_JOINTS = 2
DEFAULT_EVIDENCE_POINTS = 21
DEFAULT_EVIDENCE_SEEDS = 24
# Wall-clock seconds sampled certification may take (21 points x 24 seeds take about
# 1 s for a 20-link arm, 2 s for the UR5).
DEFAULT_EVIDENCE_SECONDS = 120.0
# The most path points and seeds sampled evidence takes, and the longest budget (an hour).
MAX_EVIDENCE_POINTS = 10_000
MAX_EVIDENCE_SEEDS = 10_000
MAX_EVIDENCE_SECONDS = 3600.0


@dataclass(frozen=True)
class SamplingEvidence:
    """Configurations reaching path points, sampled by IK from random seeds.

    Evidence, not a certificate: no singular configuration among those found
    says nothing of the ones not found.

    Attributes:
        points: path points checked, (K, m).
        configurations_per_point: IK solutions found at each point.
        min_measure: the smallest det(D D^T) among them.
        min_q: the configuration it was found at.
        min_point_index: which point that configuration reaches.
        unreachable_point_index: a point no seed reached (None: all reached).
    """

    points: np.ndarray = field(repr=False)
    configurations_per_point: tuple[int, ...]
    min_measure: Annotated[float, Range(infinite=True)]  # inf: no configuration was found
    min_q: np.ndarray = field(repr=False)
    min_point_index: int
    unreachable_point_index: int | None = None

    def __post_init__(self):
        check_fields(self)
        points = np.asarray(self.points)
        if points.ndim != 2 or len(points) == 0:
            raise FreeswingError(
                f"SamplingEvidence(): points must be path points of shape (K, m), K >= 1, got "
                f"shape {points.shape}"
            )
        k = len(points)
        counts = self.configurations_per_point
        if len(counts) != k or any(c < 0 for c in counts):
            raise FreeswingError(
                f"SamplingEvidence(): configurations_per_point must be {k} counts >= 0 (one per "
                f"point), got {shown(counts)}"
            )
        for name in ("min_point_index", "unreachable_point_index"):
            index = getattr(self, name)
            if index is not None and not 0 <= index < k:
                raise FreeswingError(
                    f"SamplingEvidence(): {name} must be a point's index within 0..{k - 1}, "
                    f"got {index!r}"
                )
        found = sum(counts) > 0
        if found != (np.size(self.min_q) > 0) or found == (self.min_measure == np.inf):
            raise FreeswingError(
                "SamplingEvidence(): min_measure and min_q are a configuration's when one was "
                f"found (inf and [] when none), got {self.min_measure!r} and "
                f"{shown(self.min_q)} for {sum(counts)} configurations"
            )
        if self.unreachable_point_index is not None and counts[self.unreachable_point_index]:
            raise FreeswingError(
                f"SamplingEvidence(): unreachable_point_index {self.unreachable_point_index} "
                f"names a point {counts[self.unreachable_point_index]} configurations reach"
            )


SCENARIO_METHODS = ("regions", "sampling", "skipped")


@result_record("freeswing.analysis.certify.check_scenario()")
class ScenarioCertificate:
    """What certification says of a scenario's path (and explicit start).

    Attributes:
        method: "regions" (the grid certificate of Section 4), "sampling"
            (SamplingEvidence) or "skipped".
        certified: regions: the path lies in the nonsingular region;
            sampling: no singular configuration was found at any point.
        refused: the path must not be run: it leaves the nonsingular region
            (semi-singular or unreachable), or a sampled configuration is
            singular, or a point cannot be reached.
        message: one sentence, naming the first offending point.
        path: the grid certificate of the path (regions method).
        evidence: the sampled evidence (sampling method).
        unreachable: the refusal is for a point out of the arm's reach (no
            policy runs such a path).
    """

    method: str
    certified: bool
    refused: bool
    message: str
    path: PathCertificate | None = None
    evidence: SamplingEvidence | None = None
    unreachable: bool = False

    def __post_init__(self):
        check_fields(self)
        if self.method not in SCENARIO_METHODS:
            raise FreeswingError(
                f"ScenarioCertificate(): method must be one of {', '.join(SCENARIO_METHODS)}, "
                f"got {shown(self.method)}"
            )
        if self.certified and self.refused:
            raise FreeswingError("ScenarioCertificate(): a certified path is not refused")
        if self.unreachable and not self.refused:
            raise FreeswingError("ScenarioCertificate(): an unreachable path is refused")

    def to_dict(self) -> dict:
        out = {"method": self.method, "certified": self.certified, "message": self.message}
        if self.evidence is not None:
            out["configurations_per_point"] = list(self.evidence.configurations_per_point)
            out["min_measure"] = self.evidence.min_measure
        return out


def sample_path_evidence(
    plant: MultibodyPlant,
    end_effector: Annotated[EndEffector, Of("plant")],
    points: Array("k", "m"),
    *,
    seeds: Annotated[int, Range(1, MAX_EVIDENCE_SEEDS)] = DEFAULT_EVIDENCE_SEEDS,
    rng: np.random.Generator | None = None,
    max_seconds: Annotated[
        float, Range(0.0, MAX_EVIDENCE_SECONDS, low_open=True)
    ] = DEFAULT_EVIDENCE_SECONDS,
    rotations: Array("k", 3, 3) | None = None,
) -> SamplingEvidence:
    """Samples configurations reaching each point (IK from random seeds) and their measure.

    ``points`` (K, m): path points, m the end effector's controlled coordinates
    (the time is bounded by ``max_seconds``). For a pointing or pose task,
    ``rotations`` (K, 3, 3) are the frame's orientations at the points, which
    each configuration meets too.

    D comes from ``freeswing.systems.dynamics.calc_decoupling_terms``, the one
    implementation. Seeds are uniform over each joint's limits (a full turn
    for unlimited revolute joints).

    Raises:
        FreeswingError: the sampling took more than ``max_seconds`` of
            wall-clock time (a model of very many joints), saying how far it got.
    """

    rng = np.random.default_rng(0) if rng is None else rng
    points = np.atleast_2d(np.asarray(points, dtype=float))
    m = len(end_effector.axes)
    if points.ndim != 2 or points.shape[1] != m:
        raise FreeswingError(
            f"points must be path points of {m} coordinates (the end effector's axes "
            f"{end_effector.axis_names}), one row each, got shape {points.shape}"
        )
    if rotations is not None:
        if len(rotations) != len(points):
            raise FreeswingError(
                f"rotations must be one per path point ({len(points)}), got {len(rotations)}"
            )
        rotations = [rotation_array(f"rotations[{k}]", R) for k, R in enumerate(rotations)]
        if end_effector.kind == "position":
            raise FreeswingError(
                "rotations are for a pointing or pose task; this end effector's task is a "
                "position (give no rotations)"
            )
    lower = np.nan_to_num(np.asarray(plant.GetPositionLowerLimits()), neginf=-np.pi)
    upper = np.nan_to_num(np.asarray(plant.GetPositionUpperLimits()), posinf=np.pi)
    lower, upper = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    context = plant.CreateDefaultContext()
    partition = actuation_partition(plant)
    counts = []
    best = (np.inf, None, 0)
    unreachable = None
    start = time.perf_counter()
    for k, point in enumerate(points):
        rotation = None if rotations is None else rotations[k]
        found = 0
        for _ in range(int(seeds)):
            if time.perf_counter() - start > max_seconds:
                raise FreeswingError(
                    f"certification by sampling overran its {max_seconds:g} s budget at path "
                    f"point {k + 1} of {len(points)} ({plant.num_positions()} joints); set "
                    "certify: skip to run without it"
                )
            seed = rng.uniform(lower, upper)
            try:
                q = ik_configuration(
                    plant,
                    end_effector,
                    point,
                    seed=seed,
                    equilibrium=False,
                    restarts=0,
                    rotation=rotation,
                )
            except FreeswingError:
                continue
            found += 1
            plant.SetPositions(context, q)
            measure = calc_decoupling_terms(plant, context, end_effector, partition).measure
            if measure < best[0]:
                best = (measure, q, k)
        counts.append(found)
        if found == 0 and unreachable is None:
            unreachable = k
    return SamplingEvidence(
        points=points,
        configurations_per_point=tuple(counts),
        min_measure=float(best[0]),
        min_q=np.array(best[1] if best[1] is not None else [], dtype=float),
        min_point_index=int(best[2]),
        unreachable_point_index=unreachable,
    )


def error_response(
    times: ArrayLike, e0: ArrayLike, e0_dot: ArrayLike, kp: ArrayLike, kd: ArrayLike
) -> np.ndarray:
    """The exact solution of e'' + kd e' + kp e = 0 per axis (Theorem 1), (N, m).

    The tip of an exactly linearized arm is at p_d(t) + e(t): from an error
    e0 at the start it approaches the path along this response. ``times`` (s)
    lie within +-1e9 s; the gains kp, kd are > 0 (Theorem 1's); at most 10^7
    values (times x axes) are computed.
    """
    t = check_vector("times", np.atleast_1d(times))[:, None]
    e0 = check_vector("e0", np.atleast_1d(e0))
    e0_dot = check_vector("e0_dot", np.atleast_1d(e0_dot), e0.size)
    if t.size and np.abs(t).max() > MAX_DURATION_S:
        raise FreeswingError(
            f"times must lie within -{MAX_DURATION_S:g}..{MAX_DURATION_S:g} s, got {shown(times)}"
        )
    if t.shape[0] * e0.size > MAX_COUNT:
        raise FreeswingError(
            f"the response has {t.shape[0]:,} times x {e0.size:,} axes, more than "
            f"{MAX_COUNT:,} values"
        )
    try:
        kp, kd = np.broadcast_to(kp, e0.shape), np.broadcast_to(kd, e0.shape)
    except ValueError:
        raise FreeswingError(
            f"kp and kd must be one number or {e0.size} (one per axis), got {kp!r} and {kd!r}"
        ) from None
    for name, gains in (("kp", kp), ("kd", kd)):
        if not np.all(np.asarray(gains, dtype=float) > 0.0):
            raise FreeswingError(f"{name} must be gains > 0, got {shown(gains.tolist())}")
    out = np.empty((t.shape[0], e0.size))
    for k in range(e0.size):
        disc = kd[k] ** 2 - 4 * kp[k]
        tk = t[:, 0]
        if abs(disc) <= 1e-12 * kd[k] ** 2:  # critically damped
            w = kd[k] / 2
            out[:, k] = (e0[k] + (e0_dot[k] + w * e0[k]) * tk) * np.exp(-w * tk)
        elif disc < 0:
            sigma, wd = kd[k] / 2, np.sqrt(-disc) / 2
            out[:, k] = np.exp(-sigma * tk) * (
                e0[k] * np.cos(wd * tk) + (e0_dot[k] + sigma * e0[k]) / wd * np.sin(wd * tk)
            )
        else:
            r1, r2 = (-kd[k] + np.sqrt(disc)) / 2, (-kd[k] - np.sqrt(disc)) / 2
            c2 = (e0_dot[k] - r1 * e0[k]) / (r2 - r1)
            out[:, k] = (e0[k] - c2) * np.exp(r1 * tk) + c2 * np.exp(r2 * tk)
    if not np.all(np.isfinite(out)):
        raise FreeswingError(
            "the error response overflows double precision for these gains, errors and times "
            f"(kp = {shown(kp.tolist())}, kd = {shown(kd.tolist())})"
        )
    return out


def _approach(scenario, source, start_tip, num_samples: int = DEFAULT_PATH_SAMPLES):
    """(points, times) of the tip's approach to the path from an off-path start, or None.

    The start is explicit (q0, at rest) or the path's start plus a tip offset.
    """
    p_d0 = source.sample([0.0])[0][0]
    if start_tip is not None:
        e0 = np.asarray(start_tip, dtype=float) - p_d0
    elif scenario.initial.tip_offset:
        e0 = np.asarray(scenario.initial.tip_offset, dtype=float)
    else:
        return None
    times = np.linspace(0.0, source.t_final, int(num_samples))
    sample = source.sample(times)
    p_d, pdot_d = sample[0], sample[1]
    kp, kd = scenario.controller.gains(len(e0))
    points = p_d + error_response(times, e0, -pdot_d[0], kp, kd)
    return points, times


def certify_scenario(
    scenario: Scenario,
    *,
    cache: RegionCache | None = None,
    resolution_deg: float | None = None,
    evidence_points: Annotated[int, Range(1, MAX_EVIDENCE_POINTS)] = DEFAULT_EVIDENCE_POINTS,
    evidence_seeds: Annotated[int, Range(1, MAX_EVIDENCE_SEEDS)] = DEFAULT_EVIDENCE_SEEDS,
) -> ScenarioCertificate:
    """Certifies a scenario's path, and its explicit start, at its threshold (Section 4).

    The grid certificate (nonsingular annuli, ``certify_source``) where the
    task is planar and the map samples at most MAX_GRID_JOINTS joints;
    elsewhere sampled evidence (``sample_path_evidence``) at
    ``evidence_points`` path points. The scenario's ``certify`` policy is not
    applied here (see ``check_scenario``).
    """
    check_scenario_argument(scenario, "certify_scenario")
    resolution = DEFAULT_RESOLUTION_DEG if resolution_deg is None else resolution_deg
    check_resolution(resolution)  # also where the path is sampled (and the map not drawn)
    eps = scenario.controller.singularity_threshold
    handles = make_model_plant(scenario.model)
    plant, ee = handles.plant, handles.end_effector
    # r >= m first: with too few live actuators every configuration is singular, and
    # the reason is the count, not the path.
    check_assumption_1(actuation_partition(plant), ee)
    source = make_source(scenario.path)
    start_tip = None
    if scenario.initial.q0:
        q0 = np.asarray(scenario.initial.q0, dtype=float)
        if q0.shape != (plant.num_positions(),):
            raise FreeswingError(
                f"initial.q0 needs {plant.num_positions()} joint positions, got {q0.size}"
            )
        start_tip = task_positions(plant, ee, q0[None, :])[0]
    if not handles.passive_joints:
        return ScenarioCertificate._make(
            "skipped", True, False, "the arm has no passive joint: nothing to certify"
        )
    regions = None
    planar = ee.kind == "position" and ee.m == 2
    if planar and len(joints_to_sample(plant, ee)) <= MAX_GRID_JOINTS:
        regions = _grid_regions(scenario, plant, ee, resolution, eps, cache)
    if regions is not None:
        return _grid_certificate(scenario, regions, source, start_tip)
    return _sampled_certificate(plant, ee, source, start_tip, eps, evidence_points, evidence_seeds)


def _grid_regions(scenario, plant, ee, resolution, eps, cache) -> RegionMap | None:
    """The arm's region map, or None where its regions are not annuli about the base."""
    try:
        if isinstance(scenario.model, PlanarArmModel):
            return region_map_for_arm(
                scenario.model.arm_parameters(), resolution_deg=resolution, eps=eps, cache=cache
            )
        return region_map_for_plant(plant, ee, resolution_deg=resolution, eps=eps)
    except FreeswingError as error:
        if "annuli" not in str(error):
            raise
        return None


def _grid_certificate(scenario, regions, source, start_tip) -> ScenarioCertificate:
    """Section 4's certificate: the path, and the tip's approach to it, inside one annulus."""
    certificates = [certify_source(regions, source)]
    approach = _approach(scenario, source, start_tip)
    if approach is not None:  # the tip's way onto the path, from its start
        certificates.insert(0, certify_path(regions, *approach))
    for certificate in certificates:
        if not certificate.certified:
            return ScenarioCertificate._make(
                "regions",
                False,
                True,
                certificate.message,
                path=certificates[-1],
                unreachable=certificate.first_violation_region == "unreachable",
            )
    return ScenarioCertificate._make(
        "regions", True, False, certificates[-1].message, path=certificates[-1]
    )


def _fixed_task_rows(plant, ee, configurations: int = 8) -> list[str]:
    """The task coordinates (by name) that no joint moves: their Jacobian row is zero at
    the default configuration and at ``configurations`` random ones within the limits."""
    rng = np.random.default_rng(0)
    context = plant.CreateDefaultContext()
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    largest = np.zeros(ee.m)
    for k in range(configurations + 1):
        if k:
            plant.SetPositions(context, rng.uniform(lower, upper))
        largest = np.maximum(largest, np.abs(calc_task_jacobian(plant, context, ee)).max(axis=1))
    names = list(ee.axis_names) + [
        f"orientation row {i + 1}" for i in range(ee.m - len(ee.axis_names))
    ]
    return [names[i] for i in np.flatnonzero(largest < 1e-12)]


def _sampled_certificate(
    plant, ee, source, start_tip, eps, evidence_points, evidence_seeds
) -> ScenarioCertificate:
    """Sampled evidence at ``evidence_points`` path points (and the explicit start).

    A pointing or pose task's configurations meet the path's orientation too (the
    explicit start's point is taken with the path's starting orientation).
    """
    times = np.linspace(0.0, source.t_final, int(evidence_points))
    sample = source.sample(times)
    points, rotations = sample[0], None
    if source.has_orientation:
        rotations = [RotationMatrix(Quaternion(q)).matrix() for q in sample.quaternion]
    if start_tip is not None:
        points = np.vstack([start_tip, points])
        rotations = None if rotations is None else [rotations[0], *rotations]
    evidence = sample_path_evidence(plant, ee, points, seeds=evidence_seeds, rotations=rotations)
    total = sum(evidence.configurations_per_point)
    if evidence.unreachable_point_index is not None:
        k = evidence.unreachable_point_index
        text = ", ".join(f"{x:.3f}" for x in points[k])
        fixed = _fixed_task_rows(plant, ee)
        why = (
            f"the task coordinate{'s' if len(fixed) > 1 else ''} "
            f"{', '.join(fixed)} do{'' if len(fixed) > 1 else 'es'} not move with any joint "
            "(a zero row of the task Jacobian at every configuration tried), so the task is "
            "degenerate for this arm"
            if fixed
            else "it is out of reach"
        )
        return ScenarioCertificate._make(
            "sampling",
            False,
            True,
            f"the desired path point ({text}) m was reached by none of {evidence_seeds} "
            f"inverse-kinematics seeds: {why}",
            evidence=evidence,
            unreachable=True,
        )
    if evidence.min_measure <= eps:
        k = evidence.min_point_index
        text = ", ".join(f"{x:.3f}" for x in points[k])
        q_text = ", ".join(f"{x:.3f}" for x in evidence.min_q)
        return ScenarioCertificate._make(
            "sampling",
            False,
            True,
            f"the desired path is semi-singular: the configuration q = [{q_text}] reaches "
            f"its point ({text}) m with det(D D^T) = {evidence.min_measure:.3e} <= {eps:g}",
            evidence=evidence,
        )
    return ScenarioCertificate._make(
        "sampling",
        True,
        False,
        f"evidence, not a certificate: no singular configuration among {total} sampled at "
        f"{len(points)} path points (at least {min(evidence.configurations_per_point)} per "
        f"point); the smallest det(D D^T) is {evidence.min_measure:.3e}",
        evidence=evidence,
    )


class CertificationRefused(FreeswingError):
    """The scenario's ``certify`` policy refuses its path; ``certificate`` says why."""

    def __init__(self, certificate: ScenarioCertificate):
        super().__init__(certificate.message)
        self.certificate = certificate


def check_scenario(
    scenario: Scenario,
    *,
    cache: RegionCache | None = None,
    resolution_deg: float | None = None,
    evidence_points: Annotated[int, Range(1, MAX_EVIDENCE_POINTS)] = DEFAULT_EVIDENCE_POINTS,
    evidence_seeds: Annotated[int, Range(1, MAX_EVIDENCE_SEEDS)] = DEFAULT_EVIDENCE_SEEDS,
) -> ScenarioCertificate | None:
    """Applies the scenario's ``certify`` policy before a run.

    "skip": returns None. "record": certifies and returns the certificate;
    only an unreachable point is refused. "refuse": also refuses a path that
    is not certified. A refusal is a ``CertificationRefused`` (a
    FreeswingError) naming the first offending point. ``resolution_deg``,
    ``evidence_points`` and ``evidence_seeds`` are ``certify_scenario``'s.
    """
    check_scenario_argument(scenario, "check_scenario")
    if scenario.certify == "skip":
        return None
    certificate = certify_scenario(
        scenario,
        cache=cache,
        resolution_deg=resolution_deg,
        evidence_points=evidence_points,
        evidence_seeds=evidence_seeds,
    )
    if certificate.refused and (scenario.certify == "refuse" or certificate.unreachable):
        raise CertificationRefused(certificate)
    return certificate


check_arguments(globals())
