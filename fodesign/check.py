"""The gain-condition checker: adapts a Scenario to the pure certificates of :mod:`lmi`.

:func:`run_check` returns a plain, JSON-ready dict (schema: ``fodesign/schemas/check.schema.json``)
with the topology of Lemma 6, the Lyapunov certificate of Theorem 1 and its SDP cross-check,
Lipschitz bounds (Assumption 2), the delay assumptions of (5), FOU validity of (10), Matignon's
condition, conditions (19), the ideal gains (18), a minimal-gain synthesis and a verdict.
Non-finite numbers are written as the strings ``"inf"``, ``"-inf"``, ``"nan"``.
"""

from __future__ import annotations

import csv
import math
import re
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import lmi
from fodesign.errors import ScenarioError
from fodesign.graph import analyse_topology, build_topology
from fodesign.scenario.expr import state_symbols, t
from fodesign.scenario.model import Scenario

SCHEMA_ID = "fodesign.check/1"


def _num(x: float | None) -> float | str | None:
    if x is None:
        return None
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


def _arr(a: np.ndarray | None) -> list | None:
    if a is None:
        return None
    return [[_num(v) for v in row] for row in np.atleast_2d(np.asarray(a, dtype=float))]


# ----------------------------------------------------------------------------- topology part
def _topology_part(nodes: list[str], leaders: list[str], edges, *, sdp: bool) -> dict:
    topo = build_topology(nodes, leaders, edges)
    an = analyse_topology(topo)
    out: dict = {
        "followers": list(topo.followers),
        "leaders": list(topo.leaders),
        "omega1": _arr(an.omega1),
        "omega2": _arr(an.omega2),
        "unreachable": list(an.unreachable),
        "hull_weights": _arr(an.hull_weights),
        "hull_deviation": _num(an.hull_deviation),
        "hull_ok": an.hull_ok,
        "omega_max": _num(an.omega_max),
        "min_real_eig": _num(an.min_real_eig),
        "condition_number": _num(an.condition_number),
        "warning": an.warning,
    }
    lyap: dict = {"ok": False, "P": None, "residual": None, "reasons": []}
    if an.reachable:
        cert = lmi.lyapunov_certificate(an.omega1, names=list(topo.followers))
        lyap = {
            "ok": cert.ok,
            "P": _arr(cert.P),
            "residual": _num(cert.residual),
            "asymmetry": _num(cert.asymmetry),
            "lambda_min": _num(cert.lambda_min),
            "lambda_max": _num(cert.lambda_max),
            "cholesky_ok": cert.cholesky_ok,
            "reasons": list(cert.reasons),
        }
        if sdp:
            t0 = time.perf_counter()
            x = lmi.sdp_cross_check(an.omega1, p_direct=cert.P)
            lyap["sdp"] = {
                "ok": x.ok,
                "skipped": x.skipped,
                "solver": x.solver,
                "status": x.status,
                "residual": _num(x.residual),
                "lambda_min": _num(x.lambda_min),
                "agreement": _num(x.agreement),
                "seconds": time.perf_counter() - t0,
                "reasons": list(x.reasons),
            }
        else:
            lyap["sdp"] = {"ok": False, "skipped": True, "agreement": None,
                           "reasons": ["skipped on request (--no-sdp)"]}  # fmt: skip
    else:
        names = ", ".join(an.unreachable)
        lyap["reasons"] = [
            f"not attempted: followers {names} are not reached from any leader (Assumption 1), "
            "so Omega1 is singular and P Omega1 + Omega1^T P = I has no positive solution"
        ]
        lyap["sdp"] = {"ok": False, "skipped": True, "agreement": None, "reasons": ["no P"]}
    return {"topology": out, "lyapunov": lyap, "_analysis": an}


def _topology_failures(part: dict) -> list[str]:
    topo, lyap = part["topology"], part["lyapunov"]
    fails = []
    if topo["unreachable"]:
        fails.append(
            f"Assumption 1: followers {', '.join(topo['unreachable'])} are not reached "
            "by a directed path from any leader"
        )
        return fails
    if topo["hull_ok"] is False:
        fails.append(f"Lemma 6: xi deviates from a stochastic matrix by {topo['hull_deviation']}")
    if not lyap["ok"]:
        fails.append("Theorem 1: P certificate failed: " + "; ".join(lyap["reasons"]))
    sdp = lyap.get("sdp", {})
    if not sdp.get("skipped") and not sdp.get("ok"):
        fails.append("SDP cross-check disagrees: " + "; ".join(sdp.get("reasons", [])))
    return fails


