"""Real-time ratios of the real arms' shipped whole-task scenarios (printed, never asserted).

``panda_pose`` (the Panda's hand pose, m = r = 6) and ``ur5_pointing`` (the UR5's tool
position and axis, m = r = 5), and for comparison the UR5's position tasks with the
posture term (``ur5_line``, ``ur5_circle``: r = 5 > m = 3), at the default accuracy
(RK5, 1e-5, steps of at most 2.5 ms). Reported per scenario, the best of --repeats runs
(other load on the machine only slows a run down): simulated seconds per wall-clock
second of the simulation (``realtime_ratio`` of the summary: the Simulator's advance
alone), simulated seconds per CPU second of the whole run without certification (the
build, the start, the simulation and the summary: less sensitive to other load on a
shared machine), the integrator's steps, and the accuracy reached (largest position and
orientation error); and the whole first run (certification by sampled inverse
kinematics, the build, the start's inverse kinematics, the simulation and the summary),
which happens once per run.

Needs the robots extra (pip install -e ".[robots]").

Run: python benchmarks/bench_real_arms.py [--repeats 3] [--scenarios panda_pose,ur5_pointing]
"""

import argparse
import dataclasses
import time

from freeswing.diagrams.scenario import shipped_scenario
from freeswing.runner import run

SCENARIOS = ("panda_pose", "ur5_pointing", "ur5_line", "ur5_circle")


def measure(name: str, repeats: int) -> dict:
    scenario = shipped_scenario(name)
    start = time.perf_counter()
    certified = run(dataclasses.replace(scenario, hold_time=0.0))  # certification included
    whole = time.perf_counter() - start
    best, cpu = certified, float("inf")
    for _ in range(repeats):
        started = time.process_time()
        result = run(dataclasses.replace(scenario, certify="skip"))
        cpu = min(cpu, time.process_time() - started)
        if result.summary["wall_seconds"] < best.summary["wall_seconds"]:
            best = result
    s = best.summary
    return {
        "scenario": name,
        "outcome": best.outcome,
        "task": f"{s['task']['kind']}, m = {s['task']['m']}, r = {len(s['actuator_names'])}",
        "sim_s": s["sim_seconds"],
        "wall_s": s["wall_seconds"],
        "realtime": s["realtime_ratio"],
        "realtime_cpu": s["sim_seconds"] / cpu,
        "steps": s["integrator_steps"],
        "whole_first_run_s": whole,
        "max_error_m": s["max_tracking_error_m"],
        "max_orientation_error_rad": s.get("max_orientation_error_rad"),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    args = parser.parse_args()
    rows = [measure(name, max(1, args.repeats)) for name in args.scenarios.split(",")]
    print(
        f"{'scenario':<14} {'task':<24} {'x real time':>11} {'(CPU, run)':>10} {'wall (s)':>9} "
        f"{'steps':>6} {'first run, all (s)':>19} {'max error (m)':>14} {'orientation (rad)':>18}"
    )
    for row in rows:
        orientation = row["max_orientation_error_rad"]
        print(
            f"{row['scenario']:<14} {row['task']:<24} {row['realtime']:>11.2f} "
            f"{row['realtime_cpu']:>10.2f} "
            f"{row['wall_s']:>9.2f} {row['steps']:>6d} {row['whole_first_run_s']:>19.2f} "
            f"{row['max_error_m']:>14.1e} "
            + (f"{orientation:>18.1e}" if orientation is not None else f"{'':>18}")
        )


if __name__ == "__main__":
    main()
