"""Why each change of the built-in ``repaired`` scenario is needed, measured (prints numbers).

    python benchmarks/explore_repaired.py            # everything, ~3 min of one core
    python benchmarks/explore_repaired.py --quick    # skip the T = 50 s and T = 26 s runs

1. The faithful ``paper`` scenario: blow-up time, variable and dominant plant term under
   pece h = 1e-3, pece h = 2.5e-4 and trapezoid h = 1e-3 (not a numerical artefact).
2. The leaders (40) at order 0.85: stability of the Lorenz equilibria C+- (Matignon: stable
   iff |arg lambda| > alpha pi / 2 for every eigenvalue), and |v6 - v7| at t = 50 for the
   paper's starts and for the repaired (mirrored) one.
3. Ablations: ``repaired`` with one group of changes put back to the ``paper`` values, on a
   short horizon, next to ``repaired`` itself.
4. The final candidate on the full horizon (T = 50 s, faults on [20, 40] s): the metrics of
   notes/repaired-scenario.md, and a step-halving check on T = 5 s.
5. The tuning of sign_k and gamma3..8 (``--only 5``): mean ITAE of the worst containment
   error over three tuning seeds, fault-free, T = 10 s, on a 3 x 3 grid.
6. The tuning's constraint (``--only 6``, about 3 min): every grid candidate's shipped embedded
   controller (codegen, SOE memory, dt = 1e-3) driven on the candidate's recorded fault-free
   closed loop (default start and the tuning seeds, T = 10 s); a non-OK step makes it
   infeasible. Also the embedded-vs-simulator state gap on the default start's first 2 s (for
   information). Prints the table of notes/repaired-scenario.md and the best feasible candidate.

Containment error = dist(s_i, Co{v6, v7}) (eqs. (11)-(12)), worst follower unless stated.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from fodesign.fde import FdeInputError, WindowError, solve  # noqa: E402
from fodesign.metrics import control_effort, settling_time, trajectory_metrics  # noqa: E402
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text  # noqa: E402
from fodesign.simulation import simulate  # noqa: E402
from fodesign.symbolic import build_network, leader_dynamics  # noqa: E402

BAND = 0.05
ROOT = Path(__file__).resolve().parents[1]
FAULT = (20.0, 40.0)


def data(name: str) -> dict:
    return parse_yaml(scenario_text(name)[0])


def build(d: dict):
    return scenario_from_data(copy.deepcopy(d))


def _keys(path: str) -> list:
    return [int(k) if k.isdigit() else k for k in path.split(".")]


def revert(rep: dict, paper: dict, paths: list[str], overrides: dict | None = None) -> dict:
    """``rep`` with each dotted path (``leaders.1.initial``) set back to paper's value (removed
    where paper has no such key), then ``overrides`` ({path: value}) applied."""
    out = copy.deepcopy(rep)
    for path in paths:
        keys = _keys(path)
        src, dst = paper, out
        for k in keys[:-1]:
            src, dst = src[k], dst[k]
        if isinstance(keys[-1], str) and keys[-1] not in src:
            del dst[keys[-1]]
        else:
            dst[keys[-1]] = copy.deepcopy(src[keys[-1]])
    for path, value in (overrides or {}).items():
        keys = _keys(path)
        dst = out
        for k in keys[:-1]:
            dst = dst[k]
        dst[keys[-1]] = value
    return out


def buffered(fn):
    """``(t, v) -> dv`` of a dense CasADi Function without the ~80 us numpy conversion."""
    args = [np.zeros(fn.nnz_in(k)) for k in range(fn.n_in())]
    res = np.zeros(fn.nnz_out(0))
    buf, trig = fn.buffer()
    for k, a in enumerate(args):
        buf.set_arg(k, memoryview(a))
    buf.set_res(0, memoryview(res))

    def call(t, v, _keep=(buf, trig)):  # the buffer must outlive every trigger call
        args[0][:] = t
        args[1][:] = v
        trig()
        return res.copy()

    return call


def worst(tr) -> np.ndarray:
    return tr.containment_error.max(axis=1)


def at(tr, t: float) -> float:
    """Worst containment error at time t (nan past the end of a run cut by a blow-up)."""
    if t > tr.t[-1] + 1e-9:
        return math.nan
    return float(worst(tr)[int(np.argmin(np.abs(tr.t - t)))])


def seg_max(tr, a: float, b: float) -> float:
    m = (tr.t >= a) & (tr.t <= b)
    return float(worst(tr)[m].max()) if m.any() else math.nan


def blowup_line(tr) -> str:
    b = tr.blowup
    if b is None:
        return f"finite to t = {tr.t[-1]:g} s"
    return f"{b.message} [{b.reason}]"


# ----------------------------------------------------------------------------- 1. paper
def faithful(paper: dict) -> None:
    print("== 1. faithful `paper` scenario (T = 1 s)")
    sc = build(paper)
    for method, h in (("pece", 1e-3), ("pece", 2.5e-4), ("trapezoid", 1e-3)):
        t0 = time.perf_counter()
        tr = simulate(sc, t_end=1.0, step=h, method=method)
        print(f"  {method:9s} h={h:<7g} {blowup_line(tr)}  ({time.perf_counter() - t0:.1f} s)")
        if tr.blowup is not None and tr.blowup.terms:
            terms = ", ".join(f"{k} {v:.3g}" for k, v in tr.blowup.terms.items())
            print(f"            terms of {tr.blowup.name} at the last good step: {terms}")


# ----------------------------------------------------------------------------- 2. leaders
def leaders(paper: dict, rep: dict) -> None:
    print("== 2. leaders (40) at order 0.85")
    p = paper["parameters"]
    sigma, rho, b = p["sigma"], p["rho"], p["b"]
    x = math.sqrt(b * (rho - 1.0))
    jac = np.array([[-sigma, sigma, 0.0], [rho - (rho - 1.0), -1.0, -x], [x, x, -b]])
    lam = np.linalg.eigvals(jac)
    alpha = float(paper["order"])
    min_arg = float(np.min(np.abs(np.angle(lam))))
    print(f"  C+- = (+-{x:.3f}, +-{x:.3f}, {rho - 1:.0f}); eigenvalues {np.round(lam, 3)}")
    print(
        f"  min |arg| = {min_arg:.4f} vs alpha pi/2 = {alpha * math.pi / 2:.4f}: "
        f"{'stable' if min_arg > alpha * math.pi / 2 else 'unstable'}; "
        f"they turn unstable (necessary for chaos) only for order > {2 * min_arg / math.pi:.4f}"
    )
    for label, d in (("paper", paper), ("repaired", rep)):
        sc = build(d)
        finals = []
        for k in range(sc.n_leaders):
            sol = solve(
                buffered(leader_dynamics(sc, k)),
                np.asarray(sc.leaders[k].initial),
                alpha,
                50.0,
                1e-3,
            )
            finals.append(sol.y[-1])
        gap = float(np.linalg.norm(finals[0] - finals[1]))
        print(
            f"  {label:8s}: v6(50) = {np.round(finals[0], 3)}, v7(50) = {np.round(finals[1], 3)},"
            f" |v6 - v7| = {gap:.4f}"
        )


# ----------------------------------------------------------------------------- 3. ablations
SCALE = ["parameters.scale", "leaders.0.dynamics", "leaders.1.dynamics"]
GAINS = [f"controller.gamma{k}" for k in range(3, 9)]
#: (label, paths put back to paper's values, other overrides {path: value})
ABLATIONS = [
    ("unit gains gamma3..8 = 1", GAINS, {}),
    ("leaders at paper scale", SCALE, {}),
    ("  same, gamma 50, sign_k 10", SCALE, {**{p: 50.0 for p in GAINS}, "controller.sign_k": 10}),
    ("L7 at paper's start", ["leaders.1.initial"], {}),
    (
        "windows as printed, clip",
        [
            "followers.0.window",
            "followers.1.window",
            "followers.2.window",
            "simulation.window_policy",
        ],
        {},
    ),
]


WELL_POSED = [
    "followers.0.window",
    "followers.1.window",
    "followers.2.window",
    "followers.3.g_delayed",
    "simulation.window_policy",
]
#: (label, paths taken from repaired into paper)
ADDITIONS = [
    ("paper", []),
    ("paper + windows, log, policy", WELL_POSED),
    ("paper + gains, sign_k", [*GAINS, "controller.sign_k"]),
    ("paper + scale", SCALE),
    ("paper + scale, L7 mirrored", [*SCALE, "leaders.1.initial"]),
    ("paper + all but gains, k", [*SCALE, "leaders.1.initial", *WELL_POSED]),
]


def table(rows) -> None:
    """One line per (label, Trajectory): containment error (worst follower) at 1, 5, 10 s, its
    max on [9, 10], RMSE over all followers on [5, 10], |u|, leader gap, clipped windows."""
    print(
        f"  {'variant':28s} {'err(1)':>8s} {'err(5)':>8s} {'err(10)':>8s} {'max[9,10]':>9s} "
        f"{'rmse[5,10]':>10s} "
        f"{'max|u|':>8s} {'max|u|[5,10]':>12s} {'|v6-v7|(10)':>11s} {'clipped':>8s}  run"
    )
    for label, tr in rows:
        u = np.abs(tr.controls)
        late = u[tr.t >= 5.0].max() if (tr.t >= 5.0).any() else math.nan
        lead = tr.leaders[-1]
        clipped = tr.options.solver_stats.as_dict().get("window_policy_applied", 0)
        late_t = tr.t >= 5.0
        rmse5 = (
            float(np.sqrt(np.mean(tr.containment_error[late_t] ** 2))) if late_t.any() else math.nan
        )
        print(
            f"  {label:28s} {at(tr, 1):8.4f} {at(tr, 5):8.4f} {at(tr, 10):8.4f} "
            f"{seg_max(tr, 9, 10):9.4f} {rmse5:10.4f} {u.max():8.1f} {late:12.1f} "
            f"{np.linalg.norm(lead[0] - lead[1]):11.4f} {clipped:8d}  {blowup_line(tr)}"
        )


def ablations(paper: dict, rep: dict, quick: bool) -> None:
    print("== 3a. single changes added to paper (T = 10 s, faults on; stops at a blow-up)")
    table(
        [
            (label, simulate(build(revert(paper, rep, paths)), t_end=10.0))
            for label, paths in ADDITIONS
        ]
    )
    print("== 3. ablations: repaired with one change group put back (T = 10 s, faults on)")
    base = simulate(build(rep), t_end=10.0)
    rows = [("repaired", base)]
    for label, paths, over in ABLATIONS:
        rows.append((label, simulate(build(revert(rep, paper, paths, over)), t_end=10.0)))
    table(rows)

    # windows as printed under window_policy "error": where the paper's windows go negative
    d = revert(rep, paper, ["followers.0.window", "followers.1.window", "followers.2.window"])
    try:
        simulate(build(d), t_end=10.0)
        print("  windows as printed, policy error: no WindowError (unexpected)")
    except WindowError as exc:
        print(f"  windows as printed, policy error: {exc}")
    for label, dd in (("paper", paper), ("repaired", rep)):
        net = build_network(build(dd))
        tg = np.arange(0.0, 50.0, 1e-3)
        W = np.array([np.asarray(net.window(t)).ravel() for t in tg[::10]])
        first = []
        for i in range(len(dd["followers"])):
            col = W[:, net.layout.plant(i).start]
            neg = np.flatnonzero(col < 0)
            first.append(f"{tg[::10][neg[0]]:.2f}" if neg.size else "never")
        frac = float((W[:, ::3][:, : len(dd["followers"])] < 0).mean())
        print(
            f"  {label:8s} windows: first t with tau_i < 0 = {first}; "
            f"fraction of [0, 50] negative (all F) = {frac:.3f}"
        )

    # log(1 + s3) in g_41: where the printed form is undefined
    min_s43 = float(base.followers[:, 3, 2].min())
    print(f"  repaired run: min F4.s3 on [0, 10] = {min_s43:.4f} (>= 0: log(1+|s3|) = log(1+s3))")
    for label, dd in (
        ("paper g_41", revert(rep, paper, ["followers.3.g_delayed"])),
        ("repaired g_41", rep),
    ):
        dd = copy.deepcopy(dd)
        dd["followers"][3]["initial"] = [0.5, -0.5, -1.5]
        try:
            tr = simulate(build(dd), t_end=0.01)
            print(f"  {label}, s_43(0) = -1.5: {blowup_line(tr)}")
        except FdeInputError as exc:
            print(f"  {label}, s_43(0) = -1.5: {type(exc).__name__}: {str(exc)[:90]}")

    if quick:
        return
    print("== 3b. sign_k: repaired vs sign_k = 10, T = 26 s (fault from 20 s)")
    for label, dd in (
        ("repaired", rep),
        ("sign_k = 10", revert(rep, paper, ["controller.sign_k"])),
    ):
        tr = simulate(build(dd), t_end=26.0)
        print(
            f"  {label:12s} max err [5, 20) = {seg_max(tr, 5, 19.999):.4f}, "
            f"max err [20, 26] = {seg_max(tr, 20, 26):.4f}, err(26) = {at(tr, 26):.4f}; "
            f"back in {BAND} band {settling_time(tr.t, worst(tr), BAND, start=20.0):.2f} s "
            f"after onset"
        )
    print(
        "== 3c. sign_k vs the explicit step h = 1e-3 (T = 5 s): max |2nd difference of u| on "
        "[4, 5] (chatter when N-hat * k is too large for h; N-hat grows over the run)"
    )
    for k in (20, 30, 40):
        dd = copy.deepcopy(rep)
        dd["controller"]["sign_k"] = k
        tr = simulate(build(dd), t_end=5.0)
        m = tr.t >= 4.0
        print(
            f"  sign_k = {k}: {np.abs(np.diff(tr.controls[m], 2, axis=0)).max():.4f}, "
            f"err(5) = {at(tr, 5):.4f}, max N-hat(5) = {tr.n_hat[-1].max():.2f}"
        )


# ----------------------------------------------------------------------------- 4. final
def final(rep: dict) -> None:
    sc = build(rep)
    T = sc.simulation.t_end
    print(f"== 4. final candidate `repaired`, T = {T:g} s, faults on {FAULT}")
    t0 = time.perf_counter()
    tr = simulate(sc)
    print(f"  {blowup_line(tr)} (wall {time.perf_counter() - t0:.1f} s, solver {tr.wall_time:.1f})")
    t = tr.t
    # the report's own metrics (full grid, time-weighted RMSE; fodesign.metrics)
    m = trajectory_metrics(tr, faults=True, band=BAND, transient=5.0)
    w = worst(tr)
    pre = t < FAULT[0]
    first_in = float(t[np.argmax(w <= BAND)]) if (w <= BAND).any() else math.inf
    print(f"  containment RMSE: whole {m.rmse:.4f}, after 5 s {m.rmse_after_transient:.4f}")
    print(
        f"  settling into {BAND} band: first entry {first_in:.3f} s; stays until the fault "
        f"from {settling_time(t[pre], w[pre], BAND):.3f} s; to the end of the record from "
        f"{m.settling_time:.3f} s"
    )
    print(
        f"  max error: [5, 20) {seg_max(tr, 5, 19.999):.4f}, fault [20, 40] "
        f"{seg_max(tr, 20, 40):.4f}, after (40, 50] {seg_max(tr, 40.001, 50):.4f}, "
        f"err(50) {w[-1]:.4f}"
    )
    print(
        f"  disturbance rejection (back in band for good): after onset {m.rejection_onset:.3f} s,"
        f" after clearance {m.rejection_clearance:.3f} s"
    )
    oe = tr.observer_error
    print(
        f"  observer ||Ytil||: at 0 {oe[0]:.3f}, 1 s {oe[np.argmin(np.abs(t - 1))]:.4f}, "
        f"5 s {oe[np.argmin(np.abs(t - 5))]:.5f}, end {oe[-1]:.2e}; in {BAND} band from "
        f"{m.observer.convergence:.3f} s"
    )
    obs_hull = np.stack(
        [
            np.linalg.norm(tr.observers[:, i] - tr.followers[:, i], axis=1)
            for i in range(sc.n_followers)
        ],
        1,
    )
    print(f"  tracking |s_i - Upsilon_i|: max after 5 s {obs_hull[t >= 5].max():.4f}")
    u = np.abs(tr.controls)
    k = np.unravel_index(u.argmax(), u.shape)
    where = f"{sc.followers[k[1]].name}.u{k[2] + 1}"
    print(
        f"  max |u|: {u.max():.1f} at t = {t[k[0]]:.3f} s ({where}); after 5 s "
        f"{u[t >= 5].max():.2f}; after 0.1 s {u[t >= 0.1].max():.1f}, after 1 s "
        f"{u[t >= 1].max():.1f}; control effort {m.control_effort:.4g}"
    )
    early = t <= 0.1
    print(
        f"  control effort on [0, 0.1] s {control_effort(t[early], tr.controls[early]):.4g}, "
        f"on (0.1, {T:g}] s {control_effort(t[~early], tr.controls[~early]):.4g}"
    )
    print(f"  min F4.s3 = {tr.followers[:, 3, 2].min():.4f}")
    k5, k10 = (int(np.argmin(np.abs(t - x))) for x in (5.0, 10.0))
    print(
        "  beta-hat at 5 / 10 / 50 s (D^alpha beta >= 0 does not make it monotone): "
        + "  ".join(
            f"{a:.2f}/{b:.2f}/{c:.2f}"
            for a, b, c in zip(tr.beta[k5], tr.beta[k10], tr.beta[-1], strict=True)
        )
    )
    print("  final adaptive values (F1..F5):")
    for name, arr in (("beta", tr.beta), ("mu", tr.mu), ("N", tr.n_hat), ("M", tr.m_hat)):
        print(f"    {name:4s} " + "  ".join(f"{v:8.3f}" for v in arr[-1]))
    for name, arr in (("|Xl|", tr.xi_lower), ("|Xu|", tr.xi_upper)):
        norms = np.linalg.norm(arr[-1].reshape(sc.n_followers, -1), axis=1)
        print(f"    {name:4s} " + "  ".join(f"{v:8.3f}" for v in norms))
    print("== 4b. step check, T = 5 s: h = 1e-3 vs h = 5e-4")
    a = simulate(sc, t_end=5.0)
    b = simulate(sc, t_end=5.0, step=5e-4, save_every=2)
    diff = np.abs(worst(a) - worst(b))
    print(
        f"  max |err_h - err_h/2|: {diff.max():.2e} at t = {a.t[diff.argmax()]:.3f} s, after "
        f"0.5 s {diff[a.t >= 0.5].max():.2e}, on [4, 5] {diff[a.t >= 4].max():.2e}; err(5) "
        f"{worst(a)[-1]:.4f} vs {worst(b)[-1]:.4f}"
    )


#: The tuning of ``repaired`` (issue 11): criterion, seeds, grid. ITAE = int_0^T t max_i
#: dist(s_i, Co{v_k}) dt, fault-free (the fault starts at 20 s > T), mean over the seeds; a
#: candidate that blows up on any seed is out. The followers' initial states of seed s are the
#: default ones + U(-2, 2) per component (numpy default_rng(s)); the report's runs use the
#: default start, which no tuning run sees.
TUNING_SEEDS = (101, 102, 103)
TUNING_T = 10.0
TUNING_GRID = {"sign_k": (10.0, 20.0, 30.0), "gamma": (50.0, 100.0, 200.0)}


def tuning_variant(sc, *, sign_k: float, gamma: float, seed: int):
    """``repaired`` with sign_k, gamma3..8 = gamma and the seed's initial states."""
    import dataclasses

    rng = np.random.default_rng(seed)
    fol = tuple(dataclasses.replace(f, initial=f.initial + rng.uniform(-2, 2, f.initial.shape))
                for f in sc.followers)  # fmt: skip
    gam = sc.controller.gamma.copy()
    gam[:, 2:] = gamma
    ctrl = dataclasses.replace(sc.controller, sign_k=float(sign_k), gamma=gam)
    return dataclasses.replace(sc, followers=fol, controller=ctrl)


