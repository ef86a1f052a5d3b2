"""The report as Markdown (figures linked from ``figures/``, equations as LaTeX blocks)."""

from __future__ import annotations

import json

from fodesign.report.fmt import num, paper_value, rst_code, seconds, verdict_counts, with_unit
from fodesign.report.tables import TABLE3_COLUMNS


def _cell(x) -> str:
    return str(x).replace("|", "\\|").replace("\n", " ")


def _table(head: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(_cell(h) for h in head) + " |",
           "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _figs(report, section: str) -> list[str]:
    return [f"![{f.title}](figures/{f.stem}.png)\n\n*{f.title}.* {f.caption}\n"
            for f in report.figures if f.section == section]


def render_markdown(report) -> str:
    """The whole report as a Markdown document (string)."""
    m = report.metrics
    subj, comp = report.subject, report.companion
    L: list[str] = [f"# fodesign verification report — {subj.name}\n", f"{subj.description}\n"]
    counts = verdict_counts(m["claims"])
    L.append("**Verdicts** (" + subj.name + "): "
             + ", ".join(f"{n} {v}" for v, n in counts.items()) + "\n")
    if comp is not None:
        rc = verdict_counts(m["claims"], key="repaired")
        L.append(f"**Verdicts** ({comp.name}): " + ", ".join(f"{n} {v}" for v, n in rc.items())
                 + "\n")
    blown = [r for r in m["runs"] if r["scenario"] == subj.name and r["controller"] == "proposed"
             and not r["completed"]]  # fmt: skip
    if blown:
        msg = blown[0]["blowup"]["message"]
        txt = f"> **The faithful `{subj.name}` scenario blows up:** {msg}."
        if comp is not None:
            txt += (f" Every simulation is therefore also run on `{comp.name}` (the fewest "
                    "changes that make the example well posed; see *Repaired scenario* below), "
                    "and every scenario-dependent claim is measured on both.")
        L.append(txt + "\n")
    if m["options"]["quick"]:
        L.append("> Quick mode: short horizons, few agents; not the full report's numbers.\n")

    # claims
    L.append("## Claims of the paper\n")
    L.append("Verdicts: **holds** (supported), **refuted** (a certified bound or a witness "
             "contradicts it), **not reproduced** (blow-up, or our value is worse; simulation "
             "numbers depend on choices the paper leaves open, so never *refuted*), **not "
             "checkable**. Performance numbers: *holds* iff ours ≤ paper × 1.1.\n")
    head = ["id", "claim", "paper", f"measured ({subj.name})", "verdict"]
    if comp is not None:
        head += [f"measured ({comp.name})", "verdict"]
    head.append("evidence")
    rows = []
    for c in m["claims"]:
        pv = paper_value(c["paper"], c["unit"])
        row = [f"`{c['id']}`", f"{c['claim']} (§{c['section']})", pv,
               with_unit(c["measured"], c["unit"]), f"**{c['verdict']}**"]
        ev = f"{subj.name}: {c['evidence']}"
        if comp is not None:
            rep = c.get("repaired")
            if rep is None:
                row += ["same", "—"]
            else:
                row += [with_unit(rep["measured"], c["unit"]), f"**{rep['verdict']}**"]
                ev += f" — {comp.name}: {rep['evidence']}"
        row.append(ev)
        rows.append(row)
    L.append(_table(head, rows))

    # scenario
    L.append("## Scenario\n")
    for name, facts in report.facts.items():
        L.append(f"### {name}\n")
        L.append(_table(["", ""], [[k, v] for k, v in facts]))

    # check
    L.append("## Certificates and assumption audit\n")
    for name, c in report.checks.items():
        v = c["verdict"]
        L.append(f"### {name}: {'all conditions hold' if v['ok'] else 'conditions fail'}\n")
        lyap, topo = c["lyapunov"], c["topology"]
        L.append(f"- Assumption 1: {'holds' if not topo['unreachable'] else 'fails'}; "
                 f"Omega_M = {num(topo['omega_max'])}; hull-weight deviation "
                 f"{num(topo['hull_deviation'])}\n"
                 f"- Lyapunov P: {'certified' if lyap['ok'] else 'NOT certified'}, residual "
                 f"{num(lyap.get('residual'))}; SDP agreement "
                 f"{num((lyap.get('sdp') or {}).get('agreement'))}\n"
                 f"- FOU: {'valid' if c['fou']['ok'] else 'invalid'}\n")  # fmt: skip
        rows = []
        for f, d in c["bounds"]["lipschitz"].items():
            rows.append([f, num(d["g_delayed"]["upper"]), num(d["g_delayed"]["lower"]),
                         num(d["g_distributed"]["upper"]), num(d["g_distributed"]["lower"])])
        L.append(_table(["follower", "rho1 upper", "rho1 lower", "rho2 upper", "rho2 lower"],
                        rows))
        rows = []
        for f, d in c["delays"].items():
            rows.append([f, d["delay"]["expression"], num(d["d_bar"]),
                         d["window"]["expression"], num(d["tau_bar"]),
                         ", ".join(x["kind"] for x in d["violations"]) or "none"])
        L.append(_table(["follower", "d(t)", "d_bar", "tau(t)", "tau_bar", "violations"], rows))
        rows = [[f, "hold" if cc["ok"] else "fail",
                 ", ".join(f"{it['name']} {num(it['margin'])}" for it in cc["items"]),
                 num(c["ideal_gains"][f]["beta"]), num(c["ideal_gains"][f]["mu"])]
                for f, cc in c["conditions"].items()]  # fmt: skip
        L.append(_table(["follower", "(19)", "margins", "beta* (18)", "mu* (18)"], rows))
        if v["failures"]:
            L.append("Failures:\n\n" + "".join(f"- {x}\n" for x in v["failures"]))
        if v["warnings"]:
            L.append(f"\n{len(v['warnings'])} warnings:\n\n"
                     + "".join(f"- {x}\n" for x in v["warnings"]))

    # simulations
    L.append("## Simulations\n")
    for name in report.checks:
        L.append(f"### {name}\n")
        rows = []
        for r in m["runs"]:
            if r["scenario"] != name:
                continue
            mm = r["metrics"] or {}
            rows.append([r["controller"], "with" if r["faults"] else "without",
                         f"{r['t_end']:g} s, h = {r['step']:g}",
                         "completed" if r["completed"] else r["blowup"]["message"],
                         num(mm.get("final_error")), seconds(r["wall_time"])])
        L.append(_table(["controller", "faults", "run", "status", "final max dist",
                         "solver time"], rows))
        L += _figs(report, name)

    # table 3
    L.append("## Proposed vs PID vs type-1 (Table 3)\n")
    L.append("Each cell: ours (paper). The paper's row for the proposed method with faults uses "
             "the section 5.2 faulty numbers and Table 3's rejection time.\n")
    for name, rows in report.comparison.items():
        L.append(f"### {name}\n")
        out = []
        for r in rows:
            cells = [r["controller"], "with" if r["faults"] else "without"]
            for key, _, _ in TABLE3_COLUMNS:
                ours = num(r[key]["ours"]) if r["completed"] else (
                    r["blowup"] if key == "rmse" else "—")
                cells.append(f"{ours} ({num(r[key]['paper'])})")
            out.append(cells)
        L.append(_table(["controller", "faults"] + [h + (f" [{u}]" if u else "")
                                                    for _, h, u in TABLE3_COLUMNS], out))

    # definitions
    L.append("## Metric definitions\n")
    rows = [[d["name"], "“" + rst_code(d["definition"], "`", "`") + "”", f"`{d['function']}`",
             d["applied"]] for d in report.definitions]  # fmt: skip
    L.append(_table(["metric", "definition (quoted)", "function", "as applied"], rows))

    # leaders
    L.append("## Are the leaders chaotic?\n")
    L.append("Pairs of leader trajectories δ₀ apart, Caputo solver, finite-time exponent = slope "
             "of ln|δ(t)| in the linear regime, no renormalisation (memory); positive control at "
             "order 1 (classical Lorenz ≈ 0.906/s).\n")
    for name, ch in m["chaos"].items():
        rows = []
        for res in ch.values():
            for k, s in enumerate(res["starts"]):
                rows.append([f"{res['alpha']:g}", f"{s['leader']} #{k + 1}", num(s["initial"]),
                             num(s["exponent"]), num(s["ratio"]), num(s["final"]),
                             "yes" if s["equilibrium"] else "no", num(s["matignon_margin_deg"])])
        L.append(f"### {name}\n")
        L.append(_table(["order", "start", "v(0)", "exponent [1/s]", "|δ(T)|/δ₀", "v(T)",
                         "equilibrium", "Matignon margin [°]"], rows))
    L += _figs(report, "leaders")

    # runtime
    sw, pu = m["scaling"], m["per_update"]
    L.append("## Computational cost\n")
    L.append(f"Runtime sweep on copies of `{sw['base']}`, {sw['t_end']:g} s horizon: "
             f"{num(sw['fit']['slope'] * 1e3)} ms per follower + {num(sw['fit']['intercept'])} s, "
             f"R² = {sw['fit']['r2']:.4f}, log-log exponent {num(sw['fit']['exponent'])}.\n")
    L.append(_table(["followers", "agents", "solver wall time", "build"],
                    [[q, a, seconds(w), seconds(b)] for q, a, w, b in
                     zip(sw["followers"], sw["agents"], sw["wall_time"], sw["build_time"],
                         strict=True)]))  # fmt: skip
    L.append(f"Time per controller update ({pu['how']}): {seconds(pu['per_update'])} for all "
             f"{len(pu['per_follower'])} followers.\n")
    L += _figs(report, "runtime")

    if report.changes:
        L.append("## The repaired scenario: what changed and why\n")
        rows = [["<br>".join(f"`{v['key']}`: {json.dumps(v['paper'])} → "
                             f"{json.dumps(v['repaired'])}" for v in ch["values"]), ch["text"]]
                for ch in report.changes]  # fmt: skip
        L.append(_table(["key: paper → repaired", "what and why"], rows))

    L.append("## Model equations\n")
    for name, eqs in report.equations.items():
        L.append(f"### {name}\n")
        for label, tex in eqs:
            L.append(f"**{label}**\n\n```latex\n{tex}\n```\n")

    r = m["reproducibility"]
    L.append("## Reproducibility\n")
    L.append(_table(["", ""], [
        ["command", f"`{r['command']}`"], ["scenario hash", f"`{r['scenario_hash']}`"],
        ["companion hash", f"`{r.get('companion_hash')}`"],
        ["versions", ", ".join(f"{k} {v}" for k, v in r["versions"].items())],
        ["machine", ", ".join(f"{k} {v}" for k, v in r["machine"].items())],
        ["started (UTC)", r["started"]], ["wall time", seconds(r["wall_time"])],
    ]))  # fmt: skip
    return "\n".join(L)
