"""The one argument-checking layer (freeswing.systems.arguments) and its reach.

Every public function and constructor of every module checks its arguments
against its annotations; a call with a wrong type is one FreeswingError sentence
naming the function, the argument and the value. The rules are checked here
against hand-written expectations, and the reach by calling every public
callable of the package with bad values."""

import contextlib
import importlib
import inspect
import io
import math
import os
import pkgutil
import signal
import typing
from collections.abc import Callable, Sequence

import numpy as np
import pytest
from numpy.typing import ArrayLike

from freeswing.systems.arguments import (
    Array,
    Count,
    FreeswingError,
    NonNegative,
    Of,
    Positive,
    Range,
    Shape,
    check_arguments,
    conforms,
    is_checked,
    type_name,
)

# Shape's own annotations (the package's matrix functions now name their axes, Array).
Matrix2D = typing.Annotated[np.ndarray, Shape("a 2-D numpy array", lambda a: a.ndim == 2)]
SquareMatrix = typing.Annotated[
    np.ndarray,
    Shape("a square 2-D numpy array", lambda a: a.ndim == 2 and a.shape[0] == a.shape[1] > 0),
]

PACKAGES = [
    "freeswing.systems",
    "freeswing.diagrams",
    "freeswing.analysis",
    "freeswing.runner",
    "freeswing.sweeps",
    "freeswing.experiments",
    "freeswing.plots",
    "freeswing.scenarios",
]


def _public_callables():
    """(module, name, object) of each public function and class each module defines."""
    found = []
    for package in PACKAGES:
        for info in pkgutil.iter_modules(importlib.import_module(package).__path__):
            module = importlib.import_module(f"{package}.{info.name}")
            for name, obj in list(vars(module).items()):
                if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                    continue
                if inspect.isfunction(obj) or inspect.isclass(obj):
                    found.append((module.__name__, name, obj))
    return found


PUBLIC = _public_callables()


def _checks_itself(obj) -> bool:
    """A class whose fields are checked by its own __post_init__, a NamedTuple record,
    an exception without a constructor of its own, or a class without one at all."""
    return inspect.isclass(obj) and (
        "__post_init__" in obj.__dict__
        or (issubclass(obj, tuple) and hasattr(obj, "_fields"))
        or not inspect.isfunction(obj.__dict__.get("__init__"))
    )


def test_every_public_function_and_constructor_checks_its_arguments():
    assert len(PUBLIC) > 300  # the whole surface was found
    missing = [
        f"{module}.{name}"
        for module, name, obj in PUBLIC
        if not is_checked(obj) and not _checks_itself(obj)
    ]
    assert missing == []


def test_every_public_method_checks_its_arguments():
    """The public methods of the public classes (not Drake's Do... overrides) are wrapped
    as functions are."""
    methods = [
        (f"{module}.{name}.{attribute}", member)
        for module, name, obj in PUBLIC
        if inspect.isclass(obj) and not issubclass(obj, BaseException)
        for attribute, member in vars(obj).items()
        if not attribute.startswith(("_", "Do"))
        and (inspect.isfunction(member) or isinstance(member, staticmethod | classmethod))
    ]
    assert len(methods) > 40
    missing = [
        label for label, member in methods if not is_checked(getattr(member, "__func__", member))
    ]
    assert missing == []


class _Thing:
    pass


