"""Property-based falsification of the paper's claims (and of stronger beliefs).

A *claim* is a named statement with a way to evaluate it on one scenario: most
run the closed loop (:func:`closed_loop`) and read the online monitors
(:mod:`drmpc_verify.monitors.core`); the analytic ones integrate the nominal error
dynamics (8) under the terminal controller (13).  Evaluating a claim gives an
:class:`Outcome`: a margin (``< 0``, or ``<= 0`` for strict claims, refutes),
the monitor that decided and when it first failed.

:func:`falsify` searches for a counterexample with Hypothesis (generation,
target-guided towards small margins, then shrinking to a minimal, readable
scenario), reproducibly (``seed``; no example database).  Every counterexample
is a :class:`~drmpc_verify.scenario.Scenario` (the follower's initial state,
the disturbance and the design are all scenario fields), so it is written as a
scenario TOML that ``drmpc-verify simulate --scenario`` replays, next to a JSON
report (``property``, ``found``, ``examples_tried``, ``counterexample``,
``margin``, ...).

Kinds of claims (:data:`CLAIMS`; ``drmpc-verify falsify --list``):

``theorem`` / ``proof`` / ``claim``
    What the paper states (Theorems 1-2, Remark 2) or what its proofs use
    (Lemmas 3-4, (34)-(49)); searched over designs the certificate certifies
    (:func:`drmpc_verify.falsify.strategies.certified_scenarios`) with a feasible
    initial state.
``stronger``
    Beliefs stronger than the theorems (strict decrease of ``V``,
    ``|dhat_v| <= varrho``, the constraint-active interval ``[0, 0.7 s]`` of
    Sec. VI, monotone tracking error, the printed (shift) tightening being
    enough for Remark 2, the reading ``q = max(Q)`` of (49)).
``analytic``
    Closed-loop properties of (13) on (8) alone (Lemma 1's invariance).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drmpc_verify.errors import DrmpcError, OptionError
from drmpc_verify.falsify.claims import CLAIMS, _around_base, _certified, with_design_values
from drmpc_verify.falsify.evaluators import (
    _monitor_evaluator,
    closed_loop,
    error_state_pose,
    omega_f_excursion,
)
from drmpc_verify.falsify.records import Claim, FalsifyResult, Outcome
from drmpc_verify.scenario import Scenario

__all__ = [
    "search_deltas",
    "Claim",
    "Outcome",
    "FalsifyResult",
    "CLAIMS",
    "claim_names",
    "get_claim",
    "closed_loop",
    "evaluate_claim",
    "claim_strategy",
    "falsify",
    "write_counterexample",
    "error_state_pose",
    "with_design_values",
    "omega_f_excursion",
]


def falsify(
    name: str,
    *,
    base: Scenario | None = None,
    budget: int = 20,
    seed: int = 0,
    duration: float | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    shrink_budget: int | None = None,
    base_label: str | None = None,
) -> FalsifyResult:
    """Search for a counterexample to claim ``name`` with Hypothesis.

    Parameters
    ----------
    name : str
        Name of a registered claim (:func:`claim_names`).
    base : Scenario, optional
        Search around this scenario (see :func:`claim_strategy`).
    budget : int
        ``max_examples`` of the generation phase.
    seed : int
        Seed of the search (reproducible; no example database).
    shrink_budget : int, optional
        Most evaluations spent shrinking after the first counterexample
        (default ``4 * budget + 20``); past it, the best counterexample so far
        is kept.
    progress : callable, optional
        Called after every evaluation with ``{"tried", "best_margin", "found"}``.
    duration : float, optional
        Simulated seconds per example, overriding the claim's; it must be an integer multiple of
        every ``delta`` the search may draw (:func:`search_deltas`), never rounded.
    base_label : str, optional
        How the base scenario is named in the result (``FalsifyResult.base``): the preset name or
        the scenario file given on the command line.

    Returns
    -------
    FalsifyResult
    """
    c = get_claim(name)
    if not isinstance(budget, int) or isinstance(budget, bool) or budget < 1:
        raise OptionError("--budget", budget, "an integer >= 1")
    if duration is not None:
        from drmpc_verify.validation import check_duration_all

        duration = check_duration_all(duration, search_deltas(c, base), name="duration")
    strat = claim_strategy(name, base, duration=duration)
    sb = 4 * budget + 20 if shrink_budget is None else int(shrink_budget)
    state = _SearchState(name=name, shrink_budget=sb, progress=progress)
    t0 = time.monotonic()
    note = _run_search(_hypothesis_test(state, strat, budget, seed), state)
    fail = state.fail
    return FalsifyResult(
        property=name,
        found=fail is not None,
        examples_tried=state.tried,
        counterexample=None if fail is None else fail[0],
        outcome=None if fail is None else fail[1],
        seed=seed,
        budget=budget,
        elapsed=time.monotonic() - t0,
        base=base_label,
        statement=c.statement,
        reference=c.reference,
        kind=c.kind,
        note=note or c.note,
    )


@dataclass(slots=True, kw_only=True)
class _SearchState:
    """What the search has seen: the evaluations (by scenario digest), the best margin, the
    refuting example, the evaluations spent shrinking and the examples that could not run."""

    name: str
    shrink_budget: int
    progress: Callable[[dict[str, Any]], None] | None
    tried: int = 0
    best: float = math.inf
    fail: tuple[Scenario, Outcome] | None = None
    after: int = 0
    cache: dict[str, Outcome] = field(default_factory=dict)
    errors: int = 0
    last_error: str | None = None

    def examine(self, sc: Scenario) -> None:
        """The body of the Hypothesis test: evaluate the claim on ``sc`` (once per scenario),
        guide the search by the normalized margin, raise :class:`_Refuted` on a failure."""
        from hypothesis import reject, target

        key = sc.digest()
        if key in self.cache:
            out = self.cache[key]
        else:
            if self.fail is not None and self.after >= self.shrink_budget:
                return  # shrink budget spent: treat further candidates as passing
            try:
                out = evaluate_claim(self.name, sc)
            except DrmpcError as exc:  # an example the toolkit cannot run is not a counterexample
                self.errors += 1
                self.last_error = f"{type(exc).__name__}: {exc}"
                reject()
            self.cache[key] = out
            self.tried += 1
            if self.fail is not None:
                self.after += 1
        if math.isfinite(out.normalized):
            target(-float(out.normalized), label="negated normalized margin")
            self.best = min(self.best, out.margin)
        if self.progress is not None:
            self.progress(
                {
                    "tried": self.tried,
                    "best_margin": self.best,
                    "found": self.fail is not None or out.failed,
                }
            )
        if out.failed:
            self.fail = (sc, out)
            raise _Refuted(out.margin)


def _hypothesis_test(state: _SearchState, strat: Any, budget: int, seed: int) -> Any:
    """``state.examine`` as a Hypothesis test over ``strat``: ``budget`` examples, seeded, no
    database, generation then targeting then shrinking, quiet."""
    from hypothesis import HealthCheck, Phase, Verbosity, given, settings
    from hypothesis import seed as hseed

    @settings(
        database=None,
        max_examples=budget,
        deadline=None,
        derandomize=False,
        verbosity=Verbosity.quiet,
        print_blob=False,
        report_multiple_bugs=False,
        phases=(Phase.explicit, Phase.generate, Phase.target, Phase.shrink),
        suppress_health_check=list(HealthCheck),
    )
    @hseed(seed)
    @given(strat)
    def search(sc: Scenario) -> None:
        state.examine(sc)

    return search


def _run_search(search: Callable[[], None], state: _SearchState) -> str:
    """Run the Hypothesis test; the note on how it ended (flaky replay, nothing valid drawn,
    examples that could not run), ``""`` when it ended normally."""
    from hypothesis.errors import Flaky, Unsatisfiable

    note = ""
    try:
        search()
    except _Refuted:
        pass
    except Flaky as exc:
        note = (
            "Hypothesis reported a flaky replay; the last counterexample seen is kept "
            f"({type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''})"
        )
    except Unsatisfiable:
        note = "no valid example could be generated (every draw was rejected)"
    except BaseException as exc:  # Hypothesis wraps the test's errors in ExceptionGroups
        if state.fail is None:
            raise
        note = f"search ended with {type(exc).__name__}; the last counterexample seen is kept"
    if state.errors:
        note = (note + "; " if note else "") + (
            f"{state.errors} examples could not be run (last: {state.last_error})"
        )
    return note


def write_counterexample(
    result: FalsifyResult, directory: str | Path, *, stem: str | None = None
) -> tuple[Path, Path]:
    """Write ``<stem>.toml`` (the scenario) and ``<stem>.json`` (the report) into ``directory``.

    Both files are written together (a failure leaves neither behind); the scenario is renamed
    ``counterexample-<property>`` and its description names the claim and the margin.

    Parameters
    ----------
    result : FalsifyResult
        A result with a counterexample (``found = True``).
    directory : str or Path
        Existing directory to write into.
    stem : str, optional
        File name without suffix; default the claim's name.

    Returns
    -------
    toml_path, json_path : Path
        The two files written.

    Raises
    ------
    OptionError
        If ``result`` has no counterexample.
    """
    from drmpc_verify.io import write_files
    from drmpc_verify.jsonio import dumps

    if result.counterexample is None:
        raise OptionError("counterexample", None, "a FalsifyResult with found = True")
    d = Path(directory)
    s = stem or result.property
    sc = result.counterexample
    named = sc.replace(
        {
            "name": f"counterexample-{result.property}",
            "description": f"counterexample to '{result.property}' "
            f"({result.reference}): {result.statement}; margin "
            f"{result.margin!r}",
        }
    )
    toml_p, json_p = d / f"{s}.toml", d / f"{s}.json"
    rep = result.to_dict()
    rep["counterexample"] = named.to_dict()
    rep["scenario_file"] = toml_p.name
    # both together: a failure leaves neither behind
    write_files([(toml_p, named.to_toml()), (json_p, dumps(rep, indent=2) + "\n")])
    return toml_p, json_p


# --------------------------------------------------------------------------- lookup
def claim_names() -> list[str]:
    """Names of the registered claims (``falsify --list``), in registry order."""
    return list(CLAIMS)


def search_deltas(claim: Claim, base: Scenario | None = None) -> tuple[float, ...]:
    """Every sampling period ``delta`` the search of ``claim`` may simulate with.

    A ``duration`` given to :func:`falsify` must be an integer multiple of each of them
    (:func:`drmpc_verify.validation.check_duration_all`): it is never rounded.

    Parameters
    ----------
    claim : Claim
    base : Scenario, optional
        The base scenario of the search (its ``delta`` only, unless the claim draws its own).
    """
    from drmpc_verify.falsify.strategies import PAPER_HORIZON, SHORT_HORIZONS

    if base is not None and claim.strategy is None:
        return (base.horizon.delta,)
    hz = claim.horizons or (SHORT_HORIZONS + (PAPER_HORIZON,))
    ds = {d for _, d in hz} | ({base.horizon.delta} if base is not None else set())
    return tuple(sorted(ds))


def get_claim(name: str) -> Claim:
    """The registered :class:`Claim` called ``name``; unknown name -> ``OptionError``."""
    if name not in CLAIMS:
        raise OptionError("--property", name, claim_names())
    return CLAIMS[name]


def evaluate_claim(name: str, sc: Scenario) -> Outcome:
    """Evaluate a claim on one scenario (simulating it if needed).

    Parameters
    ----------
    name : str
        Name of a registered claim (:func:`claim_names`).
    sc : Scenario
        The scenario to evaluate it on.

    Returns
    -------
    Outcome
        The claim's margin on ``sc`` and whether it failed.

    Raises
    ------
    OptionError
        If ``name`` is not a registered claim.
    """
    c = get_claim(name)
    if c.evaluator is not None:
        return c.evaluator(sc, c)
    return _monitor_evaluator(sc, c)


def claim_strategy(
    name: str,
    base: Scenario | None = None,
    *,
    duration: float | None = None,
    around_base: bool = True,
) -> Any:
    """The Hypothesis search space of a claim.

    Without ``base``: the claim's default (certified designs with a feasible
    initial state, for most claims).  With ``base`` (``--preset``/``--scenario``):
    the base's design is kept and its initial state and disturbance (inside its
    class) vary, unless the claim has its own strategy.

    Parameters
    ----------
    name : str
        Name of a registered claim (:func:`claim_names`).
    base : Scenario, optional
        The base scenario (``--preset``/``--scenario``).
    duration : float, optional
        Simulated seconds per example; default the claim's ``duration``.
    around_base : bool, optional
        With ``base``: vary only its initial state and disturbance (``True``, the default), or
        draw certified designs from its defaults (``False``).

    Returns
    -------
    hypothesis.strategies.SearchStrategy
        A strategy of :class:`Scenario`.
    """
    c = get_claim(name)
    dur = c.duration if duration is None else float(duration)
    if c.strategy is not None:
        return c.strategy(base, dur)
    if base is not None and around_base:
        return _around_base(c, base, dur)
    return _certified(c, base, dur)


class _Refuted(Exception):
    pass
