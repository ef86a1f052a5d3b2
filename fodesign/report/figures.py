"""Figures of a simulated run (matplotlib, Agg backend), each written as PNG and SVG.

The figures mirror section 5.2: follower states per component against the leaders (Figs.
5-10, with the projection of the leaders' hull shaded), control inputs (Fig. 11), the global
observer error ``||Ytil(t)||`` of (13) (Fig. 14), and the adaptive gains of (15). Functions take
a :class:`fodesign.simulate.Trajectory` and return a matplotlib Figure, so a report can place
or restyle them; :func:`write_simulation_figures` writes the standard set.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Plots keep at most this many samples per line (evenly strided), so SVGs stay small.
MAX_POINTS = 4000


def _stride(traj) -> slice:
    return slice(None, None, max(1, int(np.ceil(len(traj.t) / MAX_POINTS))))


def _decorate(ax, traj) -> None:
    """Shade the fault windows and mark a blow-up."""
    t0, t1 = float(traj.t[0]), float(traj.t[-1])
    sc = traj.scenario
    if sc is not None and traj.options.get("faults", True):
        spans = {(w.start, w.end) for f in sc.followers for w in f.faults}
        for a, b in sorted(spans):
            if a < t1:
                ax.axvspan(a, min(b, t1), color="0.9", zorder=0, lw=0)
    if traj.blowup is not None:
        ax.axvline(traj.blowup.t, color="red", ls=":", lw=1)
    ax.set_xlim(t0, t1 if t1 > t0 else t0 + 1.0)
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
    sl = _stride(traj)
    t = traj.t[sl]
    F, L = traj.followers[sl, :, component], traj.leaders[sl, :, component]
    fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
    ax.fill_between(t, L.min(axis=1), L.max(axis=1), color="tab:blue", alpha=0.12,
                    label="leaders' hull (projection)")  # fmt: skip
    for k, nm in enumerate(lay.leader_names):
        ax.plot(t, L[:, k], color="k", ls="--", lw=1.0, label=nm)
    for i, nm in enumerate(lay.follower_names):
        ax.plot(t, F[:, i], lw=1.0, label=nm)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"$s_{{i{component + 1}}}$")
    ax.set_title(_title(traj, f"component {component + 1}"), fontsize=9)
    ax.legend(fontsize=7, ncol=2, loc="best")
    _decorate(ax, traj)
    return fig


def plot_observer_error(traj):
    """Global observer error ``||Ytil(t)||`` of (13) (log scale); None for a baseline."""
    if traj.observer_error is None:
        return None
    sl = _stride(traj)
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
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
    sl = _stride(traj)
    fig, axes = plt.subplots(lay.n_state, 1, figsize=(8, 2.2 * lay.n_state), sharex=True,
                             layout="constrained", squeeze=False)  # fmt: skip
    for k, ax in enumerate(axes[:, 0]):
        for i, nm in enumerate(lay.follower_names):
            ax.plot(traj.t[sl], traj.controls[sl, i, k], lw=0.9, label=nm)
        ax.set_ylabel(f"$u_{{i{k + 1}}}$")
        _decorate(ax, traj)
    axes[0, 0].legend(fontsize=7, ncol=lay.n_followers, loc="best")
    axes[0, 0].set_title(_title(traj, "control inputs"), fontsize=9)
    axes[-1, 0].set_xlabel("t [s]")
    return fig


def plot_adaptive_gains(traj):
    """``beta_hat``, ``mu_hat``, ``N_hat``, ``M_hat`` and ``||Xi_hat||_F`` of (15); None for a
    baseline."""
    if not traj.proposed:
        return None
    lay = traj.layout
    sl = _stride(traj)
    panels = [
        (r"$\hat\beta_i$", traj.beta), (r"$\hat\mu_i$", traj.mu), (r"$\hat N_i$", traj.n_hat),
        (r"$\hat M_i$", traj.m_hat),
        (r"$\|\hat\Xi_{l,i}\|_F$", np.sqrt((traj.xi_lower**2).sum(axis=(2, 3)))),
        (r"$\|\hat\Xi_{r,i}\|_F$", np.sqrt((traj.xi_upper**2).sum(axis=(2, 3)))),
    ]  # fmt: skip
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True, layout="constrained")
    for ax, (label, val) in zip(axes.ravel(), panels, strict=True):
        for i, nm in enumerate(lay.follower_names):
            ax.plot(traj.t[sl], val[sl, i], lw=0.9, label=nm)
        ax.set_ylabel(label)
        _decorate(ax, traj)
    axes[0, 0].legend(fontsize=7, ncol=2)
    fig.suptitle(_title(traj, "adaptive parameters (15)"), fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def save_figure(fig, out_dir: str | Path, stem: str) -> list[Path]:
    """Write ``fig`` as ``stem.png`` and ``stem.svg`` in ``out_dir``; closes it."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.svg"]
    fig.savefig(paths[0], dpi=130)
    fig.savefig(paths[1])
    plt.close(fig)
    return paths


def write_simulation_figures(traj, out_dir: str | Path) -> list[Path]:
    """Write the standard figures of a run into ``out_dir``; returns the files written.

    ``states_s1..states_sn`` (one per component), ``controls``, and for the proposed controller
    ``observer_error`` and ``adaptive_gains``.
    """
    written: list[Path] = []
    for k in range(traj.layout.n_state):
        written += save_figure(plot_follower_states(traj, k), out_dir, f"states_s{k + 1}")
    written += save_figure(plot_controls(traj), out_dir, "controls")
    for stem, fn in (("observer_error", plot_observer_error),
                     ("adaptive_gains", plot_adaptive_gains)):
        fig = fn(traj)
        if fig is not None:
            written += save_figure(fig, out_dir, stem)
    return written
