"""Human-readable text of check and topology results (what ``fodesign check`` prints).

A network of more than :data:`MAX_LISTED` followers is summarised as its plots are (issue 25,
class 10: a 1000-follower check printed 6614 lines): one line per condition with counts,
quantiles and the worst few followers by name, and repeated verdict lines folded into the
first of their kind. ``--json`` (:func:`fodesign.check.to_json`) keeps every follower.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np

from fodesign.check.result import (
    ACTUATOR_LIMIT,
    CheckResult,
    TopologyPart,
    TopologyResult,
    Verdict,
)


def _fmt(x) -> str:
    if x is None:
        return "None"
    if isinstance(x, str):
        return x
    x = float(x)
    if not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return f"{x:.4g}"


#: Above this many followers, the per-follower sections are aggregated.
MAX_LISTED = 12
#: Followers named by an aggregate line (the worst first).
WORST = 3


def _names(names: Sequence[str], k: int = WORST) -> str:
    """``F1, F2, F3 (+27 more)``."""
    more = f" (+{len(names) - k} more)" if len(names) > k else ""
    return ", ".join(names[:k]) + more


def _spread(rows: Sequence[tuple[str, float]], label: str, *, worst: str = "largest") -> str:
    """``label: min a, median b, max c; largest F3 c, F9 b', ...`` over ``(name, value)``.

    Non-finite values count as the worst end (an unbounded rho is worse than any finite one)
    and are said apart, so the quantiles are of finite numbers only.
    """
    finite = [(n, float(v)) for n, v in rows if v is not None and math.isfinite(float(v))]
    other = [(n, v) for n, v in rows if v is None or not math.isfinite(float(v))]
    head = f"  {label}: "
    if finite:
        vals = np.sort([v for _, v in finite])
        head += (f"min {_fmt(vals[0])}, median {_fmt(float(np.median(vals)))}, max "
                 f"{_fmt(vals[-1])}")  # fmt: skip
    if other:
        head += f"{'; ' if finite else ''}{len(other)} not finite ({_names([n for n, _ in other])})"
    order = sorted(finite, key=lambda nv: nv[1], reverse=worst == "largest")
    shown = [(n, v) for n, v in other] + order
    if len(rows) > 1:
        head += f"; {worst} " + ", ".join(f"{n} {_fmt(v)}" for n, v in shown[:WORST])
    return head


def _counted(groups: dict[str, list[str]], total: int) -> str:
    """``hold for 28 of 30; FAIL for 2 (F3, F8)``: every group with its count and names."""
    parts = []
    for label, names in groups.items():
        if names:
            parts.append(f"{label} for {len(names)}" + ("" if len(names) == total else
                         f" ({_names(names)})"))  # fmt: skip
    return "; ".join(parts) + f" (of {total} followers)"


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?", re.IGNORECASE)


def _folded(prefix: str, messages: Sequence[str], names: Sequence[str]) -> list[str]:
    """Verdict lines, each kind once: messages equal but for follower names and numbers are
    shown by their first, with how many more there are and whose."""
    if not messages:
        return []
    who = re.compile(r"\b(" + "|".join(re.escape(n) for n in
                     sorted(names, key=len, reverse=True)) + r")\b")  # fmt: skip
    groups: dict[str, list[tuple[str, list[str]]]] = {}
    for m in messages:
        key = _NUMBER.sub("#", who.sub("<agent>", m))
        groups.setdefault(key, []).append((m, who.findall(m)))
    out = []
    for items in groups.values():
        first, _ = items[0]
        if len(first) > 240:  # one message may list every follower (Assumption 1)
            first = first[:200] + f"... ({len(first)} characters; --json has it whole)"
        line = f"  {prefix}: {first}"
        if len(items) > 1:
            others = [n for _, found in items[1:] for n in found[:1]]
            line += f" (and {len(items) - 1} more like it" + (
                f": {_names(others)})" if others else ")"
            )
        out.append(line)
    return out


def _topology_lines(part: TopologyPart) -> list[str]:
    topo, an, ly = part.topology, part.analysis, part.lyapunov
    lines = [f"Topology: {len(topo.followers)} followers, {len(topo.leaders)} leaders "
             f"({', '.join(topo.leaders)})"]  # fmt: skip
    if an.unreachable:
        listed = (", ".join(an.unreachable) if len(an.unreachable) <= MAX_LISTED else
                  f"{len(an.unreachable)}: {_names(list(an.unreachable))}")  # fmt: skip
        lines.append(f"  Assumption 1 FAILS: unreachable followers {listed}")
    else:
        lines.append("  Assumption 1 holds: every follower is reached from a leader")
        lines.append(
            f"  Omega_M = {_fmt(an.omega_max)}, min Re eig(Omega1) = "
            f"{_fmt(an.min_real_eig)}, cond(Omega1) = {_fmt(an.condition_number)}"
        )
        lines.append(
            f"  hull weights xi = -Omega1^-1 Omega2: deviation from stochastic "
            f"{_fmt(an.hull_deviation)} ({'ok' if an.hull_ok else 'FAIL'})"
        )
    if an.warning:
        lines.append(f"  warning: {an.warning}")
    c = ly.certificate
    if c is not None:
        lines.append(
            f"Lyapunov P (P Omega1 + Omega1^T P = I): residual {_fmt(c.residual)}, "
            f"lambda(P) in [{_fmt(c.lambda_min)}, {_fmt(c.lambda_max)}], "
            f"{'certified' if c.ok else 'NOT certified'}"
        )
        if len(c.P) <= 8:
            lines += ["    " + " ".join(f"{v:8.4f}" for v in row) for row in c.P]
    lines += [f"  {reason}" for reason in ly.reasons]
    if ly.sdp is None:
        lines.append(f"  SDP cross-check skipped: {ly.sdp_skip_reason}")
    elif ly.sdp.skipped:
        lines.append("  SDP cross-check skipped: " + "; ".join(ly.sdp.reasons))
    else:
        lines.append(
            f"  SDP cross-check ({ly.sdp.solver}): relative agreement "
            f"{_fmt(ly.sdp.agreement)}, {'ok' if ly.sdp.ok else 'FAIL'}"
        )
    return lines


def _switching_lines(sw) -> list[str]:
    """The modes, their common P (with per-mode margins) or the conflict and dwell fallback."""
    if sw is None:
        return []
    rule = sw.switching
    how = ""
    if rule is not None:
        seed = f", seed {rule.seed}" if rule.sequence == "random" else ""
        how = f", switching every {_fmt(rule.dwell)} s ({rule.sequence}{seed})"
    lines = [f"Switching topology: {len(sw.modes)} modes{how}"]
    for m in sw.modes:
        an = m.analysis
        state = (f"unreachable {', '.join(an.unreachable)}" if an.unreachable else
                 f"Omega_M {_fmt(an.omega_max)}, min Re eig(Omega1) "
                 f"{_fmt(an.min_real_eig)}")  # fmt: skip
        lines.append(f"  mode {m.name}: {len(m.topology.edges)} edges, {state}")
    c = sw.common
    if c is None:
        lines.append(f"  common Lyapunov P: not attempted ({sw.skip_reason})")
        return lines
    margins = ", ".join(f"{n} {_fmt(v)}" for n, v in zip(c.names, c.mode_margins, strict=False))
    if c.ok:
        lines.append(f"  common Lyapunov P certified (tr P = Q, lambda_min(P) "
                     f"{_fmt(c.lambda_min_P)}); lambda_min(P Omega1 + Omega1^T P) per mode: "
                     f"{margins}")  # fmt: skip
        if c.P is not None and len(c.P) <= 8:
            lines += ["    " + " ".join(f"{v:8.4f}" for v in row) for row in c.P]
    else:
        who = ", ".join(c.conflicting) or "-"
        lines.append(f"  NO common Lyapunov P (feasible={c.feasible}); conflicting modes: {who}")
        dt = c.dwell_time
        if dt is not None:
            lines.append(f"  dwell-time fallback: switch no faster than tau_d > "
                         f"{_fmt(dt.tau)} s (mu {_fmt(dt.mu)}, rate {_fmt(dt.rate)}; "
                         f"order {dt.order:g} only)")  # fmt: skip
    lines += [f"  {r}" for r in c.reasons]
    return lines


def _fo_lines(followers) -> list[str]:
    """Sector LMI beside Matignon, and the synthesised K with its sector margin."""
    rows = [f for f in followers if f.fo is not None]
    if not rows:
        return []
    out = ["Fractional-order LMI (sector |arg lambda| > alpha pi/2) and state feedback (B = I):"]
    for f in rows:
        st, fb = f.fo.stability, f.fo.feedback
        verdict = {True: "stable", False: "unstable", None: "undecided"}[st.stable]
        how = " by pole placement" if getattr(fb, "method", "lmi") == "place_poles" else ""
        gain = (f"K found{how}, |K| = {_fmt(fb.gain_norm)}, sector margin "
                f"{_fmt(math.degrees(fb.margin))} deg" if fb.ok else
                f"no K ({'; '.join(fb.reasons) or fb.feasible})")  # fmt: skip
        out.append(f"  {f.name}: A {verdict} by LMI (Matignon: "
                   f"{'stable' if f.matignon.stable else 'unstable'}, "
                   f"{'agree' if st.agrees else 'DISAGREE'}); {gain}")  # fmt: skip
    return out


def _ideal_gain_max(result: CheckResult) -> float:
    gains = [g for f in result.followers if f.conditions is not None
             for g in (f.conditions.beta, f.conditions.mu)]  # fmt: skip
    return max(gains, default=0.0)


def _verdict_lines(v: Verdict, ideal_max: float = 0.0, fold: Sequence[str] = ()) -> list[str]:
    """The verdict; with ``fold`` (the follower names of a large network), lines that differ
    only in a follower's name and numbers are shown once with a count (:func:`_folded`)."""
    if not v.ok:
        head = "FAIL"
    elif ideal_max > ACTUATOR_LIMIT:  # never "all hold" beside gains no actuator gives
        head = (f"conditions hold, but the ideal gains (18) reach {_fmt(ideal_max)}, beyond "
                f"any actuator (> {ACTUATOR_LIMIT:g})")  # fmt: skip
    else:
        head = "ALL CONDITIONS HOLD"
    out = [f"Verdict: {head}"]
    reasons = sorted({n.reason for n in v.not_computable})
    missing = [(r, [n.item for n in v.not_computable if n.reason == r]) for r in reasons]
    if fold:
        out += _folded("fail", v.failures, fold)
        for r, items in missing:
            out += _folded(f"not computable ({r})", items, fold)
        return out + _folded("warning", v.warnings, fold)
    out += [f"  fail: {f}" for f in v.failures]
    out += [f"  not computable ({r}): {', '.join(items)}" for r, items in missing]
    out += [f"  warning: {w}" for w in v.warnings]
    return out


