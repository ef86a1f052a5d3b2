"""The simulator under a switching topology: one loop per mode, switches on grid points."""

from dataclasses import replace

import numpy as np
import pytest

from fodesign.scenario import load_scenario
from fodesign.scenario.model import SwitchingSpec, TopologyMode, TopologySpec
from fodesign.simulation import simulate
from fodesign.simulation.switching import active_modes, dwell_steps, mode_sequence

H = 1e-3


@pytest.fixture(scope="module")
def fixed():
    return load_scenario("repaired")


@pytest.fixture(scope="module")
def switching():
    return load_scenario("switching")


def _all_equal_modes(sc, k=3, dwell=0.004):
    modes = tuple(TopologyMode(f"copy{j}", sc.edges) for j in range(k))
    return replace(sc, topology=TopologySpec(modes, SwitchingSpec(dwell)))


@pytest.mark.parametrize(
    ("controller", "method"), [("symbolic", "pece"), ("symbolic", "trapezoid"), ("pid", "pece")]
)
def test_equal_modes_give_the_fixed_topology_run_bit_for_bit(fixed, controller, method):
    """Three separately built copies of one graph, switched every 4 steps: same bits."""
    sc = _all_equal_modes(fixed)
    a = simulate(fixed, controller=controller, method=method, t_end=0.03, step=H)
    b = simulate(sc, controller=controller, method=method, t_end=0.03, step=H)
    assert b.options.switching["dwell_steps"] == 4
    assert b.options.switching["first_modes"][:4] == ["copy0", "copy1", "copy2", "copy0"]
    assert np.array_equal(a.t, b.t) and np.array_equal(a.y, b.y)
    assert np.array_equal(a.controls, b.controls)


def test_first_switch_changes_the_run_exactly_at_its_grid_point(fixed, switching):
    """Up to the step before t = dwell the run is the nominal graph's, bit for bit; the step at
    the switching instant already uses the next mode (right-continuous sigma)."""
    dwell = 0.0104  # not a multiple of h: rounded to 10 steps, recorded as 0.01
    sc = replace(switching, topology=replace(switching.topology,
                                              switching=SwitchingSpec(dwell)))  # fmt: skip
    nominal = replace(switching, edges=switching.modes[0].edges, topology=None)
    a = simulate(nominal, t_end=0.02, step=H)
    b = simulate(sc, t_end=0.02, step=H)
    rec = b.options.switching
    assert rec["dwell_steps"] == 10 and rec["dwell"] == pytest.approx(0.01, abs=1e-15)
    assert np.array_equal(a.y[:10], b.y[:10])
    assert not np.array_equal(a.y[10], b.y[10])
    # the lost link L6 -> F1 enters only F1's own equations: at the switching step only F1's
    # states (observer, adaptive laws, plant through u) can differ yet
    lay = b.layout
    changed = np.flatnonzero(a.y[10] != b.y[10])
    assert changed.size and {lay.locate(int(c)).agent for c in changed} == {"F1"}


def test_switching_run_differs_from_each_fixed_mode_and_is_reproducible(switching):
    b1 = simulate(switching, t_end=0.6, step=H)
    b2 = simulate(switching, t_end=0.6, step=H)
    assert np.array_equal(b1.y, b2.y) and b1.blowup is None
    for m in switching.modes[1:]:
        only = simulate(replace(switching, edges=m.edges, topology=None), t_end=0.6, step=H)
        assert not np.allclose(only.y[-1], b1.y[-1])


