"""Throughput of sweeps on Dask against a plain loop (printed, never asserted).

The same tasks (the start-pose study: the paper's line in the vertical plane, the passive
link at N angles) run three ways: a plain loop of ``run_task`` in this process, a
LocalCluster of 1 worker process and one of 2 (one thread each). Each way is warmed up
first (pydrake imported and the region map certification needs computed in every worker),
so the times are of the tasks alone; the cluster's start-up is printed apart. Reported:
tasks per second, the speed-up of 2 workers over 1, and the scheduler's overhead per task:
the wall time per task on 1 worker less the time the task took inside the worker
(serialization, scheduling, result transfer), as a share of a task. The best of
--repeats runs of each way is kept (other load on the machine only slows things down).
A pool of 2 plain processes (concurrent.futures, no scheduler) shows how parallel the
machine itself is at the time: 2 Dask workers cannot beat it.

Run: python benchmarks/bench_sweeps.py [--tasks 24] [--t-final 5] [--repeats 2]
"""

import argparse
import os
import statistics
import time

from freeswing.diagrams.scenario import shipped_scenario, with_value
from freeswing.sweeps import expand, parse_vary, run_sweep, run_task
from freeswing.sweeps.runner import close_client, local_client


def tasks_of(t_final: float, count: int, offset: float = 0.0):
    base = with_value(shipped_scenario("study_start_pose"), "path.t_final", t_final)
    step = 360.0 / count
    angles = parse_vary(f"initial.passive_angle_deg={offset}:{offset + step * (count - 1)}:{count}")
    return base, [angles]


def time_loop(base, variations):
    tasks = expand(base, variations)
    start = time.perf_counter()
    rows = [run_task(task.yaml) for task in tasks]
    return time.perf_counter() - start, rows


def _warm(_):
    run_task(expand(*tasks_of(1.0, 1, offset=2.0))[0].yaml)
    return os.getpid()


def time_pool(pool, base, variations):
    """Plain worker processes with no scheduler: how parallel the machine itself is."""
    tasks = expand(base, variations)
    start = time.perf_counter()
    rows = list(pool.map(run_task, [task.yaml for task in tasks]))
    return time.perf_counter() - start, rows


def time_cluster(client, base, variations):
    start = time.perf_counter()
    result = run_sweep(base, variations, client=client)
    return time.perf_counter() - start, result.rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=24)
    parser.add_argument("--t-final", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    n = args.tasks
    base, variations = tasks_of(args.t_final, n)
    warm_base, warm = tasks_of(args.t_final, 4, offset=1.0)  # other angles: not cached
    print(
        f"{n} tasks: the paper's line, vertical plane, t_final {args.t_final:g} s, passive link "
        f"at {n} angles; {os.cpu_count()} cores, load average "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}"
    )

    best = {}
    task_seconds = {}
    run_task(expand(warm_base, warm)[0].yaml)  # this process: imports and region map
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"))
    while len(set(pool.map(_warm, range(8)))) < 2:  # both processes warm
        pass
    clients = {}
    for workers in (1, 2):
        start = time.perf_counter()
        clients[workers] = local_client(workers)
        started = time.perf_counter() - start
        time_cluster(clients[workers], warm_base, warm)
        print(f"LocalCluster of {workers} worker(s): started in {started:.1f} s")
    try:
        for _ in range(args.repeats):
            for way in ("loop", "pool", 1, 2):
                if way == "loop":
                    seconds, rows = time_loop(base, variations)
                elif way == "pool":
                    seconds, rows = time_pool(pool, base, variations)
                else:
                    # Released futures: a repeat runs the tasks again.
                    seconds, rows = time_cluster(clients[way], base, variations)
                if seconds < best.get(way, float("inf")):
                    best[way] = seconds
                    task_seconds[way] = statistics.mean(r["task_seconds"] for r in rows)
    finally:
        pool.shutdown()
        for client in clients.values():
            close_client(client)

    loop, one, two = best["loop"], best[1], best[2]
    print(f"\n{'way':<22} {'wall (s)':>9} {'tasks/s':>8} {'task inside (s)':>16}")
    for way, label in (
        ("loop", "plain loop, 1 process"),
        ("pool", "process pool of 2"),
        (1, "Dask, 1 worker"),
        (2, "Dask, 2 workers"),
    ):
        print(f"{label:<22} {best[way]:>9.2f} {n / best[way]:>8.2f} {task_seconds[way]:>16.3f}")
    overhead = one / n - task_seconds[1]
    pool_speedup = loop / best["pool"]
    print(
        f"\n2 workers / 1 worker: {one / two:.2f}x (aim >= 1.7x); 2 workers / loop: "
        f"{loop / two:.2f}x; the machine's own ceiling (2 plain processes / loop): "
        f"{pool_speedup:.2f}x"
    )
    print(
        f"scheduler overhead per task (1 worker: wall per task less the task inside the "
        f"worker): {overhead * 1e3:.1f} ms = {100 * overhead / task_seconds['loop']:.1f} % of a "
        f"task (aim < 5 %)"
    )
    print(
        f"1 worker against the loop: {(one - loop) / n * 1e3:+.1f} ms per task "
        f"({100 * (one - loop) / loop:+.1f} %)"
    )


if __name__ == "__main__":
    main()