def format_topology(result: TopologyResult | CheckResult) -> str:
    """Human-readable topology and Lyapunov section (with the verdict for a topology result)."""
    lines = _topology_lines(result.part) + _switching_lines(result.switching)
    if isinstance(result, TopologyResult):
        lines += _verdict_lines(result.verdict)
    return "\n".join(lines)


def _follower_sections(result: CheckResult) -> list[str]:
    """One line per follower in each section (a network of at most MAX_LISTED followers)."""
    out = ["Lipschitz bounds on the state box (rigorous upper / sampled lower):"]
    for f in result.followers:
        out.append(
            f"  {f.name}: rho1 <= {_fmt(f.rho1.upper)} (>= {_fmt(f.rho1.lower)}), "
            f"rho2 <= {_fmt(f.rho2.upper)} (>= {_fmt(f.rho2.lower)})"
        )
    out.append("Delays (d_bar = sup d', tau_bar = max(sup tau, sup tau')):")
    for f in result.followers:
        d = f.delays
        kinds = ", ".join(f"{v.kind} [{v.severity}]" for v in d.violations) or "none"
        out.append(
            f"  {f.name}: d in [{_fmt(d.delay.lower)}, {_fmt(d.delay.upper)}], "
            f"d_bar {_fmt(d.d_bar)}; tau in [{_fmt(d.window.lower)}, "
            f"{_fmt(d.window.upper)}], tau_bar {_fmt(d.tau_bar)}; violations: {kinds}"
        )
    out.append("Conditions (19) and ideal gains (18):")
    for f in result.followers:
        c, s = f.conditions, f.synthesis
        if c is None or s is None:
            out.append(f"  {f.name}: not computable ({f.not_computable})")
            continue
        margins = ", ".join(f"{it.name} {_fmt(it.margin)}" for it in c.conditions)
        out.append(
            f"  {f.name}: {'hold' if c.ok else 'FAIL'} (margins {margins}); "
            f"beta = {_fmt(c.beta)}, mu = {_fmt(c.mu)}; minimal beta+mu = {_fmt(s.total)}"
        )
    out.append(f"FOU (lower <= upper membership): {'valid' if result.fou.ok else 'INVALID'}")
    unstable = [f for f in result.followers if not f.matignon.stable]
    if unstable:
        out.append(
            f"Matignon (info): open-loop A unstable for "
            f"{', '.join(f.name for f in unstable)} "
            f"(margin {_fmt(math.degrees(unstable[0].matignon.min_margin))} deg)"
        )
    return out + _fo_lines(result.followers)


