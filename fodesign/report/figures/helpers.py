"""Shared plot helpers of the report's figures: detached matplotlib Figures (no pyplot),
line thinning, the controllers' colours, PNG/SVG output.

Figures are :class:`matplotlib.figure.Figure` objects made directly, never through pyplot: they
render with the Agg canvas on ``savefig`` and need no backend switch (importing this module
changes no global matplotlib state).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fodesign.controller_names import PID, PROPOSED, TYPE1

#: Plots keep at most this many samples per line (evenly strided), so SVGs stay small.
MAX_POINTS = 4000

#: One colour per controller of the comparison (canonical ids), and for the paper's values.
CONTROLLER_COLORS = {PROPOSED: "tab:blue", PID: "tab:orange", TYPE1: "tab:green",
                     "paper": "0.55"}  # fmt: skip


def subplots(
    nrows: int = 1,
    ncols: int = 1,
    *,
    figsize: tuple[float, float],
    layout: str = "constrained",
    **kw,
):
    """``pyplot.subplots`` without pyplot: a detached Figure and its axes."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, **kw)


def stride(traj) -> slice:
    return slice(None, None, max(1, int(np.ceil(len(traj.t) / MAX_POINTS))))


def save_figure(fig, out_dir: str | Path, stem: str) -> list[Path]:
    """Write ``fig`` as ``stem.png`` and ``stem.svg`` in ``out_dir``; closes it."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.png", out / f"{stem}.svg"]
    fig.savefig(paths[0], dpi=130)
    fig.savefig(paths[1])
    return paths


def render_figure(fig, *, dpi: int = 130) -> tuple[bytes, bytes]:
    """``fig`` as PNG and SVG bytes (for embedding); closes it."""
    png, svg = io.BytesIO(), io.BytesIO()
    fig.savefig(png, format="png", dpi=dpi)
    fig.savefig(svg, format="svg")
    return png.getvalue(), svg.getvalue()
