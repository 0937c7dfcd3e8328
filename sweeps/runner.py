"""Running a sweep's tasks on Dask: a LocalCluster, a scheduler address, or in this process.

``run_sweep`` expands the variations into tasks, skips those already done
(rows of an earlier run, matched by the task key), and runs the rest with
Dask futures (``client.map`` then ``as_completed``), so each row is handed to
``on_row`` as soon as its task finishes. Only the scenario's YAML text travels
to a worker; ``run_task`` builds the diagram there. By default a LocalCluster
of worker processes, one per core, one thread each, without a dashboard;
``scheduler`` connects to a running cluster instead (its workers need
freeswing installed, and the model files of the scenarios at the same paths);
``workers=0`` runs the tasks one by one in this process, without Dask.
"""

from __future__ import annotations

import builtins
import contextlib
import json
import logging
import os
import sys
import threading
import typing
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import field

from freeswing.diagrams.scenario import (
    Scenario,
    check_scenario_argument,
    dump_scenario,
    with_value,
)
from freeswing.signals import Terminated, held
from freeswing.sweeps.tables import rows_table
from freeswing.sweeps.tasks import (
    RESULT_COLUMNS,
    ROW_OUTCOMES,
    column_kind,
    empty_row,
    run_task,
    yaml_key,
)
from freeswing.sweeps.variations import (
    Task,
    Variation,
    check_variations,
    combinations,
    expand,
)
from freeswing.systems.arguments import (
    Count,
    Range,
    check_arguments,
    check_count,
    check_fields,
    result_record,
    shown,
)
from freeswing.systems.dynamics import FreeswingError

DEFAULT_CONNECT_TIMEOUT = 10.0
# The longest wait for a scheduler (s): an hour is patience enough.
MAX_CONNECT_TIMEOUT = 3600.0
_DASK_LOGGERS = ("distributed", "tornado", "asyncio")


@typing.runtime_checkable
class _DaskClient(typing.Protocol):
    """What a sweep uses of a dask.distributed Client, as an annotation (importing
    distributed here would cost every command line its 1.5 s)."""

    def submit(self, *args, **kwargs): ...

    def map(self, *args, **kwargs): ...

    def close(self, *args, **kwargs): ...


_DaskClient.__name__ = _DaskClient.__qualname__ = "dask.distributed Client"


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@result_record("freeswing.sweeps.run_sweep()", frozen=False)
class SweepResult:
    """The rows of a sweep so far, in task order.

    Attributes:
        variations: what was varied.
        tasks: every task of the sweep.
        finished: task key -> row (``task``, the varied values, RESULT_COLUMNS).
        submitted: tasks this call ran (or handed to Dask).
        skipped: tasks already done before this call (resumed rows).
        interrupted: the run was stopped by Ctrl-C.
    """

    variations: list[Variation]
    tasks: list[Task]
    finished: dict = field(default_factory=dict)
    submitted: Count = 0
    skipped: Count = 0
    interrupted: bool = False

    def __post_init__(self):
        check_fields(self)

    @property
    def rows(self) -> list[dict]:
        """The finished rows, in the sweep's task order."""
        return [self.finished[t.key] for t in self.tasks if t.key in self.finished]

    @property
    def complete(self) -> bool:
        return len(self.finished) == len(self.tasks)

    def _check_rows(self, who: str) -> None:
        """Each finished row a mapping whose outcome is one of ROW_OUTCOMES."""
        for key, row in self.finished.items():
            outcome = row.get("outcome") if isinstance(row, dict) else None
            if not isinstance(outcome, str) or outcome not in ROW_OUTCOMES:
                got = shown(outcome) if isinstance(row, dict) else f"the row {shown(row)}"
                raise FreeswingError(
                    f"{who}: the outcome of task {shown(key)} must be one of "
                    f"{', '.join(ROW_OUTCOMES)}, got {got}"
                )

    def counts(self) -> dict[str, int]:
        """Finished rows per outcome (every outcome, zeros included)."""
        self._check_rows("SweepResult.counts()")
        counts = Counter(row["outcome"] for row in self.finished.values())
        return {outcome: counts.get(outcome, 0) for outcome in ROW_OUTCOMES}

    def table(self):
        """The finished rows as a pyarrow Table (``freeswing.sweeps.tables``)."""
        self._check_rows("SweepResult.table()")
        return rows_table(self.rows, self.variations)


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM: ``terminated``) stopped a sweep; ``result`` holds the finished rows."""

    def __init__(self, result: SweepResult, terminated: bool = False):
        super().__init__("the sweep was interrupted")
        self.result = result
        self.terminated = terminated


def _row(task: Task, result: dict) -> dict:
    row = {"task": task.key, **dict(task.values)}
    row.update({column: result.get(column) for column in RESULT_COLUMNS})
    return row


@contextlib.contextmanager
def _quiet_dask(level=logging.ERROR):
    """Dask's own log lines (worker start and stop, closing streams) kept off stderr."""
    loggers = [logging.getLogger(name) for name in _DASK_LOGGERS]
    saved = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(level)
    try:
        yield
    finally:
        for logger, old in zip(loggers, saved):
            logger.setLevel(old)


