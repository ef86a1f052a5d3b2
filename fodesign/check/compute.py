"""Run the certificates of Theorem 1 on a scenario or an edge list (the scenario → lmi adapter).

Assumption 1 (every follower reached from a leader) is what makes Ω₁ nonsingular; when it
fails, the certificates that need Ω₁⁻¹ (P, Ω_M, ξ, conditions (19), ideal gains (18), the
minimal gains) are listed as not computable and the check fails with the unreachable followers
named. An unbounded d̄ or τ̄ is a failed condition, not an error.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import sympy as sp

import lmi
from fodesign.check.result import (
    NEEDS_ASSUMPTION1,
    CheckResult,
    FollowerAudit,
    LyapunovPart,
    NotComputable,
    TopologyPart,
    TopologyResult,
    Verdict,
)
from fodesign.check.switching import (
    SwitchingPart,
    fo_audit,
    switching_failures,
    switching_part,
)
from fodesign.errors import ScenarioError, echo
from fodesign.graph import WEIGHT_MAX, WEIGHT_MIN, analyse_topology, build_topology
from fodesign.options import name as check_name
from fodesign.scenario.expr import state_symbols, t
from fodesign.scenario.model import Scenario
from lmi.errors import LmiError
from lmi.matignon import matignon  # not lmi.matignon: importing the submodule shadows it

ASSUMPTION1 = "Assumption 1 fails"


# ----------------------------------------------------------------------------- topology part
def _topology_part(nodes: list[str], leaders: list[str], edges, *, sdp: bool,
                   prefix: str = "") -> TopologyPart:  # fmt: skip
    topo = build_topology(nodes, leaders, edges, field_prefix=prefix)
    an = analyse_topology(topo)
    if not an.reachable:
        names = ", ".join(an.unreachable)
        why = (
            f"not attempted: followers {names} are not reached from any leader (Assumption "
            "1), so Omega1 is singular and P Omega1 + Omega1^T P = I has no positive solution"
        )
        return TopologyPart(topo, an, LyapunovPart(None, None, "no P", why))
    cert = lmi.lyapunov_certificate(an.omega1, names=list(topo.followers))
    if not sdp:
        return TopologyPart(topo, an, LyapunovPart(cert, None, "skipped on request (--no-sdp)"))
    x = lmi.sdp_cross_check(an.omega1, p_direct=cert.P)
    return TopologyPart(topo, an, LyapunovPart(cert, x))


def _topology_failures(part: TopologyPart) -> list[str]:
    an, ly = part.analysis, part.lyapunov
    if an.unreachable:
        return [f"Assumption 1: followers {', '.join(an.unreachable)} are not reached "
                "by a directed path from any leader"]  # fmt: skip
    fails = []
    if an.hull_ok is False:
        fails.append(f"Lemma 6: xi deviates from a stochastic matrix by {an.hull_deviation}")
    if not ly.ok:
        fails.append("Theorem 1: P certificate failed: " + "; ".join(ly.reasons))
    if ly.sdp is not None and not ly.sdp.skipped and not ly.sdp.ok:
        fails.append("SDP cross-check disagrees: " + "; ".join(ly.sdp.reasons))
    return fails


def _assumption1_missing(part: TopologyPart) -> tuple[NotComputable, ...]:
    if part.analysis.reachable:
        return ()
    return tuple(NotComputable(item, ASSUMPTION1) for item in NEEDS_ASSUMPTION1)


# ----------------------------------------------------------------------------- per follower
@functools.lru_cache(maxsize=256)
def _lipschitz(exprs: tuple, symbols: tuple, box: tuple, t_range: tuple) -> lmi.LipschitzBound:
    """:func:`lmi.lipschitz_bound` (deterministic: seeded samples) once per distinct term: the
    followers of one model share it (issue 25, class 10: a 1000-follower network cycling five
    models bounded the same terms 2000 times, 60 % of its check)."""
    return lmi.lipschitz_bound(exprs, symbols, box, params={t: t_range})


def _follower(
    scenario: Scenario, i: int, omega_max: float | None, failures: list[str], warnings: list[str]
) -> FollowerAudit:
    """Assumption 2, the delays (5), conditions (19), gains (18), (19)-minimal gains, Matignon."""
    f, ctrl = scenario.followers[i], scenario.controller
    S = state_symbols("s", scenario.n_state)
    box = [tuple(map(float, row)) for row in scenario.state_box]
    t_range = (0.0, float(scenario.simulation.t_end))
    # the plant says which of its terms carry rho1 (delayed) and rho2 (distributed integrand)
    parts = {p.constant: p for p in f.plant.lipschitz_parts()}
    zero = (sp.Integer(0),) * scenario.n_state
    bounds = {}
    for key, const in (("g_delayed", "rho1"), ("g_distributed", "rho2")):
        part = parts.get(const)
        b = _lipschitz(tuple(zero if part is None else part.expressions), tuple(S),
                       tuple(box), t_range)  # fmt: skip
        bounds[key] = b
        if not math.isfinite(b.upper):
            term = key if part is None else part.term
            failures.append(
                f"Assumption 2: {f.name}.{term} is not Lipschitz on the state box ({b.reason})"
            )
    plant = f.plant
    dc = lmi.check_delays(delay=plant.delay_expression(), window=plant.window_expression(), t=t)
    for v in dc.violations:
        if v.kind in ("delay_rate_bound", "window_bound") and not math.isfinite(v.value):
            continue  # said below, as "d_bar is unbounded"
        (failures if v.severity == "error" else warnings).append(f"{f.name}: {v.message}")
    lin = plant.linear_part()  # None: no linear term (its norm is 0; Matignon sees A = 0)
    A = np.zeros((scenario.n_state,) * 2) if lin is None else np.asarray(lin, dtype=float)
    a_norm = float(np.linalg.norm(A, 2))
    mr = matignon(A, alpha=f.order)
    missing = None
    if omega_max is None or not math.isfinite(omega_max):
        missing = ASSUMPTION1
    else:
        unbounded = [b for b, v in (("d_bar", dc.d_bar), ("tau_bar", dc.tau_bar))
                     if not math.isfinite(v)]  # fmt: skip
        if unbounded:
            missing = " and ".join(unbounded) + " unbounded"
            for b in unbounded:
                failures.append(f"{f.name}: {b} is unbounded (its sup over t >= 0 is "
                                "infinite), so conditions (19) cannot hold")  # fmt: skip
    if missing is not None:
        return FollowerAudit(f.name, bounds["g_delayed"], bounds["g_distributed"], dc, a_norm,
                             mr, None, None, missing)  # fmt: skip
    common = dict(
        a_norm=a_norm, rho1=bounds["g_delayed"].upper, rho2=bounds["g_distributed"].upper,
        tau_bar=dc.tau_bar, omega_max=omega_max, eps1=float(ctrl.eps1[i]),
        eps2=float(ctrl.eps2[i]), d_bar=dc.d_bar,
    )  # fmt: skip
    fc = lmi.check_conditions(**common, kappa=ctrl.kappa[i].tolist(),
                              gamma=ctrl.gamma[i, :2].tolist())  # fmt: skip
    if not fc.ok:
        bad = [c.name for c in fc.conditions if not c.ok]
        failures.append(f"{f.name}: conditions (19) {', '.join(bad) or ''} fail".strip())
    gs = lmi.minimal_gains(**common)
    return FollowerAudit(f.name, bounds["g_delayed"], bounds["g_distributed"], dc, a_norm, mr,
                         fc, gs)  # fmt: skip


def _fou(scenario: Scenario) -> lmi.FouReport:
    fz = scenario.fuzzy
    n, r = fz.lower_centers.shape
    return lmi.check_gaussian_fou(
        lower_centres=fz.lower_centers.ravel().tolist(),
        lower_sigmas=fz.lower_spreads.ravel().tolist(),
        upper_centres=fz.upper_centers.ravel().tolist(),
        upper_sigmas=fz.upper_spreads.ravel().tolist(),
        names=[f"s{k + 1}.set{j + 1}" for k in range(n) for j in range(r)],
    )


def lmi_errors_as_scenario_errors(fn: Callable) -> Callable:
    """``fn`` with :class:`lmi.errors.LmiError` (lmi's own root: it imports nothing of
    fodesign) re-raised as :class:`~fodesign.errors.ScenarioError` with the same field, so the
    check layer's callers see one error root."""

    @functools.wraps(fn)
    def translated(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except LmiError as exc:
            raise ScenarioError(exc.field, exc.message) from exc

    return translated


@lmi_errors_as_scenario_errors
def run_check(scenario: Scenario, *, sdp: bool = True) -> CheckResult:
    """Every certificate and assumption of Theorem 1 for a scenario.

    Topology (Assumption 1, Lemma 6: ξ = −Ω₁⁻¹Ω₂, Ω_M), the Lyapunov certificate
    PΩ₁ + Ω₁ᵀP = I of Theorem 1 and its SDP cross-check, Lipschitz bounds (Assumption 2), the
    delay assumptions of (5), FOU validity of (10), Matignon's condition, conditions (19), the
    ideal gains (18) and the minimal gains satisfying (19).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    sdp : bool
        Run the SDP cross-check of the Lyapunov certificate.

    Returns
    -------
    CheckResult
        ``result.verdict.ok`` is True iff every condition holds; :func:`to_json` gives the
        document of ``check.schema.json``.
    """
    followers = [f.name for f in scenario.followers]
    leaders = [a.name for a in scenario.leaders]
    part = _topology_part(followers + leaders, leaders, list(scenario.edges), sdp=sdp,
                          prefix="topology.")  # fmt: skip
    failures = _topology_failures(part)
    warnings = [part.analysis.warning] if part.analysis.warning else []
    sw, omega_max = _switching(scenario, followers + leaders, leaders, sdp, failures)
    if sw is None:
        omega_max = part.analysis.omega_max
    audits = tuple(_follower(scenario, i, omega_max, failures, warnings)
                   for i in range(scenario.n_followers))  # fmt: skip
    audits = _fo_audits(scenario, audits, warnings) if sdp else audits
    fou = _fou(scenario)
    if not fou.ok:
        failures.append(
            "FOU: lower membership exceeds upper for " + ", ".join(v.name for v in fou.violations)
        )
    missing = _assumption1_missing(part) + tuple(
        NotComputable(f"conditions (19), ideal gains (18), minimal gains of {a.name}",
                      a.not_computable)
        for a in audits if a.not_computable not in (None, ASSUMPTION1))  # fmt: skip
    return CheckResult(
        scenario_name=scenario.name, scenario_hash=scenario.hash, part=part,
        state_box=np.asarray(scenario.state_box, dtype=float),
        t_range=(0.0, float(scenario.simulation.t_end)), followers=audits, fou=fou,
        verdict=Verdict(tuple(failures), tuple(warnings), missing), switching=sw,
    )  # fmt: skip


def _switching(scenario: Scenario, nodes: list[str], leaders: list[str], sdp: bool,
               failures: list[str]) -> tuple[SwitchingPart | None, float | None]:  # fmt: skip
    """The common-P part of a switching scenario and the worst mode's Ω_M for (19)."""
    spec = scenario.topology
    if spec is None or not spec.switches:
        return None, None
    sw = switching_part(nodes, leaders, [(m.name, m.edges) for m in spec.modes],
                        switching=spec.switching, sdp=sdp)  # fmt: skip
    failures.extend(switching_failures(sw))
    return sw, sw.omega_max


def _fo_audits(scenario: Scenario, audits: tuple[FollowerAudit, ...], warnings: list[str]
               ) -> tuple[FollowerAudit, ...]:  # fmt: skip
    """Sector LMI of each follower's A beside Matignon, and K of fo_state_feedback (B = I)."""
    cache: dict = {}
    out = []
    for f, a in zip(scenario.followers, audits, strict=True):
        lin = f.plant.linear_part()
        A = np.zeros((scenario.n_state,) * 2) if lin is None else np.asarray(lin, dtype=float)
        fo = fo_audit(A, f.order, cache)
        if fo.stability.stable is not None and not fo.stability.agrees:
            st = fo.stability
            warnings.append(
                f"{f.name}: the sector LMI (stable={st.stable}) and Matignon's "
                f"test (stable={st.matignon.stable}) disagree"
            )
        out.append(replace(a, fo=fo))
    return tuple(out)


# ----------------------------------------------------------------------------- edge lists
def read_edges_csv(path: str | Path) -> list[tuple[str, str, float]]:
    """Read ``source,target,weight`` rows; errors name the file and line.

    A UTF-8 byte-order mark (spreadsheet export) is accepted; node names follow the scenario
    files' rule (:func:`fodesign.options.name`).
    """
    from fodesign.atomic import read_input  # bounded: a 2 GB file is refused before reading

    p = Path(path)
    text = read_input(p, str(p), what="edge list", encoding="utf-8-sig")
    # the file's own line breaks: a quoted field keeps its newline (and is then refused as a
    # name) instead of silently starting another row
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[tuple[int, list[str]]] = []  # (the line the row starts on, its fields)
    start = 1
    try:
        for row in reader:
            rows.append((start, row))
            start = reader.line_num + 1
    except csv.Error as exc:  # a field above csv's limit (131072 characters), a stray quote
        where = f"{p.name} line {start}"
        raise ScenarioError(where, f"expected source,target,weight fields, got {exc}") from None
    if not rows or [c.strip() for c in rows[0][1]] != ["source", "target", "weight"]:
        got = echo(",".join(rows[0][1])) if rows else "an empty file"
        raise ScenarioError(f"{p.name} line 1", f"expected header source,target,weight, got {got}")
    edges = []
    for k, row in rows[1:]:
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{p.name} line {k}"
        if len(row) != 3:
            raise ScenarioError(where, f"expected 3 fields source,target,weight, got {len(row)}")
        src, tgt, w = (c.strip() for c in row)
        try:
            weight = float(w)
        except ValueError:
            raise ScenarioError(where, f"expected a numeric weight, got {echo(w)}") from None
        if not WEIGHT_MIN <= weight <= WEIGHT_MAX:  # also nan, inf, <= 0
            raise ScenarioError(where, f"expected a weight in [{WEIGHT_MIN:g}, {WEIGHT_MAX:g}], "
                                       f"got {echo(w)}")  # fmt: skip
        check_name(src, f"{where} source")
        check_name(tgt, f"{where} target")
        edges.append((src, tgt, weight))
    return edges


def _natural_key(name: str) -> list:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


@lmi_errors_as_scenario_errors
def run_topology(
    edges_csv: str | Path | None,
    leaders: str | Sequence[str],
    *,
    sdp: bool = True,
    modes: Sequence[str | Path] = (),
) -> TopologyResult:
    """Topology (Lemma 6, Assumption 1) and Lyapunov certificate (Theorem 1) of an edge list.

    ``modes``: more edge lists (``--mode FILE``), each a mode of a switching topology named by
    its file stem; with two or more lists in all, the result also carries the common P over
    their Ω₁⁽ᵏ⁾ (or the conflicting modes and the dwell-time fallback). The first list is the
    one the topology and Lyapunov parts describe.
    """
    paths = ([] if edges_csv is None else [edges_csv]) + list(modes)
    if not paths:
        raise ScenarioError("edges", "expected an edge list (EDGES or --mode FILE)")
    lists = [read_edges_csv(p) for p in paths]
    edges = [e for lst in lists for e in lst]  # every node of every mode
    lead = [x.strip() for x in leaders.split(",")] if isinstance(leaders, str) else list(leaders)
    if not lead or any(not x for x in lead):
        raise ScenarioError("--leaders", f"expected comma-separated names, got {echo(leaders)}")
    nodes: list[str] = []
    for s, tg, _ in edges:
        for x in (s, tg):
            if x not in nodes:
                nodes.append(x)
    for x in lead:
        if x not in nodes:
            raise ScenarioError("--leaders", f"leader {echo(x)} appears in no edge of {edges_csv}")
    # CSV has no node list: order followers naturally (F2 before F10), leaders as given
    followers = sorted((x for x in nodes if x not in lead), key=_natural_key)
    part = _topology_part(followers + lead, lead, lists[0], sdp=sdp)
    warn = (part.analysis.warning,) if part.analysis.warning else ()
    fails = _topology_failures(part)
    sw = None
    if len(lists) > 1:
        names = [Path(p).stem for p in paths]
        if len(set(names)) != len(names):  # stems name the modes
            names = [f"{k}:{n}" for k, n in enumerate(names)]
        sw = switching_part(followers + lead, lead, list(zip(names, lists, strict=True)),
                            sdp=sdp)  # fmt: skip
        fails += switching_failures(sw)
    return TopologyResult(part, Verdict(tuple(fails), warn, _assumption1_missing(part)), sw)
