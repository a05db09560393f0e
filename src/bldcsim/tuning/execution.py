"""Run a batch of independent cases in local worker processes or on a dask.distributed cluster.

Both executors take a picklable function and a list of inputs and yield ``(position, output)``
as each case finishes, in completion order, so the caller can save every result the moment it
exists. The simulation is deterministic given its settings, so both give the same outputs.

Workers compile nothing they can load: they use the parent's numba cache. The cache folder is
``$NUMBA_CACHE_DIR/bldcsim-<source digest>`` (:mod:`bldcsim.jit_cache`), so the workers get the
parent's ``NUMBA_CACHE_DIR`` before they import bldcsim, and a cluster whose workers run another
bldcsim source is refused.
"""

import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol, TypeVar

from bldcsim.config import ConfigError
from bldcsim.jit_cache import folder_in_use

T = TypeVar("T")
R = TypeVar("R")

START_METHOD = "spawn"  # a fresh interpreter per worker: safe with numba and threads
CONNECT_TIMEOUT_S = 10.0
REASON_LENGTH = 300  # characters of an exception kept as a case's reason
DASK_EXTRA = 'pip install "bldcsim[dask]"'


class BatchExecutor(Protocol):
    """Runs ``function`` over ``inputs`` and yields ``(position in inputs, output)``."""

    def run(self, function: Callable[[T], R], inputs: Sequence[T]) -> Iterator[tuple[int, R]]:
        """Yield each case's position and output as it finishes."""
        ...


def available_cores() -> int:
    """CPU cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def error_reason(error: BaseException) -> str:
    """An exception as the one-line reason a failed case is recorded with."""
    text = " ".join(f"{type(error).__name__}: {error}".split())
    return text if len(text) <= REASON_LENGTH else text[:REASON_LENGTH - 3] + "..."


def numba_cache_base() -> Path:
    """The ``NUMBA_CACHE_DIR`` this process's compiled cache lives under."""
    return folder_in_use().parent


def require_dask(address: str) -> None:
    """Refuse a scheduler address when dask.distributed is not installed (the ``dask`` extra).

    Raises
    ------
    ConfigError
        If ``distributed`` cannot be imported.
    """
    try:
        import distributed  # noqa: F401
    except ImportError as error:
        raise ConfigError(f"--scheduler {address}: running on a dask.distributed cluster needs "
                          f"the dask extra ({error}): {DASK_EXTRA}") from None


@contextmanager
def open_executor(workers: int | None = None, scheduler: str | None = None
                  ) -> Iterator[BatchExecutor]:
    """A local process pool (``workers`` processes, default all cores) or, given a scheduler
    address (``tcp://host:port``), a client of that dask.distributed cluster."""
    if scheduler is not None:
        with _DaskExecutor(scheduler) as executor:
            yield executor
    else:
        with _LocalExecutor(workers or available_cores()) as executor:
            yield executor


class _LocalExecutor:
    """``concurrent.futures.ProcessPoolExecutor`` with spawned workers."""

    def __init__(self, workers: int) -> None:
        os.environ["NUMBA_CACHE_DIR"] = str(numba_cache_base())  # inherited by the workers
        self._pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=multiprocessing.get_context(START_METHOD),
            initializer=_init_local_worker)

    def __enter__(self) -> "_LocalExecutor":
        return self

    def __exit__(self, *exc_info: object) -> None:
        # On an interruption, cases not started are dropped; running ones end on their own.
        self._pool.shutdown(wait=exc_info[0] is None, cancel_futures=True)

    def run(self, function: Callable[[T], R], inputs: Sequence[T]) -> Iterator[tuple[int, R]]:
        futures = {self._pool.submit(function, item): k for k, item in enumerate(inputs)}
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            for future in futures:
                future.cancel()


def _init_local_worker() -> None:
    """Leave Ctrl-C to the parent, and exit if the parent dies (``kill -9``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with, args=(parent.sentinel,), daemon=True).start()


def _exit_with(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(1)


class _DaskExecutor:
    """A ``distributed.Client`` of an existing cluster."""

    def __init__(self, address: str) -> None:
        require_dask(address)
        from distributed import Client
        from distributed.comm import get_address_host_port

        try:
            get_address_host_port(address)
        except ValueError as error:
            raise ConfigError(f"--scheduler {address}: expected tcp://host:port ({error})"
                              ) from None
        try:
            self._client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except OSError as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise ConfigError(f"--scheduler {address}: cannot connect ({reason})") from None
        try:
            _share_numba_cache(self._client, address)
        except BaseException:
            self._client.close()
            raise

    def __enter__(self) -> "_DaskExecutor":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._client.close()

    def run(self, function: Callable[[T], R], inputs: Sequence[T]) -> Iterator[tuple[int, R]]:
        from distributed import as_completed as dask_completed

        futures = [self._client.submit(function, item, pure=False) for item in inputs]
        position = {future.key: k for k, future in enumerate(futures)}
        try:
            for future in dask_completed(futures, loop=self._client.loop):
                yield position[future.key], future.result()
        finally:
            self._client.cancel(futures)


def worker_cache_folder() -> str:
    """bldcsim's numba cache folder in the process this runs in (called on the cluster's
    workers)."""
    return str(folder_in_use())


def _share_numba_cache(client: Any, address: str) -> None:
    """Give the cluster's workers this process's ``NUMBA_CACHE_DIR``, restarting them if needed.

    Raises
    ------
    ConfigError
        If the workers run another bldcsim source (another cache digest), or keep another cache
        folder after the restart (workers without a nanny cannot be restarted).
    """
    from distributed.diagnostics.plugin import Environ

    wanted = folder_in_use()
    reported = client.run(worker_cache_folder)
    folders = {Path(folder) for folder in reported.values()}
    if any(folder.name != wanted.name for folder in folders):
        raise ConfigError(f"--scheduler {address}: the workers run another bldcsim source "
                          f"(numba cache {sorted(f.name for f in folders)}, here {wanted.name})")
    if folders - {wanted}:
        client.register_plugin(Environ({"NUMBA_CACHE_DIR": str(wanted.parent)}))
        client.wait_for_workers(len(reported), timeout=CONNECT_TIMEOUT_S)
        folders = {Path(folder) for folder in client.run(worker_cache_folder).values()}
        if folders - {wanted}:
            raise ConfigError(f"--scheduler {address}: the workers' NUMBA_CACHE_DIR is not "
                              f"{wanted.parent} and they cannot be restarted with it")
