"""Load and validate scenario files (YAML, comments allowed) into :class:`Scenario` values.

Every error is a :class:`~fodesign.errors.ScenarioError` whose ``field`` is a path such as
``followers[2].A`` and whose message says what was expected and what was found. Unknown keys
are rejected with the nearest valid key suggested. The format is documented in
``docs/scenario-format.md`` and by the built-in ``paper`` scenario.

A follower's dynamics is a tagged type (:mod:`fodesign.scenario.plants`):
``dynamics: {type: <id>, ...}``, or, without ``dynamics``, the paper's plant (4)-(5) with its
keys (``A``, ``g_delayed``, ...) on the follower. YAML parsing is bounded
(:mod:`fodesign.scenario.safe_yaml`); expressions are parsed by :mod:`fodesign.scenario.expr`.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from fodesign import options
from fodesign.errors import ScenarioError, choices, echo
from fodesign.fde import HISTORIES, METHODS, WINDOW_POLICIES  # the solver's names, once there
from fodesign.fde.soe import TOL_MAX as SOE_TOL_MAX  # the soe_tol range of fde.solve
from fodesign.fde.soe import TOL_MIN as SOE_TOL_MIN
from fodesign.scenario import fields
from fodesign.scenario.baselines import parse_baselines
from fodesign.scenario.expr import (
    parse_expression,
    parse_vector,
    reserved_reason,
    state_symbols,
    t,
)
from fodesign.scenario.fields import keys, matrix, number, per_follower
from fodesign.scenario.model import (
    SWITCHING_SEQUENCES,
    ControllerSpec,
    FaultWindow,
    Follower,
    FuzzySpec,
    Leader,
    ReportSpec,
    Scenario,
    SimulationSpec,
    SwitchingSpec,
    TopologyMode,
    TopologySpec,
    frozen_array,
)
from fodesign.scenario.plants import DEFAULT_PLANT, PLANTS, Plant, PlantContext
from fodesign.scenario.safe_yaml import MAX_YAML_NODES, parse_yaml

__all__ = [
    "MAX_CORRECTORS", "MAX_YAML_NODES", "list_scenarios", "load_scenario", "parse_yaml",
    "scenario_from_data", "scenario_text",
]  # fmt: skip

BUILTIN_PACKAGE = "fodesign.scenario.builtin"
SIGNS = ("tanh", "sat")
RULE_BASES = ("paired", "grid")
#: ``fuzzy.basis``: the IT2 bases (2) of the paper, or the type-1 basis of the principal sets.
BASES = ("it2", "type1")
#: ``controller.leader_info``: the distributed observer (6)-(7), or the true hull reference.
LEADER_INFO = ("observer", "ideal")

TOP_KEYS = {
    "name", "description", "n_state", "order", "parameters", "leaders", "followers",
    "topology", "fuzzy", "controller", "bounds", "simulation", "report", "baselines",
}  # fmt: skip


# ----------------------------------------------------------------------------- sections
def _parameters(raw: object) -> dict[str, float]:
    """Named constants; a name the expressions already give a meaning is refused."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ScenarioError("parameters", "expected a mapping of name: number")
    out = {}
    for key, val in raw.items():
        label = key if isinstance(key, str) and len(key) <= 40 else echo(key, 40)
        name = options.name(key, f"parameters.{label}")
        why = reserved_reason(name)
        if why is not None:
            raise ScenarioError(
                f"parameters.{name}", f"expected a name that is not reserved ({why}), got {name!r}"
            )
        out[name] = number(val, f"parameters.{name}")
    return out


def _leader(raw: object, field: str, n: int, order: float, params: dict) -> Leader:
    d = keys(raw, field, {"name", "order", "dynamics", "initial"}, {"name", "dynamics", "initial"})
    vs = state_symbols("v", n)
    symbols = {str(s): s for s in vs} | {"t": t}
    return Leader(
        name=options.name(d["name"], f"{field}.name"),
        order=fields.order(d.get("order", order), f"{field}.order"),
        dynamics=parse_vector(
            d["dynamics"], field=f"{field}.dynamics", n=n, symbols=symbols, parameters=params
        ),
        initial=matrix(d["initial"], f"{field}.initial", (n,)),
    )