# ----------------------------------------------------------------------------- full check
def run_check(scenario: Scenario, *, sdp: bool = True) -> dict:
    """Every certificate and assumption of Theorem 1 for a scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    sdp : bool
        Run the SDP cross-check of the Lyapunov certificate.

    Returns
    -------
    dict
        JSON-ready result; ``result["verdict"]["ok"]`` is True iff every condition holds.
    """
    followers = [f.name for f in scenario.followers]
    leaders = [a.name for a in scenario.leaders]
    part = _topology_part(followers + leaders, leaders, list(scenario.edges), sdp=sdp)
    an = part.pop("_analysis")
    failures = _topology_failures(part)
    warnings: list[str] = []
    if part["topology"]["warning"]:
        warnings.append(part["topology"]["warning"])

    S = state_symbols("s", scenario.n_state)
    box = [tuple(map(float, row)) for row in scenario.state_box]
    t_range = (0.0, float(scenario.simulation.t_end))
    omega_max = an.omega_max if an.omega_max is not None else math.inf
    ctrl = scenario.controller

    lipschitz, delays, conditions, ideal, synth, matig = {}, {}, {}, {}, {}, {}
    for i, f in enumerate(scenario.followers):
        rho = {}
        lipschitz[f.name] = {}
        for key, label in (("g_delayed", "rho1"), ("g_distributed", "rho2")):
            b = lmi.lipschitz_bound(getattr(f, key), S, box, params={t: t_range})
            rho[label] = b.upper
            lipschitz[f.name][key] = {
                "upper": _num(b.upper), "lower": _num(b.lower), "converged": b.converged,
                "reason": b.reason, "argmax": [_num(v) for v in b.argmax],
            }  # fmt: skip
            if not math.isfinite(b.upper):
                failures.append(
                    f"Assumption 2: {f.name}.{key} is not Lipschitz on the state box ({b.reason})"
                )
        dc = lmi.check_delays(delay=f.delay, window=f.window, t=t)
        delays[f.name] = {
            "delay": _range(dc.delay), "delay_rate": _range(dc.delay_rate),
            "window": _range(dc.window), "window_rate": _range(dc.window_rate),
            "d_bar": _num(dc.d_bar), "tau_bar": _num(dc.tau_bar), "rigorous": dc.rigorous,
            "violations": [
                {"kind": v.kind, "quantity": v.quantity, "severity": v.severity,
                 "message": v.message, "value": _num(v.value)}
                for v in dc.violations
            ],
        }  # fmt: skip
        for v in dc.violations:
            (failures if v.severity == "error" else warnings).append(f"{f.name}: {v.message}")
        a_norm = float(np.linalg.norm(f.A, 2))
        common = dict(
            a_norm=a_norm, rho1=rho["rho1"], rho2=rho["rho2"], tau_bar=dc.tau_bar,
            omega_max=omega_max, eps1=float(ctrl.eps1[i]), eps2=float(ctrl.eps2[i]),
        )  # fmt: skip
        fc = lmi.check_conditions(
            **common, d_bar=dc.d_bar, kappa=ctrl.kappa[i].tolist(), gamma=ctrl.gamma[i, :2].tolist()
        )
        conditions[f.name] = {
            "ok": fc.ok, "feasible": fc.feasible, "reasons": list(fc.reasons),
            "items": [
                {"name": c.name, "text": c.text, "lhs": _num(c.lhs), "rhs": _num(c.rhs),
                 "margin": _num(c.margin), "ok": c.ok}
                for c in fc.conditions
            ],
        }  # fmt: skip
        if not fc.ok:
            bad = [c.name for c in fc.conditions if not c.ok]
            failures.append(f"{f.name}: conditions (19) {', '.join(bad) or ''} fail".strip())
        ideal[f.name] = {"beta": _num(fc.beta), "mu": _num(fc.mu), "a_norm": a_norm}
        gs = lmi.minimal_gains(**common, d_bar=dc.d_bar)
        synth[f.name] = {
            "kappa": [_num(v) for v in gs.kappa], "gamma": [_num(v) for v in gs.gamma],
            "beta": _num(gs.beta), "mu": _num(gs.mu), "total": _num(gs.total),
            "feasible": gs.feasible, "attained": gs.attained, "method": gs.method,
            "reasons": list(gs.reasons),
        }  # fmt: skip
        mr = lmi.matignon(f.A, alpha=f.order)
        matig[f.name] = {
            "stable": mr.stable, "min_margin_deg": _num(math.degrees(mr.min_margin)),
            "eigenvalues": [[_num(z.real), _num(z.imag)] for z in mr.eigenvalues],
        }  # fmt: skip

    fz = scenario.fuzzy
    n, r = fz.lower_centers.shape
    names = [f"s{k + 1}.set{j + 1}" for k in range(n) for j in range(r)]
    fou = lmi.check_gaussian_fou(
        lower_centres=fz.lower_centers.ravel().tolist(),
        lower_sigmas=fz.lower_spreads.ravel().tolist(),
        upper_centres=fz.upper_centers.ravel().tolist(),
        upper_sigmas=fz.upper_spreads.ravel().tolist(),
        names=names,
    )
    if not fou.ok:
        failures.append(
            "FOU: lower membership exceeds upper for " + ", ".join(v.name for v in fou.violations)
        )
    return {
        "schema": SCHEMA_ID,
        "scenario": {"name": scenario.name, "hash": scenario.hash},
        **part,
        "bounds": {
            "state_box": _arr(scenario.state_box),
            "t_range": list(t_range),
            "lipschitz": lipschitz,
        },  # fmt: skip
        "delays": delays,
        "fou": {
            "ok": fou.ok,
            "violations": [
                {"name": v.name, "reason": v.reason, "worst": _num(v.worst), "at": _num(v.at)}
                for v in fou.violations
            ],
        },
        "matignon": matig,
        "conditions": conditions,
        "ideal_gains": ideal,
        "synthesis": synth,
        "verdict": {"ok": not failures, "failures": failures, "warnings": warnings},
    }


