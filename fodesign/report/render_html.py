"""The report as one self-contained HTML page (figures as base64 PNG, no external resources).

Every text is escaped; equations are shown as their LaTeX source in ``<pre>`` blocks (no
script, no CDN), so the file opens offline in any browser.
"""

from __future__ import annotations

import base64
import html
import json

from fodesign.report.fmt import (
    VERDICT_CLASS,
    num,
    paper_value,
    rst_code,
    seconds,
    verdict_counts,
    with_unit,
)
from fodesign.report.tables import TABLE3_COLUMNS

CSS = """
:root { --fg:#1f2328; --muted:#59636e; --line:#d1d9e0; --bg:#ffffff; --soft:#f6f8fa;
  --accent:#0b5cad; --holds:#1a7f37; --holds-bg:#dafbe1; --refuted:#b3261e;
  --refuted-bg:#ffebe9; --notrep:#8a5a00; --notrep-bg:#fff3c4; --notchk:#59636e;
  --notchk-bg:#eaeef2; }
* { box-sizing: border-box; }
body { margin:0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue",
  Arial, sans-serif; color:var(--fg); background:var(--bg); }
main { max-width: 1220px; margin: 0 auto; padding: 0 28px 64px; }
header.top { background: linear-gradient(120deg, #0b3d6e, #0b5cad); color:#fff;
  padding: 28px 0 22px; margin-bottom: 18px; }
header.top .inner { max-width:1220px; margin:0 auto; padding:0 28px; }
header.top h1 { margin:0 0 6px; font-size: 26px; font-weight:650; letter-spacing:.2px; }
header.top p { margin: 2px 0; color:#dbe8f6; font-size:14px; }
h2 { font-size: 21px; margin: 38px 0 10px; padding-bottom: 6px;
  border-bottom: 2px solid var(--line); }
h3 { font-size: 17px; margin: 24px 0 8px; }
p, li { max-width: 78em; }
a { color: var(--accent); text-decoration: none; } a:hover { text-decoration: underline; }
nav.toc { display:flex; flex-wrap:wrap; gap:6px 14px; font-size:14px; margin: 6px 0 4px; }
.cards { display:flex; flex-wrap:wrap; gap:12px; margin: 14px 0; }
.card { border:1px solid var(--line); border-radius:10px; padding:10px 16px; min-width:150px;
  background: var(--soft); }
.card .n { font-size: 26px; font-weight: 700; line-height:1.1; }
.card .l { font-size: 12.5px; color: var(--muted); text-transform: uppercase;
  letter-spacing:.4px; }
.card.holds .n { color: var(--holds); } .card.refuted .n { color: var(--refuted); }
.card.notrep .n { color: var(--notrep); } .card.notchk .n { color: var(--notchk); }
.callout { border-left: 5px solid #d4a72c; background:#fff8e1; padding: 10px 16px;
  border-radius: 6px; margin: 14px 0; }
.callout.bad { border-color: var(--refuted); background: var(--refuted-bg); }
.callout.good { border-color: var(--holds); background: var(--holds-bg); }
table { border-collapse: collapse; width:100%; margin: 8px 0 14px; font-size: 13.5px; }
th, td { border-bottom: 1px solid var(--line); padding: 6px 9px; text-align:left;
  vertical-align: top; }
th { background: var(--soft); font-weight: 600; position: sticky; top: 0; }
tbody tr:nth-child(even) td { background: #fbfcfd; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.ev { color: var(--muted); font-size: 12.5px; min-width: 20em; }
td.claim { min-width: 15em; max-width: 21em; }
.cid { display:block; font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
  font-size:12px; color: var(--accent); font-weight:600; }
table.claims td.ev { width: 42%; }
.pill { display:inline-block; padding: 1px 9px; border-radius: 999px; font-size: 12.5px;
  font-weight: 600; white-space: nowrap; }
.pill.holds { color: var(--holds); background: var(--holds-bg); }
.pill.refuted { color: var(--refuted); background: var(--refuted-bg); }
.pill.notrep { color: var(--notrep); background: var(--notrep-bg); }
.pill.notchk { color: var(--notchk); background: var(--notchk-bg); }
.paperval { color: var(--muted); font-size: 12px; display:block; }
.blow { color: var(--refuted); font-weight:600; }
figure { margin: 18px 0 26px; border:1px solid var(--line); border-radius:10px; padding: 12px;
  background:#fff; }
figure img { max-width: 100%; height: auto; display:block; margin: 0 auto; }
figcaption { color: var(--muted); font-size: 13px; margin-top: 6px; }
figcaption b { color: var(--fg); }
.grid2 { display:grid; grid-template-columns: 1fr 1fr; gap: 14px; }
@media (max-width: 980px) { .grid2 { grid-template-columns: 1fr; } }
pre { background: var(--soft); border:1px solid var(--line); border-radius:6px; padding:8px 10px;
  overflow-x:auto; font-size: 12px; line-height:1.4; margin: 4px 0 10px; white-space: pre-wrap;
  word-break: break-word; }
.eqlabel { font-weight:600; font-size: 13px; }
details { margin: 6px 0 12px; } summary { cursor: pointer; font-weight: 600; }
blockquote { margin: 0; padding: 0 0 0 10px; border-left: 3px solid var(--line);
  color: var(--fg); }
.muted { color: var(--muted); } .small { font-size: 12.5px; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; font-size: 12.5px;
  background: var(--soft); padding: 0 4px; border-radius: 4px; }
.ok { color: var(--holds); font-weight:600; } .fail { color: var(--refuted); font-weight:600; }
footer { margin-top: 40px; color: var(--muted); font-size: 12.5px; }
"""


