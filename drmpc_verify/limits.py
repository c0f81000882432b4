"""Numeric limits of a run: checks that refuse what cannot be computed, before any work.

One place for the magnitude and resource checks that every entry point (the CLI, the Python
API ``simulate``, ``build_ocp``, campaigns) applies; each raises
:class:`~drmpc_verify.errors.ScenarioError` naming the field, its value and the relation
expected, never an ``OverflowError`` or ``MemoryError`` later.

* :func:`check_steps` -- ``T / delta`` and ``duration / delta`` are finite integers within
  :data:`MAX_STEPS` (Problem 1 has ``N = T / delta`` stages; Algorithm 1 takes
  ``duration / delta`` steps).
* :func:`run_budget` / :func:`check_budget` -- a closed-loop run of ``K`` steps with
  horizon ``N`` stores ``K (N + 1)`` predicted states and ``K N`` inputs and solves ``K``
  problems of ``N`` stages: an estimate of memory and time, refused above
  :data:`MAX_MEMORY_BYTES` or :data:`MAX_WORK`.
* :func:`long_run_message` -- the one-line warning (with the estimate) that a run above
  :data:`WARN_SECONDS` deserves before it starts.

The certificate itself needs no such limit: its margins are computed in ball arithmetic,
whose exponents do not overflow (``delta = 1e-320`` or ``L1 = 1e308`` give sound verdicts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from drmpc_verify.errors import ScenarioError

__all__ = [
    "MAX_STEPS",
    "MAX_MEMORY_BYTES",
    "MAX_WORK",
    "WARN_SECONDS",
    "SECONDS_PER_STAGE",
    "SECONDS_PER_BUILD_STAGE",
    "MAX_HORIZON",
    "RunBudget",
    "LongRunWarning",
    "check_steps",
    "run_budget",
    "check_budget",
    "long_run_message",
]

#: largest number of steps (horizon stages or closed-loop steps) accepted
MAX_STEPS = 10**8
#: largest estimated memory of a closed-loop result (bytes)
MAX_MEMORY_BYTES = 8 * 2**30
#: largest closed-loop work ``K x N`` (stage evaluations over the run)
MAX_WORK = 5 * 10**9
#: runs estimated longer than this (seconds) get a warning before they start
WARN_SECONDS = 120.0
#: rough cost of one stage of one warm-started solve on the reference machine (s): 1200
#: solves of N = 80 took about 1.1 s (NOTES.md), i.e. ~1.2e-5 s per stage
SECONDS_PER_STAGE = 1.2e-5
#: rough cost per horizon stage of building, compiling and cold-solving Problem 1 once
#: (N = 80: ~0.4 s build + ~1 s gcc + ~0.1 s cold solve, i.e. ~0.02 s per stage)
SECONDS_PER_BUILD_STAGE = 0.02
#: largest horizon N accepted for a closed-loop run: Problem 1 is built, compiled and
#: cold-solved once, and its size grows with N (N = 100000 ran for minutes without output)
MAX_HORIZON = 10_000


class LongRunWarning(UserWarning):
    """Issued (with :func:`long_run_message`) before a closed-loop run expected to be long."""


def check_steps(value: float, delta: float, field: str, reference: str = "Problem 1") -> int:
    """Number of steps ``value / delta`` as an int, or a :class:`ScenarioError`.

    Parameters
    ----------
    value : float
        A horizon ``T`` or a duration (seconds).
    delta : float
        The sampling period (seconds, ``> 0``).
    field : str
        The field reported in the error (``"horizon.T"``, ``"simulation.duration"``,
        ``"--duration"``).
    reference : str, optional
        The paper reference of the relation.

    Returns
    -------
    int
        ``round(value / delta)``.

    Raises
    ------
    ScenarioError
        If ``value / delta`` is not finite, exceeds :data:`MAX_STEPS`, is below 1 or is not
        an integer up to ``1e-9`` relative.

    Notes
    -----
    ``T = N delta`` (Problem 1, (29)); ``duration / delta`` steps in Algorithm 1.
    """
    if not (math.isfinite(value) and math.isfinite(delta) and delta > 0):
        raise ScenarioError(
            field, value, f"a finite number of steps of delta = {delta!r}", reference
        )
    n = value / delta
    if not math.isfinite(n) or n > MAX_STEPS:
        raise ScenarioError(
            field,
            value,
            f"at most {MAX_STEPS:.0e} steps of delta = {delta!r} ({field}/delta = {n!r})",
            reference,
        )
    k = round(n)
    if k < 1 or abs(n - k) > 1e-9 * max(1.0, n):
        raise ScenarioError(
            field,
            value,
            f"an integer multiple of horizon.delta = {delta!r} ({field}/delta = {n!r})",
            reference,
        )
    return int(k)


@dataclass(frozen=True, slots=True, kw_only=True)
class RunBudget:
    """Estimated cost of a closed-loop run of ``steps`` steps with horizon ``N``.

    Attributes
    ----------
    steps, N : int
        Closed-loop steps ``K`` and horizon stages ``N``.
    work : int
        ``K N`` stage evaluations (one warm-started solve per step).
    memory_bytes : int
        Estimated size of the stored result (predicted trajectories dominate:
        ``K (5 N + 3)`` floats, plus ~30 floats per step).
    seconds : float
        Rough wall-time estimate (``work x SECONDS_PER_STAGE + N x SECONDS_PER_BUILD_STAGE``,
        the loop and the one-off build of Problem 1); an order of magnitude.
    """

    steps: int
    N: int
    work: int
    memory_bytes: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the fields."""
        from drmpc_verify.jsonio import fields_dict

        return fields_dict(self)


