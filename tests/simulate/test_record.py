"""A run's options and solver counters are frozen values whose JSON is the record the
trajectory file has always held (same keys, values and order)."""

from __future__ import annotations

import dataclasses
import json
import pickle

import numpy as np
import pytest

import fodesign
from fodesign.simulation import SolverStats, TrajectoryOptions

#: The ``options`` keys of a proposed run's trajectory file, in order (the file's format).
PROPOSED_KEYS = ["controller", "faults", "t_end", "step", "method", "correctors",
                 "window_policy", "save_every", "history", "soe_tol", "blowup_bound",
                 "solver_stats", "solver_save_every"]  # fmt: skip


@pytest.fixture(scope="module")
def runs():
    sc = fodesign.load_scenario("repaired")
    return {
        "pece": fodesign.simulate(sc, t_end=0.01, engine="python"),
        "trapezoid": fodesign.simulate(sc, t_end=0.01, method="trapezoid", engine="python"),
        "pid": fodesign.simulate(sc, controller="pid", t_end=0.01, engine="python"),
    }


def test_solver_stats_keep_the_solvers_keys_in_its_order():
    raw = {"steps": 3, "f_evals": 7, "history": "soe", "soe_modes": 12,
           "rows": np.zeros(2), "my_counter": 5}  # fmt: skip
    st = SolverStats.from_mapping(raw)
    assert (st.steps, st.f_evals, st.history, st.soe_modes) == (3, 7, "soe", 12)
    assert st.as_dict() == {"steps": 3, "f_evals": 7, "history": "soe", "soe_modes": 12,
                            "my_counter": 5}  # the array is no counter  # fmt: skip
    assert list(st.as_dict()) == ["steps", "f_evals", "history", "soe_modes", "my_counter"]
    assert st.was_reported("soe_modes") and not st.was_reported("newton_iterations")
    assert st.newton_iterations == 0 and dict(st.extra) == {"my_counter": 5}
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.steps = 4  # type: ignore[misc]


def test_a_run_records_typed_options_and_its_methods_counters(runs):
    pece, trap, pid = runs["pece"], runs["trapezoid"], runs["pid"]
    assert isinstance(pece.options, TrajectoryOptions)
    assert isinstance(pece.options.solver_stats, SolverStats)
    assert pece.options.method == "pece" and pece.options.faults is True
    assert pece.options.solver_stats.steps == len(pece.t) - 1  # every step kept
    # only the implicit method reports Newton's counters
    assert trap.options.solver_stats.was_reported("jacobian_evals")
    assert trap.options.solver_stats.jacobian_evals >= 1
    assert not pece.options.solver_stats.was_reported("jacobian_evals")
    assert pece.proposed and not pid.proposed and pid.options.baseline == "pid"
    assert pid.options.baseline_parameters["kp"] is not None
    for tr in runs.values():  # the report's pool sends trajectories to other processes
        assert pickle.loads(pickle.dumps(tr.options)) == tr.options


def test_the_file_record_has_its_keys_and_reads_back_equal(runs, tmp_path):
    for name, tr in runs.items():
        path = tr.save(tmp_path / f"{name}.npz")
        with np.load(path, allow_pickle=False) as d:
            written = json.loads(str(d["meta"]))["options"]
        want = PROPOSED_KEYS
        if name == "pid":
            want = [*PROPOSED_KEYS[:11], "baseline", "baseline_parameters", *PROPOSED_KEYS[11:]]
        assert list(written) == want
        assert list(written["solver_stats"]) == list(tr.options.solver_stats.reported)
        back = fodesign.load_trajectory(path)
        assert back.options == tr.options  # frozen values, equal field by field
        assert json.dumps(back.options.as_dict()) == json.dumps(written)


def test_an_old_record_without_faults_reads_as_not_saying():
    old = TrajectoryOptions.from_dict({"controller": "symbolic", "step": 1e-3, "method": "pece",
                                       "save_every": 1, "solver_stats": {"steps": 2}})  # fmt: skip
    assert old.faults is None and old.solver_stats.steps == 2
    assert "faults" not in old.as_dict() and old.as_dict()["solver_stats"] == {"steps": 2}
