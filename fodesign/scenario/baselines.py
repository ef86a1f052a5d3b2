"""The optional ``baselines:`` section: parameters of the comparison controllers of section 5.2.

::

    baselines:
      pid:   {kp: 0.8, ki: 0.5, kd: 0.2, filter_time: 0.05, integral_limit: null}
      type1: {input_scale: 45, rate_scale: 180, output_scale: 20, filter_time: 0.05}

Every key is optional; the defaults (:data:`DEFAULTS`) are section 5.2's PID gains and the
documented choices of :mod:`fodesign.baselines.pid` / :mod:`fodesign.baselines.type1` for what
the paper leaves open, so a file without the section runs the paper's baselines bit for bit.
Gains and scalings are a number (every axis) or a list of ``n_state`` numbers (one per state
component, "per axis"); they are shared by all followers (the baselines have one law, section
5.2). ``filter_time`` is one number. ``null`` keeps the default (for ``integral_limit``: off).
The type-1 defaults ``input_scale = 45``, ``rate_scale = 180`` are the scalings whose
small-signal gains at ``output_scale = 20`` equal the PID's ``K_p = 0.8`` and ``K_d = 0.2``
(:mod:`fodesign.baselines.type1`); the three are independent parameters. This module holds
the numbers once; the laws import them.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from fodesign.errors import ScenarioError
from fodesign.scenario.fields import keys, number

__all__ = ["DEFAULTS", "BaselinesSpec", "PidSpec", "Type1Spec", "default_data", "parse_baselines"]

KP, KI, KD = 0.8, 0.5, 0.2  # section 5.2
FILTER_TIME = 0.05  # derivative filter T_f [s]: not given in the paper (fodesign.baselines.pid)
U_MAX = 20.0  # type-1 output at full saturation: not given in the paper
#: Type-1 input scalings with small-signal gains K_p, K_d at U_MAX: ``1.5 U_MAX / c(1,1) / K``
#: (slope 3/2 of the Mamdani surface at 0, c(1,1) = 5/6; the law's own default, tested equal).
E_SCALE = U_MAX / (5.0 / 6.0) * 1.5 / KP  # 45
DE_SCALE = U_MAX / (5.0 / 6.0) * 1.5 / KD  # 180

#: A gain or scaling: one number for every axis, or one per state component.
Gain = float | tuple[float, ...]


@dataclass(frozen=True)
class PidSpec:
    """``baselines.pid`` (:func:`fodesign.baselines.pid_baseline`); ``integral_limit`` None =
    no anti-windup."""

    kp: Gain = KP
    ki: Gain = KI
    kd: Gain = KD
    filter_time: float = FILTER_TIME
    integral_limit: Gain | None = None


@dataclass(frozen=True)
class Type1Spec:
    """``baselines.type1`` (:func:`fodesign.baselines.type1_baseline`): the error and
    error-rate values at which the inputs saturate, and the output at full saturation."""

    input_scale: Gain = E_SCALE
    rate_scale: Gain = DE_SCALE
    output_scale: Gain = U_MAX
    filter_time: float = FILTER_TIME


@dataclass(frozen=True)
class BaselinesSpec:
    """The scenario's ``baselines`` section (module docstring)."""

    pid: PidSpec = field(default_factory=PidSpec)
    type1: Type1Spec = field(default_factory=Type1Spec)


#: The section with every default written out, as scenario data (``null`` = None).
DEFAULTS: Mapping[str, Mapping[str, object]] = {
    "pid": {"kp": KP, "ki": KI, "kd": KD, "filter_time": FILTER_TIME, "integral_limit": None},
    "type1": {"input_scale": E_SCALE, "rate_scale": DE_SCALE, "output_scale": U_MAX,
              "filter_time": FILTER_TIME},
}  # fmt: skip


def default_data() -> dict:
    """A fresh copy of :data:`DEFAULTS` (what a campaign may set on a file without it)."""
    return copy.deepcopy(dict(DEFAULTS))


def _gain(x: object, where: str, n: int, *, positive: bool) -> Gain:
    """A number, or a list of ``n`` numbers (each >= 0, or > 0 when ``positive``)."""
    if isinstance(x, Sequence) and not isinstance(x, str):
        if len(x) != n:
            raise ScenarioError(where, f"expected a number or a list of {n} numbers (one per "
                                       f"state component), got {len(x)} numbers")  # fmt: skip
        return tuple(number(v, f"{where}[{k}]", lo=0.0, lo_open=positive) for k, v in enumerate(x))
    return number(x, where, lo=0.0, lo_open=positive)


def _section(raw: object, where: str) -> dict:
    """The mapping at ``where`` (absent or ``null``: empty), unknown keys refused."""
    if raw is None:
        return {}
    return keys(raw, where, set(DEFAULTS[where.rpartition(".")[2]]))


def parse_baselines(raw: object, n: int) -> BaselinesSpec:
    """Validate the ``baselines`` section (None: every default) for ``n``-component states.

    Raises
    ------
    ScenarioError
        Naming the field, e.g. ``baselines.pid.kp[1]: expected a number >= 0, got -1``.
    """
    if raw is None:
        return BaselinesSpec()
    d = keys(raw, "baselines", set(DEFAULTS))
    p, t1 = _section(d.get("pid"), "baselines.pid"), _section(d.get("type1"), "baselines.type1")

    def get(sec: dict, key: str, where: str, *, positive: bool) -> Gain | None:
        x = sec.get(key)
        return None if x is None else _gain(x, f"{where}.{key}", n, positive=positive)

    def scalar(sec: dict, key: str, where: str) -> float:
        x = sec.get(key)
        return FILTER_TIME if x is None else number(x, f"{where}.{key}", lo=0.0, lo_open=True)

    wp, wt = "baselines.pid", "baselines.type1"
    gains = {k: get(p, k, wp, positive=False) for k in ("kp", "ki", "kd")}
    pid = PidSpec(
        **{k: v for k, v in gains.items() if v is not None},
        filter_time=scalar(p, "filter_time", wp),
        integral_limit=get(p, "integral_limit", wp, positive=True),
    )
    scales = {k: get(t1, k, wt, positive=True)
              for k in ("input_scale", "rate_scale", "output_scale")}  # fmt: skip
    type1 = Type1Spec(**{k: v for k, v in scales.items() if v is not None},
                      filter_time=scalar(t1, "filter_time", wt))  # fmt: skip
    return BaselinesSpec(pid=pid, type1=type1)
