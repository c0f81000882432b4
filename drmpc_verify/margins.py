"""How much of an implementation effect the guarantees survive: :func:`margins`, :func:`sweep2`.

For a design and one effect of :mod:`drmpc_verify.implementation` (``noise``, ``delay``,
``quantization``, ``dob-rate``), :func:`margins` finds by bisection the largest size of the
effect for which every monitor of kind ``theorem`` (with ``proofs=True`` also ``proof``
and ``repaired``) holds in every one of ``seeds`` closed-loop runs, and a run completes
(a run that stops or diverges fails).  The runs go through the campaign's task runner and
executors (:class:`drmpc_verify.campaign.TaskPool`, the default closed-loop task), so the
records are those of a campaign.

Sizes (``EFFECT_SIZES``):

* ``noise``: the std of the x position noise [m]; y gets the same, the heading
  ``heading_ratio`` times it (the scenario's own ratio when it has noise, else that of
  :data:`drmpc_verify.implementation.EPUCK_IMPLEMENTATION`); the scenario's noise model
  and rate (default white, 100 frames/s);
* ``delay``: ``tau`` [s];
* ``quantization``: the wheel-speed step [m/s] (no saturation unless the scenario has one);
* ``dob-rate``: the DOB's sampling period ``1/rate`` [s] (the scenario's discretisation,
  default forward Euler); size 0 is the continuous DOB.

Seeds vary ``implementation.seed`` (the noise realisation).  Runs that are identical
(no random effect) are run once; the result says how many distinct runs each step had.

The search: the base design (size 0) is run first (if it fails, there is no margin); then
the initial upper size is doubled until a size fails (or ``max`` is reached); then the
bracket is bisected for the remaining steps.  The result carries the bracketing sizes,
the binding monitor (the one that fails at the smallest failing size in the most seeds,
earliest first), and the failing run as a scenario that ``drmpc-verify simulate
--scenario FILE --monitor`` replays (same seed, same duration).

A failure under an effect is a failure of the *guarantee* for the implemented loop, not a
refutation of the paper: the effect breaks a hypothesis of the theorems (the monitors'
``hypothesis`` field says which, see :mod:`drmpc_verify.sim.hypotheses`).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.implementation import EPUCK_IMPLEMENTATION, MAX_DELAY_SAMPLES
from drmpc_verify.jsonio import fields_dict

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "EFFECT_SIZES",
    "MARGINS_SCHEMA",
    "MarginStep",
    "MarginResult",
    "Sweep2Result",
    "apply_effect",
    "margins",
    "sweep2",
    "margins_markdown",
]

MARGINS_SCHEMA = "drmpc-verify/margins/1"

#: effect -> (unit, what the size is)
EFFECT_SIZES: dict[str, tuple[str, str]] = {
    "noise": ("m", "std of the x/y position noise (heading: heading_ratio times it)"),
    "delay": ("s", "delay tau of the input"),
    "quantization": ("m/s", "quantisation step of the wheel speeds"),
    "dob-rate": ("s", "sampling period 1/rate of the DOB"),
}
_DEFAULT_HI = {"noise": 2e-4, "delay": None, "quantization": 1e-3, "dob-rate": None}
_THEOREM_KINDS = ("theorem",)
_PROOF_KINDS = ("theorem", "proof", "repaired")


def margins(
    scenario: Scenario,
    effect: str,
    *,
    seeds: int = 4,
    steps: int = 8,
    proofs: bool = False,
    duration: float | None = None,
    controller: str = "drmpc",
    solver: str = "fast",
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    hi: float | None = None,
    max_size: float | None = None,
    progress: Callable[[str], None] | None = None,
    pool: Any = None,
    ignore: Sequence[str] = (),
) -> MarginResult:
    """Largest size of ``effect`` for which the guarantees hold in every seed (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The design; its other implementation effects stay as they are.
    effect : {"noise", "delay", "quantization", "dob-rate"}
    seeds : int
        Runs per size (``implementation.seed = 0 .. seeds-1`` plus the scenario's seed).
    steps : int
        Search steps after the base run (expansion + bisection).
    proofs : bool
        Also require the monitors of kind ``proof`` and ``repaired``.
    duration : float, optional
        Simulated seconds per run (default: the scenario's).
    hi, max_size : float, optional
        First upper size tried (default: ``delta`` for delay and dob-rate, 0.2 mm for
        noise, 1 mm/s for quantisation) and the largest size tried.
    ignore : sequence of str
        Monitor-name prefixes not required to hold (e.g. ``observer.``: the observer bounds
        (15)/(32) are deterministic and break with any pose noise); recorded in the result.

    Returns
    -------
    MarginResult
    """
    from drmpc_verify.campaign import TaskPool

    if effect not in EFFECT_SIZES:
        raise OptionError("--effect", effect, list(EFFECT_SIZES))
    for nm, v, lo_ in (("--seeds", seeds, 1), ("--steps", steps, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo_:
            raise ScenarioError(nm, v, f"an integer >= {lo_}")
    S = _Search(
        scenario,
        effect,
        seeds=seeds,
        proofs=proofs,
        duration=duration,
        controller=controller,
        solver=solver,
        ignore=ignore,
        progress=progress,
    )
    mx = _max_size(effect, scenario) if max_size is None else float(max_size)
    h0 = _DEFAULT_HI[effect] if hi is None else hi
    if h0 is None:
        h0 = scenario.horizon.delta
    if not (math.isfinite(h0) and 0 < h0 <= mx):
        raise ScenarioError("--hi", h0, f"a size in (0, max = {mx!r}]")
    t0 = time.perf_counter()
    own = pool is None
    pool = pool or TaskPool(executor, workers=workers, scheduler=scheduler)
    try:
        b = _bracket(S, pool, h0, mx, steps)
    finally:
        if own:
            pool.close()
    return _margin_result(S, b, mx, executor, time.perf_counter() - t0)


def sweep2(
    scenario: Scenario,
    effect1: str,
    effect2: str,
    sizes1: Sequence[float],
    sizes2: Sequence[float],
    *,
    seeds: int = 2,
    proofs: bool = False,
    duration: float | None = None,
    controller: str = "drmpc",
    solver: str = "fast",
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
    ignore: Sequence[str] = (),
) -> Sweep2Result:
    """Evaluate the guarantees on the grid ``sizes1 x sizes2`` of two effects (all runs of a
    grid in one batch); ``ignore`` as in :func:`margins`."""
    from drmpc_verify.campaign import TaskPool

    if effect1 == effect2:
        raise ScenarioError("--effect2", effect2, f"an effect other than --effect {effect1!r}")
    for e in (effect1, effect2):
        if e not in EFFECT_SIZES:
            raise OptionError("--effect", e, list(EFFECT_SIZES))
    S = _Search(
        scenario,
        effect1,
        seeds=seeds,
        proofs=proofs,
        duration=duration,
        controller=controller,
        solver=solver,
        ignore=ignore,
    )
    t0 = time.perf_counter()
    with TaskPool(executor, workers=workers, scheduler=scheduler) as pool:
        grid = [[S.scenarios(a, effect2, b) for b in sizes2] for a in sizes1]
        recs = S.run(
            pool,
            (sc for row in grid for cell in row for sc in cell),
            tag={"effects": [effect1, effect2]},
        )
    failed = [
        [
            sorted({n for sc in cell for n in _failures(recs[sc.digest()], S.kinds, S.ignore)})
            for cell in row
        ]
        for row in grid
    ]
    if progress is not None:
        progress(f"sweep {effect1} x {effect2}: {len(recs)} distinct runs")
    return Sweep2Result(
        scenario=scenario.name,
        effects=(effect1, effect2),
        units=(EFFECT_SIZES[effect1][0], EFFECT_SIZES[effect2][0]),
        sizes1=[float(x) for x in sizes1],
        sizes2=[float(x) for x in sizes2],
        holds=[[not names for names in row] for row in failed],
        failed=failed,
        seeds=S.seeds,
        duration=S.duration,
        kinds=S.kinds,
        wall_s=time.perf_counter() - t0,
    )


def _heading_ratio(sc: Scenario) -> float:
    s = sc.implementation.noise.std
    if s[0] > 0:
        return s[2] / s[0]
    e = EPUCK_IMPLEMENTATION["noise"]["std"]
    return float(e[2] / e[0])


def _max_size(effect: str, sc: Scenario) -> float:
    delta = sc.horizon.delta
    if effect == "delay":
        return MAX_DELAY_SAMPLES * delta
    if effect == "dob-rate":
        return 20.0 * delta
    if effect == "quantization":
        return sc.robot.a / 2
    return 0.1


def apply_effect(sc: Scenario, effect: str, size: float, *, seed: int | None = None) -> Scenario:
    """The scenario with one effect set to ``size`` (module docstring); ``seed`` sets
    ``implementation.seed``."""
    if effect not in EFFECT_SIZES:
        raise OptionError("--effect", effect, list(EFFECT_SIZES))
    if not (isinstance(size, (int, float)) and math.isfinite(size) and size >= 0):
        raise ScenarioError("effect size", size, "a finite number >= 0")
    ch: dict[str, Any] = {}
    if effect == "noise":
        r = _heading_ratio(sc)
        ch["implementation.noise.std"] = [float(size), float(size), float(size) * r]
    elif effect == "delay":
        ch["implementation.delay.tau"] = float(size)
    elif effect == "quantization":
        ch["implementation.wheels.step"] = float(size) if size > 0 else None
    else:
        if size > 0:
            disc = sc.implementation.dob.discretization
            ch["implementation.dob.discretization"] = "euler" if disc == "continuous" else disc
            ch["implementation.dob.rate"] = 1.0 / float(size)
        else:
            ch["implementation.dob.discretization"] = "continuous"
            ch["implementation.dob.rate"] = None
    out = sc.replace(ch)
    if seed is not None and out.implementation.noise.active:  # the seed only seeds the noise
        out = out.replace({"implementation.seed": int(seed)})
    return out


# --------------------------------------------------------------------------- records
@dataclass(frozen=True, slots=True, kw_only=True)
class MarginStep:
    """One size of the search, over every seed."""

    size: float
    holds: bool
    runs: int
    distinct_runs: int
    failed: dict[str, int]  # monitor -> number of seeds where it failed
    first_failure: dict[str, float | None]
    worst_margin: dict[str, float | None]
    failing_seed: int | None
    phase: str

    def to_dict(self) -> dict[str, Any]:
        return fields_dict(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class MarginResult:
    """The margin of one effect; ``to_dict`` is JSON-safe (schema :data:`MARGINS_SCHEMA`).

    ``largest_holding`` / ``smallest_failing`` bracket the margin (``None`` when the base
    design already fails, or when nothing up to ``max_size`` fails).
    """

    scenario: str
    scenario_digest: str
    effect: str
    unit: str
    size_meaning: str
    seeds: list[int]
    duration: float
    kinds: list[str]
    base_holds: bool
    largest_holding: float | None
    smallest_failing: float | None
    max_size: float
    binding_monitor: dict[str, Any] | None
    steps: list[MarginStep]
    failing_scenario: dict[str, Any] | None
    failing_scenario_file: str | None = None
    executor: str = "local"
    wall_s: float = math.nan
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": MARGINS_SCHEMA,
            "scenario": self.scenario,
            "scenario_digest": self.scenario_digest,
            "effect": self.effect,
            "unit": self.unit,
            "size": self.size_meaning,
            "seeds": list(self.seeds),
            "duration": self.duration,
            "kinds": list(self.kinds),
            "base_holds": self.base_holds,
            "interval": [self.largest_holding, self.smallest_failing],
            "largest_holding": self.largest_holding,
            "smallest_failing": self.smallest_failing,
            "max_size": self.max_size,
            "binding_monitor": self.binding_monitor,
            "steps": [s.to_dict() for s in self.steps],
            "failing_scenario_file": self.failing_scenario_file,
            "executor": self.executor,
            "wall_s": self.wall_s,
            "notes": list(self.notes),
        }


# --------------------------------------------------------------------------- evaluation
def _payload(sc: Scenario, *, controller: str, duration: float, solver: str, tag: dict) -> dict:
    from drmpc_verify.campaign import DEFAULT_TASK

    params = {"controller": controller, "duration": duration, **tag}
    blob = json.dumps({"s": sc.digest(), "p": params, "solver": solver}, sort_keys=True)
    tid = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return {
        "task_id": tid,
        "params": params,
        "seed": int(sc.implementation.seed),
        "derived": {},
        "scenario": sc.to_dict(),
        "scenario_digest": sc.digest(),
        "solver": solver,
        "task": DEFAULT_TASK,
        "options": {},
    }


def _failures(
    rec: dict[str, Any], kinds: Sequence[str], ignore: Sequence[str] = ()
) -> dict[str, dict[str, Any]]:
    """Monitors of ``kinds`` (names not starting with an ``ignore`` prefix) that failed in one
    record (+ ``run.completed``)."""
    out: dict[str, dict[str, Any]] = {}
    if rec.get("status") != "ok":
        err = rec.get("error") or {}
        out["run.completed"] = {
            "first_failure_time": None,
            "worst_margin": None,
            "reason": f"{err.get('type')}: {err.get('message')}",
        }
        return out
    term = (rec.get("summary") or {}).get("termination", "completed")
    if term != "completed":
        out["run.completed"] = {"first_failure_time": None, "worst_margin": None, "reason": term}
    for name, m in (rec.get("monitors") or {}).items():
        if name.startswith(tuple(ignore)):
            continue
        if m.get("kind") in kinds and m.get("verdict") not in ("holds", "inconclusive"):
            out[name] = m
    return out


class _Search:
    """The runs of one search: the seeds, the required kinds and how a run is made."""

    def __init__(
        self,
        sc: Scenario,
        effect: str,
        *,
        seeds: int,
        proofs: bool,
        duration: float | None,
        controller: str,
        solver: str,
        ignore: Sequence[str],
        progress: Callable[[str], None] | None = None,
    ) -> None:
        from drmpc_verify.sim import steps_for

        self.sc, self.effect = sc, effect
        self.duration, _ = steps_for(sc, duration)
        self.kinds = list(_PROOF_KINDS if proofs else _THEOREM_KINDS)
        self.seeds = [int(sc.implementation.seed) + i for i in range(seeds)]
        self.controller, self.solver = controller, solver
        self.ignore = tuple(ignore)
        self.progress = progress

    def scenarios(self, size: float, effect2: str | None = None, size2: float = 0.0) -> list:
        out = []
        for s in self.seeds:
            sc = apply_effect(self.sc, self.effect, size, seed=s)
            if effect2 is not None:
                sc = apply_effect(sc, effect2, size2)
            out.append(sc)
        return out

    def run(self, pool: Any, scs: Any, tag: dict) -> dict[str, dict[str, Any]]:
        """The record of each distinct scenario of ``scs`` (by digest), run as one batch."""
        distinct: dict[str, Scenario] = {}
        for sc in scs:
            distinct.setdefault(sc.digest(), sc)
        payloads = [
            _payload(
                sc, controller=self.controller, duration=self.duration, solver=self.solver, tag=tag
            )
            for sc in distinct.values()
        ]
        return dict(zip(distinct, pool.run(payloads), strict=True))

    def evaluate(
        self, pool: Any, scs: list[Scenario], phase: str, size: float
    ) -> tuple[MarginStep, list]:
        recs = self.run(pool, scs, {"effect": self.effect, "size": size})
        per_seed = [
            (seed, sc, _failures(recs[sc.digest()], self.kinds, self.ignore))
            for seed, sc in zip(self.seeds, scs, strict=True)
        ]
        step = MarginStep(
            size=float(size),
            runs=len(scs),
            distinct_runs=len(recs),
            phase=phase,
            **_tally(per_seed),
        )
        if self.progress is not None:
            self.progress(
                f"{self.effect} = {size:.6g}: {'holds' if step.holds else 'fails'} "
                f"({len(recs)} distinct run(s)"
                + (f"; failing: {', '.join(sorted(step.failed))}" if step.failed else "")
                + ")"
            )
        return step, per_seed


def _tally(per_seed: list) -> dict[str, Any]:
    """Over the seeds' failures: how many seeds each monitor failed in, its earliest failure
    time and worst margin, and the first failing seed (the :class:`MarginStep` fields)."""
    failed: dict[str, int] = {}
    first: dict[str, float | None] = {}
    worst: dict[str, float | None] = {}
    fail_seed = None
    for seed, _, f in per_seed:
        for name, m in f.items():
            failed[name] = failed.get(name, 0) + 1
            ft = m.get("first_failure_time")
            if ft is not None and (first.get(name) is None or ft < first[name]):
                first[name] = ft
            else:
                first.setdefault(name, ft)
            wm = m.get("worst_margin")
            if wm is not None and (worst.get(name) is None or wm < worst[name]):
                worst[name] = wm
            else:
                worst.setdefault(name, wm)
        if f and fail_seed is None:
            fail_seed = seed
    return {
        "holds": not failed,
        "failed": failed,
        "first_failure": first,
        "worst_margin": worst,
        "failing_seed": fail_seed,
    }


def _binding(step: MarginStep, per_seed: list) -> tuple[dict[str, Any], Scenario]:
    def key(n: str) -> tuple:
        ft = step.first_failure.get(n)
        return (-step.failed[n], math.inf if ft is None else ft, n)

    name = min(step.failed, key=key)
    seed, sc, f = next((s, c, f) for s, c, f in per_seed if name in f)
    m = f[name]
    info = {
        "name": name,
        "kind": m.get("kind", "theorem" if name == "run.completed" else None),
        "reference": m.get("reference"),
        "failed_seeds": step.failed[name],
        "of_seeds": step.runs,
        "first_failure_time": m.get("first_failure_time"),
        "worst_margin": m.get("worst_margin"),
        "at_size": step.size,
        "seed": seed,
    }
    if "hypothesis" in m:
        info["hypothesis"] = m["hypothesis"]
    if "reason" in m:
        info["reason"] = m["reason"]
    info["also_failing"] = sorted(n for n in step.failed if n != name)
    return info, sc


def _margin_result(
    S: _Search, b: _Bracket, mx: float, executor: str, wall_s: float
) -> MarginResult:
    """The :class:`MarginResult` of a finished search (its notes, binding monitor, failing run)."""
    notes = [f"not required: monitors named {p}*" for p in S.ignore] + b.notes
    if any(s.distinct_runs < s.runs for s in b.steps):
        notes.append(
            "some sizes had fewer distinct runs than seeds: no random effect was active "
            "there, so the seeds gave identical runs (each run once)"
        )
    binding, failing = _failing_run(S, b)
    return MarginResult(
        scenario=S.sc.name,
        scenario_digest=S.sc.digest(),
        effect=S.effect,
        unit=EFFECT_SIZES[S.effect][0],
        size_meaning=EFFECT_SIZES[S.effect][1],
        seeds=S.seeds,
        duration=S.duration,
        kinds=S.kinds,
        base_holds=b.steps[0].holds,
        largest_holding=b.lo if b.steps[0].holds else None,
        smallest_failing=b.up,
        max_size=mx,
        binding_monitor=binding,
        steps=b.steps,
        failing_scenario=failing,
        executor=executor,
        wall_s=wall_s,
        notes=notes,
    )


@dataclass(slots=True)
class _Bracket:
    """The search's state: every step so far, the sizes ``lo`` (holds) and ``up`` (fails, with
    its step and per-seed failures), and the notes it made."""

    steps: list[MarginStep] = field(default_factory=list)
    lo: float = 0.0
    up: float | None = None
    up_step: MarginStep | None = None
    up_per: list | None = None
    notes: list[str] = field(default_factory=list)

    def fails_at(self, size: float, step: MarginStep, per: list) -> None:
        self.up, self.up_step, self.up_per = size, step, per


def _bracket(S: _Search, pool: Any, h0: float, mx: float, steps: int) -> _Bracket:
    """The base run, then ``steps`` more: doubling from ``h0`` until a size fails (or ``mx``
    holds), then bisecting the bracket (module docstring)."""
    b = _Bracket()
    base, per = S.evaluate(pool, S.scenarios(0.0), "base", 0.0)
    b.steps.append(base)
    if not base.holds:
        b.fails_at(0.0, base, per)
        b.notes.append("the design fails without the effect: there is no margin")
        return b
    size, n = h0, 0
    while n < steps:
        st, per = S.evaluate(pool, S.scenarios(size), "expand", size)
        b.steps.append(st)
        n += 1
        if not st.holds:
            b.fails_at(size, st, per)
            break
        b.lo = size
        if size >= mx:
            b.notes.append(f"holds up to the largest size tried ({mx:g})")
            break
        size = min(2 * size, mx)
    while b.up is not None and n < steps:
        mid = 0.5 * (b.lo + b.up)
        st, per = S.evaluate(pool, S.scenarios(mid), "bisect", mid)
        b.steps.append(st)
        n += 1
        if st.holds:
            b.lo = mid
        else:
            b.fails_at(mid, st, per)
    return b


def _failing_run(S: _Search, b: _Bracket) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """The binding monitor at the smallest failing size and its failing run as a scenario
    dict that ``simulate --scenario FILE --monitor`` replays (``None, None`` if none fails)."""
    if b.up_step is None or b.up_per is None:  # set together
        return None, None
    binding, fsc = _binding(b.up_step, b.up_per)
    failing = fsc.replace({"simulation.duration": S.duration}).to_dict()
    failing["name"] = f"{S.sc.name}-{S.effect}-failing"
    failing["description"] = (
        f"margins: {S.effect} = {b.up_step.size:g} {EFFECT_SIZES[S.effect][0]}, seed "
        f"{binding['seed']}: fails {binding['name']} (replay with drmpc-verify simulate "
        "--scenario FILE --monitor)"
    )
    return binding, failing


def margins_markdown(r: MarginResult) -> str:
    """A short Markdown report of a :class:`MarginResult`."""
    u = r.unit
    iv = f"[{_f(r.largest_holding)}, {_f(r.smallest_failing)}] {u}"
    lines = [
        f"# Margin of `{r.scenario}` to {r.effect}",
        "",
        f"Size: {r.size_meaning} [{u}]. Monitors required to hold: kinds {', '.join(r.kinds)} "
        f"(and every run completes), in all of {len(r.seeds)} seeds, {r.duration:g} s each.",
        "",
        f"**Bracket: {iv}** (largest size that holds, smallest that fails).",
        "",
    ]
    b = r.binding_monitor
    if b:
        lines += [
            f"Binding monitor: `{b['name']}` ({b.get('reference') or ''}), failing in "
            f"{b['failed_seeds']}/{b['of_seeds']} seeds at {r.effect} = {_f(b['at_size'])} {u}, "
            f"first at t = {_f(b.get('first_failure_time'))} s, worst margin "
            f"{_f(b.get('worst_margin'))}."
            + (f" Hypothesis: {b['hypothesis']}." if b.get("hypothesis") else ""),
            "",
        ]
    if r.failing_scenario_file:
        lines += [
            f"Failing run: `{r.failing_scenario_file}` (replay: `drmpc-verify simulate "
            f"--scenario {r.failing_scenario_file} --monitor`).",
            "",
        ]
    lines += [
        "| step | size | verdict | distinct runs | failing monitors |",
        "|---|---|---|---|---|",
    ]
    for s in r.steps:
        fm = ", ".join(f"{k} ({v}/{s.runs})" for k, v in sorted(s.failed.items())) or "-"
        lines.append(
            f"| {s.phase} | {_f(s.size)} | {'holds' if s.holds else 'fails'} | "
            f"{s.distinct_runs} | {fm} |"
        )
    for n in r.notes:
        lines += ["", f"Note: {n}"]
    return "\n".join(lines) + "\n"


def _f(x: Any) -> str:
    return "-" if x is None else f"{x:.6g}"


# --------------------------------------------------------------------------- two effects
@dataclass(frozen=True, slots=True, kw_only=True)
class Sweep2Result:
    """Two effects on a grid: ``holds[i][j]`` at ``sizes1[i]``, ``sizes2[j]`` over every seed."""

    scenario: str
    effects: tuple[str, str]
    units: tuple[str, str]
    sizes1: list[float]
    sizes2: list[float]
    holds: list[list[bool]]
    failed: list[list[list[str]]]
    seeds: list[int]
    duration: float
    kinds: list[str]
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        return {"schema": MARGINS_SCHEMA + "+sweep2", **fields_dict(self)}

    def plot(self, path: Any) -> None:
        """Draw the region where the guarantees hold (green) and fail (red) to ``path``."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        H = np.array(self.holds, dtype=float)
        fig, ax = plt.subplots(figsize=(6, 4.8))
        x, y = np.array(self.sizes2), np.array(self.sizes1)
        ax.pcolormesh(
            _edges(x),
            _edges(y),
            H,
            cmap=matplotlib.colors.ListedColormap(["#e6a0a0", "#a8d8a0"]),
            vmin=0,
            vmax=1,
            shading="flat",
        )
        for i, yy in enumerate(y):
            for j, xx in enumerate(x):
                ax.text(
                    xx,
                    yy,
                    "holds" if self.holds[i][j] else "fails",
                    ha="center",
                    va="center",
                    fontsize=7,
                )
        ax.set_xlabel(f"{self.effects[1]} [{self.units[1]}]")
        ax.set_ylabel(f"{self.effects[0]} [{self.units[0]}]")
        ax.set_title(
            f"{self.scenario}: guarantees (kinds {', '.join(self.kinds)}) over "
            f"{len(self.seeds)} seeds, {self.duration:g} s",
            fontsize=9,
        )
        fig.tight_layout()
        import io

        from drmpc_verify.io import atomic_write_bytes

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        plt.close(fig)
        atomic_write_bytes(path, buf.getvalue())


def _edges(c: Any) -> Any:
    import numpy as np

    c = np.asarray(c, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5]) if c[0] else np.array([-0.5, 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
