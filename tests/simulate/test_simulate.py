"""Closed-loop simulator: two controller paths agree, blow-up detection, persistence, views."""

from __future__ import annotations

import io

import casadi as ca
import numpy as np
import pytest

import fodesign
from fodesign.errors import ScenarioError
from fodesign.simulation import (
    Callables,
    Trajectory,
    casadi_controller,
    load_trajectory,
    simulate,
    text_progress,
)
from fodesign.symbolic import follower_controller, layout_of
from fodesign.versions import package_versions

T_SHORT = 0.2  # the paper scenario is well behaved up to ~0.3 s (it escapes at ~0.325 s)


@pytest.fixture(scope="module")
def paper():
    return fodesign.load_scenario("paper")


@pytest.fixture(scope="module")
def symbolic_run(paper):
    return simulate(paper, t_end=T_SHORT)


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def test_symbolic_and_callable_paths_agree(paper, symbolic_run):
    ctrls = [casadi_controller(follower_controller(paper, i)) for i in range(paper.n_followers)]
    other = simulate(paper, t_end=T_SHORT, controller=ctrls)
    assert other.controller == "callables" and symbolic_run.controller == "symbolic"
    assert other.y.shape == symbolic_run.y.shape == (201, layout_of(paper).size)
    assert _rel(other.y, symbolic_run.y) <= 1e-9
    assert _rel(other.controls, symbolic_run.controls) <= 1e-9
    # the states really move (the comparison is not between two constant arrays)
    assert np.abs(symbolic_run.y[-1] - symbolic_run.y[0]).max() > 1.0


def test_plain_casadi_functions_are_accepted(paper, symbolic_run):
    # unbuffered Functions return DM dicts: the interface only needs mappings of array-likes
    funs = [follower_controller(paper, i) for i in range(paper.n_followers)]
    tr = simulate(paper, t_end=0.02, controller=funs)
    assert _rel(tr.y, symbolic_run.y[: len(tr.t)]) <= 1e-9


def test_trapezoid_converges_to_the_same_solution_as_pece(paper):
    # the implicit product trapezoid with the CasADi Jacobian, against a fine pece reference
    t_end = 0.1
    ref = simulate(paper, t_end=t_end, step=1.25e-4)
    errs = []
    for h in (1e-3, 5e-4):
        tr = simulate(paper, t_end=t_end, step=h, method="trapezoid")
        assert tr.options.method == "trapezoid" and tr.blowup is None
        assert tr.options.solver_stats.jacobian_evals >= 1
        errs.append(np.abs(tr.y[-1] - ref.y[-1]).max())
    assert errs[0] / errs[1] > 2.5, errs  # order > 1.3 (declared 1 + alpha = 1.85)


def test_controls_are_the_commanded_u_of_each_follower(paper, symbolic_run):
    # recomputed by the mapped symbolic law; check rows against single calls of the law
    from fodesign.symbolic import build_network

    model = build_network(paper)
    for m in (0, 57, 200):
        for i in range(paper.n_followers):
            fn = follower_controller(paper, i)
            u = np.asarray(
                fn(**model.controller_args(symbolic_run.t[m], symbolic_run.y[m], i))["u"]
            ).ravel()
            np.testing.assert_allclose(symbolic_run.controls[m, i], u, rtol=1e-12, atol=1e-12)


def test_views_have_the_documented_shapes(paper, symbolic_run):
    tr = symbolic_run
    lay = tr.layout
    T, q, r, n, nr = len(tr.t), lay.n_followers, lay.n_leaders, lay.n_state, lay.n_rules
    assert tr.followers.shape == (T, q, n) and tr.leaders.shape == (T, r, n)
    assert tr.observers.shape == (T, q, n) and tr.controls.shape == (T, q, n)
    for g in (tr.beta, tr.mu, tr.n_hat, tr.m_hat):
        assert g.shape == (T, q)
    assert tr.xi_lower.shape == tr.xi_upper.shape == (T, q, nr, n)
    assert tr.observer_error.shape == (T,) and tr.containment_error.shape == (T, q)
    np.testing.assert_array_equal(tr.followers[:, 3], tr.y[:, lay.plant(3)])
    np.testing.assert_array_equal(tr.beta[:, 2], tr.y[:, lay.adaptive(2, "beta")][:, 0])
    np.testing.assert_array_equal(
        tr.xi_upper[:, 1].reshape(T, -1), tr.y[:, lay.adaptive(1, "xi_upper")]
    )
    # adaptive laws (15): D^a beta = g7 |e|^2 >= 0, so beta(t) = I^a(rate) >= beta(0) = 0
    # (not monotone: a Caputo derivative >= 0 does not make a function non-decreasing)
    assert tr.beta.min() >= 0.0 and tr.mu.min() >= 0.0 and tr.beta[-1].min() > 0


