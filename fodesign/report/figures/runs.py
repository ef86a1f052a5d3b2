"""Figures of simulated runs (matplotlib), each a detached Figure a report can place or restyle.

The figures mirror section 5.2: follower states per component against the leaders (Figs.
5-10, with the projection of the leaders' hull shaded), control inputs (Fig. 11), the global
observer error ``||Ytil(t)||`` of (13) (Fig. 14), the adaptive gains of (15); and across runs:
containment errors of several controllers, metric bars beside Table 3 (Fig. 15), runtime
against the number of agents (Figs. 12-13), the leaders' divergence. Functions take a
:class:`fodesign.simulation.Trajectory` (or the report's typed results) and return a matplotlib
Figure; :func:`write_simulation_figures` writes the standard set of one run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fodesign.report.figures.helpers import (
    CONTROLLER_COLORS,
    MAX_POINTS,
    save_figure,
    stride,
    subplots,
)

#: Line styles of the leaders, in order (black, each its own dash pattern).
LEADER_STYLES = ("--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)))
#: Most agents drawn one line each; a larger network is drawn as its spread (min-max envelope,
#: 10-90 % band, median) and :data:`NAMED` named agents: 1000-entry legends took 143 of the
#: 156 s of a 1000-follower simulate (issue 25, class 10).
MAX_LINES = 12
#: Agents still drawn by name in an aggregated plot: the first, the one farthest from the
#: median at any time, the last.
NAMED = 3


def _agents(ax, t: np.ndarray, values: np.ndarray, names, *, lw: float = 1.0) -> None:
    """One line per agent (``values`` (T, Q)), or for more than :data:`MAX_LINES` agents the
    quantile bands over them and a few named agents."""
    q = values.shape[1]
    if q <= MAX_LINES:
        for i, nm in enumerate(names):
            ax.plot(t, values[:, i], lw=lw, label=nm)
        return
    with np.errstate(all="ignore"):  # a blown-up agent: nan rows are ignored by the quantiles
        lo, p10, med, p90, hi = np.nanquantile(values, [0.0, 0.1, 0.5, 0.9, 1.0], axis=1)
        far = np.nanmax(np.abs(values - med[:, None]), axis=0)
    ax.fill_between(t, lo, hi, color="tab:orange", alpha=0.15, lw=0, label=f"min-max of {q}")
    ax.fill_between(t, p10, p90, color="tab:orange", alpha=0.35, lw=0, label="10-90 %")
    ax.plot(t, med, color="tab:orange", lw=lw, label="median")
    worst = int(np.nanargmax(far)) if np.isfinite(far).any() else 0
    for i in sorted({0, worst, q - 1}):
        ax.plot(t, values[:, i], lw=0.8 * lw, ls="-.", label=names[i])


def shown_fault_windows(traj) -> list[tuple[float, float]]:
    """The fault windows ``(start, end)`` of a run clipped to its record ``[t0, t_last]``: the
    grey spans its plots shade (empty for a fault-free run or a record that ends before the
    first fault)."""
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    sc = traj.scenario
    if sc is None or traj.faults is False:
        return []
    spans = sorted({(w.start, w.end) for f in sc.followers for w in f.faults})
    return [(max(a, t0), min(b, t1)) for a, b in spans if a < t1 and b > t0]


def _decorate(ax, traj) -> None:
    """Shade the fault windows within the record and mark a blow-up (a red dotted line, the
    axis extended a little past the record's end so the line is not hidden by the frame)."""
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    for a, b in shown_fault_windows(traj):
        ax.axvspan(a, b, color="0.9", zorder=0, lw=0)
    right = t1 if t1 > t0 else t0 + 1.0
    if traj.blowup is not None:
        ax.axvline(traj.blowup.t, color="red", ls=":", lw=1.2)
        right = max(right, traj.blowup.t) + 0.02 * (right - t0)
    ax.set_xlim(t0, right)
    ax.grid(True, lw=0.3, alpha=0.5)


def _title(traj, what: str) -> str:
    name = traj.scenario.name if traj.scenario is not None else "scenario"
    extra = f" (stopped: {traj.blowup.name} at t = {traj.blowup.t:.3g} s)" if traj.blowup else ""
    return f"{name}, {traj.controller}: {what}{extra}"


def plot_follower_states(traj, component: int):
    """Follower states ``s_ik(t)`` of component ``component`` (0-based) against the leaders."""
    lay = traj.layout
    if not 0 <= component < lay.n_state:
        raise ValueError(f"component: expected 0..{lay.n_state - 1}, got {component!r}")
    fig, ax = subplots(figsize=(8, 4.2), layout="constrained")
    _draw_follower_states(ax, traj, component)
    ax.set_title(_title(traj, f"component {component + 1}"), fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="best")
    return fig


def _draw_follower_states(ax, traj, component: int) -> None:
    """Leaders' hull band, leaders (black, one dash pattern each: :data:`LEADER_STYLES`) and
    followers of one component on ``ax``."""
    lay = traj.layout
    sl = stride(traj)
    t = traj.t[sl]
    F, L = traj.followers[sl, :, component], traj.leaders[sl, :, component]
    ax.fill_between(t, L.min(axis=1), L.max(axis=1), color="tab:blue", alpha=0.12,
                    label="leaders' hull (projection)")  # fmt: skip
    for k, nm in enumerate(lay.leader_names):
        ls = LEADER_STYLES[k % len(LEADER_STYLES)]
        ax.plot(t, L[:, k], color="k", ls=ls, lw=1.1, label=nm)
    _agents(ax, t, F, lay.follower_names)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"$s_{{i{component + 1}}}$")
    _decorate(ax, traj)