def connect(
    scheduler: str,
    *,
    timeout: typing.Annotated[
        float, Range(0.0, MAX_CONNECT_TIMEOUT, low_open=True)
    ] = DEFAULT_CONNECT_TIMEOUT,
):
    """A dask.distributed Client of a running scheduler that has at least one worker.

    Raises:
        FreeswingError: the scheduler cannot be reached, or has no worker,
            within ``timeout`` seconds.
    """
    with _quiet_dask():
        return _connect(scheduler, timeout)


def check_connect_timeout(timeout: float) -> float:
    """A finite timeout (s) above 0 and at most MAX_CONNECT_TIMEOUT."""
    if isinstance(timeout, bool) or not isinstance(timeout, int | float):
        raise FreeswingError(
            f"connect_timeout (--connect-timeout) must be a number of seconds, got {timeout!r}"
        )
    if not 0.0 < timeout <= MAX_CONNECT_TIMEOUT:
        raise FreeswingError(
            f"connect_timeout (--connect-timeout) must lie within 0..{MAX_CONNECT_TIMEOUT:g} s "
            f"(above 0), got {timeout!r}"
        )
    return float(timeout)


def _connect(scheduler: str, timeout: float):
    from distributed import Client
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    if not isinstance(scheduler, str):
        raise FreeswingError(
            f"scheduler (--scheduler) must be an address (tcp://host:8786), got {scheduler!r}"
        )
    timeout = check_connect_timeout(timeout)
    try:  # before a Client exists: a half-made one prints a traceback when collected
        scheme, location = parse_address(scheduler)
        get_backend(scheme)  # an unknown scheme is a ValueError
        if scheme not in ("tcp", "tls", "ucx", "ws", "wss"):
            raise ValueError(f"the {scheme}:// scheme reaches no scheduler outside this process")
        if scheme in ("tcp", "tls"):
            parse_host_port(location)
    except (ValueError, TypeError) as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise FreeswingError(f"--scheduler {scheduler!r} is not a Dask address: {reason}") from None
    if not _answers(scheduler, timeout):  # Client's own timeout misses a mute listener
        raise FreeswingError(
            f"cannot reach the Dask scheduler at {scheduler!r} within {timeout:g} s"
        )
    try:
        client = Client(scheduler, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError) as error:
        del error
        raise FreeswingError(
            f"cannot reach the Dask scheduler at {scheduler!r} within {timeout:g} s"
        ) from None
    except (ValueError, TypeError) as error:  # not an address
        reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise FreeswingError(f"--scheduler {scheduler!r} is not a Dask address: {reason}") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (OSError, TimeoutError):
        client.close()
        raise FreeswingError(
            f"the Dask scheduler at {scheduler!r} has no worker after {timeout:g} s"
        ) from None
    return client


def _answers(address: str, timeout: float) -> bool:
    """Whether a Dask comm at ``address`` completes its handshake within ``timeout`` s.

    A Client waits past its timeout, minutes or for ever, on a port that accepts a
    connection and never speaks Dask (an HTTP server, a mute listener); this
    handshake is bounded. It runs on a thread of its own, so that a caller's event
    loop (a notebook's) is not in the way.
    """
    import asyncio

    from distributed.comm import connect as comm_connect

    async def handshake():
        comm = await asyncio.wait_for(comm_connect(address, timeout=timeout), timeout)
        await comm.close()

    outcome = {}

    def attempt():
        try:
            asyncio.run(handshake())
            outcome["ok"] = True
        except Exception:  # OSError, TimeoutError, a closed comm: it did not answer
            outcome["ok"] = False

    with _quiet_dask(logging.CRITICAL):
        thread = threading.Thread(target=attempt, name="freeswing-dask-probe", daemon=True)
        thread.start()
        thread.join(timeout + 1.0)
    return outcome.get("ok", False)


