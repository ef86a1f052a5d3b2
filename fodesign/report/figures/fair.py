"""Box plots of the fair comparison's per-seed samples (issue 13): one figure per scenario.

Each panel is one metric (lower is better); each box one controller or ablation variant over
the held-out evaluation seeds (quartiles, whiskers at 1.5 IQR, every seed a dot). Runs that blew
up (``None`` in ``FairComparison.samples``) and runs that never met the band (``+inf``) have no
position on the axis: they are drawn as markers above the boxes with their count, so nothing
is dropped silently (the paired tests rank them worst, :mod:`fodesign.compare.stats`).
Matplotlib Figures made directly, never through pyplot (as :mod:`fodesign.report.figures.runs`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure as MplFigure

from fodesign.compare.result import FairComparison, TunedArm
from fodesign.controller_names import BASELINES, PROPOSED
from fodesign.document import Figure
from fodesign.report import paper
from fodesign.report.evaluators_fair import as_float
from fodesign.report.figures import helpers as fg

#: Section key of a scenario's fair-comparison figures in ``Report.figures``.
SECTION_PREFIX = "fair:"
CAPTION = ("Per-seed values of each metric on the held-out evaluation seeds (lower is better): "
           "box = quartiles, whiskers = 1.5 IQR, dots = seeds; red × above a box = runs that "
           "blew up, orange ▲ = runs that never met the band (+inf), each with its count: "
           "neither is dropped, the paired tests rank them worst.")  # fmt: skip


def label(name: str) -> str:
    """A controller's row label (tuned baselines marked) or an ablation variant's name."""
    if name == PROPOSED:
        return "proposed"
    if name in BASELINES:
        return f"{paper.ROW_LABELS[name]} (tuned)"
    return name


def _order(samples: Mapping) -> list[str]:
    first = [c for c in (PROPOSED, *BASELINES) if c in samples]
    return first + [k for k in samples if k not in first]


def _panel(ax, samples: dict, names: list[str], metric: str) -> None:
    finite, blown, never = [], [], []
    for name in names:
        vals = [as_float(v) for v in samples[name].get(metric) or []]
        finite.append([v for v in vals if v is not None and math.isfinite(v)])
        blown.append(sum(v is None for v in vals))
        never.append(sum(v is not None and v == math.inf for v in vals))
    pos = np.arange(1, len(names) + 1)
    allv = [v for f in finite for v in f]
    if allv and min(allv) > 0 and max(allv) / min(allv) > 50:
        ax.set_yscale("log")
    have = [k for k, f in enumerate(finite) if f]
    if have:
        ax.boxplot([finite[k] for k in have], positions=pos[have], widths=0.55,
                   showfliers=False, medianprops={"color": "k"})  # fmt: skip
        for k in have:  # seeds as dots, spread evenly (deterministic, no random jitter)
            off = np.linspace(-0.18, 0.18, len(finite[k])) if len(finite[k]) > 1 else [0.0]
            color = fg.CONTROLLER_COLORS.get(names[k], "tab:purple")
            ax.plot(pos[k] + np.asarray(off), finite[k], ".", ms=3, color=color, alpha=0.7)
    top = max(allv) if allv else 1.0
    bottom = min(allv) if allv else 0.0
    log = ax.get_yscale() == "log"
    mark = top * 2.0 if log else top + 0.12 * max(top - bottom, abs(top), 1e-12)
    for k in range(len(names)):
        for count, sym, color, dx in ((blown[k], "x", "red", -0.12), (never[k], "^", "orange",
                                                                       0.12)):  # fmt: skip
            if count:
                ax.plot(pos[k] + dx, mark, sym, color=color, ms=7)
                ax.annotate(str(count), (pos[k] + dx, mark), textcoords="offset points",
                            xytext=(0, 5), ha="center", fontsize=7, color=color)  # fmt: skip
    if any(blown) or any(never):
        ax.set_ylim(top=mark * 1.8 if log else mark + 0.12 * max(top - bottom, abs(top), 1e-12))
    split = sum(n in (PROPOSED, *BASELINES) for n in names)
    if 0 < split < len(names):  # controllers | ablation variants
        ax.axvline(split + 0.5, color="0.6", lw=0.8, ls="--")
    ax.set_xticks(pos, [label(n) for n in names], rotation=40, ha="right", fontsize=7)
    ax.set_title(metric, fontsize=9)
    ax.grid(True, axis="y", lw=0.3, alpha=0.5)


def plot_fair_samples(samples: dict, metrics: list[str], *, title: str = "") -> MplFigure | None:
    """One panel per metric, one box per controller/variant (None: no samples)."""
    names = _order(samples)
    metrics = [m for m in metrics if any(samples[n].get(m) for n in names)]
    if not names or not metrics:
        return None
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = MplFigure(figsize=(4.4 * ncols, 3.4 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    for ax, metric in zip(axes, metrics, strict=False):
        _panel(ax, samples, names, metric)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


CURVE_CAPTION = ("Tuning curves (issue 21): the best-so-far objective on the tuning seeds "
                 "against the simulations spent, one line per controller on the same axes; "
                 "● = stopped by the rule (converged), × = stopped at the maximum budget (not "
                 "converged); the dashed line is the maximum budget.")  # fmt: skip


def plot_tuning_curves(tuned: Mapping[str, TunedArm], *, title: str = "") -> MplFigure | None:
    """Best-so-far objective against simulations for each controller of ``tuned`` (one
    scenario's :attr:`FairComparison.tuned` entry), stopping points marked (None: no curve)."""
    names = [c for c in _order(tuned) if tuned[c].result.best_so_far]
    if not names:
        return None
    fig = MplFigure(figsize=(6.4, 3.8), layout="constrained")
    ax = fig.subplots()
    positive = all(v is not None and float(v) > 0 for c in names
                   for v in tuned[c].result.best_so_far)  # fmt: skip
    for c in names:
        t = tuned[c].result
        per = max(len(t.tuning_seeds), 1)
        y = [float(v) for v in t.best_so_far]
        x = [per * (k + 1) for k in range(len(y))]
        color = fg.CONTROLLER_COLORS.get(c, "tab:purple")
        ax.plot(x, y, "-", drawstyle="steps-post", color=color, lw=1.4, label=label(c))
        ok = t.converged is True
        ax.plot(x[-1], y[-1], "o" if ok else "x", color=color, ms=8, mfc=color if ok else "none",
                mew=2)  # fmt: skip
        if t.budget:
            ax.axvline(float(t.budget), color=color, lw=0.6, ls="--", alpha=0.6)
    if positive:
        ax.set_yscale("log")
    ax.set_xlabel("simulations (candidates × tuning seeds)")
    ax.set_ylabel("best-so-far objective")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def fair_figures(fair: FairComparison) -> list[tuple[str, Figure]]:
    """``(section, Figure)`` per scenario of ``fair.samples`` (section ``fair:<scenario>``)."""
    out = []
    n = len(fair.evaluation_seeds)
    for sc in fair.scenarios:
        curves = plot_tuning_curves(fair.tuned.get(sc, {}), title=f"{sc}: tuning curves")
        if curves is not None:
            png, svg = fg.render_figure(curves)
            out.append((SECTION_PREFIX + sc, Figure(f"{sc}_tuning_curves",
                                                    f"{sc}: tuning curves", CURVE_CAPTION, png,
                                                    svg)))  # fmt: skip
        samples = fair.samples.get(sc)
        if not samples:
            continue
        fig = plot_fair_samples(samples, list(fair.metrics),
                                title=f"{sc}: held-out samples, {n} evaluation seeds")  # fmt: skip
        if fig is None:
            continue
        png, svg = fg.render_figure(fig)
        out.append((SECTION_PREFIX + sc, Figure(f"{sc}_fair_samples",
                                                f"{sc}: per-seed distributions", CAPTION, png,
                                                svg)))  # fmt: skip
    return out
