"""The ``fuzzy``, ``controller`` and ``simulation`` sections of a scenario file, validated into
:class:`~fodesign.scenario.model.FuzzySpec`, :class:`~fodesign.scenario.model.ControllerSpec`
and :class:`~fodesign.scenario.model.SimulationSpec` (read by :mod:`fodesign.scenario.load`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fodesign import options
from fodesign.errors import ScenarioError
from fodesign.scenario.fields import frozen_array, keys, matrix, number, per_follower
from fodesign.scenario.model import (
    ControllerSpec,
    FuzzySpec,
    SimulationSpec,
)
from fodesign.solver_names import (  # the solver's names, once (not the solver itself)
    HISTORY_CHOICES,
    METHODS,
    WINDOW_POLICIES,
)

SIGNS = ("tanh", "sat")
RULE_BASES = ("paired", "grid")
#: ``fuzzy.basis``: the IT2 bases (2) of the paper, or the type-1 basis of the principal sets.
BASES = ("it2", "type1")
#: ``controller.leader_info``: the distributed observer (6)-(7), or the true hull reference.
LEADER_INFO = ("observer", "ideal")


#: Largest |centre| and spread of a fuzzy set: far beyond any state box, and small enough that
#: the FOU check's a +- 3 sigma ranges stay finite.
FUZZY_MAX = 1e12
#: Smallest spread: 1 / (2 sigma^2) of the Gaussian (10) stays finite (1e-300 divided by 0).
SPREAD_MIN = 1e-12


def _fuzzy_set(s: object, fj: str) -> tuple[float, float, float, float]:
    """One IT2 Gaussian set of (10): lower centre, lower spread, upper centre, upper spread."""
    sd = keys(
        s, fj, {"center", "lower_center", "upper_center", "lower_spread", "upper_spread"},
        {"lower_spread", "upper_spread"},
    )  # fmt: skip
    c = sd.get("center")
    lc = sd.get("lower_center", c)
    uc = sd.get("upper_center", c)
    if lc is None or uc is None:
        raise ScenarioError(f"{fj}.center", "required key is missing")
    big = FUZZY_MAX
    return (
        number(lc, f"{fj}.lower_center", lo=-big, hi=big),
        number(sd["lower_spread"], f"{fj}.lower_spread", lo=SPREAD_MIN, hi=big),
        number(uc, f"{fj}.upper_center", lo=-big, hi=big),
        number(sd["upper_spread"], f"{fj}.upper_spread", lo=SPREAD_MIN, hi=big),
    )


def fuzzy_section(raw: object, n: int) -> FuzzySpec:
    d = keys(raw, "fuzzy", {"rule_base", "q", "sets", "basis"}, {"sets"})
    rule_base = options.choice(d.get("rule_base", "paired"), "fuzzy.rule_base", RULE_BASES)
    basis = options.choice(d.get("basis", "it2"), "fuzzy.basis", BASES)
    q = number(d.get("q", 0.5), "fuzzy.q", lo=0.0, hi=1.0)
    sets = d["sets"]
    if not isinstance(sets, Sequence) or isinstance(sets, str) or len(sets) != n:
        raise ScenarioError("fuzzy.sets", f"expected one list of sets per state component ({n})")
    rows: list[list[tuple[float, float, float, float]]] = []
    for k, comp in enumerate(sets):
        f = f"fuzzy.sets[{k}]"
        if not isinstance(comp, Sequence) or isinstance(comp, str) or not comp:
            raise ScenarioError(f, "expected a non-empty list of sets")
        if rows and len(comp) != len(rows[0]) and rule_base == "paired":
            raise ScenarioError(f, f"expected {len(rows[0])} sets (paired rules), got {len(comp)}")
        rows.append([_fuzzy_set(s, f"{f}[{j}]") for j, s in enumerate(comp)])
    if rule_base == "grid" and len({len(c) for c in sets}) != 1:
        raise ScenarioError(
            "fuzzy.sets", "this implementation needs the same number of sets per component"
        )
    arr = np.array(rows, dtype=float)  # (n, sets, 4)
    return FuzzySpec(
        rule_base=rule_base,
        q=q,
        lower_centers=frozen_array(arr[..., 0]),
        lower_spreads=frozen_array(arr[..., 1]),
        upper_centers=frozen_array(arr[..., 2]),
        upper_spreads=frozen_array(arr[..., 3]),
        basis=basis,
    )


CONTROLLER_KEYS = {
    *(f"gamma{k}" for k in range(1, 9)), *(f"kappa{k}" for k in range(1, 6)), "eps1", "eps2",
    "sign", "sign_k", "projection_bound", "projection_tolerance", "leakage", "initial",
    "leader_info",
}  # fmt: skip


#: ``controller.initial``: scalars per follower, and the (n_rules x n_state) matrices of (15).
INITIAL_SCALARS = ("beta", "mu", "n_hat", "m_hat")


INITIAL_KEYS = {*INITIAL_SCALARS, "xi", "xi_lower", "xi_upper"}


def _initial_values(x: object, field: str, q: int) -> float | np.ndarray:
    """A number (kept a scalar: it is every follower's), or a list of ``q``, shape ``(q,)``
    (any sign, as the scalar always was)."""
    if not (isinstance(x, Sequence) and not isinstance(x, str)):
        return number(x, field)
    if len(x) != q:
        raise ScenarioError(
            field, f"expected a number or a list of {q} numbers (one per follower), got "
            f"{len(x)} values"
        )  # fmt: skip
    return frozen_array([number(v, f"{field}[{k}]") for k, v in enumerate(x)])


def _initial_matrices(
    x: object, field: str, q: int, n_rules: int, n: int
) -> float | np.ndarray | None:
    """``xi_lower`` / ``xi_upper``: None (not given), a number (every entry), or a list of
    ``q`` matrices ``(n_rules, n)`` (rule ``j``, component ``k``), shape ``(q, n_rules, n)``."""
    if x is None:
        return None
    if not (isinstance(x, Sequence) and not isinstance(x, str)):
        return number(x, field)
    if len(x) != q:
        raise ScenarioError(
            field, f"expected a number or a list of {q} matrices of shape ({n_rules}, {n}) "
            f"(one per follower), got a list of {len(x)}"
        )  # fmt: skip
    return frozen_array([matrix(m, f"{field}[{k}]", (n_rules, n)) for k, m in enumerate(x)])


def _initial(raw: object, q: int, n_rules: int, n: int) -> dict:
    """The ``initial_*`` fields of :class:`ControllerSpec` (``xi`` is the default of both
    ``xi_lower`` and ``xi_upper``; each given one replaces it)."""
    init = keys(raw, "controller.initial", INITIAL_KEYS)
    out = {f"initial_{k}": _initial_values(init.get(k, 0.0), f"controller.initial.{k}", q)
           for k in INITIAL_SCALARS}  # fmt: skip
    out["initial_xi"] = number(init.get("xi", 0.0), "controller.initial.xi")
    for k in ("xi_lower", "xi_upper"):
        out[f"initial_{k}"] = _initial_matrices(
            init.get(k), f"controller.initial.{k}", q, n_rules, n
        )
    return out


def controller_section(raw: object, q: int, *, n_rules: int, n: int) -> ControllerSpec:
    d = keys(raw, "controller", CONTROLLER_KEYS, {f"gamma{k}" for k in range(1, 9)})
    # gamma1, gamma2 are analysis constants of (18)-(19) (> 0); gamma3..gamma8 adaptation
    # rates of (15), where 0 freezes that law
    gamma = np.stack(
        [per_follower(d[f"gamma{k}"], f"controller.gamma{k}", q, positive=k <= 2)
         for k in range(1, 9)], 1
    )  # fmt: skip
    kappa = np.stack(
        [per_follower(d.get(f"kappa{k}", 1.0), f"controller.kappa{k}", q) for k in range(1, 6)], 1
    )

    def pos(key: str, default: float) -> float:
        return number(d.get(key, default), f"controller.{key}", lo=0.0, lo_open=True)

    return ControllerSpec(
        gamma=frozen_array(gamma),
        kappa=frozen_array(kappa),
        eps1=per_follower(d.get("eps1", 0.1), "controller.eps1", q),
        eps2=per_follower(d.get("eps2", 0.1), "controller.eps2", q),
        sign=options.choice(d.get("sign", "tanh"), "controller.sign", SIGNS),
        sign_k=pos("sign_k", 10.0),
        projection_bound=pos("projection_bound", 10.0),
        projection_tolerance=pos("projection_tolerance", 0.1),
        leakage=number(d.get("leakage", 0.0), "controller.leakage", lo=0.0),
        leader_info=options.choice(
            d.get("leader_info", "observer"), "controller.leader_info", LEADER_INFO
        ),
        **_initial(d.get("initial", {}), q, n_rules, n),
    )


#: Largest number of corrector iterations per step (a bound on work, checked at load).
MAX_CORRECTORS = 100


def simulation_section(raw: object) -> SimulationSpec:
    d = keys(
        raw or {},
        "simulation",
        {"t_end", "step", "method", "correctors", "window_policy", "blowup_bound", "history",
         "soe_tol"},
    )  # fmt: skip
    method = options.choice(d.get("method", METHODS[0]), "simulation.method", METHODS)
    policy = options.choice(
        d.get("window_policy", "error"), "simulation.window_policy", WINDOW_POLICIES
    )
    t_end = options.positive(d.get("t_end", 50.0), "simulation.t_end")
    step = options.positive(d.get("step", 1e-3), "simulation.step")
    if step > t_end:
        raise ScenarioError(
            "simulation.step", f"expected a step <= t_end ({t_end:g}), got {step:g}"
        )
    corr = options.integer(d.get("correctors", 1), "simulation.correctors", lo=1,
                           hi=MAX_CORRECTORS)  # fmt: skip
    return SimulationSpec(
        t_end=t_end,
        step=step,
        method=method,
        correctors=corr,
        window_policy=policy,
        blowup_bound=options.positive(d.get("blowup_bound", 1e8), "simulation.blowup_bound"),
        history=options.choice(d.get("history", "fft"), "simulation.history",
                               list(HISTORY_CHOICES)),
        soe_tol=(None if d.get("soe_tol") is None else
                 options.soe_tol_value(d["soe_tol"], "simulation.soe_tol")),
    )  # fmt: skip
