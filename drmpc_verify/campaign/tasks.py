"""What a worker runs: the task record (:func:`run_task`), the per-process cache, the
parent watchdog, and the task functions (:func:`closed_loop_task`, :func:`stand_in_task`)."""

from __future__ import annotations

import contextlib
import copy
import hashlib
import importlib
import math
import os
import sys
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from drmpc_verify.campaign.spec import (
    PIN_THREADS_ENV,
    RECORD_SCHEMA,
    WALL_CLOCK_KEYS,
    Campaign,
    TaskInput,
    TaskSpec,
    _canon,
)
from drmpc_verify.errors import DrmpcError
from drmpc_verify.jsonio import jsonable
from drmpc_verify.scenario import Scenario

__all__ = ["closed_loop_task", "exit_with_parent", "run_task", "stand_in_task", "worker_cache"]

_CACHE: OrderedDict[Any, Any] = OrderedDict()


_CACHE_SIZE = 8


_TASK_FUNCS: dict[str, Callable[[TaskInput], Mapping[str, Any]]] = {}


def worker_cache(key: Any, build: Callable[[], Any]) -> Any:
    """Per-process cache (LRU, a few entries) for expensive objects such as a CasADi solver.

    A task function calls ``worker_cache(("drmpc", ocp_digest), lambda: build_solver(...))``;
    consecutive tasks in the same worker process with the same key reuse the object.
    The object must not carry state from one run to the next (warm starts are per run).

    Parameters
    ----------
    key : hashable
        The object's identity (e.g. the kind and the OCP digest).
    build : callable
        ``() -> object``, called when the key is not cached.

    Returns
    -------
    object
        The cached or newly built object.
    """
    try:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    except KeyError:
        pass
    obj = build()
    _CACHE[key] = obj
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return obj


def _init_worker(parent: int | None = None) -> None:
    """Process-pool initializer: one BLAS/OpenMP thread; Ctrl-C is the parent's business;
    the worker exits when the campaign process dies (:func:`exit_with_parent`)."""
    import signal

    os.environ.update(PIN_THREADS_ENV)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    exit_with_parent(parent)


#: Seconds between two looks of the watchdog at the parent process.
WATCHDOG_PERIOD_S = 0.5


def exit_with_parent(parent: int | None = None, period: float = WATCHDOG_PERIOD_S) -> None:
    """Make this (worker) process exit when its parent dies, even by SIGKILL.

    Two mechanisms: on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (the kernel kills the
    worker the moment the parent's thread that spawned it exits); everywhere, a daemon
    thread that compares ``os.getppid()`` with the parent at start every ``period``
    seconds (a worker re-parented to init or a subreaper exits with status 1).  Without
    them, a SIGKILLed campaign leaves its workers running a task to the end.

    Parameters
    ----------
    parent : int, optional
        The pid of the parent as the parent saw it (default: ``os.getppid()`` now); a
        worker whose parent already differs exits at once.
    period : float, optional
        Seconds between two checks of the daemon thread (0.5 by default).
    """
    import signal
    import threading

    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(period)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="drmpc-parent-watchdog", daemon=True).start()


def _resolve_task(ref: str) -> Callable[[TaskInput], Mapping[str, Any]]:
    fn = _TASK_FUNCS.get(ref)
    if fn is None:
        mod, _, attr = ref.partition(":")
        fn = getattr(importlib.import_module(mod), attr)
        _TASK_FUNCS[ref] = fn
    return fn


def _overall(monitors: Mapping[str, Any]) -> str | None:
    """``fails`` if a monitor fails, ``holds`` if all hold; monitors of kind ``stronger``
    (claims stronger than anything the paper proves) are reported but not part of it."""
    verdicts = [m.get("verdict") for m in monitors.values() if m.get("kind") != "stronger"]
    if not verdicts:
        return None
    if "fails" in verdicts:
        return "fails"
    return "holds" if all(v == "holds" for v in verdicts) else "inconclusive"