@pytest.mark.parametrize(
    "value, hint, expected",
    [
        (1, float, True),
        (1.5, float, True),
        (np.float32(2), float, True),
        (True, float, False),  # a bool is not a number
        ("1.0", float, False),  # text is not a number
        (3, int, True),
        (3.0, int, False),  # an int-valued float is not a whole number
        (np.int64(3), int, True),
        (False, int, False),
        (True, bool, True),
        ("no", bool, False),  # 'no' is not True
        ("x", str, True),
        (None, str | None, True),
        (5, str | None, False),
        ([1, 2.5], list[float], True),
        ([1, "a"], list[float], False),
        ("ab", list[str], False),  # text is not a list of letters
        (np.array([1.0, 2.0]), Sequence[float], True),
        (np.zeros((2, 2)), Sequence[float], False),
        ((1, "a"), tuple[int, str], True),
        ((1, "a", 2), tuple[int, str], False),
        ({"a": 1}, dict[str, int], True),
        ({"a": 1.5}, dict[str, int], False),
        ({5: 1}, dict[str, int], False),
        ([0.1, 0.2], ArrayLike, True),
        (np.eye(2), ArrayLike, True),
        (math.nan, ArrayLike, False),  # ArrayLike: finite numbers
        ([1.0, math.inf], ArrayLike, False),
        ([True, 0], ArrayLike, False),
        ("x", ArrayLike, False),
        (None, ArrayLike | None, True),
        ([1.0, 2.0], ArrayLike | None, True),
        ("x", ArrayLike | None, False),
        (np.array([np.inf]), np.ndarray, True),  # an array may carry inf
        ([1.0, np.nan], np.ndarray, True),
        (2.0, np.ndarray, False),  # a lone number is not an array
        (np.eye(3), SquareMatrix, True),
        (np.zeros((2, 3)), SquareMatrix, False),
        ([[1.0, 0.0], [0.0, 1.0]], SquareMatrix, False),  # a list is not a numpy matrix
        (np.zeros((2, 3)), Matrix2D, True),
        (np.zeros(3), Matrix2D, False),
        ("line", typing.Literal["line", "circle"], True),
        ("zigzag", typing.Literal["line", "circle"], False),
        (1, typing.Literal[True], False),  # 1 is not True
        (len, Callable, True),
        ("len", Callable, False),
        (_Thing(), _Thing, True),
        (None, _Thing, False),
        (math.nan, float, False),  # a float is finite
        (math.inf, float, False),
        (10**400, float, False),  # past the float range
        (1e-300, Positive, True),
        (0.0, Positive, False),
        (0.0, NonNegative, True),
        (-1e-300, NonNegative, False),
        (True, Positive, False),  # a bool is not a number, in a range or not
        (0, Count, True),
        (-1, Count, False),
        (10**7, Count, True),
        (10**7 + 1, Count, False),
        (2.0, Count, False),
        (None, typing.Annotated[float, Range(0.0)] | None, True),
        (math.inf, typing.Annotated[float, Range(0.0, math.inf, infinite=True)], True),
        (-math.inf, typing.Annotated[float, Range(0.0, math.inf, infinite=True)], False),
        (1.0, typing.Annotated[float, Range(0.0, 1.0, high_open=True)], False),
        (np.eye(3), Array("n", "n"), True),
        ([[1.0, 0.0], [0.0, 1.0]], Array("n", "n"), True),  # a list of numbers is an array
        (np.zeros((2, 3)), Array("n", "n"), True),  # the names agree in the call (below)
        (np.zeros(3), Array("n", "n"), False),  # the rank is part of the shape
        (np.zeros((0, 0)), Array("n", "n"), False),  # no empty axis
        (np.array([[np.nan]]), Array("n", "n"), False),  # finite numbers
        ([["a"]], Array("n", "n"), False),
        (np.zeros((5, 2, 2)), Array("...", "n", "n"), True),
        (np.zeros((2, 2)), Array("...", "n", "n"), True),
        (np.zeros(2), Array("...", "n", "n"), False),
        (np.zeros(3), Array(3), True),
    ],
)
def test_conforms_follows_the_rules(value, hint, expected):
    assert conforms(value, hint) is expected


@pytest.mark.parametrize(
    "hint, words",
    [
        (float, "a finite number"),
        (int | None, "a whole number or None"),
        (list[float], "a list of finite numbers"),
        (dict[str, int], "a mapping of strings to whole numbers"),
        (tuple[int, str], "a tuple of 2 (a whole number, a string)"),
        (typing.Literal["a", "b"], "one of 'a', 'b'"),
        (ArrayLike | None, "finite numbers (a number, a list or an array) or None"),
        (SquareMatrix, "a square 2-D numpy array"),
        (Positive, "a finite number > 0"),
        (NonNegative | None, "a finite number >= 0 or None"),
        (Count, "a whole number within 0..1e+07"),
        (typing.Annotated[float, Range(1e-6, 1e12)], "a finite number within 1e-06..1e+12"),
        (Array("...", "m", "n"), "an array of finite numbers of shape (..., m, n)"),
        (Array("m"), "an array of finite numbers of shape (m,)"),
        (_Thing, "a _Thing"),
    ],
)
def test_type_names_are_words(hint, words):
    assert type_name(hint) == words


