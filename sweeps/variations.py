"""What a sweep varies: ``--vary KEY=VALUES``, and the tasks it expands to.

A key is the dotted path of a scenario field as its YAML prints it
(``path.radius``, ``initial.passive_angle_deg``, ``controller_model.masses[2]``,
``[i]`` for a list item), exactly the keys of ``with_value``.

VALUES is a comma-separated list of items; commas inside ``[]``, ``{}`` or
quotes do not split. Each item is

- a range ``a:b:n``: n evenly spaced numbers from a to b, both ends
  included (numpy's linspace); n is a whole number >= 2 (or 1 when a = b).
  ``0:330:12`` is every 30 degrees, ``0.7:1.3:13`` is 0.7, 0.75, ..., 1.3.
  The numbers are rounded to 12 significant digits (0.75, not
  0.7500000000000001), and are whole numbers when a and b are written as
  whole numbers and every step lands on one;
- or one YAML value: a number (``1e-3`` too), ``horizontal``, ``true``,
  ``[0.5, 0]``, ``!CirclePath {radius: 1}``.

The product of the variations (the last key varying fastest), or with
``zip`` their values side by side, gives the tasks; each task is the base
scenario with its values set, checked like a loaded scenario, and is known by
the hash of its YAML text (``task_key``), which is what a resumed sweep
matches finished rows by.
"""

from __future__ import annotations

import builtins
import itertools
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from freeswing.diagrams.scenario import (
    Scenario,
    check_scenario_argument,
    dump_scenario,
    parse_key,
    parse_yaml,
    with_value,
)
from freeswing.sweeps.tasks import yaml_key
from freeswing.systems.arguments import Count, check_arguments, check_fields, result_record, shown
from freeswing.systems.dynamics import FreeswingError

_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
_WHOLE = re.compile(r"^[-+]?\d+$")
SIGNIFICANT_DIGITS = 12


@dataclass(frozen=True)
class Variation:
    """One varied field: its key, its values, and how each was written.

    Attributes:
        key: the scenario key (``path.radius``).
        values: the values, as Python data (numbers, strings, booleans,
            lists, or mappings with a ``_tag`` for a tagged kind).
        labels: each value as text, for tables and figures, one per value and
            each distinct: for a number, a string, a boolean and a kind's defaults
            (``!LinePath {}``) the text ``parse_vary`` makes of the value (``0.5``,
            ``vertical``, ``true``, ``LinePath``); for any other list or mapping,
            free text (``parse_vary`` gives it as it was written).
        spec: VALUES as it was written.
    """

    key: str
    values: tuple
    labels: tuple[str, ...]
    spec: str = ""

    def __post_init__(self):
        if not isinstance(self.key, str):
            raise FreeswingError(f"Variation(): key must be a string, got {shown(self.key)}")
        for name in ("values", "labels"):
            if not isinstance(getattr(self, name), tuple):
                raise FreeswingError(
                    f"Variation(): {name} must be a tuple, got {shown(getattr(self, name))}"
                )
        if not all(isinstance(label, str) for label in self.labels):
            raise FreeswingError(f"Variation(): labels must be strings, got {shown(self.labels)}")
        if not isinstance(self.spec, str):
            raise FreeswingError(f"Variation(): spec must be a string, got {shown(self.spec)}")
        parse_key(self.key)  # a well-formed key (whether the scenario has it is checked later)
        if not self.values:
            raise FreeswingError(f"--vary {self.key} gives no values")
        if len(self.labels) != len(self.values):
            raise FreeswingError(f"--vary {self.key}: one label per value is needed")
        seen = {}
        for value, label in zip(self.values, self.labels):
            bad = _not_finite(value)
            if bad is not None:
                raise FreeswingError(
                    f"--vary {self.key}: values must be finite where they are numbers, got "
                    f"{shown(bad)} (in the value {label})"
                )
            try:
                canonical = json.dumps(value, sort_keys=True)
            except (TypeError, ValueError):
                raise FreeswingError(
                    f"Variation(): values must be YAML data (numbers, strings, booleans, lists, "
                    f"mappings), got {shown(value)}"
                ) from None
            if canonical in seen:
                # The value as parse_vary writes it (a number, a string, a boolean, a
                # kind's defaults), else as its label or JSON; both labels when they differ.
                first, made = seen[canonical], _value_label(value)
                text = made if made is not None else label if first == label else canonical
                labels = "" if first == label else f" (labelled {first!r} and {label!r})"
                raise FreeswingError(f"--vary {self.key} lists the value {text} twice{labels}")
            seen[canonical] = label
        given = {}
        for value, label in zip(self.values, self.labels):
            made = _value_label(value)
            if made is not None and label != made:
                raise FreeswingError(
                    f"Variation(): the label of the value {json.dumps(value)} of {self.key} must "
                    f"be {made!r} (the text parse_vary makes of it), got {label!r}"
                )
            if label in given:
                raise FreeswingError(
                    f"--vary {self.key}: the values {json.dumps(given[label])} and "
                    f"{json.dumps(value)} have the same label {label!r}; each value needs its own"
                )
            given[label] = value

    @property
    def scalar(self) -> bool:
        """Every value is a number, a string or a boolean (a table column of its own type)."""
        return all(isinstance(v, int | float | str | bool) for v in self.values)

    @property
    def numeric(self) -> bool:
        """Every value is a number (not a boolean)."""
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values)

    def column(self, value):
        """How a value of this variation is stored in the table."""
        if self.scalar:
            return value
        return self.labels[self.values.index(value)]