def e(x) -> str:
    return html.escape(str(x), quote=True)


def pill(verdict: str | None) -> str:
    if not verdict:
        return "—"
    return f'<span class="pill {VERDICT_CLASS.get(verdict, "notchk")}">{e(verdict)}</span>'


def _table(head: list[str], rows: list[list[str]], num_cols: set[int] | None = None,
           cls: str = "", classes: dict[int, str] | None = None) -> str:
    """A table of pre-escaped cells; ``num_cols`` right-aligned, ``classes`` per column."""
    col = {k: "num" for k in (num_cols or set())} | (classes or {})

    def cell(tag: str, k: int, c: str) -> str:
        return f'<{tag} class="{col[k]}">{c}</{tag}>' if k in col else f"<{tag}>{c}</{tag}>"

    th = "".join(cell("th", k, h) for k, h in enumerate(head))
    body = "".join("<tr>" + "".join(cell("td", k, c) for k, c in enumerate(r)) + "</tr>"
                   for r in rows)  # fmt: skip
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def _img(fig) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    return (f'<figure id="fig-{e(fig.stem)}"><img alt="{e(fig.title)}" '
            f'src="data:image/png;base64,{data}"><figcaption><b>{e(fig.title)}.</b> '
            f"{e(fig.caption)}</figcaption></figure>")  # fmt: skip


def _measured(c_measured, unit: str) -> str:
    return e(with_unit(c_measured, unit))


# ----------------------------------------------------------------------------- sections
def _claims_section(report) -> str:
    m = report.metrics
    claims = m["claims"]
    comp = report.companion
    head = ["claim", "paper", f"measured ({e(report.subject.name)})", "verdict"]
    if comp is not None:
        head += [f"measured ({e(comp.name)})", "verdict"]
    head += ["evidence"]
    rows = []
    for c in claims:
        row = [f'<span class="cid" id="claim-{e(c["id"])}">{e(c["id"])}</span>'
               f'{e(c["claim"])} <span class="muted small">(§{e(c["section"])})</span>',
               e(paper_value(c["paper"], c["unit"])), _measured(c["measured"], c["unit"]),
               pill(c["verdict"])]  # fmt: skip
        ev = e(c["evidence"])
        if comp is not None:
            rep = c.get("repaired")
            ev = f'<b>{e(report.subject.name)}:</b> {ev}'
            if rep is None:
                row += ['<span class="muted">same</span>', '<span class="muted">—</span>']
            else:
                row += [_measured(rep["measured"], c["unit"]), pill(rep["verdict"])]
                if rep["evidence"] == c["evidence"]:
                    ev = ev.replace(f'<b>{e(report.subject.name)}:</b>',
                                    f'<b>{e(report.subject.name)}, {e(comp.name)}:</b>', 1)
                else:
                    ev += f'<br><b>{e(comp.name)}:</b> {e(rep["evidence"])}'
        ev += f'<br><span class="muted">rule: {e(c["rule"])}</span>'
        row.append(ev)
        rows.append(row)
    table = _table(head, rows, cls="claims", classes={0: "claim", len(head) - 1: "ev"})
    legend = ("<p class='small muted'><span class='pill holds'>holds</span> the measurement "
              "supports the claim · <span class='pill refuted'>refuted</span> a certified bound "
              "or a concrete witness contradicts it · <span class='pill notrep'>not "
              "reproduced</span> our runs do not show it (blow-up, or a worse value; simulation "
              "numbers depend on choices the paper leaves open, so they are never called "
              "refuted) · <span class='pill notchk'>not checkable</span> nothing to measure it "
              "on. Performance numbers are read as levels attained: <i>holds</i> iff ours ≤ "
              "paper × 1.1.</p>")  # fmt: skip
    return f'<h2 id="claims">Claims of the paper</h2>{legend}{table}'