def local_client(workers: int) -> _DaskClient:
    """A Client of a new LocalCluster: ``workers`` processes, one thread each, no dashboard.

    The scheduler of dask.distributed always opens an HTTP listener (port 8787
    by default, even without a dashboard); ours listens on 127.0.0.1 at a free
    port and serves no routes, so two sweeps never compete for a port.
    ``workers`` is 1 .. MAX_WORKERS.
    """
    workers = check_count("local_client(): workers", workers, minimum=1)
    if workers > MAX_WORKERS:
        raise FreeswingError(
            f"local_client(): workers {workers} is more processes than this machine runs "
            f"well ({MAX_WORKERS} at most: 4 per core)"
        )
    import dask
    from distributed import Client, LocalCluster

    cluster = client = None
    try:
        # The scheduler's start (State start, Scheduler at ...) is logged at INFO.
        with _quiet_dask(), dask.config.set({"distributed.scheduler.http.routes": []}):
            cluster = LocalCluster(
                n_workers=int(workers),
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                # Workers log only what is fatal: a task's error reaches its row, and a
                # heartbeat that outlives the scheduler at Ctrl-C would print a traceback.
                silence_logs=logging.CRITICAL,
                preload=["freeswing.sweeps.workers"],
            )
            client = Client(cluster, set_as_default=False)
        return client
    except BaseException:  # a Ctrl-C while it starts: close what has started
        if client is not None:
            close_client(client)
        _close_half_started_clusters()
        raise


def _close_half_started_clusters() -> None:
    """Closes the clusters a Ctrl-C caught while starting, before Python's exit does.

    dask.distributed closes every cluster it knows of at exit, and a cluster whose
    start was interrupted answers that with an AssertionError printed to stderr.
    """
    try:
        from distributed.deploy.spec import SpecCluster
    except ImportError:  # pragma: no cover
        return
    with _quiet_dask(logging.CRITICAL):
        for cluster in list(getattr(SpecCluster, "_instances", ())):
            with contextlib.suppress(BaseException):
                cluster.close(timeout=2)
            with contextlib.suppress(BaseException):
                SpecCluster._instances.discard(cluster)


def _progress_bar(total: int, done: int, enabled: bool):
    from tqdm import tqdm

    label = "sweep" if not done else f"sweep ({done} done before)"
    return tqdm(
        total=total,
        desc=label,
        unit="task",
        disable=not enabled,
        file=sys.stderr,
        mininterval=0.2 if sys.stderr.isatty() else 10.0,
        dynamic_ncols=True,
    )


def _postfix(result: SweepResult) -> str:
    return ", ".join(f"{k}={n}" for k, n in result.counts().items() if n)


# The most LocalCluster worker processes: 4 per core.
MAX_WORKERS = 4 * (os.cpu_count() or 1)


def check_workers(workers: int | None) -> None:
    """Refuses a LocalCluster size that is not 0 (in this process) .. MAX_WORKERS (or None)."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise FreeswingError(f"workers must be a whole number or None, got {workers!r}")
    if workers < 0:
        raise FreeswingError(
            f"workers (--workers) must be 0 (in this process) or more, got {workers}"
        )
    if workers > MAX_WORKERS:
        raise FreeswingError(
            f"workers (--workers) {workers} is more processes than this machine runs well "
            f"({MAX_WORKERS} at most: 4 per core)"
        )


def _canonical(value) -> str:
    """A value as JSON text (keys sorted), or its repr when it is not JSON data."""
    try:
        return json.dumps(value, sort_keys=True)
    except (TypeError, ValueError):
        return repr(value)


def _check_tasks(
    base: Scenario, variations: list[Variation], tasks: list[Task], *, zip: bool = False
) -> None:
    """Refuses ``tasks`` that are not ``expand(base, variations, zip=zip)``, in one sentence.

    Every task must vary the variations' keys, in their order, to the values of its
    place in the sweep (the product, or with ``zip`` the values side by side), be
    known by the key of its YAML text, and the first must be ``base`` with its values
    set (which another base scenario is not). This costs a hash per task and one
    task's preparation, not the whole expansion the caller saved.
    """
    keys = [v.key for v in variations]
    expected = combinations(variations, zip=zip)
    where = "run_sweep(): tasks are not those of the variations (expand(base, variations))"
    for task in tasks:
        pairs = task.values
        varied = [pair[0] if isinstance(pair, tuple) and len(pair) == 2 else pair for pair in pairs]
        if varied != keys:
            raise FreeswingError(
                f"{where}: task {task.index} varies {_pairs_text(pairs) or 'nothing'}, the "
                f"variations {_values_text(variations)}"
            )
    if len(tasks) != len(expected):
        raise FreeswingError(
            f"{where}: they are {len(tasks)} tasks, the variations give {len(expected)} "
            f"({_values_text(variations)})"
        )
    seen = set()
    for index, (task, values) in enumerate(builtins.zip(tasks, expected)):
        if task.index != index:
            raise FreeswingError(f"{where}: task {index} of the list has the index {task.index}")
        for (key, got), want in builtins.zip(task.values, values):
            if _canonical(got) != _canonical(want):
                raise FreeswingError(
                    f"{where}: task {index} has {key}={_canonical(got)}, the variations give "
                    f"{key}={_canonical(want)} there ({_values_text(variations)})"
                )
        if task.key != yaml_key(task.yaml):
            raise FreeswingError(
                f"{where}: task {index}'s key {task.key!r} is not the key of its YAML text "
                f"({yaml_key(task.yaml)!r})"
            )
        if task.key in seen:
            raise FreeswingError(f"{where}: task {index} is an earlier task again ({task.key})")
        seen.add(task.key)
    if tasks:
        scenario = base
        for variation, (_, value) in builtins.zip(variations, tasks[0].values):
            scenario = with_value(scenario, variation.key, value)
        if dump_scenario(scenario) != tasks[0].yaml:
            raise FreeswingError(
                f"{where}: task 0 is not the base scenario {base.name!r} with its values set "
                "(tasks of another base scenario?)"
            )


def _pairs_text(pairs) -> str:
    """A task's values as ``key=value, ...``."""
    return ", ".join(
        f"{pair[0]}={_canonical(pair[1])}"
        if isinstance(pair, tuple) and len(pair) == 2
        else _canonical(pair)
        for pair in pairs
    )