def _not_finite(value):
    """The first number in ``value`` (a number, or lists and mappings of them) that is
    NaN or infinite; None when there is none."""
    if isinstance(value, float | np.floating) and not math.isfinite(value):
        return value
    if isinstance(value, list | tuple):
        items = value
    elif isinstance(value, dict):
        items = value.values()
    else:
        return None
    for item in items:
        bad = _not_finite(item)
        if bad is not None:
            return bad
    return None


def _split_items(text: str) -> list[str]:
    """Splits on commas that are not inside brackets, braces or quotes."""
    items, depth, quote, current = [], 0, None, []
    for char in text:
        if quote:
            quote = None if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            items.append("".join(current))
            current = []
            continue
        current.append(char)
    items.append("".join(current))
    return [item.strip() for item in items]


def _round(x: float) -> float:
    return float(f"{x:.{SIGNIFICANT_DIGITS}g}")


def _number(text: str):
    # A whole number of more than 18 digits is the float it stands for (Python will not
    # read an int of 5,000 digits from text; 1e35 and 10**35 are one value to a field).
    digits = len(text.lstrip("+-"))
    return int(text) if _WHOLE.match(text) and digits <= 18 else float(text)


# The most tasks one sweep expands. Each task's scenario is built, written as YAML and
# hashed first: about 3 ms each (pydrake's pure-Python YAML writer takes two thirds),
# so 10,000 tasks take half a minute to prepare (hours to run), 100,000 five minutes.
MAX_TASKS = 10_000


def _range(key: str, item: str, parts: list[str]) -> list:
    where = f"--vary {key}={item if len(item) <= 60 else item[:60] + '...'}"
    if len(parts) != 3:
        raise FreeswingError(
            f"{where}: a range is a:b:n (n evenly spaced values from a to b, both included)"
        )
    a_text, b_text, n_text = parts
    if not _WHOLE.match(n_text):
        raise FreeswingError(
            f"{where}: the count n of a range a:b:n must be a whole number, got {n_text!r}"
        )
    if len(n_text.lstrip("+-")) > 18:  # past MAX_TASKS by far (and past int's text limit)
        raise FreeswingError(
            f"{where}: {n_text[:20]}... values are more than a sweep runs "
            f"({MAX_TASKS:,} tasks at most)"
        )
    a, b, n = float(a_text), float(b_text), int(n_text)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise FreeswingError(f"{where}: the ends of a range must be finite numbers")
    if n < 1:
        raise FreeswingError(f"{where}: the range has no values (n = {n}); n must be at least 2")
    if n == 1 and a != b:
        raise FreeswingError(
            f"{where}: one value cannot include both ends {a_text} and {b_text}; n must be at "
            "least 2"
        )
    if n > MAX_TASKS:
        raise FreeswingError(
            f"{where}: {n:,} values is more than a sweep runs ({MAX_TASKS:,} tasks at most)"
        )
    # b - a (and so the step) and the values between the ends must be floats: 1e308:-1e308
    # has a step past the float range, and numpy's arithmetic would make NaNs of it.
    if not math.isfinite(b - a):
        raise FreeswingError(f"{where}: the range's values pass the float range")
    with np.errstate(over="ignore", invalid="ignore"):
        spaced = np.linspace(a, b, n)
    values = [_round(x) for x in spaced]
    if not all(math.isfinite(x) for x in values):
        raise FreeswingError(f"{where}: the range's values pass the float range")
    if _WHOLE.match(a_text) and _WHOLE.match(b_text) and all(x.is_integer() for x in values):
        return [int(x) for x in values]
    return values


