"""Closed-loop simulation: a scenario and a controller in, a :class:`Trajectory` out.

``simulate(scenario)`` integrates the whole network of section 3 -- follower plants (4)-(5)
with their delays, faults and uncertainties, the fractional Lorenz leaders (40), the
distributed observers (6)-(7), the control law (9) and the adaptive laws (15)-(17) -- with the
Caputo solver :func:`fodesign.fde.solve` on a uniform grid.

Controllers (``controller=``)
-----------------------------
``"symbolic"``
    Fast path: the network's assembled CasADi right-hand side, one buffered Function call per
    evaluation; ``method="trapezoid"`` gets the CasADi Jacobian ``jac_y``.
``"c"``
    ``codegen.compile_controller(scenario, i)`` for each follower (imported lazily), run through
    the per-follower interface below. Same law, so the trapezoid uses the symbolic ``jac_y``.
a sequence of ``Q`` callables
    The one interface through which any external controller is called: follower ``i``'s
    callable takes the named inputs of :func:`fodesign.symbolic.follower_controller` as keyword
    arguments and returns a mapping of its named outputs; at each evaluation
    ``dy = model.assemble(model.rhs_plant(t, y, y_d, z, u), outs)`` with the ``u`` of every
    follower stacked (:class:`fodesign.symbolic.NetworkModel`). :func:`casadi_controller` wraps a
    CasADi Function (e.g. ``follower_controller(scenario, i)``) as such a callable.
    The trapezoid falls back to forward-difference Jacobians here. When every callable also
    offers the flat protocol of :mod:`fodesign.flat_controllers` (``call_into`` and its flat
    layouts, as the compiled controllers do), the same entries are moved by precomputed index
    arrays instead: same trajectory, a ~20x cheaper right-hand side.
``"pid"``, ``"type1"`` or a :class:`fodesign.baselines.Baseline`
    The comparison controllers of section 5.2 (:mod:`fodesign.baselines`), tracking the
    containment reference ``r_i = sum_k xi_ik v_k`` with integer-order (alpha = 1) states.

Blow-up: the first non-finite value, or one beyond ``scenario.simulation.blowup_bound``, stops the
run; the :class:`Trajectory` keeps every step computed before it and a :class:`BlowUpRecord`
naming time, agent and variable, with the plant term that dominated the last good step.

Threads: the solver's block products are small, and multi-threaded OpenBLAS made them ~50x slower
on a shared 2-core machine (``benchmarks/bench_fde.py``). ``simulate`` limits BLAS to one
thread through ``threadpoolctl`` when that is installed; ``import fodesign`` sets
``OPENBLAS_NUM_THREADS=1`` unless the caller chose a value before numpy was loaded.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from fodesign.errors import ScenarioError
from fodesign.fde import solve
from fodesign.flat_controllers import flat_controllers
from fodesign.scenario.model import Scenario
from fodesign.symbolic.controller import CONTROLLER_INPUTS, in_neighbors
from fodesign.symbolic.network import ADAPTIVE_VARIABLES, Layout, NetworkModel, build_network

__all__ = [
    "BlowUpRecord", "CONTROLLERS", "Trajectory", "casadi_controller", "hull_weights",
    "laplacian_blocks", "load_trajectory", "simulate", "text_progress",
]  # fmt: skip

#: Names accepted by ``simulate(controller=...)`` (besides callables and Baseline objects).
CONTROLLERS = ("symbolic", "c", "pid", "type1")
METHODS = ("pece", "trapezoid")
WINDOW_POLICIES = ("error", "abs", "clip")
#: Expanding the MX network to SX makes each call ~30% cheaper; its build grows with Q.
EXPAND_UP_TO = 200
TRAJECTORY_FORMAT = 1


# ----------------------------------------------------------------------------- CasADi calls
class _Buffered:
    """Numeric evaluation of a CasADi Function through ``Function.buffer()``.

    ~14 us per call instead of ~80 us for ``fn(*args)`` with numpy arguments. Outputs are
    densified, so structural zeros come back as zeros. The returned arrays are reused by the
    next call: copy what must survive it.
    """

    def __init__(self, fn: ca.Function) -> None:
        ins = fn.mx_in()
        outs = fn.call(ins)
        if any(not fn.sparsity_out(k).is_dense() for k in range(fn.n_out())):
            fn = ca.Function(
                f"{fn.name()}_dense", ins, [ca.densify(o) for o in outs],
                fn.name_in(), fn.name_out(),
            )  # fmt: skip
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(k)) for k in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(k)) for k in range(fn.n_out())]
        self._buf, self._trig = fn.buffer()  # the buffer must outlive every trigger call
        for k, a in enumerate(self.args):
            self._buf.set_arg(k, memoryview(a))
        for k, r in enumerate(self.res):
            self._buf.set_res(k, memoryview(r))

    def __call__(self, *args) -> list[np.ndarray]:
        for dst, a in zip(self.args, args, strict=True):
            dst[:] = a
        self._trig()
        return self.res


#: Rows per mapped call when a Function is evaluated over saved trajectories (bounded maps:
#: building a T-wide map and converting T-wide DMs cost more than the evaluation itself).
MAP_CHUNK = 4096


def _map_rows(fn: ca.Function, rows: Sequence[np.ndarray], out: int = 0) -> np.ndarray:
    """Output ``out`` of ``fn`` at each row of its inputs ``rows[k]`` (T, nnz_k): (T, size)."""
    T = len(rows[0])
    chunk = max(1, min(T, MAP_CHUNK))
    call = _Buffered(fn.map(chunk))
    res = np.empty((T, call.res[out].size // chunk))
    for a in range(0, T, chunk):
        b = min(T, a + chunk)
        # column-major (nnz, chunk) map inputs are the rows, C-ordered; the last chunk is
        # padded with its last row (those columns are discarded)
        args = [np.concatenate([r[a:b], np.repeat(r[b - 1 : b], chunk - (b - a), axis=0)])
                if b - a < chunk else r[a:b] for r in rows]
        res[a:b] = call(*[np.ascontiguousarray(x).ravel() for x in args])[out].reshape(
            chunk, -1)[: b - a]
    return res


class _CasadiController:
    """A CasADi controller Function called with named keyword inputs, returning named outputs."""

    def __init__(self, fn: ca.Function) -> None:
        missing = [k for k in CONTROLLER_INPUTS if k not in fn.name_in()]
        if missing:
            raise ValueError(f"fn: expected inputs {list(CONTROLLER_INPUTS)}, missing {missing}")
        self._order = [fn.name_in().index(k) for k in CONTROLLER_INPUTS]
        self._call = _Buffered(fn)
        self._names = list(self._call.fn.name_out())

    def __call__(self, **inputs: np.ndarray) -> dict[str, np.ndarray]:
        args: list[Any] = [None] * len(self._order)
        for name, pos in zip(CONTROLLER_INPUTS, self._order, strict=True):
            args[pos] = inputs[name]
        res = self._call(*args)
        return dict(zip(self._names, res, strict=True))


def casadi_controller(fn: ca.Function) -> Callable[..., dict[str, np.ndarray]]:
    """Wrap a per-follower CasADi controller as a callable of the simulator's interface.

    Parameters
    ----------
    fn : casadi.Function
        With the named inputs :data:`~fodesign.symbolic.CONTROLLER_INPUTS` and outputs
        :data:`~fodesign.symbolic.CONTROLLER_OUTPUTS`, e.g.
        ``follower_controller(scenario, i)`` (observer (6), law (9), adaptive laws (15)).

    Returns
    -------
    callable
        ``ctrl(**inputs) -> {name: array}``, evaluated through ``Function.buffer()``; the
        returned arrays are overwritten by the next call.
    """
    if not isinstance(fn, ca.Function):
        raise TypeError(f"fn: expected a casadi.Function, got {type(fn).__name__}")
    return _CasadiController(fn)


# ----------------------------------------------------------------------------- graph pieces
def laplacian_blocks(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Dense ``Omega_1`` (Q x Q) and ``Omega_2`` (Q x R) of Lemma 6 from the scenario's edges."""
    q, r = scenario.n_followers, scenario.n_leaders
    om1, om2 = np.zeros((q, q)), np.zeros((q, r))
    for i in range(q):
        nb = in_neighbors(scenario, i)
        om1[i, i] = sum(nb.follower_weights) + sum(nb.leader_weights)
        for j, w in zip(nb.followers, nb.follower_weights, strict=True):
            om1[i, j] -= w
        for k, w in zip(nb.leaders, nb.leader_weights, strict=True):
            om2[i, k] -= w
    return om1, om2