def _summary_cards(report) -> str:
    m = report.metrics
    counts = verdict_counts(m["claims"])
    cards = []
    for v, n in counts.items():
        cards.append(f'<div class="card {VERDICT_CLASS[v]}"><div class="n">{n}</div>'
                     f'<div class="l">{e(v)} ({e(report.subject.name)})</div></div>')
    if report.companion is not None:
        rc = verdict_counts(m["claims"], key="repaired")
        text = ", ".join(f"{n} {v}" for v, n in rc.items() if n)
        cards.append(f'<div class="card"><div class="l">on {e(report.companion.name)}</div>'
                     f'<div class="small">{e(text)}</div></div>')
    for name, c in m["check"].items():
        ok = c["ok"]
        status = "all conditions hold" if ok else f"{len(c['failures'])} failures"
        cards.append(f'<div class="card"><div class="l">check {e(name)}</div><div class="n '
                     f'{"ok" if ok else "fail"}" style="font-size:18px">{status}</div></div>')
    done = sum(r["completed"] for r in m["runs"])
    cards.append(f'<div class="card"><div class="n">{done}/{len(m["runs"])}</div>'
                 '<div class="l">runs completed</div></div>')
    return f'<div class="cards">{"".join(cards)}</div>'


def _blowup_callout(report) -> str:
    m = report.metrics
    subj = report.subject.name
    blown = [r for r in m["runs"] if r["scenario"] == subj and r["controller"] == "proposed"
             and not r["completed"]]  # fmt: skip
    out = []
    if blown:
        b = blown[0]["blowup"]
        txt = (f"The faithful <b>{e(subj)}</b> scenario blows up: {e(b['message'])} "
               f"(proposed controller, {'with' if blown[0]['faults'] else 'without'} faults).")
        if report.companion is not None:
            txt += (f" Every simulation is therefore also run on the <b>{e(report.companion.name)}"
                    f"</b> scenario (the fewest changes that make the example well posed; "
                    f'<a href="#changes">change list</a>), and every scenario-dependent claim is '
                    f"measured on both: the claims table has one column per scenario.")
        out.append(f'<div class="callout bad">{txt}</div>')
    if m["options"]["quick"]:
        out.append('<div class="callout">Quick mode: short horizons and few agents (a test '
                   "build); the numbers are not the full report's.</div>")
    return "".join(out)


def _facts_section(report) -> str:
    parts = ['<h2 id="scenario">Scenario</h2>']
    for name, facts in report.facts.items():
        rows = [[e(k), e(v)] for k, v in facts]
        parts.append(f"<h3>{e(name)}</h3>" + _table(["", ""], rows))
    return "".join(parts)


def _matrix(a, digits: int = 4) -> str:
    if a is None:
        return "—"
    lines = ["  ".join(f"{float(v):8.{digits}f}" for v in row) for row in a]
    return "<pre>" + e("\n".join(lines)) + "</pre>"


