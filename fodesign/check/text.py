"""Human-readable text of check and topology results (what ``fodesign check`` prints)."""

from __future__ import annotations

import math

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


def _topology_lines(part: TopologyPart) -> list[str]:
    topo, an, ly = part.topology, part.analysis, part.lyapunov
    lines = [f"Topology: {len(topo.followers)} followers, {len(topo.leaders)} leaders "
             f"({', '.join(topo.leaders)})"]  # fmt: skip
    if an.unreachable:
        lines.append(f"  Assumption 1 FAILS: unreachable followers {', '.join(an.unreachable)}")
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


def _verdict_lines(v: Verdict, ideal_max: float = 0.0) -> list[str]:
    if not v.ok:
        head = "FAIL"
    elif ideal_max > ACTUATOR_LIMIT:  # never "all hold" beside gains no actuator gives
        head = (f"conditions hold, but the ideal gains (18) reach {_fmt(ideal_max)}, beyond "
                f"any actuator (> {ACTUATOR_LIMIT:g})")  # fmt: skip
    else:
        head = "ALL CONDITIONS HOLD"
    out = [f"Verdict: {head}"]
    out += [f"  fail: {f}" for f in v.failures]
    if v.not_computable:
        reasons = sorted({n.reason for n in v.not_computable})
        for r in reasons:
            items = ", ".join(n.item for n in v.not_computable if n.reason == r)
            out.append(f"  not computable ({r}): {items}")
    out += [f"  warning: {w}" for w in v.warnings]
    return out


def format_topology(result: TopologyResult | CheckResult) -> str:
    """Human-readable topology and Lyapunov section (with the verdict for a topology result)."""
    lines = _topology_lines(result.part) + _switching_lines(result.switching)
    if isinstance(result, TopologyResult):
        lines += _verdict_lines(result.verdict)
    return "\n".join(lines)


def format_check(result: CheckResult) -> str:
    """Human-readable report of :func:`fodesign.check.run_check`."""
    out = [
        f"fodesign check: scenario {result.scenario_name}",
        *_topology_lines(result.part),
        *_switching_lines(result.switching),
    ]
    out.append("Lipschitz bounds on the state box (rigorous upper / sampled lower):")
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
    out += _fo_lines(result.followers)
    out += _verdict_lines(result.verdict, _ideal_gain_max(result))
    return "\n".join(out)
