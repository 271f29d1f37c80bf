"""Run a sweep on every local core, or on an existing Dask cluster.

This process owns the directory: it hands out one task per unfinished shard and writes each
task's rows as a shard the moment it comes back (see :mod:`slipmj.sweep.store`), so workers
need no shared file system. Locally the workers are processes forked from this one
(:mod:`slipmj.sweep.executors`); with ``scheduler`` they are the cluster's. A worker that dies
mid-task costs only its tasks, which run again. Interrupting the sweep (Ctrl-C, SIGTERM,
SIGKILL) loses at most the shards in flight, and no worker runs on (local workers block SIGINT
and die with this process); rerunning the same command continues with the missing ones.

One sweep at a time per directory (:mod:`slipmj.sweep.lock`); everything that can be checked
(grid, settings, scheduler address, directory) is checked before the lock and the manifest are
written. Each point's run is bounded by the engine (outcome ``step_limit``), so no point can
hang a sweep. :func:`dask_client` (a scheduler's client, or a LocalCluster) also serves
``slipmj compare --scheduler`` (:mod:`slipmj.comparison`) and the Dask baseline of
``scripts/bench_sweep.py``.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from slipmj.interrupts import run_interruptibly
from slipmj.params import ParameterError, check_work_size, limits_enabled
from slipmj.sweep.batch import run_batch
from slipmj.sweep.executors import DaskWorkers, LocalWorkers, local_worker_count
from slipmj.sweep.grid import Grid, default_batch, shard_bounds
from slipmj.sweep.lock import LOCK_NAME, SweepLock
from slipmj.sweep.store import MANIFEST, SweepStore, check_same_sweep, read_existing_manifest

ENGINES = ("analytic", "mujoco")


@dataclass(frozen=True)
class SweepReport:
    """What a ``run_sweep`` call did.

    points: grid size; shards: total shards; skipped: shards already finished before this call;
    computed: shards computed now (damaged: those of them whose file was damaged or foreign,
    with the reason); seconds: wall time of this call's computation; workers: worker
    processes used (local, or the Dask cluster's); outcomes, periods: counts over the shards
    computed now.
    """

    directory: Path
    points: int
    shards: int
    skipped: int
    computed: int
    computed_points: int
    seconds: float
    workers: int
    batch: int
    outcomes: dict[str, int] = field(default_factory=dict)
    periods: dict[int, int] = field(default_factory=dict)
    damaged: dict[int, str] = field(default_factory=dict)  # shard: why it was recomputed

    @property
    def points_per_second(self) -> float:
        return self.computed_points / self.seconds if self.seconds > 0 else float("nan")


# The modules a sweep row depends on: a change to any of them makes a different sweep, so an
# edited engine never resumes (and silently mixes with) shards made by the old one.
_ROW_CODE = ("analytic", "control.py", "mechanics.py", "analysis.py", "outcomes.py",
             "params.py", "result.py", "sweep/batch.py", "pendulum.py", "swing.py",
             "strategies", "starts.py", "terrain.py")
_ENGINE_CODE = {"analytic": (), "mujoco": ("mujoco_engine", "api.py")}


def code_digest(engine: str = "analytic") -> str:
    """SHA-256 (first 16 hex digits) of the source files that determine a sweep row."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in (*_ROW_CODE, *_ENGINE_CODE.get(engine, ())):
        path = root / name
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path] if path.exists() else []
        for f in files:
            digest.update(f.relative_to(root).as_posix().encode())
            digest.update(f.read_bytes())
    return digest.hexdigest()[:16]


def warm_engine_cache() -> None:
    """Run one short gait here so that numba's on-disk cache of the engine is current.

    Local workers then load the compiled engine from disk instead of each compiling it at
    once (after an install or an engine change, that is ~15 s of CPU per worker, all at the
    same time); with a fresh cache this costs a few milliseconds.
    """
    from slipmj import analytic
    from slipmj.params import GaitInit, ModelParams, RunSettings

    gait = (1.2, 0.8, 82.0, 0.2, 0.15)
    analytic.run_raw(GaitInit(*gait), ModelParams(), RunSettings(steps=2))
    # the workers' own kernel (a compiled batch), else each compiles it at once on its own
    run_batch(np.array([gait]), first_point=0, model={}, run={"steps": 2})