def test_mode_sequences():
    per = mode_sequence(SwitchingSpec(1.0), 3, 7)
    assert per.tolist() == [0, 1, 2, 0, 1, 2, 0]
    rnd = mode_sequence(SwitchingSpec(1.0, "random", 11), 4, 400)
    again = mode_sequence(SwitchingSpec(1.0, "random", 11), 4, 400)
    other = mode_sequence(SwitchingSpec(1.0, "random", 12), 4, 400)
    assert np.array_equal(rnd, again) and not np.array_equal(rnd, other)
    assert rnd[0] == 0 and np.all(rnd[1:] != rnd[:-1])  # every switch changes the graph
    counts = np.bincount(rnd, minlength=4)
    assert counts.min() > 60  # each of 4 modes about a quarter of 400 intervals
    assert mode_sequence(SwitchingSpec(1.0, "random", 3), 1, 5).tolist() == [0] * 5


def test_active_mode_is_a_function_of_the_step_index_despite_float_time():
    h, per = 0.1, 3
    seq = np.array([0, 1, 2, 0])
    m = np.arange(12)
    t_acc = np.cumsum(np.r_[0.0, np.full(11, h)])  # accumulated: not exactly m*h
    assert not np.array_equal(t_acc, m * h)
    want = seq[m // per]
    assert np.array_equal(active_modes(t_acc, h, per, seq), want)
    assert np.array_equal(active_modes(m * h, h, per, seq), want)
    assert active_modes(np.array([100.0]), h, per, seq).tolist() == [0]  # last interval held
    assert dwell_steps(0.0004, 1e-3) == 1 and dwell_steps(0.25, 1e-3) == 250


def fixed_norm(sc, Y):
    """||(Omega_1 x I) Upsilon + (Omega_2 x I) v|| of (13) for one fixed graph, from graph's
    Laplacian blocks: the independent path the switching version is checked against."""
    from fodesign.graph import laplacian_blocks
    from fodesign.symbolic.network import layout_of

    lay, (om1, om2) = layout_of(sc), laplacian_blocks(sc)
    T = Y.shape[0]
    O = Y[:, lay.observer_offset : lay.adaptive_offset].reshape(T, lay.n_followers, lay.n_state)
    V = Y[:, lay.leader_offset : lay.observer_offset].reshape(T, lay.n_leaders, lay.n_state)
    ytil = np.einsum("ij,tjn->tin", om1, O) + np.einsum("ik,tkn->tin", om2, V)
    return np.sqrt((ytil**2).sum(axis=(1, 2)))


def test_observer_error_uses_the_active_mode(fixed, switching):
    from fodesign.simulation.switching import observer_error_norm

    a = simulate(fixed, t_end=0.02, step=H)
    got = observer_error_norm(fixed, a.t, a.y, step=H, t_end=0.02)
    # a sparse product vs the dense einsum: equal to rounding (summation order differs)
    np.testing.assert_allclose(got, fixed_norm(fixed, a.y), rtol=1e-14, atol=0)
    sc = replace(switching, topology=replace(switching.topology,
                                              switching=SwitchingSpec(0.01)))  # fmt: skip
    b = simulate(sc, t_end=0.02, step=H)
    per_mode = observer_error_norm(sc, b.t, b.y, step=H, t_end=0.02)
    assert np.array_equal(b.observer_error, per_mode)  # what the trajectory records
    first = fixed_norm(replace(sc, edges=sc.modes[0].edges, topology=None), b.y)
    second = fixed_norm(replace(sc, edges=sc.modes[1].edges, topology=None), b.y)
    np.testing.assert_allclose(per_mode[:10], first[:10], rtol=1e-14)  # nominal on [0, 0.01)
    np.testing.assert_allclose(per_mode[10:20], second[10:20], rtol=1e-14)  # leader_loss
    assert not np.allclose(per_mode[10:20], first[10:20])


def test_external_callables_are_refused_when_the_graph_switches(switching):
    from fodesign.errors import ScenarioError
    from fodesign.simulation import Callables

    never = Callables([lambda **kw: {}] * switching.n_followers, name="fixed-graph")
    with pytest.raises(ScenarioError) as exc:
        simulate(switching, controller=never, t_end=0.01, step=H)
    assert exc.value.field == "controller" and "leader_loss" in str(exc.value)
