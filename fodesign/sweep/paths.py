"""Dotted scenario paths of a campaign: ``followers.*.faults.0.start``, ``gamma[3-8]``.

A path's segments are mapping keys (``fnmatch`` patterns select several keys), list indices
and ``*`` (every element of a list); :func:`expand_path` turns a path into the concrete leaves
(tuples of keys and indices) it selects in a base scenario's data, :func:`get_at` and
:func:`set_at` read and write one leaf. An optional section (:data:`OPTIONAL_SECTIONS`) has
known keys although the base file leaves it out.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping, Sequence

from fodesign.errors import ScenarioError, echo
from fodesign.scenario.baselines import default_data as baselines_defaults


def split_path(path: str) -> tuple[str, ...]:
    """``"followers.*.faults.0.start"`` -> its segments."""
    parts = tuple(path.split("."))
    if not path or any(not p for p in parts):
        raise ScenarioError("path", f"expected a dotted path such as 'controller.gamma3', "
                                    f"got {echo(path)}")  # fmt: skip
    return parts


#: Optional scenario sections a campaign may set although the base file leaves them out: each
#: with its keys and defaults (missing mappings on the way are created when a case is built).
#: Only these keys are known there, so a misspelled one is still an unknown path.
OPTIONAL_SECTIONS: Mapping[str, Mapping] = {"baselines": baselines_defaults()}


def _optional(where: tuple) -> object:
    """The default at ``where`` inside :data:`OPTIONAL_SECTIONS`, or None."""
    node: object = OPTIONAL_SECTIONS
    for k in where:
        if not isinstance(node, Mapping) or k not in node:
            return None
        node = node[k]
    return node


def _mapping_keys(node: object, prefix: tuple) -> list | None:
    """The keys a path may take below ``prefix``: the data's, and those of an optional section
    the data leaves out (None: ``node`` is no mapping and no optional section is there)."""
    opt = _optional(prefix)
    if not isinstance(node, Mapping) and not (node is None and isinstance(opt, Mapping)):
        return None
    keys = list(node) if isinstance(node, Mapping) else []
    if isinstance(opt, Mapping):
        keys += [k for k in opt if k not in keys]
    return keys


def expand_path(data: object, path: str, field: str) -> list[tuple]:
    """Every concrete leaf (a tuple of keys and indices) that ``path`` selects in ``data``.

    A segment that matches nothing is an unknown path: a value that the base scenario leaves
    to its default must be written into the base file before a campaign can vary it, except
    in an optional section (:data:`OPTIONAL_SECTIONS`, e.g. ``baselines.pid.kp``), whose keys
    are known without it.
    """
    parts = split_path(path)
    found: list[tuple] = [()]
    for seg in parts:
        nxt = []
        for prefix in found:
            node = get_at(data, prefix)
            mkeys = _mapping_keys(node, prefix)
            if mkeys is not None:
                keys = [k for k in mkeys if isinstance(k, str) and fnmatch.fnmatchcase(k, seg)]
                nxt.extend(prefix + (k,) for k in keys)
            elif isinstance(node, Sequence) and not isinstance(node, str):
                if seg == "*":
                    nxt.extend(prefix + (k,) for k in range(len(node)))
                elif seg.isdigit() and int(seg) < len(node):
                    nxt.append(prefix + (int(seg),))
            if not nxt or nxt[-1][: len(prefix)] != prefix:
                where = ".".join(str(p) for p in prefix) or "the scenario"
                raise ScenarioError(field, f"unknown path: {where} has no {seg!r} "
                                           f"(expected a key, an index or '*')")  # fmt: skip
        found = nxt
    return found


def get_at(data: object, where: tuple) -> object:
    """The value at a concrete path (a key the data leaves out: its optional default, or
    None)."""
    node = data
    for k in where:
        if node is None or (isinstance(node, Mapping) and k not in node):
            return _optional(where)
        node = node[k]
    return node


def set_at(data: object, where: tuple, value: object) -> None:
    """Set the value at a concrete path in place, creating the mappings of an optional
    section the data leaves out (``baselines`` and ``baselines.pid`` for
    ``baselines.pid.kp``)."""
    node = data
    for k in where[:-1]:
        if isinstance(node, Mapping) and node.get(k) is None:
            node[k] = {}
        node = node[k]
    node[where[-1]] = value


def leaf_size(value: object) -> int | None:
    """Length of a numeric vector leaf, or None for a scalar (or a missing value)."""
    if isinstance(value, Sequence) and not isinstance(value, str):
        return len(value)
    return None
