"""Campaign files: load, validate and resolve a robustness campaign (``fodesign sweep``).

A campaign is data (YAML, validated like a scenario; every error is a
:class:`~fodesign.errors.ScenarioError` naming its field, exit 2)::

    name: robustness
    base: repaired            # built-in scenario name or a scenario file (relative to this file)
    t_end: 5                  # horizon of every case [s]
    step: 0.001               # solver step [s]        (default: the base scenario's)
    method: pece              # fde method             (default: the base scenario's)
    controller: symbolic      # symbolic | c | pid | type1
    faults: true              # apply the actuator faults (4)
    seed: 2024                # numpy SeedSequence entropy
    cases: 40                 # Monte Carlo draws per grid cell
    vary:                     # dotted scenario path -> distribution
      followers.*.initial: {uniform: [-5, 5]}
      followers.*.faults.0.bias: {choice: [0.2, "cos(2.5*t)"]}
      controller.gamma[3-8]: {normal: [100, 10], shared: true}
    grid:                     # dotted path -> list of values (full factorial)
      order: [0.8, 0.85, 0.9]
    samples: 10000            # at most this many saved samples per case (as the report's runs)
    summary: {metric: rmse_after_transient, worst: 5}

Paths: mapping keys (``fnmatch`` patterns such as ``gamma[3-8]`` select several keys), list
indices (``0``) and ``*`` (every element of a list). A distribution draws a value of the shape
of the base value at each matched leaf (a number, or a vector such as ``initial``),
independently per match unless ``shared: true`` (one draw for every match). ``uniform: [a, b]``
and ``normal: [m, s]`` take numbers or vectors of the leaf's length; ``choice: [...]`` picks one
listed value.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from fodesign.controller_names import PROPOSED
from fodesign.errors import ScenarioError, echo
from fodesign.options import integer, name, positive, soe_tol_value
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from fodesign.scenario.safe_yaml import parse_yaml_once
from fodesign.sweep.distributions import DISTRIBUTIONS

# the path functions are also importable from here (as before the split)
from fodesign.sweep.paths import OPTIONAL_SECTIONS as OPTIONAL_SECTIONS
from fodesign.sweep.paths import expand_path, get_at, leaf_size, set_at
from fodesign.sweep.paths import split_path as split_path
from fodesign.sweep.run_options import RunOptions

BUILTIN_PACKAGE = "fodesign.sweep.builtin"
TOP_KEYS = {
    "name", "description", "base", "t_end", "step", "method", "controller", "faults", "seed",
    "cases", "vary", "grid", "samples", "summary", "history", "engine", "fingerprint",
    "soe_tol",
}  # fmt: skip
#: Metrics a summary map may show (keys of ``RunMetrics.as_dict()``).
METRICS = (
    "rmse", "rmse_after_transient", "settling_time", "overshoot_percent", "rejection_onset",
    "rejection_clearance", "observer_convergence", "control_effort", "final_error", "max_abs_u",
    "itae",
)  # fmt: skip
#: Largest campaign (cases x grid cells) accepted: a typo must not queue a billion tasks.
MAX_CASES = 1_000_000
#: Most grid values and choice options in all: each is validated against the base scenario
#: before any case runs (~30 ms each for the repaired network), so this bounds that to ~30 s.
MAX_VALUES = 1_000


@dataclass(frozen=True)
class Distribution:
    """One ``vary`` entry: ``kind`` in :data:`~fodesign.sweep.distributions.DISTRIBUTIONS`,
    its validated ``args`` and ``shared``."""

    kind: str
    args: tuple
    shared: bool = False


@dataclass(frozen=True)
class Campaign:
    """A validated campaign (module docstring).

    ``run`` holds the options every case runs with (:class:`~fodesign.sweep.RunOptions`:
    ``base_text``, the base scenario's YAML, ``t_end``, ``step``, ``method``, ``controller``,
    ``faults``, ``seed``, ``samples``, ``history``, ``soe_tol``), each also read as an
    attribute of the campaign (``campaign.t_end``); :meth:`with_run` changes them.
    ``engine`` is where the solver's loop runs (``fodesign simulate --engine``): by default
    the compiled loop with the soe history, which needs no rebuild or recompile for cases
    that differ in numbers only (:mod:`fodesign.symbolic.parameters`).
    """

    name: str
    description: str
    base: str
    run: RunOptions
    cases: int
    vary: tuple[tuple[str, Distribution], ...]
    grid: tuple[tuple[str, tuple], ...]
    metric: str = "rmse_after_transient"
    worst: int = 5
    engine: str = "auto"

    # the run options, read through (declared once, in RunOptions)
    base_text = property(lambda self: self.run.base_text)
    t_end = property(lambda self: self.run.t_end)
    step = property(lambda self: self.run.step)
    method = property(lambda self: self.run.method)
    controller = property(lambda self: self.run.controller)
    faults = property(lambda self: self.run.faults)
    seed = property(lambda self: self.run.seed)
    samples = property(lambda self: self.run.samples)
    history = property(lambda self: self.run.history)
    soe_tol = property(lambda self: self.run.soe_tol)

    def with_run(self, **changes: object) -> Campaign:
        """The campaign with some run options changed (``base_text=...``, ``history=...``)."""
        return dataclasses.replace(self, run=dataclasses.replace(self.run, **changes))

    def __repr__(self) -> str:
        return (f"Campaign({self.name!r} on {self.base!r}: {self.n_cases} cases = {self.cases} "
                f"draws x {self.n_cells} grid cells, {len(self.vary)} varied paths, T = "
                f"{self.t_end:g} s, h = {self.step:g}, {self.controller}, {self.history}/"
                f"{self.engine})")  # fmt: skip

    def _repr_html_(self) -> str:
        """A small table for a notebook: size, what varies, the run options."""
        from fodesign.document.html import html_table

        return html_table(f"Campaign {self.name}", [
            ("base", self.base),
            ("cases", f"{self.n_cases} = {self.cases} draws x {self.n_cells} grid cells"),
            ("varied", ", ".join(f"{p} ({d.kind})" for p, d in self.vary) or "nothing"),
            ("grid", ", ".join(f"{p} ({len(v)} values)" for p, v in self.grid) or "none"),
            ("run", f"{self.controller}, T = {self.t_end:g} s, h = {self.step:g} s, "
                    f"{self.method}, faults {'on' if self.faults else 'off'}, seed {self.seed}"),
            ("engine", f"{self.history}/{self.engine}"),
            ("summary", f"metric {self.metric}, worst {self.worst}"),
        ])  # fmt: skip

    @property
    def n_cells(self) -> int:
        """Grid cells (1 without a grid)."""
        return math.prod(len(v) for _, v in self.grid)

    @property
    def n_cases(self) -> int:
        """Cases of the campaign: Monte Carlo draws times grid cells."""
        return self.cases * self.n_cells

    def resolved(self) -> dict:
        """The campaign as plain data, every default filled in (``DIR/campaign.yaml``)."""
        vary = {}
        for path, d in self.vary:
            vary[path] = {d.kind: list(d.args)} | ({"shared": True} if d.shared else {})
        return {
            "name": self.name, "description": self.description, "base": self.base,
            "t_end": self.t_end, "step": self.step, "method": self.method,
            "controller": self.controller, "faults": self.faults, "seed": self.seed,
            "cases": self.cases, "vary": vary, "grid": {p: list(v) for p, v in self.grid},
            "samples": self.samples, "summary": {"metric": self.metric, "worst": self.worst},
            "history": self.history, "engine": self.engine,
        } | ({} if self.soe_tol is None else {"soe_tol": self.soe_tol})  # fmt: skip

    @property
    def fingerprint(self) -> str:
        """SHA-256 of everything that determines the results (the resolved data and the base
        scenario's text): a results folder of another fingerprint is not resumed."""
        blob = json.dumps([self.resolved(), self.base_text], sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()


# ----------------------------------------------------------------------------- sections
def _distribution(raw: object, field: str, size: int | None) -> Distribution:
    if not isinstance(raw, Mapping):
        raise ScenarioError(field, f"expected a mapping such as {{uniform: [a, b]}}, got "
                                   f"{echo(raw)}")  # fmt: skip
    kinds = [k for k in raw if k in DISTRIBUTIONS]
    extra = [k for k in raw if k not in DISTRIBUTIONS and k != "shared"]
    if len(kinds) != 1 or extra:
        got = sorted(map(str, raw))
        raise ScenarioError(field, f"expected exactly one of {DISTRIBUTIONS.names()} (and "
                                   f"optionally shared), got keys {got}")  # fmt: skip
    kind = kinds[0]
    shared = raw.get("shared", False)
    if not isinstance(shared, bool):
        raise ScenarioError(f"{field}.shared", f"expected true or false, got {echo(shared)}")
    args = DISTRIBUTIONS[kind].validate(raw[kind], f"{field}.{kind}", size)
    return Distribution(kind, args, shared)


def _grid_values(raw: object, field: str) -> tuple:
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ScenarioError(field, f"expected a list of values, got {echo(raw)}")
    if not raw:
        raise ScenarioError(field, "expected a non-empty list of values, got an empty list")
    return tuple(raw)


def controller_names() -> list[str]:
    """Controllers a campaign may name: the simulator's registry (the compiled ``c`` controller
    needs a build per case and is wired by the CLI only)."""
    from fodesign.simulation import CONTROLLERS

    return CONTROLLERS.names()


def method_names() -> list[str]:
    """The fde methods ``fodesign.simulate(method=...)`` accepts (the solver's names)."""
    from fodesign.solver_names import METHODS

    return list(METHODS)


# ----------------------------------------------------------------------------- loading
def _keys(raw: object, field: str, allowed: set[str]) -> dict:
    if not isinstance(raw, Mapping):
        raise ScenarioError(field or "campaign", f"expected a mapping, got {echo(raw)}")
    for key in raw:
        if key not in allowed:
            where = f"{field}.{key}" if field else str(key)
            raise ScenarioError(where, f"unknown key, expected one of {sorted(allowed)}")
    return dict(raw)


def _mapping(raw: object, field: str) -> dict:
    """A mapping of dotted paths (``vary``, ``grid``)."""
    if not isinstance(raw, Mapping):
        raise ScenarioError(field, f"expected a mapping of path: value, got {echo(raw)}")
    return dict(raw)


def _base(raw: object, where: Path | None) -> tuple[str, str]:
    """``(base, text)``: a built-in scenario name, or a file relative to the campaign file."""
    if not isinstance(raw, str) or not raw:
        raise ScenarioError("base", f"expected a built-in scenario name or a file, got "
                                    f"{echo(raw)}")  # fmt: skip
    from fodesign.scenario import list_scenarios

    if raw in list_scenarios():
        return raw, scenario_text(raw)[0]
    path = Path(raw)
    if not path.is_absolute() and where is not None:
        path = where / path
    try:
        return str(path.resolve()), scenario_text(path)[0]
    except ScenarioError as exc:
        raise ScenarioError("base", exc.message) from None


def _valid(data: dict) -> str | None:
    """The loader's message for ``data``, or None when it is a valid scenario."""
    try:
        scenario_from_data(data)
    except ScenarioError as exc:
        return str(exc)
    return None


def _center(d: Distribution, size: int | None, option: int = 0) -> object:
    return DISTRIBUTIONS[d.kind].center(d.args, size, option)


def _check_paths(base: dict, vary, grid) -> None:
    """Unknown paths, paths set twice, and values the scenario refuses, before any case runs.

    The *centre* variant sets every grid path to its first value, every distribution to its
    midpoint (uniform), mean (normal) or first option (choice); it must be valid, and so must
    the centre with any one grid value or choice option in place of its first.
    """
    import copy

    seen: dict[tuple, str] = {}
    entries = []  # (field, leaves, options): options[0] is the centre value
    for section, items in (("vary", vary), ("grid", grid)):
        for path, spec in items:
            field = f"{section}.{path}"
            leaves = expand_path(base, path, field)
            for leaf in leaves:
                if leaf in seen:
                    raise ScenarioError(field, f"sets {'.'.join(map(str, leaf))}, which "
                                               f"{seen[leaf]} sets already")  # fmt: skip
                seen[leaf] = field
            if section == "grid":
                opts = [(f"{field}[{k}]", v) for k, v in enumerate(spec)]
            else:
                size = leaf_size(get_at(base, leaves[0]))
                each = DISTRIBUTIONS[spec.kind].options  # every argument a value (choice)
                n = len(spec.args) if each else 1
                opts = [(f"{field}.{spec.kind}[{k}]" if each else field,
                         _center(spec, size, k)) for k in range(n)]  # fmt: skip
            entries.append((field, leaves, opts))
    center = copy.deepcopy(base)
    for _, leaves, opts in entries:
        for leaf in leaves:
            set_at(center, leaf, copy.deepcopy(opts[0][1]))
    bad = _valid(center)
    if bad is not None:
        for _, leaves, opts in entries:  # name the entry that breaks the base alone
            alone = copy.deepcopy(base)
            for leaf in leaves:
                set_at(alone, leaf, copy.deepcopy(opts[0][1]))
            if _valid(alone) is not None:
                raise ScenarioError(opts[0][0], f"makes the scenario invalid: {_valid(alone)}")
        raise ScenarioError("vary", f"the centre of the campaign is not a valid scenario: {bad}")
    for _, leaves, opts in entries:
        for sub, value in opts[1:]:
            probe = copy.deepcopy(center)
            for leaf in leaves:
                set_at(probe, leaf, copy.deepcopy(value))
            bad = _valid(probe)
            if bad is not None:
                raise ScenarioError(sub, f"makes the scenario invalid: {bad}")


def _leaf_sizes(base: dict, path: str, field: str) -> int | None:
    sizes = {leaf_size(get_at(base, leaf)) for leaf in expand_path(base, path, field)}
    if len(sizes) != 1:
        got = sorted(map(str, sizes))
        raise ScenarioError(field, f"expected leaves of one shape, got sizes {got}")
    return sizes.pop()


def _engine_options(d: Mapping, method: str) -> tuple[str, str]:
    """``history`` and ``engine`` from the solver's names; ``engine: c`` needs a working C
    compiler and a method and history the compiled loop runs (checked here: nothing runs or is
    written before)."""
    from fodesign.solver_names import ENGINES, HISTORY_CHOICES

    history = d.get("history", "soe")
    if history not in HISTORY_CHOICES:
        raise ScenarioError("history", f"expected one of {list(HISTORY_CHOICES)}, got "
                                       f"{echo(history)}")  # fmt: skip
    engine = d.get("engine", "auto")
    if engine not in ENGINES:
        raise ScenarioError("engine", f"expected one of {list(ENGINES)}, got {echo(engine)}")
    if engine == "c":
        from fodesign.compiler import CodegenError, find_compiler
        from fodesign.fde import compiled_loop_misfit, compiled_loop_requirement

        if compiled_loop_misfit(method, history) is not None:
            got = f"method {method!r}, history {history!r}"
            raise ScenarioError("engine", f"expected {compiled_loop_requirement()} for 'c', "
                                          f"got {got}")  # fmt: skip
        try:
            find_compiler()
        except CodegenError as exc:
            raise ScenarioError("engine", f"expected a working C compiler for 'c', got: "
                                          f"{str(exc).splitlines()[0]}") from None  # fmt: skip
    return history, engine


def _campaign_name(value: object) -> str:
    """Letters, digits, ``_`` and ``-`` (the built-in ``stability-map``)."""
    name(value.replace("-", "_") if isinstance(value, str) else value, "name")
    return value


def campaign_from_data(data: object, *, where: Path | None = None) -> Campaign:
    """Validate parsed campaign data (``where``: the folder relative file paths start from)."""
    d = _keys(data, "", TOP_KEYS)
    for key in ("name", "base"):
        if key not in d:
            raise ScenarioError(key, "required key is missing")
    base, text = _base(d["base"], where)
    base_data = parse_yaml_once(text, base)  # the fair comparison: 18 campaigns, two bases
    sc = scenario_from_data(base_data)
    t_end = positive(d.get("t_end", sc.simulation.t_end), "t_end")
    step = positive(d.get("step", sc.simulation.step), "step")
    if step > t_end:
        raise ScenarioError("step", f"expected a step <= t_end ({t_end:g}), got {step:g}")
    method = d.get("method", sc.simulation.method)
    if method not in method_names():
        raise ScenarioError("method", f"expected one of {method_names()}, got {echo(method)}")
    controller = d.get("controller", PROPOSED)
    if controller not in controller_names():
        raise ScenarioError("controller", f"expected one of {controller_names()}, got "
                                          f"{echo(controller)}")  # fmt: skip
    faults = d.get("faults", True)
    if not isinstance(faults, bool):
        raise ScenarioError("faults", f"expected true or false, got {echo(faults)}")
    history, engine = _engine_options(d, method)
    vary_raw, grid_raw = (_mapping(d.get(k) or {}, k) for k in ("vary", "grid"))
    if not isinstance(d.get("fingerprint", ""), str):  # written by a sweep; a record only
        raise ScenarioError("fingerprint", f"expected a string, got {echo(d['fingerprint'])}")
    # the sizes first, before any value is validated (each costs a scenario validation)
    grid = tuple((str(p), _grid_values(v, f"grid.{p}")) for p, v in grid_raw.items())
    cases = integer(d.get("cases", 1), "cases", lo=1)
    n_cases = cases * math.prod(len(v) for _, v in grid)
    if n_cases > MAX_CASES:
        raise ScenarioError("cases", f"expected at most {MAX_CASES} cases (cases x grid "
                                     f"cells), got {n_cases:.4g}")  # fmt: skip
    n_values = sum(len(v) for _, v in grid) + sum(
        len(v["choice"]) if isinstance(v, Mapping) and isinstance(v.get("choice"), Sequence)
        else 1 for v in vary_raw.values()
    )  # fmt: skip
    if n_values > MAX_VALUES:
        raise ScenarioError("grid", f"expected at most {MAX_VALUES} grid values and choice "
                                    f"options in all (each is validated against the base "
                                    f"scenario), got {n_values}")  # fmt: skip
    _check_size(sc, t_end, step, method, integer(d.get("samples", 10_000), "samples", lo=2),
                blame="step" if step < sc.simulation.step else "t_end")  # fmt: skip
    vary = tuple((str(p), _distribution(v, f"vary.{p}", _leaf_sizes(base_data, str(p),
                                                                     f"vary.{p}")))
                 for p, v in vary_raw.items())  # fmt: skip
    _check_paths(base_data, vary, grid)
    summary = _keys(d.get("summary") or {}, "summary", {"metric", "worst"})
    metric = summary.get("metric", "rmse_after_transient")
    if metric not in METRICS:
        raise ScenarioError("summary.metric", f"expected one of {list(METRICS)}, got "
                                              f"{echo(metric)}")  # fmt: skip
    run = RunOptions(
        base_text=text, t_end=t_end, step=step, method=method, controller=controller,
        faults=faults, seed=integer(d.get("seed", 0), "seed", lo=0),
        samples=integer(d.get("samples", 10_000), "samples", lo=2), history=history,
        soe_tol=None if d.get("soe_tol") is None else soe_tol_value(d["soe_tol"], "soe_tol"),
    )  # fmt: skip
    camp = Campaign(
        name=_campaign_name(d["name"]), description=str(d.get("description", "")), base=base,
        run=run, cases=cases, vary=vary, grid=grid, metric=metric,
        worst=integer(summary.get("worst", 5), "summary.worst", lo=0, hi=100), engine=engine,
    )  # fmt: skip
    return camp


def _check_size(sc, t_end: float, step: float, method: str, samples: int, *, blame: str) -> None:
    """Refuse a campaign whose every case would be refused by the simulator's memory estimate
    (:mod:`fodesign.simulation.resources`, the default limit: half of the machine's memory),
    before any case runs (``t_end: 1e9`` must not record a million errors)."""
    from fodesign.errors import ResourceError
    from fodesign.fde import METHODS
    from fodesign.simulation.resources import (
        default_memory_limit,
        estimate_run,
        format_bytes,
        resolve_history,
    )
    from fodesign.symbolic.layout import layout_of

    steps = min(t_end / step, 1e300)
    every = max(1, math.ceil(math.ceil(steps) / samples)) if steps < 1e15 else 1e15
    evals = METHODS[method].evals_per_step(sc.simulation.correctors)
    orders = {f.order for f in sc.followers} | {ld.order for ld in sc.leaders}

    def estimate(kind: str):
        return estimate_run(t_end, step, layout_of(sc).size, evals_per_step=evals, history=kind,
                            soe_tol=sc.simulation.soe_tol, save_every=int(every),
                            n_orders=len(orders))  # fmt: skip

    limit = default_memory_limit()
    history = resolve_history(sc.simulation.history, limit, estimate)
    est = estimate(history)
    if est.bytes > limit:
        soe = estimate("soe")
        way = ("; with the short-memory history it needs " + format_bytes(soe.bytes) +
               ": set 'history: soe' under 'simulation:' of the base scenario"
               if history != "soe" and soe.bytes <= limit else "")  # fmt: skip
        raise ResourceError(blame, f"expected cases that fit the memory, got {est.steps:.3g} "
                                   f"steps x {est.states} states needing "
                                   f"{format_bytes(est.bytes)} each (history {history}), at "
                                   f"most {format_bytes(limit)}{way}")  # fmt: skip


def list_campaigns() -> list[str]:
    """Names of the built-in campaigns."""
    files = resources.files(BUILTIN_PACKAGE).iterdir()
    return sorted(p.name[:-5] for p in files if p.name.endswith(".yaml"))


def load_campaign(name_or_path: str | Path) -> Campaign:
    """A built-in campaign by name (``"robustness"``) or a campaign YAML file by path.

    Raises
    ------
    ScenarioError
        For malformed YAML, an unknown path, a bad distribution, an empty grid or a value that
        makes the base scenario invalid (the field names it; the CLI exits 2).
    """
    if isinstance(name_or_path, str) and name_or_path in list_campaigns():
        res = resources.files(BUILTIN_PACKAGE).joinpath(f"{name_or_path}.yaml")
        return campaign_from_data(parse_yaml(res.read_text(encoding="utf-8"), name_or_path))
    from fodesign.atomic import path_problem, read_input, shown_path  # bounded reads

    path = Path(name_or_path)
    problem = path_problem(path)  # a name too long to look up: not a file, not exit 70
    if problem is not None or not path.is_file():
        why = "" if problem is None else f" ({problem})"
        raise ScenarioError("campaign", f"expected a built-in campaign {list_campaigns()} or a "
                                        f"readable file, got {shown_path(path)}{why}")  # fmt: skip

    text = read_input(path, "campaign", what="campaign file")
    return campaign_from_data(parse_yaml(text, str(path)), where=path.parent)