def hull_weights(scenario: Scenario) -> np.ndarray:
    """Containment weights ``xi = -Omega_1^{-1} Omega_2`` (Q x R; rows >= 0, summing to 1).

    The reference of follower ``i`` is ``sum_k xi_ik v_k`` (Lemma 6, eq. (24)).
    """
    om1, om2 = laplacian_blocks(scenario)
    try:
        return -np.linalg.solve(om1, om2)
    except np.linalg.LinAlgError:
        raise ScenarioError(
            "topology.edges",
            "expected every follower to be reachable from a leader (Omega_1 invertible, "
            "Assumption 1), got a singular Omega_1",
        ) from None


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class BlowUpRecord:
    """Where and why a run stopped early.

    ``t`` is the time of the rejected step, ``index`` the flat state index, ``name`` its
    readable name (``"F4.s1"``), ``reason`` ``"non-finite"``, ``"bound"`` or ``"newton"``
    (:class:`fodesign.fde.BlowUp`; for ``"newton"`` the state shown is the one that grew fastest
    relative to its size over the last good step, and ``value`` its last good value).
    ``t_last`` is the last saved time. ``term``/``term_value``: for a plant state, the largest
    of the plant's right-hand-side terms (4)-(5) ``A s``, ``g_delayed``, ``z`` (distributed
    delay), ``g_unknown``, ``u_F``, ``uncertainty`` in that component at the last good step
    (all six in ``terms``).
    """

    t: float
    index: int
    agent: str
    variable: str
    name: str
    value: float
    reason: str
    t_last: float
    term: str | None = None
    term_value: float | None = None
    terms: Mapping[str, float] = field(default_factory=dict)

    @property
    def message(self) -> str:
        what = {
            "non-finite": "is non-finite",
            "bound": f"exceeds the blow-up bound ({self.value:.3g})",
            "newton": f"escapes (implicit step has no solution; last value {self.value:.3g})",
        }.get(self.reason, self.reason)
        extra = f" (largest term: {self.term} = {self.term_value:.3g})" if self.term else ""
        return f"blow-up at t = {self.t:.4g} s: {self.name} {what}{extra}"


