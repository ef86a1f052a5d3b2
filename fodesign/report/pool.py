"""The report's independent work on worker processes, one per core.

The closed-loop runs and the leaders' chaos tests of a report do not depend on each other, so
:func:`run_tasks` runs them on a pool of ``workers`` processes (``spawn``: no state of the
parent is shared) and hands back each task's value -- or the exception it raised, pickled by
:class:`fodesign.errors.FodesignError`'s state -- in submission order. With ``workers=1``
everything runs here, in order (the ``--quick`` report and the tests: a pool costs its start).
The runtime sweep and the per-update timing are not tasks: they measure wall time and run
alone, after the pool has stopped.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Task:
    """One call ``fn(*args, **kwargs)``; ``label`` names it on the progress stream; tasks of
    lower ``rank`` start first (the long ones: a pool that ends on a long task idles)."""

    label: str
    fn: Callable[..., Any]
    args: tuple = ()
    kwargs: dict | None = None
    rank: int = 0

    def __call__(self) -> Any:
        return self.fn(*self.args, **(self.kwargs or {}))


@dataclass(frozen=True)
class Outcome:
    """What a :class:`Task` gave: ``value``, or the ``error`` it raised (then ``value`` is None)."""

    task: Task
    value: Any = None
    error: BaseException | None = None


def default_workers() -> int:
    """One process per core, at most 2 (the report has few long tasks: two to four)."""
    return max(1, min(2, os.cpu_count() or 1))


def run_tasks(
    tasks: Sequence[Task],
    *,
    workers: int,
    done: Callable[[Outcome, int], object] | None = None,
) -> list[Outcome]:
    """Run ``tasks`` on ``workers`` processes; ``done(outcome, finished)`` as each one ends.

    Parameters
    ----------
    tasks : sequence of Task
        Started by ``rank``, then in order (the pool takes them first come).
    workers : int
        Processes; 1 runs every task in this process, in order.
    done : callable, optional
        Called in this process with each outcome and how many have finished.

    Returns
    -------
    list of Outcome
        In the order of ``tasks``. A task that raised has its exception in ``error``; an
        exception that is not an ``Exception`` (KeyboardInterrupt) stops the pool and
        propagates. The workers ignore SIGINT (a terminal's Ctrl-C signals the whole group):
        this process terminates them, at once, and raises.
    """
    outcomes: list[Outcome | None] = [None] * len(tasks)
    start = sorted(range(len(tasks)), key=lambda k: tasks[k].rank)
    if workers <= 1 or len(tasks) <= 1:
        for n, k in enumerate(start, 1):
            task = tasks[k]
            try:
                outcomes[k] = Outcome(task, value=task())
            except Exception as exc:  # noqa: BLE001 -- handed to the caller, which decides
                outcomes[k] = Outcome(task, error=exc)
            if done is not None:
                done(outcomes[k], n)
        return outcomes  # type: ignore[return-value]
    ctx = multiprocessing.get_context("spawn")
    before = {p.pid for p in multiprocessing.active_children()}
    with ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=ctx,
                             initializer=_ignore_interrupt) as pool:  # fmt: skip
        pending = {pool.submit(tasks[k]): k for k in start}  # a Task is its own call
        try:
            finished = 0
            while pending:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in ready:
                    k = pending.pop(fut)
                    exc = fut.exception()
                    if exc is not None and not isinstance(exc, Exception):
                        raise exc
                    outcomes[k] = Outcome(tasks[k], value=None if exc else fut.result(),
                                          error=exc)  # fmt: skip
                    finished += 1
                    if done is not None:
                        done(outcomes[k], finished)
        except BaseException:
            # Ctrl-C reaches this process only (the workers ignore it: no traceback from
            # them); stop what they run now, not when their task ends
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in multiprocessing.active_children():
                if proc.pid not in before:
                    proc.terminate()
            raise
    return outcomes  # type: ignore[return-value]


def _ignore_interrupt() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
