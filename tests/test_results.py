"""The result records: what one function computed, so only that function makes one.

A Run says what the simulation of its scenario logged, a map what det(D D^T) is on
its grid; no check of the record alone could confirm either. So building one by hand,
or changing one with ``dataclasses.replace``, is one FreeswingError sentence naming the
function to call; copying and pickling still work
(a Run's Drake Diagram is shared by a deep copy and left out of a pickle)."""

import copy
import dataclasses
import importlib
import inspect
import pickle
import pkgutil

import numpy as np
import pytest

from freeswing.analysis.certify import certify_path
from freeswing.analysis.regions import region_map_for_arm
from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.scenario import shipped_scenario, with_value
from freeswing.runner import run
from freeswing.sweeps import expand, parse_vary
from freeswing.systems import calc_decoupling_terms
from freeswing.systems.arguments import FreeswingError

# Each result record and the function that makes it (the sentence names it).
MADE_BY = {
    "Run": "freeswing.runner.run()",
    "Log": "freeswing.runner.run() (a Run's log)",
    "SweepResult": "freeswing.sweeps.run_sweep()",
    "Task": "freeswing.sweeps.expand()",
    "SingularityMap": "freeswing.analysis.singularity_map()",
    "RegionMap": "freeswing.analysis.cartesian_regions()",
    "PathCertificate": "freeswing.analysis.certify_path()",
    "ScenarioCertificate": "freeswing.analysis.certify.check_scenario()",
    "DecouplingTerms": "freeswing.systems.calc_decoupling_terms()",
}


LAYERS = (
    "systems",
    "diagrams",
    "analysis",
    "runner",
    "sweeps",
    "experiments",
    "plots",
    "scenarios",
)


def _result_classes() -> dict:
    """Every class of the package that only its producer makes, by name."""
    found = {}
    for layer in LAYERS:
        package = importlib.import_module(f"freeswing.{layer}")
        for info in pkgutil.walk_packages(package.__path__, f"{package.__name__}."):
            module = importlib.import_module(info.name)
            for name, obj in vars(module).items():
                if inspect.isclass(obj) and obj.__module__ == info.name and "made_by" in vars(obj):
                    found[name] = obj
    assert len(found) >= 1
    return found


RESULTS = _result_classes()


def _sentence(name: str) -> str:
    made_by = MADE_BY[name]
    return (
        f"{name} is the result of {made_by}; it is not built or changed by hand "
        f"(dataclasses.replace included): call {made_by}"
    )


def test_the_result_records_are_these():
    assert sorted(RESULTS) == sorted(MADE_BY)
    assert {name: cls.made_by for name, cls in RESULTS.items()} == MADE_BY


@pytest.mark.parametrize("name", sorted(MADE_BY))
@pytest.mark.parametrize("arguments", [(), (1, 2), ("x",)], ids=["none", "two", "text"])
def test_building_a_result_by_hand_is_one_sentence(name, arguments):
    with pytest.raises(FreeswingError) as refusal:
        RESULTS[name](*arguments, unknown_keyword=None)
    assert str(refusal.value) == _sentence(name)


@pytest.fixture(scope="module")
def made():
    """One record of each kind, as its producer made it."""
    short = with_value(shipped_scenario("figure7"), "path.t_final", 0.05)
    done = run(dataclasses.replace(short, certify="record"))
    regions = region_map_for_arm(preset(), resolution_deg=10.0)
    plant, arm = make_arm_plant(preset())
    records = {
        "Run": done,
        "Log": done.log,
        "ScenarioCertificate": done.certificate,
        "Task": expand(short, [parse_vary("path.t_final=0.05,0.06")])[0],
        "SingularityMap": regions.singularity_map,
        "RegionMap": regions,
        "PathCertificate": certify_path(regions, np.array([[1.5, 0.0], [1.6, 0.1]])),
        "DecouplingTerms": calc_decoupling_terms(
            plant, plant.CreateDefaultContext(), arm.end_effector
        ),
    }
    return records


def test_changing_a_result_is_one_sentence_and_copies_still_work(made):
    assert made["ScenarioCertificate"] is not None
    for name, record in made.items():
        assert type(record).__name__ == name
        first = dataclasses.fields(record)[0].name
        with pytest.raises(FreeswingError) as refusal:
            dataclasses.replace(record, **{first: getattr(record, first)})
        assert str(refusal.value) == _sentence(name), name
        for again in (copy.copy(record), copy.deepcopy(record), pickle.loads(pickle.dumps(record))):
            assert type(again) is type(record)
            assert repr(again) == repr(record), name


def test_a_runs_copies_share_its_diagram_and_its_pickle_leaves_it_out(made):
    done = made["Run"]
    assert done.diagram is not None
    deep = copy.deepcopy(done)
    assert deep.diagram is done.diagram and deep.log is not done.log
    assert np.array_equal(deep.log.q, done.log.q) and deep.summary == done.summary
    unpickled = pickle.loads(pickle.dumps(done))
    assert unpickled.diagram is None and done.diagram is not None
    assert np.array_equal(unpickled.tip, done.tip) and unpickled.summary == done.summary


def test_the_producer_still_checks_what_it_makes(made):
    """``_make`` runs the record's own checks (an assertion on its producer)."""
    log = made["Log"]
    values = {f.name: getattr(log, f.name) for f in dataclasses.fields(log)}
    with pytest.raises(FreeswingError, match=r"^Log\(\): "):
        type(log)._make(**{**values, "q": log.q * np.nan})
    assert type(log)._make(**values).q.shape == log.q.shape