def tuning_grid(sc) -> dict[tuple[float, float], float]:
    """Mean ITAE over :data:`TUNING_SEEDS` of every (sign_k, gamma) of :data:`TUNING_GRID`
    (``inf`` when a seed blows up): 27 simulations of 10 s, about 35 s of one core."""
    out = {}
    for k in TUNING_GRID["sign_k"]:
        for g in TUNING_GRID["gamma"]:
            vals = []
            for seed in TUNING_SEEDS:
                tr = simulate(tuning_variant(sc, sign_k=k, gamma=g, seed=seed), faults=False,
                              t_end=TUNING_T)  # fmt: skip
                if tr.blowup is not None:
                    vals.append(math.inf)
                    continue
                w = tr.containment_error.max(axis=1)
                vals.append(float(np.trapezoid(tr.t * w, tr.t)))
            out[(k, g)] = float(np.mean(vals))
    return out


def tune() -> None:
    import fodesign

    print(f"== 5. tuning: mean ITAE on [0, {TUNING_T:g}] s over seeds {TUNING_SEEDS}")
    grid = tuning_grid(fodesign.load_scenario("repaired"))
    for (k, g), v in grid.items():
        print(f"  sign_k {k:g}, gamma {g:g}: {v:.4f}")
    best = min(grid, key=grid.get)
    print(f"  best: sign_k {best[0]:g}, gamma {best[1]:g} ({grid[best]:.4f})")