def _check_block(name: str, c: dict, primary: bool) -> str:
    topo, lyap = c["topology"], c["lyapunov"]
    v = c["verdict"]
    parts = [f"<h3>{e(name)}: "
             + ('<span class="ok">all conditions hold</span>' if v["ok"]
                else f'<span class="fail">{len(v["failures"])} conditions fail</span>')
             + "</h3>"]  # fmt: skip
    rows = [
        ["Assumption 1 (every follower reached from a leader)",
         '<span class="ok">holds</span>' if not topo["unreachable"] else
         f'<span class="fail">fails: {e(", ".join(topo["unreachable"]))}</span>'],
        ["Lemma 6: ξ = −Ω₁⁻¹Ω₂ row-stochastic", f"deviation {e(num(topo['hull_deviation']))}"],
        ["Ω_M = λ_max(Ω₁⁻ᵀΩ₁⁻¹)", e(num(topo["omega_max"]))],
        ["min Re λ(Ω₁), cond(Ω₁)", f"{e(num(topo['min_real_eig']))}, "
                                   f"{e(num(topo['condition_number']))}"],
        ["Lyapunov P (PΩ₁ + Ω₁ᵀP = I)",
         ("certified" if lyap["ok"] else "NOT certified")
         + f", residual {e(num(lyap.get('residual')))}, λ(P) ∈ [{e(num(lyap.get('lambda_min')))}, "
           f"{e(num(lyap.get('lambda_max')))}]"],
    ]  # fmt: skip
    sdp = lyap.get("sdp") or {}
    if sdp:
        rows.append(["SDP cross-check", "skipped" if sdp.get("skipped") else
                     f"{e(sdp.get('solver'))}: relative agreement {e(num(sdp.get('agreement')))}"
                     f" ({'ok' if sdp.get('ok') else 'FAIL'})"])  # fmt: skip
    fou = c["fou"]
    rows.append(["FOU (lower ≤ upper membership)", "valid" if fou["ok"] else
                 e("INVALID: " + ", ".join(x["name"] for x in fou["violations"]))])
    mat = c["matignon"]
    margins = {k: x["min_margin_deg"] for k, x in mat.items()}
    rows.append(["Matignon (open-loop A, informational)",
                 e(", ".join(f"{k}: {'stable' if mat[k]['stable'] else 'unstable'} "
                             f"({num(mv)}°)" for k, mv in margins.items()))])
    parts.append(_table(["certificate / assumption", "result"], rows))
    if lyap.get("P") is not None:
        parts.append(f"<div class='small muted'>P (ours, {len(lyap['P'])}×{len(lyap['P'])}):</div>"
                     + _matrix(lyap["P"]))
    # Lipschitz
    lrows = []
    for f, d in c["bounds"]["lipschitz"].items():
        row = [e(f)]
        notes = []
        for key in ("g_delayed", "g_distributed"):
            b = d[key]
            row += [e(num(b["upper"])), e(num(b["lower"]))]
            if b.get("reason"):
                notes.append(f"{key}: {b['reason']}")
        row.append(f'<span class="small">{e("; ".join(notes))}</span>')
        lrows.append(row)
    box = c["bounds"]["state_box"]
    parts.append(f"<div class='small'><b>Lipschitz bounds</b> (Assumption 2) on the box "
                 f"{e(num(box[0]))}³: rigorous upper / attained lower bound of sup‖J‖</div>"
                 + _table(["follower", "ρ₁ upper (g_i1)", "ρ₁ lower", "ρ₂ upper (g_i2)",
                           "ρ₂ lower", "note"], lrows, {1, 2, 3, 4}))  # fmt: skip
    # delays
    drows = []
    for f, d in c["delays"].items():
        def rng(r):
            return f"[{num(r['lower'])}, {num(r['upper'])}]" + ("" if r["rigorous"] else " *")

        viol = ", ".join(f"{x['kind']} [{x['severity']}]" for x in d["violations"]) or "none"
        drows.append([e(f), e(d["delay"]["expression"]), e(rng(d["delay"])),
                      e(rng(d["delay_rate"])), e(num(d["d_bar"])), e(d["window"]["expression"]),
                      e(rng(d["window"])), e(rng(d["window_rate"])), e(num(d["tau_bar"])),
                      f'<span class="small">{e(viol)}</span>'])  # fmt: skip
    parts.append("<div class='small'><b>Delays</b> (eq. (5): 0 < ḋ ≤ d̄ < 1, 0 < τ̇ ≤ τ̄ < 1, "
                 "0 < τ ≤ τ̄; * = sampled, not certified)</div>"
                 + _table(["follower", "d(t)", "d range", "ḋ range", "d̄", "τ(t)", "τ range",
                           "τ̇ range", "τ̄", "violations"], drows, {4, 8}))  # fmt: skip
    # conditions (19)
    crows = []
    for f, cc in c["conditions"].items():
        g = c["ideal_gains"][f]
        s = c["synthesis"][f]
        margins = ", ".join(f"{it['name']} {num(it['margin'])}" for it in cc["items"])
        crows.append([e(f), '<span class="ok">hold</span>' if cc["ok"] else
                      '<span class="fail">fail</span>', e(margins), e(num(g["beta"])),
                      e(num(g["mu"])), e(num(s["total"]))])  # fmt: skip
    parts.append("<div class='small'><b>Conditions (19)</b> and ideal gains (18)</div>"
                 + _table(["follower", "(19)", "margins", "β* (18)", "μ* (18)",
                           "minimal β+μ"], crows, {3, 4, 5}))  # fmt: skip
    if v["failures"]:
        parts.append("<div class='small'><b>Failures</b></div><ul class='small'>"
                     + "".join(f"<li>{e(x)}</li>" for x in v["failures"]) + "</ul>")
    if v["warnings"]:
        parts.append(f"<details><summary class='small'>{len(v['warnings'])} warnings</summary>"
                     "<ul class='small'>" + "".join(f"<li>{e(x)}</li>" for x in v["warnings"])
                     + "</ul></details>")  # fmt: skip
    body = "".join(parts)
    if primary:
        return body
    return f"<details><summary>{e(name)}: full audit</summary>{body}</details>"


