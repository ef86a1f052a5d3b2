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
from fodesign.options import integer
from fodesign.scenario import fields
from fodesign.scenario.baselines import parse_baselines
from fodesign.scenario.expr import (
    parse_expression,
    parse_vector,
    reserved_reason,
    state_symbols,
    t,
)
from fodesign.scenario.fields import keys, matrix, number
from fodesign.scenario.load_control import (
    MAX_CORRECTORS,
    controller_section,
    fuzzy_section,
    simulation_section,
)
from fodesign.scenario.model import (
    SWITCHING_SEQUENCES,
    FaultWindow,
    Follower,
    Leader,
    ReportSpec,
    Scenario,
    SwitchingSpec,
    TopologyMode,
    TopologySpec,
)
from fodesign.scenario.plants import DEFAULT_PLANT, PLANTS, Plant, PlantContext
from fodesign.scenario.safe_yaml import MAX_YAML_NODES, parse_yaml

__all__ = [
    "MAX_CORRECTORS", "MAX_YAML_NODES", "list_scenarios", "load_scenario", "parse_yaml",
    "scenario_from_data", "scenario_text",
]  # fmt: skip

BUILTIN_PACKAGE = "fodesign.scenario.builtin"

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
        options: tuple[tuple, ...] = ()
        pick = 0
        if isinstance(bias_raw, Mapping):
            b = keys(bias_raw, f"{f}.bias", {"one_of", "pick"}, {"one_of", "pick"})
            raw_options = fields.sequence(b["one_of"], f"{f}.bias.one_of", "biases")
            if not raw_options:
                raise ScenarioError(f"{f}.bias.one_of", "expected at least one bias, got none")
            options = tuple(_bias(o, f"{f}.bias.one_of[{j}]", n, params)
                            for j, o in enumerate(raw_options))  # fmt: skip
            pick = integer(b["pick"], f"{f}.bias.pick", lo=0, hi=len(options) - 1)
            bias = options[pick]
        else:
            bias = _bias(bias_raw, f"{f}.bias", n, params)
        out.append(FaultWindow(start=start, end=end, effectiveness=eff, bias=bias,
                               options=options, pick=pick))  # fmt: skip
    return tuple(out)


def _bias(raw: object, field: str, n: int, params: dict) -> tuple:
    """A bias of (4): one number or expression of ``t`` for every component, or a vector."""
    symbols = {"t": t}
    if isinstance(raw, Sequence) and not isinstance(raw, str):
        return parse_vector(raw, field=field, n=n, symbols=symbols, parameters=params)
    return (parse_expression(raw, field=field, symbols=symbols, parameters=params),) * n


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
        dwell=options.positive(d["dwell"], "topology.switching.dwell"),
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
    fuzzy = fuzzy_section(d["fuzzy"], n)
    return Scenario(
        name=name,
        description=str(d.get("description", "")),
        n_state=n,
        leaders=leaders,
        followers=followers,
        **topology,
        fuzzy=fuzzy,
        controller=controller_section(d["controller"], len(followers), n_rules=fuzzy.n_rules, n=n),
        state_box=_state_box(d.get("bounds", {}), n),
        simulation=simulation_section(d.get("simulation")),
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
    from fodesign.atomic import path_problem, read_input  # bounded: a 2 GB file is refused

    problem = path_problem(p)  # a 300-character name: not a file, not an internal error
    if problem is not None or not p.is_file():
        why = "" if problem is None else f" ({problem})"
        raise ScenarioError(
            "scenario",
            f"expected a built-in name {list_scenarios()} or a readable file, got "
            f"{echo(str(p))}{why}",
        )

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