def run_budget(steps: int, N: int) -> RunBudget:
    """:class:`RunBudget` of ``steps`` closed-loop steps with ``N`` horizon stages.

    Parameters
    ----------
    steps : int
        ``K = duration / delta``.
    N : int
        ``N = T / delta`` (Problem 1).

    Returns
    -------
    RunBudget
    """
    work = int(steps) * int(N)
    mem = int(steps) * (8 * (5 * int(N) + 3 + 30) + 16)
    return RunBudget(
        steps=int(steps),
        N=int(N),
        work=work,
        memory_bytes=mem,
        seconds=work * SECONDS_PER_STAGE + int(N) * SECONDS_PER_BUILD_STAGE,
    )


def check_budget(budget: RunBudget, field: str = "duration") -> None:
    """Refuse a run whose memory or work exceeds the limits (:class:`ScenarioError`).

    Parameters
    ----------
    budget : RunBudget
    field : str, optional
        The field named in the error (the duration that sets the number of steps).

    Raises
    ------
    ScenarioError
        If ``budget.N > MAX_HORIZON`` (named ``horizon.T``), ``budget.memory_bytes >
        MAX_MEMORY_BYTES`` or ``budget.work > MAX_WORK``.
    """
    if budget.N > MAX_HORIZON:
        raise ScenarioError(
            "horizon.T",
            f"N = {budget.N} stages",
            f"at most {MAX_HORIZON} stages of delta for a closed-loop run (Problem 1 is built "
            f"and compiled once; estimated {budget.N * SECONDS_PER_BUILD_STAGE / 60:.3g} min "
            "for that alone): shorten T or lengthen delta",
            "Problem 1",
        )
    if budget.memory_bytes > MAX_MEMORY_BYTES:
        raise ScenarioError(
            field,
            f"{budget.steps} steps x N = {budget.N}",
            f"a run whose result fits in {MAX_MEMORY_BYTES / 2**30:.0f} GiB (estimated "
            f"{budget.memory_bytes / 2**30:.3g} GiB): shorten the duration",
            "Algorithm 1",
        )
    if budget.work > MAX_WORK:
        raise ScenarioError(
            field,
            f"{budget.steps} steps x N = {budget.N}",
            f"at most {MAX_WORK:.0e} stage evaluations (estimated {budget.work:.3g}, about "
            f"{budget.seconds / 3600:.3g} h): shorten the duration or the horizon",
            "Algorithm 1",
        )


def long_run_message(budget: RunBudget) -> str | None:
    """One-line warning with the estimate when a run is expected to take long, else None.

    Parameters
    ----------
    budget : RunBudget

    Returns
    -------
    str or None
        E.g. ``"warning: 100000 steps x N = 80 (8e6 stage evaluations, ~1.6 min, ~0.33 GiB)"``.
    """
    if budget.seconds <= WARN_SECONDS:
        return None
    t = budget.seconds
    ts = f"~{t / 60:.2g} min" if t < 3600 else f"~{t / 3600:.2g} h"
    return (
        f"warning: long run: {budget.steps} steps x N = {budget.N} "
        f"({budget.work:.2g} stage evaluations, {ts}, ~{budget.memory_bytes / 2**30:.2g} GiB "
        "of results)"
    )
