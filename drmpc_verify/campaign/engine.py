"""Run a campaign into a directory: lock, resume, refuse another campaign's directory,
report corrupt records, dispatch to an executor, write the outputs.

The names of the whole engine are re-exported here (``spec``, ``parse``, ``tasks``,
``executors``, ``records``), as before the split.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drmpc_verify.campaign import executors as _executors
from drmpc_verify.campaign import parse as _parse
from drmpc_verify.campaign import records as _records
from drmpc_verify.campaign import spec as _spec
from drmpc_verify.campaign import tasks as _tasks
from drmpc_verify.campaign.executors import *  # noqa: F403 (re-exported: __all__)
from drmpc_verify.campaign.executors import (
    _connect,
    _run_dask,
    _run_inline,
    _run_local,
    default_workers,
)
from drmpc_verify.campaign.parse import *  # noqa: F403
from drmpc_verify.campaign.records import *  # noqa: F403
from drmpc_verify.campaign.records import (
    CampaignResults,
    _record_state,
    load_campaign,
    write_outputs,
)
from drmpc_verify.campaign.spec import *  # noqa: F403
from drmpc_verify.campaign.spec import EXECUTORS, MANIFEST_SCHEMA, Campaign, TaskSpec
from drmpc_verify.campaign.tasks import *  # noqa: F403
from drmpc_verify.campaign.tasks import _OCP_PARTS, _payload, _structure_key
from drmpc_verify.errors import OptionError, ScenarioError

#: Every public name of the campaign package (re-exported by ``drmpc_verify.campaign``).
__all__ = ["run_campaign", "CampaignRun"]
__all__ += _spec.__all__
__all__ += _parse.__all__
__all__ += _records.__all__
__all__ += _tasks.__all__
__all__ += _executors.__all__


def run_campaign(
    campaign: Campaign,
    directory: str | Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    stream: Any = None,
    force: bool = False,
) -> CampaignRun:
    """Run every task of ``campaign`` that has no record in ``directory`` yet, then write outputs.

    Parameters
    ----------
    campaign : Campaign
        The validated campaign (:func:`load_campaign_file`).
    directory : str or Path
        Output directory (created; the records go to ``tasks/``).
    executor : {"local", "dask", "inline"}
        ``local``: a spawn-context process pool of ``workers`` processes (default: the
        usable cores); ``dask``: dask.distributed at ``scheduler``, else a LocalCluster of
        ``workers`` processes with one thread each; ``inline``: in this process (debugging).
    retry_failed : bool
        Also re-run the tasks whose record says ``failed``.
    force : bool
        Use a directory that holds a different campaign (another name or base scenario):
        its task records are removed and its outputs replaced.  Without it, such a
        directory is refused (:class:`ScenarioError`) before anything is written.
    workers : int, optional
        Worker processes (``local``, or the LocalCluster of ``dask``).
    scheduler : str, optional
        Address of a dask.distributed scheduler (``dask`` only).
    progress : bool, optional
        Show the ``done / total, failures, ETA`` line on ``stream`` (``True`` by default).
    stream : file-like, optional
        Where progress and notes go (default stderr).

    Returns
    -------
    CampaignRun
        The counts of this invocation and :class:`CampaignResults` read back from disk.

    Notes
    -----
    Corrupt task records (empty, truncated, not JSON, another schema) are reported on
    ``stream`` and in :attr:`CampaignRun.corrupt`, and re-run.  Each record is written
    atomically to ``directory/tasks/<id>.json`` as its task finishes, so an interrupted
    campaign loses only the tasks in flight, and running it again on the same directory
    runs only what is missing.
    """
    _check_run_options(executor, scheduler, workers)
    tasks = campaign.tasks()
    d, replace = _check_directory(campaign, directory, force)  # before anything is written
    t_start = time.monotonic()
    client = _connect_and_create(d, scheduler)
    with _DirLock(d), contextlib.ExitStack() as stack:
        if client is not None:
            stack.callback(client.close)
        tdir = _prepare_directory(campaign, tasks, d, force=force, replace=replace)
        existing, corrupt = _existing_records(tasks, tdir, retry_failed)
        if corrupt:
            _warn_corrupt(campaign, d, corrupt, stream)
        todo = _todo(campaign, tasks, existing)
        rec = _Recorder(tdir, _Progress(campaign.name, len(tasks), len(existing), progress, stream))
        _dispatch(executor, todo, workers, client, rec)
        results = load_campaign(d)
        write_outputs(results)
    return CampaignRun(
        directory=d,
        total=len(tasks),
        reused=len(existing),
        ran=rec.ran,
        failed=rec.failed,
        failing_monitor=rec.fails,
        corrupt=tuple(tid for tid, _ in corrupt),
        wall_s=time.monotonic() - t_start,
        results=results,
    )


class _Progress:
    """``done / total, failures, ETA`` through :class:`drmpc_verify.progress.Progress`: one
    rewritten line on a terminal, else a line every few seconds."""

    def __init__(
        self, name: str, total: int, already: int, enabled: bool, stream: Any = None
    ) -> None:
        from drmpc_verify.progress import Progress

        self.bar = Progress(enabled=enabled, stream=stream, plain_every=5.0)
        self.name, self.total, self.already = name, total, already
        self.done = self.failed = self.failed_monitors = 0
        self.t0 = time.monotonic()

    def update(self, rec: Mapping[str, Any]) -> None:
        self.done += 1
        self.failed += rec.get("status") != "ok"
        self.failed_monitors += rec.get("verdict") == "fails"
        if self.bar.active:
            self.bar.update(message=self._line(), force=self.already + self.done == self.total)

    def _line(self) -> str:
        from drmpc_verify.progress import hms

        el = time.monotonic() - self.t0
        n = self.already + self.done
        left = self.total - n
        eta = f"{hms(el / self.done * left)}" if self.done else "?"
        resumed = f" ({self.already} from before)" if self.already else ""
        return (
            f"campaign {self.name}: {n}/{self.total} done{resumed}, {self.failed} failed, "
            f"{self.failed_monitors} failing a monitor, elapsed {hms(el)}, ETA {eta}"
        )

    def close(self) -> None:
        if self.bar.tty and self.done:
            self.bar.close(self._line())


@dataclass(frozen=True, slots=True, kw_only=True)
class CampaignRun:
    """What :func:`run_campaign` did: counts of this invocation and the results on disk."""

    directory: Path
    total: int
    reused: int
    ran: int
    failed: int
    failing_monitor: int
    wall_s: float
    results: CampaignResults
    #: Ids of the tasks whose record was corrupt (truncated, not JSON, ...) and was re-run.
    corrupt: tuple[str, ...] = ()


class _DirLock:
    """An exclusive ``flock`` on DIR/.lock: two campaigns never run into one directory."""

    def __init__(self, directory: Path) -> None:
        self.path = directory / ".lock"
        self.fh: Any = None

    def __enter__(self) -> _DirLock:
        import fcntl

        self.fh = open(self.path, "a+")  # noqa: SIM115
        try:
            fcntl.flock(self.fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.close()
            raise ScenarioError(
                "-o", str(self.path.parent), "a directory no other campaign is running in"
            ) from None
        return self

    def __exit__(self, *exc: object) -> None:
        import fcntl

        fcntl.flock(self.fh, fcntl.LOCK_UN)
        self.fh.close()


def _check_same_campaign(c: Campaign, d: Path, force: bool) -> bool:
    """Refuse a directory that holds a different campaign (another name or base scenario),
    unless ``force``; returns whether it holds a different one (then replaced)."""
    mf = d / "campaign.json"
    if not mf.exists():
        return False
    try:
        manifest = json.loads(mf.read_text(encoding="utf-8"))
        old = manifest["campaign"]
        old_name, old_digest = old["name"], old["base_digest"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        if force:
            return True
        raise ScenarioError(
            "--output",
            str(d),
            f"a campaign directory whose campaign.json can be read ({type(exc).__name__}); "
            "--force to replace it",
        ) from None
    if old_name == c.name and old_digest == c.base.digest():
        return False
    if force:
        return True
    what = (
        f"campaign {old_name!r}"
        if old_name != c.name
        else f"campaign {old_name!r} of another base scenario"
    )
    raise ScenarioError(
        "--output",
        str(d),
        f"a directory of campaign {c.name!r} or a new one (it holds {what}; "
        "choose another -o, or --force to replace it)",
    )


def _check_directory(campaign: Campaign, directory: str | Path, force: bool) -> tuple[Path, bool]:
    """The output directory (not a file) and whether it holds another campaign that ``force``
    replaces (refused without it: :func:`_check_same_campaign`)."""
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise ScenarioError("-o", str(d), "a directory (a file of that name exists)")
    return d, _check_same_campaign(campaign, d, force)


def _connect_and_create(d: Path, scheduler: str | None) -> Any:
    """The Dask client of ``scheduler`` (if given; before anything is written), then the
    directory ``d`` created; returns the client (``None`` without a scheduler)."""
    client = _connect(scheduler) if scheduler else None
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        if client is not None:
            client.close()
        raise ScenarioError("-o", str(d), f"a directory that can be created ({exc})") from None
    return client


def _check_run_options(executor: str, scheduler: str | None, workers: int | None) -> None:
    """The executor, its scheduler and the number of workers (before anything is read)."""
    if executor not in (*EXECUTORS, "inline"):
        raise OptionError("executor", executor, list(EXECUTORS))
    if scheduler and executor != "dask":
        raise ScenarioError("--scheduler", scheduler, "only with --executor dask")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ScenarioError("--workers", workers, "a positive integer")


def _prepare_directory(
    campaign: Campaign, tasks: Sequence[TaskSpec], d: Path, *, force: bool, replace: bool
) -> Path:
    """Under the lock: DIR/tasks without interrupted writes, the campaign checked again, another
    campaign's records removed (``--force``), the manifest written; returns DIR/tasks."""
    tdir = d / "tasks"
    tdir.mkdir(exist_ok=True)
    for stale in tdir.glob(".*.tmp"):  # a write interrupted by a kill (we hold the lock)
        stale.unlink(missing_ok=True)
    _check_same_campaign(campaign, d, force)  # again, under the lock
    if replace:  # --force over another campaign: its records go
        ours = {f"{t.task_id}.json" for t in tasks}
        for f in tdir.glob("*.json"):
            if f.name not in ours:
                f.unlink(missing_ok=True)
    _write_manifest(campaign, tasks, d)
    return tdir


