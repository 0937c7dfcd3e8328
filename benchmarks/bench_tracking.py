"""Speed of the tracking scenarios and of the controller (printed, never asserted).

For each of the paper's four tracking scenarios (Figures 7-10): the ratio of simulated
to wall-clock time at several integrator accuracies, next to the max tracking error, so
the fastest setting that keeps the error <= 1e-6 m can be read off. Then the cost of one
evaluation of the controller's actuation output next to the cost of the plant calls it
makes (the floor a Python LeafSystem cannot go below), to show the Python layer's overhead.

Run: python benchmarks/bench_tracking.py [--repeats N]
"""

import argparse
import time

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.closed_loop import DEFAULT_ACCURACY
from freeswing.scenarios.track import make_path, run_tracking
from freeswing.systems.controller import CartesianUnderactuatedController
from freeswing.systems.dynamics import (
    actuation_partition,
    calc_decoupling_terms,
    calc_nonactuation_forces,
    calc_task_jacobian,
    calc_task_position,
)

SCENARIOS = [
    (7, "line", "horizontal"),
    (8, "circle", "horizontal"),
    (9, "line", "vertical"),
    (10, "circle", "vertical"),
]
ACCURACIES = [1e-4, 5e-5, DEFAULT_ACCURACY, 1e-5]


def time_per_call(function, seconds=0.3):
    """Process CPU time per call (less sensitive to other load than wall time)."""
    count, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        for _ in range(100):
            function()
        count += 100
    return (time.process_time() - start) / count


def tracking_table(repeats: int):
    print(f"Tracking scenarios: simulated / wall-clock time (best of {repeats} runs)")
    header = "fig  path    plane       " + "".join(f"  acc {a:<8.0e}      " for a in ACCURACIES)
    print(header)
    for number, path, plane in SCENARIOS:
        cells = []
        for accuracy in ACCURACIES:
            best = None
            for _ in range(repeats):
                run = run_tracking(preset("I", 3, plane), make_path(path), accuracy=accuracy)
                if best is None or run.summary["wall_seconds"] < best["wall_seconds"]:
                    best = run.summary
            ok = "ok" if best["max_tracking_error_m"] <= 1e-6 else "  "
            cells.append(f"{best['realtime_ratio']:5.1f}x {best['max_tracking_error_m']:.1e} {ok}")
        print(f"{number:>3}  {path:<7} {plane:<11} " + "  ".join(cells))
    print(
        f"(default accuracy {DEFAULT_ACCURACY:g}; 'ok' = max tracking error <= 1e-6 m; "
        "target >= 20x)"
    )


def controller_cost():
    params = preset("I", 3, "vertical")
    plant, arm = make_arm_plant(params)
    ee = arm.end_effector
    controller = CartesianUnderactuatedController(plant, ee.frame, ee.p_FE)
    context = controller.CreateDefaultContext()
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3)])
    state = controller.GetInputPort("estimated_state").FixValue(context, x)
    controller.GetInputPort("desired_state").FixValue(context, np.zeros(4))
    controller.GetInputPort("desired_acceleration").FixValue(context, np.zeros(2))
    actuation = controller.GetOutputPort("actuation")

    vectors = [BasicVector(x), BasicVector(x + 1e-3)]
    which = [0]

    def evaluate():
        which[0] ^= 1
        state.GetMutableData().set_value(vectors[which[0]])  # a new state: caches invalid
        actuation.Eval(context)

    # The floor: the plant calls the controller makes, each from a fresh state (the
    # plant's kinematics caches invalid, as in a simulation step).
    plant_context = plant.CreateDefaultContext()
    partition = actuation_partition(plant)
    world = plant.world_frame()
    states = [x, x + 1e-3]
    flip = [0]

    def fresh():
        flip[0] ^= 1
        plant.SetPositionsAndVelocities(plant_context, states[flip[0]])

    calls = {
        "CalcMassMatrix": lambda: plant.CalcMassMatrix(plant_context),
        "F (inverse dynamics at vdot = 0)": lambda: calc_nonactuation_forces(plant, plant_context),
        "J (CalcJacobianTranslationalVelocity)": lambda: calc_task_jacobian(
            plant, plant_context, ee
        ),
        "Jdot v (CalcBiasTranslationalAcceleration)": lambda: (
            plant.CalcBiasTranslationalAcceleration(
                plant_context, JacobianWrtVariable.kV, ee.frame, ee.p_FE, world, world
            )
        ),
        "p (CalcPointsPositions)": lambda: calc_task_position(plant, plant_context, ee),
    }
    set_cost = time_per_call(fresh)

    def all_calls():
        fresh()
        for call in calls.values():
            call()

    floor = time_per_call(all_calls)
    costs = {}
    for name, call in calls.items():
        costs[name] = time_per_call(lambda call=call: (fresh(), call())) - set_cost
    terms = time_per_call(
        lambda: (fresh(), calc_decoupling_terms(plant, plant_context, ee, partition))
    )
    total = time_per_call(evaluate)
    print("\nController cost per evaluation of `actuation` (3-link arm, vertical plane),")
    print("each call after a new state, as in a simulation step (process CPU time)")
    print(f"  {'SetPositionsAndVelocities':<45} {set_cost * 1e6:7.1f} us")
    for name, cost in costs.items():
        print(f"  {name:<45} {cost * 1e6:7.1f} us")
    print(f"  {'all plant calls in sequence (the floor)':<45} {floor * 1e6:7.1f} us")
    print(f"  {'calc_decoupling_terms (plant calls + numpy)':<45} {terms * 1e6:7.1f} us")
    print(f"  {'controller actuation, full (caches, ports)':<45} {total * 1e6:7.1f} us")
    print(f"  ratio full / floor: {total / floor:.1f}x")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    tracking_table(args.repeats)
    controller_cost()


if __name__ == "__main__":
    main()