def _omega_from_edges(scenario):
    names = [f.name for f in scenario.followers]
    leaders = [ld.name for ld in scenario.leaders]
    q = len(names)
    lap = np.zeros((q, q + len(leaders)))
    allnames = names + leaders
    for src, dst, w in scenario.edges:
        i = names.index(dst)
        lap[i, i] += w
        lap[i, allnames.index(src)] -= w
    return lap[:, :q], lap[:, q:]


def test_save_load_roundtrip_and_observer_error(paper, symbolic_run, tmp_path):
    path = symbolic_run.save(tmp_path / "run.npz")
    back = load_trajectory(path)
    assert isinstance(back, Trajectory)
    for name in ("t", "y", "controls", "observer_error"):
        np.testing.assert_array_equal(getattr(back, name), getattr(symbolic_run, name))
    assert back.layout == symbolic_run.layout and back.controller == "symbolic"
    assert back.options.step == 1e-3 and back.options.method == "pece"
    assert back.scenario.hash == paper.hash and back.scenario.source == paper.source
    meta = back.metadata
    assert meta["versions"] == package_versions()  # the one version collector
    assert meta["versions"]["casadi"] == ca.__version__
    # ||Ytil|| of (13) straight from the saved states, Laplacian built here from the edges
    om1, om2 = _omega_from_edges(back.scenario)
    ytil = np.einsum("ij,tjn->tin", om1, back.observers) + np.einsum(
        "ik,tkn->tin", om2, back.leaders
    )
    np.testing.assert_allclose(
        back.observer_error, np.linalg.norm(ytil.reshape(len(back.t), -1), axis=1), rtol=1e-12
    )
    # Ytil(0): observers start at 0, so it is -(Omega_2 x I) v(0)
    assert back.observer_error[0] == pytest.approx(np.linalg.norm(om2 @ back.leaders[0]), rel=1e-12)


def test_save_every_thins_and_keeps_the_last_step(paper, symbolic_run):
    tr = simulate(paper, t_end=0.051, save_every=7)  # 51 steps: not a multiple of 7
    assert tr.t[-1] == pytest.approx(0.051)
    np.testing.assert_allclose(np.diff(tr.t[:-1]), 7e-3)
    np.testing.assert_allclose(tr.y[1], symbolic_run.y[7], rtol=1e-12)


def test_blowup_record_names_time_agent_variable_and_term(paper):
    tr = simulate(paper, t_end=0.5)
    b = tr.blowup
    assert b is not None and 0.3 < b.t < 0.33
    assert (b.agent, b.variable, b.name) == ("F4", "s", "F4.s1")
    assert tr.t[-1] == pytest.approx(b.t - 1e-3) == pytest.approx(b.t_last)
    assert np.all(np.isfinite(tr.y))  # only what was computed before the bad step
    assert b.term in {"A s", "g_delayed", "z", "g_unknown", "u_F", "uncertainty"}
    assert abs(b.term_value) == max(abs(v) for v in b.terms.values())
    msg = b.message
    assert msg.startswith(f"blow-up at t = {b.t:.4g} s: F4.s1 ") and b.term in msg


def test_blowup_bound_is_the_scenarios(paper):
    # a bound below the escape stops the run on the first state that leaves it
    from fodesign.scenario.load import parse_yaml, scenario_from_data

    data = parse_yaml(paper.source)
    data["simulation"]["blowup_bound"] = 30.0  # initial states are at most 15
    sc = scenario_from_data(data, source=paper.source + "\n# bound 30\n")
    tr = simulate(sc, t_end=0.3)
    assert tr.blowup is not None and tr.blowup.reason == "bound"
    assert np.abs(tr.y).max() <= 30.0 < abs(tr.blowup.value)
    assert tr.t[-1] < 0.3 and tr.blowup.message.endswith(")")


