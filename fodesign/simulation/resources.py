"""Memory and time of a run, estimated before anything is built (issue 10: sizes first).

The solver (:func:`fodesign.fde.solve`) keeps the whole history, because the Caputo derivative
has memory. Per grid row and state it allocates ``y`` and ``f = D^alpha y`` (8 B each), the
predictor and corrector lag sums (16 B) and, while it starts them, one more row of the corrector
weights (8 B); the delay samples and running integrals add a few bytes per delayed component.
Per row and independent of the states: three kernels of ``2N+4`` weights per fractional order
with their FFT transforms (:mod:`fodesign.fde.history`). Buffers bounded by the solver's block
of ``CHUNK`` rows (the mapped d(t), tau(t) samples and their interpolation stencils) and the
CasADi Functions are a fixed part. Measured with tracemalloc on the repaired scenario (206
states; ``tests/simulate/test_resources.py`` checks the constants against a measurement):
45 B per row and state beyond the first 4096 rows, 62 B below.

With ``history="soe"`` (issue 14) the history is the solver's own estimate
``HISTORIES["soe"].memory(N, dim, n_orders, soe_tol)`` -- O(K) per state, independent of N --
and only the saved rows grow with N: the solver is handed ``save_every`` and keeps every
``save_every``-th row (plus ring buffers over the largest delay, counted in the block part).
Each saved row costs :data:`BYTES_PER_SAVED_ROW_STATE` per state (the row, its Trajectory copy
and the post-processing buffers, CasADi's included: a peak-RSS measurement, not tracemalloc);
with ``save_every = 1`` the solver also keeps every row's delay samples, as the full history.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from fodesign.errors import ResourceError
from fodesign.fde import HISTORIES
from fodesign.fde.solve import SOE_TOL

__all__ = [
    "Estimate", "check_memory", "default_memory_limit", "estimate_run", "format_bytes",
    "resolve_history",
]  # fmt: skip

#: Bytes per grid row and state: 32 (y, f, two lags) + 8 (lag start-up) + delay buffers,
#: measured 45 at 206 states; 48 leaves a margin.
BYTES_PER_STEP_STATE = 48
#: Bytes per grid row independent of the states: kernels (3 x 2 x 8 B per order), their FFT
#: transforms (2 x 2 x 16 B) and the temporaries of their evaluation.
BYTES_PER_STEP = 200
#: Rows of the solver's sample/stencil blocks (fodesign.fde.delay_samples.CHUNK) and their
#: bytes per row and state (two mapped samples, 16 B, and stencils): measured 17, estimated 24.
CHUNK_ROWS = 4096
#: Bytes per state of a short-memory run besides its history and saved rows: the delay ring
#: buffer (rows of the largest delay, 0.5 s at h = 1e-3 in the paper's models), the mapped
#: d(t), tau(t) blocks and their stencils. Measured with tracemalloc on synthetic ``repaired``
#: networks: 16 KiB at Q = 1000 (40 006 states), 17 KiB at Q = 50; 24 KiB leaves a margin.
BYTES_PER_STATE_SHORT = 24 * 1024
#: Bytes per saved row and state of a short-memory run: the solver's row (8 B), its copy in the
#: Trajectory and the post-processing of the saved rows (the controls through a mapped CasADi
#: Function, whose buffers tracemalloc does not see; the observer error). Peak RSS of
#: ``fodesign simulate`` (synthetic ``repaired``, history soe, --save-every 1, T = 2 s): 1572
#: MiB at Q = 200 and 3161 MiB at Q = 400, ~90 B per row and state in-process beyond the
#: blocks; the former 3 x 8 B estimated 624 and 1184 MiB (-60 %), 72 B gives 1719 and 3373 MiB.
BYTES_PER_SAVED_ROW_STATE = 72
#: Bytes per kept row and state of a full-history run (``fft``, ``naive``) beyond the solver's:
#: the Trajectory's copy of the row and its post-processing (the controls through the mapped
#: CasADi Function, the observer error), which tracemalloc does not see (issue 25, class 10).
#: Peak RSS of ``fodesign simulate`` (synthetic ``repaired``, Q = 200, 8006 states, history fft,
#: --no-plots): 204 MiB at 3 rows, 406 / 610 / 941 MiB at T = 0.25 / 0.5 / 1 s, i.e. 96-106 B
#: per row and state, of which the solver's 48 + 24 (blocks) are counted above; 40 covers the
#: rest: the estimate is then 1.25-1.4 x the measured growth (0.7-1.0 x the whole RSS with the
#: interpreter's ~170 MiB, which no estimate here counts). It was 72 B, 0.55-0.8 x.
BYTES_PER_KEPT_ROW_STATE = 40
BYTES_PER_CHUNK_STATE = 24
#: Fixed part (CasADi Functions, scratch of the FFT): small next to a long run.
BYTES_FIXED = 64 * 2**20
#: Solver seconds per right-hand-side evaluation, and per evaluation and state (pece with one
#: corrector makes two evaluations per step), measured on synthetic networks of 5 and 20
#: followers on one core of the shared test machine.
SECONDS_PER_EVAL = 7e-5
SECONDS_PER_EVAL_STATE = 2.2e-7
#: Solver seconds per step, state and SOE mode of ``history="soe"`` (the recurrences): measured
#: 2.5-4.2 ms per step at 40 006 states and K = 75-82 modes on the shared machine
#: (benchmarks/bench_scale.py --network); the per-evaluation constants above overstate a
#: large network's RHS (3.4 ms measured per evaluation at 40 006 states), so the total holds.
SECONDS_PER_STEP_STATE_MODE = 8.5e-10
#: The same for the compiled loop (``engine="c"``, :mod:`fodesign.fde.compiled_loop`): per
#: step, per step-state-mode (lag sums and fold in C) and per evaluation-state (the generated
#: right-hand side, the stencils prepared per block); from one measurement, repaired (206
#: states, ~106 history rows per state) over T = 50 s: 1.1 s of solver, 22 us per step.
C_SECONDS_PER_STEP = 1e-6
C_SECONDS_PER_STEP_STATE_MODE = 5e-10
C_SECONDS_PER_EVAL_STATE = 2.5e-8
#: Printed on the progress stream before a run estimated longer than this.
ANNOUNCE_AFTER = 10.0
_UNITS = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB", "ZiB", "YiB")


def format_bytes(n: float) -> str:
    """``1.43 EiB``: binary prefixes, three significant digits (beyond YiB, a power of ten)."""
    n = float(n)
    for k, unit in enumerate(_UNITS):
        if n < 1024.0 ** (k + 1) or k == len(_UNITS) - 1:
            v = n / 1024.0**k
            return f"{v:.3g} {unit}" if v < 1e4 else f"{n:.3g} B"
    return f"{n:.3g} B"  # pragma: no cover


def _format_seconds(s: float) -> str:
    if s < 120:
        return f"{s:.3g} s"
    if s < 7200:
        return f"{s / 60:.3g} min"
    if s < 2 * 86400 * 365:
        return f"{s / 3600:.3g} h"
    return f"{s / (86400 * 365):.3g} years"


@dataclass(frozen=True)
class Estimate:
    """Steps, states and the estimated peak memory (bytes) and solver time (seconds) of a run,
    with the history it assumes (``fft``, ``naive`` or ``soe``)."""

    steps: float
    states: int
    bytes: float
    seconds: float
    history: str = "fft"

    def describe(self) -> str:
        """``1.43 EiB and ~3 h for 1e+15 steps x 206 states``."""
        return (f"{format_bytes(self.bytes)} and ~{_format_seconds(self.seconds)} for "
                f"{self.steps:.3g} steps x {self.states} states")  # fmt: skip


def estimate_run(t_end: float, step: float, states: int, *, evals_per_step: float = 2.0,
                 history: str = "fft", soe_tol: float | str | None = None, save_every: int = 1,
                 n_orders: int = 1, compiled: bool = False) -> Estimate:  # fmt: skip
    """Estimate of a run of ``ceil(t_end / step)`` steps with ``states`` states.

    Pure arithmetic on floats: ``step = 1e-300`` gives an astronomically large estimate, not an
    overflow or an allocation. ``history``: ``fft``/``naive`` keep every row (the measured
    constants above); ``soe`` adds ``HISTORIES["soe"].memory`` (with ``soe_tol``, None: the
    solver's default, and ``n_orders`` distinct fractional orders) to the ``save_every``-th
    rows the solver keeps; ``compiled``: its time loop runs in C (``soe`` only).
    """
    if history not in HISTORIES:
        raise ValueError(f"history: expected one of {sorted(HISTORIES)}, got {history!r}")
    steps = math.ceil(t_end / step) if t_end / step < 1e300 else t_end / step
    rows = float(steps) + 1.0
    block = min(rows, CHUNK_ROWS) * BYTES_PER_CHUNK_STATE * states + BYTES_FIXED
    secs = rows * evals_per_step * (SECONDS_PER_EVAL + SECONDS_PER_EVAL_STATE * states)
    every = max(int(save_every), 1)  # the solver's count: every k-th row and the last one
    saved = math.floor(steps / every) + 1.0 + (1.0 if steps % every else 0.0)
    if history != "soe":
        need = (rows * (BYTES_PER_STEP_STATE * states + BYTES_PER_STEP)
                + saved * BYTES_PER_KEPT_ROW_STATE * states + block)  # fmt: skip
        return Estimate(steps=float(steps), states=int(states), bytes=need, seconds=secs,
                        history=history)  # fmt: skip
    # a rule's tolerance (soe_tol: auto) is known once the solver has the orders: estimated at
    # the default's (auto takes fewer modes at the usual steps, h >= 1e-5)
    tol = SOE_TOL if soe_tol is None or isinstance(soe_tol, str) else float(soe_tol)
    n = int(min(steps, 1e15))  # the mode count grows like log(T/h): capped, still arithmetic
    hist = float(HISTORIES["soe"].memory(n, int(states), int(n_orders), tol))
    modes = hist / (8.0 * max(int(states), 1))  # ~K + local part per state
    # the saved rows, their copy in the Trajectory and the buffers of its post-processing
    kept = saved * BYTES_PER_SAVED_ROW_STATE * states
    # every row kept: the solver also keeps every row's d(t), tau(t) samples
    # (fde.delay_samples.sample)
    full = rows * BYTES_PER_CHUNK_STATE * states if int(save_every) == 1 else 0.0
    need = hist + kept + full + BYTES_PER_STATE_SHORT * states + BYTES_FIXED
    if compiled:
        secs = rows * (
            C_SECONDS_PER_STEP
            + states
            * (modes * C_SECONDS_PER_STEP_STATE_MODE + evals_per_step * C_SECONDS_PER_EVAL_STATE)
        )
    else:
        secs += rows * states * modes * SECONDS_PER_STEP_STATE_MODE
    return Estimate(steps=float(steps), states=int(states), bytes=need, seconds=secs,
                    history="soe")  # fmt: skip


def resolve_history(history: str, limit: float, estimate) -> str:
    """The history of a run: ``auto`` is ``fft`` when ``estimate("fft")`` fits ``limit`` bytes,
    else ``soe``; any other name is kept. ``estimate(name) -> Estimate``."""
    if history != "auto":
        return history
    return "fft" if estimate("fft").bytes <= limit else "soe"


def default_memory_limit() -> int:
    """Half of the machine's physical memory (``os.sysconf``), or 8 GiB where it is unknown."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        total = 0
    return int(total // 2) if total > 0 else 8 * 2**30


def check_memory(est: Estimate, limit: float, *, field: str,
                 short_memory: Estimate | None = None) -> None:  # fmt: skip
    """Refuse a run whose estimate exceeds ``limit`` bytes (:class:`ResourceError` on ``field``).

    ``short_memory``: the same run with ``history="soe"``; when it fits, the message names
    ``history: soe`` as the way out (issue 14).
    """
    if est.bytes > limit:
        way_out = ""
        if short_memory is not None and short_memory.bytes <= limit:
            way_out = (f"; with the short-memory history it needs "
                       f"{format_bytes(short_memory.bytes)}: set 'history: soe' under "
                       f"'simulation:' (or --history soe)")  # fmt: skip
        raise ResourceError(field, (
            f"needs {format_bytes(est.bytes)} for {est.steps:.3g} steps x {est.states} states; "
            f"at most {format_bytes(limit)} (raise memory_limit, or --max-memory GB, to allow)"
            f"{way_out}"
        ))  # fmt: skip
