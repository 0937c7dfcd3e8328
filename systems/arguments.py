"""Arguments checked where they enter: the one layer behind every public function.

Every module of freeswing's subpackages ends with ``check_arguments(globals())``
(the root package's few modules load before pydrake and check by hand). It wraps each
public function and class constructor the module defines, so that a call whose
argument does not have the type its annotation names is refused, before any work,
with one ``FreeswingError`` sentence naming the function, the argument and the
value (``actuator_names(): plant must be a MultibodyPlant, got None``). The rules
are the scenario types' (``freeswing.diagrams.scenario`` checks its fields with
the same ``conforms``): a bool is not a number, a float is not a whole number,
text is neither, ``'no'`` is not ``True``; an ``ArrayLike`` is finite numbers (a
number, a list, a tuple or a numpy array of them); a ``Literal`` is one of its
values. A call with an argument too many or a keyword that does not exist is the
same kind of sentence. Annotations say more than types: ``Range`` a number's
bounds (``Positive``, ``NonNegative``, ``Count``; a plain ``float`` is finite),
``Array``/``Dims`` an array's axes by name, one size across a call's arguments, and
``Of`` whose a Context, end effector or partition is. The records (NamedTuples)
are checked when a user makes one, and so are the public methods of the public
classes (not Drake's ``Do...`` overrides). What an annotation cannot say (a
rotation, a size tied to the task) each function checks after this, with the
helpers below; ``implementation`` lets the package's own calls skip those checks.

Only calls from outside the package are checked (a user's program, a notebook, a
test): inside it, an argument is a value that was checked where it entered (the
scenario's fields, a constructor's arguments), and the closed loop's per-step math
calls public functions thousands of times a second. The wrapper tells the two
apart by its caller's module, for about 0.3 us a call; the per-step math calls the
implementations themselves (``unchecked``), which costs nothing.
"""

from __future__ import annotations

import collections.abc
import functools
import inspect
import math
import os
import re
import types
import typing
from sys import _getframe

import numpy as np
from numpy.typing import ArrayLike


class FreeswingError(ValueError):
    """A bad model, scenario or argument: one sentence that names it.

    One line, whatever its parts: a value shown in it (a numpy array's repr) that
    spans lines is joined onto one."""

    def __init__(self, *args):
        if args and isinstance(args[0], str) and "\n" in args[0]:
            args = (re.sub(r"\s*\n\s*", " ", args[0].strip()), *args[1:])
        super().__init__(*args)


def is_number(value) -> bool:
    """An int, a float or a numpy scalar: not a bool (True is not 1 s), not text."""
    return isinstance(value, int | float | np.number) and not isinstance(value, bool | np.bool_)


def number_array(value, name: str = "the value") -> np.ndarray:
    """``value`` as a float array; a FreeswingError (a ValueError) naming ``name``
    when it holds text or a bool (True is not 1) or is not numbers at all."""
    try:
        if (
            value is None
            or isinstance(value, str | bytes)
            or any(
                isinstance(x, bool | np.bool_ | str | bytes)
                for x in np.asarray(value, dtype=object).flat
            )
        ):
            raise ValueError
        return np.asarray(value, dtype=float)
    except (ValueError, TypeError, OverflowError):
        raise FreeswingError(f"{name} must be numbers, got {shown(value)}") from None


def _finite_numbers(value) -> bool:
    """Whether ``value`` is a number or a (nested) list, tuple or array of finite ones."""
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        return bool(np.isfinite(value).all())
    if not (is_number(value) or isinstance(value, list | tuple | np.ndarray)):
        return False
    try:
        array = number_array(value)
    except (ValueError, TypeError, OverflowError):
        return False
    return array.dtype.kind == "f" and bool(np.isfinite(array).all())


