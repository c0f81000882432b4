"""Executors of a campaign's tasks: a spawn-context process pool (``local``), Dask, inline."""

from __future__ import annotations

import contextlib
import os
import uuid
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from drmpc_verify.campaign.spec import (
    EXECUTORS,
    PIN_THREADS_ENV,
)
from drmpc_verify.campaign.tasks import _crash_record, _init_worker, run_task
from drmpc_verify.errors import OptionError, ScenarioError

__all__ = ["TaskPool"]


@contextlib.contextmanager
def _pinned_env() -> Iterator[None]:
    """Children spawned inside inherit one BLAS/OpenMP thread before they import anything."""
    old = {k: os.environ.get(k) for k in PIN_THREADS_ENV}
    os.environ.update(PIN_THREADS_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _run_local(
    payloads: Sequence[dict[str, Any]], workers: int, on_record: Callable[[dict[str, Any]], None]
) -> None:
    """A spawn-context process pool; a worker that dies is retried alone, then recorded."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    queue = deque(payloads)
    suspects: deque[dict[str, Any]] = deque()
    window = 2 * workers
    with _pinned_env():  # the pool spawns its processes on submit: keep the env until the end
        _local_rounds(ctx, queue, suspects, workers, window, on_record)


def _local_rounds(
    ctx: Any,
    queue: deque[dict[str, Any]],
    suspects: deque[dict[str, Any]],
    workers: int,
    window: int,
    on_record: Callable[[dict[str, Any]], None],
) -> None:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    while queue or suspects:
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(queue) + len(suspects)),
            mp_context=ctx,
            initializer=_init_worker,
            initargs=(os.getpid(),),
        )
        inflight: dict[Any, dict[str, Any]] = {}
        try:
            # Tasks in flight when a worker died are re-run one at a time: the one that
            # kills its worker again is recorded as failed; the others run normally.
            while suspects:
                p = suspects.popleft()
                try:
                    on_record(pool.submit(run_task, p).result())
                except BrokenProcessPool:
                    on_record(
                        _crash_record(p, "the worker process died while running this task (twice)")
                    )
                    raise
            while queue or inflight:
                while queue and len(inflight) < window:
                    # popped only once submitted: a pool broken by a worker dying since the
                    # last wait refuses the submit, and the task stays queued for the next pool
                    fut = pool.submit(run_task, queue[0])
                    inflight[fut] = queue.popleft()
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for f in done:
                    p = inflight.pop(f)
                    try:
                        rec = f.result()
                    except BrokenProcessPool:
                        inflight[f] = p
                        raise
                    on_record(rec)
        except BrokenProcessPool:
            for f, p in inflight.items():
                if f.done() and not f.cancelled() and f.exception() is None:
                    on_record(f.result())
                else:
                    suspects.append(p)
            pool.shutdown(wait=True, cancel_futures=True)
            continue
        except BaseException:
            _kill_pool(pool)
            raise
        # every result is in: the idle workers exit on their own (the pool's thread joins
        # them) while the caller writes the outputs
        pool.shutdown(wait=False)


def _kill_pool(pool: Any) -> None:
    """Stop a process pool now (interrupt): cancel the queue and terminate our own workers."""
    procs = list(getattr(pool, "_processes", {}).values())  # the pool's own processes, by object
    pool.shutdown(wait=False, cancel_futures=True)
    for pr in procs:
        with contextlib.suppress(Exception):
            pr.terminate()
    for pr in procs:
        with contextlib.suppress(Exception):
            pr.join(timeout=5)


def _connect(scheduler: str) -> Any:
    """A client of the Dask scheduler at ``scheduler`` (unreachable -> ScenarioError)."""
    from drmpc_verify._extras import require

    Client = require("distributed", "a campaign on a Dask scheduler").Client

    try:
        return Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScenarioError(
            "--scheduler", scheduler, f"a reachable Dask scheduler ({type(exc).__name__}: {exc})"
        ) from None


def _run_dask(
    payloads: Sequence[dict[str, Any]],
    workers: int,
    client: Any,
    on_record: Callable[[dict[str, Any]], None],
) -> None:
    """dask.distributed: ``client`` (a scheduler's), else a LocalCluster of processes."""
    import logging

    from drmpc_verify._extras import require

    require("distributed", "a campaign on a Dask cluster")
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    own = client is None
    if own:
        with _pinned_env():
            cluster = LocalCluster(
                n_workers=min(workers, len(payloads)),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
                env=dict(PIN_THREADS_ENV),
            )
        client = Client(cluster)
    run = uuid.uuid4().hex[:8]
    futures = []
    try:
        by_key: dict[str, dict[str, Any]] = {}
        for p in payloads:
            key = f"drmpc-task-{p['task_id']}-{run}"
            by_key[key] = p
            futures.append(client.submit(run_task, p, key=key, pure=False))
        for f in as_completed(futures):
            p = by_key[f.key]
            try:
                rec = f.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, CancelledError, ...
                rec = _crash_record(p, f"{type(exc).__name__}: {exc}")
            on_record(rec)
            f.release()
    finally:
        with contextlib.suppress(Exception):
            client.cancel(futures)
        if own:
            client.close()
            if cluster is not None:
                cluster.close()


class TaskPool:
    """The campaign executors kept open across several batches of tasks (a search).

    ``with TaskPool("local", workers=2) as pool: records = pool.run(payloads)`` runs the
    payloads (:func:`run_task` plain dicts) on the same worker processes batch after batch,
    so that a sequential search (``drmpc-verify margins``) pays for process start-up and the
    per-worker caches (:func:`worker_cache`) once.  ``local``: a spawn-context process pool
    with one BLAS thread per worker; ``dask``: a LocalCluster (or ``scheduler``);
    ``inline``: this process.  A task whose worker dies is recorded as failed and the pool
    is rebuilt.  Records come back in the order of the payloads.
    """

    def __init__(
        self, executor: str = "local", *, workers: int | None = None, scheduler: str | None = None
    ) -> None:
        if executor not in (*EXECUTORS, "inline"):
            raise OptionError("executor", executor, list(EXECUTORS))
        if scheduler and executor != "dask":
            raise ScenarioError("--scheduler", scheduler, "only with --executor dask")
        self.executor, self.workers = executor, workers or default_workers()
        self.scheduler = scheduler
        self._pool: Any = None
        self._client: Any = None
        self._cluster: Any = None

    def __enter__(self) -> TaskPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _local(self) -> Any:
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            with _pinned_env():
                self._pool = ProcessPoolExecutor(
                    max_workers=self.workers,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_init_worker,
                    initargs=(os.getpid(),),
                )
        return self._pool

    def _dask(self) -> Any:
        if self._client is None:
            import logging

            from distributed import Client, LocalCluster

            if self.scheduler:
                self._client = _connect(self.scheduler)
            else:
                with _pinned_env():
                    self._cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                        env=dict(PIN_THREADS_ENV),
                    )
                self._client = Client(self._cluster)
        return self._client

    def run(self, payloads: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
        """Run one batch; one record per payload, in order."""
        if self.executor == "inline":
            return [run_task(p) for p in payloads]
        if self.executor == "dask":
            client = self._dask()
            tag = uuid.uuid4().hex[:8]
            futs = [
                client.submit(run_task, p, key=f"drmpc-task-{p['task_id']}-{tag}", pure=False)
                for p in payloads
            ]
            out = []
            for p, f in zip(payloads, futs, strict=True):
                try:
                    out.append(f.result())
                except Exception as exc:  # noqa: BLE001 - KilledWorker, ...
                    out.append(_crash_record(p, f"{type(exc).__name__}: {exc}"))
            return out
        from concurrent.futures.process import BrokenProcessPool

        pool = self._local()
        futs = [pool.submit(run_task, p) for p in payloads]
        out = []
        broken = False
        for p, f in zip(payloads, futs, strict=True):
            try:
                out.append(f.result())
            except BrokenProcessPool:
                broken = True
                out.append(_crash_record(p, "the worker process died while running this task"))
        if broken:
            _kill_pool(pool)
            self._pool = None
        return out

    def close(self) -> None:
        """Shut the worker processes down (waiting for them; queued tasks are cancelled)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._client is not None:
            with contextlib.suppress(Exception):
                self._client.close()
            self._client = None
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
            self._cluster = None


def _run_inline(
    payloads: Sequence[dict[str, Any]], on_record: Callable[[dict[str, Any]], None]
) -> None:
    for p in payloads:
        on_record(run_task(p))