def plot_observer_error(traj):
    """Global observer error ``||Ytil(t)||`` of (13) (log scale); None for a baseline."""
    if traj.observer_error is None:
        return None
    sl = stride(traj)
    fig, ax = subplots(figsize=(8, 3.6), layout="constrained")
    err = np.asarray(traj.observer_error[sl])
    ax.semilogy(traj.t[sl], np.where(err > 0, err, np.nan), lw=1.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\|\tilde\Upsilon(t)\|$")
    ax.set_title(_title(traj, "observer error (13)"), fontsize=9)
    _decorate(ax, traj)
    return fig


def plot_controls(traj):
    """Commanded inputs ``u_i(t)`` (9), one panel per component."""
    lay = traj.layout
    sl = stride(traj)
    fig, axes = subplots(lay.n_state, 1, figsize=(8, 2.2 * lay.n_state), sharex=True,
                             layout="constrained", squeeze=False)  # fmt: skip
    for k, ax in enumerate(axes[:, 0]):
        _agents(ax, traj.t[sl], traj.controls[sl, :, k], lay.follower_names, lw=0.9)
        ax.set_ylabel(f"$u_{{i{k + 1}}}$")
        _decorate(ax, traj)
    axes[0, 0].legend(fontsize=7, ncol=min(lay.n_followers, 6), loc="best")
    axes[0, 0].set_title(_title(traj, "control inputs"), fontsize=9)
    axes[-1, 0].set_xlabel("t [s]")
    return fig


def plot_adaptive_gains(traj):
    """``beta_hat``, ``mu_hat``, ``N_hat``, ``M_hat`` and ``||Xi_hat||_F`` of (15); None for a
    baseline."""
    if not traj.proposed:
        return None
    lay = traj.layout
    sl = stride(traj)
    panels = [
        (r"$\hat\beta_i$", traj.beta), (r"$\hat\mu_i$", traj.mu), (r"$\hat N_i$", traj.n_hat),
        (r"$\hat M_i$", traj.m_hat),
        (r"$\|\hat\Xi_{l,i}\|_F$", np.sqrt((traj.xi_lower**2).sum(axis=(2, 3)))),
        (r"$\|\hat\Xi_{r,i}\|_F$", np.sqrt((traj.xi_upper**2).sum(axis=(2, 3)))),
    ]  # fmt: skip
    fig, axes = subplots(3, 2, figsize=(9, 7), sharex=True, layout="constrained")
    for ax, (label, val) in zip(axes.ravel(), panels, strict=True):
        _agents(ax, traj.t[sl], np.asarray(val[sl]), lay.follower_names, lw=0.9)
        ax.set_ylabel(label)
        _decorate(ax, traj)
    axes[0, 0].legend(fontsize=7, ncol=2)
    fig.suptitle(_title(traj, "adaptive parameters (15)"), fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def write_simulation_figures(traj, out_dir: str | Path) -> list[Path]:
    """Write the standard figures of a run into ``out_dir``; returns the files written.

    ``states_s1..states_sn`` (one per component), ``controls``, and for the proposed controller
    ``observer_error`` and ``adaptive_gains``.
    """
    written: list[Path] = []
    for k in range(traj.layout.n_state):
        written += save_figure(plot_follower_states(traj, k), out_dir, f"states_s{k + 1}")
    written += save_figure(plot_controls(traj), out_dir, "controls")
    for stem, fn in (
        ("observer_error", plot_observer_error),
        ("adaptive_gains", plot_adaptive_gains),
    ):
        fig = fn(traj)
        if fig is not None:
            written += save_figure(fig, out_dir, stem)
    return written


def plot_states_panels(traj, *, zoom: float = 2.0):
    """All state components of the followers against the leaders' hull, one panel each
    (Figs. 5-7 without faults, 8-10 with faults, in one figure).

    When the record is longer than ``5 * zoom`` seconds, a left column repeats the first
    ``zoom`` seconds, where the followers enter the hull.
    """
    lay = traj.layout
    t_last = float(traj.t[-1])
    zoomed = zoom > 0 and t_last > 5 * zoom
    cols = 2 if zoomed else 1
    fig, axes = subplots(lay.n_state, cols, figsize=(11 if zoomed else 8, 2.4 * lay.n_state),
                             sharex="col", layout="constrained", squeeze=False,
                             gridspec_kw={"width_ratios": [1, 2.2] if zoomed else [1]})  # fmt: skip
    for k in range(lay.n_state):
        for c in range(cols):
            ax = axes[k, c]
            _draw_follower_states(ax, traj, k)
            if zoomed and c == 0:
                ax.set_xlim(float(traj.t[0]), zoom)
            if c > 0:
                ax.set_ylabel("")
            if k < lay.n_state - 1:
                ax.set_xlabel("")
    axes[0, -1].legend(fontsize=7, ncol=lay.n_followers + lay.n_leaders + 1, loc="upper right")
    faults = "without faults" if traj.faults is False else "with faults"
    what = f"follower states against the leaders, {faults}"
    if zoomed:
        axes[0, 0].set_title(f"first {zoom:g} s", fontsize=9)
        axes[0, 1].set_title(_title(traj, what), fontsize=9)
    else:
        axes[0, 0].set_title(_title(traj, what), fontsize=9)
    return fig


def plot_containment_errors(runs, *, band: float | None = None):
    """Worst containment error ``max_i dist(s_i, Co{v_k})`` of several runs (log scale).

    ``runs``: sequence of ``(label, trajectory, controller id)``; a blow-up ends its line with
    a cross; the line is dotted for a fault-free run.
    """
    fig, ax = subplots(figsize=(8, 3.8), layout="constrained")
    t_max = 0.0
    for label, traj, controller in runs:
        sl = stride(traj)
        err = traj.containment_error.max(axis=1)[sl]
        color = CONTROLLER_COLORS.get(controller)
        ls = ":" if traj.faults is False else "-"
        (line,) = ax.semilogy(traj.t[sl], np.where(err > 0, err, np.nan), lw=1.0, ls=ls,
                              color=color, label=label)  # fmt: skip
        if traj.blowup is not None:
            ax.plot(traj.t[-1], max(float(err[-1]), 1e-12), "x", color=line.get_color(), ms=8)
        t_max = max(t_max, float(traj.t[-1]))
    if band is not None:
        ax.axhline(band, color="k", lw=0.8, ls="--", label=f"band {band:g}")
    if runs:
        _decorate(ax, runs[0][1])
        ax.set_xlim(0.0, max(t_max, 1e-3))
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\max_i\ \mathrm{dist}(s_i, \mathrm{Co}\{v_k\})$")
    ax.set_title("worst containment error (x: blow-up)", fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="best")
    return fig


def plot_metric_bars(rows, columns, *, title: str = ""):
    """Ours beside the paper's, one panel per metric (Table 3 and Fig. 15 as bars).

    ``rows``: :class:`fodesign.report.tables.ComparisonRow` (from ``comparison_rows``);
    ``columns``: (key, header, unit).
    A run that blew up has no bar of its own: a red cross marks it.
    """
    fig, axes = subplots(1, len(columns), figsize=(3.4 * len(columns), 3.9),
                             layout="constrained", squeeze=False)  # fmt: skip
    short = {"type-1 fuzzy": "type-1"}
    labels = [f"{short.get(r.controller, r.controller)}\n"
              f"{'faults' if r.faults else 'no faults'}" for r in rows]  # fmt: skip
    x = np.arange(len(rows))
    w = 0.38
    for ax, (key, header, unit) in zip(axes[0], columns, strict=True):
        ours = [r.cells[key].ours for r in rows]
        ref = [np.nan if r.cells[key].paper is None else r.cells[key].paper for r in rows]
        colors = [CONTROLLER_COLORS.get(r.controller_id, "tab:blue") for r in rows]
        ax.bar(x - w / 2, ref, w, color=CONTROLLER_COLORS["paper"], label="paper")
        vals = [v if (v is not None and np.isfinite(v)) else 0.0 for v in ours]
        ax.bar(x + w / 2, vals, w, color=colors, label="ours")
        top = max([v for v in vals + list(ref) if np.isfinite(v)] + [1e-12])
        for xi, r, v in zip(x, rows, ours, strict=True):
            if not r.completed:
                ax.plot(xi + w / 2, 0.04 * top, "x", color="red", ms=9, mew=2)
            elif v is None:
                ax.text(xi + w / 2, 0.02 * top, "n/a", ha="center", fontsize=7, rotation=90)
            elif not np.isfinite(v):
                ax.text(xi + w / 2, 0.02 * top, "∞", ha="center", fontsize=9)
            elif v == 0:
                ax.text(xi + w / 2, 0.01 * top, "0", ha="center", fontsize=7)
        ax.set_xticks(x, labels, fontsize=6.2)
        ax.set_title(f"{header}" + (f" [{unit}]" if unit else ""), fontsize=9)
        ax.grid(True, axis="y", lw=0.3, alpha=0.5)
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles[:2], ["paper", "ours"], fontsize=7, loc="outside upper right", ncol=2)
    fig.suptitle((title + ": " if title else "") + "ours beside the paper's values "
                 "(x: the run blew up)", fontsize=9)  # fmt: skip
    return fig


def plot_runtime_scaling(sweep):
    """Solver wall time against the number of followers with its linear fit (Fig. 12), and the
    containment quality of the same runs against the number of followers.

    ``sweep``: a :class:`fodesign.report.timing.RuntimeScaling`. Left: wall time on log-log
    axes (Q = 5 ... 1000), the linear fit and a slope-1 reference. Right: the RMSE of the
    containment error on the full solver grid over ``sweep.rmse_window`` (its label says
    whether that is after the transient, or -- horizon shorter than the transient -- the last
    20 % of the horizon, the RMSE after the transient being undefined), with the band.
    """
    from matplotlib.ticker import NullLocator

    from fodesign.metrics import BAND

    q = np.asarray(sweep.followers, dtype=float)
    wall = np.asarray(sweep.wall_time, dtype=float)
    fit = sweep.fit
    fig, (ax, aq) = subplots(1, 2, figsize=(10, 3.9), layout="constrained")
    ax.loglog(q, wall, "o", color="tab:blue", label="measured (solver)")
    qq = np.geomspace(q.min(), q.max(), 60)
    line = fit.slope * qq + fit.intercept
    ax.plot(qq[line > 0], line[line > 0], "--", color="k",
            label=f"linear fit: {fit.slope * 1e3:.3g} ms/follower, R² = {fit.r2:.4f}")  # fmt: skip
    ax.plot(qq, wall[0] * qq / q[0], ":", color="0.5", lw=0.9, label="slope 1 (linear)")
    ax.set_xlabel(f"followers Q (+{sweep.agents[0] - sweep.followers[0]} leaders)")
    ax.set_ylabel("solver wall time [s]")
    ax.set_title(f"runtime: {sweep.base} copies, {sweep.t_end:g} s, h = {sweep.step:g} s, "
                 f"history {sweep.history}; log-log exponent {fit.exponent:.2f}",
                 fontsize=8)  # fmt: skip
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7, loc="upper left")

    rm = np.array([np.nan if r is None else float(r) for r in sweep.rmse])
    ok = np.isfinite(rm)
    aq.semilogx(q[ok], rm[ok], "o-", color="tab:green", label="measured (every step)")
    if (~ok).any():
        aq.plot(q[~ok], np.full((~ok).sum(), BAND), "x", color="tab:red", ms=8,
                label="blew up (no RMSE)")  # fmt: skip
    aq.axhline(BAND, color="k", lw=0.7, ls=":", label=f"band {BAND:g}")
    a, b = sweep.rmse_window
    aq.set_xlabel("followers Q")
    aq.set_ylabel("RMSE of dist(s_i, hull)")
    if sweep.after_transient:
        aq.set_title(f"containment quality: RMSE after the transient (t ≥ {a:g} s)", fontsize=8)
    else:
        aq.set_title(f"containment quality: RMSE over the last 20 % of the horizon "
                     f"({a:g}-{b:g} s)", fontsize=8)  # fmt: skip
        aq.text(0.02, 0.97, f"horizon {sweep.t_end:g} s < transient {sweep.transient:g} s:\n"
                "the RMSE after the transient is undefined", transform=aq.transAxes,
                va="top", fontsize=7, color="tab:red")  # fmt: skip
    aq.set_ylim(0, None)
    aq.grid(True, which="both", lw=0.3, alpha=0.5)
    aq.legend(fontsize=7, loc="lower right")
    for a_ in (ax, aq):  # the measured sizes as plain tick labels, not 6 x 10^0
        a_.set_xticks(q, [f"{v:g}" for v in q], fontsize=7)
        a_.xaxis.set_minor_locator(NullLocator())
    return fig


def plot_leader_divergence(results):
    """``ln |delta(t)|`` of nearby leader trajectories, one panel per order (chaos test)."""
    results = [r for r in results if r is not None]
    fig, axes = subplots(1, len(results), figsize=(4.6 * len(results), 3.6),
                             layout="constrained", squeeze=False)  # fmt: skip
    for ax, res in zip(axes[0], results, strict=True):
        st = max(1, int(np.ceil(len(res.t) / MAX_POINTS)))
        for m, s in enumerate(res.starts):
            ax.plot(
                res.t[::st],
                res.log_separation[::st, m] / np.log(10),
                lw=0.9,
                label=f"{s.leader} start {m + 1}: λ = {s.exponent:+.3f}/s",
            )
        ax.axhline(np.log10(res.delta0), color="k", lw=0.6, ls=":")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(r"$\log_{10} |\delta(t)|$")
        ax.set_title(
            f"order α = {res.alpha:g}: largest λ = {res.largest_exponent:+.3f}/s", fontsize=9
        )
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.legend(fontsize=6, loc="best")
    return fig
