"""The campaign engine's way to a Dask cluster: a new ``LocalCluster`` or ``--scheduler``.

:func:`dask_client` is the one way the sweep, the tuner and the fair comparison get a cluster;
:func:`scheduler_client` is for the commands that hand a client on. A bad address, a service
that is no Dask scheduler or one without workers is a one-line error naming ``--scheduler``
(exit 2), within :data:`CONNECT_TIMEOUT` and ``--worker-timeout``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time

from fodesign.errors import ScenarioError, echo
from fodesign.options import integer, positive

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
    # CRITICAL: a worker's heartbeat racing the scheduler's shutdown logged an ERROR with two
    # tracebacks to the user's terminal (a report under load); a failed case comes back as
    # its row's error, a lost worker as KilledWorker, so no Dask log is the user's news
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0",
                               silence_logs=logging.CRITICAL)  # fmt: skip
    client = Client(cluster)
    from distributed import fire_and_forget

    from fodesign.sweep.worker import warm_up

    for k, addr in enumerate(client.scheduler_info()["workers"]):  # each imports the solver
        fire_and_forget(client.submit(warm_up, workers=[addr], allow_other_workers=False,
                                      pure=False, key=f"fodesign-warm-up-{k}"))  # fmt: skip
    return client, True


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


def close_client(client) -> None:
    """Close ``client`` and the LocalCluster it owns, ignoring a cluster already going down."""
    cluster = getattr(client, "cluster", None)
    try:
        client.close()
        if cluster is not None:
            cluster.close()
    except Exception:  # noqa: S110 - closing a cluster that is going down anyway
        pass