def _values_text(variations: list[Variation]) -> str:
    """``key = a, b, c; key2 = ...``, each list cut after 6 values."""
    parts = []
    for v in variations:
        labels = list(v.labels[:6]) + (["..."] if len(v.labels) > 6 else [])
        parts.append(f"{v.key} = {', '.join(labels)}")
    return "; ".join(parts)


def run_sweep(
    base: Scenario,
    variations: list[Variation],
    *,
    zip: bool = False,
    client: _DaskClient | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    done: Sequence[dict] = (),
    on_row: Callable[[dict, SweepResult], None] | None = None,
    progress: bool = False,
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT,
    tasks: list[Task] | None = None,
) -> SweepResult:
    """Runs every task of a sweep that is not done yet; returns all finished rows.

    Args:
        base: the base Scenario.
        variations: Variation objects (``parse_vary``).
        zip: values side by side instead of their product.
        client: a dask.distributed Client to run on (left open).
        workers: LocalCluster worker processes (default: one per core);
            0 runs the tasks in this process, one by one, without Dask.
        scheduler: the address of a running Dask scheduler (tcp://host:8786).
        done: rows of an earlier run of the same sweep; tasks whose key they
            hold are not run again.
        on_row: called as ``on_row(row, result)`` after each finished task.
        progress: a tqdm bar on stderr (rate, ETA, rows per outcome).
        connect_timeout: seconds to reach ``scheduler``.
        tasks: ``expand(base, variations, zip=zip)``, when the caller has
            expanded them already.

    Raises:
        FreeswingError: bad variations (before any work), or an unreachable
            scheduler.
        SweepInterrupted: Ctrl-C; its ``result`` holds the finished rows.
    """
    # run_sweep checks its own arguments (check_arguments skips it): its sentences name
    # what each argument must be the way a sweep's user reads them.
    check_scenario_argument(base, "run_sweep")
    variations = check_variations(variations, "run_sweep")
    check_workers(workers)
    if scheduler is not None and not isinstance(scheduler, str):
        raise FreeswingError(
            f"scheduler (--scheduler) must be an address (tcp://host:8786), got {scheduler!r}"
        )
    check_connect_timeout(connect_timeout)
    if on_row is not None and not callable(on_row):
        raise FreeswingError(f"on_row must be a function on_row(row, result), got {on_row!r}")
    if client is not None and scheduler is not None:
        raise FreeswingError("give a Dask client or a scheduler address, not both")
    if workers is not None and (client is not None or scheduler is not None):
        raise FreeswingError(
            "workers (--workers) is for the LocalCluster; a running cluster has its own"
        )
    if not isinstance(zip, bool):
        raise FreeswingError(f"zip must be true or false, got {zip!r}")
    if not isinstance(progress, bool):
        raise FreeswingError(f"progress must be true or false, got {progress!r}")
    if client is not None and not isinstance(client, _DaskClient):
        raise FreeswingError(
            f"client must be a dask.distributed Client (or give scheduler=), got {client!r}"
        )
    if isinstance(done, str | bytes) or not hasattr(done, "__iter__"):
        raise FreeswingError(f"done must be a list of rows (mappings), got {done!r}")
    done = list(done)
    if not all(isinstance(row, dict) for row in done):
        raise FreeswingError("done must be a list of rows (mappings, as results.json holds)")
    for row in done:  # a row of another task is not this sweep's; one of no task is no row
        if "task" not in row:
            raise FreeswingError(
                f"done: each row names its task (the key results.json holds), got a row "
                f"without one: {shown(row)}"
            )
    if tasks is not None:
        if isinstance(tasks, str | bytes) or not hasattr(tasks, "__iter__"):
            raise FreeswingError(f"tasks must be a list of Tasks (expand), got {tasks!r}")
        tasks = list(tasks)
        if not all(isinstance(t, Task) for t in tasks):
            raise FreeswingError("tasks must be a list of Tasks (expand(base, variations))")
        _check_tasks(base, variations, tasks, zip=zip)
    tasks = expand(base, variations, zip=zip) if tasks is None else tasks
    result = SweepResult._make(variations=variations, tasks=tasks)
    by_key = {t.key: t for t in tasks}
    for row in done:
        key = row.get("task")
        task = by_key.get(key) if isinstance(key, str) else None  # rows of other tasks: not ours
        if task is not None:
            outcome = row.get("outcome")
            if not isinstance(outcome, str) or outcome not in ROW_OUTCOMES:
                raise FreeswingError(
                    f"run_sweep(): done: the outcome of task {shown(task.key)} must be one of "
                    f"{', '.join(ROW_OUTCOMES)}, got {shown(outcome)}"
                )
            for column in RESULT_COLUMNS:  # what a real row holds (run_task, empty_row)
                value = row.get(column)
                kind = column_kind(column, value)
                if kind is not None:
                    raise FreeswingError(
                        f"run_sweep(): done: the {column} of task {shown(task.key)} must be "
                        f"{kind}, got {shown(value)}"
                    )
            result.finished[task.key] = _row(task, row)
    result.skipped = len(result.finished)
    todo = [t for t in tasks if t.key not in result.finished]
    if not todo:
        return result

    def finish(task, row, bar):
        result.finished[task.key] = _row(task, row)
        bar.set_postfix_str(_postfix(result), refresh=False)
        bar.update()
        if on_row is not None:
            on_row(result.finished[task.key], result)

    if workers == 0:
        with _progress_bar(len(todo), result.skipped, progress) as bar:
            try:
                for task in todo:
                    result.submitted += 1
                    finish(task, run_task(task.yaml), bar)
            except KeyboardInterrupt as interrupt:
                result.interrupted = True
                raise SweepInterrupted(result, isinstance(interrupt, Terminated)) from None
        return result
    with _quiet_dask():
        own = client is None
        if scheduler is not None:
            client = _connect(scheduler, connect_timeout)
        elif client is None:
            # A Ctrl-C while the workers start makes Dask log the nannies' failure with
            # its traceback (at ERROR): the interrupt is the one line said.
            with _quiet_dask(logging.CRITICAL):
                client = local_client(workers or default_workers())
        try:
            with _progress_bar(len(todo), result.skipped, progress) as bar:
                _run_on(client, todo, result, finish, bar)
        except KeyboardInterrupt as interrupt:
            result.interrupted = True
            with _quiet_dask(logging.CRITICAL), held():
                if own:
                    _close(client)
                own = False
            raise SweepInterrupted(result, isinstance(interrupt, Terminated)) from None
        finally:
            if own:
                _close(client)
    return result


def _run_on(client, todo, result, finish, bar):
    from distributed import as_completed

    by_key = {f"freeswing-task-{t.key}": t for t in todo}
    futures = client.map(run_task, [t.yaml for t in todo], key=list(by_key))
    result.submitted += len(futures)
    try:
        for future in as_completed(futures, loop=client.loop):
            task = by_key[future.key]
            try:
                row = future.result()
            except Exception as error:  # the worker died, or could not load the task
                text = str(error).strip().splitlines()[0] if str(error).strip() else ""
                message = f"{type(error).__name__}: {text}" if text else type(error).__name__
                row = empty_row(task.key, "error", message)
            future.release()
            finish(task, row, bar)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel([f for f in futures if not f.done()])
        raise


def close_client(client: _DaskClient) -> None:
    """Closes a Client and, when it has one, its (local) cluster, quietly."""
    with _quiet_dask(logging.CRITICAL):
        _close(client)


def _close(client):
    cluster = getattr(client, "cluster", None)
    with contextlib.suppress(Exception):
        client.close(timeout=5)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=5)


# run_sweep checks each of its arguments itself, in its own sentences (see its first lines).
check_arguments(globals(), skip=("run_sweep",))