def _existing_records(
    tasks: Sequence[TaskSpec], tdir: Path, retry_failed: bool
) -> tuple[dict[str, dict[str, Any]], list[tuple[str, str]]]:
    """The records to keep (by task id; failed ones too unless ``retry_failed``) and the
    corrupt ones (task id, why)."""
    existing: dict[str, dict[str, Any]] = {}
    corrupt: list[tuple[str, str]] = []
    for t in tasks:
        state, rec, why = _record_state(tdir / f"{t.task_id}.json")
        if state == "corrupt":
            corrupt.append((t.task_id, why))
        if rec is not None and not (retry_failed and rec["status"] != "ok"):
            existing[t.task_id] = rec
    return existing, corrupt


def _warn_corrupt(c: Campaign, d: Path, corrupt: list[tuple[str, str]], stream: Any) -> None:
    """One ``warning:`` line naming (the first five of) the corrupt records, run again."""
    shown = ", ".join(f"tasks/{tid}.json ({why})" for tid, why in corrupt[:5])
    more = f" and {len(corrupt) - 5} more" if len(corrupt) > 5 else ""
    print(
        f"warning: campaign {c.name}: {len(corrupt)} corrupt task record(s) in "
        f"{d}, run again: {shown}{more}",
        file=stream or sys.stderr,
    )