@contextlib.contextmanager
def dask_client(*, scheduler: str | None, workers: int | None) -> Iterator[object]:
    """A distributed Client: on ``scheduler`` (an address like tcp://host:8786), or on a
    LocalCluster of ``workers`` processes (default: all cores) with one thread each."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        check_cluster_options(scheduler=scheduler, workers=workers)
        client = connect_scheduler(scheduler)
        with client:
            yield client
        return
    n = workers if workers is not None else local_worker_count()
    check_cluster_options(scheduler=None, workers=n)
    if workers is not None:  # (all cores by default, however many)
        check_work_size("workers", workers)
    warm_engine_cache()

    def start() -> tuple[object, object]:
        # Processes, not threads: the engine holds the GIL. Loopback only, and no dashboard;
        # its HTTP server (health checks) takes any free port rather than the shared 8787.
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", silence_logs=logging.CRITICAL,
                               preload=["slipmj.sweep.worker_setup"],  # workers ignore SIGINT
                               scheduler_kwargs={"dashboard": False,
                                                 "dashboard_address": "127.0.0.1:0"})
        try:
            return cluster, Client(cluster)
        except BaseException:
            cluster.close()
            raise

    # Started in a helper thread with SIGINT/SIGTERM blocked (run_interruptibly): the worker
    # processes inherit that, so a Ctrl-C in a terminal (sent to the whole process group)
    # reaches only this process, which acts on it at once, in any phase of the start.
    cluster, client = run_interruptibly(start, on_abandon=_close_cluster)
    with cluster, client:
        yield client


def _close_cluster(pair) -> None:
    cluster, client = pair
    client.close(timeout=2)
    cluster.close(timeout=2)


SCHEDULER_TIMEOUT = 20.0  # s: the whole handshake with an existing scheduler


def connect_scheduler(address: str):
    """A Client of the Dask scheduler at ``address``; ParameterError if none answers within
    :data:`SCHEDULER_TIMEOUT` s or if what answers is not a Dask scheduler.

    The whole handshake is bounded: a probe first connects and asks the server who it is
    (Dask's ``identity``), all under one timeout, so a server that accepts the connection
    but never speaks Dask (an HTTP server, say) or speaks something else is refused before
    a Client, whose own timeout covers only the connection, is made."""
    from distributed import Client

    identity = run_interruptibly(lambda: _probe(address), timeout=SCHEDULER_TIMEOUT + 1,
                                 timeout_error=lambda: _no_answer(address))
    if not (isinstance(identity, dict) and identity.get("type") == "Scheduler"):
        raise ParameterError(f"{address!r} answered, but not as a Dask scheduler (its "
                             f"identity: {str(identity)[:120]})")
    return run_interruptibly(
        lambda: Client(address, timeout=f"{SCHEDULER_TIMEOUT:g}s"),
        timeout=2 * SCHEDULER_TIMEOUT, on_abandon=lambda c: c.close(timeout=2),
        timeout_error=lambda: _no_answer(address))


def _no_answer(address: str) -> ParameterError:
    return ParameterError(f"no Dask scheduler answered at {address!r} within "
                          f"{SCHEDULER_TIMEOUT:g} s; check the address and that the scheduler "
                          f"runs")


def _probe(address: str):
    """Dask's ``identity`` of the server at ``address`` (connection, handshake and reply
    within SCHEDULER_TIMEOUT s); ParameterError if it cannot be had."""
    import asyncio

    from distributed.comm import connect

    async def ask():
        comm = await connect(address, timeout=SCHEDULER_TIMEOUT)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        return asyncio.run(asyncio.wait_for(ask(), SCHEDULER_TIMEOUT))
    except TimeoutError:
        raise _no_answer(address) from None
    except OSError as err:
        raise ParameterError(f"cannot reach the Dask scheduler at {address!r}: {err}") \
            from None
    except Exception as err:  # something answered, but not in Dask's protocol
        raise ParameterError(f"{address!r} answered, but not as a Dask scheduler "
                             f"({type(err).__name__}: {str(err)[:160]})") from None


def check_cluster_options(*, scheduler: str | None, workers: int | None) -> None:
    """Refuse a malformed scheduler address or worker count (None: the default) before
    anything starts."""
    if scheduler is not None:
        if workers is not None:
            raise ParameterError("--workers applies to the local cluster only; with --scheduler "
                                 "the cluster's own workers run the sweep")
        from distributed.comm import parse_address

        scheme, location = parse_address(scheduler) if isinstance(scheduler, str) \
            else ("", "")
        port = location.rsplit(":", 1)[-1] if ":" in location else ""
        if scheme not in ("tcp", "tls", "ws", "wss", "ucx") or not port.isdigit() \
                or not location.rsplit(":", 1)[0] or " " in location:
            raise ParameterError(f"--scheduler must be a Dask scheduler address such as "
                                 f"tcp://10.0.0.5:8786, got {scheduler!r}")
    elif workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                  or workers < 1):
        raise ParameterError(f"workers must be an integer >= 1, got {workers!r}")


def run_sweep(grid: Grid, directory: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, batch: int | None = None, engine: str = "analytic",
              grid_text: str | None = None, progress: bool = True) -> SweepReport:
    """Sweep ``grid`` into ``directory``, continuing an interrupted sweep of the same grid.

    scheduler: address of an existing Dask scheduler; None runs on ``workers`` local
        processes (default all cores). batch: points per task (default
        :func:`slipmj.sweep.grid.default_batch`; a resumed sweep keeps the batch it started with).
    engine: "analytic" (default) or "mujoco" (slow; for small sweeps).
    """
    from slipmj import __version__

    if engine not in ENGINES:
        raise ParameterError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int)
                              or batch < 1):
        raise ParameterError(f"batch must be an integer >= 1 point, got {batch!r}")
    check_cluster_options(scheduler=scheduler, workers=workers)
    directory = prepare_sweep_directory(directory)
    extra = {"engine": engine, "slipmj_version": __version__, "code": code_digest(engine)}
    manifest = {"fingerprint": grid.fingerprint(extra=extra), **extra,
                "grid": grid.describe(), "model": grid.params.to_dict(),
                "run": grid.settings.to_dict(), "points": grid.size}
    with contextlib.ExitStack() as stack:
        stack.enter_context(SweepLock(directory))
        old = read_existing_manifest(directory)
        if old is not None:
            # Refuse a different sweep before any cluster starts; a resumed sweep keeps its
            # batch.
            check_same_sweep(old, {**manifest, "batch": batch or old.get("batch")}, directory)
            batch = old["batch"]
        def connect() -> DaskWorkers:  # (only once it is needed: a finished sweep needs none)
            return DaskWorkers(stack.enter_context(dask_client(scheduler=scheduler,
                                                               workers=None)))

        pool = LocalWorkers(workers) if scheduler is None else None
        if batch is None:  # the default batch depends on the cluster's size
            pool = pool or connect()
            batch = default_batch(grid.size, pool.count)
        bounds = shard_bounds(grid.size, batch)
        manifest.update(batch=batch, shards=len(bounds))
        store = SweepStore.create_or_resume(directory, manifest, grid_text=grid_text,
                                            schema=getattr(grid, "schema", None))
        done = store.finished()
        todo = [i for i in range(len(bounds)) if i not in done]
        if todo:
            pool = pool or connect()
            pool.warm()
        report = _compute(pool, store, grid, bounds, todo, engine=engine, progress=progress)
        n_workers = pool.count if todo else 0
    return SweepReport(directory=directory, points=grid.size, shards=len(bounds),
                       skipped=len(bounds) - len(todo), workers=n_workers, batch=batch,
                       damaged=dict(store.damaged), **report)


def prepare_sweep_directory(directory: str | Path) -> Path:
    """The sweep directory, created if missing; refused if it is not a folder, cannot be
    created or written, or is a non-empty folder that holds no sweep."""
    if not os.fspath(directory):
        raise ParameterError("--out is empty; give a sweep directory")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ParameterError(f"--out {str(directory)!r} exists and is not a folder; give a new "
                             f"or empty folder, or a sweep directory to continue")
    if not directory.exists():
        try:
            directory.mkdir(parents=True)
        except OSError as err:
            raise ParameterError(f"cannot create the sweep directory {str(directory)!r}: "
                                 f"{err.strerror}") from None
    elif not (directory / MANIFEST).exists() and any(
            p.name != LOCK_NAME for p in directory.iterdir()):
        raise ParameterError(
            f"--out {str(directory)!r} exists, is not empty and holds no sweep "
            f"({MANIFEST} missing); choose a new or empty directory")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise ParameterError(f"the sweep directory {str(directory)!r} is not writable")
    return directory


def _compute(pool, store: SweepStore, grid: Grid, bounds: list[tuple[int, int]],
             todo: list[int], *, engine: str, progress: bool) -> dict:
    """Run the ``todo`` shards on ``pool`` (:mod:`slipmj.sweep.executors`), writing each as it
    comes back."""
    from tqdm import tqdm

    outcomes: Counter[str] = Counter()
    periods: Counter[int] = Counter()
    todo_points = sum(bounds[i][1] - bounds[i][0] for i in todo)
    start = time.perf_counter()
    if todo:
        points = grid.points()
        model, run = grid.params.to_dict(), grid.settings.to_dict()
        limits = limits_enabled()  # the workers rebuild the settings under the same rule

        def kwargs_of(i: int) -> dict:
            a, b = bounds[i]
            return {"points": points[a:b], "first_point": a, "model": model, "run": run,
                    "engine": engine, "limits": limits}

        # a grid may name its own task (slipmj.stability.maps); gait grids run run_batch
        task = getattr(grid, "task", run_batch)
        name = f"slipmj-shard-{store.manifest['fingerprint'][:16]}"
        with pool.results(task, todo, kwargs_of, name=name) as results, \
                tqdm(total=grid.size, initial=grid.size - todo_points, unit="pt",  # whole points
                     disable=not progress, desc="sweep", smoothing=0.1) as bar:
            for i, columns in results:
                store.write_shard(i, columns)
                outcomes.update(columns["outcome"].tolist())
                periods.update(int(n) for n in columns["n"] if n > 0)
                bar.update(len(columns["point"]))
    seconds = time.perf_counter() - start
    return {"computed": len(todo), "computed_points": todo_points, "seconds": seconds,
            "outcomes": dict(outcomes), "periods": dict(sorted(periods.items()))}
