"""Running a campaign's unfinished tasks: one loop over a :class:`concurrent.futures.Executor`,
whichever executor runs them (a thread of this process, local worker processes, or a Dask
cluster through ``distributed.Client.get_executor()``)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import (
    Executor,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    as_completed,
)
from contextlib import contextmanager
from typing import Any

from offboard_fxt.errors import UserError
from offboard_fxt.sim.campaign.run import run_one
from offboard_fxt.sim.campaign.spec import RunTask
from offboard_fxt.sim.campaign.store import RunStore


@contextmanager
def _dask_executor(scheduler: str, connect_timeout_s: float) -> Iterator[Executor]:
    try:
        from distributed import Client
    except ImportError:
        raise UserError(
            "--scheduler needs dask.distributed: pip install 'offboard-fxt[campaign]'"
        ) from None
    try:
        client = Client(scheduler, timeout=f"{connect_timeout_s}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"--scheduler: cannot reach Dask scheduler {scheduler!r}: {exc}") from None
    try:
        # pure=False: every task is a new simulation, never a cached result of an equal one
        with client.get_executor(pure=False) as ex:
            yield ex
    finally:
        client.close()


@contextmanager
def make_executor(n_tasks: int, *, workers: int | None = None, scheduler: str | None = None,
                  connect_timeout_s: float = 10.0) -> Iterator[Executor]:
    """The executor of a campaign run (a context manager; it is shut down on exit).

    Parameters
    ----------
    n_tasks : int
        Number of tasks to run (caps the local process count).
    workers, scheduler, connect_timeout_s
        See :func:`execute`.
    """
    if scheduler:
        with _dask_executor(scheduler, connect_timeout_s) as ex:
            yield ex
        return
    n = workers if workers and workers > 0 else (os.cpu_count() or 1)
    if n == 1:
        # one thread of this process: no worker processes to start (nor their JIT warm-up),
        # and each row is still saved as soon as its run ends
        with ThreadPoolExecutor(max_workers=1) as ex:
            yield ex
        return
    with ProcessPoolExecutor(max_workers=min(n, n_tasks)) as ex:
        yield ex


def run_tasks(executor: Executor, todo: Sequence[RunTask], store: RunStore,
              on_done: Callable[[RunTask, dict[str, Any]], None] | None = None,
              fn: Callable[[Any], dict[str, Any]] = run_one) -> int:
    """Submit every task to ``executor`` (``fn(task)``, default :func:`run_one`; picklable for
    worker processes) and save each row as it completes.

    On any error (a failed run, Ctrl-C) the pending tasks are cancelled and the error is
    raised; rows saved before it stay on disk, so a restart resumes from them.

    Returns
    -------
    int
        Number of runs simulated.
    """
    futs: dict[Future, RunTask] = {}
    try:
        for t in todo:
            futs[executor.submit(fn, t)] = t
        for fut in as_completed(futs):
            t = futs[fut]
            row = fut.result()
            store.save(t, row)
            if on_done:
                on_done(t, row)
    except BaseException:
        for f in futs:
            f.cancel()
        raise
    return len(todo)


def execute(
    tasks: Sequence[RunTask],
    store: RunStore,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_done: Callable[[RunTask, dict[str, Any]], None] | None = None,
    connect_timeout_s: float = 10.0,
    fn: Callable[[Any], dict[str, Any]] = run_one,
) -> int:
    """Run the tasks that are not finished yet; save each result as it arrives.

    Parameters
    ----------
    tasks : sequence of RunTask
        Tasks (finished ones are skipped).
    store : RunStore
        Where results go.
    workers : int, optional
        Local worker processes (default: every core). 1 runs in this process (one thread).
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``, or a ``LocalCluster``'s
        address); when given, runs are submitted there instead of to local processes.
    on_done : callable, optional
        Called ``on_done(task, row)`` after each result is saved (progress reporting).
    connect_timeout_s : float
        How long to try to reach the Dask scheduler [s].
    fn : callable
        What runs one task and returns its row (default :func:`run_one`, a campaign run; any
        task with ``controller`` and ``key`` attributes that the store can name).

    Returns
    -------
    int
        Number of runs simulated now.
    """
    todo = [t for t in tasks if not store.done(t)]
    if not todo:
        return 0
    with make_executor(len(todo), workers=workers, scheduler=scheduler,
                       connect_timeout_s=connect_timeout_s) as ex:
        return run_tasks(ex, todo, store, on_done, fn)