def _aggregate_sections(result: CheckResult) -> list[str]:
    """The same sections as one line per quantity: counts, quantiles and the worst followers
    by name (the plots of a large network aggregate alike)."""
    fs = result.followers
    n = len(fs)
    out = [f"Lipschitz bounds on the state box (rigorous upper) over {n} followers "
           "(--json lists each):",  # fmt: skip
           _spread([(f.name, f.rho1.upper) for f in fs], "rho1"),
           _spread([(f.name, f.rho2.upper) for f in fs], "rho2")]  # fmt: skip
    out.append("Delays (d_bar = sup d', tau_bar = max(sup tau, sup tau')):")
    out.append(_spread([(f.name, f.delays.d_bar) for f in fs], "d_bar"))
    out.append(_spread([(f.name, f.delays.tau_bar) for f in fs], "tau_bar"))
    kinds: dict[str, list[str]] = {}
    for f in fs:
        for v in f.delays.violations:
            kinds.setdefault(f"{v.kind} [{v.severity}]", []).append(f.name)
    clean = [f.name for f in fs if not f.delays.violations]
    out.append("  violations: " + _counted({"none": clean, **kinds}, n))
    out.append("Conditions (19) and ideal gains (18):")
    ok = [f for f in fs if f.conditions is not None and f.synthesis is not None]
    groups = {"hold": [f.name for f in ok if f.conditions.ok],
              "FAIL": [f.name for f in ok if not f.conditions.ok]}  # fmt: skip
    for f in fs:
        if f not in ok:
            groups.setdefault(f"not computable ({f.not_computable})", []).append(f.name)
    out.append("  " + _counted(groups, n))
    if ok:
        for k, it in enumerate(ok[0].conditions.conditions):
            rows = [(f.name, f.conditions.conditions[k].margin) for f in ok
                    if len(f.conditions.conditions) > k]  # fmt: skip
            out.append(_spread(rows, f"margin {it.name}", worst="smallest"))
        out.append(_spread([(f.name, f.conditions.beta) for f in ok], "beta"))
        out.append(_spread([(f.name, f.conditions.mu) for f in ok], "mu"))
        out.append(_spread([(f.name, f.synthesis.total) for f in ok], "minimal beta+mu"))
    out.append(f"FOU (lower <= upper membership): {'valid' if result.fou.ok else 'INVALID'}")
    unstable = [f for f in fs if not f.matignon.stable]
    if unstable:
        worst = min(unstable, key=lambda f: f.matignon.min_margin)
        margin = _fmt(math.degrees(worst.matignon.min_margin))
        out.append(f"Matignon (info): open-loop A unstable for {len(unstable)} of {n} followers "
                   f"({_names([f.name for f in unstable])}; smallest margin {margin} deg, "
                   f"{worst.name})")  # fmt: skip
    fo = [f for f in fs if f.fo is not None]
    if fo:
        out.append("Fractional-order LMI (sector |arg lambda| > alpha pi/2) and state feedback "
                   "(B = I):")  # fmt: skip
        word = {True: "stable", False: "unstable", None: "undecided"}
        verdicts: dict[str, list[str]] = {}
        for f in fo:
            verdicts.setdefault(f"A {word[f.fo.stability.stable]} by LMI", []).append(f.name)
        verdicts["LMI and Matignon DISAGREE"] = [f.name for f in fo if not f.fo.stability.agrees]
        out.append("  " + _counted(verdicts, len(fo)))
        found = [f for f in fo if f.fo.feedback.ok]
        placed = [f.name for f in found if getattr(f.fo.feedback, "method", "lmi") == "place_poles"]
        out.append("  " + _counted({"K found": [f.name for f in found],
                                    "K by pole placement": placed,
                                    "no K": [f.name for f in fo if not f.fo.feedback.ok]},
                                   len(fo)))  # fmt: skip
        if found:
            out.append(_spread([(f.name, f.fo.feedback.gain_norm) for f in found], "|K|"))
            out.append(_spread([(f.name, math.degrees(f.fo.feedback.margin)) for f in found],
                               "sector margin (deg)", worst="smallest"))  # fmt: skip
    return out


def format_check(result: CheckResult, max_listed: int = MAX_LISTED) -> str:
    """Human-readable report of :func:`fodesign.check.run_check`.

    Parameters
    ----------
    result
        What :func:`fodesign.check.run_check` returned.
    max_listed
        Up to this many followers, one line per follower in each section; above it, one line
        per quantity (counts, min / median / max, the worst :data:`WORST` by name) and the
        verdict's repeated lines folded. ``--json`` keeps every follower either way.
    """
    large = len(result.followers) > max_listed
    out = [
        f"fodesign check: scenario {result.scenario_name}",
        *_topology_lines(result.part),
        *_switching_lines(result.switching),
        *(_aggregate_sections(result) if large else _follower_sections(result)),
    ]
    fold = [f.name for f in result.followers] if large else ()
    out += _verdict_lines(result.verdict, _ideal_gain_max(result), fold)
    return "\n".join(out)