# ----------------------------------------------------------------------------- 6. embedded
#: Starts on which section 6 drives the embedded controllers: the report's default start and
#: the tuning seeds (the runs of section 5).
EMBEDDED_STARTS = (None, *TUNING_SEEDS)
#: Step-layer status names of templates/step.h.in (``<PREFIX>_OK`` = 0 ...).
EMBEDDED_STATUS = ("OK", "ENULL", "ENONFINITE", "EDT", "EEVAL", "EOVERFLOW")


def _variant(sc, k: float, g: float, seed: int | None):
    if seed is not None:
        return tuning_variant(sc, sign_k=k, gamma=g, seed=seed)
    v = tuning_variant(sc, sign_k=k, gamma=g, seed=0)  # seed 0 only to reuse the gains' edit
    return dataclasses.replace(v, followers=sc.followers)


def embedded_status(sc, tr, workdir: str) -> tuple[str, float | None, int | None]:
    """Drive every follower's shipped embedded controller (codegen.embedded, SOE memory, at
    ``dt = sc.simulation.step``) on the recorded closed loop ``tr`` of ``sc``, as
    tests/codegen/test_embedded.py ``drive`` does. Returns (status, t, follower) of the first
    non-OK step over all followers (earliest t), or ("OK", None, None)."""
    sys.path.insert(0, str(ROOT))
    from codegen.embedded import write_embedded
    from fodesign.symbolic import in_neighbors
    from tests.codegen.support import OK, load_embedded, make

    pkg = write_embedded(sc, workdir, example_steps=10, bench_repeats=50)
    r = make(Path(workdir), f"lib{pkg.name}.so")
    if r.returncode != 0:
        raise RuntimeError(r.stdout + r.stderr)
    _, ctrls = load_embedded(pkg, sc)
    lay, dt, worst_hit = tr.layout, float(sc.simulation.step), ("OK", None, None)
    for i, c in enumerate(ctrls):
        nb = in_neighbors(sc, i)
        if c.init() != OK:
            return ("init failed", 0.0, i + 1)
        for k in range(len(tr.t) - 1):
            if worst_hit[1] is not None and tr.t[k + 1] >= worst_hit[1]:
                break
            y = tr.y[k]
            obs = np.concatenate([y[lay.observer(j)] for j in nb.followers] or [[]])
            lead = np.concatenate([y[lay.leader(m)] for m in nb.leaders] or [[]])
            c.set_inputs(y[lay.plant(i)], obs, lead)
            st = c.step(dt)
            if st != OK:
                worst_hit = (EMBEDDED_STATUS[st], float(tr.t[k + 1]), i + 1)
                break
    return worst_hit


