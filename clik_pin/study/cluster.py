"""Dask executors for sweeps: a running scheduler (``--dask ADDRESS``) or a local cluster (``local[:N]``).

Dask is optional (``pip install "clik-pin[dask]"``). :func:`dask_executor` yields a
:class:`concurrent.futures.Executor` (``distributed.Client.get_executor()``) that the sweep
engine (:func:`clik_pin.study.sweep.run_sweep`) uses like a process pool: results stream back
as they finish into the same atomic CSV checkpoints. Tasks whose worker dies are rerun by the
scheduler on another worker; rows are keyed by point, so every point ends in the CSV once.

A local cluster listens on 127.0.0.1 only (its status page on a free port); each worker is one
process with one thread (the runs are pure Python and NumPy on small matrices).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Any

from clik_pin.exceptions import InvalidArgument

#: ``local`` or ``local:N``.
LOCAL = re.compile(r"^local(?::(\d+))?$")
#: Workers of ``--dask local`` without a count.
DEFAULT_LOCAL_WORKERS = 2
#: Seconds to wait for a scheduler before giving up.
CONNECT_TIMEOUT = 5.0  # [s]


class SchedulerUnreachable(InvalidArgument):
    """The Dask scheduler at an address cannot be reached (a usage error, exit code 2)."""


def _require_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise InvalidArgument(
            "--dask needs Dask's distributed scheduler: pip install \"clik-pin[dask]\" (dask[distributed])"
        ) from None
    return distributed


@contextmanager
def dask_client(spec: str, *, timeout: float = CONNECT_TIMEOUT, oversubscribe: bool = False) -> Iterator[Any]:
    """A ``distributed.Client`` for ``spec``: ``local[:N]`` (a LocalCluster of N processes) or an address.

    Raises:
        SchedulerUnreachable: If no scheduler answers at the address within ``timeout``.
        InvalidArgument: If Dask is not installed, or ``local:N`` has N < 1 or more workers than
            cores without ``oversubscribe`` (checked before Dask is imported).
    """
    local = LOCAL.match(spec)
    if local:
        from clik_pin.processes import check_workers, usable_cores

        workers = int(local.group(1)) if local.group(1) else min(DEFAULT_LOCAL_WORKERS, usable_cores())
        check_workers(workers, option="--dask local:N", oversubscribe=oversubscribe)
    distributed = _require_distributed()
    if local:
        cluster = distributed.LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        )
        try:
            with distributed.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = distributed.Client(spec, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as error:
        raise SchedulerUnreachable(
            f"cannot reach the Dask scheduler at {spec!r} ({type(error).__name__}); start one with "
            "`dask scheduler` and give its address (tcp://HOST:8786), or use --dask local:N"
        ) from None
    with client:
        yield client


@contextmanager
def dask_executor(spec: str, *, timeout: float = CONNECT_TIMEOUT, oversubscribe: bool = False) -> Iterator[Executor]:
    """A :class:`concurrent.futures.Executor` on the Dask cluster of ``spec`` (see :func:`dask_client`)."""
    with dask_client(spec, timeout=timeout, oversubscribe=oversubscribe) as client:
        executor: Executor = client.get_executor()
        yield executor