def _yaml_value(key: str, item: str):
    if _NUMBER.match(item):
        return _number(item)
    # The scenario's own YAML: true and false only, a key given twice refused.
    try:
        return parse_yaml(f"value: {item}")["value"]
    except FreeswingError as error:
        raise FreeswingError(f"--vary {key}: the value {item!r}: {error}") from None


def _value_label(value) -> str | None:
    """The label of a value that its value decides (a number, a string, a boolean, a
    kind's defaults); None for any other list or mapping, whose label is free text."""
    if isinstance(value, float):
        return f"{value:g}" if float(f"{value:g}") == value else repr(float(value))
    if isinstance(value, int | str | bool):
        return str(value).lower() if isinstance(value, bool) else str(value)
    if isinstance(value, dict) and set(value) == {"_tag"} and isinstance(value["_tag"], str):
        return value["_tag"].lstrip("!")  # "!LinePath {}": a kind's defaults
    return None


def _label(value, item: str) -> str:
    made = _value_label(value)
    return item if made is None else made


def parse_vary(text: str) -> Variation:
    """``"KEY=VALUES"`` -> a Variation (see the module docstring for VALUES).

    Raises:
        FreeswingError: no ``=``, a malformed key, an empty list, a range
            with no values or a value listed twice, in one sentence.
    """
    if not isinstance(text, str):
        raise FreeswingError(f"--vary takes KEY=VALUES text, got {text!r}")
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not sep or not key:
        raise FreeswingError(f"--vary takes KEY=VALUES, got {text!r}")
    if not spec:
        raise FreeswingError(f"--vary {key}= gives no values")
    values, labels = [], []
    for item in _split_items(spec):
        if not item:
            raise FreeswingError(f"--vary {key}={spec}: an empty item between commas")
        parts = [p.strip() for p in item.split(":")]
        if len(parts) > 1 and all(_NUMBER.match(p) for p in parts):
            numbers = _range(key, item, parts)
            values.extend(numbers)
            labels.extend(_label(x, item) for x in numbers)
        else:
            value = _yaml_value(key, item)
            values.append(value)
            labels.append(_label(value, item))
    return Variation(key=key, values=tuple(values), labels=tuple(labels), spec=spec)


@result_record("freeswing.sweeps.expand()")
class Task:
    """One scenario of a sweep.

    Attributes:
        index: its place in the sweep (product order, the last key fastest).
        values: (key, value) for each variation.
        scenario: the base scenario with those values.
        yaml: the scenario's YAML text (what travels to a worker).
        key: ``task_key`` of the scenario (the hash of ``yaml``).

    Its key is checked to be the hash of its ``yaml``.
    """

    index: Count
    values: tuple
    scenario: Scenario
    yaml: str
    key: str

    def __post_init__(self):
        check_fields(self)
        if self.key != yaml_key(self.yaml):
            raise FreeswingError(
                f"Task(): key {self.key!r} is not the key of its YAML text "
                f"({yaml_key(self.yaml)!r}, yaml_key(yaml))"
            )


def _task(index: int, values: tuple, scenario: Scenario) -> Task:
    """The Task of a scenario, its YAML written once."""
    text = dump_scenario(scenario)
    return Task._make(index=index, values=values, scenario=scenario, yaml=text, key=yaml_key(text))


def task_key(scenario: Scenario) -> str:
    """The key a sweep knows a scenario by: 16 hex digits of the SHA-256 of its YAML."""
    return yaml_key(dump_scenario(scenario))


def combinations(variations: list[Variation], *, zip: bool = False) -> list[tuple]:
    """The value tuples of a sweep: the product, or the values side by side with ``zip``."""
    variations = list(variations)
    if not variations:
        raise FreeswingError("a sweep needs at least one --vary KEY=VALUES")
    _distinct(variations)
    columns = [v.values for v in variations]
    total = math.prod(len(c) for c in columns)  # a Python int: no overflow
    if not zip and total > MAX_TASKS:
        sizes = " x ".join(str(len(c)) for c in columns)
        raise FreeswingError(
            f"the sweep has {sizes} = {total:,} tasks, more than {MAX_TASKS:,}; "
            "split it, or vary fewer values"
        )
    if zip:
        sizes = {v.key: len(v.values) for v in variations}
        if len(set(sizes.values())) > 1:
            counts = ", ".join(f"{k} has {n}" for k, n in sizes.items())
            raise FreeswingError(f"--zip needs the same number of values for every key: {counts}")
        if len(columns[0]) > MAX_TASKS:
            raise FreeswingError(
                f"the sweep has {len(columns[0]):,} tasks, more than {MAX_TASKS:,}; "
                "split it, or vary fewer values"
            )
        return list(builtins.zip(*columns))
    return list(itertools.product(*columns))