def check_number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` as a finite float, or one FreeswingError sentence naming ``name``.

    A number is an int, a float or a numpy scalar: not a bool (True is not 1 s),
    not text ("1e-3" is refused: a YAML file's numbers are converted where they
    are read). ``positive``: > 0; ``nonnegative``: >= 0.
    """
    if not is_number(value):
        raise FreeswingError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except OverflowError:  # an int past the float range
        x = math.inf
    if not math.isfinite(x) or (positive and x <= 0.0) or (nonnegative and x < 0.0):
        bound = " > 0" if positive else " >= 0" if nonnegative else ""
        raise FreeswingError(f"{name} must be a finite number{bound}, got {value!r}")
    return x


# A digital system's sampling period: at most 100 kHz (ten times any robot's loop), at
# least once in 1e9 s.
MIN_PERIOD_S = 1e-5
MAX_PERIOD_S = 1e9


def check_period(value, name: str = "period") -> float:
    """A sampling period in seconds: a number within MIN_PERIOD_S..MAX_PERIOD_S."""
    try:
        period = check_number(name, value, positive=True)
    except FreeswingError:
        raise FreeswingError(
            f"{name} must be a positive number of seconds, got {value!r}"
        ) from None
    if not MIN_PERIOD_S <= period <= MAX_PERIOD_S:
        raise FreeswingError(
            f"{name} must lie within {MIN_PERIOD_S:g}..{MAX_PERIOD_S:g} s, got {value!r}"
        )
    return period


def check_count(name: str, value, *, minimum: int = 0) -> int:
    """``value`` as an int >= ``minimum`` (an int, not a bool or a float)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise FreeswingError(f"{name} must be a whole number, got {value!r}")
    if value < minimum:
        raise FreeswingError(f"{name} must be at least {minimum}, got {value!r}")
    return int(value)


def check_vector(name: str, value, size: Count | None = None) -> np.ndarray:
    """``value`` as a 1-D float array of finite numbers (of ``size`` of them if given)."""
    if not _finite_numbers(value) or np.ndim(value) != 1:
        raise FreeswingError(f"{name} must be a list of finite numbers, got {shown(value)}")
    array = np.asarray(value, dtype=float)
    if size is not None and array.size != size:
        raise FreeswingError(f"{name} must hold {size} numbers, got {array.size}: {shown(value)}")
    return array


def check_array(
    name: str,
    value,
    ndim: typing.Annotated[int, Range(1, 32)],
    rows: Count | None = None,
    columns: Count | None = None,
):
    """``value`` as a float array of ``ndim`` dimensions (``rows`` of them, each of
    ``columns`` numbers, when given; NaN and inf allowed), or one FreeswingError
    sentence naming ``name``."""
    try:
        if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
            array = value.astype(float, copy=False)
        else:
            array = number_array(value)
    except (ValueError, TypeError, OverflowError):
        array = None
    if (
        array is None
        or array.ndim != ndim
        or (rows is not None and len(array) != rows)
        or (columns is not None and array.shape[1] != columns)
    ):
        shape = {1: "(N,)", 2: "(N, k)", 3: "(N, 3, 3)"}.get(ndim, f"{ndim}-D")
        if columns is not None and ndim == 2:
            shape = f"(N, {columns})"
        sizes = f" with N = {rows}" if rows is not None else ""
        got = shown(value) if array is None else f"shape {array.shape}: {shown(value)}"
        raise FreeswingError(
            f"{name} must be an array of numbers of shape {shape}{sizes}, got {got}"
        )
    return array


def check_finalized(plant, what: str) -> None:
    """Refuses anything but a finalized MultibodyPlant (Drake would raise at its first call)."""
    from pydrake.multibody.plant import MultibodyPlant

    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise FreeswingError(f"{what} must be a finalized MultibodyPlant, got {shown(plant)}")


def shown(value, limit: typing.Annotated[int, Range(8, 10**6)] = 120) -> str:
    """``repr(value)`` on one line, cut at ``limit`` characters."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_array(hint) -> bool:
    return hint is np.ndarray or typing.get_origin(hint) is np.ndarray


def _numeric_array(value) -> bool:
    """Whether ``value`` is a numpy array, or a (nested) list or tuple of numbers
    (infinities and NaN included: an array may mean them); a lone number is not."""
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "biuf"  # numbers (and masks), not text or objects
    if not isinstance(value, list | tuple):
        return False
    try:
        return number_array(value).dtype.kind == "f"
    except (ValueError, TypeError, OverflowError):
        return False


class Shape:
    """``Annotated`` metadata for an array argument: its words and its test.

    ``Annotated[np.ndarray, Shape("a square matrix", test)]`` takes a numpy array
    of numbers for which ``test(array)`` holds."""

    def __init__(self, words: str, test: collections.abc.Callable):
        self.words = words
        self.test = test

    def __call__(self, value) -> bool:
        return (
            isinstance(value, np.ndarray) and value.dtype.kind in "iuf" and bool(self.test(value))
        )


_FLOAT_MAX = 1.7976931348623157e308


def _bound_text(bound) -> str:
    """A bound as words show it: ``:g``, but an int of 16 digits or more whole (``:g``
    would round 10**18 - 1 to 1e+18)."""
    if isinstance(bound, int) and abs(bound) >= 10**15:
        return str(bound)
    return f"{bound:g}"


class Range:
    """``Annotated`` metadata for a number: it lies within ``low``..``high``.

    ``Annotated[float, Range(0.0, 1e9, low_open=True)]`` takes a finite number
    in (0, 1e9]; ``Annotated[int, Range(1, 10**6)]`` a whole number in 1..10^6.
    A plain ``float`` is already finite (NaN and the infinities are not numbers
    of anything); ``infinite=True`` lets the upper bound be infinity itself (a
    limit that is no limit)."""

    def __init__(
        self,
        low=-math.inf,
        high=math.inf,
        *,
        low_open: bool = False,
        high_open: bool = False,
        infinite: bool = False,
    ):
        if not (is_number(low) and is_number(high) and float(low) <= float(high)):
            raise FreeswingError(
                f"Range(): low and high must be numbers (or infinities) with low <= high, got "
                f"{shown(low)} and {shown(high)}"
            )
        self.low, self.high = low, high
        self.low_open, self.high_open = low_open, high_open
        self.infinite = infinite

    def __call__(self, value) -> bool:
        if isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_):
            x = int(value)  # compared exactly (as a float, 10**18 - 1 is 1e18)
            if abs(x) > _FLOAT_MAX:  # past the float range: a number of nothing here
                return False
        else:
            try:
                x = float(value)
            except OverflowError:  # an int past the float range
                return False
        if isinstance(x, float) and (
            math.isnan(x) or (math.isinf(x) and not (self.infinite and x == self.high))
        ):
            return False
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below

    def words(self, base: str) -> str:
        low = None if self.low == -math.inf else _bound_text(self.low)
        high = None if self.high == math.inf else _bound_text(self.high)
        if self.infinite:
            base += " (or inf)"
        if low is not None and high is not None and not (self.low_open or self.high_open):
            return f"{base} within {low}..{high}"
        parts = []
        if low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {low}")
        if high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {high}")
        return f"{base} {' and '.join(parts)}" if parts else base


class Dims:
    """``Annotated`` metadata for an array of finite numbers: its axes by name.

    ``Annotated[np.ndarray, Dims("n", "n")]`` is an n x n matrix, ``Dims("...", "m")``
    an array whose last axis has m entries (``...``: any leading axes), ``Dims(3)``
    three numbers. A name is one size across all the arguments of one call, so
    ``F: Dims("n")`` beside ``M: Dims("n", "n")`` must have as many entries as M has
    rows: the layer refuses the call naming both. A list of numbers is taken as
    well as a numpy array."""

    def __init__(self, *axes: str | int):
        for i, axis in enumerate(axes):
            if (isinstance(axis, int) and axis < 1) or (
                isinstance(axis, str) and not (axis.isidentifier() or (axis == "..." and i == 0))
            ):
                raise FreeswingError(
                    f"Dims(): each axis must be a name, a size >= 1 or a leading '...', got "
                    f"{shown(axes)}"
                )
        self.axes = axes
        self.batched = bool(axes) and axes[0] == "..."
        self.named = axes[1:] if self.batched else axes

    def __call__(self, value) -> bool:
        array = _array_of(value)
        if array is None or not np.isfinite(array).all():
            return False
        rank = len(self.named)
        if array.ndim < rank or (array.ndim > rank and not self.batched):
            return False
        return all(size > 0 for size in array.shape[array.ndim - rank :])  # no empty axis

    def shape_words(self) -> str:
        inner = ", ".join(str(a) for a in self.axes)
        return f"({inner},)" if len(self.axes) == 1 else f"({inner})"

    def words(self) -> str:
        if self.named == (None,) or not self.named:
            return "finite numbers"
        return f"an array of finite numbers of shape {self.shape_words()}"

    def sizes(self, value) -> list[tuple[str | int, int | tuple]]:
        """The (axis name or fixed size, actual size) pairs of ``value``'s axes; its
        leading axes as ("...", their shape) when it has any."""
        shape = np.shape(_array_of(value))
        split = len(shape) - len(self.named)
        pairs = list(zip(self.named, shape[split:], strict=True))
        return pairs + ([("...", shape[:split])] if split > 0 else [])


def _array_of(value):
    """``value`` as a float array when it is an array or list of numbers (not text, not
    bools, not a lone number wrapped in nothing); else None."""
    if isinstance(value, np.ndarray):
        return value if value.dtype.kind in "iuf" else None
    if not isinstance(value, list | tuple) and not is_number(value):
        return None
    try:
        array = number_array(value)
    except (ValueError, TypeError, OverflowError):
        return None
    return array if array.dtype.kind == "f" else None


class Of:
    """``Annotated`` metadata: the value belongs to the call's argument ``owner``, a
    MultibodyPlant: a Context it made, an EndEffector on one of its frames, an
    ActuationPartition of its actuators, a Joint or a Frame of it. Drake would
    otherwise fail deep inside with a message about another system."""

    def __init__(self, owner: str = "plant"):
        self.owner = owner


def _owner(arguments: dict, owner: str):
    """The call's argument ``owner``, or an attribute of one ("self.plant")."""
    name, *attributes = owner.split(".")
    value = arguments.get(name)
    for attribute in attributes:
        value = getattr(value, attribute, None)
    return value


def _belongs(value, plant) -> bool:
    """Whether ``value`` (see ``Of``) belongs to the MultibodyPlant (or the System, for a
    Context) ``plant``."""
    from pydrake.multibody.tree import MultibodyForces
    from pydrake.systems.framework import Context

    if value is None or plant is None:
        return True  # None means "not given" (a default); other checks refuse it
    if isinstance(value, MultibodyForces):
        return (value.num_velocities(), value.num_bodies()) == (
            plant.num_velocities(),
            plant.num_bodies(),
        )
    if isinstance(value, Context):
        try:
            plant.ValidateContext(value)
        except RuntimeError:
            return False
        return True
    frame = getattr(value, "frame", None)
    if frame is not None and hasattr(frame, "GetParentPlant"):  # an EndEffector
        return frame.GetParentPlant() is plant
    if hasattr(value, "GetParentPlant"):  # a Joint, a Frame, a Body
        return value.GetParentPlant() is plant
    B = getattr(value, "B", None)
    if isinstance(B, np.ndarray):  # an ActuationPartition: the plant's B, columns zeroed
        if B.shape != (plant.num_velocities(), plant.num_actuators()):
            return False
        return bool(np.all((B == 0.0) | (B == plant.MakeActuationMatrix())))
    return True


def _what(value) -> str:
    """``value``'s kind in words, for a sentence about whose it is."""
    from pydrake.systems.framework import Context

    if isinstance(value, Context):
        return "a Context"
    name = type(value).__name__.split("_[")[0]
    return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}"


# Numbers of a sign (``x: Positive``): "a finite number > 0", "... >= 0".
Positive = typing.Annotated[float, Range(0.0, low_open=True)]
NonNegative = typing.Annotated[float, Range(0.0)]
# A count of things a computer makes (points, samples, seeds): at most 10^7.
MAX_COUNT = 10**7
Count = typing.Annotated[int, Range(0, MAX_COUNT)]
PositiveCount = typing.Annotated[int, Range(1, MAX_COUNT)]


def Array(*axes: str | int):  # noqa: N802 (an annotation, like a type)
    """``Annotated[np.ndarray, Dims(*axes)]``: an array of finite numbers whose axes
    are named (see ``Dims``), for an annotation: ``M: Array("n", "n")``."""
    return typing.Annotated[np.ndarray, Dims(*axes)]


# A 1-D array that may be empty (a task's position rows, none for an orientation-only
# task), where ``Array`` wants every axis non-empty.
Vector = typing.Annotated[np.ndarray, Shape("a 1-D numpy array", lambda a: a.ndim == 1)]


_ARRAY_LIKE_MEMBERS = frozenset(typing.get_args(ArrayLike))


def _members(args: tuple) -> tuple:
    """A union's members, ``ArrayLike`` whole again (``ArrayLike | None`` flattens it)."""
    if not _ARRAY_LIKE_MEMBERS <= set(args):
        return args
    return (ArrayLike, *(a for a in args if a not in _ARRAY_LIKE_MEMBERS))


def check_fields(obj, label: str | None = None) -> None:
    """Each field of the dataclass ``obj`` against its annotation, for a
    ``__post_init__`` (the layer leaves such a class's constructor to it)."""
    import dataclasses

    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        raise FreeswingError(f"check_fields(): obj must be a dataclass instance, got {shown(obj)}")
    label = label or type(obj).__name__
    hints = typing.get_type_hints(type(obj), include_extras=True)
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.name in hints and not conforms(value, hints[f.name]):
            raise FreeswingError(
                f"{label}(): {f.name} must be {type_name(hints[f.name])}, got {shown(value)}"
            )


def conforms(value, hint) -> bool:
    """Whether ``value`` has the type that the annotation ``hint`` names.

    A bool is not a number, a float is not an int, text is neither; a list takes
    a list, a tuple or a 1-D numpy array; an ``ArrayLike`` takes finite numbers,
    an ``np.ndarray`` numbers (an array, or a list of them); a class takes its
    instances; what this cannot decide (a type variable, a protocol) conforms."""
    if hint is typing.Any or hint is inspect.Parameter.empty or isinstance(hint, typing.TypeVar):
        return True
    if hint is ArrayLike:
        return _finite_numbers(value)
    if _is_array(hint):
        return _numeric_array(value)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return any(conforms(value, a) for a in _members(args))
    if hint is None or hint is type(None):
        return value is None
    if hint is float:
        return is_number(value) and Range()(value)
    if hint is int:
        return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if hint is bool:
        return isinstance(value, bool | np.bool_)
    if hint is str:
        return isinstance(value, str)
    if origin is typing.Literal:
        return any(type(value) is type(a) and value == a for a in args)
    if origin is typing.Annotated:
        if any(isinstance(m, Building) for m in hint.__metadata__):
            return isinstance(value, args[0])  # a plant being built: not yet finalized
        tests = [m for m in hint.__metadata__ if isinstance(m, Shape | Dims)]
        if tests:
            return all(m(value) for m in tests)
        ranges = [m for m in hint.__metadata__ if isinstance(m, Range)]
        if ranges and is_number(value):  # the range decides finiteness (``infinite``)
            fits = (
                conforms(value, args[0])
                if conforms(1, args[0]) and not conforms(1.5, args[0])
                else conforms(1.5, args[0])
            )  # a whole number's range, or a number's
            return fits and all(m(value) for m in ranges)
        return conforms(value, args[0])
    if origin in (list, tuple, collections.abc.Sequence, collections.abc.Iterable):
        if isinstance(value, np.ndarray):
            if value.ndim != 1:
                return False
            value = value.tolist()
        if isinstance(value, str | bytes) or not isinstance(value, list | tuple):
            return False
        if origin is tuple and args and args[-1] is not Ellipsis:
            return len(value) == len(args) and all(map(conforms, value, args))
        return not args or all(conforms(v, args[0]) for v in value)
    if origin in (dict, collections.abc.Mapping):
        return isinstance(value, collections.abc.Mapping) and (
            not args or all(conforms(k, args[0]) and conforms(v, args[1]) for k, v in value.items())
        )
    if origin is collections.abc.Callable or hint is collections.abc.Callable:
        return callable(value)
    if hint is os.PathLike:
        return isinstance(value, os.PathLike)
    if isinstance(origin, type):
        hint = origin
    if isinstance(hint, type):
        try:
            fits = isinstance(value, hint)
        except TypeError:  # a protocol that is not runtime-checkable
            return True
        return fits and (not _is_plant_type(hint) or value.is_finalized())
    return True


def _is_plant_type(hint) -> bool:
    """pydrake's MultibodyPlant (MultibodyPlant_[float]): as an annotation, a finalized
    one (Drake refuses most calls before Finalize); ``Annotated[MultibodyPlant,
    Building()]`` takes one still being built."""
    name = getattr(hint, "__name__", "")
    return name == "MultibodyPlant" or name.startswith("MultibodyPlant_")


class Building:
    """``Annotated`` metadata of a MultibodyPlant argument that is still being built (not
    finalized): ``add_planar_arm(plant: Annotated[MultibodyPlant, Building()], ...)``."""


_NAMES = {
    float: "a finite number",
    int: "a whole number",
    str: "a string",
    bool: "true or false",
    type(None): "None",
    dict: "a mapping",
    list: "a list",
    tuple: "a tuple",
}


def _plural(name: str) -> str:
    """'a whole number' -> 'whole numbers', 'an array of numbers' -> 'arrays of numbers',
    'a number >= 0' -> 'numbers >= 0'."""
    if not name.startswith(("a ", "an ")):
        return name
    for bound in (" within ", " > ", " >= ", " < ", " <= ", " (or inf)"):
        head, found, tail = name.partition(bound)
        if found:
            return _plural(head) + found + tail
    parts = []
    for part in name.split(" or "):
        head, _, tail = part.split(" ", 1)[1].partition(" of ")
        parts.append(head + "s" + (f" of {tail}" if tail else ""))
    return " or ".join(parts)


def type_name(hint) -> str:
    """The annotation ``hint`` in words: 'a number', 'a MultibodyPlant or None'."""
    if not isinstance(hint, collections.abc.Hashable):
        return shown(hint)
    if hint is ArrayLike:
        return "finite numbers (a number, a list or an array)"
    if _is_array(hint):
        return "an array of numbers"
    if hint in _NAMES or hint is None:
        return _NAMES.get(hint, "None")
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        named = [type_name(a) for a in _members(args) if a is not type(None)]
        if type(None) in args:
            named.append("None")
        return " or ".join(dict.fromkeys(named))
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is typing.Annotated:
        metas = hint.__metadata__
        if any(isinstance(m, Building) for m in metas):
            return "a MultibodyPlant"
        shapes = [
            m.words if isinstance(m, Shape) else m.words()
            for m in metas
            if isinstance(m, Shape | Dims)
        ]
        if shapes:
            return " and ".join(shapes)
        name = type_name(args[0])
        for m in metas:
            if isinstance(m, Range):
                name = m.words(name)
        return name
    if origin in (list, tuple, collections.abc.Sequence, collections.abc.Iterable):
        if origin is tuple and args and args[-1] is not Ellipsis:
            return f"a tuple of {len(args)} ({', '.join(type_name(a) for a in args)})"
        return f"a list of {_plural(type_name(args[0])) if args else 'items'}"
    if origin in (dict, collections.abc.Mapping):
        if not args:
            return "a mapping"
        keys, values = (_plural(type_name(a)) for a in args)
        return f"a mapping of {keys} to {values}"
    if origin is collections.abc.Callable or hint is collections.abc.Callable:
        return "a callable"
    if hint is os.PathLike:
        return "a path"
    if isinstance(origin, type):
        hint = origin
    name = getattr(hint, "__name__", str(hint))
    name = name.split("_[")[0].rstrip("_")  # pydrake's MultibodyPlant_[float]
    if _is_plant_type(hint):
        return "a finalized MultibodyPlant"
    return f"{'an' if name[:1].lower() in 'aeiou' else 'a'} {name}"


# A sentence that already names its function ("decoupling_matrix_and_drift(): ...").
_NAMED = re.compile(r"^[A-Za-z_][\w.]*\(\): ")


def _named(error: FreeswingError, label: str) -> None:
    """Names ``label`` at the head of ``error``'s sentence, unless it names a function
    already: a check in a function's body (a rotation, a size tied to the task) is
    then as much a sentence of that function as its annotations' are."""
    if len(error.args) == 1 and isinstance(error.args[0], str) and not _NAMED.match(error.args[0]):
        error.args = (f"{label}(): {error.args[0]}",)


def _checking(
    function, label: str, namespace, *, bind_only: bool = False, name_errors: bool = True
):
    """``function`` with its arguments checked against its annotations first (with
    ``bind_only``, only against its signature: a function or a dataclass whose body
    checks its values in sentences of its own). With ``name_errors``, a FreeswingError
    its body raises names ``label`` too (a scenario type's names its field instead)."""
    signature = inspect.signature(function)
    # An annotation that does not resolve is the module's mistake: it fails its import.
    hints = (
        {}
        if bind_only
        else typing.get_type_hints(function, globalns=namespace, include_extras=True)
    )
    checks = []
    for name, parameter in signature.parameters.items():
        hint = hints.get(name, typing.Any)
        if hint is typing.Any:
            continue
        kind = parameter.kind
        if kind is inspect.Parameter.VAR_KEYWORD:
            checks.append((name, hint, "values"))
        elif kind is inspect.Parameter.VAR_POSITIONAL:
            checks.append((name, hint, "items"))
        else:
            checks.append((name, hint, None))

    dims = [(name, m) for name, hint, many in checks if many is None for m in _metadata(hint, Dims)]
    owners = [
        (name, m.owner) for name, hint, many in checks if many is None for m in _metadata(hint, Of)
    ]

    @functools.wraps(function)
    def checked(*args, **kwargs):
        if _getframe(1).f_globals.get("__name__", "").startswith("freeswing."):
            return function(*args, **kwargs)  # from inside: checked where they entered
        try:
            bound = signature.bind(*args, **kwargs)
        except TypeError as error:
            raise FreeswingError(f"{label}(): {error}") from None
        arguments = bound.arguments
        for name, hint, many in checks:
            if name not in arguments:
                continue
            value = arguments[name]
            values = value.values() if many == "values" else value if many else (value,)
            for item in values:
                if not conforms(item, hint):
                    raise FreeswingError(
                        f"{label}(): {name} must be {type_name(hint)}, got {shown(item)}"
                    )
        if dims:
            _check_sizes(label, dims, arguments)
            if any(not isinstance(arguments.get(name), np.ndarray | None) for name, _ in dims):
                for name, _ in dims:  # a list of numbers is taken as its array
                    if isinstance(arguments.get(name), list | tuple):
                        arguments[name] = np.asarray(arguments[name], dtype=float)
                args, kwargs = bound.args, bound.kwargs
        for name, owner in owners:
            value, plant = arguments.get(name), _owner(arguments, owner)
            if not _belongs(value, plant):
                if owner == "self":
                    whose = "this system"
                elif owner.startswith("self."):
                    whose = f"its {owner[5:]}"
                else:
                    whose = f"the {owner} given"
                raise FreeswingError(
                    f"{label}(): {name} is {_what(value)} of another plant or system, "
                    f"not of {whose}"
                )
        if not name_errors:
            return function(*args, **kwargs)
        try:
            return function(*args, **kwargs)
        except FreeswingError as error:
            _named(error, label)
            raise

    checked.__freeswing_checked__ = True
    return checked


def _metadata(hint, kind) -> list:
    """The ``kind`` metadata of ``hint`` (an ``Annotated``, or a union holding one)."""
    if typing.get_origin(hint) is typing.Annotated:
        return [m for m in hint.__metadata__ if isinstance(m, kind)]
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return [m for a in typing.get_args(hint) for m in _metadata(a, kind)]
    return []


def _check_sizes(label: str, dims: list, arguments: dict) -> None:
    """One call's named array sizes (``Dims``) agree: a FreeswingError naming both
    arguments when they do not."""
    bound: dict[str, tuple[int, str]] = {}
    for name, meta in dims:
        value = arguments.get(name)
        if value is None or not meta(value):  # another member of a union: not an array
            continue
        for axis, size in meta.sizes(value):
            if isinstance(axis, int):
                if size != axis:
                    raise FreeswingError(
                        f"{label}(): {name} must be of shape {meta.shape_words()}, got "
                        f"shape {np.shape(value)}: {shown(value)}"
                    )
            elif axis in bound and bound[axis][0] != size:
                first_size, first = bound[axis]
                if first == name:
                    what = ""
                elif axis == "...":
                    what = f" with the leading axes {first_size} of {first}"
                else:
                    what = f" with {axis} = {first_size} as in {first}"
                raise FreeswingError(
                    f"{label}(): {name} must be of shape {meta.shape_words()}{what}, got "
                    f"shape {np.shape(value)}"
                )
            else:
                bound.setdefault(axis, (size, name))


def implementation(body: collections.abc.Callable):
    """Decorator of a public function that checks what its annotations cannot say (a
    size tied to the task, a rotation, a bound on a user's request) and then calls
    ``body``: the package's own calls (the per-step math, a run's whole log) take
    ``body`` itself (``unchecked(function)``)."""

    def declare(function):
        if not inspect.isfunction(function):
            raise FreeswingError(
                f"implementation(): it decorates a function, got {shown(function)}"
            )
        function.__freeswing_implementation__ = body
        return function

    return declare


def unchecked(function: collections.abc.Callable):
    """The implementation behind the checked public function ``function``.

    For the closed loop's per-step math, which calls public functions thousands of
    times a second with the systems' own arrays: even the wrapper's test of its
    caller (about 0.3 us) adds up there. A function declared ``implementation(impl)``
    gives ``impl``, without the checks of its values."""
    inner = getattr(function, "__wrapped__", function)
    return getattr(inner, "__freeswing_implementation__", inner)


def is_checked(obj) -> bool:
    """Whether the public function (or class constructor) ``obj`` checks its arguments."""
    target = _constructor(obj) if isinstance(obj, type) else obj
    return bool(getattr(target, "__freeswing_checked__", False))


def _is_record(cls) -> bool:
    return issubclass(cls, tuple) and hasattr(cls, "_fields")


def _constructor(cls):
    """What makes an instance of ``cls``: a record's ``__new__``, else its ``__init__``."""
    return cls.__dict__.get("__new__" if _is_record(cls) else "__init__")


def _checks_itself(cls) -> bool:
    """An exception without a constructor of its own and a dataclass with a
    ``__post_init__`` (which checks, and may convert, its fields)."""
    return (
        issubclass(cls, BaseException) and "__init__" not in cls.__dict__
    ) or "__post_init__" in cls.__dict__


def _checking_record(cls, namespace):
    """A NamedTuple's ``__new__`` with its fields checked against their annotations.

    The package's per-step code makes its records with ``cls._make``, which is not
    checked (and costs nothing)."""
    original = cls.__new__
    hints = typing.get_type_hints(cls, globalns=namespace, include_extras=True)

    def new(_cls, *args, **kwargs):
        return original(_cls, *args, **kwargs)

    new.__signature__ = inspect.signature(original)
    new.__annotations__ = {name: hints[name] for name in cls._fields if name in hints}
    new.__name__ = new.__qualname__ = "__new__"
    return staticmethod(_checking(new, cls.__name__, namespace))


def _check_methods(cls, namespace) -> None:
    """Wraps the public methods ``cls`` defines (not Drake's ``Do...`` overrides, which
    Drake calls) so that their arguments are checked as a function's are."""
    for name, member in list(cls.__dict__.items()):
        if name.startswith(("_", "Do")):
            continue
        label = f"{cls.__name__}.{name}"
        if isinstance(member, staticmethod | classmethod):
            inner = member.__func__
            if inspect.isfunction(inner) and not is_checked(inner):
                setattr(cls, name, type(member)(_checking(inner, label, namespace)))
        elif inspect.isfunction(member) and not is_checked(member):
            setattr(cls, name, _checking(member, label, namespace))


def result_record(made_by: str, *, frozen: bool = True):
    """A dataclass decorator for a record that one function makes (a result).

    Such a record says what that function computed from its inputs (a run's log
    and summary, a map's measure), which no check of the record itself could
    confirm. So its constructor is not public: ``Cls(...)``, and with it
    ``dataclasses.replace(record, ...)``, is one FreeswingError sentence naming
    ``made_by``, the function to call. The package builds one with
    ``Cls._make(*fields)``, which runs the record's ``__post_init__`` (its shapes
    and names, as an assertion on the producer). Copying and pickling a record
    work as for any dataclass."""
    import dataclasses

    def decorate(cls):
        def refuse(self, *args, **kwargs):
            raise FreeswingError(
                f"{cls.__name__} is the result of {made_by}; it is not built or changed by "
                f"hand (dataclasses.replace included): call {made_by}"
            )

        refuse.__name__, refuse.__qualname__ = "__init__", f"{cls.__qualname__}.__init__"
        refuse.__freeswing_checked__ = "a result"
        cls.__init__ = refuse
        cls = dataclasses.dataclass(frozen=frozen, init=False)(cls)
        fields = dataclasses.fields(cls)

        def make(klass, *args, **values):
            if len(args) > len(fields):
                raise TypeError(f"{klass.__name__}._make() takes {len(fields)} fields")
            values.update(zip((f.name for f in fields), args))
            obj = object.__new__(klass)
            for f in fields:
                if f.name in values:
                    value = values.pop(f.name)
                elif f.default is not dataclasses.MISSING:
                    value = f.default
                elif f.default_factory is not dataclasses.MISSING:
                    value = f.default_factory()
                else:
                    raise TypeError(f"{klass.__name__}._make() needs {f.name}")
                object.__setattr__(obj, f.name, value)
            if values:
                raise TypeError(f"{klass.__name__}._make() has no field {', '.join(values)}")
            if hasattr(obj, "__post_init__"):
                obj.__post_init__()
            return obj

        cls._make = classmethod(make)
        cls.made_by = made_by
        return cls

    return decorate


def check_arguments(
    namespace: dict[str, typing.Any],
    *,
    skip: tuple[str, ...] = (),
    records_name_fields: bool = False,
) -> None:
    """Wraps each public function and class constructor defined in the module whose
    ``globals()`` is ``namespace`` (its names not beginning with ``_``; not those in
    ``skip``, which check their own) so that its arguments are checked first.

    A FreeswingError that a body raises names its function or class (``_named``);
    with ``records_name_fields`` a dataclass's does not: its sentences name the field
    by its path in a scenario file (``failure.time must be >= 0``)."""
    if "__name__" not in namespace:
        raise FreeswingError("check_arguments(): namespace must be a module's globals()")
    module = namespace["__name__"]
    for name, obj in list(namespace.items()):
        if name.startswith("_") or getattr(obj, "__module__", None) != module:
            continue
        if name in skip or (inspect.isclass(obj) and "__post_init__" in obj.__dict__):
            # Its body checks its values, in sentences of its own; the layer checks the
            # call against the signature (a keyword that does not exist, one missing).
            if inspect.isfunction(obj) and not is_checked(obj):
                obj = namespace[name] = _checking(obj, name, namespace, bind_only=True)
            elif inspect.isclass(obj) and inspect.isfunction(obj.__dict__.get("__init__")):
                if not is_checked(obj):
                    obj.__init__ = _checking(
                        obj.__init__,
                        name,
                        namespace,
                        bind_only=True,
                        name_errors=not records_name_fields,
                    )
            target = _constructor(obj) if isinstance(obj, type) else obj
            if target is not None:
                target.__freeswing_checked__ = "by itself"
        elif inspect.isfunction(obj) and not is_checked(obj):
            namespace[name] = _checking(obj, name, namespace)
        elif inspect.isclass(obj) and _is_record(obj):
            if not is_checked(obj):
                obj.__new__ = _checking_record(obj, namespace)
        elif inspect.isclass(obj) and not _checks_itself(obj):
            init = obj.__dict__.get("__init__")
            if inspect.isfunction(init) and not is_checked(obj):
                obj.__init__ = _checking(init, name, namespace)
        if inspect.isclass(obj) and not issubclass(obj, BaseException) and name not in skip:
            _check_methods(obj, namespace)


check_arguments(globals())
