"""Exceptions of the fractional solver (ValueError subclasses naming the offending field).

They derive from the foundation's one root, :class:`fodesign.errors.FodesignError` (exit 2), so a
front end that catches the root reports them in one line.
"""

from __future__ import annotations

from fodesign.errors import FodesignError


class FdeInputError(FodesignError, ValueError):
    """An argument of :func:`fodesign.fde.solve` is invalid; ``field`` names it (exit 2)."""


class WindowError(FdeInputError):
    """The distributed-delay window tau(t) is negative (reaches into the future)."""

    def __init__(self, t: float, component: int, value: float) -> None:
        self.t = t
        self.component = component
        self.value = value
        super().__init__(
            "window",
            f"expected tau(t) >= 0, got tau = {value!r} at t = {t!r} in component {component} "
            "(pass window_policy='abs' or 'clip' to accept it)",
        )


class DelayError(FdeInputError):
    """The discrete delay d(t) is negative or not finite."""

    def __init__(self, t: float, component: int, value: float) -> None:
        self.t = t
        self.component = component
        self.value = value
        super().__init__(
            "delay",
            f"expected finite d(t) >= 0, got d = {value!r} at t = {t!r} in component {component}",
        )
