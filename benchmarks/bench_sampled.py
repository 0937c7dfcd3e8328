"""The robot's own loop: the continuous law against a sampled one (1 kHz), side by side.

For the four paper scenarios (Figs. 7-10: Table I, joint 3 passive, 5 s) and the two real
arms' failure scenarios (panda_failure, ur5_failure: the switch variant, the motor
failing at 2 s), this prints in one run, continuous and with ``controller.period`` =
1 ms (the real arms with their shipped sensing noise; every sampled run integrated by
RK3, as the shipped sampled scenarios are):

- the real-time ratio (simulated seconds per process CPU second, less sensitive than
  wall time to other load on a shared machine),
- the law's evaluations per simulated second (the controllers' state-dependent terms:
  once per period when sampled, at every integrator stage when continuous),
- the plant's derivative evaluations and the integrator's steps per simulated second,
- the largest tracking error and the outcome.

Printed, never asserted (machines are noisy).

Run: python benchmarks/bench_sampled.py [--repeats N]
"""

import argparse
import dataclasses
import importlib
import importlib.metadata
import os
import platform
import time

from freeswing.diagrams.scenario import shipped_scenario
from freeswing.experiments.failure import at_rate
from freeswing.systems.controller import CartesianUnderactuatedController

# The runner's module (its name is shadowed by the function ``freeswing.runner.run``).
run_module = importlib.import_module("freeswing.runner.run")
PERIOD = 1e-3
PAPER = ["figure7", "figure8", "figure9", "figure10"]
REAL_ARMS = ["panda_failure", "ur5_failure"]


def scenarios():
    """(name, mode, scenario) in the table's order."""
    out = []
    for name in PAPER + REAL_ARMS:
        scenario = shipped_scenario(name)
        if scenario.failure is not None:
            scenario = dataclasses.replace(
                scenario, failure=dataclasses.replace(scenario.failure, variant="switch")
            )
        continuous = at_rate(scenario, 0.0)
        sampled = at_rate(scenario, PERIOD)
        sampled = dataclasses.replace(
            sampled,
            simulator=dataclasses.replace(sampled.simulator, integration_scheme="runge_kutta3"),
        )
        # Certification is not the loop's cost: it is left out of the timings.
        out.append((name, "continuous", dataclasses.replace(continuous, certify="skip")))
        out.append((name, "1 kHz", dataclasses.replace(sampled, certify="skip")))
    return out


class Counters:
    """Counts the laws' evaluations and keeps the run's Simulator (for its integrator)."""

    def __init__(self):
        self.law = 0
        self.simulator = None

    def __enter__(self):
        original_terms = CartesianUnderactuatedController._calc_terms
        original_simulator = run_module.new_simulator
        counters = self

        def counted(controller, context, *args):
            counters.law += 1
            return original_terms(controller, context, *args)

        def keep(*args, **kwargs):
            counters.simulator = original_simulator(*args, **kwargs)
            return counters.simulator

        self._restore = (original_terms, original_simulator)
        CartesianUnderactuatedController._calc_terms = counted
        run_module.new_simulator = keep
        return self

    def __exit__(self, *exc):
        CartesianUnderactuatedController._calc_terms, run_module.new_simulator = self._restore


def measure(scenario, repeats: int) -> dict:
    best = None
    for _ in range(repeats):
        with Counters() as counters:
            start = time.process_time()
            result = run_module.run(scenario)
            cpu = time.process_time() - start
        integrator = counters.simulator.get_integrator()
        seconds = result.summary["sim_seconds"]
        row = {
            "cpu_s": cpu,
            "realtime": seconds / cpu,
            "law_per_s": counters.law / seconds,
            "derivatives_per_s": integrator.get_num_derivative_evaluations() / seconds,
            "steps_per_s": result.summary["integrator_steps"] / seconds,
            "error_m": result.summary["max_tracking_error_m"],
            "outcome": result.outcome,
        }
        if best is None or row["cpu_s"] < best["cpu_s"]:
            best = row
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="runs per row (the fastest kept)")
    args = parser.parse_args()
    print(
        f"drake {importlib.metadata.version('drake')}, Python {platform.python_version()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f} (1 min) at the start"
    )
    header = (
        f"{'scenario':<15} {'loop':<11} {'x real time':>11} {'law evals/s':>12} "
        f"{'plant evals/s':>14} {'steps/s':>8} {'max error (m)':>14}  outcome"
    )
    print(header)
    print("-" * len(header))
    for name, mode, scenario in scenarios():
        row = measure(scenario, args.repeats)
        print(
            f"{name:<15} {mode:<11} {row['realtime']:>10.1f}x {row['law_per_s']:>12,.0f} "
            f"{row['derivatives_per_s']:>14,.0f} {row['steps_per_s']:>8,.0f} "
            f"{row['error_m']:>14.1e}  {row['outcome']}",
            flush=True,
        )
    print(f"load {os.getloadavg()[0]:.1f} (1 min) at the end")


if __name__ == "__main__":
    main()