#: Reported beside the constraint, not a constraint: the embedded controller's distance from
#: the simulator's own controller states on the default start's first FIDELITY_T s, as the
#: wiring check of tests/codegen/test_embedded.py measures it (tolerance 0.1 there, F1 and F5
#: only). It is the O(h) gap between the explicit rectangle rule and pece (it halves with h) and
#: grows with gamma; F3 exceeds 0.1 even at gamma 50, so 0.1 is no implementability bound.
FIDELITY_TOL = 0.1
FIDELITY_T = 2.0


def embedded_fidelity(sc, workdir: str) -> tuple[float, int, float] | None:
    """Max over followers and steps of |embedded - simulated| / max(|full-memory rule|, 1), per
    controller state, on the default start's first :data:`FIDELITY_T` s (full-memory pece, as
    the codegen test records it); (value, follower, t) of the worst, None if a step fails."""
    sys.path.insert(0, str(ROOT))
    from codegen.embedded import write_embedded
    from codegen.soe import integrate_full
    from fodesign.symbolic import follower_controller, in_neighbors
    from tests.codegen.support import OK, load_embedded, make, record_closed_loop

    t, Y, model = record_closed_loop(sc, FIDELITY_T, float(sc.simulation.step))
    pkg = write_embedded(sc, workdir, example_steps=10, bench_repeats=50)
    make(Path(workdir), f"lib{pkg.name}.so")
    _, ctrls = load_embedded(pkg, sc)
    lay, dt, n, rn = model.layout, float(t[1] - t[0]), sc.n_state, sc.fuzzy.n_rules * sc.n_state
    worst = (0.0, 0, 0.0)
    for i, c in enumerate(ctrls):
        nb, fn, ins = in_neighbors(sc, i), follower_controller(sc, i), []
        c.init()
        states = [c.state()]
        for k in range(len(t) - 1):
            obs = np.concatenate([Y[k, lay.observer(j)] for j in nb.followers] or [[]])
            lead = np.concatenate([Y[k, lay.leader(m)] for m in nb.leaders] or [[]])
            ins.append((Y[k, lay.plant(i)], obs, lead))
            c.set_inputs(*ins[-1])
            if c.step(dt) != OK:
                return None
            states.append(c.state())

        def rhs(k, x, fn=fn, ins=ins):
            s, obs_nb, lead = ins[k]
            out = fn(s, x[:n], *x[n : n + 4], x[n + 4 : n + 4 + rn], x[n + 4 + rn :], obs_nb,
                     lead, k * dt)  # fmt: skip
            return np.concatenate([o.full().ravel() for o in out[1:]])

        states = np.array(states)
        full = integrate_full(pkg.followers[i].kernel.alpha, rhs, states[0], dt, len(ins))
        sim = np.concatenate([Y[:, lay.observer(i)], Y[:, lay.adaptive(i)]], axis=1)
        rel = np.abs(states - sim) / np.maximum(np.max(np.abs(full), axis=0), 1.0)
        if rel.max() > worst[0]:
            worst = (
                float(rel.max()),
                i + 1,
                float(t[np.unravel_index(rel.argmax(), rel.shape)[0]]),
            )
    return worst


