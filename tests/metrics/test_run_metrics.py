"""RunMetrics: frozen inside Python, and ``as_dict()`` the very JSON the dict-returning
metrics gave (``data/run_metrics.json``, written by the former ``fodesign/metrics.py`` at
c93da1b on these runs; regenerate with ``python tests/metrics/test_run_metrics.py`` only when
a change is meant to move these numbers, and say why in the commit)."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parent / "data" / "run_metrics.json"
#: (key, faults, controller): the proposed law with and without faults, a baseline (no
#: observers; it leaves its bound at t ~ 0.37 s, so its metrics are of a cut record).
RUNS = (("faults", True, "symbolic"), ("no_faults", False, "symbolic"), ("pid", False, "pid"))


def measured() -> dict:
    """The metrics of short real runs of ``repaired`` with its fault window moved to
    [0.3, 0.6] s and a 0.2 s transient, so every window and fault metric is defined."""
    import fodesign
    from fodesign.graph import hull_weights
    from fodesign.metrics import trajectory_metrics

    sc = fodesign.load_scenario("repaired")
    fol = tuple(dataclasses.replace(f, faults=tuple(dataclasses.replace(w, start=0.3, end=0.6)
                                                    for w in f.faults))
                for f in sc.followers)  # fmt: skip
    sc = dataclasses.replace(sc, followers=fol)
    out = {}
    for key, faults, ctrl in RUNS:
        tr = fodesign.simulate(sc, t_end=1.0, faults=faults, save_every=1, controller=ctrl)
        out[key] = trajectory_metrics(tr, hull_weights=hull_weights(sc), transient=0.2)
    return out


@pytest.fixture(scope="module")
def runs():
    return measured()


def _same(got: object, want: object, where: str) -> None:
    """Equal JSON values: keys in the same order, the same types, floats to 1e-12 relative."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), where
        for k in want:
            _same(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for j, (g, w) in enumerate(zip(got, want, strict=True)):
            _same(g, w, f"{where}[{j}]")
    elif isinstance(want, float) and not isinstance(got, bool):
        assert isinstance(got, int | float), where
        assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, rel=1e-12), (
            where, got, want)  # fmt: skip
    else:
        assert type(got) is type(want) and got == want, (where, got, want)


def test_as_dict_is_the_former_dict_key_for_key(runs):
    want = json.loads(DATA.read_text())
    assert list(want) == [k for k, _, _ in RUNS]
    for key, m in runs.items():
        # through JSON as metrics.json writes it (tuples become lists, inf stays inf)
        _same(json.loads(json.dumps(m.as_dict())), want[key], key)


def test_run_metrics_are_frozen_typed_values(runs):
    from fodesign.metrics import BandTimes, RunMetrics

    m, pid = runs["faults"], runs["pid"]
    assert isinstance(m, RunMetrics) and m.observer is not None and pid.observer is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.rmse = 0.0
    assert m.fault is not None and m.fault.window == (0.3, 0.6) == m.fault_window
    assert runs["no_faults"].fault is None and runs["no_faults"].recovery_time == 0.0
    assert m.windows.fault == (0.3, 0.6) and m.control_effort == m.effort
    assert isinstance(m.settling_band_sensitivity, BandTimes)
    assert m.settling_band_sensitivity.at(0.1) == m.as_dict()["settling_band_sensitivity"]["0.1"]
    assert m.as_dict()["observer_decay"]["law"] == m.observer.decay.law
    with pytest.raises(KeyError):
        m.settling_band_sensitivity.at(0.3)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    text = json.dumps({k: m.as_dict() for k, m in measured().items()}, indent=1)
    DATA.write_text(text + "\n")
