"""Helpers of the codegen tests: random controller inputs, the embedded library via ctypes,
a short closed-loop recording and tool probes."""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from codegen.embedded import EmbeddedFollower, EmbeddedPackage
from fodesign.fde import solve
from fodesign.symbolic import basis_function, build_network, in_neighbors

# ----------------------------------------------------------------------------- random inputs


def random_inputs(sc, i, rng, count: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``count`` random input columns of follower ``i``'s controller, keyed by input name.

    States span the scenario's state box and beyond; half of the Xi matrices sit around the
    projection ball (16)-(17) with an outward update, so the projection is active for a good
    share of the samples. Returns the inputs (each ``(size, count)``) and a boolean array
    ``(2, count)``: where the projection of Xi_lower / Xi_upper is active, computed from
    (16)-(17) independently of the model.
    """
    n, nr = sc.n_state, sc.fuzzy.n_rules
    nb = in_neighbors(sc, i)
    c = sc.controller
    box = float(np.max(np.abs(sc.state_box)))
    scale = np.where(rng.random(count) < 0.8, box, 3.0)  # many samples near the sets' centres
    s = rng.uniform(-1, 1, (n, count)) * scale
    obs = s + rng.normal(0, 1, (n, count)) * rng.choice([0.01, 1.0, 10.0], count)
    e = s - obs
    L, R = (np.asarray(b) for b in basis_function(sc.fuzzy).map(count)(s))
    bound, tol = c.projection_bound, c.projection_tolerance
    xis, active = [], []
    gam = np.asarray(c.gamma[i], dtype=float)
    for B, g_rate in ((L, gam[4]), (R, gam[5])):
        upd = g_rate * np.einsum("rc,nc->rnc", B, e).reshape(nr * n, count)  # row-major (r, n)
        direction = rng.normal(0, 1, (nr * n, count))
        aligned = rng.random(count) < 0.5
        direction[:, aligned] = upd[:, aligned] + 0.3 * np.abs(upd[:, aligned]).mean(0) * \
            direction[:, aligned]  # fmt: skip
        direction /= np.linalg.norm(direction, axis=0)
        radius = bound * np.sqrt(1 + tol) * rng.uniform(0.0, 1.25, count)
        xi = direction * radius
        sq = np.sum(xi * xi, axis=0)
        g = (sq - bound**2) / (tol * bound**2)
        active.append((g > 0) & (np.sum(xi * upd, axis=0) > 0))
        xis.append(xi)
    inputs = {
        "s": s, "obs": obs,
        "beta": rng.uniform(0, 50, (1, count)), "mu": rng.uniform(0, 50, (1, count)),
        "n_hat": rng.uniform(0, 20, (1, count)), "m_hat": rng.uniform(0, 20, (1, count)),
        "xi_lower": xis[0], "xi_upper": xis[1],
        "obs_neighbors": rng.uniform(-box, box, (n * len(nb.followers), count)),
        "leaders": rng.uniform(-box, box, (n * len(nb.leaders), count)),
        "t": rng.uniform(0, 100, (1, count)),
    }  # fmt: skip
    return inputs, np.array(active)


def casadi_batch(fn: ca.Function, inputs: dict[str, np.ndarray], count: int) -> dict:
    """Evaluate ``fn`` on ``count`` columns at once (``Function.map``)."""
    fm = fn.map(count)
    args = [ca.DM(inputs[name]) for name in fn.name_in()]
    outs = fm(*args)
    return {name: np.asarray(o.full()) for name, o in zip(fn.name_out(), outs, strict=True)}


def max_rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest ``|a - b| / |b|`` (``|a - b|`` where ``b == 0``; 0 where both are equal)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = np.abs(a - b)
    denom = np.abs(b)
    rel = np.where(denom > 0, d / np.where(denom > 0, denom, 1.0), d)
    return float(np.max(rel)) if rel.size else 0.0


# ----------------------------------------------------------------------------- tools


def which(tool: str) -> str | None:
    return shutil.which(tool)


@cache
def sanitizers_work(cc: str) -> bool:
    """Whether ``cc`` can build and run a trivial ASan+UBSan program."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "t.c"
        src.write_text("int main(void) { return 0; }\n")
        flags = ["-fsanitize=address,undefined"]
        r = subprocess.run([cc, *flags, str(src), "-o", str(Path(d) / "t")],
                           capture_output=True, text=True)  # fmt: skip
        if r.returncode != 0:
            return False
        return subprocess.run([str(Path(d) / "t")], capture_output=True).returncode == 0


def make(directory: Path, *targets: str, cc: str = "cc", env_extra: dict | None = None,
         variables: dict | None = None) -> subprocess.CompletedProcess:  # fmt: skip
    """``make -C directory targets`` with ``CC=cc`` (output captured)."""
    env = dict(os.environ, **(env_extra or {}))
    args = ["make", "-C", str(directory), f"CC={cc}"]
    args += [f"{k}={v}" for k, v in (variables or {}).items()]
    return subprocess.run([*args, *targets], capture_output=True, text=True, env=env)


# ----------------------------------------------------------------------------- embedded library

#: Status codes of the step layer (``<PREFIX>_OK`` ...), as in templates/step.h.in.
OK, ENULL, ENONFINITE, EDT, EEVAL, EOVERFLOW = range(6)

_D = ctypes.c_double
_DP = ctypes.POINTER(ctypes.c_double)


class EmbeddedController:
    """One follower's step layer in ``lib<name>.so``, driven through ctypes."""

    def __init__(self, lib: ctypes.CDLL, f: EmbeddedFollower, sc) -> None:
        self.f = f
        p = f.prefix
        sizes = f.generated.sizes
        self.n = sc.n_state
        self.nx = sizes.n_ctrl_state
        self.len_nb = max(1, self.n * sizes.n_neighbors)
        self.len_l = max(1, self.n * sizes.n_leaders)
        self.n_nb = self.n * sizes.n_neighbors
        self.n_l = self.n * sizes.n_leaders
        self.n_params = self.n + 4 + 2 * sizes.n_rules * self.n
        fn = {}
        for name, res, args in (
            ("init", ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p]),
            ("step", ctypes.c_int, [ctypes.c_void_p] * 3 + [_D]),
            ("default_params", None, [ctypes.c_void_p]),
            ("free", None, [ctypes.c_void_p]),
            ("state", _DP, [ctypes.c_void_p]),
            ("observer", _DP, [ctypes.c_void_p]),
            ("ctx_size", ctypes.c_size_t, []),
            ("fint_reset", ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p]),
            ("fint_advance", ctypes.c_int, [ctypes.c_void_p, ctypes.c_void_p, _D]),
            ("fint_state", _DP, [ctypes.c_void_p]),
        ):
            h = getattr(lib, p + name)
            h.restype, h.argtypes = res, args
            fn[name] = h
        self.fn = fn
        self.ctx_size = int(fn["ctx_size"]())
        self.ctx = ctypes.create_string_buffer(self.ctx_size)
        self.inputs = np.zeros(self.n + self.len_nb + self.len_l)
        self.outputs = np.zeros(2 * self.n)

    def ptr(self, a: np.ndarray) -> int:
        return a.ctypes.data

    def init(self, params: np.ndarray | None = None) -> int:
        if params is None:
            return self.fn["init"](self.ctx, None)
        params = np.ascontiguousarray(params, dtype=float)
        return self.fn["init"](self.ctx, params.ctypes.data)

    def default_params(self) -> np.ndarray:
        out = np.zeros(self.n_params)
        self.fn["default_params"](out.ctypes.data)
        return out

    def set_inputs(self, s, obs_neighbors=(), leaders=()) -> None:
        n = self.n
        self.inputs[:] = 0.0
        self.inputs[:n] = s
        self.inputs[n : n + self.n_nb] = obs_neighbors
        self.inputs[n + self.len_nb : n + self.len_nb + self.n_l] = leaders

    def step(self, dt: float) -> int:
        return self.fn["step"](self.ctx, self.inputs.ctypes.data, self.outputs.ctypes.data, dt)

    def state(self) -> np.ndarray:
        return np.ctypeslib.as_array(self.fn["state"](self.ctx), (self.nx,)).copy()

    def raw(self) -> bytes:
        return bytes(self.ctx.raw)

    def state_bytes(self) -> bytes:
        """The context's state proper: the integrator (first member) and ``t``; the rest is
        scratch (the law's outputs before they are accepted, argument pointers, work)."""
        pad = (self.nx + 3) // 4 * 4
        k = self.f.kernel.n_modes
        state = 8 * (3 * pad + k * pad + 6)  # x0, x, f_prev, y, 4 doubles, 2 counters
        fint = state + 8 * (pad + 3 * k + 5)  # scratch x_new and the coefficient cache
        t_off = fint + 8 * (pad + self.n)
        raw = self.raw()
        return raw[:state] + raw[t_off : t_off + 8]

    # the integrator alone: ctx starts with its fint (first member)
    def fint_reset(self, x0) -> int:
        x0 = np.ascontiguousarray(x0, dtype=float)
        return self.fn["fint_reset"](self.ctx, x0.ctypes.data)

    def fint_advance(self, f, dt: float) -> int:
        f = np.ascontiguousarray(f, dtype=float)
        return self.fn["fint_advance"](self.ctx, f.ctypes.data, dt)

    def fint_state(self) -> np.ndarray:
        return np.ctypeslib.as_array(self.fn["fint_state"](self.ctx), (self.nx,)).copy()


def load_embedded(pkg: EmbeddedPackage, sc) -> tuple[ctypes.CDLL, list[EmbeddedController]]:
    lib = ctypes.CDLL(str(pkg.directory / f"lib{pkg.name}.so"))
    return lib, [EmbeddedController(lib, f, sc) for f in pkg.followers]


# ----------------------------------------------------------------------------- closed loop


def record_closed_loop(sc, t_end: float, h: float):
    """A short symbolic closed-loop run (full-memory ABM PECE of :mod:`fodesign.fde`).

    Returns ``(t, Y, model)`` with ``Y`` of shape ``(N + 1, layout.size)``.
    """
    model = build_network(sc)
    rhs, dfun, wfun, gfun = model.rhs, model.delay, model.window, model.g

    def f(t, y, yd, z):
        return rhs(t, y, yd, z).full().ravel()

    sol = solve(
        f, model.y0, model.alpha, t_end, h,
        delay=lambda t: dfun(t).full().ravel(),
        window=lambda t: wfun(t).full().ravel(),
        g=lambda y: gfun(y).full().ravel(),
        method="pece", window_policy="clip",
    )  # fmt: skip
    assert sol.blowup is None
    return sol.t, sol.y, model