def embedded_grid(sc, starts=EMBEDDED_STARTS) -> dict[tuple[float, float], dict]:
    """Section 6: for every (sign_k, gamma) of :data:`TUNING_GRID` and every start, simulate
    the candidate (fault-free, T = :data:`TUNING_T`) and drive its embedded package on that
    recording. {(k, g): {start: (status, t, follower)}}; a start that blows up is "blow-up"."""
    import tempfile

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in TUNING_GRID["sign_k"]:
            for g in TUNING_GRID["gamma"]:
                row = {}
                for seed in starts:
                    v = _variant(sc, k, g, seed)
                    tr = simulate(v, faults=False, t_end=TUNING_T)
                    if tr.blowup is not None:
                        row[seed] = ("blow-up", float(tr.blowup.t), None)
                        continue
                    d = os.path.join(tmp, f"k{k:g}g{g:g}s{seed}")
                    row[seed] = embedded_status(v, tr, d)
                out[(k, g)] = row
    return out


def embedded_cell(row: dict) -> str:
    """One table cell: "ok", or the earliest failure and how many starts fail, e.g.
    "EEVAL at t = 1.255 s (F1, 4/4 starts)"."""
    bad = [v for v in row.values() if v[0] != "OK"]
    if not bad:
        return "ok"
    st, t, f = min(bad, key=lambda v: v[1])
    who = f"F{f}, " if f else ""
    return f"{st} at t = {t:.3f} s ({who}{len(bad)}/{len(row)} starts)"


