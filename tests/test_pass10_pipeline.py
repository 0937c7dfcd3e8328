"""Pass 10 of the review, the pipeline: a sweep's tasks, the kinds of output folder, a
variation's labels and an interrupted reproduce.

- ``run_sweep(..., tasks=...)`` refuses tasks that are not those of its variations (their
  keys, values, order, YAML or base scenario) before any task runs, and ``done`` rows whose
  outcome is not one;
- a sweep refuses a folder that holds a run's output (or reproduce's folders), and a run a
  folder that holds a sweep's, leaving it byte for byte as it was;
- a Variation's labels are the text parse_vary makes of its values (where the value decides
  it), one per value and distinct;
- a reproduce interrupted before any figure's folder is whole leaves no folder it made.
"""

import dataclasses
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from cli_helpers import FREESWING, assert_one_sentence, freeswing
from refusals import remade

from freeswing.diagrams.scenario import shipped_scenario, with_value
from freeswing.scenarios.output import OutputFolder
from freeswing.sweeps import runner, variations
from freeswing.sweeps import tasks as sweep_tasks
from freeswing.sweeps.variations import Variation, expand, parse_vary
from freeswing.systems.dynamics import FreeswingError

FIGURE7 = shipped_scenario("figure7")
T_FINAL = "path.t_final=0.3,0.4"


