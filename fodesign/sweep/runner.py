"""Running a campaign on Dask: an embedded ``LocalCluster`` or an existing cluster by address.

:func:`run` draws the missing cases (:mod:`fodesign.sweep.draw`), submits one task per case
(:func:`fodesign.sweep.worker.run_case`), persists each row the moment it returns
(:class:`~fodesign.sweep.store.CaseStore`) and consolidates ``results.parquet`` at the end and
on Ctrl-C. A worker that dies takes only its in-flight cases with it: the scheduler reruns them
on another worker. Rerunning on the same folder computes only the cases without a file.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pandas as pd
import yaml

from fodesign.atomic import check_output_dir, write_json, write_text
from fodesign.errors import OutputPathError, ScenarioError, echo
from fodesign.metrics import BAND, TRANSIENT
from fodesign.options import integer
from fodesign.sweep.draw import base_data, case_at, table_columns
from fodesign.sweep.spec import Campaign, expand_path, load_campaign
from fodesign.sweep.store import CaseStore, frame
from fodesign.sweep.worker import failed_row, run_case, scenario_sha256
from fodesign.versions import PACKAGES, package_versions

SWEEP_PACKAGES = (*PACKAGES, "dask", "distributed", "pyarrow", "pandas")


def jobs(campaign: Campaign, indices: list[int]) -> list[dict]:
    """The task payload of each case (what :func:`~fodesign.sweep.worker.run_case` takes)."""
    base = base_data(campaign)
    opts = {"base_text": campaign.base_text, "t_end": campaign.t_end, "step": campaign.step,
            "method": campaign.method, "controller": campaign.controller,
            "faults": campaign.faults, "band": BAND, "transient": TRANSIENT,
            "seed": campaign.seed, "samples": campaign.samples, "history": campaign.history,
            "engine": campaign.engine}  # fmt: skip
    out = []
    for i in indices:
        c = case_at(campaign, i, base=base)
        out.append({**opts, "index": c.index, "draw": c.draw, "parameters": c.parameters,
                    "assignments": [(list(k), v) for k, v in c.assignments]})  # fmt: skip
    return out


def _bar(done: int, total: int, counts: dict, t0: float) -> str:
    elapsed = time.perf_counter() - t0
    eta = elapsed / done * (total - done) if done else float("nan")
    width = 30
    fill = int(width * done / total) if total else width
    eta_s = "?" if eta != eta else f"{int(eta) // 60}:{int(eta) % 60:02d}"
    return (f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} done, "
            f"{counts['blowup']} blow-up, {counts['error']} error, ETA {eta_s}  ")  # fmt: skip


class _Progress:
    """Cases done / failed / ETA on stderr (or a callback ``progress(done, total, counts)``)."""

    def __init__(self, total: int, callback: Callable | bool | None) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.counts = {"ok": 0, "blowup": 0, "error": 0}
        self.callback = callback

    def update(self, row: dict) -> None:
        self.done += 1
        self.counts[row["status"]] = self.counts.get(row["status"], 0) + 1
        if callable(self.callback):
            self.callback(self.done, self.total, dict(self.counts))
        elif self.callback:
            self._draw()

    def _draw(self) -> None:
        bar = _bar(self.done, self.total, self.counts, self.t0)
        isatty = getattr(sys.stderr, "isatty", None)
        if callable(isatty) and isatty():
            sys.stderr.write(bar + ("\n" if self.done == self.total else ""))
        else:  # a log: plain lines, at most one per 10 % (no carriage-return frames)
            tenth = 10 * self.done // max(self.total, 1)
            if tenth == getattr(self, "_tenth", -1) and self.done != self.total:
                return
            self._tenth = tenth
            sys.stderr.write("sweep: " + bar.removeprefix("\r").strip() + "\n")
        sys.stderr.flush()


def _client(scheduler: str | None, workers: int | None):
    """``(client, owned)``: a Client on ``scheduler``, or on a new LocalCluster we own."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), True
        except (OSError, TimeoutError, ValueError) as exc:
            msg = f"expected a reachable Dask scheduler address, got {echo(scheduler)} ({exc})"
            raise ScenarioError("--scheduler", msg) from None
    n = workers or os.cpu_count() or 1
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=40)  # fmt: skip
    return Client(cluster), True


