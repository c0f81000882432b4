"""Campaigns: many closed-loop runs of one base scenario over axes of variation.

This module holds the campaign specification (axes, tasks, identity); the package
:mod:`drmpc_verify.campaign` splits the engine into ``spec`` (this), ``parse`` (the file
format), ``tasks`` (what a worker runs), ``executors`` (process pool, Dask, inline),
``records`` (records, table, summary, outputs) and ``engine`` (:func:`run_campaign`).

A campaign file (TOML) names a base scenario (a preset or a scenario file) and
the axes to vary: grids (a Cartesian product) and seeded random draws over
disturbance amplitudes, phases and frequencies (in and out of the observer's
assumed class), initial poses, ``varrho`` / ``eps``, the readings of the
paper's ambiguous passages, the controller and the simulated duration.  Each
*task* is one closed-loop run; its *record* is a plain JSON-safe dict with the
task's parameters and seed, the simulation summary and every monitor's
verdict and worst margin.

File format
-----------
::

    [campaign]
    name = "dob19-frequency"         # required; [A-Za-z0-9_.-]
    description = "..."              # optional
    base = "paper-dob19"             # preset name, or a scenario TOML path (relative to this file)
    duration = 20.0                  # simulated seconds per run (default: simulation.duration)
    controller = "drmpc"             # default controller (drmpc | nominal | robust | minmax)
    seed = 7                         # master seed of the random draws (default 0)
    draws = 8                        # random draws per grid point (required with [random])
    solver = "fast"                  # optional: fast | ipopt | fatrop | sqp | riccati | ssn (simulate's solver)
    task = "module:function"         # optional; default: the closed-loop task

    [set]                            # one value for every task (recorded as a parameter)
    "design.varrho" = 0.01

    [grid]                           # Cartesian product, in file order
    "disturbance.frequency_scale" = [1.0, 0.8, 1.2]
    controller = ["drmpc", "nominal"]

    [random]                         # `draws` seeded draws, the same draws at every grid point
    "disturbance.terms[0].phase" = { uniform = [0.0, 6.283185307179586] }
    "follower.pose0[2]" = { uniform = [-3.14, 3.14] }
    "disturbance.amplitude_scale" = { loguniform = [0.5, 2.0] }
    "reading.lambda_r" = { choice = ["literal", "tightened"] }

    [task_options]                   # optional, forwarded to the task function
    settling_time = 5.0              # closed-loop task: settling_time, plant_substeps,
    monitor = { substeps = 32 }      # monitor = {q_reading, *_atol, value_rtol, substeps}

Axes (:data:`AXES` lists them with their kinds):

- ``controller``, ``duration``;
- ``design.varrho``, ``design.eps``; ``reading.tightening``, ``reading.lambda_r``,
  ``reading.compensation``;
- ``disturbance.terms[i].amplitude`` / ``.frequency`` / ``.phase`` (harmonic
  model, ``i`` an existing term), ``disturbance.amplitude_scale`` and
  ``disturbance.frequency_scale`` (multiply every term of the base; a
  frequency scale other than 1 takes a DOB (19) disturbance out of the
  observer's class), ``disturbance.extra.amplitude`` / ``.frequency`` /
  ``.phase`` (append one sine term, e.g. an unmodelled frequency; amplitude
  and frequency both required), ``disturbance.eta``, ``disturbance.value``
  (constant model), ``disturbance.seed`` (bounded model);
- ``follower.pose0`` (a ``[x, y, theta]`` value) or ``follower.pose0[k]``,
  and the same for ``reference.pose0``.

An axis appears in one of ``[set]``, ``[grid]``, ``[random]``; ``controller`` and
``duration`` may be axes instead of ``[campaign]`` keys.  Random distributions:
``{uniform = [lo, hi]}``, ``{loguniform = [lo, hi]}``
(``lo > 0``), ``{integers = [lo, hi]}`` (both ends included) and
``{choice = [v, ...]}``.  Each axis draws from its own stream, seeded by the
master seed and the axis name, so adding an axis does not change the draws of
the others.  Per-term overrides are applied first, then the scales, then the
extra term.

Task identity
-------------
The task id is the first 16 hex digits of the SHA-256 of the canonical JSON of
everything that determines the run: the base scenario's digest, the task's
parameters (``controller`` and ``duration`` always among them), the master
seed, the solver, the task function and its options.  Reordering or
extending a campaign keeps the ids of the tasks it shares with the old one, so
a directory is resumed task by task.  The task's *seed* (used as
``disturbance.seed`` by a bounded disturbance, unless that is an axis, and
given to the task function) is derived from the id.

Outputs (``DIR``)
-----------------
``campaign.json`` (the expanded campaign: base scenario, tasks, parameters,
seeds), ``campaign.toml`` (the source), ``tasks/<id>.json`` (one record per
task, written atomically as each finishes), ``results.parquet`` (+
``results.csv`` up to :data:`CSV_MAX_ROWS` rows), ``summary.json``,
``summary.md``, ``failures/<id>.toml`` (tasks that fail a monitor, as scenario
files that ``drmpc-verify simulate --scenario`` replays) and ``errors/<id>.toml``
(tasks whose run raised).

Records
-------
``{"schema", "task_id", "params", "seed", "derived", "scenario_digest",
"status" ("ok" | "failed"), "error" (None or {"type", "message",
"traceback"}), "summary", "monitors" ({name: {"verdict", "worst_margin",
...}}), "verdict", "timing"}``.  A monitor's verdict is ``fails`` if it failed at
some step, ``holds`` if it was evaluated and never failed, else ``inconclusive``;
the record's ``verdict`` (and ``failures/``) is over the monitors of kinds
theorem / proof / claim: the ``stronger.*`` monitors (beliefs stronger than
anything the paper proves) are reported in the table and the summary but do not
make a run fail.  Everything outside ``timing`` is a function of the task alone:
two executors give equal records once ``timing`` (wall clock, solve times,
worker pid, whether the OCP was reused) is removed (:func:`comparable`).
Non-finite numbers (a worst margin of ``inf``, a NaN statistic) are the strings
``"inf"``, ``"-inf"``, ``"nan"`` (:mod:`drmpc_verify.jsonio`); the results table reads them
back as floats.  A record that is present but empty, truncated or not a record is
*corrupt*: a resumed campaign reports it and runs the task again.

Directories
-----------
A directory holds one campaign: running another one (another name or base scenario) into
it is refused unless ``--force`` (``run_campaign(force=True)``), which removes the other
campaign's records.  Worker processes exit when the campaign process dies, even by SIGKILL.

Task functions
--------------
A task function takes a :class:`TaskInput` and returns a dict with
``"summary"`` (JSON-safe dict), ``"monitors"`` ({name: {"verdict",
"worst_margin", ...}}) and optionally ``"timing"``.  Wall-clock keys of the
summary (:data:`WALL_CLOCK_KEYS`) are moved into ``timing``.  It runs in a
worker process; :func:`worker_cache` keeps expensive objects (the CasADi
solver) per process; :func:`closed_loop_task` builds the OCP and the plant once per
worker and structure, and the engine dispatches tasks grouped by OCP structure so
that consecutive tasks reuse them.  :func:`closed_loop_task` is the default;
:func:`stand_in_task` is a cheap synthetic task for tests and benchmarks of
the engine.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from drmpc_verify.errors import ScenarioError

# the controllers and solvers of drmpc_verify.sim.simulate, from their registries
from drmpc_verify.mpc import CONTROLLERS
from drmpc_verify.mpc.solvers.registry import solver_names
from drmpc_verify.scenario import (
    COMPENSATIONS,
    LAMBDA_R_READINGS,
    TIGHTENINGS,
    Scenario,
)

__all__ = [
    "CONTROLLERS",
    "SOLVERS",
    "EXECUTORS",
    "AXES",
    "CSV_MAX_ROWS",
    "MAX_TASKS",
    "WALL_CLOCK_KEYS",
    "RECORD_SCHEMA",
    "MANIFEST_SCHEMA",
    "SUMMARY_SCHEMA",
    "DEFAULT_TASK",
    "PIN_THREADS_ENV",
    "CLOSED_LOOP_OPTIONS",
    "MONITOR_OPTIONS",
    "Campaign",
    "TaskSpec",
    "TaskInput",
]


#: Solvers of :func:`drmpc_verify.sim.simulate` (``campaign.solver``; default ``"fast"``).
SOLVERS = solver_names()


#: ``[task_options]`` of the closed-loop task, and the ``monitor`` keys among them.
CLOSED_LOOP_OPTIONS = ("settling_time", "plant_substeps", "monitor")


MONITOR_OPTIONS = (
    "q_reading",
    "value_atol",
    "value_rtol",
    "state_atol",
    "input_atol",
    "edv_atol",
    "substeps",
)


EXECUTORS = ("local", "dask")


#: Above this many rows, results.csv is not written (results.parquet always is).
CSV_MAX_ROWS = 2000


#: Largest campaign accepted (tasks).
MAX_TASKS = 100_000


RECORD_SCHEMA = "drmpc_verify.campaign.task/1"


MANIFEST_SCHEMA = "drmpc_verify.campaign/1"


SUMMARY_SCHEMA = "drmpc_verify.campaign.summary/1"


DEFAULT_TASK = "drmpc_verify.campaign:closed_loop_task"


#: Summary keys that measure the wall clock (moved to the record's ``timing``).
WALL_CLOCK_KEYS = frozenset(
    {
        "solve_time_ms",
        "first_solve_time_ms",
        "wall_time_s",
        "build_time_s",
        "loop_time_s",
        "solve_time_s",
        "elapsed_s",
        "timing",
    }
)


#: Environment of every worker process: one BLAS / OpenMP thread.
PIN_THREADS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


_TERM_RE = re.compile(r"^disturbance\.terms\[(\d+)\]\.(amplitude|frequency|phase)$")


_POSE_RE = re.compile(r"^(follower|reference)\.pose0(?:\[(\d+)\])?$")


# kind: "float" | "int" | "choice" | "pose"; bound: None | "nonneg" | "positive"
_FIXED_AXES: dict[str, tuple[str, Any]] = {
    "controller": ("choice", CONTROLLERS),
    "duration": ("float", "positive"),
    "design.varrho": ("float", "nonneg"),
    "design.eps": ("float", "positive"),
    "reading.tightening": ("choice", TIGHTENINGS),
    "reading.lambda_r": ("choice", LAMBDA_R_READINGS),
    "reading.compensation": ("choice", COMPENSATIONS),
    "disturbance.amplitude_scale": ("float", "nonneg"),
    "disturbance.frequency_scale": ("float", "nonneg"),
    "disturbance.extra.amplitude": ("float", "nonneg"),
    "disturbance.extra.frequency": ("float", "nonneg"),
    "disturbance.extra.phase": ("float", None),
    "disturbance.eta": ("float", "positive"),
    "disturbance.value": ("float", None),
    "disturbance.seed": ("int", "nonneg"),
}


#: Axis names (patterns) and what they take.
AXES: dict[str, str] = {
    **{
        k: (
            f"one of {list(v[1])}"
            if v[0] == "choice"
            else f"{v[0]}{' >= 0' if v[1] == 'nonneg' else ' > 0' if v[1] == 'positive' else ''}"
        )
        for k, v in _FIXED_AXES.items()
    },
    "disturbance.terms[i].amplitude": "float >= 0 (harmonic model, i an existing term)",
    "disturbance.terms[i].frequency": "float >= 0 (harmonic model, i an existing term)",
    "disturbance.terms[i].phase": "float (harmonic model, i an existing term)",
    "follower.pose0": "[x, y, theta]",
    "follower.pose0[k]": "float, k in 0, 1, 2",
    "reference.pose0": "[x, y, theta]",
    "reference.pose0[k]": "float, k in 0, 1, 2",
}


_DISTRIBUTIONS = ("uniform", "loguniform", "integers", "choice")


@dataclass(frozen=True, slots=True)
class _Axis:
    name: str
    kind: str  # float | int | choice | pose
    bound: Any = None  # None | "nonneg" | "positive" | tuple of choices

    def check(self, value: Any, where: str) -> Any:
        """Validate one value; return it normalised (ints -> floats for float axes)."""
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.bound:
                raise ScenarioError(where, value, f"one of {list(self.bound)}")
            return value
        if self.kind == "pose":
            if not _finite_numbers(value, 3):
                raise ScenarioError(where, value, "a pose [x, y, theta] of 3 finite numbers")
            return [float(x) for x in value]
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ScenarioError(where, value, "an integer")
            if self.bound == "nonneg" and value < 0:
                raise ScenarioError(where, value, ">= 0")
            return value
        from drmpc_verify.validation import check_number

        return check_number(
            where, value, positive=self.bound == "positive", nonneg=self.bound == "nonneg"
        )


def _finite_numbers(value: Any, n: int) -> bool:
    """Whether ``value`` is a list of ``n`` finite numbers (not bools)."""
    return (
        isinstance(value, list)
        and len(value) == n
        and not any(
            isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)
            for x in value
        )
    )


#: Axes that exist only for one disturbance model of the base scenario (their name's prefix).
_MODEL_AXES = (
    ("disturbance.amplitude_scale", "harmonic"),
    ("disturbance.frequency_scale", "harmonic"),
    ("disturbance.extra.", "harmonic"),
    ("disturbance.value", "constant"),
    ("disturbance.seed", "bounded"),
)


def _needs_model(where: str, name: str, dist: Any, model: str) -> None:
    """Refuse axis ``name`` unless the base scenario's disturbance has ``model``."""
    if dist.model != model:
        raise ScenarioError(
            where,
            name,
            f"an axis of the base scenario (needs disturbance "
            f"model {model!r}, the base has {dist.model!r})",
        )


