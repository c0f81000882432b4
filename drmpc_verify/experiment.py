"""The experiment of Sec. VI-B (Figs. 11-13) in simulation, over seeded repetitions.

The paper runs both designs on an E-puck and states two things:

1. "the tracking performance by employing DOB in (19) is better than that by employing DOB
   in (14)" (Figs. 12-13);
2. with DOB (19) "the tracking error cannot converge to zero. This is induced by the noise
   of the positioning system" (Fig. 13).

It prints no number, no metric and no implementation value.  Here both claims are
evaluated on the presets ``paper-experiment-dob14`` / ``-dob19``
(:data:`drmpc_verify.implementation.EPUCK_IMPLEMENTATION`: plausible E-puck values, *inputs*
of this check, not findings) over ``seeds`` noise realisations:

* metric: the RMS of the tracking error ``||p_rf(t)||`` over the window
  ``[duration/3, duration]`` (after the transient; the paper's figures show the whole
  run), per seed; the two designs see the same noise realisation (paired by seed);
* claim 1 is *reproduced* when DOB (19) has the smaller RMS in every seed, *refuted* when
  in none, *ambiguous* otherwise (the seeds' verdicts are given);
* claim 2 (the noise floor): the RMS with DOB (19) over the last third of the run, with
  every effect on, against the same run with the pose noise alone turned off (delay, DOB
  sampling and wheels kept).  *Reproduced* when, in every seed, the floor with noise is at
  least twice the one without (the noise keeps the error up, and it is the noise, not the
  other effects); *refuted* otherwise, with the numbers.  The middle third is reported too
  (whether the error is still decaying at this duration).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from drmpc_verify.scenario import Scenario, preset

__all__ = ["ExperimentRuns", "run_experiment", "report_settings", "rms_window", "sec6b_claims"]

PRESETS = ("paper-experiment-dob14", "paper-experiment-dob19")


def rms_window(result: Any, t0: float, t1: float | None = None) -> float:
    """RMS of ``||p_rf(t_k)||`` over the samples with ``t0 <= t_k <= t1``."""
    t = np.asarray(result.t, dtype=float)
    e = np.linalg.norm(np.asarray(result.p_rf, dtype=float), axis=1)
    m = (t >= t0 - 1e-12) & (t <= (t[-1] if t1 is None else t1) + 1e-12)
    return float(np.sqrt(np.mean(e[m] ** 2))) if m.any() else math.nan


@dataclass(frozen=True, slots=True, kw_only=True)
class ExperimentRuns:
    """``runs[preset][seed]`` with every effect; ``no_noise[preset]`` the same without noise;
    ``paper[preset]`` the paper's loop (no effect) for reference."""

    seeds: list[int]
    duration: float
    scenarios: dict[str, Scenario]
    runs: dict[str, dict[int, Any]]
    no_noise: dict[str, Any]
    paper: dict[str, Any]


def report_settings(quick: bool, duration: float | None) -> dict[str, Any]:
    """What the reports run: 4 seeds over the scenario's duration (or ``duration``); quick
    builds 2 seeds over 30 s and no paper-loop reference (shorter runs are still in the
    transient, where neither claim can be judged)."""
    if quick:
        return {"seeds": 2, "duration": 30.0, "paper_reference": False}
    return {"seeds": 4, "duration": duration, "paper_reference": True}


def run_experiment(
    *,
    seeds: int = 4,
    duration: float | None = None,
    simulate: Callable[..., Any] | None = None,
    paper_reference: bool = True,
) -> ExperimentRuns:
    """Run both experiment presets over ``seeds`` noise seeds (``simulate``: a drop-in for
    :func:`drmpc_verify.sim.simulate`, e.g. the report builds' cached one); with
    ``paper_reference`` also the paper's loop (no effect) for comparison."""
    if simulate is None:
        from drmpc_verify.sim import simulate as sim_simulate

        simulate = sim_simulate
    scs = {n: preset(n) for n in PRESETS}
    dur = float(duration) if duration else scs[PRESETS[0]].simulation.duration
    tables: dict[str, dict[str, Any]] = {"runs": {}, "no_noise": {}, "paper": {}}
    for n, sc in scs.items():
        tables["runs"][n] = {
            s: simulate(sc.replace({"implementation.seed": s}), duration=dur) for s in range(seeds)
        }
        tables["no_noise"][n] = simulate(
            sc.replace({"implementation.noise.std": [0.0, 0.0, 0.0]}), duration=dur
        )
        if paper_reference:
            tables["paper"][n] = simulate(preset(n.replace("experiment-", "")), duration=dur)
    return ExperimentRuns(seeds=list(range(seeds)), duration=dur, scenarios=scs, **tables)


