"""The one progress counter (fodesign.progress): the ETA text and the every-10-s throttle of the
fair comparison's lines, on a fake clock (no timed tests)."""

from __future__ import annotations

from fodesign.progress import Eta, PlannedProgress, Throttle


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_eta_is_the_rate_so_far_times_the_work_left():
    clock = _Clock()
    eta = Eta(100, clock=clock)
    assert (eta.seconds_left(), eta.bound(), eta.clock_text()) == (None, "ETA —", "?")
    clock.t, eta.done = 20.0, 10  # 2 s per unit, 90 left
    assert eta.seconds_left() == 180.0
    assert (eta.bound(), eta.clock_text()) == ("ETA <= 3.0 min", "3:00")
    clock.t, eta.done = 50.0, 50  # 1 s per unit, 50 left: under a minute in seconds
    assert (eta.bound(), eta.clock_text()) == ("ETA <= 50 s", "0:50")
    eta.done = 120  # past the planned bound (it was an upper bound): nothing left
    assert (eta.seconds_left(), eta.bound()) == (0.0, "ETA <= 0 s")


def test_throttle_lets_one_through_per_period_and_forced_ones_always():
    clock = _Clock()
    th = Throttle(10.0, clock=clock)
    seen = []
    for t, force in [(0, False), (5, False), (10, False), (12, True), (21, False), (22, False)]:
        clock.t = t
        seen.append(th.due(force=force))
    assert seen == [True, False, True, True, False, True]


def test_planned_progress_says_count_and_eta_at_most_every_10_s():
    clock, said = _Clock(), []
    bar = PlannedProgress(100, said.append, clock=clock)
    bar.line("fair comparison: tuning pid", force=True)
    clock.t = 4.0
    bar.add(2)
    bar.line("tuning pid: 1/10 candidates")  # 4 s after the last line: not said
    clock.t = 20.0
    bar.done = 10
    bar.line("tuning pid: 5/10 candidates")
    assert said == ["fair comparison: tuning pid; 0/100 simulations, ETA —",
                    "tuning pid: 5/10 candidates; 10/100 simulations, ETA <= 3.0 min"]  # fmt: skip


def test_campaign_callback_counts_from_the_work_done_before():
    clock, said = _Clock(), []
    bar = PlannedProgress(40, said.append, clock=clock)
    bar.done = 30
    report = bar.cases("evaluating pid")
    clock.t = 15.0
    report(5, 10, {"ok": 5})
    assert bar.done == 35
    assert said == ["evaluating pid: 5/10 cases; 35/40 simulations, ETA <= 2 s"]
