"""What the tuner sets: a controller's free parameters (:class:`Parameter`, registered per
controller id in :data:`TUNABLES`) and the scenario-data paths they write."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fodesign.controller_names import PID, PROPOSED, TYPE1
from fodesign.errors import ScenarioError, echo
from fodesign.registry import Registry

__all__ = [
    "ALIASES", "TUNABLES", "Parameter", "controller_id", "current_values", "explicit_defaults",
    "get_path", "set_path", "variant",
]  # fmt: skip


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Parameter:
    """One coordinate of the tuner: the scenario-data paths it sets and its range.

    ``index`` selects one entry of a vector-valued path (a per-axis gain); ``default`` is the
    value when the base data does not write the path (the loader's default).
    """

    name: str
    paths: tuple[str, ...]
    lo: float
    hi: float
    log: bool = True
    index: int | None = None
    default: float = 1.0

    def to_unit(self, value: float) -> float:
        """The value's coordinate in [0, 1] (clipped)."""
        v = min(max(float(value), self.lo), self.hi)
        if self.log:
            return math.log(v / self.lo) / math.log(self.hi / self.lo)
        return (v - self.lo) / (self.hi - self.lo)

    def from_unit(self, x: float) -> float:
        """The value at coordinate ``x`` (clipped to [0, 1])."""
        x = min(max(float(x), 0.0), 1.0)
        if self.log:
            return float(self.lo * (self.hi / self.lo) ** x)
        return float(self.lo + x * (self.hi - self.lo))


def _proposed(n: int) -> tuple[Parameter, ...]:
    rate = {"lo": 1.0, "hi": 1000.0, "default": 1.0}
    return (
        Parameter("gamma_sign", ("controller.gamma3", "controller.gamma4"), **rate),
        Parameter("gamma_fuzzy", ("controller.gamma5", "controller.gamma6"), **rate),
        Parameter("gamma_gain", ("controller.gamma7", "controller.gamma8"), **rate),
        Parameter("sign_k", ("controller.sign_k",), 1.0, 100.0, default=10.0),
    )


def _pid(n: int) -> tuple[Parameter, ...]:
    # ranges measured on repaired at h = 1e-3 (PECE): above them the explicit solver, not the
    # loop, fails (K_p 500 blows up at 0.014 s; K_d / T_f above ~400)
    out = []
    for gain, lo, hi, default in (("kp", 0.5, 300.0, 0.8), ("ki", 0.01, 1000.0, 0.5),
                                  ("kd", 0.001, 15.0, 0.2)):  # fmt: skip
        out += [Parameter(f"{gain}[{k}]", (f"baselines.pid.{gain}",), lo, hi, index=k,
                          default=default) for k in range(n)]  # fmt: skip
    return tuple(out)


def _type1(n: int) -> tuple[Parameter, ...]:
    # the error, rate and output at which the FLC saturates (fodesign.baselines.type1)
    return (
        Parameter("input_scale", ("baselines.type1.input_scale",), 0.01, 50.0, default=45.0),
        Parameter("rate_scale", ("baselines.type1.rate_scale",), 0.05, 1000.0, default=180.0),
        Parameter("output_scale", ("baselines.type1.output_scale",), 5.0, 2000.0, default=20.0),
    )


#: Controller id -> ``params(n_state) -> tuple[Parameter, ...]``.
TUNABLES: Registry[Callable[[int], tuple[Parameter, ...]]] = Registry(
    "tunable controller", "--controller"
)
TUNABLES.register(PROPOSED, _proposed, display="proposed",
                  doc="gamma3-4, gamma5-6, gamma7-8 of (15) and sign_k")  # fmt: skip
TUNABLES.register(PID, _pid, display="PID", doc="per-axis K_p, K_i, K_d shared by followers")
TUNABLES.register(TYPE1, _type1, display="type-1 fuzzy", doc="input, rate, output scaling")
#: What the CLI accepts for ``--controller`` besides the ids.
ALIASES = {"proposed": PROPOSED}


def controller_id(name: object) -> str:
    """The canonical id of a tunable controller (``proposed`` is ``symbolic``)."""
    name = ALIASES.get(name, name) if isinstance(name, str) else name
    if name not in TUNABLES.names():
        raise ScenarioError("--controller", f"expected one of pid, type1, proposed, got "
                                            f"{echo(name)}")  # fmt: skip
    return str(name)


# ----------------------------------------------------------------------------- data paths
def get_path(data: dict, path: str) -> object:
    """The value at a dotted path of nested mappings (None where absent)."""
    node = data
    for seg in path.split("."):
        if not isinstance(node, dict) or seg not in node:
            return None
        node = node[seg]
    return node


def set_path(data: dict, path: str, value: object) -> None:
    """Set a dotted path in nested mappings, creating the missing ones."""
    parts = path.split(".")
    node = data
    for seg in parts[:-1]:
        node = node.setdefault(seg, {})
    node[parts[-1]] = value


def explicit_defaults(data: dict, params: Sequence[Parameter], n: int) -> dict:
    """``data`` with every tuned path written out (its default where absent), so the campaign
    engine -- which only sets paths the base file writes -- can set them."""
    out = copy.deepcopy(data)
    for p in params:
        for path in p.paths:
            cur = get_path(out, path)
            if p.index is not None:
                vec = list(cur) if isinstance(cur, list) else [p.default if cur is None
                                                                else cur] * n  # fmt: skip
                set_path(out, path, [float(v) for v in vec])
            elif cur is None:
                set_path(out, path, float(p.default))
    return out


def current_values(data: dict, params: Sequence[Parameter]) -> np.ndarray:
    """The base data's value of each parameter (first path; per-follower lists: their mean)."""
    vals = []
    for p in params:
        cur = get_path(data, p.paths[0])
        if p.index is not None and isinstance(cur, list):
            cur = cur[p.index]
        elif isinstance(cur, list):
            cur = float(np.mean(cur))
        vals.append(p.default if cur is None else float(cur))
    return np.array(vals, dtype=float)


def variant(values: Sequence[float], params: Sequence[Parameter], data: dict, n: int) -> dict:
    """``{path: value}`` setting each parameter (vector paths assembled from their entries)."""
    out: dict[str, object] = {}
    for p, v in zip(params, values, strict=True):
        for path in p.paths:
            if p.index is None:
                out[path] = float(v)
            else:
                vec = out.get(path) or list(get_path(data, path) or [p.default] * n)
                vec = [float(x) for x in vec]
                vec[p.index] = float(v)
                out[path] = vec
    return out
