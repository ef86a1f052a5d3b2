"""Numbers as parameters: the formulation of a scenario, its key and its parameter vector.

A scenario is *structure* -- topology and edge weights, plant types and their fields,
expressions of ``t`` and the states (with the file's named ``parameters`` substituted), the
fuzzy rule base and sets, which faults exist and which of their biases are expressions --
plus *numbers*. The numbers that campaigns, tuners and the fair comparison vary enter the
CasADi Functions as one parameter vector ``p`` instead of constants:

=====================================  ==============================================
block                                  entries (in this order)
=====================================  ==============================================
controller constants                   ``sign_k``, ``leakage``, ``projection_bound``,
                                       ``projection_tolerance`` of (9), (15)-(17)
gains, per follower ``i``              ``gamma[i][0..7]`` (gamma1..gamma8 of (15))
faults, per follower and window ``w``  ``start``, ``end``, ``effectiveness``, then
(only when faults are applied)         ``pick`` if the bias is ``one_of`` several forms,
                                       then every bias component that is a number (4),
                                       option by option
=====================================  ==============================================

Initial states (plants, leaders, observers, adaptive laws) and the fractional orders are not
in ``p``: the solver takes them at run time (``y0``, ``alpha``). The baselines add their own
gains (:attr:`fodesign.baselines.Baseline.theta`). A number inside an expression of ``t``
(``0.2*cos(2.5*t)``, an uncertainty amplitude) and the plant's matrix ``A`` are structure:
changing them builds a new formulation. A bias written ``{one_of: [0.2, "cos(2.5*t)"], pick:
k}`` puts every option's form in the structure and ``k`` in ``p``, so cases that pick
different forms (a campaign's ``choice`` of biases) share one formulation.

:func:`formulation_key` hashes the structure only (the scenario with every number above, the
initial states, orders, horizon and names of the run blanked), so two scenarios that differ in
numbers only share one key, one built model per process and one compiled loop per machine.
The key is conservative: anything not known to be a number of ``p`` or of the run is part of
it.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from dataclasses import dataclass

import numpy as np
import sympy as sp

from fodesign.scenario.model import FaultWindow, Follower, Scenario
from fodesign.scenario.plants import value_key

__all__ = [
    "CONTROLLER_CONSTANTS",
    "ParameterLayout",
    "bias_options",
    "formulation_key",
    "parameter_layout",
]

#: The scenario-wide controller constants of ``p``, in order (``controller.<name>``).
CONTROLLER_CONSTANTS = ("sign_k", "leakage", "projection_bound", "projection_tolerance")
#: Entries of ``p`` per fault window before its numeric bias components.
FAULT_FIELDS = ("start", "end", "effectiveness")
#: Bump when what the builders read from ``p`` changes (part of every key).
PARAMETERS_VERSION = 2
#: Stands for a number of ``p`` in the structure that :func:`formulation_key` hashes.
_NUMBER = sp.Symbol("_p_number")


def numeric_bias(b: sp.Expr) -> bool:
    """Whether a bias component is a number (an entry of ``p``) rather than an expression."""
    return bool(sp.sympify(b).is_Number)


@dataclass(frozen=True)
class ParameterLayout:
    """Where each number sits in ``p`` (module docstring); a function of the structure only.

    Attributes
    ----------
    names : tuple of str
        Dotted scenario path of every entry (``controller.gamma[2][4]``,
        ``followers[0].faults[0].bias[1]``), 0-based indices.
    gamma : slice
        The ``Q x 8`` gains, follower-major.
    faults : tuple of tuple of int
        Per follower, the indices of its fault entries (empty without faults).
    bias_numeric : tuple of tuple of tuple of tuple of bool
        Per follower, window and bias option (one unless ``one_of``), which bias components
        are numbers (in ``p``).
    picks : tuple of tuple of bool
        Per follower and window, whether its bias is ``one_of`` options (``pick`` in ``p``).
    """

    names: tuple[str, ...]
    gamma: slice
    faults: tuple[tuple[int, ...], ...]
    bias_numeric: tuple[tuple[tuple[tuple[bool, ...], ...], ...], ...]
    picks: tuple[tuple[bool, ...], ...]

    @property
    def size(self) -> int:
        return len(self.names)

    def values(self, scenario: Scenario) -> np.ndarray:
        """``p`` of ``scenario`` (which must have this layout's structure), read-only."""
        c = scenario.controller
        out = [float(getattr(c, k)) for k in CONTROLLER_CONSTANTS]
        out.extend(np.asarray(c.gamma, dtype=float).ravel().tolist())
        for i, f in enumerate(scenario.followers):
            if not self.faults[i]:
                continue
            for w, masks, pick in zip(f.faults, self.bias_numeric[i], self.picks[i],
                                      strict=True):  # fmt: skip
                out.extend([float(w.start), float(w.end), float(w.effectiveness)])
                if pick:
                    out.append(float(w.pick))
                for opt, num in zip(bias_options(w), masks, strict=True):
                    out.extend(float(b) for b, isnum in zip(opt, num, strict=True) if isnum)
        p = np.array(out, dtype=float)
        if p.shape != (self.size,):
            raise ValueError(f"p: expected {self.size} numbers for this formulation, got "
                             f"{p.size}")  # fmt: skip
        p.flags.writeable = False
        return p


def parameter_layout(scenario: Scenario, *, faults: bool) -> ParameterLayout:
    """The layout of ``p`` for ``scenario``'s structure (module docstring)."""
    names = [f"controller.{k}" for k in CONTROLLER_CONSTANTS]
    q = scenario.n_followers
    g0 = len(names)
    names += [f"controller.gamma[{i}][{k}]" for i in range(q) for k in range(8)]
    fault_idx: list[tuple[int, ...]] = []
    numeric: list[tuple[tuple[tuple[bool, ...], ...], ...]] = []
    picks: list[tuple[bool, ...]] = []
    for i, f in enumerate(scenario.followers):
        idx: list[int] = []
        nums: list[tuple[tuple[bool, ...], ...]] = []
        for w, win in enumerate(f.faults if faults else ()):
            base = f"followers[{i}].faults[{w}]"
            entries = [f"{base}.{k}" for k in FAULT_FIELDS]
            if win.options:
                entries.append(f"{base}.bias.pick")
            masks = tuple(tuple(numeric_bias(b) for b in opt) for opt in bias_options(win))
            for j, num in enumerate(masks):
                at = f"{base}.bias.one_of[{j}]" if win.options else f"{base}.bias"
                entries += [f"{at}[{k}]" for k, isnum in enumerate(num) if isnum]
            idx.extend(range(len(names), len(names) + len(entries)))
            names += entries
            nums.append(masks)
        fault_idx.append(tuple(idx))
        numeric.append(tuple(nums))
        picks.append(tuple(bool(w.options) for w in (f.faults if faults else ())))
    return ParameterLayout(tuple(names), slice(g0, g0 + 8 * q), tuple(fault_idx), tuple(numeric),
                           tuple(picks))  # fmt: skip


def bias_options(w: FaultWindow) -> tuple[tuple[sp.Expr, ...], ...]:
    """The bias forms a window's formulation holds: its ``one_of`` options, else its bias."""
    return w.options or (w.bias,)


def _blank_window(w: FaultWindow) -> FaultWindow:
    opts = tuple(tuple(_NUMBER if numeric_bias(b) else b for b in o) for o in bias_options(w))
    return FaultWindow(start=0.0, end=0.0, effectiveness=0.0, bias=opts[0],
                       options=opts if w.options else (), pick=0)  # fmt: skip


def _blank_follower(f: Follower, faults: bool) -> Follower:
    return dataclasses.replace(
        f, order=0.0, initial=np.zeros(f.initial.shape), observer_initial=np.zeros(
            f.observer_initial.shape), faults=tuple(_blank_window(w) for w in f.faults)
        if faults else (),
    )  # fmt: skip


def structure(scenario: Scenario, *, faults: bool) -> Scenario:
    """``scenario`` with the numbers of ``p``, the initial states, orders and the run's
    options and descriptions blanked: what :func:`formulation_key` hashes."""
    c = scenario.controller
    zero = np.zeros(())
    ctrl = dataclasses.replace(
        c, gamma=np.zeros(np.shape(c.gamma)), kappa=zero, eps1=zero, eps2=zero,
        **{k: 0.0 for k in CONTROLLER_CONSTANTS},
        initial_beta=0.0, initial_mu=0.0, initial_n_hat=0.0, initial_m_hat=0.0,
        initial_xi=0.0, initial_xi_lower=None, initial_xi_upper=None,
    )  # fmt: skip
    leaders = tuple(dataclasses.replace(ld, order=0.0, initial=np.zeros(ld.initial.shape))
                    for ld in scenario.leaders)  # fmt: skip
    return dataclasses.replace(
        scenario, name="", description="", source="", state_box=zero, simulation=None,
        report=None, baselines=None, leaders=leaders, controller=ctrl,
        followers=tuple(_blank_follower(f, faults) for f in scenario.followers),
    )  # fmt: skip


def formulation_key(scenario: Scenario, *, faults: bool, extra: object = ()) -> str:
    """SHA-256 (hex) of ``scenario``'s structure (:func:`structure`), ``faults`` and ``extra``
    (e.g. how the model is built): equal for scenarios that differ in numbers only."""
    h = hashlib.sha256()
    _feed(h, (PARAMETERS_VERSION, faults, value_key(extra),
              value_key(structure(scenario, faults=faults))))  # fmt: skip
    return h.hexdigest()


@functools.lru_cache(maxsize=65536)
def _expr_text(e: sp.Basic) -> str:
    # sympy's printer is most of a key's cost; a campaign's cases share their expressions
    return sp.srepr(e)


def _feed(h, x: object) -> None:
    """Hash :func:`value_key`'s output, sympy expressions through :func:`_expr_text`."""
    if isinstance(x, tuple):
        h.update(b"(")
        for v in x:
            _feed(h, v)
        h.update(b")")
    elif isinstance(x, sp.Basic):
        h.update(b"E" + _expr_text(x).encode() + b";")
    elif isinstance(x, bytes):
        h.update(b"B%d:" % len(x) + x)
    else:
        h.update(repr(x).encode() + b";")