def fidelity_cell(f: tuple[float, int, float] | None) -> str:
    """ "0.138 (F5, t = 0.008 s)", or "—" when the embedded run stops within FIDELITY_T."""
    return "—" if f is None else f"{f[0]:.3f} (F{f[1]}, t = {f[2]:.3f} s)"


def embedded() -> None:
    import tempfile

    import fodesign

    print(
        f"== 6. embedded feasibility at dt = 1e-3, T = {TUNING_T:g} s, fault-free, starts "
        f"default + seeds {TUNING_SEEDS}"
    )
    t0 = time.perf_counter()
    sc = fodesign.load_scenario("repaired")
    table = embedded_grid(sc)
    grid = tuning_grid(sc)
    fid = {}
    with tempfile.TemporaryDirectory() as tmp:
        for (k, g), row in table.items():
            itae = "blow-up" if math.isinf(grid[(k, g)]) else f"{grid[(k, g)]:.3f}"
            fid[(k, g)] = embedded_fidelity(_variant(sc, k, g, None), f"{tmp}/k{k:g}g{g:g}")
            cells = (f"{k:g}", f"{g:g}", itae, embedded_cell(row), fidelity_cell(fid[(k, g)]))
            print("  | " + " | ".join(cells) + " |")
    ok = {kg: v for kg, v in grid.items() if embedded_cell(table[kg]) == "ok"}
    best = min(ok, key=ok.get)
    print(
        f"  best feasible: sign_k {best[0]:g}, gamma {best[1]:g} ({ok[best]:.4f}); "
        f"{time.perf_counter() - t0:.0f} s"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the T = 50 s and T = 26 s runs")
    ap.add_argument("--only", choices=["1", "2", "3", "4", "5", "6"], help="run one section")
    args = ap.parse_args()
    paper, rep = data("paper"), data("repaired")
    t0 = time.perf_counter()
    if args.only in (None, "1"):
        faithful(paper)
    if args.only in (None, "2"):
        leaders(paper, rep)
    if args.only in (None, "3"):
        ablations(paper, rep, args.quick)
    if args.only in (None, "4") and not args.quick:
        final(rep)
    if args.only in (None, "5"):
        tune()
    if args.only in (None, "6"):
        embedded()
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
