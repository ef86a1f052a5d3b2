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
import threading
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pandas as pd
import yaml

from fodesign.atomic import check_output_dir, is_user_input, write_json, write_text
from fodesign.errors import OutputPathError, ScenarioError, echo
from fodesign.metrics import BAND, TRANSIENT
from fodesign.options import integer, positive
from fodesign.progress import ProgressPrinter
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


def _bar(bar: str, done: int, total: int, counts: dict, t0: float) -> str:
    elapsed = time.perf_counter() - t0
    eta = elapsed / done * (total - done) if done else float("nan")
    eta_s = "?" if eta != eta else f"{int(eta) // 60}:{int(eta) % 60:02d}"
    return (f"{bar} {done}/{total} done, "
            f"{counts['blowup']} blow-up, {counts['error']} error, ETA {eta_s}  ")  # fmt: skip


class _Progress:
    """Cases done / failed / ETA on stderr (or a callback ``progress(done, total, counts)``),
    drawn by the one printer (:class:`fodesign.progress.ProgressPrinter`)."""

    def __init__(self, total: int, callback: Callable | bool | None) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.counts = {"ok": 0, "blowup": 0, "error": 0}
        self.callback = callback
        self.printer = ProgressPrinter(label="sweep")

    def update(self, row: dict) -> None:
        self.done += 1
        self.counts[row["status"]] = self.counts.get(row["status"], 0) + 1
        if callable(self.callback):
            self.callback(self.done, self.total, dict(self.counts))
        elif self.callback:
            self._draw()

    def _draw(self) -> None:
        frac = self.done / self.total if self.total else 1.0
        text = _bar(self.printer.bar(frac), self.done, self.total, self.counts, self.t0)
        self.printer.show(frac, text, text.strip())


#: Seconds to open a TCP connection to ``--scheduler`` and to receive its Dask handshake.
CONNECT_TIMEOUT = 5.0
#: Seconds to wait for the first worker of ``--scheduler`` (``--worker-timeout``).
WORKER_TIMEOUT = 60.0
#: LocalCluster workers per core at most: each is a process with its own sockets and memory.
WORKERS_PER_CORE = 4


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_workers(workers: object, scheduler: str | None = None) -> int | None:
    """``--workers``: an integer >= 1 and, for a LocalCluster, at most 4 x cores (None: cores)."""
    if workers is None:
        return None
    if scheduler is not None:
        return integer(workers, "--workers", lo=1)
    cap = WORKERS_PER_CORE * cores()
    n = integer(workers, "--workers", lo=1)
    if n > cap:
        msg = f"expected at most {cap} LocalCluster workers ({WORKERS_PER_CORE} x {cores()} cores)"
        raise ScenarioError("--workers", f"{msg}, got {n}")
    return n


def _dask_handshake(host: str, port: int, address: str) -> None:
    """Refuse, within :data:`CONNECT_TIMEOUT`, an address that is not a Dask scheduler.

    A scheduler sends its handshake (msgpack with ``pickle-protocol``) as soon as a connection
    opens; distributed's own client waits forever on a service that never answers (an HTTP
    server), its ``timeout`` covering only the TCP connection.
    """
    import socket

    def refuse(got: str) -> ScenarioError:
        msg = f"expected a Dask scheduler address such as tcp://host:8786, got {echo(address)}"
        return ScenarioError("--scheduler", f"{msg} ({got})")

    deadline = time.monotonic() + CONNECT_TIMEOUT
    try:
        sock = socket.create_connection((host, port), timeout=CONNECT_TIMEOUT)
    except TimeoutError:
        raise refuse(f"no connection within {CONNECT_TIMEOUT:g} s") from None
    except OSError as exc:
        raise refuse(exc.strerror or type(exc).__name__) from None
    seen = b""
    with sock:
        while b"pickle-protocol" not in seen and len(seen) < 4096:
            left = deadline - time.monotonic()
            if left <= 0:
                raise refuse(f"a service that sent no Dask handshake within "
                             f"{CONNECT_TIMEOUT:g} s")  # fmt: skip
            sock.settimeout(left)
            try:
                chunk = sock.recv(1024)
            except TimeoutError:
                continue
            except OSError as exc:
                raise refuse(exc.strerror or type(exc).__name__) from None
            if not chunk:
                raise refuse("a service that closed the connection without a Dask handshake")
            seen += chunk
    if b"pickle-protocol" not in seen:
        raise refuse("a service that answered something other than a Dask handshake")


def _connect(scheduler: str, worker_timeout: float):
    """A Client on ``scheduler`` with at least one worker, or exit 2 naming ``--scheduler``."""
    from distributed import Client
    from distributed.comm.addressing import parse_address, parse_host_port

    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ScenarioError("--scheduler", f"expected an address such as tcp://host:8786, got "
                                           f"{echo(scheduler)}")  # fmt: skip
    try:
        scheme, loc = parse_address(scheduler.strip())
        if scheme == "tcp":
            host, port = parse_host_port(loc, default_port=8786)
    except (ValueError, TypeError) as exc:
        raise ScenarioError("--scheduler", f"expected an address such as tcp://host:8786, got "
                                           f"{echo(scheduler)} ({exc})") from None  # fmt: skip
    if scheme not in ("tcp", "inproc"):
        why = {"tls": "tls:// needs the certificates of a Dask security configuration, which "
                      "fodesign does not take", "ucx": "ucx:// needs UCX, which fodesign does "
                      "not set up"}.get(scheme, f"{scheme}:// is not supported")  # fmt: skip
        raise ScenarioError("--scheduler", f"expected a tcp:// address, got {echo(scheduler)} "
                                           f"({why})")  # fmt: skip
    if scheme == "tcp":
        _dask_handshake(host, port, scheduler)
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT:g}s")
    except (OSError, TimeoutError, ValueError) as exc:
        msg = f"expected a reachable Dask scheduler address, got {echo(scheduler)} ({exc})"
        raise ScenarioError("--scheduler", msg) from None
    try:
        client.wait_for_workers(1, timeout=worker_timeout)
    except (TimeoutError, OSError):
        close_client(client)
        msg = f"expected a scheduler with at least one worker, got none at {echo(scheduler)}"
        raise ScenarioError("--scheduler", f"{msg} within {worker_timeout:g} s "
                                           "(--worker-timeout)") from None  # fmt: skip
    except BaseException:
        close_client(client)
        raise
    return client


def scheduler_client(scheduler: str | None, worker_timeout: float = WORKER_TIMEOUT):
    """A Client on ``--scheduler`` with a worker, or None without one (then the work makes
    its own LocalCluster): for the commands that hand a client on (tune, report), so every
    ``--scheduler`` has the connect timeout and ``--worker-timeout`` (exit 2 naming them)."""
    positive(worker_timeout, "--worker-timeout")
    return None if scheduler is None else _connect(scheduler, worker_timeout)


def dask_client(scheduler: str | None, workers: int | None, *,
            worker_timeout: float = WORKER_TIMEOUT):  # fmt: skip
    """``(client, owned)``: a Client on ``scheduler``, or on a new LocalCluster we own (the
    campaign engine's one way to a Dask cluster, used by the tuner and the fair comparison)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        return _connect(scheduler, worker_timeout), True
    n = check_workers(workers) or cores()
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
        client, owned = dask_client(scheduler, workers)
    try:
        if payloads:
            _gather(client, payloads, keys, lambda row, _: (rows.append(row), bar.update(row)))
    finally:
        if owned:
            close_client(client)
    return frame(rows)


def close_client(client) -> None:
    """Close ``client`` and the LocalCluster it owns, ignoring a cluster already going down."""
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
