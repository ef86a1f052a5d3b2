"""Running a campaign on Dask: an embedded ``LocalCluster`` or an existing cluster by address.

:func:`run` draws the missing cases (:mod:`fodesign.sweep.draw`), submits one task per case
(:func:`fodesign.sweep.worker.run_case`), persists each row the moment it returns
(:class:`~fodesign.sweep.store.CaseStore`) and consolidates ``results.parquet`` at the end and
on Ctrl-C. A worker that dies takes only its in-flight cases with it: the scheduler reruns them
on another worker. Rerunning on the same folder computes only the cases without a file.
"""

from __future__ import annotations

import dataclasses
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pandas as pd
import yaml

from fodesign.atomic import check_output_dir, is_user_input, write_json, write_text
from fodesign.errors import OutputPathError, ScenarioError, echo
from fodesign.options import integer, positive
from fodesign.progress import Eta, ProgressPrinter

# the cluster's public names stay importable from here (as before the split to cluster.py)
from fodesign.sweep.cluster import CONNECT_TIMEOUT as CONNECT_TIMEOUT
from fodesign.sweep.cluster import WORKER_TIMEOUT, check_workers, close_client, dask_client
from fodesign.sweep.cluster import WORKERS_PER_CORE as WORKERS_PER_CORE
from fodesign.sweep.cluster import cores as cores
from fodesign.sweep.cluster import scheduler_client as scheduler_client
from fodesign.sweep.draw import base_data, table_columns
from fodesign.sweep.job import CaseJob, jobs
from fodesign.sweep.spec import Campaign, expand_path, load_campaign
from fodesign.sweep.store import CaseStore, frame
from fodesign.sweep.worker import failed_row, run_case, scenario_sha256, variant_data
from fodesign.versions import PACKAGES, package_versions

SWEEP_PACKAGES = (*PACKAGES, "dask", "distributed", "pyarrow", "pandas")


def _bar(bar: str, eta: Eta, counts: dict) -> str:
    return (f"{bar} {eta.done}/{eta.total} done, {counts['blowup']} blow-up, "
            f"{counts['error']} error, ETA {eta.clock_text()}  ")  # fmt: skip


class _Progress:
    """Cases done / failed / ETA on stderr (or a callback ``progress(done, total, counts)``),
    counted by :class:`fodesign.progress.Eta` and drawn by the one printer
    (:class:`fodesign.progress.ProgressPrinter`)."""

    def __init__(self, total: int, callback: Callable | bool | None) -> None:
        self.eta = Eta(total)
        self.counts = {"ok": 0, "blowup": 0, "error": 0}
        self.callback = callback
        self.printer = ProgressPrinter(label="sweep")

    def update(self, row: dict) -> None:
        self.eta.done += 1
        self.counts[row["status"]] = self.counts.get(row["status"], 0) + 1
        if callable(self.callback):
            self.callback(self.eta.done, self.eta.total, dict(self.counts))
        elif self.callback:
            self._draw()

    def _draw(self) -> None:
        frac = self.eta.done / self.eta.total if self.eta.total else 1.0
        text = _bar(self.printer.bar(frac), self.eta, self.counts)
        self.printer.show(frac, text, text.strip())


#: What a sweep writes into --out: checked before any case runs (a folder named
#: results.parquet, a file named results, a link planted in the folder: exit 2, nothing written).
OUTPUT_FILES = ("results.parquet", "campaign.yaml", "run.json", "summary.html", "summary.md",
                "results/case-*.json", "figures/*.png", "cases/*.yaml")  # fmt: skip
OUTPUT_DIRS = ("results", "figures", "cases")


def _meta_text(campaign: Campaign) -> str:
    """``DIR/campaign.yaml``: the resolved campaign, runnable again (:func:`load_campaign`)."""
    doc = {"fingerprint": campaign.fingerprint, **campaign.resolved()}
    header = f"# resolved campaign {campaign.name!r}: every default filled in\n"
    return header + yaml.safe_dump(doc, sort_keys=False)