def _check_section(report) -> str:
    out = ['<h2 id="check">Certificates and assumption audit</h2>',
           "<p class='small muted'>From <code>fodesign.check.run_check</code>: topology "
           "(Assumption 1, Lemma 6), the Lyapunov certificate of Theorem 1 with an SDP "
           "cross-check, rigorous Lipschitz bounds, the delay assumptions of (5), FOU validity, "
           "Matignon's test, conditions (19) and the ideal gains (18).</p>"]  # fmt: skip
    for k, (name, c) in enumerate(report.checks.items()):
        out.append(_check_block(name, c, primary=k == 0))
    return "".join(out)


def _comparison_section(report) -> str:
    out = ['<h2 id="comparison">Proposed vs PID vs type-1 (Table 3)</h2>',
           "<p class='small muted'>Each cell: ours, and below it the paper's value (Table 3; "
           "for the proposed method with faults, the section 5.2 faulty numbers, with Table "
           "3's rejection time). The paper does not say whether Table 3 was measured with "
           "faults: its proposed row equals the fault-free numbers of section 5.2 yet has a "
           "disturbance-rejection time, so both settings are shown.</p>"]  # fmt: skip
    for name, rows in report.comparison.items():
        head = ["controller", "faults"] + [f"{h}" + (f" [{u}]" if u else "")
                                           for _, h, u in TABLE3_COLUMNS]  # fmt: skip
        trs = []
        for r in rows:
            cells = [e(r["controller"]), "with" if r["faults"] else "without"]
            for key, _, _ in TABLE3_COLUMNS:
                pv = r[key]["paper"]
                if not r["completed"]:
                    ours = f'<span class="blow">{e(r["blowup"])}</span>' if key == "rmse" else \
                        '<span class="blow">—</span>'
                else:
                    ours = e(num(r[key]["ours"]))
                cells.append(f'{ours}<span class="paperval">paper {e(num(pv))}</span>')
            trs.append(cells)
        out.append(f"<h3>{e(name)}</h3>" + _table(head, trs, {2, 3, 4, 5}))
    return "".join(out)


def _definitions_section(report) -> str:
    rows = [[e(d["name"]), f"<blockquote>{rst_code(e(d['definition']))}</blockquote>",
             f"<code>{e(d['function'])}</code>", f'<span class="small">{e(d["applied"])}</span>']
            for d in report.definitions]  # fmt: skip
    return ('<h2 id="definitions">Metric definitions</h2>'
            "<p class='small muted'>The paper does not define its metrics (NOTATION 18). Each "
            "definition is quoted from the docstring of the function that computes it.</p>"
            + _table(["metric", "definition", "function", "as applied here"], rows))


def _figures(report, section: str) -> str:
    return "".join(_img(f) for f in report.figures if f.section == section)