def _distinct(variations: list) -> None:
    """Refuses a key varied twice."""
    keys = [v.key for v in variations]
    for key in keys:
        if keys.count(key) > 1:
            raise FreeswingError(f"--vary {key} is given twice; list all its values in one --vary")


def check_variations(variations: list[Variation], who: str) -> list:
    """``variations`` as a list of Variation objects (each key once), or one
    FreeswingError sentence."""
    if isinstance(variations, str | bytes) or not hasattr(variations, "__iter__"):
        raise FreeswingError(f"{who} needs a list of variations (parse_vary), got {variations!r}")
    variations = list(variations)
    if not all(isinstance(v, Variation) for v in variations):
        raise FreeswingError(
            f'{who} needs Variation objects (parse_vary("key=values")), got {variations!r}'
        )
    _distinct(variations)
    return variations


def expand(
    base: Scenario,
    variations: list[Variation],
    *,
    zip: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> list[Task]:
    """The tasks of a sweep: ``base`` with each combination of values set.

    Every task is checked like a loaded scenario before any runs, so a key
    the scenario does not have (the message lists the valid keys) or a value
    a field refuses is one FreeswingError naming it. ``progress`` (optional)
    is called as ``progress(done, total)`` after each task is prepared.
    """
    check_scenario_argument(base, "expand")
    variations = check_variations(variations, "expand")
    if not isinstance(zip, bool):
        raise FreeswingError(f"zip must be true or false, got {zip!r}")
    if progress is not None and not callable(progress):
        raise FreeswingError(f"progress must be a function (done, total) or None, got {progress!r}")
    tasks, seen = [], {}
    everything = combinations(variations, zip=zip)
    for index, values in enumerate(everything):
        scenario = base
        for variation, value in builtins.zip(variations, values):
            scenario = with_value(scenario, variation.key, value)
        pairs = tuple((v.key, value) for v, value in builtins.zip(variations, values))
        task = _task(index, pairs, scenario)
        key = task.key
        if key in seen:
            first = ", ".join(f"{k}={json.dumps(x)}" for k, x in seen[key])
            again = ", ".join(f"{k}={json.dumps(x)}" for k, x in pairs)
            raise FreeswingError(
                f"two tasks of the sweep are the same scenario: {first} and {again}"
            )
        seen[key] = pairs
        tasks.append(task)
        if progress is not None:
            progress(index + 1, len(everything))
    return tasks


def describe(base: Scenario, variations: list[Variation], *, zip: bool = False) -> dict:
    """What identifies a sweep (sweep.json): the keys, their values and the mode.

    Two sweeps with the same description and base scenario have the same tasks.
    """
    check_scenario_argument(base, "describe")
    variations = check_variations(variations, "describe")
    if not isinstance(zip, bool):
        raise FreeswingError(f"zip must be true or false, got {zip!r}")
    return {
        "base_scenario": base.name,
        "mode": "zip" if zip else "product",
        "keys": [v.key for v in variations],
        "values": [list(v.values) for v in variations],
        "specs": [v.spec for v in variations],
        "tasks": len(combinations(variations, zip=zip)),
    }


def plot_keys(
    variations: list[Variation], *, zip: bool = False, keys: list[str] | None = None
) -> list[str]:
    """The keys a figure is drawn over: ``keys`` if given, else by rule.

    The rule: over the first two keys with at least 3 values each (a heat
    map), else over the first such key, else the first key (lines); with
    ``zip`` always lines over the first key.
    """
    variations = check_variations(variations, "plot_keys")
    names = [v.key for v in variations]
    if keys:
        keys = list(keys)
        for key in keys:
            if key not in names:
                raise FreeswingError(
                    f"--plot {key} is not a varied key; the varied keys are {', '.join(names)}"
                )
        if len(keys) > 2 or len(set(keys)) != len(keys):
            raise FreeswingError(
                "--plot takes one varied key (lines) or two distinct ones (a heat map)"
            )
        if zip and len(keys) == 2:
            raise FreeswingError("a --zip sweep has no grid to draw a heat map on; --plot one key")
        return keys
    if zip:
        return names[:1]
    wide = [v.key for v in variations if len(v.values) >= 3]
    return wide[:2] if wide else names[:1]


# expand and describe check each of their arguments themselves, in their own sentences.
check_arguments(globals(), skip=("expand", "describe"))