def _mm(x: list[float]) -> str:
    a = np.asarray(x) * 1e3
    return f"{a.mean():.3f} ± {a.std(ddof=1) if a.size > 1 else 0.0:.3f} mm (min {a.min():.3f}, max {a.max():.3f})"


def sec6b_claims(ex: ExperimentRuns) -> list[dict[str, Any]]:
    """The two claims of Sec. VI-B as audit rows (``claim``, ``where``, ``evidence``,
    ``verdict``, ``readings``); the criteria are in the module docstring."""
    return [_claim_dob19_better(ex), _claim_noise_floor(ex)]


#: What every row of :func:`sec6b_claims` says about the E-puck values.
_INPUTS = (
    "E-puck values are inputs chosen by the toolkit (the paper prints none): "
    "drmpc_verify.implementation.EPUCK_IMPLEMENTATION"
)


def _claim_dob19_better(ex: ExperimentRuns) -> dict[str, Any]:
    """Claim 1 of Sec. VI-B (Figs. 12-13): DOB (19) tracks better than DOB (14), per seed."""
    d14, d19 = PRESETS
    T = ex.duration
    w0 = T / 3
    stopped = [
        f"{n} seed {s}"
        for n in PRESETS
        for s, r in ex.runs[n].items()
        if r.metadata["termination"] != "completed"
    ]
    r14 = [rms_window(ex.runs[d14][s], w0) for s in ex.seeds]
    r19 = [rms_window(ex.runs[d19][s], w0) for s in ex.seeds]
    better = [b < a for a, b in zip(r14, r19, strict=True)]
    ratio = [b / a for a, b in zip(r14, r19, strict=True)]
    if all(better) and not stopped:
        v, rd = "reproduced", None
    elif not any(better):
        v, rd = "refuted", None
    else:
        v = "ambiguous"
        rd = {
            f"seed {s}": ("reproduced" if b else "refuted")
            for s, b in zip(ex.seeds, better, strict=True)
        }
    return {
        "claim": "Sec. VI-B: on the E-puck, the tracking with DOB (19) is better than with DOB (14)",
        "where": "Sec. VI-B, Figs. 12-13",
        "evidence": (
            f"RMS of ||p_rf|| over t ∈ [{w0:g}, {T:g}] s, {len(ex.seeds)} seeds (same noise "
            f"per seed): DOB (14) {_mm(r14)}; DOB (19) {_mm(r19)}; ratio (19)/(14) per seed "
            + ", ".join(f"{x:.3f}" for x in ratio)
            + (
                f". Without effects (the paper's loop): DOB (14) "
                f"{1e3 * rms_window(ex.paper[d14], w0):.3f} mm, DOB (19) "
                f"{1e3 * rms_window(ex.paper[d19], w0):.3f} mm. "
                if ex.paper
                else ". "
            )
            + (f"Runs that stopped: {', '.join(stopped)}. " if stopped else "")
            + _INPUTS
        ),
        "verdict": v,
        "readings": rd or {},
    }


def _claim_noise_floor(ex: ExperimentRuns) -> dict[str, Any]:
    """Claim 2 of Sec. VI-B (Fig. 13): with DOB (19) the error keeps a floor set by the noise."""
    d19 = PRESETS[1]
    T = ex.duration
    w0, w1 = T / 3, 2 * T / 3
    floor = [rms_window(ex.runs[d19][s], w1) for s in ex.seeds]
    middle = [rms_window(ex.runs[d19][s], w0, w1) for s in ex.seeds]
    quiet = rms_window(ex.no_noise[d19], w1)
    persists = all(f >= 0.5 * m for f, m in zip(floor, middle, strict=True))
    caused = all(f >= 2.0 * quiet for f in floor)
    return {
        "claim": "Sec. VI-B: with DOB (19) the tracking error cannot converge to zero, because "
        "of the noise of the positioning system",
        "where": "Sec. VI-B, Fig. 13",
        "evidence": (
            f"DOB (19), RMS of ||p_rf|| over the last third [{w1:g}, {T:g}] s: {_mm(floor)} "
            f"(middle third: {_mm(middle)}: the error "
            + ("does not decay" if persists else "still decays")
            + f"); the same implementation without the pose noise: {1e3 * quiet:.4f} mm "
            + (
                "(at most half the floor: the noise explains most of it)"
                if caused
                else "(more than half the floor: the noise is not the main cause)"
            )
            + (
                f"; the paper's loop: {1e3 * rms_window(ex.paper[d19], w1):.4f} mm. "
                if ex.paper
                else ". "
            )
            + _INPUTS
        ),
        "verdict": "reproduced" if caused else "refuted",
        "readings": {},
    }