def _range(r) -> dict:
    return {
        "lower": _num(r.lower), "upper": _num(r.upper),
        "sampled_lower": _num(r.sampled_lower), "sampled_upper": _num(r.sampled_upper),
        "rigorous": r.rigorous, "method": r.method, "expression": r.expression,
    }  # fmt: skip


# ----------------------------------------------------------------------------- edge lists
def read_edges_csv(path: str | Path) -> list[tuple[str, str, float]]:
    """Read ``source,target,weight`` rows; errors name the file and line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(p), f"cannot read the edge list: {exc}") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip() for c in rows[0]] != ["source", "target", "weight"]:
        got = ",".join(rows[0]) if rows else "an empty file"
        raise ScenarioError(f"{p.name} line 1", f"expected header source,target,weight, got {got}")
    edges = []
    for k, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{p.name} line {k}"
        if len(row) != 3:
            raise ScenarioError(where, f"expected 3 fields source,target,weight, got {len(row)}")
        src, tgt, w = (c.strip() for c in row)
        try:
            weight = float(w)
        except ValueError:
            raise ScenarioError(where, f"expected a numeric weight, got {w!r}") from None
        if not math.isfinite(weight) or weight <= 0:
            raise ScenarioError(where, f"expected a positive finite weight, got {w}")
        if not src or not tgt:
            raise ScenarioError(where, "expected non-empty node names")
        edges.append((src, tgt, weight))
    return edges


def _natural_key(name: str) -> list:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def run_topology(edges_csv: str | Path, leaders: str | Sequence[str], *, sdp: bool = True) -> dict:
    """Topology (Lemma 6, Assumption 1) and Lyapunov certificate of an edge list."""
    edges = read_edges_csv(edges_csv)
    lead = [x.strip() for x in leaders.split(",")] if isinstance(leaders, str) else list(leaders)
    if not lead or any(not x for x in lead):
        raise ScenarioError("--leaders", f"expected comma-separated names, got {leaders!r}")
    nodes: list[str] = []
    for s, tg, _ in edges:
        for x in (s, tg):
            if x not in nodes:
                nodes.append(x)
    for x in lead:
        if x not in nodes:
            raise ScenarioError("--leaders", f"leader {x!r} appears in no edge of {edges_csv}")
    # CSV has no node list: order followers naturally (F2 before F10), leaders as given
    followers = sorted((x for x in nodes if x not in lead), key=_natural_key)
    part = _topology_part(followers + lead, lead, edges, sdp=sdp)
    part.pop("_analysis")
    failures = _topology_failures(part)
    warn = [part["topology"]["warning"]] if part["topology"]["warning"] else []
    return {
        "schema": SCHEMA_ID,
        **part,
        "verdict": {"ok": not failures, "failures": failures, "warnings": warn},
    }


# ----------------------------------------------------------------------------- text output
def _fmt(x) -> str:
    if isinstance(x, str) or x is None:
        return str(x)
    return f"{x:.4g}"


def format_topology(result: dict) -> str:
    """Human-readable topology and Lyapunov section."""
    topo, lyap = result["topology"], result["lyapunov"]
    lines = [
        f"Topology: {len(topo['followers'])} followers, {len(topo['leaders'])} leaders "
        f"({', '.join(topo['leaders'])})",
    ]
    if topo["unreachable"]:
        lines.append(
            f"  Assumption 1 FAILS: unreachable followers {', '.join(topo['unreachable'])}"
        )
    else:
        lines.append("  Assumption 1 holds: every follower is reached from a leader")
        lines.append(
            f"  Omega_M = {_fmt(topo['omega_max'])}, min Re eig(Omega1) = "
            f"{_fmt(topo['min_real_eig'])}, cond(Omega1) = {_fmt(topo['condition_number'])}"
        )
        lines.append(
            f"  hull weights xi = -Omega1^-1 Omega2: deviation from stochastic "
            f"{_fmt(topo['hull_deviation'])} ({'ok' if topo['hull_ok'] else 'FAIL'})"
        )
    if topo["warning"]:
        lines.append(f"  warning: {topo['warning']}")
    if lyap["P"] is not None:
        lines.append(
            f"Lyapunov P (P Omega1 + Omega1^T P = I): residual {_fmt(lyap['residual'])}, "
            f"lambda(P) in [{_fmt(lyap['lambda_min'])}, {_fmt(lyap['lambda_max'])}], "
            f"{'certified' if lyap['ok'] else 'NOT certified'}"
        )
        if len(lyap["P"]) <= 8:
            for row in lyap["P"]:
                lines.append("    " + " ".join(f"{v:8.4f}" for v in row))
    for reason in lyap.get("reasons", []):
        lines.append(f"  {reason}")
    sdp = lyap.get("sdp", {})
    if sdp.get("skipped"):
        lines.append("  SDP cross-check skipped: " + "; ".join(sdp.get("reasons", [])))
    elif sdp:
        lines.append(
            f"  SDP cross-check ({sdp.get('solver')}): relative agreement "
            f"{_fmt(sdp.get('agreement'))}, {'ok' if sdp.get('ok') else 'FAIL'}"
        )
    return "\n".join(lines)


def format_check(result: dict) -> str:
    """Human-readable report of :func:`run_check`."""
    out = [f"fodesign check: scenario {result['scenario']['name']}", format_topology(result)]
    out.append("Lipschitz bounds on the state box (rigorous upper / sampled lower):")
    for name, funcs in result["bounds"]["lipschitz"].items():
        parts = []
        for key, label in (("g_delayed", "rho1"), ("g_distributed", "rho2")):
            b = funcs[key]
            parts.append(f"{label} <= {_fmt(b['upper'])} (>= {_fmt(b['lower'])})")
        out.append(f"  {name}: " + ", ".join(parts))
    out.append("Delays (d_bar = sup d', tau_bar = max(sup tau, sup tau')):")
    for name, d in result["delays"].items():
        kinds = ", ".join(f"{v['kind']} [{v['severity']}]" for v in d["violations"]) or "none"
        out.append(
            f"  {name}: d in [{_fmt(d['delay']['lower'])}, {_fmt(d['delay']['upper'])}], "
            f"d_bar {_fmt(d['d_bar'])}; tau in [{_fmt(d['window']['lower'])}, "
            f"{_fmt(d['window']['upper'])}], tau_bar {_fmt(d['tau_bar'])}; violations: {kinds}"
        )
    out.append("Conditions (19) and ideal gains (18):")
    for name, c in result["conditions"].items():
        margins = ", ".join(f"{it['name']} {_fmt(it['margin'])}" for it in c["items"])
        g = result["ideal_gains"][name]
        s = result["synthesis"][name]
        out.append(
            f"  {name}: {'hold' if c['ok'] else 'FAIL'} (margins {margins}); "
            f"beta = {_fmt(g['beta'])}, mu = {_fmt(g['mu'])}; minimal beta+mu = {_fmt(s['total'])}"
        )
    out.append(f"FOU (lower <= upper membership): {'valid' if result['fou']['ok'] else 'INVALID'}")
    unstable = [k for k, m in result["matignon"].items() if not m["stable"]]
    if unstable:
        m = result["matignon"][unstable[0]]
        out.append(
            f"Matignon (info): open-loop A unstable for {', '.join(unstable)} "
            f"(margin {_fmt(m['min_margin_deg'])} deg)"
        )
    v = result["verdict"]
    out.append(f"Verdict: {'ALL CONDITIONS HOLD' if v['ok'] else 'FAIL'}")
    for f in v["failures"]:
        out.append(f"  fail: {f}")
    for w in v["warnings"]:
        out.append(f"  warning: {w}")
    return "\n".join(out)