def _axis(name: str, base: Scenario, where: str) -> _Axis:
    """Resolve an axis name against the base scenario (unknown or inapplicable -> error)."""
    dist = base.disturbance
    if name in _FIXED_AXES:
        kind, bound = _FIXED_AXES[name]
        for prefix, model in _MODEL_AXES:
            if name.startswith(prefix):
                _needs_model(where, name, dist, model)
        return _Axis(name, kind, bound)
    m = _TERM_RE.match(name)
    if m:
        i = int(m.group(1))
        _needs_model(where, name, dist, "harmonic")
        if i >= len(dist.terms):
            raise ScenarioError(
                where,
                name,
                f"a term of the base scenario (it has "
                f"{len(dist.terms)}: indices 0..{len(dist.terms) - 1}; use "
                "disturbance.extra.* to add one)",
                "(33)",
            )
        return _Axis(name, "float", None if m.group(2) == "phase" else "nonneg")
    m = _POSE_RE.match(name)
    if m:
        if m.group(2) is None:
            return _Axis(name, "pose")
        if int(m.group(2)) > 2:
            raise ScenarioError(where, name, "a pose component [0], [1] or [2] (x, y, theta)")
        return _Axis(name, "float")
    raise ScenarioError(where, name, f"a known axis (one of {sorted(AXES)})")


