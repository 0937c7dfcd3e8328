"""Figures of a sweep: a metric over one or two varied keys, outcomes marked.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend choice).
Two keys give a heat map (one panel per combination of the other keys), one
key gives lines (one line per combination of the others). Rows that did not
complete are marked: hatched cells with a letter in a heat map, a symbol of
their outcome on a line (at the axis' foot when the row has no value).
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Sequence

import numpy as np
from matplotlib import patheffects
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from freeswing.plots.tracking import plain_text
from freeswing.sweeps.tasks import DEFAULT_METRIC, ROW_OUTCOMES, metric_list
from freeswing.sweeps.variations import check_variations, combinations, plot_keys
from freeswing.systems.arguments import check_arguments
from freeswing.systems.arguments import shown as shown_value
from freeswing.systems.dynamics import FreeswingError

MAX_PANELS = 12
LETTERS = {
    "singularity": "S",
    "limit": "L",
    "tracking_lost": "T",
    "stalled": "W",
    "integrator_failure": "I",
    "refused": "R",
    "error": "E",
}
MARKERS = {
    "singularity": "X",
    "limit": "v",
    "tracking_lost": "P",
    "stalled": "*",
    "integrator_failure": "^",
    "refused": "s",
    "error": "D",
}
OUTCOME_COLORS = {
    "singularity": (0.80, 0.10, 0.10),
    "limit": (0.90, 0.45, 0.0),
    "tracking_lost": (0.10, 0.45, 0.80),
    "stalled": (0.55, 0.35, 0.15),
    "integrator_failure": (0.55, 0.20, 0.70),
    "refused": (0.45, 0.45, 0.45),
    "error": (0.0, 0.0, 0.0),
}


# Axis names with units for the keys and metrics a sweep plots; any other key is shown as
# it is written.
AXIS_LABELS = {
    "path.radius": "path radius (m)",
    "path.t_final": "path duration (s)",
    "initial.passive_angle_deg": "passive link's start angle (deg)",
    "controller_model.masses[2]": "link 3's mass, believed (kg)",
    "controller_model.lengths[2]": "link 3's length, believed (m)",
    "max_abs_torque_Nm": "peak torque (N m)",
    "max_tracking_error_m": "largest tracking error (m)",
    "final_tracking_error_m": "final tracking error (m)",
    "q1_max_travel_turns": "joint 1's largest travel (turns)",
    "min_singularity_measure": "smallest det(D D^T)",
    "sim_seconds": "simulated time (s)",
    "stop_time_s": "stop time (s)",
}


def axis_label(key: str) -> str:
    """``key`` named with its unit where it has one (``path.radius`` -> path radius (m))."""
    return AXIS_LABELS.get(key, key)


def _index(variation):
    """value (or its label, as a table stores it) -> position."""
    lookup = {}
    for i, (value, label) in enumerate(zip(variation.values, variation.labels)):
        lookup[json.dumps(value, sort_keys=True)] = i
        lookup.setdefault(json.dumps(label), i)
    return lambda v: lookup.get(json.dumps(v, sort_keys=True))


def _order(variation) -> list[int]:
    """Positions sorted by value for numbers, as given otherwise."""
    if variation.numeric:
        return sorted(range(len(variation.values)), key=lambda i: variation.values[i])
    return list(range(len(variation.values)))


def _value(row, metric):
    x = row.get(metric)
    return float(x) if x is not None and math.isfinite(float(x)) else math.nan


def _norm(values: np.ndarray):
    finite = values[np.isfinite(values)]
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 100:
        return LogNorm(finite.min(), finite.max())
    if finite.size:
        low, high = finite.min(), finite.max()
        return Normalize(low, high if high > low else low + 1)
    return Normalize(0, 1)


def _combination_label(others, combo) -> str:
    return ", ".join(f"{v.key}={v.labels[i]}" for v, i in zip(others, combo)) or "all"


def _combinations(others):
    import itertools

    return list(itertools.product(*(range(len(v.values)) for v in others)))


# ``rows`` and ``variations`` are checked below, each with its own sentence.
def draw_sweep_figure(
    rows,
    variations,
    *,
    metric: str | Sequence[str] = DEFAULT_METRIC,
    title: str = "",
    zip: bool = False,
    keys: Sequence[str] | None = None,
) -> Figure:
    """Metrics of a sweep's rows over one or two of its varied keys.

    Args:
        rows: the finished rows (``SweepResult.rows``, or a table's
            ``to_pylist()``); missing tasks are left blank.
        variations: the sweep's Variation objects.
        metric: a numeric column (METRICS), or several (a list, or names
            joined by commas): one row of panels each.
        title: the figure's title (the counts per outcome are added).
        zip: the sweep zipped its values (no grid: lines).
        keys: the keys to draw over (default: ``plot_keys``'s rule).
    """
    variations = check_variations(variations, "draw_sweep_figure")
    if isinstance(rows, str | bytes | dict) or not hasattr(rows, "__iter__"):
        raise FreeswingError(f"draw_sweep_figure needs a list of rows (mappings), got {rows!r}")
    rows = list(rows)
    if not all(isinstance(row, dict) for row in rows):
        raise FreeswingError("draw_sweep_figure needs rows that are mappings (column: value)")
    for row in rows:
        if row.get("outcome") not in ROW_OUTCOMES:
            raise FreeswingError(
                f"draw_sweep_figure(): each row's outcome must be one of "
                f"{', '.join(ROW_OUTCOMES)}, got {shown_value(row.get('outcome'))}"
            )
    metrics = metric_list(metric)
    variations = list(variations)
    combinations(variations, zip=zip)  # a sweep's grid: at least a key, at most MAX_TASKS cells
    keys = plot_keys(variations, zip=zip, keys=keys)
    by_key = {v.key: v for v in variations}
    axes_vars = [by_key[k] for k in keys]
    others = [v for v in variations if v.key not in keys]
    other_pos = [variations.index(v) for v in others]
    index = {v.key: _index(v) for v in variations}
    placed = []
    for row in rows:
        where = tuple(index[v.key](row.get(v.key)) for v in variations)
        if None not in where:
            placed.append((where, row))

    counts = {o: 0 for o in ROW_OUTCOMES}
    for row in rows:
        counts[row["outcome"]] = counts.get(row["outcome"], 0) + 1
    tally = ", ".join(f"{n} {o.replace('_', ' ')}" for o, n in counts.items() if n)
    title = plain_text(title)
    heading = f"{title} ({tally or 'no rows'})" if title else f"{tally or 'no rows'}"

    if zip or len(keys) == 1:
        figure = Figure(figsize=(8.5, 1.0 + 3.6 * len(metrics)), layout="constrained")
        combos = [()] if zip else _combinations(others)
        groups = []
        for combo in combos:
            members = [
                row for where, row in placed if zip or tuple(where[p] for p in other_pos) == combo
            ]
            label = _combination_label(others, combo) if others and not zip else None
            groups.append((label, members))
        for k, name in enumerate(metrics):
            ax = figure.add_subplot(len(metrics), 1, k + 1)
            _lines(ax, groups, axes_vars[0], name, index, legend=k == 0)
        figure.suptitle(textwrap.fill(heading, 60))
        return figure

    x_var, y_var = axes_vars
    combos = _combinations(others)
    per_metric = max(1, MAX_PANELS // len(metrics))
    shown = combos[:per_metric]
    if len(metrics) == 1:
        columns = min(3, len(shown))
        lines = math.ceil(len(shown) / columns)
    else:
        columns, lines = len(shown), len(metrics)
    figure = Figure(figsize=(4.6 * columns + 1.4, 4.0 * lines + 0.6), layout="constrained")
    grid = figure.add_gridspec(lines, columns)
    x_at, y_at = variations.index(x_var), variations.index(y_var)
    for m, name in enumerate(metrics):
        values = np.full((len(shown), len(y_var.values), len(x_var.values)), math.nan)
        outcomes = np.full(values.shape, "", dtype=object)
        for where, row in placed:
            combo = tuple(where[p] for p in other_pos)
            if combo in shown:
                k = shown.index(combo)
                values[k, where[y_at], where[x_at]] = _value(row, name)
                outcomes[k, where[y_at], where[x_at]] = row["outcome"]
        norm = _norm(values)
        row_axes = []
        for k, combo in enumerate(shown):
            cell = grid[k // columns, k % columns] if len(metrics) == 1 else grid[m, k]
            ax = figure.add_subplot(cell)
            image = _heat_map(ax, values[k], outcomes[k], x_var, y_var, norm)
            if others:
                ax.set_title(_combination_label(others, combo), fontsize=9)
            row_axes.append(ax)
        colorbar = figure.colorbar(image, ax=row_axes, shrink=0.9)
        colorbar.set_label(axis_label(name))
    marked = [o for o in LETTERS if counts.get(o)]
    if marked:
        figure.legend(
            handles=[
                Patch(
                    facecolor="none",
                    edgecolor=OUTCOME_COLORS[o],
                    hatch="///",
                    label=f"{LETTERS[o]}: {o.replace('_', ' ')}",
                )
                for o in marked
            ],
            loc="outside lower center",
            ncols=len(marked),
            fontsize=8,
        )
    if len(combos) > len(shown):
        heading += f"; the first {len(shown)} of {len(combos)} panels"
    figure.suptitle(textwrap.fill(heading, 60))
    return figure


def _ticks(ax, variation, axis: str):
    order = _order(variation)
    labels = [variation.labels[i] for i in order]
    step = max(1, math.ceil(len(labels) / 12))
    positions = list(range(0, len(labels), step))
    setter = ax.set_xticks if axis == "x" else ax.set_yticks
    setter(positions, [labels[p] for p in positions], fontsize=8)


def _heat_map(ax, values, outcomes, x_var, y_var, norm):
    x_order, y_order = _order(x_var), _order(y_var)
    grid = values[np.ix_(y_order, x_order)]
    kinds = outcomes[np.ix_(y_order, x_order)]
    cmap = _colormap()
    image = ax.imshow(
        grid, origin="lower", aspect="auto", cmap=cmap, norm=norm, interpolation="nearest"
    )
    annotate = grid.size <= 100
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            kind = kinds[i, j]
            if kind in LETTERS:
                ax.add_patch(
                    Rectangle(
                        (j - 0.5, i - 0.5),
                        1,
                        1,
                        fill=False,
                        hatch="///",
                        edgecolor=OUTCOME_COLORS[kind],
                        lw=0,
                    )
                )
                ax.text(
                    j,
                    i,
                    LETTERS[kind],
                    ha="center",
                    va="center",
                    fontsize=9,
                    fontweight="bold",
                    color=OUTCOME_COLORS[kind],
                    # Outlined in white: legible on a dark cell as on a light one.
                    path_effects=[patheffects.withStroke(linewidth=2.5, foreground="w")],
                )
            elif annotate and math.isfinite(grid[i, j]):
                shade = norm(grid[i, j])
                ax.text(
                    j,
                    i,
                    f"{grid[i, j]:.3g}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="white" if shade < 0.5 else "black",
                )
    _ticks(ax, x_var, "x")
    _ticks(ax, y_var, "y")
    ax.set(xlabel=axis_label(x_var.key), ylabel=axis_label(y_var.key))
    return image


def _colormap():
    import matplotlib

    return matplotlib.colormaps["viridis"].with_extremes(bad=(0.88, 0.88, 0.88))


def _lines(ax, groups, x_var, metric, index, *, legend: bool = True):
    numeric = x_var.numeric
    position = index[x_var.key]

    def x_of(row):
        i = position(row.get(x_var.key))
        return x_var.values[i] if numeric else i

    finite = [_value(r, metric) for _, rs in groups for r in rs]
    finite = np.array([v for v in finite if math.isfinite(v)])
    log = finite.size and finite.min() > 0 and finite.max() / finite.min() > 100
    marked = set()
    for label, members in groups:
        members = sorted(members, key=x_of)
        # Completed rows joined by a line, broken where a row did not complete.
        ys = [_value(r, metric) if r["outcome"] == "completed" else math.nan for r in members]
        line = ax.plot([x_of(r) for r in members], ys, "o-", ms=4, label=label)[0]
        for row in members:
            kind = row["outcome"]
            if kind == "completed":
                continue
            marked.add(kind)
            y = _value(row, metric)
            style = dict(marker=MARKERS[kind], color=OUTCOME_COLORS[kind], ms=8, ls="none")
            if math.isfinite(y):
                ax.plot([x_of(row)], [y], mec=line.get_color(), mew=1.0, **style)
            else:  # no value: at the axis' foot
                ax.plot(
                    [x_of(row)], [0.02], transform=ax.get_xaxis_transform(), clip_on=False, **style
                )
    if log:
        ax.set_yscale("log")
    for kind in (k for k in MARKERS if k in marked):
        ax.plot(
            [],
            [],
            marker=MARKERS[kind],
            color=OUTCOME_COLORS[kind],
            ls="none",
            label=kind.replace("_", " "),
        )
    if not numeric:
        _ticks(ax, x_var, "x")
    ax.set(xlabel=axis_label(x_var.key), ylabel=axis_label(metric))
    ax.grid(True, alpha=0.3)
    if legend and (any(label for label, _ in groups) or marked):
        # Beside the axes, never over the data.
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


check_arguments(globals())