def _layout_dict(lay: Layout) -> dict:
    return {
        "n_followers": lay.n_followers, "n_leaders": lay.n_leaders, "n_state": lay.n_state,
        "n_rules": lay.n_rules, "follower_names": list(lay.follower_names),
        "leader_names": list(lay.leader_names),
    }  # fmt: skip


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated run (possibly cut short by a blow-up).

    Attributes
    ----------
    t : ndarray (T,)
        Saved times (every ``options["save_every"]``-th step and the last one computed).
    y : ndarray (T, dim)
        States. Columns ``[0, layout.n_physical)`` are plants and leaders in the
        :class:`~fodesign.symbolic.Layout` of the symbolic network. For the proposed controller
        the rest is observers and adaptive states in that Layout (``dim = layout.size``); for a
        baseline, its own states, named by ``state_names`` (``"F1.int1"`` ...).
    layout : Layout
    controller : str
        ``"symbolic"``, ``"c"``, ``"callables"``, ``"pid"``, ``"type1"`` or a baseline's name.
    controls : ndarray (T, Q, n)
        Commanded ``u_i`` of (9) (before the actuator fault), recomputed from the saved states
        by the same controller.
    observer_error : ndarray (T,) or None
        ``||Ytil(t)||`` of (13), ``Ytil = (Omega_1 x I) Upsilon + (Omega_2 x I) v``; None for a
        baseline (no observer).
    blowup : BlowUpRecord or None
    options : dict
        Solver and controller options of the run.
    wall_time : float
        Seconds spent in the solver (building the model excluded).
    scenario : Scenario or None
        The scenario (rebuilt from its source text by :func:`load_trajectory`).
    state_names : tuple of str
        Names of the controller-state columns of a baseline run (empty for the proposed one).
    """

    t: np.ndarray
    y: np.ndarray
    layout: Layout
    controller: str
    controls: np.ndarray
    observer_error: np.ndarray | None
    blowup: BlowUpRecord | None
    options: dict
    wall_time: float
    scenario: Scenario | None = field(default=None, repr=False)
    state_names: tuple[str, ...] = ()

    # -- views ---------------------------------------------------------------------------------
    @property
    def proposed(self) -> bool:
        """True for the paper's controller (observer and adaptive states in ``y``)."""
        return not self.state_names

    @property
    def followers(self) -> np.ndarray:
        """``s_i(t)``, shape (T, Q, n)."""
        lay = self.layout
        return self.y[:, : lay.leader_offset].reshape(-1, lay.n_followers, lay.n_state)

    @property
    def leaders(self) -> np.ndarray:
        """``v_k(t)``, shape (T, R, n)."""
        lay = self.layout
        return self.y[:, lay.leader_offset : lay.observer_offset].reshape(
            -1, lay.n_leaders, lay.n_state
        )

    @property
    def observers(self) -> np.ndarray | None:
        """``Upsilon_i(t)`` of (6), shape (T, Q, n); None for a baseline."""
        if not self.proposed:
            return None
        lay = self.layout
        return self.y[:, lay.observer_offset : lay.adaptive_offset].reshape(
            -1, lay.n_followers, lay.n_state
        )

    def _adaptive(self) -> np.ndarray | None:
        if not self.proposed:
            return None
        lay = self.layout
        return self.y[:, lay.adaptive_offset :].reshape(-1, lay.n_followers, lay.n_adaptive)

    def _scalar_gain(self, k: int) -> np.ndarray | None:
        a = self._adaptive()
        return None if a is None else a[:, :, k]

    @property
    def beta(self) -> np.ndarray | None:
        """``beta_hat_i`` of (9), (15), shape (T, Q)."""
        return self._scalar_gain(0)

    @property
    def mu(self) -> np.ndarray | None:
        """``mu_hat_i`` of (6), (9), (15), shape (T, Q)."""
        return self._scalar_gain(1)

    @property
    def n_hat(self) -> np.ndarray | None:
        """``N_hat_i`` (the Q-hat of (9), NOTATION 2), shape (T, Q)."""
        return self._scalar_gain(2)

    @property
    def m_hat(self) -> np.ndarray | None:
        """``M_hat_i`` of (6), (9), (15), shape (T, Q)."""
        return self._scalar_gain(3)

    def _xi(self, lower: bool) -> np.ndarray | None:
        a = self._adaptive()
        if a is None:
            return None
        lay = self.layout
        rn = lay.n_rules * lay.n_state
        blk = a[:, :, 4 : 4 + rn] if lower else a[:, :, 4 + rn : 4 + 2 * rn]
        return blk.reshape(a.shape[0], lay.n_followers, lay.n_rules, lay.n_state)

    @property
    def xi_lower(self) -> np.ndarray | None:
        """``Xi_hat_l`` of (9), (15), shape (T, Q, rules, n)."""
        return self._xi(True)

    @property
    def xi_upper(self) -> np.ndarray | None:
        """``Xi_hat_r`` of (9), (15), shape (T, Q, rules, n)."""
        return self._xi(False)

    @property
    def baseline_states(self) -> np.ndarray | None:
        """A baseline's own states, shape (T, Q, m) (names: ``state_names``); None otherwise."""
        if self.proposed:
            return None
        q = self.layout.n_followers
        return self.y[:, self.layout.n_physical :].reshape(len(self.t), q, -1)

    @cached_property
    def containment_error(self) -> np.ndarray:
        """``dist(s_i(t), Co{v_k(t)})`` (eqs. (11)-(12)), shape (T, Q)."""
        from fodesign.metrics import hull_distance

        lead = self.leaders
        return np.stack(
            [hull_distance(self.followers[:, i, :], lead) for i in range(self.layout.n_followers)],
            axis=1,
        )

    # -- persistence ---------------------------------------------------------------------------
    def metadata(self) -> dict:
        """What :meth:`save` records besides the arrays."""
        sc = self.scenario
        return {
            "format": TRAJECTORY_FORMAT,
            "controller": self.controller,
            "options": self.options,
            "wall_time": self.wall_time,
            "layout": _layout_dict(self.layout),
            "state_names": list(self.state_names),
            "blowup": None if self.blowup is None else _blowup_dict(self.blowup),
            "scenario_name": None if sc is None else sc.name,
            "scenario_source": None if sc is None else sc.source,
            "scenario_hash": None if sc is None else sc.hash,
            "versions": package_versions(),
        }

    def save(self, path: str | Path) -> Path:
        """Write ``t``, ``y``, ``controls``, ``observer_error`` and the metadata to ``.npz``.

        The metadata (JSON in the ``meta`` entry) holds the scenario source text and its
        SHA-256, the options, the blow-up record and the versions of fodesign, numpy, scipy,
        casadi and Python. Written through a temporary file, so a failure leaves nothing.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(
                ".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"t": self.t, "y": self.y, "controls": self.controls,
                  "meta": np.array(json.dumps(self.metadata(), allow_nan=True))}  # fmt: skip
        if self.observer_error is not None:
            arrays["observer_error"] = self.observer_error
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **arrays)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path


def _blowup_dict(b: BlowUpRecord) -> dict:
    return {
        "t": b.t, "index": b.index, "agent": b.agent, "variable": b.variable, "name": b.name,
        "value": b.value, "reason": b.reason, "t_last": b.t_last, "term": b.term,
        "term_value": b.term_value, "terms": dict(b.terms), "message": b.message,
    }  # fmt: skip


def package_versions() -> dict[str, str]:
    """Versions of fodesign, numpy, scipy, casadi and Python (recorded with every run)."""
    import scipy

    import fodesign

    return {"fodesign": fodesign.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "casadi": ca.__version__,
            "python": platform.python_version()}  # fmt: skip


def load_trajectory(path: str | Path) -> Trajectory:
    """Read a :meth:`Trajectory.save` file; the scenario is rebuilt from its stored source.

    Raises
    ------
    ValueError
        If the file is not a fodesign trajectory or its scenario source does not match its
        recorded hash.
    """
    from fodesign.scenario.load import parse_yaml, scenario_from_data
    from fodesign.symbolic.network import Layout as _Layout

    with np.load(Path(path), allow_pickle=False) as d:
        if "meta" not in d or "t" not in d or "y" not in d:
            raise ValueError(f"path: expected a fodesign trajectory .npz, got {str(path)!r}")
        meta = json.loads(str(d["meta"]))
        t, y, controls = d["t"], d["y"], d["controls"]
        obs_err = d["observer_error"] if "observer_error" in d else None
    lay = meta["layout"]
    layout = _Layout(
        n_followers=lay["n_followers"], n_leaders=lay["n_leaders"], n_state=lay["n_state"],
        n_rules=lay["n_rules"], follower_names=tuple(lay["follower_names"]),
        leader_names=tuple(lay["leader_names"]),
    )  # fmt: skip
    scenario = None
    src = meta.get("scenario_source")
    if src:
        scenario = scenario_from_data(parse_yaml(src), source=src)
        if scenario.hash != meta.get("scenario_hash"):
            raise ValueError("scenario_source: expected text matching scenario_hash, got another")
    b = meta.get("blowup")
    blow = None
    if b is not None:
        blow = BlowUpRecord(
            t=b["t"], index=b["index"], agent=b["agent"], variable=b["variable"], name=b["name"],
            value=b["value"], reason=b["reason"], t_last=b["t_last"], term=b["term"],
            term_value=b["term_value"], terms=b.get("terms", {}),
        )  # fmt: skip
    return Trajectory(
        t=t, y=y, layout=layout, controller=meta["controller"], controls=controls,
        observer_error=obs_err, blowup=blow, options=meta["options"],
        wall_time=meta["wall_time"], scenario=scenario, state_names=tuple(meta["state_names"]),
    )  # fmt: skip


# ----------------------------------------------------------------------------- helpers
def text_progress(stream=None, *, delay: float = 2.0, width: int = 30) -> Callable[[float], None]:
    """A ``progress(fraction)`` callback drawing a one-line bar on ``stream`` (stderr).

    Nothing is drawn during the first ``delay`` seconds, so short runs stay quiet; the line is
    finished with a newline when the fraction reaches 1.
    """
    stream = sys.stderr if stream is None else stream
    start = time.perf_counter()
    state = {"drawn": False}

    def progress(frac: float) -> None:
        el = time.perf_counter() - start
        if el < delay and not state["drawn"]:
            return
        state["drawn"] = True
        frac = min(max(float(frac), 0.0), 1.0)
        fill = int(round(width * frac))
        eta = el * (1.0 - frac) / frac if frac > 0 else float("nan")
        stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {100 * frac:5.1f}%  "
                     f"{el:6.1f} s elapsed, ~{eta:5.1f} s left")  # fmt: skip
        if frac >= 1.0:
            stream.write("\n")
        stream.flush()

    return progress


@contextlib.contextmanager
def _single_thread_blas():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ScenarioError(name, f"expected a positive number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ScenarioError(name, f"expected a positive finite number, got {v:g}")
    return v


def _choice(name: str, value: Any, choices: Sequence[str]) -> str:
    if value not in choices:
        raise ScenarioError(name, f"expected one of {list(choices)}, got {value!r}")
    return value


@dataclass(frozen=True, eq=False)
class _Loop:
    """Right-hand side and its companions, ready for :func:`fodesign.fde.solve`."""

    f: Callable
    jac: Callable | None
    delay: Callable | None
    window: Callable | None
    g: Callable | None
    alpha: np.ndarray
    y0: np.ndarray
    n_physical: int
    controls: Callable[[np.ndarray, np.ndarray], np.ndarray]  # (t (T,), y (T, dim)) -> (T, Q n)
    name: Callable[[int], tuple[str, str, str]]  # index -> (agent, variable, readable name)
    state_names: tuple[str, ...] = ()


def _time_function(fn: ca.Function, has: np.ndarray) -> Callable | None:
    """``t -> d(t)`` or ``tau(t)`` (per component), cached on ``t``, with ``.grid(ts)``: the values
    at many times in one mapped call (the solver samples the whole grid before its loop)."""
    if not np.any(has):
        return None
    call = _Buffered(fn)
    cache = {"t": None, "v": None}

    def value(t: float) -> np.ndarray:
        if cache["t"] != t:
            cache["v"] = call(t)[0].copy()
            cache["t"] = t
        return cache["v"]

    maps: dict[int, _Buffered] = {}

    def grid(ts: np.ndarray) -> np.ndarray:
        # the solver samples d(t), tau(t) on the whole grid: one mapped call per chunk of times
        # (column-major (dim, n) output = row-major (n, dim))
        n = len(ts)
        if n not in maps:
            maps[n] = _Buffered(fn.map(n))
        return maps[n](ts)[0].reshape(n, -1).copy()

    value.grid = grid  # type: ignore[attr-defined]  (fodesign.fde.solve looks for it)
    return value


def _vector_function(fn: ca.Function) -> Callable:
    call = _Buffered(fn)

    def value(y: np.ndarray) -> np.ndarray:
        return call(y)[0].copy()

    return value


def _network_companions(model: NetworkModel):
    delay = _time_function(model.delay, model.has_delay)
    window = _time_function(model.window, model.has_window)
    g = _vector_function(model.g) if window is not None else None
    return delay, window, g


def _jacobian(jfun: ca.Function, dim: int) -> Callable:
    # buffered: ~0.1 ms per dense 206x206 Jacobian instead of ~2-3 ms through .full()
    call = _Buffered(jfun)
    zero = np.zeros(dim)

    def jac(t, y, yd=None, z=None):
        res = call(t, y, y if yd is None else yd, zero if z is None else z)[0]
        return res.reshape((dim, dim), order="F").copy()  # CasADi is column-major

    return jac


def _locator(model: NetworkModel):
    def name(index: int) -> tuple[str, str, str]:
        loc = model.layout.locate(index)
        return loc.agent, loc.variable, loc.name

    return name


def _proposed_controls(scenario: Scenario, model: NetworkModel, callables=None):
    """``(t, Y) -> U`` of (9) over saved states: symbolic law mapped over T, or a loop."""
    from fodesign.symbolic.controller import controller_law, follower_controller

    lay = model.layout
    q, n = lay.n_followers, lay.n_state

    def gather(t: np.ndarray, Y: np.ndarray, i: int) -> dict[str, np.ndarray]:
        nb = model.neighbors[i]
        cols = {
            "s": Y[:, lay.plant(i)], "obs": Y[:, lay.observer(i)],
            **{v: Y[:, lay.adaptive(i, v)] for v in ADAPTIVE_VARIABLES},
            "obs_neighbors": np.concatenate(
                [Y[:, lay.observer(j)] for j in nb.followers] or [np.zeros((len(Y), 0))], axis=1),
            "leaders": np.concatenate(
                [Y[:, lay.leader(k)] for k in nb.leaders] or [np.zeros((len(Y), 0))], axis=1),
            "t": t[:, None],
        }  # fmt: skip
        return cols

    if callables is None:
        law = controller_law(scenario)
        funs = [follower_controller(scenario, i, law=law) for i in range(q)]

        def controls(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
            U = np.empty((len(t), q, n))
            for i, fn in enumerate(funs):
                cols = gather(t, Y, i)
                U[:, i, :] = _map_rows(fn, [cols[k] for k in fn.name_in()],
                                       fn.name_out().index("u"))
            return U

        return controls

    def controls_loop(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        U = np.empty((len(t), q, n))
        for i, ctrl in enumerate(callables):
            cols = gather(t, Y, i)
            for m in range(len(t)):
                out = ctrl(**{k: v[m] for k, v in cols.items()})
                U[m, i, :] = np.asarray(out["u"], dtype=float).ravel()
        return U

    return controls_loop


def _symbolic_loop(scenario: Scenario, model: NetworkModel, method: str) -> _Loop:
    rhs = _Buffered(model.rhs)

    def f(t, y, yd=None, z=None):
        if yd is None:
            yd = y
        res = rhs(t, y, yd, 0.0 if z is None else z)
        return res[0].copy()

    delay, window, g = _network_companions(model)
    jac = _jacobian(model.jac_y, model.layout.size) if method == "trapezoid" else None
    return _Loop(f=f, jac=jac, delay=delay, window=window, g=g, alpha=np.asarray(model.alpha),
                 y0=np.asarray(model.y0), n_physical=model.layout.n_physical,
                 controls=_proposed_controls(scenario, model), name=_locator(model))  # fmt: skip


def _callable_loop(
    scenario: Scenario, model: NetworkModel, callables: Sequence[Callable], jac_fn
) -> _Loop:
    lay = model.layout
    plant = _Buffered(model.rhs_plant)
    rng = range(lay.n_followers)
    flat = flat_controllers(model, callables)

    def f(t, y, yd=None, z=None):
        if yd is None:
            yd = y
        outs = [callables[i](**model.controller_args(t, y, i)) for i in rng]
        u = np.concatenate([np.asarray(o["u"], dtype=float).ravel() for o in outs])
        return model.assemble(plant(t, y, yd, 0.0 if z is None else z, u)[0], outs)

    def f_flat(t, y, yd=None, z=None):
        # the same entries as f, read and written through index arrays (fodesign.flat_controllers)
        if yd is None:
            yd = y
        flat.evaluate(t, y)
        dy = np.empty(lay.size)
        dy[: lay.n_physical] = plant(t, y, yd, 0.0 if z is None else z, flat.u())[0]
        flat.states_into(dy)
        return dy

    delay, window, g = _network_companions(model)
    controls = _proposed_controls(scenario, model, callables) if flat is None else flat.controls
    return _Loop(f=f if flat is None else f_flat, jac=jac_fn, delay=delay, window=window, g=g,
                 alpha=np.asarray(model.alpha), y0=np.asarray(model.y0),
                 n_physical=lay.n_physical, controls=controls, name=_locator(model))  # fmt: skip


def _baseline_loop(scenario: Scenario, baseline, faults: bool, method: str) -> _Loop:
    from fodesign.baselines.base import baseline_network

    bm = baseline_network(scenario, baseline, faults=faults)
    rhs = _Buffered(bm.rhs)

    def f(t, y, yd=None, z=None):
        if yd is None:
            yd = y
        return rhs(t, y, yd, 0.0 if z is None else z)[0].copy()

    delay = _time_function(bm.delay, bm.has_delay)
    window = _time_function(bm.window, bm.has_window)
    g = _vector_function(bm.g) if window is not None else None
    jac = _jacobian(bm.jac_y, bm.size) if method == "trapezoid" else None

    def controls(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        lay = bm.layout
        U = _map_rows(bm.controls, [t[:, None], Y])
        return U.reshape(len(t), lay.n_followers, lay.n_state)

    return _Loop(f=f, jac=jac, delay=delay, window=window, g=g, alpha=bm.alpha, y0=bm.y0,
                 n_physical=bm.layout.n_physical, controls=controls, name=bm.locate,
                 state_names=bm.state_names)  # fmt: skip


def _compiled_controllers(scenario: Scenario) -> list[Callable]:
    try:
        import codegen
    except ImportError as exc:
        raise ScenarioError(
            "controller",
            f"expected the codegen package for controller='c' (CasADi -> C), got "
            f"ImportError: {exc}",
        ) from None
    compile_controller = getattr(codegen, "compile_controller", None)
    if compile_controller is None:
        raise ScenarioError(
            "controller", "expected codegen.compile_controller for controller='c', got none"
        )
    return [compile_controller(scenario, i) for i in range(scenario.n_followers)]


# ----------------------------------------------------------------------------- blow-up terms
def _interp_rows(t_grid: np.ndarray, Y: np.ndarray, s: float, y0: np.ndarray) -> np.ndarray:
    if s <= 0.0:
        return y0
    return np.array([np.interp(s, t_grid, Y[:, j]) for j in range(Y.shape[1])])


def _plant_terms(
    scenario: Scenario, model: NetworkModel, i: int, t: np.ndarray, Y: np.ndarray,
    u: np.ndarray, window_policy: str,
) -> dict[str, np.ndarray]:
    """The six right-hand-side terms of follower ``i``'s plant (4)-(5) at the last row of Y."""
    from fodesign.scenario.expr import state_symbols, to_casadi
    from fodesign.scenario.expr import t as tsym
    from fodesign.symbolic.agents import fault_expression, integrand_function

    fol = scenario.followers[i]
    n = scenario.n_state
    lay = model.layout
    S = Y[:, lay.plant(i)]
    tm, s = float(t[-1]), S[-1]
    syms = state_symbols("s", n)

    def vec(exprs, values, time):
        mp = {sym: float(values[k]) for k, sym in enumerate(syms)} | {tsym: time}
        return np.array([float(ca.evalf(to_casadi(e, mp))) for e in exprs])

    d = float(ca.evalf(to_casadi(fol.delay, {tsym: tm})))
    sd = _interp_rows(t, S, tm - d, fol.initial)
    tau = float(ca.evalf(to_casadi(fol.window, {tsym: tm})))
    if tau < 0.0:
        tau = abs(tau) if window_policy == "abs" else 0.0
    gi = integrand_function(fol, n)
    G = np.asarray(gi.map(len(t))(ca.DM(S.T))).T  # (T, n)
    cum = np.concatenate([np.zeros((1, n)), np.cumsum(0.5 * np.diff(t)[:, None]
                                                      * (G[1:] + G[:-1]), axis=0)])
    lo = tm - tau
    if lo >= 0.0:
        z = cum[-1] - np.array([np.interp(lo, t, cum[:, k]) for k in range(n)])
    else:  # constant history before 0
        z = cum[-1] + (-lo) * G[0]
    tt, uu = ca.SX.sym("t"), ca.SX.sym("u", n)
    uf = ca.Function("uf", [tt, uu], [fault_expression(fol.faults, tt, uu) if model.faults
                                      else uu])  # fmt: skip
    return {
        "A s": np.asarray(fol.A) @ s,
        "g_delayed": vec(fol.g_delayed, sd, tm),
        "z": z,
        "g_unknown": vec(fol.g_unknown, s, tm),
        "u_F": np.asarray(uf(tm, u)).ravel(),
        "uncertainty": vec(fol.uncertainty, s, tm),
    }