def _faults(raw: object, field: str, n: int, params: dict) -> tuple[FaultWindow, ...]:
    if raw is None:
        return ()
    out = []
    for k, item in enumerate(fields.sequence(raw, field, "fault windows")):
        f = f"{field}[{k}]"
        d = keys(item, f, {"start", "end", "effectiveness", "bias"}, {"start"})
        start = number(d["start"], f"{f}.start", lo=0.0)
        end = math.inf if d.get("end") is None else number(d["end"], f"{f}.end")
        if end < start:
            raise ScenarioError(f"{f}.end", f"expected end >= start ({start:g}), got {end:g}")
        eff = number(
            d.get("effectiveness", 1.0), f"{f}.effectiveness", lo=0.0, lo_open=True, hi=1.0
        )
        bias_raw = d.get("bias", 0)
        symbols = {"t": t}
        if isinstance(bias_raw, Sequence) and not isinstance(bias_raw, str):
            bias = parse_vector(
                bias_raw, field=f"{f}.bias", n=n, symbols=symbols, parameters=params
            )
        else:
            b = parse_expression(bias_raw, field=f"{f}.bias", symbols=symbols, parameters=params)
            bias = (b,) * n
        out.append(FaultWindow(start=start, end=end, effectiveness=eff, bias=bias))
    return tuple(out)


#: Keys of a follower whatever its plant; the plant's own keys sit under ``dynamics`` or, for
#: the default (paper) plant, beside these.
AGENT_KEYS = frozenset({"name", "order", "initial", "observer_initial", "faults", "dynamics"})


def _plant(d: dict, field: str, n: int, params: dict) -> Plant:
    """The follower's plant: ``dynamics: {type: ...}``, or the default type's keys inline."""
    if "dynamics" in d:
        where = f"{field}.dynamics"
        raw = d["dynamics"]
        if not isinstance(raw, Mapping):
            raise ScenarioError(where, f"expected a mapping {{type: ...}}, got {echo(raw)}")
        if "type" not in raw:
            raise ScenarioError(
                f"{where}.type", f"required key is missing (one of {PLANTS.names()})"
            )
        cls = PLANTS.get(raw["type"], f"{where}.type")
        data = keys(raw, where, cls.KEYS | {"type"}, cls.REQUIRED)
        data.pop("type")
    else:
        where, cls = field, PLANTS.get(DEFAULT_PLANT)
        data = {k: v for k, v in d.items() if k in cls.KEYS}
    return cls.from_data(data, PlantContext(field=where, n=n, parameters=params))


def _follower(raw: object, field: str, n: int, order: float, params: dict) -> Follower:
    default = PLANTS.get(DEFAULT_PLANT)
    with_dynamics = isinstance(raw, Mapping) and "dynamics" in raw
    allowed = AGENT_KEYS if with_dynamics else AGENT_KEYS | default.KEYS
    required = {"name", "initial"} | (set() if with_dynamics else default.REQUIRED)
    d = keys(raw, field, allowed, required)
    name = options.name(d["name"], f"{field}.name")
    return Follower(
        name=name,
        order=fields.order(d.get("order", order), f"{field}.order"),
        plant=_plant(d, field, n, params),
        initial=matrix(d["initial"], f"{field}.initial", (n,)),
        observer_initial=matrix(
            d.get("observer_initial", [0.0] * n), f"{field}.observer_initial", (n,)
        ),
        faults=_faults(d.get("faults"), f"{field}.faults", n, params),
    )


