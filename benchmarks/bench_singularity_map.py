"""Wall time of the 0.5-degree singularity map of the 3-link arm vs a plain loop.

The map (Table I, joint 3 passive) samples (q2, q3) on a 720 x 720 grid: the
measure does not depend on q1. The reference is a plain loop that calls the
plant once per sample and computes D and its measures per sample; it is
timed on a band of q2 rows and extrapolated to the full grid. The fast map
must give identical results on that band: the same singular samples and
cells, the measure equal to 1e-9 relative. Prints; never asserts timing.

Run: python benchmarks/bench_singularity_map.py [--rows N] [--resolution DEG]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from freeswing.analysis.singularity import cell_reduce, singularity_map
from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.systems.dynamics import (
    actuation_partition,
    calc_task_jacobian,
    decoupling_matrix,
    signed_singularity_measure,
    singularity_measure,
)


def plain_loop(plant, end_effector, q_nominal, joints, rows):
    """measure, signed measure on grid rows ``rows`` of the first sampled joint."""
    context = plant.CreateDefaultContext()
    B = actuation_partition(plant).B
    first, second = joints
    shape = (len(rows), second.values.size)
    measure, signed = np.empty(shape), np.empty(shape)
    q = q_nominal.copy()
    for a, i in enumerate(rows):
        q[first.position_index] = first.values[i]
        for b, angle in enumerate(second.values):
            q[second.position_index] = angle
            plant.SetPositions(context, q)
            M = plant.CalcMassMatrix(context)
            J = calc_task_jacobian(plant, context, end_effector)
            plant.CalcPointsPositions(
                context, end_effector.frame, end_effector.p_FE, plant.world_frame()
            )
            D = decoupling_matrix(M, J, B)
            measure[a, b] = singularity_measure(D)
            signed[a, b] = signed_singularity_measure(D)
    return measure, signed


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=float, default=0.5, help="degrees")
    parser.add_argument("--rows", type=int, default=48, help="q2 rows of the plain loop")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)

    plant, arm = make_arm_plant(preset("I", 3))
    ee = arm.end_effector
    singularity_map(plant, ee, resolution_deg=4.0)  # Warm up.
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        fast = singularity_map(plant, ee, resolution_deg=args.resolution)
        times.append(time.perf_counter() - start)
    fast_seconds = min(times)
    print(
        f"fast map: {fast.shape[0]} x {fast.shape[1]} = {fast.samples:,} samples of "
        f"{', '.join(fast.sampled_joint_names)} ({fast.method}: {fast.method_note})"
    )
    print(f"fast map wall time: {fast_seconds:.3f} s (best of {args.repeats})")

    rows = list(range(min(args.rows, fast.shape[0])))
    start = time.perf_counter()
    measure, signed = plain_loop(plant, ee, np.array(fast.q_nominal), fast.joints, rows)
    loop_seconds = time.perf_counter() - start
    per_sample = loop_seconds / measure.size
    extrapolated = per_sample * fast.samples
    print(
        f"plain loop: {measure.size:,} samples ({len(rows)} q2 rows) in {loop_seconds:.2f} s "
        f"= {per_sample * 1e6:.1f} us/sample; extrapolated to the full grid: "
        f"{extrapolated:.1f} s"
    )
    print(f"speed-up: {extrapolated / fast_seconds:.1f}x (extrapolated plain loop / fast map)")

    # Identical maps on the band.
    band = fast.measure[rows]
    scale = np.abs(measure).max()
    nonzero = np.abs(measure) > fast.eps
    rel = np.abs(band[nonzero] - measure[nonzero]) / np.abs(measure[nonzero])
    below = np.abs(measure) <= fast.eps
    periodic = [False, True]  # The band does not wrap in q2.
    crossings = [
        cell_reduce(signed[:-1] * signed[1:] < 0, periodic, skip=0),
        cell_reduce(signed * np.roll(signed, -1, axis=1) < 0, periodic, skip=1),
    ]
    cells = cell_reduce(below, periodic) | crossings[0] | crossings[1]
    same_samples = np.array_equal(below, fast.below_threshold[rows])
    same_cells = np.array_equal(cells, fast.singular_cells[rows[:-1]])
    print(
        f"identical on the band: singular samples {same_samples}, singular cells "
        f"{same_cells} ({int(cells.sum())} singular of {cells.size:,}); measure: max "
        f"relative error {rel.max():.1e} where det(D D^T) > eps, max absolute error "
        f"{np.abs(band - measure).max() / scale:.1e} of its largest value"
    )


if __name__ == "__main__":
    main()
