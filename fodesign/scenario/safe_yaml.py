"""Safe YAML for scenario files: PyYAML's safe loader, with bounds a hostile file cannot pass.

- duplicate keys are refused (PyYAML silently keeps the last one);
- ``1e-3`` is a float (YAML 1.2), as users expect, not the string YAML 1.1 makes of it;
- alias expansion is bounded (:data:`MAX_YAML_NODES`, counted without expanding anything) and
  so is nesting: a billion-laughs file fails in microseconds, with a one-line
  :class:`~fodesign.errors.ScenarioError`.
"""

from __future__ import annotations

import copy
import functools
import re

import yaml

from fodesign.errors import ScenarioError, echo

__all__ = ["MAX_YAML_NODES", "parse_yaml"]


#: Most YAML nodes a scenario may expand to (aliases counted as copies): the paper's file has
#: about 700, a ``scenario scale`` network 68 per follower (677 000 at its 10 000 followers,
#: :data:`fodesign.scenario.synthetic.MAX_FOLLOWERS`: 100 000 refused the files it wrote from
#: 1500 on); a billion-laughs file of 1 KB would expand to 10^9, and is counted unexpanded.
MAX_YAML_NODES = 1_000_000


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe loader that rejects duplicate keys (PyYAML silently keeps the last one) and
    documents that would expand past :data:`MAX_YAML_NODES` nodes through aliases."""

    def compose_document(self):  # type: ignore[override]
        node = super().compose_document()
        _check_expanded_size(node, MAX_YAML_NODES)
        return node


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [x for pair in node.value for x in pair]
    return []


def _check_expanded_size(root: yaml.Node | None, limit: int) -> None:
    """Count the nodes ``root`` expands to, each alias as a full copy, without expanding it:
    every distinct node is visited once (post-order, iterative), so a 1 KB alias bomb costs
    microseconds; a recursive alias is refused too."""
    if root is None:
        return
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, finished = stack.pop()
        key = id(node)
        if finished:
            on_path.discard(key)
            total = 1 + sum(size[id(c)] for c in _children(node))
            if total > limit:
                raise ScenarioError(
                    "scenario",
                    f"expected at most {limit} YAML nodes after alias expansion, got more",
                )
            size[key] = total
            continue
        if key in size:
            continue
        if key in on_path:
            raise ScenarioError("scenario", "expected no recursive YAML alias, got one")
        on_path.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in _children(node) if id(c) not in size)


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            line = f"line {key_node.start_mark.line + 1}"
            raise ScenarioError(line, f"duplicate key {echo(key)}")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 reads 1e-3 and 1.0e8 as strings; accept YAML 1.2 floats, as users expect.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def parse_yaml(text: str, origin: str = "<scenario>") -> object:
    """Parse YAML text safely; syntax errors name the line.

    Alias expansion is bounded (:data:`MAX_YAML_NODES`) and so is nesting (Python's recursion
    limit): both are one-line :class:`ScenarioError` s, never a traceback or a memory blow-up.
    """
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - safe loader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}" if mark is not None else origin
        raise ScenarioError(where, f"malformed YAML: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(origin, f"malformed YAML: {echo(str(exc))}") from None
    except RecursionError:
        raise ScenarioError("scenario", "expected YAML nested less deeply, got too deep") from None


@functools.lru_cache(maxsize=8)
def _parsed_once(text: str, origin: str) -> object:
    return parse_yaml(text, origin)


def parse_yaml_once(text: str, origin: str = "<scenario>") -> object:
    """:func:`parse_yaml` of a text, parsed once per process: a fresh copy of the cached
    result each call (a text parsed again and again, e.g. a campaign's base, costs ~0.05 s a
    parse in pure-Python YAML). Errors as :func:`parse_yaml` (never cached)."""
    return copy.deepcopy(_parsed_once(text, origin))
