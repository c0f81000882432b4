"""The monitor registry: every monitor is one function of a :class:`MonitorContext`.

Most monitors are one inequality ``lhs <= rhs`` (within ``tol``): adding one is a row of an
:class:`Inequality` table, its statement and a function of the context returning its sides::

    from drmpc_verify.monitors.registry import Inequality, register_table

    register_table([
        Inequality(
            "example.terminal_r",
            "Lemma 3, (36)",
            "proof",
            "the candidate ends within r",
            "next",
            lambda c: (c.q["p_end_c"], c.r, c.tol.state_atol),
        ),
    ])

Any other monitor is a function registered with :func:`register`.  A monitor reads the per-step quantities computed once for the whole run
(:attr:`MonitorContext.q`, see :mod:`drmpc_verify.monitors.context`) or the run itself
(:attr:`MonitorContext.run`), and returns one :class:`~drmpc_verify.monitors.records.MonitorTrace`,
several, or ``None`` when it does not apply to the run.  Reports list the traces in
registration order; the built-in monitors are registered in
:mod:`drmpc_verify.monitors.definitions`; a module with more of them is added to
:data:`DEFINITION_MODULES`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Iterable

    from drmpc_verify.monitors.context import MonitorContext
    from drmpc_verify.monitors.records import MonitorTrace

__all__ = [
    "DEFINITION_MODULES",
    "Inequality",
    "MonitorSpec",
    "register",
    "register_table",
    "registered",
]

#: Modules whose import registers monitors (in this order).
DEFINITION_MODULES: tuple[str, ...] = (
    "drmpc_verify.monitors.definitions",
    "drmpc_verify.monitors.repaired",
)

MonitorFn = Callable[["MonitorContext"], "MonitorTrace | Sequence[MonitorTrace] | None"]


@dataclass(frozen=True, slots=True)
class MonitorSpec:
    """A registered monitor (or family of monitors): its name and its function."""

    name: str
    fn: MonitorFn


_REGISTRY: dict[str, MonitorSpec] = {}


def register(name: str) -> Callable[[MonitorFn], MonitorFn]:
    """Decorator: register ``fn`` under ``name`` (unique; the report lists it in this order)."""

    def deco(fn: MonitorFn) -> MonitorFn:
        if name in _REGISTRY and _REGISTRY[name].fn is not fn:
            raise ValueError(f"monitor {name!r} is already registered")
        _REGISTRY[name] = MonitorSpec(name, fn)
        return fn

    return deco


#: ``(lhs, rhs, tol)`` of an inequality on a run (arrays over the steps or scalars)
Sides = tuple[Any, Any, Any]


@dataclass(frozen=True, slots=True)
class Inequality:
    """One monitor that checks ``lhs <= rhs`` within ``tol`` at ``t_k`` or ``t_{k+1}``.

    Attributes
    ----------
    name, reference, kind, statement : str
        As in :class:`~drmpc_verify.monitors.records.MonitorTrace`.
    at : {"now", "next"}
        Evaluated at ``t_k`` or at ``t_{k+1}`` (:meth:`MonitorContext.trace`).
    sides : callable
        ``sides(c) -> (lhs, rhs, tol)`` from the context, or ``None`` when the monitor does
        not apply to the run.
    applies : tuple of str
        The readings of the compensation (30) the inequality is derived for; under another
        one its kind is ``"stronger"`` (empty: every reading).
    names_q : bool
        The statement ends with the reading of ``q`` in (44)-(49).
    note : str or callable
        A note, or ``note(c)`` for one that depends on the run.
    strict : bool
    """

    name: str
    reference: str
    kind: str
    statement: str
    at: str
    sides: Callable[[MonitorContext], Sides | None]
    applies: tuple[str, ...] = ()
    names_q: bool = False
    note: str | Callable[[MonitorContext], str] = ""
    strict: bool = False

    def __call__(self, c: MonitorContext) -> MonitorTrace | None:
        """The trace of this inequality on the run of ``c`` (None: does not apply)."""
        sides = self.sides(c)
        if sides is None:
            return None
        lhs, rhs, tol = sides
        held_to = not self.applies or c.sc.reading.compensation in self.applies
        statement = self.statement + (f" (q reading: {c.q_reading})" if self.names_q else "")
        return c.trace(
            self.name,
            reference=self.reference,
            kind=self.kind if held_to else "stronger",
            statement=statement,
            at=self.at,
            lhs=lhs,
            rhs=rhs,
            tol=tol,
            strict=self.strict,
            note=self.note if isinstance(self.note, str) else self.note(c),
        )


def register_table(rows: Iterable[Inequality]) -> None:
    """Register every row (in order) under its name."""
    for row in rows:
        register(row.name)(row)


def registered() -> list[MonitorSpec]:
    """Every registered monitor, in registration order (the definition modules imported)."""
    for mod in DEFINITION_MODULES:
        importlib.import_module(mod)
    return list(_REGISTRY.values())


def evaluate_all(ctx: MonitorContext) -> list[Any]:
    """Evaluate every registered monitor on ``ctx``; returns the traces in order."""
    out: list[Any] = []
    for spec in registered():
        res = spec.fn(ctx)
        if res is None:
            continue
        if isinstance(res, Sequence):
            out.extend(res)
        else:
            out.append(res)
    return out
