"""A loop's additions to its run's record are typed (fodesign.simulation.loops.LoopRecord,
issue 22): the entries that apply in the record's order, then a foreign loop's own."""

from __future__ import annotations

import dataclasses

import pytest

from fodesign.simulation.loops import LoopRecord
from fodesign.simulation.record import TrajectoryOptions


def test_only_the_entries_that_apply_in_the_records_order():
    assert LoopRecord().as_options() == {}
    rec = LoopRecord(baseline="pid", baseline_parameters={"kp": 0.8}, extra={"mine": 2},
                     switching={"modes": ["a", "b"]})  # fmt: skip
    assert list(rec.as_options()) == ["baseline", "baseline_parameters", "switching", "mine"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        rec.baseline = "type1"  # type: ignore[misc]


def test_the_trajectory_options_read_them_back():
    rec = LoopRecord(baseline="pid", baseline_parameters={"kp": 0.8}, extra={"mine": 2})
    opts = TrajectoryOptions.from_dict({"controller": "pid", **rec.as_options()})
    assert (opts.baseline, opts.baseline_parameters, opts.extra) == ("pid", {"kp": 0.8},
                                                                     {"mine": 2})  # fmt: skip
    assert not opts.proposed and TrajectoryOptions.from_dict({"controller": "symbolic"}).proposed