def _example_module():
    """A module-like namespace with one function and one class, checked."""
    namespace = {"__name__": "tests.example"}

    def scale(x: float, times: int = 2, *rest: str, **extra: bool) -> float:
        return x * times

    class Box:
        def __init__(self, size: ArrayLike, label: str | None = None):
            self.size = size

    scale.__module__ = Box.__module__ = "tests.example"
    namespace.update(scale=scale, Box=Box)
    check_arguments(namespace)
    return namespace


def test_a_wrapped_call_names_the_function_the_argument_and_the_value():
    example = _example_module()
    scale, Box = example["scale"], example["Box"]
    assert scale(1.5, 3) == 4.5 and Box([1.0, 2.0]).size == [1.0, 2.0]
    cases = [
        (lambda: scale("1.5"), r"^scale\(\): x must be a finite number, got '1.5'$"),
        (lambda: scale(1.0, 2.0), r"^scale\(\): times must be a whole number, got 2.0$"),
        (lambda: scale(1.0, 2, "a", 5), r"^scale\(\): rest must be a string, got 5$"),
        (lambda: scale(1.0, flag="yes"), r"^scale\(\): extra must be true or false, got 'yes'$"),
        (lambda: scale(), r"^scale\(\): missing a required argument: 'x'$"),
        (lambda: Box([1.0, math.nan]), r"^Box\(\): size must be finite numbers"),
        (lambda: Box([1.0], label=3), r"^Box\(\): label must be a string or None, got 3$"),
        (lambda: Box([1.0], colour="red"), r"^Box\(\): got an unexpected keyword argument"),
    ]
    for call, message in cases:
        with pytest.raises(FreeswingError, match=message):
            call()


