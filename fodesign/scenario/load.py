"""Load and validate scenario files (YAML, comments allowed) into :class:`Scenario` values.

Every error is a :class:`~fodesign.errors.ScenarioError` whose ``field`` is a path such as
``followers[2].A`` and whose message says what was expected and what was found. Unknown keys
are rejected with the nearest valid key suggested. The format is documented in
``docs/scenario-format.md`` and by the built-in ``paper`` scenario.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from fodesign.errors import ScenarioError
from fodesign.scenario.expr import parse_expression, parse_vector, state_symbols, t
from fodesign.scenario.model import (
    ControllerSpec,
    FaultWindow,
    Follower,
    FuzzySpec,
    Leader,
    Scenario,
    SimulationSpec,
    frozen_array,
)

BUILTIN_PACKAGE = "fodesign.scenario.builtin"
METHODS = ("pece", "trapezoid")
WINDOW_POLICIES = ("error", "abs", "clip")
SIGNS = ("tanh", "sat")
RULE_BASES = ("paired", "grid")

TOP_KEYS = {
    "name", "description", "n_state", "order", "parameters", "leaders", "followers",
    "topology", "fuzzy", "controller", "bounds", "simulation",
}  # fmt: skip


# ----------------------------------------------------------------------------- YAML
class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe loader that rejects duplicate keys (PyYAML silently keeps the last one)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ScenarioError(f"line {key_node.start_mark.line + 1}", f"duplicate key {key!r}")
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
    """Parse YAML text safely; syntax errors name the line."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - safe loader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}" if mark is not None else origin
        raise ScenarioError(where, f"malformed YAML: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(origin, f"malformed YAML: {exc}") from None


# ----------------------------------------------------------------------------- helpers
def _keys(obj: object, field: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(obj, Mapping):
        raise ScenarioError(field, f"expected a mapping, got {type(obj).__name__}")
    for key in obj:
        if not isinstance(key, str) or key not in allowed:
            near = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            where = f"{field}.{key}" if field else str(key)
            raise ScenarioError(
                where, f"unknown key {key!r}, expected one of {sorted(allowed)}{hint}"
            )
    for key in sorted(required):
        if key not in obj:
            raise ScenarioError(f"{field}.{key}" if field else key, "required key is missing")
    return dict(obj)


def _number(x: object, field: str, *, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise ScenarioError(field, f"expected a number, got {x!r}")
    v = float(x)
    if not math.isfinite(v):
        raise ScenarioError(field, f"expected a finite number, got {x!r}")
    lo_bad = lo is not None and (v <= lo if lo_open else v < lo)
    hi_bad = hi is not None and (v >= hi if hi_open else v > hi)
    if lo_bad or hi_bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        rng = f"{lb}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{rb}"
        raise ScenarioError(field, f"expected a value in {rng}, got {v:g}")
    return v


def _order(x: object, field: str) -> float:
    return _number(x, field, lo=0.0, hi=1.0, lo_open=True, hi_open=True)


def _matrix(x: object, field: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(field, f"expected a numeric array of shape {shape}") from None
    if a.shape != shape:
        raise ScenarioError(field, f"expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ScenarioError(field, "expected finite numbers, got NaN or infinity")
    return frozen_array(a)


def _per_follower(x: object, field: str, q: int, *, positive: bool = True) -> np.ndarray:
    """A scalar broadcast to all followers, or one value per follower."""
    vals = x if isinstance(x, Sequence) and not isinstance(x, str) else [x] * q
    if len(vals) != q:
        raise ScenarioError(field, f"expected a number or {q} numbers, got {len(vals)}")
    out = [
        _number(v, f"{field}[{k}]" if len(vals) > 1 else field, lo=0.0, lo_open=positive)
        for k, v in enumerate(vals)
    ]
    return frozen_array(out)


def _name(x: object, field: str) -> str:
    if not isinstance(x, str) or not x.strip() or not x.replace("_", "").isalnum():
        raise ScenarioError(field, f"expected a name of letters, digits and _, got {x!r}")
    return x


# ----------------------------------------------------------------------------- sections
def _parameters(raw: object) -> dict[str, float]:
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ScenarioError("parameters", "expected a mapping of name: number")
    out = {}
    for key, val in raw.items():
        name = _name(key, "parameters")
        out[name] = _number(val, f"parameters.{name}")
    return out


def _leader(raw: object, field: str, n: int, order: float, params: dict) -> Leader:
    d = _keys(raw, field, {"name", "order", "dynamics", "initial"}, {"name", "dynamics", "initial"})
    vs = state_symbols("v", n)
    symbols = {str(s): s for s in vs} | {"t": t}
    return Leader(
        name=_name(d["name"], f"{field}.name"),
        order=_order(d.get("order", order), f"{field}.order"),
        dynamics=parse_vector(
            d["dynamics"], field=f"{field}.dynamics", n=n, symbols=symbols, parameters=params
        ),
        initial=_matrix(d["initial"], f"{field}.initial", (n,)),
    )


def _faults(raw: object, field: str, n: int, params: dict) -> tuple[FaultWindow, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ScenarioError(field, "expected a list of fault windows")
    out = []
    for k, item in enumerate(raw):
        f = f"{field}[{k}]"
        d = _keys(item, f, {"start", "end", "effectiveness", "bias"}, {"start"})
        start = _number(d["start"], f"{f}.start", lo=0.0)
        end = math.inf if d.get("end") is None else _number(d["end"], f"{f}.end")
        if end < start:
            raise ScenarioError(f"{f}.end", f"expected end >= start ({start:g}), got {end:g}")
        eff = _number(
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


FOLLOWER_KEYS = {
    "name", "order", "A", "g_delayed", "g_distributed", "g_unknown", "uncertainty", "delay",
    "window", "initial", "observer_initial", "faults",
}  # fmt: skip


def _follower(raw: object, field: str, n: int, order: float, params: dict) -> Follower:
    d = _keys(raw, field, FOLLOWER_KEYS, {"name", "A", "initial"})
    ss = state_symbols("s", n)
    symbols = {str(s): s for s in ss} | {"t": t}
    zeros = ["0"] * n
    delay = parse_expression(
        d.get("delay", 0), field=f"{field}.delay", symbols={"t": t}, parameters=params
    )
    window = parse_expression(
        d.get("window", 0), field=f"{field}.window", symbols={"t": t}, parameters=params
    )

    def vec(key: str, extra: dict | None = None):
        syms = symbols | (extra or {})
        return parse_vector(
            d.get(key, zeros), field=f"{field}.{key}", n=n, symbols=syms, parameters=params
        )

    import sympy as sp

    dsym = sp.Symbol("d", real=True)
    g_delayed = tuple(e.subs(dsym, delay) for e in vec("g_delayed", {"d": dsym}))
    return Follower(
        name=_name(d["name"], f"{field}.name"),
        order=_order(d.get("order", order), f"{field}.order"),
        A=_matrix(d["A"], f"{field}.A", (n, n)),
        g_delayed=g_delayed,
        g_distributed=parse_vector(
            d.get("g_distributed", zeros),
            field=f"{field}.g_distributed",
            n=n,
            symbols={str(s): s for s in ss},
            parameters=params,
        ),
        g_unknown=vec("g_unknown"),
        uncertainty=vec("uncertainty"),
        delay=delay,
        window=window,
        initial=_matrix(d["initial"], f"{field}.initial", (n,)),
        observer_initial=_matrix(
            d.get("observer_initial", [0.0] * n), f"{field}.observer_initial", (n,)
        ),
        faults=_faults(d.get("faults"), f"{field}.faults", n, params),
    )


def _topology(
    raw: object, names: list[str], leaders: list[str]
) -> tuple[tuple[str, str, float], ...]:
    d = _keys(raw, "topology", {"edges"}, {"edges"})
    edges = d["edges"]
    if not isinstance(edges, Sequence) or isinstance(edges, str):
        raise ScenarioError("topology.edges", "expected a list of {source, target, weight}")
    out = []
    for k, e in enumerate(edges):
        f = f"topology.edges[{k}]"
        ed = _keys(e, f, {"source", "target", "weight"}, {"source", "target"})
        for end in ("source", "target"):
            if ed[end] not in names:
                near = difflib.get_close_matches(str(ed[end]), names, n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise ScenarioError(
                    f"{f}.{end}", f"unknown node {ed[end]!r}, expected one of {names}{hint}"
                )
        w = _number(ed.get("weight", 1.0), f"{f}.weight", lo=0.0, lo_open=True)
        src, tgt = str(ed["source"]), str(ed["target"])
        if src == tgt:
            raise ScenarioError(
                f"{f}.target", f"expected an edge between two agents, got a self-loop on {src!r}"
            )
        if tgt in leaders:
            raise ScenarioError(
                f"{f}.target",
                f"expected a follower, got leader {tgt!r} (leaders receive nothing, Assumption 1)",
            )
        if any((a, b) == (src, tgt) for a, b, _ in out):
            raise ScenarioError(f, f"duplicate edge {src} -> {tgt}")
        out.append((src, tgt, w))
    return tuple(out)


def _fuzzy(raw: object, n: int) -> FuzzySpec:
    d = _keys(raw, "fuzzy", {"rule_base", "q", "sets"}, {"sets"})
    rule_base = d.get("rule_base", "paired")
    if rule_base not in RULE_BASES:
        raise ScenarioError(
            "fuzzy.rule_base", f"expected one of {list(RULE_BASES)}, got {rule_base!r}"
        )
    q = _number(d.get("q", 0.5), "fuzzy.q", lo=0.0, hi=1.0)
    sets = d["sets"]
    if not isinstance(sets, Sequence) or isinstance(sets, str) or len(sets) != n:
        raise ScenarioError("fuzzy.sets", f"expected one list of sets per state component ({n})")
    arrays = {k: [] for k in ("lc", "ls", "uc", "us")}
    r = None
    for k, comp in enumerate(sets):
        f = f"fuzzy.sets[{k}]"
        if not isinstance(comp, Sequence) or isinstance(comp, str) or not comp:
            raise ScenarioError(f, "expected a non-empty list of sets")
        if r is None:
            r = len(comp)
        elif len(comp) != r and rule_base == "paired":
            raise ScenarioError(f, f"paired rules need {r} sets per component, got {len(comp)}")
        row = {k2: [] for k2 in arrays}
        for j, s in enumerate(comp):
            fj = f"{f}[{j}]"
            sd = _keys(
                s,
                fj,
                {"center", "lower_center", "upper_center", "lower_spread", "upper_spread"},
                {"lower_spread", "upper_spread"},
            )
            c = sd.get("center")
            lc = sd.get("lower_center", c)
            uc = sd.get("upper_center", c)
            if lc is None or uc is None:
                raise ScenarioError(f"{fj}.center", "required key is missing")
            row["lc"].append(_number(lc, f"{fj}.lower_center"))
            row["uc"].append(_number(uc, f"{fj}.upper_center"))
            row["ls"].append(
                _number(sd["lower_spread"], f"{fj}.lower_spread", lo=0.0, lo_open=True)
            )
            row["us"].append(
                _number(sd["upper_spread"], f"{fj}.upper_spread", lo=0.0, lo_open=True)
            )
        for k2 in arrays:
            arrays[k2].append(row[k2])
    if rule_base == "grid" and len({len(c) for c in sets}) != 1:
        raise ScenarioError(
            "fuzzy.sets", "this implementation needs the same number of sets per component"
        )
    return FuzzySpec(
        rule_base=rule_base,
        q=q,
        lower_centers=frozen_array(arrays["lc"]),
        lower_spreads=frozen_array(arrays["ls"]),
        upper_centers=frozen_array(arrays["uc"]),
        upper_spreads=frozen_array(arrays["us"]),
    )


CONTROLLER_KEYS = {
    *(f"gamma{k}" for k in range(1, 9)), *(f"kappa{k}" for k in range(1, 6)), "eps1", "eps2",
    "sign", "sign_k", "projection_bound", "projection_tolerance", "leakage", "initial",
}  # fmt: skip
INITIAL_KEYS = {"beta", "mu", "n_hat", "m_hat", "xi"}


def _controller(raw: object, q: int) -> ControllerSpec:
    d = _keys(raw, "controller", CONTROLLER_KEYS, {f"gamma{k}" for k in range(1, 9)})
    gamma = np.stack(
        [_per_follower(d[f"gamma{k}"], f"controller.gamma{k}", q) for k in range(1, 9)], 1
    )
    kappa = np.stack(
        [_per_follower(d.get(f"kappa{k}", 1.0), f"controller.kappa{k}", q) for k in range(1, 6)], 1
    )
    sign = d.get("sign", "tanh")
    if sign not in SIGNS:
        raise ScenarioError("controller.sign", f"expected one of {list(SIGNS)}, got {sign!r}")
    init = _keys(d.get("initial", {}), "controller.initial", INITIAL_KEYS)
    return ControllerSpec(
        gamma=frozen_array(gamma),
        kappa=frozen_array(kappa),
        eps1=_per_follower(d.get("eps1", 0.1), "controller.eps1", q),
        eps2=_per_follower(d.get("eps2", 0.1), "controller.eps2", q),
        sign=sign,
        sign_k=_number(d.get("sign_k", 10.0), "controller.sign_k", lo=0.0, lo_open=True),
        projection_bound=_number(
            d.get("projection_bound", 10.0), "controller.projection_bound", lo=0.0, lo_open=True
        ),
        projection_tolerance=_number(
            d.get("projection_tolerance", 0.1),
            "controller.projection_tolerance",
            lo=0.0,
            lo_open=True,
        ),
        leakage=_number(d.get("leakage", 0.0), "controller.leakage", lo=0.0),
        **{
            f"initial_{k}": _number(init.get(k, 0.0), f"controller.initial.{k}")
            for k in INITIAL_KEYS
        },
    )


def _simulation(raw: object) -> SimulationSpec:
    d = _keys(
        raw or {},
        "simulation",
        {"t_end", "step", "method", "correctors", "window_policy", "blowup_bound"},
    )
    method = d.get("method", "pece")
    if method not in METHODS:
        raise ScenarioError("simulation.method", f"expected one of {list(METHODS)}, got {method!r}")
    policy = d.get("window_policy", "error")
    if policy not in WINDOW_POLICIES:
        raise ScenarioError(
            "simulation.window_policy", f"expected one of {list(WINDOW_POLICIES)}, got {policy!r}"
        )
    t_end = _number(d.get("t_end", 50.0), "simulation.t_end", lo=0.0, lo_open=True)
    step = _number(d.get("step", 1e-3), "simulation.step", lo=0.0, lo_open=True)
    if step > t_end:
        raise ScenarioError(
            "simulation.step", f"expected a step <= t_end ({t_end:g}), got {step:g}"
        )
    corr = d.get("correctors", 1)
    if isinstance(corr, bool) or not isinstance(corr, int) or corr < 1:
        raise ScenarioError("simulation.correctors", f"expected an integer >= 1, got {corr!r}")
    return SimulationSpec(
        t_end=t_end,
        step=step,
        method=method,
        correctors=corr,
        window_policy=policy,
        blowup_bound=_number(
            d.get("blowup_bound", 1e8), "simulation.blowup_bound", lo=0.0, lo_open=True
        ),
    )


def scenario_from_data(data: object, source: str = "") -> Scenario:
    """Validate parsed YAML data and build a :class:`Scenario`."""
    d = _keys(
        data,
        "",
        TOP_KEYS,
        {"name", "n_state", "leaders", "followers", "topology", "fuzzy", "controller"},
    )
    name = _name(d["name"], "name")
    n = d["n_state"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 64:
        raise ScenarioError("n_state", f"expected an integer in [1, 64], got {n!r}")
    order = _order(d.get("order", 0.85), "order")
    params = _parameters(d.get("parameters"))
    for key, kind in (("leaders", "leader"), ("followers", "follower")):
        if not isinstance(d[key], Sequence) or isinstance(d[key], str) or not d[key]:
            raise ScenarioError(key, f"expected a non-empty list of {kind}s")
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
            raise ScenarioError(where, f"duplicate agent name {nm!r}")
    bounds = _keys(d.get("bounds", {}), "bounds", {"state_box"})
    box_raw = bounds.get("state_box", [-65.0, 65.0])
    box = np.array(box_raw, dtype=float) if not isinstance(box_raw, str) else None
    if box is not None and box.shape == (2,):
        box = np.tile(box, (n, 1))
    box = _matrix(box if box is not None else box_raw, "bounds.state_box", (n, 2))
    if np.any(box[:, 0] >= box[:, 1]):
        raise ScenarioError("bounds.state_box", "expected lower < upper in every row")
    return Scenario(
        name=name,
        description=str(d.get("description", "")),
        n_state=n,
        leaders=leaders,
        followers=followers,
        edges=_topology(d["topology"], names, [a.name for a in leaders]),
        fuzzy=_fuzzy(d["fuzzy"], n),
        controller=_controller(d["controller"], len(followers)),
        state_box=box,
        simulation=_simulation(d.get("simulation")),
        source=source,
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
            f"expected a built-in name {list_scenarios()} or a readable file, got {str(p)!r}",
        )
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", f"cannot read {str(p)!r}: {exc}") from None


def load_scenario(name_or_path: str | Path = "paper") -> Scenario:
    """Load a built-in scenario by name (``"paper"``) or a YAML file by path.

    Raises
    ------
    ScenarioError
        For malformed YAML or any invalid field (the message names it).
    """
    text, origin = scenario_text(name_or_path)
    return scenario_from_data(parse_yaml(text, origin), source=text)
