"""The built-in ``moving`` scenario (issue 13): ``repaired`` with leaders that never stop, and
:func:`fodesign.metrics.leader_speed`, the measure that says so."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from fodesign.cli import main
from fodesign.metrics import hull_distance, leader_motion, leader_speed, rmse
from fodesign.report.changes import change_table, parse_changes
from fodesign.report.relations import relations
from fodesign.scenario import list_scenarios, load_scenario, scenario_text

#: The evaluation window of the fair comparison (s) and how far the hull must move on it:
#: every point of the hull at 5 s is this far from the hull at some later time of the window.
WINDOW = (5.0, 10.0)
MOVES_BY = 1.5
#: The hull speed (mean over the leaders of |dv_k/dt|) stays above this on the window.
MIN_SPEED = 0.35
#: Containment of the moving hull: RMSE of dist(s_i, Co{v_k}) after the transient, below 2 %
#: of the hull's length (2.40, |C+ - C-| of `repaired`).
TRACKING_RMSE = 0.05


def _leaves(node, prefix=""):
    """Every scalar of parsed YAML as (key path, value), paths as in the change markers."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, node


def _under(key: str, marker: str) -> bool:
    """``key`` is the marker's key path or lies inside it."""
    return key == marker or key.startswith((f"{marker}.", f"{marker}["))


@pytest.fixture(scope="module")
def run():
    """The proposed controller on `moving`, T = 10 s, fault-free (the fault starts at 12 s)."""
    import fodesign

    return fodesign.simulate(load_scenario("moving"), t_end=WINDOW[1], faults=False)


# ----------------------------------------------------------------------------- the scenario
def test_moving_is_a_builtin_derived_from_repaired_with_only_leaders_horizon_faults_changed():
    assert "moving" in list_scenarios()
    sc, rep = load_scenario("moving"), load_scenario("repaired")
    assert sc.name == "moving" and relations(sc).derived_from == "repaired"
    new, old = (yaml.safe_load(scenario_text(n)[0]) for n in ("moving", "repaired"))
    for key in ("n_state", "order", "topology", "fuzzy", "controller", "bounds"):
        assert new[key] == old[key], key
    for f_new, f_old in zip(new["followers"], old["followers"], strict=True):
        assert {k: v for k, v in f_new.items() if k != "faults"} == {
            k: v for k, v in f_old.items() if k != "faults"}  # fmt: skip
    # the fault window lies inside the horizon, after the 10 s evaluation runs
    for f in sc.followers:
        (w,) = f.faults
        assert WINDOW[1] < w.start < w.end < sc.simulation.t_end
    assert [ld.name for ld in sc.leaders] == [ld.name for ld in rep.leaders]


def test_every_difference_from_repaired_is_a_marked_change_and_every_change_differs():
    derived, base = scenario_text("moving")[0], scenario_text("repaired")[0]
    rows = change_table(derived, base)
    for row in rows:
        for v in row["values"]:
            assert v["base"] != v["derived"], v["key"]
    marked = [k for ch in parse_changes(derived) for k in ch.keys]
    old = dict(_leaves(yaml.safe_load(base)))
    new = dict(_leaves(yaml.safe_load(derived)))
    differ = {k for k in old.keys() | new.keys() if old.get(k, object()) != new.get(k, object())}
    unmarked = [k for k in differ if not any(_under(k, m) for m in marked)]
    assert differ and not unmarked, unmarked


def test_cli_lists_moving_and_check_exits_0(capsys):
    assert main(["scenario", "list"]) == 0
    assert "moving " in capsys.readouterr().out
    assert main(["check", "moving", "--no-sdp", "-q"]) == 0  # same certificates as repaired


# ----------------------------------------------------------------------------- the moving hull
def test_the_hull_moves_away_from_every_point_it_covered_at_5_s(run):
    t, L = run.t, run.leaders
    assert t[-1] == pytest.approx(WINDOW[1])
    sp = leader_speed(t, L, WINDOW)
    assert sp["speed_min"] > MIN_SPEED and sp["displacement"] > MOVES_BY
    # every point of the hull at 5 s (a segment: 21 convex combinations) leaves the hull by
    # more than MOVES_BY at some time of the window: a follower that stops loses containment
    k5 = int(np.searchsorted(t, WINDOW[0]))
    lam = np.linspace(0.0, 1.0, 21)[:, None]
    points = lam * L[k5, 0] + (1 - lam) * L[k5, 1]
    later = L[k5:]
    farthest = [hull_distance(np.broadcast_to(p, (len(later), 3)), later).max() for p in points]
    assert min(farthest) > MOVES_BY


def test_the_proposed_controller_tracks_the_moving_hull(run):
    t, L = run.t, run.leaders
    err = run.containment_error
    tracked = rmse(t, err, after=WINDOW[0])
    # the same measure for a follower that stays at the hull's midpoint of t = 5 s
    k5 = int(np.searchsorted(t, WINDOW[0]))
    still = hull_distance(np.broadcast_to(L[k5].mean(axis=0), (len(t), 3)), L)
    assert tracked < TRACKING_RMSE < rmse(t, still, after=WINDOW[0])


# ----------------------------------------------------------------------------- leader_speed
def test_leader_speed_is_exact_on_circles():
    t = np.linspace(0.0, math.pi, 20001)
    unit = np.stack([np.cos(t), np.sin(t)], axis=-1)
    v = np.stack([unit, 2.0 * unit + 5.0], axis=1)  # speeds 1 and 2, both from angle 0
    out = leader_speed(t, v[:, :1], (0.5, 2.5))
    assert out["window"] == [0.5, 2.5]
    for key in ("speed_min", "speed_mean", "speed_max"):
        assert out[key] == pytest.approx(1.0, abs=1e-6)
    both = leader_speed(t, v, (0.0, math.pi))
    for key in ("speed_min", "speed_mean", "speed_max"):  # hull speed: mean over the leaders
        assert both[key] == pytest.approx(1.5, abs=1e-6)
    # min_k |v_k(t) - v_k(0)| = 2 sin(t/2) (the unit circle), largest at t = pi
    assert both["displacement"] == pytest.approx(2.0, abs=1e-6)


def test_leader_speed_on_a_non_uniform_grid_and_a_stopped_leader():
    t = np.sort(np.random.default_rng(0).uniform(0.0, 10.0, 40001))
    v = np.stack([np.stack([np.cos(t), np.sin(t)], -1), np.zeros((len(t), 2))], axis=1)
    out = leader_speed(t, v, (1.0, 9.0))
    assert out["speed_mean"] == pytest.approx(0.5, abs=1e-4)  # (1 + 0) / 2
    assert out["displacement"] == 0.0  # one leader never moves: min over the leaders
    assert leader_speed(t, v, (20.0, 30.0)) == {"window": [20.0, 30.0], "speed_min": 0.0,
                                                "speed_mean": 0.0, "speed_max": 0.0,
                                                "displacement": 0.0}  # fmt: skip


def test_leader_motion_is_unchanged_beside_leader_speed():
    t = np.linspace(0.0, 2.0, 2001)
    v = np.stack([np.stack([t, 0 * t], -1), np.stack([3 * t, 0 * t], -1)], axis=1)
    m = leader_motion(t, v, (0.0, 2.0))
    assert set(m.as_dict()) == {"window", "speed_max", "displacement"} and m.window == (0.0, 2.0)
    assert m.speed_max == pytest.approx(3.0) and m.displacement == pytest.approx(6.0)