def _related_module():
    """A namespace with functions whose arguments are related: sizes, a plant's parts."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.framework import Context

    namespace = {"__name__": "tests.related", "MultibodyPlant": MultibodyPlant}
    namespace["Context"] = Context

    def solve(M: Array("...", "n", "n"), b: Array("...", "n"), k: Array(2) | None = None):
        return type(M).__name__, np.linalg.solve(M, b[..., None])[..., 0]

    def evaluate(plant: MultibodyPlant, context: typing.Annotated[Context, Of("plant")]):
        return plant.num_positions()

    solve.__module__ = evaluate.__module__ = "tests.related"
    namespace.update(solve=solve, evaluate=evaluate)
    check_arguments(namespace)
    return namespace


def test_related_arguments_are_checked_together():
    from pydrake.multibody.plant import MultibodyPlant

    related = _related_module()
    solve, evaluate = related["solve"], related["evaluate"]
    # Lists become arrays; the solution is the hand-computed one.
    kind, x = solve([[2.0, 0.0], [0.0, 4.0]], [2.0, 2.0])
    assert kind == "ndarray" and np.allclose(x, [1.0, 0.5])
    assert solve(np.stack([np.eye(2)] * 3), np.ones((3, 2)))[1].shape == (3, 2)
    cases = [
        (
            lambda: solve(np.eye(2), np.ones(3)),
            r"^solve\(\): b must be of shape \(\.\.\., n\) with n = 2 as in M, got shape \(3,\)$",
        ),
        (
            lambda: solve(np.zeros((2, 3)), np.ones(3)),
            r"^solve\(\): M must be of shape \(\.\.\., n, n\), got shape \(2, 3\)$",
        ),
        (
            lambda: solve(np.stack([np.eye(2)] * 3), np.ones((4, 2))),
            r"^solve\(\): b must be of shape \(\.\.\., n\) with the leading axes \(3,\) of M",
        ),
        (
            lambda: solve(np.eye(2), np.ones(2), k=np.ones(3)),
            r"^solve\(\): k must be of shape \(2,\), got shape \(3,\)",
        ),
    ]
    plant, other = MultibodyPlant(0.0), MultibodyPlant(0.0)
    plant.Finalize()
    other.Finalize()
    assert evaluate(plant, plant.CreateDefaultContext()) == 0
    cases.append(
        (
            lambda: evaluate(plant, other.CreateDefaultContext()),
            r"^evaluate\(\): context is a Context of another plant or system, not of the plant",
        )
    )
    for call, message in cases:
        with pytest.raises(FreeswingError, match=message):
            call()


# Bad values for every required argument at once; each public callable must refuse
# them in one FreeswingError sentence, or take them (a function that accepts any
# value returns). Never another exception, never a closed standard stream.
BAD_VALUES = {"None": None, "text": "x", "bool": True, "object": object(), "nan": math.nan}
# Functions that take these values and then start real work (a whole experiment or
# command) are left to their own tests.
REAL_WORK = {"main", "run_command", "execute", "local_client"}


def _required(obj):
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return None
    return [
        p
        for p in signature.parameters.values()
        if p.default is inspect.Parameter.empty
        and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    ]


def _timeout(signum, frame):
    raise TimeoutError


@pytest.mark.parametrize("label", list(BAD_VALUES))
def test_every_public_callable_refuses_bad_arguments_in_one_sentence(label):
    bad = BAD_VALUES[label]
    saved = [os.dup(fd) for fd in (0, 1, 2)]
    previous = signal.signal(signal.SIGALRM, _timeout)
    leaks, called = [], 0
    try:
        for module, name, obj in PUBLIC:
            required = _required(obj)
            if name in REAL_WORK or not required:  # nothing to give a bad value to
                continue
            if inspect.isclass(obj) and issubclass(obj, BaseException):
                continue
            args = [bad for p in required if p.kind != p.KEYWORD_ONLY]
            kwargs = {p.name: bad for p in required if p.kind == p.KEYWORD_ONLY}
            signal.alarm(10)
            called += 1
            try:
                with contextlib.redirect_stdout(io.StringIO()):
                    with contextlib.redirect_stderr(io.StringIO()):
                        obj(*args, **kwargs)
            except FreeswingError:
                pass
            except TimeoutError:
                leaks.append(f"{module}.{name}: worked for 10 s with {label} arguments")
            except Exception as error:  # noqa: BLE001 - what the test looks for
                leaks.append(f"{module}.{name}: {type(error).__name__}: {error}"[:200])
            finally:
                signal.alarm(0)
                for fd, copy in zip((0, 1, 2), saved, strict=True):
                    try:
                        os.fstat(fd)
                    except OSError:
                        leaks.append(f"{module}.{name} closed file descriptor {fd}")
                        os.dup2(copy, fd)
    finally:
        signal.signal(signal.SIGALRM, previous)
        for copy in saved:
            os.close(copy)
    assert called > 250  # the whole surface was called
    assert leaks == []


def test_the_closed_loops_steps_call_no_checked_wrapper():
    """The per-step math calls the implementations (``unchecked``): what a longer run adds
    is the task record's constructor once per evaluation (about 6 a step of RK5) and the
    summary's once per logged sample. The math's own calls were 20-120 a step, and the
    loop 8 % slower for them."""
    import sys

    from freeswing.diagrams.scenario import shipped_scenario, with_value
    from freeswing.runner.run import run
    from freeswing.systems.dynamics import determinant

    wrapper = determinant.__code__  # every wrapper runs this one code object

    def calls_and_steps(scenario_name, t_final):
        scenario = with_value(shipped_scenario(scenario_name), "path.t_final", t_final)
        count = 0

        def profile(frame, event, arg):
            nonlocal count
            if event == "call" and frame.f_code is wrapper:
                count += 1

        sys.setprofile(profile)
        try:
            result = run(scenario)
        finally:
            sys.setprofile(None)
        return count, result.summary["integrator_steps"]

    for name in ("figure9", "panda_pose"):
        (short, short_steps), (long, long_steps) = (
            calls_and_steps(name, 0.3),
            calls_and_steps(name, 0.6),
        )
        assert long_steps - short_steps > 50, (name, short_steps, long_steps)
        assert long - short < 8 * (long_steps - short_steps), (name, short, long)