def _todo(
    campaign: Campaign, tasks: Sequence[TaskSpec], existing: Mapping[str, Any]
) -> list[dict[str, Any]]:
    """The payloads of the tasks without a record, grouped by OCP structure (stable), so that
    a worker's consecutive tasks reuse its OCP."""
    return [
        _payload(campaign, t)
        for t in sorted(
            (t for t in tasks if t.task_id not in existing),
            key=lambda t: _structure_key(
                "ocp", t.scenario, _OCP_PARTS, {"controller": t.controller}
            )[1],
        )
    ]


class _Recorder:
    """Writes each record atomically to DIR/tasks/<id>.json as it arrives, counts it and
    advances the progress line."""

    def __init__(self, tdir: Path, progress: _Progress) -> None:
        self.tdir, self.progress = tdir, progress
        self.ran = self.failed = self.fails = 0

    def __call__(self, rec: dict[str, Any]) -> None:
        from drmpc_verify.io import atomic_write_text
        from drmpc_verify.jsonio import dumps

        atomic_write_text(self.tdir / f"{rec['task_id']}.json", dumps(rec, indent=1) + "\n")
        self.ran += 1
        self.failed += rec["status"] != "ok"
        self.fails += rec.get("verdict") == "fails"
        self.progress.update(rec)


def _dispatch(
    executor: str, todo: list[dict[str, Any]], workers: int | None, client: Any, rec: _Recorder
) -> None:
    """Run the payloads on the executor (``local``, ``dask`` or ``inline``; ``workers``
    processes, default the usable cores), then close the progress line."""
    n = workers or default_workers()
    try:
        if not todo:
            return
        if executor == "local":
            _run_local(todo, n, rec)
        elif executor == "dask":
            _run_dask(todo, n, client, rec)
        else:
            _run_inline(todo, rec)
    finally:
        rec.progress.close()


def _write_manifest(c: Campaign, tasks: Sequence[TaskSpec], d: Path) -> None:
    from drmpc_verify.io import atomic_write_text

    manifest = {
        "schema": MANIFEST_SCHEMA,
        "campaign": c.to_dict(),
        "base_scenario": c.base.to_dict(),
        "tasks": [{"task_id": t.task_id, "params": t.params, "seed": t.seed} for t in tasks],
    }
    atomic_write_text(d / "campaign.json", json.dumps(manifest, indent=1, allow_nan=False) + "\n")
    if c.source_text:
        atomic_write_text(d / "campaign.toml", c.source_text)