def _blowup_record(scenario, model, loop, blow, t, Y, U, window_policy) -> BlowUpRecord:
    index, value = int(blow.index), float(blow.value)
    if blow.reason == "newton" and len(Y) >= 2:
        # the solver reports the largest residual of the failed Newton iteration, which past an
        # escape can sit anywhere; the escaping state is the one growing fastest, relatively
        with np.errstate(all="ignore"):
            rate = np.abs(Y[-1] - Y[-2]) / (1.0 + np.abs(Y[-2]))
        index = int(np.argmax(np.nan_to_num(rate, nan=np.inf)))
        value = float(Y[-1, index])
    agent, variable, name = loop.name(index)
    rec = dict(t=float(blow.t), index=index, agent=agent, variable=variable, name=name,
               value=value, reason=blow.reason, t_last=float(t[-1]))  # fmt: skip
    if variable == "s" and model is not None and len(t) >= 2:
        i = list(model.layout.follower_names).index(agent)
        k = index - model.layout.plant(i).start
        try:
            with np.errstate(all="ignore"):
                terms = _plant_terms(scenario, model, i, t, Y, U[-1, i], window_policy)
            comp = {kk: float(v[k]) for kk, v in terms.items()}
            big = max(comp, key=lambda kk: abs(comp[kk]) if math.isfinite(comp[kk]) else math.inf)
            rec.update(term=big, term_value=comp[big], terms=comp)
        except (ValueError, RuntimeError, OverflowError):  # diagnosis only: never fail the run
            pass
    return BlowUpRecord(**rec)


