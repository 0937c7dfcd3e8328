"""The house: each layer imports only those below it, no module cycle, one Simulator.

Read from the source (an AST walk of every module of the package), not from a
running interpreter, so a lazy import inside a function counts too.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# Folder -> subpackage, bottom layer first. A module may import its own layer and the
# layers below; "freeswing" is the root package (package/), whose records module is a
# leaf and whose __main__ is the command line's entry.
LAYERS = [
    ("systems", "freeswing.systems"),
    ("diagrams", "freeswing.diagrams"),
    ("analysis", "freeswing.analysis"),
    ("runner", "freeswing.runner"),
    ("sweeps", "freeswing.sweeps"),
    ("experiments", "freeswing.experiments"),
    ("plots", "freeswing.plots"),
    ("scenarios", "freeswing.scenarios"),
]
RANK = {package: rank for rank, (_, package) in enumerate(LAYERS)}
# The file formats and the signal handling import nothing of freeswing; the root's
# __init__ is a docstring, its entry and __main__ load the command line.
LEAVES = ("freeswing.records", "freeswing.signals")
RANK.update(dict.fromkeys(LEAVES, -1))
RANK["freeswing"] = len(LAYERS)


def modules() -> dict[str, Path]:
    found = {"freeswing": ROOT / "package" / "__init__.py"}
    for path in (ROOT / "package").glob("*.py"):
        if path.stem != "__init__":
            found[f"freeswing.{path.stem}"] = path
    for folder, package in LAYERS:
        for path in (ROOT / folder).glob("*.py"):
            found[package if path.stem == "__init__" else f"{package}.{path.stem}"] = path
    return found


def imported(path: Path, names: set[str]) -> set[str]:
    """The freeswing modules ``path`` imports (``from x import y`` counts y when a module)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("freeswing")}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("freeswing"):
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names} & names
    return out & names


PACKAGES = {package for _, package in LAYERS}


def layer(module: str) -> str:
    """The layer a module belongs to: a leaf, a subpackage, or the root package."""
    if module in LEAVES:
        return module
    top = ".".join(module.split(".")[:2])
    return top if top in PACKAGES else "freeswing"


@pytest.fixture(scope="module")
def graph():
    found = modules()
    names = set(found)
    return {name: imported(path, names) - {name} for name, path in found.items()}


def test_each_layer_imports_only_those_below_it(graph):
    upward = [
        f"{module} -> {target}"
        for module, targets in graph.items()
        for target in targets
        if RANK[layer(target)] > RANK[layer(module)]
    ]
    assert upward == []


def test_no_module_imports_itself_back(graph):
    """No cycle between modules (a depth-first search for a back edge)."""
    state, cycles = {}, []

    def visit(module, trail):
        state[module] = "open"
        for target in sorted(graph[module]):
            if state.get(target) == "open":
                cycles.append(" -> ".join([*trail[trail.index(target) :], target]))
            elif target not in state:
                visit(target, [*trail, target])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert cycles == []


def test_the_check_finds_an_import_cycle_when_there_is_one(tmp_path):
    """The walk above reads lazy imports too: a cycle through a function's import is seen."""
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("import freeswing.b\n")
    b.write_text("def f():\n    from freeswing import a\n")
    names = {"freeswing.a", "freeswing.b", "freeswing"}
    assert imported(a, names) == {"freeswing.b"} and imported(b, names) == {"freeswing.a"} | {
        "freeswing"
    }


def calls_to(name: str) -> list[str]:
    """Where the package calls ``name(...)`` (``Simulator(...)``, ``x.Simulator(...)``)."""
    places = []
    for module, path in modules().items():
        tree = ast.parse(path.read_text())
        for function in ast.walk(tree):
            if not isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(function):
                if isinstance(node, ast.Call):
                    called = node.func.attr if isinstance(node.func, ast.Attribute) else None
                    called = node.func.id if isinstance(node.func, ast.Name) else called
                    if called == name:
                        places.append(f"{module}.{function.name}")
    return sorted(set(places))


def test_one_function_makes_a_simulator_and_one_module_builds_the_closed_loop():
    assert calls_to("Simulator") == ["freeswing.diagrams.stepping.new_simulator"]
    assert calls_to("LogVectorOutput") == ["freeswing.diagrams.closed_loop.add_closed_loop"]
    assert {p.rsplit(".", 1)[0] for p in calls_to("CartesianUnderactuatedController")} == {
        "freeswing.diagrams.closed_loop"
    }
    assert calls_to("add_closed_loop") == ["freeswing.runner.run.run"]


def test_the_removed_builders_and_runners_are_gone():
    removed = (
        "simulate_fault_tolerant",
        "FaultTolerantRun",
        "build_tracking_diagram",
        "build_fault_tolerant_diagram",
        "run_tracking",
        "TrackingRun",
    )
    files = [*modules().values(), *ROOT.glob("tests/*.py"), *ROOT.glob("benchmarks/*.py")]
    files.append(ROOT / "README.md")
    here = Path(__file__).resolve()
    found = [
        f"{path.name}: {name}"
        for path in files
        if path.resolve() != here
        for name in removed
        if name in path.read_text()
    ]
    assert found == []