@contextlib.contextmanager
def _sigint_ignored():
    """Spawn worker processes with SIGINT ignored (an ignored signal survives exec, and Python
    then installs no KeyboardInterrupt handler): Ctrl-C on the terminal's process group stops
    the main process, which closes the cluster, instead of a traceback from every worker."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _check_dir(out: Path, campaign: Campaign) -> None:
    """A folder that holds another campaign's results is refused, not mixed."""
    check_output_dir(out, "--out")
    prev = out / "campaign.yaml"
    if prev.is_file():
        try:
            old = yaml.safe_load(prev.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError):
            old = {}
        if isinstance(old, dict) and old.get("fingerprint") not in (None, campaign.fingerprint):
            raise OutputPathError("--out", f"expected a new folder or one of the same campaign, "
                                           f"got {str(out)!r} with results of another campaign "
                                           "(different settings or base scenario)")  # fmt: skip


#: Scenario-data keys whose numbers are parameters of a formulation or of the run
#: (:mod:`fodesign.symbolic.parameters`): cases that differ only there share one compiled loop.
_NUMERIC_KEYS = {"controller", "baselines", "simulation", "initial", "observer_initial", "order",
                 "start", "end", "effectiveness", "bias"}  # fmt: skip


def _blank(node: object, numeric: bool = False) -> object:
    if isinstance(node, Mapping):
        return {k: _blank(v, numeric or k in _NUMERIC_KEYS) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_blank(v, numeric) for v in node]
    if numeric and isinstance(node, int | float) and not isinstance(node, bool):
        return 0
    return node


def plan_engines(camp: Campaign, payloads: list[dict], others: Sequence[dict] = ()) -> None:
    """Under ``engine: auto``, run a case on the compiled loop only when another case of the
    same request shares its structure (so the compile is paid once for several cases), else on
    the Python loop: a case whose structure is its own (e.g. a drawn bias that is an
    expression) would spend longer compiling than simulating. A function of the request, not
    of the workers, so the table does not depend on their number or order; ``others`` (the
    request's cases already computed, on a resume) count too."""
    if camp.engine != "auto":
        return
    from fodesign.sweep.worker import variant_data

    sigs = [scenario_sha256(_blank(variant_data(j))) for j in payloads]
    count: dict[str, int] = {}
    for sg in [*sigs, *(scenario_sha256(_blank(variant_data(j))) for j in others)]:
        count[sg] = count.get(sg, 0) + 1
    for job, sg in zip(payloads, sigs, strict=True):
        job["engine"] = "auto" if count[sg] > 1 else "python"


def _write_meta(out: Path, campaign: Campaign, info: dict) -> None:
    doc = {"fingerprint": campaign.fingerprint, **campaign.resolved()}
    header = f"# resolved campaign {campaign.name!r}: every default filled in\n"
    write_text(out / "campaign.yaml", header + yaml.safe_dump(doc, sort_keys=False))
    write_json(out / "run.json", info)


