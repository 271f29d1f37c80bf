"""Where a sweep's shards run: worker processes of this machine, or a Dask cluster.

Both give the same thing to :func:`slipmj.sweep.runner.run_sweep`: ``results(task, todo,
kwargs_of, name=...)``, a context manager yielding ``(shard, columns)`` pairs as shards
finish, with a few tasks per worker in flight (every worker busy, a huge grid never queued
all at once), and every task still running cancelled when the block is left by an exception.

Local workers are forked from this process where that is safe (:func:`slipmj.interrupts.
pool_context`): they start at once with the compiled engine already loaded, where a Dask
LocalCluster spent seconds starting and then, on 2 cores, a third of a core on its scheduler
and its messages. A local worker that dies (killed, out of memory) costs only the shards it
held: the pool is started again and they are rerun, up to :data:`WORKER_DEATHS` times.
"""

from __future__ import annotations

import collections
import contextlib
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from slipmj.interrupts import pool_context, process_pool, signals_held
from slipmj.params import check_work_size

IN_FLIGHT_PER_WORKER = 4  # tasks queued per worker: keeps every worker busy, bounds memory
WORKER_DEATHS = 3  # local worker deaths a sweep survives before it stops with an error

Results = Iterator[tuple[int, Any]]
KwargsOf = Callable[[int], dict[str, Any]]


def local_worker_count() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class LocalWorkers:
    """``count`` worker processes on this machine (default: one per core)."""

    def __init__(self, count: int | None = None):
        if count is None:
            count = local_worker_count()  # all cores, however many
        else:
            check_work_size("workers", count)
        self.count = count

    def warm(self) -> None:
        from slipmj.sweep.runner import warm_engine_cache

        warm_engine_cache()  # here, before the fork: every worker inherits the loaded engine

    def map(self, fn: Callable, items: Iterable) -> list:
        """``[fn(item) for item in items]`` on the workers (``fn`` and the items picklable)."""
        items = list(items)
        out: list = [None] * len(items)
        with self.results(_call, list(range(len(items))),
                          lambda i: {"fn": fn, "item": items[i]}, name="map",
                          kept=False) as results:
            for i, value in results:
                out[i] = value
        return out

    @contextlib.contextmanager
    def results(self, task: Callable, todo: list[int], kwargs_of: KwargsOf, *, name: str,
                kept: bool = True) -> Iterator[Results]:
        shards = self._run(task, todo, kwargs_of, kept=kept)
        with contextlib.closing(shards):
            next(shards)  # the workers start now, before any other thread (a progress bar's)
            yield shards

    def _run(self, task: Callable, todo: list[int], kwargs_of: KwargsOf, *, kept: bool):
        """Run ``task`` for every shard of ``todo``; ``kept``: the caller keeps what finished
        (a sweep's shards on disk), which a rerun then skips, unlike a map's results."""
        pending = collections.deque(todo)
        running: dict[Any, int] = {}  # future: shard
        deaths = 0
        started = False
        if not pending:
            yield None  # (results' priming step) and nothing to run
            return
        while pending or running:
            with process_pool(self.count, context=pool_context()) as pool:
                try:
                    while pending or running:
                        # (held: a worker forked meanwhile begins with the stop signals
                        # blocked, until its initializer ignores Ctrl-C; none prints a
                        # KeyboardInterrupt of its own)
                        with signals_held():
                            while pending and len(running) < IN_FLIGHT_PER_WORKER * self.count:
                                # (popped once submitted: submit raises on a broken pool)
                                running[pool.submit(task, **kwargs_of(pending[0]))] = \
                                    pending[0]
                                pending.popleft()
                        if not started:
                            started = True
                            yield None
                        done, _ = wait(running, return_when=FIRST_COMPLETED)
                        for future in sorted(done, key=running.__getitem__):
                            columns = future.result()
                            yield running.pop(future), columns
                except BrokenProcessPool:
                    deaths += 1
                    lost = sorted(running.values())
                    if deaths > WORKER_DEATHS:
                        what = "shards" if kept else "tasks"
                        after = ("the shards written so far are kept: rerun the same command "
                                 "to continue" if kept else "nothing of this run is kept: "
                                 "rerun the command")
                        raise ChildProcessError(
                            f"worker processes died {deaths} times (the last time running "
                            f"{what} {_shard_list(lost)}); {after}, with fewer --workers if "
                            f"they ran out of memory") from None
                    pending.extendleft(reversed(lost))  # rerun first, in order
                    running.clear()


class DaskWorkers:
    """The workers of a Dask cluster (a scheduler's, or a LocalCluster's)."""

    def __init__(self, client):
        self.client = client

    @property
    def count(self) -> int:
        return max(1, len(self.client.scheduler_info()["workers"]))

    def warm(self) -> None:
        from slipmj.sweep.runner import warm_engine_cache

        # Import the engine on every worker now (and compile it where a worker's cache is
        # stale), so an import error shows before any task and the timing is the sweep's.
        self.client.run(warm_engine_cache)

    @contextlib.contextmanager
    def results(self, task: Callable, todo: list[int], kwargs_of: KwargsOf, *, name: str
                ) -> Iterator[Results]:
        from distributed import as_completed

        pending = iter(todo)
        running: dict[Any, int] = {}

        def submit_next():
            shard = next(pending, None)
            if shard is None:
                return None
            future = self.client.submit(task, **kwargs_of(shard), key=f"{name}-{shard}")
            running[future] = shard
            return future

        def shards():
            first = [f for f in (submit_next() for _ in range(IN_FLIGHT_PER_WORKER * self.count))
                     if f]
            queue = as_completed(first)
            for future in queue:
                shard = running.pop(future)
                columns = future.result()
                future.release()
                # refill to a few tasks per worker now connected (clusters grow: SLURM jobs
                # start late)
                while len(running) < IN_FLIGHT_PER_WORKER * self.count and \
                        (nxt := submit_next()) is not None:
                    queue.add(nxt)
                yield shard, columns

        try:
            yield shards()
        except BaseException:
            self.client.cancel(list(running))
            raise


def _call(fn: Callable, item: Any) -> Any:
    return fn(item)


def _shard_list(shards: list[int]) -> str:
    text = ", ".join(map(str, shards[:8]))
    return text + (f" and {len(shards) - 8} more" if len(shards) > 8 else "")