def _apply(base: dict[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario dict of one task: ``base`` (``Scenario.to_dict()``) with ``params`` applied."""
    d = copy.deepcopy(base)
    terms = d.get("disturbance", {}).get("terms")
    # 1. per-term overrides and direct fields
    for name, v in params.items():
        if name in ("controller",):
            continue
        if name == "duration":
            d.setdefault("simulation", {})["duration"] = v
        elif name.startswith("design.") or name.startswith("reading."):
            sect, key = name.split(".")
            d.setdefault(sect, {})[key] = v
        elif name in ("disturbance.eta", "disturbance.value", "disturbance.seed"):
            d["disturbance"][name.split(".")[1]] = v
        elif m := _TERM_RE.match(name):
            terms[int(m.group(1))][m.group(2)] = v
        elif m := _POSE_RE.match(name):
            who, k = m.group(1), m.group(2)
            if k is None:
                d[who]["pose0"] = list(v)
            else:
                d[who]["pose0"][int(k)] = v
    # 2. scales, on the base terms (after the overrides)
    if "disturbance.amplitude_scale" in params:
        for t in terms:
            t["amplitude"] = t["amplitude"] * params["disturbance.amplitude_scale"]
    if "disturbance.frequency_scale" in params:
        for t in terms:
            t["frequency"] = t["frequency"] * params["disturbance.frequency_scale"]
    # 3. the extra term
    if "disturbance.extra.amplitude" in params:
        terms.append(
            {
                "amplitude": params["disturbance.extra.amplitude"],
                "frequency": params["disturbance.extra.frequency"],
                "phase": params.get("disturbance.extra.phase", 0.0),
                "function": "sin",
            }
        )
    return d


def _derived(sc: Scenario) -> dict[str, Any]:
    """Facts of a task's scenario that a reader of the table wants next to its parameters."""
    d = sc.disturbance
    out: dict[str, Any] = {"disturbance_model": d.model, "observer": sc.observer.kind}
    if d.model == "harmonic":
        amp = math.fsum(t.amplitude for t in d.terms)
        out["amplitude_sum"] = amp  # an upper bound on sup |d_v|
        out["amplitude_sum_exceeds_eta"] = amp > d.eta
        out["in_observer_class"] = sc.observer.type.disturbance_in_class(sc.observer, d)
    else:
        value = d.value if d.model == "constant" and d.value is not None else None
        out["amplitude_sum"] = abs(value) if value is not None else None
        out["amplitude_sum_exceeds_eta"] = (abs(value) > d.eta) if value is not None else None
        out["in_observer_class"] = sc.observer.type.disturbance_in_class(sc.observer, d)
    return out


def _canon(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True, slots=True, kw_only=True)
class TaskSpec:
    """One task of an expanded campaign (built by :meth:`Campaign.tasks`)."""

    task_id: str
    index: int
    params: dict[str, Any]
    seed: int
    scenario: Scenario
    derived: dict[str, Any]

    @property
    def controller(self) -> str:
        """The task's controller name (its ``controller`` parameter)."""
        return self.params["controller"]

    @property
    def duration(self) -> float:
        """The task's simulated time (s), its ``duration`` parameter."""
        return self.params["duration"]


@dataclass(frozen=True, slots=True, kw_only=True)
class TaskInput:
    """What a task function receives (in the worker process)."""

    task_id: str
    scenario: Scenario
    controller: str
    duration: float
    seed: int
    params: dict[str, Any]
    solver: str | None
    options: dict[str, Any]


@dataclass(frozen=True, slots=True, kw_only=True)
class Campaign:
    """A validated campaign (build with :func:`load_campaign_file` or :func:`parse_campaign`).

    Attributes
    ----------
    fixed : tuple of (axis, value)
        ``[set]``: one value of an axis for every task.
    grid : tuple of (axis, tuple of values)
        In file order; the tasks are their Cartesian product.
    random : tuple of (axis, distribution dict)
        ``draws`` seeded draws of each, the same draws at every grid point.
    """

    name: str
    description: str
    base_source: str
    base: Scenario
    duration: float
    controller: str
    seed: int
    draws: int
    solver: str | None
    task: str
    task_options: dict[str, Any]
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    random: tuple[tuple[str, dict[str, Any]], ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    source_text: str = ""
    _tasks: list[TaskSpec] = field(default_factory=list, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The normalised campaign (JSON-safe)."""
        return {
            "name": self.name,
            "description": self.description,
            "base": self.base_source,
            "base_digest": self.base.digest(),
            "duration": self.duration,
            "controller": self.controller,
            "seed": self.seed,
            "draws": self.draws,
            "solver": self.solver,
            "task": self.task,
            "task_options": self.task_options,
            "set": {k: v for k, v in self.fixed},
            "grid": {k: list(v) for k, v in self.grid},
            "random": {k: v for k, v in self.random},
        }

    def tasks(self) -> list[TaskSpec]:
        """Expand (once, cached) into tasks; every task scenario is validated."""
        if not self._tasks:
            self._tasks.extend(_expand(self))
        return list(self._tasks)

    def scenario_for(self, params: Mapping[str, Any], seed: int, task_id: str) -> Scenario:
        """The scenario of one task: the base scenario with ``params`` applied.

        Parameters
        ----------
        params : mapping
            Axis -> value of the task (dotted scenario fields, ``duration``, ``controller``).
        seed : int
            The task's seed (a ``bounded`` disturbance without its own ``disturbance.seed`` uses it).
        task_id : str
            The task's id, named in the scenario's description and in errors.

        Returns
        -------
        Scenario
            Validated.

        Raises
        ------
        ScenarioError
            If the parameters make an invalid scenario.
        """
        return _task_scenario(self.base.to_dict(), params, seed, task_id, self.name)


def _task_scenario(
    base: dict[str, Any], params: Mapping[str, Any], seed: int, task_id: str, campaign_name: str
) -> Scenario:
    d = _apply(base, params)
    if d["disturbance"].get("model") == "bounded" and "disturbance.seed" not in params:
        d["disturbance"]["seed"] = seed
    d["name"] = f"{campaign_name}-{task_id}"
    shown = {k: v for k, v in params.items()}
    d["description"] = (
        f"campaign {campaign_name!r}, task {task_id}: {_canon(shown)}; "
        f"base: {base.get('name', '?')}"
    )
    return Scenario.from_dict(d)


def _task_id(c: Campaign, params: Mapping[str, Any]) -> str:
    blob = _canon(
        {
            "v": 1,
            "base": c.base.digest(),
            "params": dict(params),
            "seed": c.seed,
            "solver": c.solver,
            "task": c.task,
            "options": c.task_options,
        }
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _task_seed(task_id: str) -> int:
    digest = hashlib.sha256(f"seed:{task_id}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


def _draw(axis: _Axis, spec: dict[str, Any], n: int, seed: int) -> list[Any]:
    import numpy as np

    rng = np.random.Generator(
        np.random.PCG64(np.random.SeedSequence([seed, zlib.crc32(axis.name.encode())]))
    )
    ((kind, arg),) = spec.items()
    if kind == "uniform":
        return [float(x) for x in rng.uniform(arg[0], arg[1], size=n)]
    if kind == "loguniform":
        return [float(math.exp(x)) for x in rng.uniform(math.log(arg[0]), math.log(arg[1]), size=n)]
    if kind == "integers":
        return [int(x) for x in rng.integers(arg[0], arg[1] + 1, size=n)]
    return [copy.deepcopy(arg[int(i)]) for i in rng.integers(0, len(arg), size=n)]


def _expand(c: Campaign) -> list[TaskSpec]:
    base = c.base.to_dict()
    axes = {name: _axis(name, c.base, name) for name, _ in (*c.fixed, *c.grid, *c.random)}
    draws: dict[str, list[Any]] = {}
    for name, spec in c.random:
        vals = _draw(axes[name], spec, c.draws, c.seed)
        draws[name] = [axes[name].check(v, f"random.{name}") for v in vals]
    grid_names = [k for k, _ in c.grid]
    points = list(itertools.product(*(v for _, v in c.grid))) if c.grid else [()]
    n_draws = c.draws if c.random else 1
    total = len(points) * n_draws
    if total > MAX_TASKS:
        raise ScenarioError("campaign", f"{total} tasks", f"at most {MAX_TASKS} tasks")
    out: list[TaskSpec] = []
    seen: set[str] = set()
    for point in points:
        for j in range(n_draws):
            params: dict[str, Any] = {"controller": c.controller, "duration": c.duration}
            params.update(c.fixed)
            params.update(zip(grid_names, point, strict=True))
            for name, _ in c.random:
                params[name] = draws[name][j]
            tid = _task_id(c, params)
            if tid in seen:  # a repeated random draw of discrete axes: the same task
                continue
            seen.add(tid)
            seed = _task_seed(tid)
            try:
                sc = _task_scenario(base, params, seed, tid, c.name)
            except ScenarioError as exc:
                raise _locate(exc, c, params) from None
            out.append(
                TaskSpec(
                    task_id=tid,
                    index=len(out),
                    params=params,
                    seed=seed,
                    scenario=sc,
                    derived=_derived(sc),
                )
            )
    return out


def _locate(exc: ScenarioError, c: Campaign, params: Mapping[str, Any]) -> ScenarioError:
    """Re-raise a task scenario's validation error against the campaign field that caused it."""
    field_ = exc.field
    axis = "duration" if field_ == "simulation.duration" else field_
    for table, names in (
        ("set", [k for k, _ in c.fixed]),
        ("grid", [k for k, _ in c.grid]),
        ("random", [k for k, _ in c.random]),
    ):
        if axis in names:
            return ScenarioError(
                f"{table}.{axis}",
                params.get(axis, exc.value),
                f"a value giving a valid task scenario ({exc})",
                exc.reference,
            )
    if axis == "duration":
        return ScenarioError(
            "campaign.duration",
            c.duration,
            f"a value giving a valid task scenario ({exc})",
            exc.reference,
        )
    shown = {k: v for k, v in params.items() if k not in ("controller", "duration")}
    return ScenarioError(
        f"task {_canon(shown)}",
        exc.value,
        f"axis values giving a valid task scenario ({exc})",
        exc.reference,
    )