def run(
    campaign: Campaign | str | Path,
    *,
    client=None,
    out: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    max_cases: int | None = None,
    progress: Callable[[int, int, dict], object] | bool | None = None,
    summary: bool = True,
) -> pd.DataFrame:
    """Run a campaign and return its results table (one row per case, sorted by case).

    Parameters
    ----------
    campaign : Campaign, or a built-in campaign name or file
    client : distributed.Client, optional
        Use this cluster (the caller keeps it). Otherwise ``scheduler`` (an address such as
        ``tcp://127.0.0.1:8786``) or a new ``LocalCluster`` of ``workers`` processes with one
        thread each (default: the number of cores), closed at the end.
    out : path, optional
        Results folder: per-case files, ``results.parquet``, ``campaign.yaml``, ``run.json``
        and (with ``summary``) ``summary.html``/``summary.md``. Cases already there are reused.
        Without ``out`` nothing is written.
    max_cases : int, optional
        Only the first ``max_cases`` cases of the campaign (a prefix, so a later full run
        resumes it).
    progress : bool or callable
        True: a progress bar on stderr; a callable gets ``(done, total, counts)``.

    Returns
    -------
    pandas.DataFrame
        ``case``, ``draw``, ``seed``, one column per varied parameter, ``status``, ``message``,
        ``success``, ``blowup_time``, ``blowup_agent``, ``blowup_variable``, the metrics of
        :func:`fodesign.metrics.trajectory_metrics`, ``wall_s``, ``solver_s``,
        ``scenario_sha256``.
    """
    camp = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    total = camp.n_cases
    if max_cases is not None:
        total = min(total, integer(max_cases, "--max-cases", lo=1))
    if workers is not None:
        integer(workers, "--workers", lo=1)
    store = None
    if out is not None:
        out = Path(out)
        _check_dir(out, camp)
        store = CaseStore(out, camp.fingerprint)
    reused = {i: r for i, r in (store.rows().items() if store else []) if i < total}
    todo = [i for i in range(total) if i not in reused]
    rows: dict[int, dict] = dict(reused)
    info = {"campaign": camp.name, "cases_total": camp.n_cases, "cases_requested": total,
            "cases_computed": 0, "cases_reused": len(reused), "workers": 0, "scheduler": None,
            "interrupted": False, "versions": package_versions(SWEEP_PACKAGES),
            "scenario_hashes": {"base": scenario_sha256(base_data(camp))}}  # fmt: skip
    owned = False
    if todo and client is None:  # connect before writing anything: a bad address is exit 2
        client, owned = _client(scheduler, workers)
    try:
        if out is not None:
            _write_meta(out, camp, info)
        if todo:
            info["scheduler"] = client.scheduler.address
            info["workers"] = len(client.scheduler_info().get("workers", {}))
            _compute(client, camp, todo, rows, store, info, _Progress(len(todo), progress))
    except KeyboardInterrupt:
        info["interrupted"] = True
        raise
    finally:
        if owned:
            _close(client)
        df = _finish(camp, rows, store, out, info, summary and not info["interrupted"])
    return df


def _gather(client, payloads: list[dict], keys: list[str],
            on_row: Callable[[dict, bool], None]) -> None:  # fmt: skip
    """Submit one task per payload; ``on_row(row, computed)`` as each returns (in any order).

    ``computed`` is False for a task that failed outside :func:`run_case` (e.g. ``KilledWorker``
    after a case killed several workers): its row is ``status: error`` and is not persisted, so
    the next run retries it.
    """
    from distributed import as_completed

    futures = client.map(run_case, payloads, key=keys, pure=False)
    job_of = {f.key: j for f, j in zip(futures, payloads, strict=True)}
    try:
        for fut in as_completed(futures):
            try:
                row, computed = fut.result(), True
            except Exception as exc:  # an infrastructure failure, not the case's own error
                row, computed = failed_row(job_of[fut.key], exc), False
            on_row(row, computed)
    finally:
        client.cancel([f for f in futures if not f.done()])


def _compute(client, camp: Campaign, todo: list[int], rows: dict, store, info: dict,
             bar: _Progress) -> None:  # fmt: skip
    def on_row(row: dict, computed: bool) -> None:
        if computed:
            if store is not None:
                store.write(row)
            info["cases_computed"] += 1
        rows[int(row["case"])] = row
        bar.update(row)

    keys = [f"fodesign-sweep-{camp.fingerprint[:12]}-{i}" for i in todo]
    payloads = jobs(camp, todo)
    plan_engines(camp, payloads, jobs(camp, sorted(rows)))
    _gather(client, payloads, keys, on_row)