def _simulation_section(report) -> str:
    out = ['<h2 id="simulation">Simulations</h2>']
    for name in report.checks:
        runs = [r for r in report.metrics["runs"] if r["scenario"] == name]
        rows = []
        for r in runs:
            m = r["metrics"] or {}
            status = ('<span class="ok">completed</span>' if r["completed"] else
                      f'<span class="blow">{e(r["blowup"]["message"])}</span>')
            rows.append([e(r["controller"]), "with" if r["faults"] else "without",
                         e(f"{r['t_end']:g} s, h = {r['step']:g}, {r['method']}"), status,
                         e(num(m.get("final_error"))), e(num(m.get("max_abs_u"))),
                         e(seconds(r["wall_time"]))])  # fmt: skip
        out.append(f"<h3>{e(name)}</h3>" + _table(
            ["controller", "faults", "run", "status", "final max dist", "max |u|",
             "solver time"], rows, {4, 5, 6}))  # fmt: skip
        out.append(_figures(report, name))
    return "".join(out)


def _leaders_section(report) -> str:
    m = report.metrics
    out = ['<h2 id="leaders">Are the leaders chaotic?</h2>',
           "<p class='small muted'>Method: pairs of leader trajectories started "
           "δ₀ apart, integrated by the Caputo solver; the finite-time exponent is the slope of "
           "ln|δ(t)| in the linear regime (no renormalisation: a fractional system remembers its "
           "history). Chaos needs a positive largest exponent. The same measurement at order 1 "
           "is the positive control (the classical Lorenz exponent is ≈ 0.906/s). Where a "
           "trajectory ends at an equilibrium, Matignon's test says whether that equilibrium is "
           "stable at the order (|arg λ| > απ/2).</p>"]  # fmt: skip
    for name, ch in m["chaos"].items():
        rows = []
        for res in ch.values():
            for k, s in enumerate(res["starts"]):
                rows.append([e(f"{res['alpha']:g}"), e(f"{s['leader']} #{k + 1}"),
                             e(num(s["initial"])), e(f"{float(s['exponent']):+.3f}"
                                                    if not isinstance(s["exponent"], str)
                                                    else s["exponent"]),
                             e(num(s["ratio"])), e(num(s["final"])),
                             "yes" if s["equilibrium"] else "no",
                             e(num(s["matignon_margin_deg"]))])  # fmt: skip
        out.append(f"<h3>{e(name)}</h3>" + _table(
            ["order", "start", "v(0)", "exponent [1/s]", "|δ(T)|/δ₀", "v(T)", "equilibrium",
             "Matignon margin [°]"], rows, {3, 4, 7}))  # fmt: skip
    out.append(_figures(report, "leaders"))
    return "".join(out)


def _runtime_section(report) -> str:
    m = report.metrics
    sw, pu = m["scaling"], m["per_update"]
    fit = sw["fit"]
    rows = [[e(q), e(a), e(seconds(w)), e(seconds(b)), "yes" if c else "no"]
            for q, a, w, b, c in zip(sw["followers"], sw["agents"], sw["wall_time"],
                                     sw["build_time"], sw["completed"], strict=True)]  # fmt: skip
    out = ['<h2 id="runtime">Computational cost</h2>',
           f"<p>Runtime sweep on synthetic copies of <code>{e(sw['base'])}</code> (random "
           f"topology, seed {e(sw['seed'])}), {e(num(sw['t_end']))} s horizon, h = "
           f"{e(num(sw['step']))} s: linear fit {e(num(fit['slope'] * 1e3))} ms per follower + "
           f"{e(num(fit['intercept']))} s, R² = {fit['r2']:.4f}, log-log exponent "
           f"{e(num(fit['exponent']))}.</p>",
           _table(["followers Q", "agents", "solver wall time", "model build", "completed"],
                  rows, {0, 1, 2, 3})]  # fmt: skip
    prow = [[e(f), e(seconds(s))] for f, s in pu["per_follower"].items()]
    prow.append(["<b>one update of all followers</b>", f"<b>{e(seconds(pu['per_update']))}</b>"])
    out.append(f"<p>Time per controller update: {e(pu['how'])}.</p>"
               + _table(["follower", "time per call"], prow, {1}))
    if pu.get("fallback_reason"):
        out.append(f"<p class='small muted'>Fallback: {e(pu['fallback_reason'])}</p>")
    st = m.get("step_time") or {}
    if st:
        out.append("<p class='small'>Whole simulator step (Python solver, fractional memory, "
                   "delays, one CasADi call): " + ", ".join(
                       f"{e(k)} {e(seconds(v))}" for k, v in st.items()) + ".</p>")
    out.append(_figures(report, "runtime"))
    return "".join(out)