def _check_dir(out: Path, campaign: Campaign) -> None:
    """Every output name first; a folder of another campaign is refused, not mixed; the
    campaign file given is never overwritten (only a sweep's own ``campaign.yaml`` may be
    rerun on its folder, which leaves it as it is)."""
    prev = out / "campaign.yaml"
    if is_user_input(prev) and prev.read_bytes() != _meta_text(campaign).encode("utf-8"):
        raise OutputPathError("--out", f"expected a folder other than the campaign file's, got "
                                       f"{echo(str(out))}: the sweep writes its resolved "
                                       "campaign.yaml there, over the campaign given (use "
                                       "another --out)")  # fmt: skip
    own = is_user_input(prev) and not prev.is_symlink()  # its own resolved file: kept as is
    files = [f for f in OUTPUT_FILES if not (own and f == "campaign.yaml")]
    check_output_dir(out, "--out", files=files, dirs=OUTPUT_DIRS)
    if prev.is_file():
        try:
            old = yaml.safe_load(prev.read_text(encoding="utf-8")) or {}
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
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


def plan_engines(camp: Campaign, payloads: list[CaseJob],
                 others: Sequence[CaseJob] = ()) -> list[CaseJob]:  # fmt: skip
    """``payloads`` with the loop each case runs: under ``engine: auto``, the compiled loop
    only when another case of the same request shares its structure (so the compile is paid
    once for several cases), else the Python loop: a case whose structure is its own (e.g. a
    drawn bias that is an expression) would spend longer compiling than simulating. A function
    of the request, not of the workers, so the table does not depend on their number or order;
    ``others`` (the request's cases already computed, on a resume) count too."""
    if camp.engine != "auto":
        return list(payloads)
    sigs = structures(payloads)
    count: dict[str, int] = {}
    for sg in [*sigs, *(scenario_sha256(_blank(variant_data(j))) for j in others)]:
        count[sg] = count.get(sg, 0) + 1
    return [dataclasses.replace(job, engine="auto" if count[sg] > 1 else "python")
            for job, sg in zip(payloads, sigs, strict=True)]  # fmt: skip


def structures(payloads: Sequence[CaseJob]) -> list[str]:
    """Each case's structure: the SHA-256 of its scenario with the numbers blanked (cases of
    one structure share one formulation and one compiled loop)."""
    return [scenario_sha256(_blank(variant_data(j))) for j in payloads]


def _prepare(client, payloads: list[CaseJob]) -> None:
    """Compile ahead: for each structure of ``payloads`` that runs compiled, a two-step run of
    its first case, at a higher priority than any case (result discarded). A request submitted
    while earlier ones run thus has its loop compiled by the next free worker while the other
    runs cases, instead of both workers meeting at its first cases (one compiling, one waiting
    for the build lock)."""
    from distributed import fire_and_forget

    first: dict[str, CaseJob] = {}
    compiled = [j for j in payloads if j.engine != "python"]
    for job, sg in zip(compiled, structures(compiled), strict=True):
        first.setdefault(sg, job)
    jobs_ = [dataclasses.replace(j, options=dataclasses.replace(
        j.options, t_end=2 * j.options.step)) for j in first.values()]  # fmt: skip
    if jobs_:
        token = uuid.uuid4().hex[:12]
        fire_and_forget(client.map(run_case, jobs_, pure=False, priority=1,
                                   key=[f"fodesign-prepare-{token}-{n}"
                                        for n in range(len(jobs_))]))  # fmt: skip


def _write_meta(out: Path, campaign: Campaign, info: dict) -> None:
    text = _meta_text(campaign)
    prev = out / "campaign.yaml"
    try:
        same = prev.is_file() and not prev.is_symlink() and prev.read_bytes() == text.encode()
    except OSError:
        same = False
    if not same:  # a rerun of its own campaign.yaml leaves the file as it is
        write_text(prev, text)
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
    worker_timeout: float = WORKER_TIMEOUT,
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
    worker_timeout : float
        Seconds to wait for the first worker of ``scheduler`` (then exit 2 naming it).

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
    check_workers(workers, scheduler)
    positive(worker_timeout, "--worker-timeout")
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
        client, owned = dask_client(scheduler, workers, worker_timeout=worker_timeout)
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
            close_client(client)
        df = _finish(camp, rows, store, out, info, summary and not info["interrupted"])
    return df