def _record(
    payload: Mapping[str, Any],
    *,
    error: dict[str, Any] | None,
    summary: dict[str, Any] | None,
    monitors: dict[str, Any],
    timing: dict[str, Any],
) -> dict[str, Any]:
    """The task record (:data:`RECORD_SCHEMA`): ``ok`` without ``error``, else ``failed``."""
    return {
        "schema": RECORD_SCHEMA,
        "task_id": payload["task_id"],
        "params": payload["params"],
        "seed": payload["seed"],
        "derived": payload["derived"],
        "scenario_digest": payload["scenario_digest"],
        "status": "ok" if error is None else "failed",
        "error": error,
        "summary": summary,
        "monitors": monitors,
        "verdict": None if error is not None else _overall(monitors),
        "timing": timing,
    }


def _error_record(
    payload: Mapping[str, Any], error: dict[str, Any], timing: dict[str, Any]
) -> dict[str, Any]:
    return _record(payload, error=error, summary=None, monitors={}, timing=timing)


def run_task(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Run one task in this process and return its complete record; never raises.

    ``payload`` is the plain dict the engine sends to a worker (:func:`_payload`).
    """
    t0 = time.perf_counter()
    c0 = time.process_time()
    timing: dict[str, Any] = {
        "worker_pid": os.getpid(),
        "started_at": time.time(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }
    try:
        fn = _resolve_task(payload["task"])
        inp = TaskInput(
            task_id=payload["task_id"],
            scenario=Scenario.from_dict(payload["scenario"]),
            controller=payload["params"]["controller"],
            duration=payload["params"]["duration"],
            seed=payload["seed"],
            params=copy.deepcopy(payload["params"]),
            solver=payload["solver"],
            options=copy.deepcopy(payload["options"]),
        )
        out = fn(inp)
        summary = dict(jsonable(dict(out.get("summary") or {})))
        monitors = jsonable(dict(out.get("monitors") or {}))
        for k in list(summary):
            if k in WALL_CLOCK_KEYS:
                timing[k] = summary.pop(k)
        timing.update(jsonable(dict(out.get("timing") or {})))
        for name, m in monitors.items():
            if not isinstance(m, dict) or "verdict" not in m:
                raise TypeError(
                    f"monitor {name!r}: expected a dict with 'verdict' and "
                    f"'worst_margin', got {m!r}"
                )
            m.setdefault("worst_margin", None)
        timing["task_wall_s"] = time.perf_counter() - t0
        timing["task_cpu_s"] = time.process_time() - c0
        timing["finished_at"] = time.time()
        rec = _record(payload, error=None, summary=summary, monitors=monitors, timing=timing)
        _canon({k: v for k, v in rec.items()})  # JSON-safe, or a failed record
        return rec
    except Exception as exc:  # noqa: BLE001 - a task that raises is a failed record
        timing["task_wall_s"] = time.perf_counter() - t0
        timing["task_cpu_s"] = time.process_time() - c0
        timing["finished_at"] = time.time()
        tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
        return _error_record(
            payload,
            {"type": type(exc).__name__, "message": str(exc), "traceback": "".join(tb[-8:])},
            timing,
        )


def _payload(c: Campaign, t: TaskSpec) -> dict[str, Any]:
    return {
        "task_id": t.task_id,
        "params": t.params,
        "seed": t.seed,
        "derived": t.derived,
        "scenario": t.scenario.to_dict(),
        "scenario_digest": t.scenario.digest(),
        "solver": c.solver,
        "task": c.task,
        "options": c.task_options,
    }


def _crash_record(payload: Mapping[str, Any], message: str) -> dict[str, Any]:
    return _error_record(payload, {"type": "WorkerDied", "message": message, "traceback": ""}, {})


def stand_in_task(task: TaskInput) -> dict[str, Any]:
    """A cheap synthetic task with the closed-loop task's interface (tests, benchmarks).

    Its summary and monitors are deterministic functions of the task's scenario and seed
    (no simulator).  ``task_options``: ``work_s`` (busy CPU seconds), ``sleep_s``,
    ``fail_when`` ({axis: value}: raise ``RuntimeError`` when every listed parameter has
    that value), ``die_when`` (the same, but the worker process exits: a crash).
    """
    import numpy as np

    o = task.options
    for key, action in (("die_when", "die"), ("fail_when", "fail")):
        cond = o.get(key)
        if cond and all(task.params.get(k) == v for k, v in cond.items()):
            if action == "die":
                os._exit(3)
            raise RuntimeError(f"stand-in failure for {_canon(cond)}")
    if o.get("sleep_s"):
        time.sleep(float(o["sleep_s"]))
    if o.get("work_s"):
        end = time.process_time() + float(o["work_s"])
        x = 0.0
        while time.process_time() < end:
            x += math.sin(x + 1.0)
    sc = task.scenario
    rng = np.random.default_rng(task.seed)
    amp = sum(t.amplitude for t in sc.disturbance.terms) if sc.disturbance.terms else 0.0
    varrho = sc.varrho if sc.varrho is not None else 0.0
    err = float(
        np.hypot(*sc.follower.pose0[:2]) * math.exp(-0.1 * task.duration)
        + amp * (1.0 + 0.1 * rng.standard_normal())
    )
    return {
        "summary": {
            "all_solves_succeeded": True,
            "failed_steps": [],
            "final_tracking_error": err,
            "steps": int(round(task.duration / sc.horizon.delta)),
            "solve_time_ms": {"median": 1.0},
            "wall_time_s": 0.0,
        },
        "monitors": {
            "observer_error_within_varrho": {
                "verdict": "holds" if amp <= varrho else "fails",
                "worst_margin": varrho - amp,
            },
            "tracking_bounded": {
                "verdict": "holds" if err < 1.0 else "fails",
                "worst_margin": 1.0 - err,
            },
        },
    }


def _verdict(trace: Any) -> str:
    if trace.ever_failed:  # hypothesis-violated: an implementation effect broke a hypothesis
        return "hypothesis-violated" if getattr(trace, "hypothesis", "") else "fails"
    return "holds" if trace.n_evaluated else "inconclusive"


def _structure_key(kind: str, scenario: Scenario, parts: Sequence[str], extra: Any) -> tuple:
    d = scenario.to_dict()
    sub = {k: d.get(k) for k in parts}
    if "disturbance" in parts:  # the OCPs read only the declared bound eta of the disturbance
        sub["disturbance"] = {"eta": d["disturbance"]["eta"]}
    blob = _canon({"parts": sub, "extra": jsonable(extra)})
    return (kind, hashlib.sha256(blob.encode()).hexdigest())


#: What each cached object depends on (the rest of the scenario enters its inputs per run).
_OCP_PARTS = (
    "robot",
    "reference",
    "weights",
    "terminal",
    "horizon",
    "design",
    "reading",
    "disturbance",
)


_PLANT_PARTS = ("robot", "horizon", "observer")


@contextlib.contextmanager
def _reuse_built_objects(hits: dict[str, bool]) -> Iterator[None]:
    """Serve :func:`drmpc_verify.mpc.build_ocp` and the plant builder from :func:`worker_cache`.

    :func:`drmpc_verify.sim.simulate` builds its OCP (about 1 s; 3 s for min-max) and its
    plant on every call and offers no parameter to pass them in, but it looks both
    builders up at call time; for the duration of one run they are replaced by caching
    versions keyed by a digest of exactly what the built object depends on (the OCP: the
    scenario less the follower, the disturbance signal (not its bound eta) and the observer,
    plus the constants of Problem 1 and the build options; the plant: robot, horizon and
    observer, plus its options).  A reused OCP gives bit-identical runs: its solves depend
    only on their arguments (the warm start is passed per solve); the campaign tests check
    this through the local/Dask equivalence.  When ``simulate`` takes prebuilt objects, this
    goes.
    """
    import drmpc_verify.mpc as mpc
    import drmpc_verify.sim.plant as plant

    build_ocp, build_plant = mpc.build_ocp, plant.build_plant

    def ocp(scenario: Scenario, constants: Any = None, **kw: Any) -> Any:
        extra = {"constants": constants.to_dict() if constants is not None else None, **kw}
        key = _structure_key("ocp", scenario, _OCP_PARTS, extra)
        hits["ocp"] = key in _CACHE
        return worker_cache(key, lambda: build_ocp(scenario, constants, **kw))

    def plant_(scenario: Scenario, **kw: Any) -> Any:
        key = _structure_key("plant", scenario, _PLANT_PARTS, kw)
        hits["plant"] = key in _CACHE
        return worker_cache(key, lambda: build_plant(scenario, **kw))

    mpc.build_ocp, plant.build_plant = ocp, plant_
    try:
        yield
    finally:
        mpc.build_ocp, plant.build_plant = build_ocp, build_plant


def closed_loop_task(task: TaskInput) -> dict[str, Any]:
    """One closed-loop run (:func:`drmpc_verify.sim.simulate`) and every online monitor
    (:func:`drmpc_verify.monitors.core.monitor`).

    ``task_options``: ``settling_time`` (of the summary, default a third of the duration),
    ``plant_substeps`` (of :func:`~drmpc_verify.sim.simulate`), ``monitor`` (keyword
    arguments of :func:`~drmpc_verify.monitors.core.monitor`: ``q_reading``, the tolerances,
    ``substeps``).  The OCP and the plant are built once per worker process and structure
    (:func:`_reuse_built_objects`).  ``varrho`` / ``eps`` are the scenario's
    (``design.*`` axes); when it leaves them free, the certificate's witness.

    Parameters
    ----------
    task : TaskInput
        The task: its scenario, controller, duration, seed, parameters, solver and the
        campaign's ``task_options``.

    Returns
    -------
    dict
        ``summary`` (the run's summary with ``varrho``, ``eps``, ``r``), ``monitors`` (per
        monitor: verdict, worst margin and time, failures) and ``timing``.
    """
    from drmpc_verify.monitors.core import monitor
    from drmpc_verify.sim import simulate

    o = task.options
    sim_kw: dict[str, Any] = {}
    if "plant_substeps" in o:
        sim_kw["plant_substeps"] = o["plant_substeps"]
    hits: dict[str, bool] = {}
    t0 = time.perf_counter()
    with _reuse_built_objects(hits):
        res = simulate(
            task.scenario,
            controller=task.controller,
            duration=task.duration,
            solver=task.solver or "fast",
            **sim_kw,
        )
    t1 = time.perf_counter()
    summary = res.summary(settling_time=o.get("settling_time")).to_dict()
    if res.steps == 0:  # e.g. Problem 1 infeasible at t0 (outside Theorem 1's hypothesis)
        raise DrmpcError(
            f"the run stopped before its first step, so no monitor can be "
            f"evaluated: {summary['termination']}"
        )
    c = res.metadata["constants"]
    summary.update({"varrho": c["varrho"], "eps": c["eps"], "r": c["r"]})
    report = monitor(res, scenario=task.scenario, **dict(o.get("monitor", {})))
    t2 = time.perf_counter()
    monitors = {}
    for name, tr in report.traces.items():
        monitors[name] = {
            "verdict": _verdict(tr),
            "worst_margin": tr.worst_margin,
            "worst_time": tr.worst_time,
            "first_failure_time": tr.first_failure_time,
            "n_failed": int(tr.failed.sum()),
            "n_evaluated": tr.n_evaluated,
            "kind": tr.kind,
            "reference": tr.reference,
            **({"hypothesis": tr.hypothesis} if getattr(tr, "hypothesis", "") else {}),
        }
    return {
        "summary": summary,
        "monitors": monitors,
        "timing": {
            "simulate_s": t1 - t0,
            "monitor_s": t2 - t1,
            "ocp_reused": hits.get("ocp", False),
            "plant_reused": hits.get("plant", False),
        },
    }
