"""A Dask cluster: the slices of parallel.py run as Dask tasks (`ivdesign solve --scheduler ADDRESS`, or
`--dask local` for a cluster of local worker processes started for the run).

Workers need ivdesign installed (the same version). They get the compiled module by its cache key: a
task carries a Recipe (generator/build/workers.py), with which a worker loads the module from the cache
folder it was built in if it can see it (a shared cache), or else builds it once into its own cache
from the generated sources. If a worker dies, the scheduler runs its tasks again on another one; if it
gives up on a task (KilledWorker), the task goes back to our queue; if it cancels tasks because their
input died with the worker, the setup is sent again and every task in flight goes back to our queue. Nothing is sent over the network
unless an address is given; Dask serialises the tasks with pickle, so connect only to a cluster you
trust (as with any Dask cluster).
"""
from __future__ import annotations

import logging

from .errors import SolveError
from .parallel import Setup, Task, slice_by_name

CONNECT_SECONDS = 20


def _distributed():
    try:
        import distributed
    except ImportError:
        raise SolveError("a Dask cluster needs the `distributed` package: pip install 'ivdesign[dask]'") from None
    return distributed


class Dask:
    """The engine for run_parallel on a Dask cluster: at `address`, or local with `workers` processes."""

    def __init__(self, address: str | None, workers: int = 2):
        self.address = address
        self.workers = workers
        self.client = None
        self.cluster = None
        self.setup = None
        self.setup_future = None

    @property
    def description(self) -> str:
        return f"dask {self.address}" if self.address else f"dask local ({self.workers} workers)"

    def start(self, setup: Setup) -> None:
        self.setup = setup
        if self.client is not None:
            self.setup_future = self.client.scatter(setup, broadcast=True, hash=False)
            return
        distributed = _distributed()
        if self.address is None:
            self.cluster = distributed.LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                                    host="127.0.0.1", dashboard_address=None,
                                                    silence_logs=logging.ERROR)
            self.client = distributed.Client(self.cluster)
        else:
            try:
                self.client = distributed.Client(self.address, timeout=CONNECT_SECONDS)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SolveError(f"--scheduler {self.address}: cannot reach the Dask scheduler "
                                 f"({type(exc).__name__}: {exc})") from None
        # (a local cluster: all its workers, so that the setup below reaches each of them)
        self.client.wait_for_workers(1 if self.address else self.workers, timeout=max(CONNECT_SECONDS, 60))
        # sent once to every worker (it carries the module's sources), then referred to by each task
        self.setup_future = self.client.scatter(setup, broadcast=True, hash=False)

    @property
    def slots(self) -> int:
        return 2 * max(1, sum(self.client.nthreads().values()))

    def submit(self, task: Task, seconds: float):
        return self.client.submit(slice_by_name, self.setup_future, task, seconds, pure=False)

    def wait(self, futures):
        distributed = _distributed()
        try:
            return distributed.wait(futures, return_when="FIRST_COMPLETED").done
        except distributed.client.FuturesCancelledError:
            # the scheduler cancelled tasks whose input died with a worker: they are done (and lost)
            return {f for f in futures if f.status != "pending"}

    def lost(self, exc: BaseException) -> str | None:
        from concurrent.futures import CancelledError

        from distributed.scheduler import KilledWorker

        if isinstance(exc, KilledWorker):  # the scheduler gave up on this task alone
            return "task"
        if isinstance(exc, CancelledError):  # an input (the setup) was lost with a worker
            return "all"
        return None

    def recover(self) -> None:
        # after a lost input: the setup again, to every worker; the tasks in flight go back to the queue
        # (the scheduler may still finish some of them: their results are no longer awaited)
        self.setup_future = self.client.scatter(self.setup, broadcast=True, hash=False)

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None