def _tree(folder: Path) -> dict:
    """Every file and folder under ``folder`` (hidden ones too): its bytes, or None."""
    return {
        p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


# 1. run_sweep's tasks must be those of its variations ------------------------------------


@pytest.fixture
def ran(monkeypatch):
    """The YAML texts of the tasks run_sweep runs (each a row of outcome error, at once)."""
    texts = []

    def task(scenario_yaml):
        texts.append(scenario_yaml)
        return sweep_tasks.empty_row(sweep_tasks.yaml_key(scenario_yaml), "error", "not run")

    monkeypatch.setattr(runner, "run_task", task)
    return texts


def _refused(ran, tasks, needle, vary=T_FINAL, **kwargs):
    with pytest.raises(FreeswingError) as refusal:
        runner.run_sweep(FIGURE7, [parse_vary(vary)], workers=0, tasks=tasks, **kwargs)
    message = str(refusal.value)
    assert "\n" not in message
    assert needle in message, message
    assert ran == []  # before any task ran
    return message


def test_tasks_of_another_key_are_refused_before_any_task_runs(ran):
    kp = expand(FIGURE7, [parse_vary("controller.kp=1,2,3")])
    message = _refused(ran, kp, "task 0 varies controller.kp=1")
    assert message.startswith("run_sweep(): tasks are not those of the variations")
    assert message.endswith("the variations path.t_final = 0.3, 0.4")


def test_tasks_of_other_values_or_counts_or_order_are_refused(ran):
    good = expand(FIGURE7, [parse_vary(T_FINAL)])
    _refused(
        ran,
        expand(FIGURE7, [parse_vary("path.t_final=0.3,0.5")]),
        "task 1 has path.t_final=0.5, the variations give path.t_final=0.4 there",
    )
    _refused(ran, good[:1], "they are 1 tasks, the variations give 2 (path.t_final = 0.3, 0.4)")
    _refused(ran, good[::-1], "task 0 of the list has the index 1")
    renumbered = [remade(t, index=i) for i, t in enumerate(good[::-1])]
    _refused(ran, renumbered, "task 0 has path.t_final=0.4, the variations give path.t_final=0.3")
    _refused(ran, [good[0], good[0]], "task 1 of the list has the index 0")
    # A task whose YAML is not the one its key names (the YAML is what a worker runs):
    # Task() itself refuses one (pass 11), so it is changed behind its checks here.
    with pytest.raises(FreeswingError, match=r"Task\(\): key .* is not the key of its YAML"):
        remade(good[1], yaml=good[1].yaml.replace("0.4", "0.45"))
    edited = remade(good[1])
    object.__setattr__(edited, "yaml", good[1].yaml.replace("0.4", "0.45"))
    _refused(ran, [good[0], edited], f"task 1's key '{good[1].key}' is not the key of its YAML")
    # Zip and product give other tasks of the same variations.
    pair = [parse_vary("path.t_final=0.3,0.4"), parse_vary("controller.kp=1,2")]
    product = expand(FIGURE7, pair)
    with pytest.raises(FreeswingError, match=r"they are 4 tasks, the variations give 2"):
        runner.run_sweep(FIGURE7, pair, zip=True, workers=0, tasks=product)
    assert ran == []


def test_tasks_of_another_base_scenario_are_refused(ran):
    other = with_value(FIGURE7, "controller.kp", 123.0)
    _refused(
        ran,
        expand(other, [parse_vary(T_FINAL)]),
        f"task 0 is not the base scenario {FIGURE7.name!r} with its values set",
    )


def test_done_rows_whose_outcome_is_not_one_are_refused_before_any_task_runs(ran):
    good = expand(FIGURE7, [parse_vary(T_FINAL)])
    message = _refused(
        ran, None, "got 'exploded'", done=[{"task": good[0].key, "outcome": "exploded"}]
    )
    assert message.startswith(f"run_sweep(): done: the outcome of task '{good[0].key}' must be")


def test_the_tasks_of_the_variations_are_taken_and_run_with_their_rows(ran):
    good = expand(FIGURE7, [parse_vary(T_FINAL)])
    done = [{"task": good[0].key, "outcome": "completed", "message": "earlier"}]
    result = runner.run_sweep(FIGURE7, [parse_vary(T_FINAL)], workers=0, tasks=good, done=done)
    assert ran == [good[1].yaml]  # the one not done, and only it
    assert [row["path.t_final"] for row in result.rows] == [0.3, 0.4]
    assert [row["outcome"] for row in result.rows] == ["completed", "error"]
    table = result.table()
    assert table.column("path.t_final").to_pylist() == [0.3, 0.4]
    # The same with the tasks left to run_sweep, and with zip's own tasks.
    pair = [parse_vary("path.t_final=0.3,0.4"), parse_vary("controller.kp=1,2")]
    zipped = runner.run_sweep(
        FIGURE7, pair, zip=True, workers=0, tasks=expand(FIGURE7, pair, zip=True)
    )
    assert [(r["path.t_final"], r["controller.kp"]) for r in zipped.rows] == [(0.3, 1), (0.4, 2)]


# 2. the kinds of output folder -------------------------------------------------------------


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """A run's folder, a sweep's folder and a collection of folders (an index summary.json
    of reproduce and a run's folder inside), each made by the commands."""
    root = tmp_path_factory.mktemp("kinds")
    run = root / "run"
    made = freeswing("run", "figure7", "--set", "path.t_final=0.3", "--out", run, "--quiet")
    assert made.code == 0, made.err
    sweep = root / "sweep"
    made = freeswing("sweep", "figure7", "--vary", T_FINAL, "--workers", "0", "--out", sweep,
                     "--quiet")  # fmt: skip
    assert made.code == 0, made.err
    collection = root / "collection"
    inner = collection / "figure7"
    made = freeswing("run", "figure7", "--set", "path.t_final=0.3", "--out", inner, "--quiet")
    assert made.code == 0, made.err
    index = {"freeswing_command": "reproduce", "outcome": "completed", "figures": []}
    (collection / "summary.json").write_text(json.dumps(index))
    return {"run": run, "sweep": sweep, "collection": collection}


def _left_as_it_was(folder: Path, command):
    before, beside = _tree(folder), sorted(p.name for p in folder.parent.iterdir())
    result = freeswing(*command)
    assert _tree(folder) == before
    assert sorted(p.name for p in folder.parent.iterdir()) == beside
    return result


@pytest.mark.parametrize("workers", ["0", "1"])
def test_a_sweep_refuses_a_folder_that_holds_a_run(folders, workers):
    out = folders["run"]
    result = _left_as_it_was(
        out, ["sweep", "figure7", "--vary", T_FINAL, "--workers", workers, "--out", out]
    )
    assert_one_sentence(result, f"--out {str(out)!r} holds a run's output, not a sweep: ")
    assert "`freeswing run` wrote it" in result.err


def test_a_run_refuses_a_folder_that_holds_a_sweep(folders):
    out = folders["sweep"]
    for command in ("run", "track"):
        argv = [command, *(["figure7"] if command == "run" else []), "--out", out, "--quiet"]
        result = _left_as_it_was(out, argv)
        assert_one_sentence(result, f"--out {str(out)!r} holds a sweep's output, not a run: ")
        assert "`freeswing sweep` wrote it" in result.err


def test_a_collection_of_folders_is_refused_by_a_run_and_a_sweep(folders):
    out = folders["collection"]
    result = _left_as_it_was(out, ["run", "figure7", "--out", out, "--quiet"])
    assert_one_sentence(result, "holds a collection of output folders, not a run: ")
    result = _left_as_it_was(out, ["sweep", "figure7", "--vary", T_FINAL, "--workers", "0",
                                   "--out", out])  # fmt: skip
    assert_one_sentence(result, "holds a collection of output folders, not a sweep: ")


@pytest.mark.parametrize("kind", ["run", "sweep"])
def test_reproduce_refuses_a_folder_that_holds_one_run_or_sweep(folders, kind):
    out = folders[kind]
    result = _left_as_it_was(out, ["reproduce", "--out", out, "--quiet"])
    name = {"run": "a run's output", "sweep": "a sweep's output"}[kind]
    assert_one_sentence(result, f"holds {name}, not a collection: ")


def test_a_folder_of_its_own_kind_is_still_taken(folders, tmp_path):
    """A sweep resumes its own folder; a run replaces a run's; both fill an empty folder."""
    again = freeswing("sweep", "figure7", "--vary", T_FINAL, "--workers", "0", "--out",
                      folders["sweep"], "--quiet")  # fmt: skip
    assert again.code == 0, again.err
    assert "2 tasks (0 run, 2 resumed)" in again.out
    run = tmp_path / "run"
    run.mkdir()
    for t_final in ("0.3", "0.4"):
        made = freeswing("run", "figure7", "--set", f"path.t_final={t_final}", "--out", run,
                         "--quiet")  # fmt: skip
        assert made.code == 0, made.err
    assert json.loads((run / "summary.json").read_text())["freeswing_command"] == "run"
    assert "t_final: 0.4" in (run / "scenario.yaml").read_text()
    assert {k: OutputFolder.kind_of(p) for k, p in folders.items()} == {
        "run": "run",
        "sweep": "sweep",
        "collection": "collection",
    }
    assert OutputFolder.kind_of(tmp_path / "nothing") is None


# 3. a Variation's labels ---------------------------------------------------------------------


def test_labels_that_are_not_their_values_are_refused():
    with pytest.raises(FreeswingError) as refusal:
        Variation(key="path.t_final", values=(0.3, 0.4), labels=("0.5", "0.6"))
    assert str(refusal.value) == (
        "Variation(): the label of the value 0.3 of path.t_final must be '0.3' (the text "
        "parse_vary makes of it), got '0.5'"
    )
    cases = [
        ((0.3, 0.4), ("0.3", "0.5"), "value 0.4 of k must be '0.4'"),
        ((1, 2), ("1", "2.0"), "value 2 of k must be '2'"),
        ((True, False), ("True", "false"), "value true of k must be 'true'"),
        (("vertical",), ("horizontal",), "value \"vertical\" of k must be 'vertical'"),
        (({"_tag": "!LinePath"},), ("CirclePath",), "must be 'LinePath'"),
    ]
    for values, labels, needle in cases:
        with pytest.raises(FreeswingError, match=re.escape(needle)):
            Variation("k", values, labels)


def test_labels_of_lists_and_mappings_are_free_text_but_one_each_and_distinct():
    free = Variation("k", ([0.5, 0], {"_tag": "!CirclePath", "radius": 1}), ("a", "b"))
    assert free.labels == ("a", "b")
    with pytest.raises(FreeswingError, match=r"one label per value"):
        Variation("k", ([0.5, 0], [1, 0]), ("a",))
    with pytest.raises(
        FreeswingError,
        match=re.escape("--vary k: the values [0.5, 0] and [1, 0] have the same label 'a'"),
    ):
        Variation("k", ([0.5, 0], [1, 0]), ("a", "a"))
    # 1 and 1.0 are two values to JSON, one label to a table: refused where they enter.
    with pytest.raises(FreeswingError, match=r"the values 1 and 1\.0 have the same label '1'"):
        parse_vary("path.t_final=1,1.0")


@pytest.mark.parametrize(
    "text, labels",
    [
        ("path.t_final=0.3:0.5:3", ("0.3", "0.4", "0.5")),
        ("initial.passive_angle_deg=0:330:12", tuple(str(30 * i) for i in range(12))),
        ("model.plane=horizontal,vertical", ("horizontal", "vertical")),
        ("path=!LinePath {},!CirclePath {radius: 1}", ("LinePath", "!CirclePath {radius: 1}")),
        ("initial.tip_offset=[0.5, 0],[0,  1]", ("[0.5, 0]", "[0,  1]")),
        ("x=true,false", ("true", "false")),
        ("path.t_final=0.1,1e-3", ("0.1", "0.001")),
    ],
)
def test_parse_vary_labels_are_taken_back(text, labels):
    variation = parse_vary(text)
    assert variation.labels == labels
    again = Variation(variation.key, variation.values, variation.labels, variation.spec)
    assert again == variation
    firsts = dataclasses.replace(variation, values=variation.values[:1], labels=labels[:1])
    assert firsts.labels == labels[:1]


def test_the_label_rule_is_the_one_parse_vary_uses():
    for value in (0.1 + 0.2, 1e-300, 2.5, -3, "x", False, {"_tag": "!LinePath"}):
        assert variations._label(value, "written") == variations._value_label(value)
    assert variations._label([1, 2], "[1,2]") == "[1,2]"
    assert variations._value_label(0.1 + 0.2) == "0.30000000000000004"


# 4. an interrupted reproduce leaves nothing new ---------------------------------------------


def _interrupt_reproduce(out: Path, *, after: float | None = None):
    """Runs reproduce into ``out`` and sends SIGINT ``after`` seconds, or (None) as soon as
    the first figure's hidden staging folder appears beside its folder (while it writes)."""
    process = subprocess.Popen(
        [FREESWING, "reproduce", "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        if after is not None:
            time.sleep(after)
        else:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and process.poll() is None:
                if out.is_dir() and any(p.name.startswith(".figure2.") for p in out.iterdir()):
                    break
                time.sleep(0.002)
            else:
                pytest.fail("reproduce never began to write Figure 2")
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    return process.returncode, err


@pytest.mark.long
@pytest.mark.parametrize("after", [3.0, None])
def test_an_interrupted_reproduce_leaves_no_new_folder(tmp_path, after):
    out = tmp_path / "new" / "reproduce"
    code, err = _interrupt_reproduce(out, after=after)
    assert code == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    if lines[0] == "freeswing: interrupted; nothing was written":
        assert list(tmp_path.iterdir()) == []  # neither --out nor the parent it made
    else:  # a machine fast enough to finish Figure 2 first: named, and whole
        assert lines[0].startswith("freeswing: interrupted; the 1 folders it finished"), err
        assert sorted(p.name for p in out.iterdir()) == ["figure2"]
        assert json.loads((out / "figure2" / "summary.json").read_text())["outcome"]


@pytest.mark.long
def test_an_interrupted_reproduce_leaves_an_existing_folder_as_it_was(tmp_path):
    out = tmp_path / "reproduce"
    out.mkdir()
    code, err = _interrupt_reproduce(out)
    assert code == 130, err
    assert err.strip().splitlines() == ["freeswing: interrupted; nothing was written"], err
    assert list(tmp_path.iterdir()) == [out] and list(out.iterdir()) == []


def _one_job(monkeypatch, job):
    from freeswing.scenarios import reproduce

    monkeypatch.setattr(reproduce, "figure_jobs", lambda: [("figure2", "a job", job, ())])


@pytest.mark.parametrize(
    "raised, code, line",
    [
        (KeyboardInterrupt(), 130, "freeswing: interrupted; nothing was written"),
        # What matplotlib's Agg backend makes of a Ctrl-C while it is first imported.
        ("import", 130, "freeswing: interrupted; nothing was written"),
        (FreeswingError("Figure 2 did not complete: x"), 2, "freeswing: error: Figure 2 did"),
    ],
)
def test_a_reproduce_that_ends_while_it_writes_leaves_no_new_folder(
    monkeypatch, tmp_path, raised, code, line
):
    """The first figure's folder is being written (its hidden staging folder is there) when
    the interrupt, or an error, comes: neither --out nor the parents it made stay."""
    out = tmp_path / "new" / "reproduce"

    def job(args, cache, shared):
        staging = out / f".figure2.{os.getpid()}.abc_123.new"
        staging.mkdir(parents=True)  # as OutputFolder.write would, then the signal
        (staging / "figure.png").write_bytes(b"half")
        if raised == "import":
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as interrupt:
                raise ImportError("initialization failed") from interrupt
        raise raised

    _one_job(monkeypatch, job)
    result = freeswing("reproduce", "--out", out, "--quiet")
    assert result.code == code, result.err
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(line), result.err
    assert list(tmp_path.iterdir()) == []


def test_a_reproduce_that_ends_leaves_what_is_not_its_own(monkeypatch, tmp_path):
    """Another process's staging folder (or any other entry) in the new --out stays, and so
    does the folder; only this process's staging folder goes."""
    out = tmp_path / "reproduce"
    other = out / ".figure2.1.xyz.new"

    def job(args, cache, shared):
        (out / f".figure2.{os.getpid()}.abc.new").mkdir(parents=True)
        other.mkdir()
        raise KeyboardInterrupt

    _one_job(monkeypatch, job)
    result = freeswing("reproduce", "--out", out, "--quiet")
    assert result.code == 130, result.err
    assert [p.name for p in tmp_path.iterdir()] == ["reproduce"]
    assert [p.name for p in out.iterdir()] == [other.name]


def test_done_rows_of_other_tasks_are_not_taken_whatever_their_task_is(ran):
    good = expand(FIGURE7, [parse_vary(T_FINAL)])
    done = [{"task": ["not", "a", "key"], "outcome": "completed"}]  # (one of no task: refused)
    done.append({"task": "0123456789abcdef", "outcome": "exploded"})
    result = runner.run_sweep(FIGURE7, [parse_vary(T_FINAL)], workers=0, done=done)
    assert ran == [t.yaml for t in good] and result.skipped == 0
