"""Records of the falsifier: a :class:`Claim` (statement, reference, kind, how to evaluate and
search it), the :class:`Outcome` of evaluating it on one scenario, and the
:class:`FalsifyResult` of a search.
"""

from __future__ import annotations

import builtins
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from drmpc_verify.jsonio import jsonable
from drmpc_verify.paper.observers import observer_names
from drmpc_verify.scenario import Scenario

__all__ = ["Outcome", "Claim", "FalsifyResult"]


# --------------------------------------------------------------------------- records
@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome:
    """The evaluation of one claim on one scenario.

    ``margin`` is the smallest margin of the deciding monitors (``margin + tol``
    for non-strict monitors, ``margin - tol`` for strict ones), so that ``failed``
    is ``margin < 0`` (non-strict) or ``margin <= 0`` (strict).
    ``normalized`` is ``margin`` divided by the size of the compared quantities
    (used to guide the search).
    """

    claim: str
    margin: float
    normalized: float
    failed: bool
    monitor: str | None = None
    first_failure_time: float | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The outcome as a JSON-safe dictionary (non-finite margins as the encoder's rule).

        Returns
        -------
        dict
            ``claim``, ``margin``, ``normalized_margin``, ``failed``, ``monitor``,
            ``first_failure_time`` and ``details``.
        """

        return {
            "claim": self.claim,
            "margin": jsonable(self.margin),
            "normalized_margin": jsonable(self.normalized),
            "failed": bool(self.failed),
            "monitor": self.monitor,
            "first_failure_time": jsonable(self.first_failure_time),
            "details": jsonable(self.details),
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class Claim:
    """A named claim and how to search for a counterexample to it.

    Attributes
    ----------
    name, statement, reference : str
    kind : {"theorem", "proof", "claim", "stronger", "analytic"}
    monitors : tuple of str
        Monitors whose failure refutes the claim (closed-loop claims).
    evaluator : callable, optional
        ``(scenario, claim) -> Outcome`` for claims that are not a set of
        monitors (analytic ones, and those over a whole run).
    duration : float
        Simulated seconds per example (short: where the claim allows it).
    observers : tuple of str
        Observers of the default search space.
    disturbance_models : tuple of str, optional
        DOB (14) disturbance models of the default search space.
    q_reading : str
        Reading of ``q`` for the value monitors.
    strategy : callable, optional
        ``(base, duration) -> SearchStrategy[Scenario]``, overriding the default.
    note : str
        What the property asserts exactly where it narrows a theorem.
    """

    name: str
    statement: str
    reference: str
    kind: str
    monitors: tuple[str, ...] = ()
    evaluator: Callable[[Scenario, Claim], Outcome] | None = None
    duration: float = 2.0
    observers: tuple[str, ...] = tuple(observer_names())
    disturbance_models: tuple[str, ...] | None = None
    horizons: tuple[tuple[float, float], ...] | None = None
    q_reading: str = "sqrt"
    strategy: Callable[[Scenario | None, float], Any] | None = None
    needs_ocp: bool = True
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The claim's description as a JSON-safe dictionary (``falsify --list --json``).

        Returns
        -------
        dict
            The fields named in ``_CLAIM_KEYS``: ``name``, ``statement``, ``reference``, ``kind``,
            ``monitors``, ``duration``, ``observers``, ``q_reading`` and ``note`` (not the
            evaluator or strategy callables).
        """
        from drmpc_verify.jsonio import fields_dict

        return fields_dict(self, _CLAIM_KEYS)


#: The fields of a :class:`Claim` its ``to_dict`` (``falsify --list --json``) reports.
_CLAIM_KEYS = (
    "name",
    "statement",
    "reference",
    "kind",
    "monitors",
    "duration",
    "observers",
    "q_reading",
    "note",
)


@dataclass(frozen=True, slots=True, kw_only=True)
class FalsifyResult:
    """Result of :func:`falsify`.

    ``counterexample`` is the minimal (shrunk) scenario that refutes the claim,
    or ``None``; ``outcome`` its evaluation.
    """

    property: str
    found: bool
    examples_tried: int
    counterexample: Scenario | None
    outcome: Outcome | None
    seed: int
    budget: int
    elapsed: float
    base: str | None
    statement: str
    reference: str
    kind: str
    note: str = ""

    @builtins.property  # the field ``property`` shadows the builtin in this class body
    def margin(self) -> float | None:
        """Margin of the counterexample's outcome (``< 0`` refutes), or ``None`` without one.

        The same number as ``outcome.margin``: the deciding monitor's margin with its tolerance.
        """
        return None if self.outcome is None else self.outcome.margin

    @builtins.property
    def examples_per_s(self) -> float | None:
        """Throughput: examples evaluated per second of :attr:`elapsed` (``None`` if 0 s)."""
        if not self.elapsed > 0:
            return None
        return round(self.examples_tried / self.elapsed, 3)

    def to_dict(self) -> dict[str, Any]:
        """The result as a JSON-safe dictionary (the ``falsify --json`` report).

        Returns
        -------
        dict
            The search's figures (``found``, ``examples_tried``, ``seed``, ``budget``, ``elapsed_s``,
            ``examples_per_s``), the claim's ``statement``, ``reference`` and ``kind``, and the
            counterexample (as :meth:`Scenario.to_dict`), its ``margin``, ``monitor``,
            ``first_failure_time`` and ``outcome``.
        """

        return {
            "property": self.property,
            "found": self.found,
            "examples_tried": self.examples_tried,
            "counterexample": None
            if self.counterexample is None
            else self.counterexample.to_dict(),
            "margin": jsonable(self.margin),
            "monitor": None if self.outcome is None else self.outcome.monitor,
            "first_failure_time": None
            if self.outcome is None
            else jsonable(self.outcome.first_failure_time),
            "outcome": None if self.outcome is None else self.outcome.to_dict(),
            "statement": self.statement,
            "reference": self.reference,
            "kind": self.kind,
            "seed": self.seed,
            "budget": self.budget,
            "base": self.base,
            "elapsed_s": round(self.elapsed, 3),
            "examples_per_s": self.examples_per_s,
            "note": self.note,
        }
