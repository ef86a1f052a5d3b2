"""Drawing the cases of a campaign: grid cells crossed with Monte Carlo draws.

Case ``c`` of a campaign with ``M = cases`` draws per cell is grid cell ``c // M`` (full
factorial, the last grid path varying fastest) and draw ``m = c % M``. Draw ``m`` takes its
numbers from ``numpy.random.SeedSequence(seed).spawn(M)[m]`` (built directly as
``SeedSequence(seed, spawn_key=(m,))``, the same sequence), so a case never depends on the
number or order of workers, and every grid cell sees the same draws (common random numbers:
a map compares its cells on the same initial states and faults).
"""

from __future__ import annotations

import copy
import functools
import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fodesign.scenario.load import parse_yaml
from fodesign.sweep.distributions import DISTRIBUTIONS
from fodesign.sweep.paths import expand_path, get_at, leaf_size, set_at
from fodesign.sweep.spec import Campaign, Distribution


@dataclass(frozen=True)
class Case:
    """One case: its index, draw and grid cell, the values to set, and its table columns."""

    index: int
    draw: int
    cell: tuple[int, ...]
    assignments: tuple[tuple[tuple, object], ...]
    parameters: dict


def seed_sequence(seed: int, draw: int) -> np.random.SeedSequence:
    """``SeedSequence(seed).spawn(n)[draw]`` for any ``n > draw``, without spawning ``n``."""
    return np.random.SeedSequence(seed, spawn_key=(draw,))


@functools.lru_cache(maxsize=8)
def parsed_base(text: str) -> object:
    """The parsed YAML of a base scenario, once per process (never modify it: copy)."""
    return parse_yaml(text)


def base_data(campaign: Campaign) -> dict:
    """A fresh copy of the base scenario's parsed YAML (parsed once per process)."""
    return copy.deepcopy(parsed_base(campaign.base_text))


def _sample(d: Distribution, size: int | None, rng: np.random.Generator) -> object:
    return DISTRIBUTIONS[d.kind].sample(d.args, size, rng)


def _cell_value(value: object) -> object:
    """A table cell: numbers and strings as they are, anything else as JSON."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        return json.dumps(value, sort_keys=True)
    return float(value) if not isinstance(value, str) else value


def table_columns(column: str, value: object, size: int | None, out: dict) -> None:
    """Add ``value``'s table cells to ``out``: one column, or ``column.k`` per vector entry."""
    if size and isinstance(value, Sequence) and not isinstance(value, str) and len(value) == size:
        for k, v in enumerate(value):
            out[f"{column}.{k}"] = _cell_value(v)
    else:
        out[column] = _cell_value(value)


def _label(leaf: tuple) -> str:
    return ".".join(str(k) for k in leaf)


def case_at(campaign: Campaign, index: int, *, base: dict | None = None) -> Case:
    """The ``index``-th case of ``campaign`` (module docstring); ``base``: its parsed base."""
    if not 0 <= index < campaign.n_cases:
        raise ValueError(f"index: expected an integer in [0, {campaign.n_cases}), got {index}")
    base = base_data(campaign) if base is None else base
    cell_no, draw = divmod(index, campaign.cases)
    shape = tuple(len(v) for _, v in campaign.grid)
    cell = tuple(int(k) for k in np.unravel_index(cell_no, shape)) if shape else ()
    sets: list[tuple[tuple, object]] = []
    params: dict = {}
    for (path, values), k in zip(campaign.grid, cell, strict=True):
        for leaf in expand_path(base, path, f"grid.{path}"):
            sets.append((leaf, copy.deepcopy(values[k])))
        table_columns(path, values[k], None, params)
    rng = np.random.default_rng(seed_sequence(campaign.seed, draw))
    for path, dist in campaign.vary:
        leaves = expand_path(base, path, f"vary.{path}")
        size = leaf_size(get_at(base, leaves[0]))
        if dist.shared:
            value = _sample(dist, size, rng)
            sets.extend((leaf, _as_set(leaf, dist, copy.deepcopy(value))) for leaf in leaves)
            table_columns(path, value, size, params)
            continue
        for leaf in leaves:
            value = _sample(dist, size, rng)
            sets.append((leaf, _as_set(leaf, dist, value)))
            table_columns(_label(leaf), value, size, params)
    return Case(index=index, draw=draw, cell=cell, assignments=tuple(sets), parameters=params)


def _is_number(x: object) -> bool:
    if isinstance(x, list | tuple):
        return all(map(_is_number, x))
    return isinstance(x, int | float) and not isinstance(x, bool)


def _as_set(leaf: tuple, dist: Distribution, value: object) -> object:
    """What a case writes at ``leaf``: the drawn value, except a fault bias drawn from a
    ``choice`` (a kind with ``options``) of forms, an expression among them: written
    ``{one_of: forms, pick: k}``, so every case keeps one formulation
    (:mod:`fodesign.symbolic.parameters`) and the picked form is a number of ``p``; the table
    keeps the drawn value."""
    bias = len(leaf) >= 3 and leaf[-1] == "bias" and leaf[-3] == "faults"
    if not DISTRIBUTIONS[dist.kind].options or not bias or all(map(_is_number, dist.args)):
        return value
    return {"one_of": copy.deepcopy(list(dist.args)), "pick": dist.args.index(value)}


def apply(base: dict, assignments: Sequence[tuple[tuple, object]]) -> dict:
    """A copy of ``base`` with every ``(leaf, value)`` of a case set."""
    data = copy.deepcopy(base)
    for leaf, value in assignments:
        set_at(data, tuple(leaf), copy.deepcopy(value))
    return data