def _changes_section(report) -> str:
    if not report.changes:
        return ""
    rows = []
    for ch in report.changes:
        vals = "<br>".join(
            f"<code>{e(v['key'])}</code>: {e(json.dumps(v['paper']))} → "
            f"{e(json.dumps(v['repaired']))}" for v in ch["values"])  # fmt: skip
        rows.append([vals, e(ch["text"]), e(ch["line"])])
    return ('<h2 id="changes">The repaired scenario: what changed and why</h2>'
            "<p class='small muted'>Parsed from the <code># repaired:</code> comments of "
            "<code>fodesign/scenario/builtin/repaired.yaml</code>; the values are read from "
            "paper.yaml and repaired.yaml.</p>"
            + _table(["key: paper → repaired", "what and why (measured)", "line"], rows, {2}))


def _equations_section(report) -> str:
    out = ['<h2 id="equations">Model equations</h2>',
           "<p class='small muted'>Rendered by sympy from the scenario (<code>fodesign."
           "symbolic.latex_equations</code>), shown as LaTeX source; numbers in parentheses are "
           "the paper's equations.</p>"]  # fmt: skip
    for k, (name, eqs) in enumerate(report.equations.items()):
        body = "".join(f'<div class="eq"><span class="eqlabel">{e(label)}</span>'
                       f"<pre>{e(tex)}</pre></div>" for label, tex in eqs)  # fmt: skip
        out.append(f"<details{' open' if k == 0 else ''}><summary>{e(name)}: {len(eqs)} "
                   f"equations</summary>{body}</details>")
    return "".join(out)


def _repro_section(report) -> str:
    r = report.metrics["reproducibility"]
    rows = [["command", f"<code>{e(r['command'])}</code>"],
            ["scenario hash", f"<code>{e(r['scenario_hash'])}</code>"]]
    if r.get("companion_hash"):
        rows.append(["companion hash", f"<code>{e(r['companion_hash'])}</code>"])
    rows += [["versions", e(", ".join(f"{k} {v}" for k, v in r["versions"].items()))],
             ["machine", e(", ".join(f"{k} {v}" for k, v in r["machine"].items()))],
             ["started (UTC)", e(r["started"])],
             ["wall time of the report", e(seconds(r["wall_time"]))
              + " <span class='muted small'>(computation and figures, before writing)</span>"]]
    return '<h2 id="repro">Reproducibility</h2>' + _table(["", ""], rows)


def render_html(report) -> str:
    """The whole report as one HTML document (string)."""
    m = report.metrics
    subj = report.subject
    toc = [("claims", "Claims"), ("scenario", "Scenario"), ("check", "Certificates"),
           ("simulation", "Simulations"), ("comparison", "Table 3"),
           ("definitions", "Metrics"), ("leaders", "Leaders"), ("runtime", "Cost")]
    if report.changes:
        toc.append(("changes", "Repaired: changes"))
    toc += [("equations", "Equations"), ("repro", "Reproducibility")]
    nav = "".join(f'<a href="#{k}">{e(v)}</a>' for k, v in toc)
    comp = (f" · companion <b>{e(report.companion.name)}</b>" if report.companion else "")
    header = (f'<header class="top"><div class="inner"><h1>fodesign verification report — '
              f"{e(subj.name)}</h1><p>{e(subj.description)}</p><p>Hu &amp; Niazi, "
              f"fault-tolerant containment control of fractional-order multi-agent systems"
              f"{comp} · generated {e(m['reproducibility']['started'])} · computed in "
              f"{e(seconds(m['reproducibility']['wall_time']))}</p></div></header>")  # fmt: skip
    body = "".join([
        _summary_cards(report), _blowup_callout(report), f'<nav class="toc">{nav}</nav>',
        _claims_section(report), _facts_section(report), _check_section(report),
        _simulation_section(report), _comparison_section(report),
        _definitions_section(report), _leaders_section(report), _runtime_section(report),
        _changes_section(report), _equations_section(report), _repro_section(report),
        f"<footer>fodesign {e(m['reproducibility']['versions'].get('fodesign'))} · "
        "metrics.json carries every number of this page.</footer>",
    ])  # fmt: skip
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>fodesign report — {e(subj.name)}</title><style>{CSS}</style></head>"
            f"<body>{header}<main>{body}</main></body></html>\n")  # fmt: skip