def test_named_callables_are_recorded_under_their_name(paper, symbolic_run):
    # how the CLI passes compiled C controllers: the simulator never imports codegen
    ctrls = [casadi_controller(follower_controller(paper, i)) for i in range(paper.n_followers)]
    tr = simulate(paper, t_end=0.05, controller=Callables(ctrls, name="c", proposed_law=True))
    assert tr.controller == "c" and tr.options.controller == "c"
    assert _rel(tr.y, symbolic_run.y[: len(tr.t)]) <= 1e-9


def test_proposed_law_callables_get_the_symbolic_jacobian(paper):
    ctrls = [casadi_controller(follower_controller(paper, i)) for i in range(paper.n_followers)]
    exact = simulate(
        paper, t_end=0.02, method="trapezoid", controller=Callables(ctrls, proposed_law=True)
    )
    fd = simulate(paper, t_end=0.02, method="trapezoid", controller=ctrls)
    ref = simulate(paper, t_end=0.02, method="trapezoid")
    assert exact.options.solver_stats.jacobian_evals >= 1
    # the symbolic Jacobian makes the Newton iterations those of the symbolic run
    assert (
        exact.options.solver_stats.newton_iterations == ref.options.solver_stats.newton_iterations
    )
    assert _rel(exact.y, ref.y) <= 1e-9 and _rel(fd.y, ref.y) <= 1e-6


def test_c_string_is_not_resolved_by_the_simulator(paper):
    with pytest.raises(ScenarioError, match="codegen.compile_controller") as exc:
        simulate(paper, t_end=0.01, controller="c")
    assert exc.value.field == "controller"


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(step=0.0), "step"), (dict(t_end=-1.0), "t_end"), (dict(method="rk4"), "method"),
        (dict(controller="lqr"), "controller"), (dict(controller=[lambda **k: k]), "controller"),
        (dict(save_every=0), "save_every"), (dict(window_policy="x"), "window_policy"),
        (dict(step=1.0, t_end=0.5), "step"), (dict(correctors=0), "correctors"),
        (dict(correctors=101), "correctors"), (dict(correctors=2.0), "correctors"),
        (dict(memory_limit=-1.0), "memory_limit"),
    ],
)  # fmt: skip
def test_invalid_options_name_the_field(paper, kwargs, field):
    with pytest.raises(ScenarioError) as exc:
        simulate(paper, **kwargs)
    assert exc.value.field == field


def test_unknown_keyword_rejected(paper):
    with pytest.raises(TypeError):
        simulate(paper, t_end=0.01, stepsize=1e-3)


def test_no_faults_run_differs_only_after_the_fault_window(paper):
    # the fault window starts at 20 s: before it both runs are the same closed loop
    a = simulate(paper, t_end=0.05, faults=False)
    b = simulate(paper, t_end=0.05)
    assert a.options.faults is False
    np.testing.assert_array_equal(a.y, b.y)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_text_progress_draws_only_after_its_delay():
    quiet, loud = _Terminal(), _Terminal()
    p = text_progress(quiet, delay=60.0)
    q = text_progress(loud, delay=0.0)
    for f in (0.25, 0.5, 1.0):
        p(f)
        q(f)
    assert quiet.getvalue() == ""
    assert loud.getvalue().count("\r") == 3 and loud.getvalue().endswith("\n")
    assert "100.0%" in loud.getvalue()


def test_text_progress_prints_plain_lines_off_a_terminal():
    log = io.StringIO()  # not a TTY: a file, a pipe, a CI log
    p = text_progress(log, delay=0.0, t_end=50.0)
    for k in range(1, 101):
        p(k / 100)
    text = log.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert lines == [f"simulate: {10 * k}% (t = {5 * k:g} s)" for k in range(1, 11)]


def test_text_progress_from_a_run_off_a_terminal(paper):
    log = io.StringIO()
    simulate(paper, t_end=0.1, progress=text_progress(log, delay=0.0))
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and 1 <= len(lines) <= 11
    assert lines[-1] == "simulate: 100%"