# ----------------------------------------------------------------------------- simulate
def simulate(
    scenario: Scenario,
    *,
    controller: str | Sequence[Callable] | Any = "symbolic",
    faults: bool = True,
    t_end: float | None = None,
    step: float | None = None,
    method: str | None = None,
    correctors: int | None = None,
    window_policy: str | None = None,
    save_every: int = 1,
    progress: Callable[[float], Any] | None = None,
) -> Trajectory:
    """Simulate the closed loop of ``scenario`` (eqs. (4)-(9), (13), (15)-(17)).

    Parameters
    ----------
    scenario : Scenario
    controller : str, sequence of callables or Baseline
        ``"symbolic"`` (default), ``"c"``, ``"pid"``, ``"type1"``, ``Q`` per-follower callables
        with the named-input interface, or a :class:`fodesign.baselines.Baseline` (module
        docstring).
    faults : bool
        Apply the followers' actuator fault windows (``False``: the fault-free comparison).
    t_end, step, method, correctors, window_policy
        Override ``scenario.simulation`` (``method``: ``"pece"`` or ``"trapezoid"``;
        ``window_policy`` for a negative ``tau(t)``: ``"error"``, ``"abs"``, ``"clip"``).
    save_every : int
        Keep every ``save_every``-th step (and the last computed one) in the Trajectory; the
        solver still uses every step. For long runs, to keep files small.
    progress : callable, optional
        ``progress(fraction)`` about every 1% of the steps (e.g. :func:`text_progress`).

    Returns
    -------
    Trajectory
        Cut at the first blow-up (``trajectory.blowup`` then says where and why).

    Raises
    ------
    ScenarioError
        For an invalid option (the field names it), or ``controller="c"`` without codegen.
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    sim = scenario.simulation
    t_end = _positive("t_end", sim.t_end if t_end is None else t_end)
    h = _positive("step", sim.step if step is None else step)
    if h > t_end:
        raise ScenarioError("step", f"expected a step <= t_end ({t_end:g}), got {h:g}")
    method = _choice("method", sim.method if method is None else method, METHODS)
    policy = _choice("window_policy", sim.window_policy if window_policy is None
                     else window_policy, WINDOW_POLICIES)  # fmt: skip
    corr = sim.correctors if correctors is None else correctors
    if isinstance(corr, bool) or not isinstance(corr, int | np.integer) or corr < 1:
        raise ScenarioError("correctors", f"expected an integer >= 1, got {corr!r}")
    if isinstance(save_every, bool) or not isinstance(save_every, int | np.integer) \
            or save_every < 1:
        raise ScenarioError("save_every", f"expected an integer >= 1, got {save_every!r}")
    if not isinstance(faults, bool):
        raise ScenarioError("faults", f"expected True or False, got {faults!r}")

    from fodesign.baselines.base import Baseline, get_baseline

    q = scenario.n_followers
    model: NetworkModel | None = None
    baseline_opts: dict = {}
    if isinstance(controller, str):
        _choice("controller", controller, CONTROLLERS)
        kind = controller
    elif isinstance(controller, Baseline):
        kind = "baseline"
    elif isinstance(controller, Sequence) and all(callable(c) for c in controller):
        if len(controller) != q:
            raise ScenarioError(
                "controller", f"expected {q} per-follower callables, got {len(controller)}")
        kind = "callables"
    else:
        raise ScenarioError(
            "controller",
            f"expected one of {list(CONTROLLERS)}, {q} callables or a Baseline, got "
            f"{type(controller).__name__}",
        )

    if kind in ("pid", "type1", "baseline"):
        bl = get_baseline(kind, scenario) if kind != "baseline" else controller
        loop = _baseline_loop(scenario, bl, faults, method)
        name = bl.name
        baseline_opts = {"baseline": bl.name, "baseline_parameters": dict(bl.parameters)}
    else:
        model = build_network(scenario, faults=faults, expand=q <= EXPAND_UP_TO)
        if kind == "symbolic":
            loop = _symbolic_loop(scenario, model, method)
            name = "symbolic"
        else:
            callables = _compiled_controllers(scenario) if kind == "c" else list(controller)
            jac = _jacobian(model.jac_y, model.layout.size) \
                if (kind == "c" and method == "trapezoid") else None
            loop = _callable_loop(scenario, model, callables, jac)
            name = kind

    options = {
        "controller": name, "faults": faults, "t_end": t_end, "step": h, "method": method,
        "correctors": int(corr), "window_policy": policy, "save_every": int(save_every),
        "blowup_bound": sim.blowup_bound, **baseline_opts,
    }  # fmt: skip
    with _single_thread_blas():
        t0 = time.perf_counter()
        sol = solve(
            loop.f, loop.y0, loop.alpha, t_end, h, delay=loop.delay, window=loop.window,
            g=loop.g, method=method, correctors=int(corr), jac=loop.jac,
            bound=sim.blowup_bound, window_policy=policy, progress=progress,
        )  # fmt: skip
        wall = time.perf_counter() - t0
    options["solver_stats"] = {k: v for k, v in sol.stats.items()
                               if isinstance(v, int | float | str)}  # fmt: skip

    T = len(sol.t)
    keep = np.arange(0, T, int(save_every))
    if keep[-1] != T - 1:
        keep = np.append(keep, T - 1)
    t_s, Y_s = sol.t[keep], sol.y[keep]
    with np.errstate(all="ignore"):
        U = loop.controls(t_s, Y_s)
    lay = build_layout(scenario)
    obs_err = None
    if not loop.state_names:
        obs_err = observer_error_norm(scenario, Y_s)
    blow = None
    if sol.blowup is not None:
        blow = _blowup_record(scenario, model if model is not None else build_network(
            scenario, faults=faults), loop, sol.blowup, sol.t, sol.y, U, policy)
    return Trajectory(
        t=t_s, y=Y_s, layout=lay, controller=name, controls=U, observer_error=obs_err,
        blowup=blow, options=options, wall_time=wall, scenario=scenario,
        state_names=loop.state_names,
    )  # fmt: skip


def build_layout(scenario: Scenario) -> Layout:
    from fodesign.symbolic.network import layout_of

    return layout_of(scenario)


def observer_error_norm(scenario: Scenario, Y: np.ndarray) -> np.ndarray:
    """``||Ytil(t)||`` of (13) for states ``Y`` (T, layout.size) of the proposed loop."""
    lay = build_layout(scenario)
    om1, om2 = laplacian_blocks(scenario)
    T = Y.shape[0]
    O = Y[:, lay.observer_offset : lay.adaptive_offset].reshape(T, lay.n_followers, lay.n_state)
    V = Y[:, lay.leader_offset : lay.observer_offset].reshape(T, lay.n_leaders, lay.n_state)
    ytil = np.einsum("ij,tjn->tin", om1, O) + np.einsum("ik,tkn->tin", om2, V)
    return np.sqrt((ytil**2).sum(axis=(1, 2)))