def _gather(client, payloads: list[CaseJob], keys: list[str],
            on_row: Callable[[dict, bool], None]) -> None:  # fmt: skip
    """Submit one task per payload; ``on_row(row, computed)`` as each returns (in any order).

    ``computed`` is False for a task that failed outside :func:`run_case` (e.g. ``KilledWorker``
    after a case killed several workers): its row is ``status: error`` and is not persisted, so
    the next run retries it.
    """
    _collect(client, _submit(client, payloads, keys), payloads, on_row)


def _submit(client, payloads: list[CaseJob], keys: list[str]) -> list:
    return client.map(run_case, payloads, key=keys, pure=False) if payloads else []


def _collect(client, futures: list, payloads: list[CaseJob],
             on_row: Callable[[dict, bool], None]) -> None:  # fmt: skip
    from distributed import as_completed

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
    payloads = plan_engines(camp, jobs(camp, todo), jobs(camp, sorted(rows)))
    _gather(client, payloads, keys, on_row)


@dataclasses.dataclass(eq=False)
class PendingVariants:
    """Variants submitted by :func:`submit_variants`, running on the cluster while the caller
    prepares more; :meth:`result` waits for them (its table is :func:`run_variants`')."""

    client: object
    futures: list
    payloads: list[CaseJob]

    def result(self, progress: Callable[[int, int, dict], object] | bool | None = None
               ) -> pd.DataFrame:  # fmt: skip
        """Wait for every case and return the table, sorted by variant then case."""
        rows: list[dict] = []
        bar = _Progress(len(self.payloads), progress)
        _collect(self.client, self.futures, self.payloads,
                 lambda row, _: (rows.append(row), bar.update(row)))  # fmt: skip
        return frame(rows)

    def cancel(self) -> None:
        """Cancel the cases not finished (the caller gave up: an error, Ctrl-C)."""
        self.client.cancel([f for f in self.futures if not f.done()])


def submit_variants(
    campaign: Campaign | str | Path,
    variants: Sequence[Mapping[str, object]],
    *,
    client,
    cases: Sequence[int] | None = None,
) -> PendingVariants:
    """:func:`run_variants` without waiting: the cases are submitted to ``client`` (required)
    and a :class:`PendingVariants` returned. The fair comparison submits every arm this way
    before it waits for the first, so the workers never idle while it prepares the next."""
    camp, payloads = _variant_payloads(campaign, variants, cases, None, None)
    _prepare(client, payloads)
    token = uuid.uuid4().hex[:12]
    keys = [f"fodesign-variant-{token}-{n}" for n in range(len(payloads))]
    return PendingVariants(client=client, futures=_submit(client, payloads, keys),
                           payloads=payloads)  # fmt: skip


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
    camp, payloads = _variant_payloads(campaign, variants, cases, workers, scheduler)
    owned = False
    if payloads and client is None:
        client, owned = dask_client(scheduler, workers)
    try:
        if not payloads:
            return frame([])
        token = uuid.uuid4().hex[:12]
        keys = [f"fodesign-variant-{token}-{n}" for n in range(len(payloads))]
        return PendingVariants(client=client, futures=_submit(client, payloads, keys),
                               payloads=payloads).result(progress)  # fmt: skip
    finally:
        if owned:
            close_client(client)


def _variant_payloads(campaign, variants, cases, workers, scheduler
                      ) -> tuple[Campaign, list[CaseJob]]:  # fmt: skip
    """The campaign and one job per (variant, case), engines planned (:func:`plan_engines`)."""
    camp = campaign if isinstance(campaign, Campaign) else load_campaign(campaign)
    check_workers(workers, scheduler)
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
            sets += [(tuple(leaf), value) for leaf in leaves]
            table_columns(str(path), value, None, params)
        for job in case_jobs:  # the variant's columns first, its values winning
            columns = {**params, **job.columns, **params}
            payloads.append(dataclasses.replace(job, assignments=job.assignments + tuple(sets),
                                                parameters=tuple(columns.items())))  # fmt: skip
    return camp, plan_engines(camp, payloads)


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