def run_variants(
    campaign: Campaign | str | Path,
    variants: Sequence[Mapping[str, object]],
    *,
    cases: Sequence[int] | None = None,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int, dict], object] | bool | None = None,
) -> pd.DataFrame:
    """Run explicit variants on a campaign's cases, in memory (for a tuner; nothing is written).

    Each variant maps dotted scenario paths (as in ``vary``/``grid``) to values set on top of
    each case's draws and grid values (the variant wins where both set a path). With tuning
    seeds as the campaign's draws, ``run_variants(camp, [{"controller.gamma[3-8]": g} for g in
    candidates], cases=range(10))`` evaluates every candidate on the same ten draws.

    Returns
    -------
    pandas.DataFrame
        The rows of :func:`run` plus ``variant`` (the index in ``variants``), one row per
        (variant, case), sorted by variant then case. An invalid value is that row's
        ``status: error``.
    """
    camp = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    idx = (
        list(range(camp.n_cases))
        if cases is None
        else [integer(c, f"cases[{k}]", lo=0, hi=camp.n_cases - 1) for k, c in enumerate(cases)]
    )
    base = base_data(camp)
    case_jobs = jobs(camp, idx)
    payloads = []
    for k, variant in enumerate(variants):
        if not isinstance(variant, Mapping):
            raise ScenarioError(f"variants[{k}]", f"expected a mapping of path: value, got "
                                                  f"{echo(variant)}")  # fmt: skip
        sets, params = [], {"variant": k}
        for path, value in variant.items():
            leaves = expand_path(base, str(path), f"variants[{k}].{path}")
            sets += [(list(leaf), value) for leaf in leaves]
            table_columns(str(path), value, None, params)
        for job in case_jobs:
            payloads.append(
                {
                    **job,
                    "assignments": job["assignments"] + sets,
                    "parameters": {**params, **job["parameters"], **params},
                }
            )
    plan_engines(camp, payloads)
    rows: list[dict] = []
    bar = _Progress(len(payloads), progress)
    token = uuid.uuid4().hex[:12]
    keys = [f"fodesign-variant-{token}-{n}" for n in range(len(payloads))]
    owned = False
    if payloads and client is None:
        client, owned = _client(scheduler, workers)
    try:
        if payloads:
            _gather(client, payloads, keys, lambda row, _: (rows.append(row), bar.update(row)))
    finally:
        if owned:
            _close(client)
    return frame(rows)


def _close(client) -> None:
    cluster = getattr(client, "cluster", None)
    try:
        client.close()
        if cluster is not None:
            cluster.close()
    except Exception:  # noqa: S110 - closing a cluster that is going down anyway
        pass


def engine_summary(df: pd.DataFrame, camp: Campaign) -> dict:
    """``run.json``'s ``engine``: the options asked for, which loops ran, how many distinct
    formulations the cases compiled (``compiled_formulations``), how many cases reused a
    compiled one (``cache_hits``) and how many built the network (``models_built``)."""
    out = {"history": camp.history, "engine": camp.engine, "loop": [],
           "compiled_formulations": 0, "cache_hits": 0, "models_built": 0}  # fmt: skip
    if not len(df) or "engine" not in df:
        return out
    ran = df[df["engine"].astype(str) != ""]
    out["loop"] = sorted(set(ran["engine"].astype(str)))
    comp = ran[ran["engine"] == "c"]
    built = comp["engine_compiled"].astype(bool)
    out["compiled_formulations"] = int(comp.loc[built, "engine_key"].nunique())
    out["cache_hits"] = int((~built).sum())
    out["models_built"] = int(ran["model_built"].astype(bool).sum())
    return out


def _finish(camp, rows, store, out, info, summary: bool) -> pd.DataFrame:
    """Consolidate the folder and return this run's table (cases below ``cases_requested``)."""
    df = frame(list(rows.values()))
    info["engine"] = engine_summary(df, camp)
    if len(df):
        hashes = df["scenario_sha256"] if "scenario_sha256" in df else [""] * len(df)
        info["scenario_hashes"]["cases"] = {
            int(c): h for c, h in zip(df["case"], hashes, strict=True)
        }
    if store is not None:
        store.consolidate()
        _write_meta(out, camp, info)
        if summary and len(df):
            from fodesign.sweep.summary import write_summary

            write_summary(camp, df, out)
    return df
