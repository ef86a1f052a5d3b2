"""Named extension points: one registry per kind of name a user types.

A :class:`Registry` maps a canonical id (what scenario files, the CLI and the API accept) to an
entry with a display name (what reports print). The CLI's choices, scenario validation, the
report and ``docs/`` all read the same registry, so a name is defined exactly once, where the
extension lives (controllers in :mod:`fodesign.simulation.controllers`, plants in
:mod:`fodesign.scenario.plants`, report sections in :mod:`fodesign.report.sections`, ...).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from fodesign.errors import ScenarioError, echo

T = TypeVar("T")


@dataclass(frozen=True)
class Entry(Generic[T]):
    """One registered name: ``id`` (canonical), ``display`` (for reports), ``value``, ``doc``."""

    id: str
    display: str
    value: T
    doc: str = ""


class Registry(Generic[T]):
    """Canonical ids → entries, in registration order.

    Parameters
    ----------
    kind : str
        What is registered (``"controller"``), for messages.
    field : str
        The field an unknown id is reported against (``"controller"``, ``"dynamics.type"``).
    """

    def __init__(self, kind: str, field: str) -> None:
        self.kind = kind
        self.field = field
        self._entries: dict[str, Entry[T]] = {}

    def register(self, id: str, value: T, *, display: str | None = None, doc: str = "") -> T:
        """Add ``value`` under ``id``; a second registration of the same id is a bug."""
        if not isinstance(id, str) or not id.replace("-", "_").isidentifier():
            raise ValueError(f"{self.kind} id: expected an identifier, got {id!r}")
        if id in self._entries:
            raise ValueError(f"{self.kind} id: {id!r} is registered already")
        self._entries[id] = Entry(id, display or id, value, doc)
        return value

    def decorator(self, id: str, *, display: str | None = None, doc: str = "") -> Callable[[T], T]:
        """``@registry.decorator("name")`` form of :meth:`register`."""

        def add(value: T) -> T:
            return self.register(id, value, display=display, doc=doc)

        return add

    def unregister(self, id: str) -> None:
        """Remove ``id`` (for test fixtures that register a temporary entry)."""
        self._entries.pop(id, None)

    def entry(self, id: object, field: str | None = None) -> Entry[T]:
        """The entry of ``id``; an unknown id is a :class:`ScenarioError` listing the choices."""
        if isinstance(id, str) and id in self._entries:
            return self._entries[id]
        raise ScenarioError(field or self.field, f"expected one of {self.names()}, got {echo(id)}")

    def get(self, id: object, field: str | None = None) -> T:
        """The value registered under ``id`` (see :meth:`entry`)."""
        return self.entry(id, field).value

    def display(self, id: str) -> str:
        """The display name of ``id``."""
        return self.entry(id).display

    def names(self) -> list[str]:
        """Canonical ids, in registration order."""
        return list(self._entries)

    def entries(self) -> list[Entry[T]]:
        """All entries, in registration order."""
        return list(self._entries.values())

    def __getitem__(self, id: str) -> T:
        """``registry[id]``: the value, KeyError for an unknown id (mapping semantics, for
        code that has validated ``id``; user input goes through :meth:`get`)."""
        return self._entries[id].value

    def __contains__(self, id: object) -> bool:
        return id in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._entries))

    def __len__(self) -> int:
        return len(self._entries)