def _edges(raw: object, f0: str, names: list[str], leaders: list[str]
           ) -> tuple[tuple[str, str, float], ...]:  # fmt: skip
    """One graph's edge list (``f0`` is its field, e.g. ``topology.modes[1].edges``)."""
    edges = fields.sequence(raw, f0, "{source, target, weight}")
    out = []
    for k, e in enumerate(edges):
        f = f"{f0}[{k}]"
        ed = keys(e, f, {"source", "target", "weight"}, {"source", "target"})
        for end in ("source", "target"):
            if not isinstance(ed[end], str) or ed[end] not in names:
                text = ed[end] if isinstance(ed[end], str) and len(ed[end]) < 64 else ""
                near = difflib.get_close_matches(text, names, n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise ScenarioError(
                    f"{f}.{end}",
                    f"unknown node {echo(ed[end])}, expected one of {choices(names)}{hint}",
                )
        w = number(ed.get("weight", 1.0), f"{f}.weight", lo=0.0, lo_open=True)
        src, tgt = str(ed["source"]), str(ed["target"])
        if src == tgt:
            raise ScenarioError(
                f"{f}.target",
                f"expected an edge between two agents, got a self-loop on {echo(src)}",
            )
        if tgt in leaders:
            raise ScenarioError(
                f"{f}.target",
                f"expected a follower, got leader {echo(tgt)} "
                "(leaders receive nothing, Assumption 1)",
            )
        if any((a, b) == (src, tgt) for a, b, _ in out):
            raise ScenarioError(f, f"expected distinct edges, got {echo(src)} -> {echo(tgt)} twice")
        out.append((src, tgt, w))
    return tuple(out)


#: Most modes a switching topology may list (each is one network model in the simulator).
MAX_MODES = 16


def _switching(raw: object) -> SwitchingSpec:
    """``topology.switching``: ``dwell`` (s, required), ``sequence``, ``seed``."""
    d = keys(raw, "topology.switching", {"dwell", "sequence", "seed"}, {"dwell"})
    seq = options.choice(d.get("sequence", "periodic"), "topology.switching.sequence",
                         SWITCHING_SEQUENCES)  # fmt: skip
    return SwitchingSpec(
        dwell=fields.positive(d["dwell"], "topology.switching.dwell"),
        sequence=seq,
        seed=options.integer(d.get("seed", 0), "topology.switching.seed", lo=0, hi=2**63 - 1),
    )


def _topology(raw: object, names: list[str], leaders: list[str]) -> dict:
    """``edges`` (the graph at t = 0) and ``topology`` (its :class:`TopologySpec`, None for
    the plain one-graph form ``topology: {edges: [...]}``) of the Scenario."""
    if isinstance(raw, Mapping) and "modes" in raw:
        d = keys(raw, "topology", {"modes", "switching"}, {"modes"})  # refuses edges + modes
        items = fields.sequence(d["modes"], "topology.modes", "modes {name, edges}")
        if not 1 <= len(items) <= MAX_MODES:
            raise ScenarioError(
                "topology.modes", f"expected 1 to {MAX_MODES} modes, got {len(items)}"
            )
        modes: list[TopologyMode] = []
        for k, item in enumerate(items):
            f = f"topology.modes[{k}]"
            md = keys(item, f, {"name", "edges"}, {"name", "edges"})
            nm = options.name(md["name"], f"{f}.name")
            if any(m.name == nm for m in modes):
                raise ScenarioError(f"{f}.name", f"expected distinct mode names, got {nm!r} twice")
            modes.append(TopologyMode(nm, _edges(md["edges"], f"{f}.edges", names, leaders)))
        sw = d.get("switching")
        if sw is None and len(modes) > 1:
            raise ScenarioError(
                "topology.switching",
                f"required key is missing ({len(modes)} modes need {{dwell: <seconds>}})",
            )
        spec = TopologySpec(tuple(modes), None if sw is None else _switching(sw))
        return {"edges": modes[0].edges, "topology": spec}
    d = keys(raw, "topology", {"edges"}, {"edges"})
    return {"edges": _edges(d["edges"], "topology.edges", names, leaders), "topology": None}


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


def _fuzzy(raw: object, n: int) -> FuzzySpec:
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


def _controller(raw: object, q: int, *, n_rules: int, n: int) -> ControllerSpec:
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


def _simulation(raw: object) -> SimulationSpec:
    d = keys(
        raw or {},
        "simulation",
        {"t_end", "step", "method", "correctors", "window_policy", "blowup_bound", "history",
         "soe_tol"},
    )  # fmt: skip
    method = options.choice(d.get("method", "pece"), "simulation.method", METHODS)
    policy = options.choice(
        d.get("window_policy", "error"), "simulation.window_policy", WINDOW_POLICIES
    )
    t_end = fields.positive(d.get("t_end", 50.0), "simulation.t_end")
    step = fields.positive(d.get("step", 1e-3), "simulation.step")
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
        blowup_bound=fields.positive(d.get("blowup_bound", 1e8), "simulation.blowup_bound"),
        history=options.choice(d.get("history", "fft"), "simulation.history",
                               [*HISTORIES, "auto"]),
        soe_tol=(None if d.get("soe_tol") is None else
                 number(d["soe_tol"], "simulation.soe_tol", lo=SOE_TOL_MIN, hi=SOE_TOL_MAX)),
    )  # fmt: skip


def _state_box(raw: object, n: int) -> np.ndarray:
    bounds = keys(raw, "bounds", {"state_box"})
    box_raw = bounds.get("state_box", [-65.0, 65.0])
    if (
        isinstance(box_raw, Sequence)
        and not isinstance(box_raw, str)
        and len(box_raw) == 2
        and all(isinstance(x, int | float) for x in box_raw)
    ):
        box_raw = [list(box_raw)] * n  # one [lo, hi] for every component
    box = matrix(box_raw, "bounds.state_box", (n, 2))
    if np.any(box[:, 0] >= box[:, 1]):
        raise ScenarioError("bounds.state_box", "expected lower < upper in every row")
    return box


