"""Records and verdicts of the certificate (every condition of Sec. IV-V): :class:`ConditionCheck`,
:class:`Quantity`, ``verdict_of`` (a margin enclosure -> holds / fails / inconclusive), the
text of a condition written once (``_Cond``, whose ``check`` builds the record) and the
conversion of arb balls to outward-rounded floats used by every condition.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from drmpc_verify.jsonio import jsonable_float

__all__ = [
    "VERDICTS",
    "PREC",
    "ConditionCheck",
    "Quantity",
    "verdict_of",
    "float_verdict",
    "worst_verdict",
]

VERDICTS = ("holds", "inconclusive", "fails")
PREC = 128


# --------------------------------------------------------------------------- records
def _jsonv(v: Any) -> Any:
    """A field of a record under the package's one JSON rule (:mod:`drmpc_verify.jsonio`).

    Numbers (not bools), also inside lists and tuples, through
    :func:`~drmpc_verify.jsonio.jsonable_float` (non-finite as strings); tuples as lists;
    the rest unchanged.
    """
    if isinstance(v, (list, tuple)):
        return [_jsonv(x) for x in v]
    if isinstance(v, (float, int, np.floating)) and not isinstance(v, bool):
        return jsonable_float(float(v))
    return v


@dataclass(frozen=True, slots=True, kw_only=True)
class ConditionCheck:
    """One condition of the paper evaluated on a design.

    ``margin >= 0`` (``> 0`` for strict conditions) means the condition holds;
    ``[margin_lower, margin_upper]`` is a guaranteed enclosure of the exact
    margin; ``normalized_margin = margin_lower / max(|lhs|, |rhs|)`` (pessimistic).

    ``method`` is ``"rigorous"`` (the margin is enclosed in ball arithmetic from the
    scenario's floats) or ``"float"`` (a floating-point check with tolerance
    ``float_tol``: its enclosure is ``[-inf, inf]``, ``margin`` is the float value, and its
    verdict is ``fails`` when the float margin is below ``-float_tol``, else
    ``inconclusive``: only rigorous margins yield ``holds``).  See :func:`float_verdict`.
    """

    id: str
    reference: str
    statement: str
    relation: str
    lhs: float
    rhs: float
    margin: float
    margin_lower: float
    margin_upper: float
    normalized_margin: float
    strict: bool
    verdict: str
    source: str
    depends_on: tuple[str, ...] = ()
    note: str = ""
    in_objective: bool = True
    method: str = "rigorous"
    float_tol: float | None = None

    @property
    def in_verdict(self) -> bool:
        """Whether the check enters the certificate's verdict: rigorous checks always; float
        checks only when they fail (an inconclusive float check, e.g. an AD consistency
        residual of the paper's equations, does not make the certificate inconclusive)."""
        return self.method == "rigorous" or self.verdict == "fails"

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the fields (non-finite numbers as strings)."""
        return {f.name: _jsonv(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, slots=True, kw_only=True)
class Quantity:
    """A computed number (or vector) with a guaranteed enclosure ``[lower, upper]`` where known."""

    name: str
    value: Any
    lower: Any
    upper: Any
    reference: str
    note: str = ""

    @classmethod
    def of_ball(cls, name: str, x: Any, reference: str, note: str = "") -> Quantity:
        """The quantity ``name`` enclosed by the arb ball ``x`` (value: its midpoint; lower,
        upper: its ends rounded outward), with its paper ``reference`` and ``note``."""
        lo, mid, hi = _bounds(x)
        return cls(name=name, value=mid, lower=lo, upper=hi, reference=reference, note=note)

    @classmethod
    def exact(cls, name: str, x: Any, reference: str, note: str = "") -> Quantity:
        """The quantity ``name`` known exactly: ``x`` (a float of the scenario, or a list of
        them) as value, lower and upper, with its paper ``reference`` and ``note``."""
        return cls(name=name, value=x, lower=x, upper=x, reference=reference, note=note)

    def to_dict(self) -> dict[str, Any]:
        """The quantity as a JSON-safe dictionary.

        Returns
        -------
        dict
            ``value``, ``lower``, ``upper`` (numbers or nested lists; non-finite as strings),
            ``reference`` and ``note``.
        """
        return {f.name: _jsonv(getattr(self, f.name)) for f in fields(self) if f.name != "name"}


def verdict_of(lo: float, hi: float, strict: bool) -> str:
    """Verdict from a margin enclosure ``[lo, hi]`` (NaN bounds give ``inconclusive``).

    Parameters
    ----------
    lo, hi : float
        Lower and upper bounds of the margin's ball-arithmetic enclosure (``rhs - lhs``).
    strict : bool
        Whether the relation is strict (``<``): then ``holds`` needs ``lo > 0`` and ``fails``
        ``hi <= 0``; otherwise (``<=``) ``holds`` needs ``lo >= 0`` and ``fails`` ``hi < 0``.

    Returns
    -------
    {"holds", "fails", "inconclusive"}
        ``inconclusive`` when the enclosure straddles the boundary.
    """
    if math.isnan(lo) or math.isnan(hi):
        return "inconclusive"
    if strict:
        if lo > 0:
            return "holds"
        if hi <= 0:
            return "fails"
    else:
        if lo >= 0:
            return "holds"
        if hi < 0:
            return "fails"
    return "inconclusive"


def float_verdict(margin: float, tol: float) -> str:
    """Verdict of a floating-point check: ``fails`` if ``margin < -tol``, else ``inconclusive``.

    A float check (``method = "float"``, e.g. an AD residual compared with ``tol``) cannot
    prove that a condition holds; it can only show a violation well beyond its tolerance.
    Near the tolerance (``|margin| <= tol``) and above it the verdict is ``inconclusive``.
    """
    if math.isnan(margin) or not margin < -tol:
        return "inconclusive"
    return "fails"


def worst_verdict(verdicts: Sequence[str]) -> str:
    """``fails`` if any fails, else ``inconclusive`` if any is, else ``holds``.

    Parameters
    ----------
    verdicts : sequence of str
        Verdicts of the conditions (an empty sequence gives ``holds``).

    Returns
    -------
    {"holds", "fails", "inconclusive"}
    """
    if any(v == "fails" for v in verdicts):
        return "fails"
    if any(v == "inconclusive" for v in verdicts):
        return "inconclusive"
    return "holds"


# --------------------------------------------------------------------------- arb helpers
def _flint():
    import flint

    return flint


def _bounds(x: Any) -> tuple[float, float, float]:
    """``(lower, mid, upper)`` floats, rounded outward, of an arb ball."""
    if not x.is_finite():
        return (-math.inf, math.nan, math.inf)
    lo = float(x.lower())
    hi = float(x.upper())
    mid = float(x.mid())
    if not x.is_exact() or _flint().arb(lo) != x:
        lo = math.nextafter(lo, -math.inf)
        hi = math.nextafter(hi, math.inf)
    return (lo, mid, hi)


def _ball(lo: float, hi: float):
    """arb ball containing the float interval ``[lo, hi]``."""
    arb = _flint().arb
    if lo == hi:
        return arb(lo)
    return arb(lo).union(arb(hi))


def _make_check(
    *,
    lhs: Any,
    rhs: Any,
    margin: Any,
    depends_on: Sequence[str] = (),
    note: str = "",
    float_tol: float | None = None,
    **text: Any,
) -> ConditionCheck:
    """Build a check from arb ``lhs``, ``rhs``, ``margin`` (floats accepted); ``text`` is the
    condition's ``id``, ``reference``, ``statement``, ``relation``, ``strict`` and ``source``
    (the fields of :class:`_Cond`, whose :meth:`_Cond.check` this is).

    With ``float_tol`` the check is a floating-point one (``method = "float"``): the margin
    is a float value, not an enclosure (``[-inf, inf]`` is recorded), and the verdict is
    :func:`float_verdict`.  Without it, float arguments are taken as exact numbers (only
    right for numbers that are exact, e.g. the scenario's own floats).
    """
    cond = _Cond(**text)
    return cond.check(lhs, rhs, margin, depends_on=depends_on, note=note, float_tol=float_tol)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Cond:
    """What one condition says, written once: its id, paper reference, statement, relation,
    strictness and source (see :class:`ConditionCheck`); :meth:`check` records its margin.

    ``id`` and ``statement`` may hold ``str.format`` fields (``{i}``), filled by :meth:`at`.
    """

    id: str
    reference: str
    statement: str
    relation: str
    strict: bool = False
    source: str = "paper"
    note: str = ""

    def at(self, **fmt: Any) -> _Cond:
        """The condition with the format fields of ``id`` and ``statement`` filled in."""
        return dataclasses.replace(
            self, id=self.id.format(**fmt), statement=self.statement.format(**fmt)
        )

    def check(
        self,
        lhs: Any,
        rhs: Any,
        margin: Any,
        *,
        depends_on: Sequence[str] = (),
        note: str | None = None,
        float_tol: float | None = None,
    ) -> ConditionCheck:
        """The record of this condition at arb (or exact float) ``lhs``, ``rhs``, ``margin``;
        ``note`` defaults to the condition's own (see :func:`_make_check`)."""

        def tb(x: Any) -> tuple[float, float, float]:
            if isinstance(x, (int, float)):
                x = float(x)
                return (x, x, x)
            return _bounds(x)

        _, lv, _ = tb(lhs)
        _, rv, _ = tb(rhs)
        mlo, mv, mhi = tb(margin)
        sides_finite = math.isfinite(lv) and math.isfinite(rv)
        scale = max(abs(lv), abs(rv)) if sides_finite else 0.0
        method, tol = "rigorous", None
        if float_tol is not None:  # a float value, not an enclosure
            method, tol = "float", float(float_tol)
            mlo, mhi = -math.inf, math.inf
            nm = mv / scale if scale > 0 else mv
            verdict = float_verdict(mv, float_tol)
        else:
            # pessimistic: the lower end of the margin's enclosure, relative to the sides' size
            nm = (
                (mlo / scale if scale > 0 else mlo)
                if sides_finite and math.isfinite(mlo)
                else math.nan
            )
            verdict = verdict_of(mlo, mhi, self.strict)
        return ConditionCheck(
            id=self.id,
            reference=self.reference,
            statement=self.statement,
            relation=self.relation,
            lhs=lv,
            rhs=rv,
            margin=mv,
            margin_lower=mlo,
            margin_upper=mhi,
            normalized_margin=nm,
            strict=self.strict,
            verdict=verdict,
            source=self.source,
            depends_on=tuple(depends_on),
            note=self.note if note is None else note,
            method=method,
            float_tol=tol,
        )