def _names(raw: object, field: str) -> tuple[str, ...]:
    if (
        isinstance(raw, str)
        or not isinstance(raw, list)
        or not all(isinstance(c, str) and c for c in raw)
    ):
        raise ScenarioError(field, f"expected a list of names, got {echo(raw)}")
    return tuple(raw)


def _report(raw: object) -> ReportSpec:
    """The optional ``report`` mapping: ``companions`` (names or paths), ``derived_from``,
    ``fair`` (the fair comparison's scenarios)."""
    if raw is None:
        return ReportSpec()
    d = keys(raw, "report", {"companions", "derived_from", "fair"})
    comp = _names(d.get("companions") or [], "report.companions")
    base = d.get("derived_from")
    if base is not None and not (isinstance(base, str) and base):
        raise ScenarioError("report.derived_from", f"expected a name, got {echo(base)}")
    fair = None if d.get("fair") is None else _names(d["fair"], "report.fair")
    return ReportSpec(comp, base, fair)


def scenario_from_data(data: object, source: str = "") -> Scenario:
    """Validate parsed YAML data and build a :class:`Scenario`."""
    if data is None:
        raise ScenarioError("scenario", "the file is empty")
    d = keys(
        data,
        "",
        TOP_KEYS,
        {"name", "n_state", "leaders", "followers", "topology", "fuzzy", "controller"},
    )
    name = options.name(d["name"], "name")
    n = options.integer(d["n_state"], "n_state", lo=1, hi=64)
    order = fields.order(d.get("order", 0.85), "order")
    params = _parameters(d.get("parameters"))
    for key, kind in (("leaders", "leader"), ("followers", "follower")):
        if not fields.sequence(d[key], key, f"{kind}s"):
            raise ScenarioError(key, f"expected a non-empty list of {kind}s, got an empty list")
    leaders = tuple(
        _leader(x, f"leaders[{k}]", n, order, params) for k, x in enumerate(d["leaders"])
    )
    followers = tuple(
        _follower(x, f"followers[{k}]", n, order, params) for k, x in enumerate(d["followers"])
    )
    names = [a.name for a in followers] + [a.name for a in leaders]
    for k, nm in enumerate(names):
        if nm in names[:k]:
            where = (
                f"followers[{k}].name"
                if k < len(followers)
                else f"leaders[{k - len(followers)}].name"
            )
            raise ScenarioError(where, f"expected distinct agent names, got {echo(nm)} twice")
    topology = _topology(d["topology"], names, [a.name for a in leaders])  # edges, topology
    fuzzy = _fuzzy(d["fuzzy"], n)
    return Scenario(
        name=name,
        description=str(d.get("description", "")),
        n_state=n,
        leaders=leaders,
        followers=followers,
        **topology,
        fuzzy=fuzzy,
        controller=_controller(d["controller"], len(followers), n_rules=fuzzy.n_rules, n=n),
        state_box=_state_box(d.get("bounds", {}), n),
        simulation=_simulation(d.get("simulation")),
        source=source,
        report=_report(d.get("report")),
        baselines=parse_baselines(d.get("baselines"), n),
    )


# ----------------------------------------------------------------------------- entry points
def list_scenarios() -> list[str]:
    """Names of the built-in scenarios."""
    files = resources.files(BUILTIN_PACKAGE).iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".yaml"))


def scenario_text(name_or_path: str | Path) -> tuple[str, str]:
    """Return ``(text, origin)`` for a built-in name or a file path."""
    p = Path(name_or_path)
    if isinstance(name_or_path, str) and name_or_path in list_scenarios():
        res = resources.files(BUILTIN_PACKAGE).joinpath(f"{name_or_path}.yaml")
        return res.read_text(encoding="utf-8"), f"builtin:{name_or_path}"
    if not p.is_file():
        raise ScenarioError(
            "scenario",
            f"expected a built-in name {list_scenarios()} or a readable file, got {echo(str(p))}",
        )
    from fodesign.atomic import read_input  # bounded: a 2 GB file is refused before reading

    return read_input(p, "scenario", what="scenario file"), str(p)


def load_scenario(name_or_path: str | Path = "paper") -> Scenario:
    """Load a built-in scenario by name (``"paper"``) or a YAML file by path.

    Raises
    ------
    ScenarioError
        For malformed or empty YAML or any invalid field (the message names it).
    """
    text, origin = scenario_text(name_or_path)
    return scenario_from_data(parse_yaml(text, origin), source=text)
