"""The condition table: every condition of Sec. IV-V that depends on ``varrho`` or ``eps``
(Lemma 1 (11) and the speed bound, Lemma 2 as used in (34), (28), Lemma 3 (1)-(2), Lemma 4,
Theorem 1 (1)-(2), the estimation-error hypothesis of Lemma 3, Remark 2) defined once: each
formula ``fn(cx, varrho, eps) -> (lhs, rhs, margin)`` is registered with its text (id,
reference, statement, relation, strictness, source) by the ``_condition`` decorator, in the
certificate's order; :data:`FORMULAS` and the context's specs are derived from that registry.

Each formula is written once and evaluated on two kinds of context: the certificate's arb
context (:class:`~drmpc_verify.certify.context._Ctx`, balls) and the design search's float
context (:class:`FloatCtx`, the model's upper bounds).  The formulas reach arithmetic that
differs between the two only through ``cx.ops`` (:data:`ARB_OPS`, :data:`FLOAT_OPS`);
:data:`FORMULAS` maps each id to its formula and strictness.

Under ``reading.compensation == "held"`` the table adds the repaired conditions
``lemma3.1_held`` and ``lemma3.2_held`` (``source: repaired``), derived in
``docs/derivations/held-compensation.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.certify.records import ConditionCheck, _Cond, _flint

if TYPE_CHECKING:
    from drmpc_verify.certify.context import _Ctx  # the context imports the ops from here


# --------------------------------------------------------------------------- arithmetic
class _ArbOps:
    """Ball arithmetic (python-flint ``arb``) for the formulas."""

    @staticmethod
    def c(x: float) -> Any:
        return _flint().arb(x)

    @staticmethod
    def sqrt(x: Any) -> Any:
        return (x if hasattr(x, "sqrt") else _flint().arb(x)).sqrt()

    @staticmethod
    def exp(x: Any) -> Any:
        return x.exp()

    @staticmethod
    def log(x: Any) -> Any:
        return x.log()

    @staticmethod
    def log_pos(x: Any) -> Any:
        """``log x`` where ``x`` is certainly positive, else NaN (no verdict)."""
        return x.log() if x > 0 else _flint().arb("nan")

    @staticmethod
    def nan() -> Any:
        return _flint().arb("nan")

    @staticmethod
    def hull0(ub: Any) -> Any:
        """The interval ``[0, ub]`` (a quantity only known to lie between 0 and ``ub``)."""
        return _flint().arb(0).union(ub)

    @staticmethod
    def hull(x: Any, y: Any) -> Any:
        return x.union(y)


class _FloatOps:
    """Float arithmetic for the design search's model (margins at their pessimistic end)."""

    @staticmethod
    def c(x: float) -> float:
        return float(x)

    sqrt = staticmethod(math.sqrt)
    exp = staticmethod(math.exp)

    @staticmethod
    def log(x: float) -> float:  # one argument, as the overrides (math.log takes a base too)
        return math.log(x)

    @staticmethod
    def log_pos(x: float) -> float:
        return math.log(x) if x > 0 else math.nan

    @staticmethod
    def nan() -> float:
        return math.nan

    @staticmethod
    def hull0(ub: float) -> float:
        # only ever subtracted: the pessimistic end of ``x - [0, ub]`` is ``x - ub``
        return float(ub)

    @staticmethod
    def hull(x: float, y: float) -> float:
        # used for upper bounds (radii): the larger
        return max(float(x), float(y))


class _NumpyOps(_FloatOps):
    """Float arithmetic on arrays (grids of ``(varrho, eps)`` for the design maps)."""

    @staticmethod
    def sqrt(x: Any) -> Any:
        return np.sqrt(x)

    @staticmethod
    def exp(x: Any) -> Any:
        return np.exp(x)

    @staticmethod
    def log(x: Any) -> Any:
        return np.log(x)

    @staticmethod
    def log_pos(x: Any) -> Any:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(x > 0, np.log(np.where(x > 0, x, 1.0)), np.nan)

    @staticmethod
    def hull(x: Any, y: Any) -> Any:
        return np.maximum(x, y)


ARB_OPS = _ArbOps()
FLOAT_OPS = _FloatOps()
NUMPY_OPS = _NumpyOps()


@dataclass(slots=True, kw_only=True)
class FloatCtx:
    """The float counterpart of the certificate's context, for the design search's model.

    Holds the same names the formulas read (upper bounds where the certificate has balls).
    """

    reading: Any
    a: float
    vr: float
    T: float
    delta: float
    K: float
    kmin: float
    eta_used: float | None = None
    peak: float | None = None
    edv_sup: float | None = None
    dhat_sup: float | None = None
    D: float | None = None
    ops: Any = FLOAT_OPS


# --------------------------------------------------------------------------- varrho/eps conditions
@dataclass(frozen=True, slots=True, kw_only=True)
class _Spec(_Cond):
    """A condition of the table: its text (:class:`~drmpc_verify.certify.records._Cond`),
    whether it depends on ``eps``, and its formula ``fn(cx, varrho, eps) -> (lhs, rhs, margin)``."""

    uses_eps: bool = False
    fn: Callable[[Any, Any, Any], tuple[Any, Any, Any]]


_Text = str | Callable[[Any], str]


@dataclass(frozen=True, slots=True)
class _Entry:
    """A row of the table: the spec, its text where it depends on the context, and when the
    condition applies (``None``: always)."""

    spec: _Spec
    statement: _Text
    note: _Text
    when: Callable[[Any], bool] | None


#: The table, in the order of the certificate's conditions (filled by :func:`_condition`).
_TABLE: list[_Entry] = []


def _condition(
    id: str,
    reference: str,
    statement: _Text,
    relation: str,
    *,
    strict: bool = False,
    source: str = "paper",
    uses_eps: bool = False,
    note: _Text = "",
    when: Callable[[Any], bool] | None = None,
) -> Callable[[Callable[..., tuple[Any, Any, Any]]], Callable[..., tuple[Any, Any, Any]]]:
    """Register the decorated formula as the condition ``id`` (``statement`` and ``note`` may
    be functions of the context, ``when`` a predicate on it)."""

    def register(fn: Callable[..., tuple[Any, Any, Any]]) -> Callable[..., tuple[Any, Any, Any]]:
        spec = _Spec(
            id=id,
            reference=reference,
            statement=_text(statement, None),
            relation=relation,
            strict=strict,
            source=source,
            uses_eps=uses_eps,
            fn=fn,
        )
        _TABLE.append(_Entry(spec, statement, note, when))
        return fn

    return register


def _text(t: _Text, cx: Any) -> str:
    return t if isinstance(t, str) else ("" if cx is None else t(cx))


def _lam_r(cx: _Ctx, rho_: Any):
    base = cx.a if cx.reading.lambda_r == "literal" else cx.a - rho_
    return cx.ops.sqrt(2) * cx.vr / base


def _r(cx: _Ctx, rho_: Any):
    return (cx.a - rho_) * (1 - _lam_r(cx, rho_)) / cx.K


def lemma31_bound(cx: Any, v: Any, e: Any) -> Any:
    """``e^{-aT} (r - eps) / delta``: Lemma 3 (1)'s bound on ``varrho``, (35)-(36), at
    ``varrho = v``, ``eps = e`` in the context's arithmetic ``cx.ops``."""
    return cx.ops.exp(-(cx.a * cx.T)) * (_r(cx, v) - e) / cx.delta


# the readings and observers the table's texts and conditions depend on
def _literal(cx: Any) -> bool:
    return cx.reading.lambda_r == "literal"


def _shift(cx: Any) -> bool:
    return cx.reading.tightening == "shift"


def _held(cx: Any) -> bool:
    return cx.reading.compensation == "held"


def _dob14(cx: Any) -> bool:
    return "theorem1.1" in cx.obs.type.conditions


@_condition(
    "lemma1.vr",
    "Lemma 1",
    lambda cx: (
        "|vr| < a lambda_f / sqrt(2), lambda_f = 1"
        + (" (a as printed)" if _literal(cx) else " with a - varrho (tightened)")
    ),
    "|vr| < a_eff/sqrt(2)",
    strict=True,
)
def _spec_vr(cx, v, e):
    a_eff = cx.a if cx.reading.lambda_r == "literal" else cx.a - v
    rhs = a_eff / cx.ops.sqrt(2)
    return cx.vr, rhs, rhs - cx.vr


@_condition(
    "lemma1.eq11",
    "Lemma 1, (11), (26), (31)",
    "the terminal controller (13) keeps its inputs in the tightened set (26) on Omega_r, "
    "as the candidate (31) needs: sup_{||p|| <= r} index = (||k|| r + sqrt(2)|vr| + "
    "varrho)/a <= 1 (closed form, simplified exactly)",
    "sup index <= 1",
    source="proof",
    note=lambda cx: (
        "under the literal reading the sup exceeds 1 by varrho sqrt(2)|vr|/a^2 for every varrho > 0"
        if _literal(cx)
        else ""
    ),
)
def _spec_eq11(cx, v, e):
    # sup over the closed ball Omega_r of the tightened-set index of (13):
    # (||k|| r + sqrt(2)|vr| + varrho)/a, which simplifies exactly to
    # literal:   1 + varrho sqrt(2)|vr| / a^2 ;   tightened: 1.
    one = cx.ops.c(1)
    if cx.reading.lambda_r == "literal":
        lhs = 1 + v * cx.ops.sqrt(2) * cx.vr / (cx.a * cx.a)
    else:
        lhs = one
    return lhs, one, 1 - lhs


@_condition(
    "lemma2.lipschitz",
    "Lemma 2, (34)",
    "the Lipschitz constant L_f = a used in (34) holds for inputs in the tightened set "
    "(26): sup sqrt(v^2 + rho^2 w^2) <= a",
    "sup ||dB1u/dtheta|| <= a",
    source="proof",
)
def _spec_lip(cx, v, e):
    # sup over the tightened input set of ||d/dtheta (B1 u)|| = sqrt(v^2 + rho^2 w^2):
    # symmetric: a - varrho ; shift: a + varrho (at w = 0, v = -a - varrho).
    lhs = cx.a - v if cx.reading.tightening == "symmetric" else cx.a + v
    return lhs, cx.a, cx.a - lhs


@_condition(
    "eps_lt_r",
    "Problem 1, (28)",
    "eps < r = (a - varrho)(1 - lambda_r)/||k||",
    "eps < r",
    strict=True,
    uses_eps=True,
)
def _spec_eps_lt_r(cx, v, e):
    r = _r(cx, v)
    return e, r, r - e


@_condition(
    "lemma3.1",
    "Lemma 3 (1), (35)-(36)",
    "varrho <= e^{-aT} (r - eps) / delta",
    "varrho <= rhs",
    uses_eps=True,
)
def _spec_l31(cx, v, e):
    rhs = lemma31_bound(cx, v, e)
    return v, rhs, rhs - v


@_condition(
    "lemma3.2", "Lemma 3 (2), (37)-(40)", "eps >= r (T - delta) / T", "eps >= rhs", uses_eps=True
)
def _spec_l32(cx, v, e):
    r = _r(cx, v)
    rhs = r * (cx.T - cx.delta) / cx.T
    return e, rhs, e - rhs


@_condition(
    "lemma4",
    "Lemma 4, (41)",
    "k delta >= ln(r / eps), k = min(k1, k2)",
    "ln(r/eps) <= k delta",
    uses_eps=True,
)
def _spec_l4(cx, v, e):
    r = _r(cx, v)
    rhs = cx.kmin * cx.delta
    lhs = cx.ops.log_pos(r / e)  # NaN (no verdict) unless r / eps > 0
    return lhs, rhs, rhs - lhs


def _held_offset(cx, v):
    """``delta sup|d_v'| / 2``: the held mismatch per unit time beyond ``|e_dv(t_k)|``.

    Step 2 of ``docs/derivations/held-compensation.md``: ``int_{t_k}^{t_{k+1}} |d_v(tau) -
    dhat_v(t_k)| dtau <= delta |e_dv(t_k)| + delta^2/2 sup|d_v'|``.
    """
    if cx.D is None:
        return None
    return cx.delta * cx.D / 2


def _held_sides(cx, v, rhs):
    """``(varrho + delta sup|d_v'|/2, rhs, margin)`` of a repaired Lemma 3 condition (the held
    mismatch in place of ``varrho delta``); NaN (no verdict) when ``sup|d_v'|`` is unknown."""
    h = _held_offset(cx, v)
    if h is None:
        return cx.ops.nan(), rhs, cx.ops.nan()
    lhs = v + h
    return lhs, rhs, rhs - lhs


@_condition(
    "lemma3.1_held",
    "Lemma 3 (1), (34)-(36) under held compensation (30)",
    "repaired Lemma 3 (1): the held mismatch int |d_v - dhat_v(t_k)| <= delta varrho "
    "+ delta^2 sup|d_v'|/2 replaces varrho delta in (35): varrho + delta sup|d_v'|/2 "
    "<= e^{-aT} (r - eps) / delta",
    "varrho + delta D/2 <= rhs",
    source="repaired",
    uses_eps=True,
    note="docs/derivations/held-compensation.md, steps 1-5",
    when=_held,
)
def _spec_l31_held(cx, v, e):
    # (34)-(36) with the held mismatch I_held <= delta (varrho + delta D/2) in place of
    # varrho delta: e^{aT} I_held <= r - eps  <=>  varrho + delta D/2 <= e^{-aT}(r - eps)/delta
    return _held_sides(cx, v, lemma31_bound(cx, v, e))


@_condition(
    "lemma3.2_held",
    "Lemma 3 (2), (37)-(40) under held compensation (30)",
    "repaired (37)-(40): the tail of the candidate keeps (27) when e^{aT} (delta "
    "varrho + delta^2 sup|d_v'|/2) <= r delta/(T - delta), i.e. varrho + delta "
    "sup|d_v'|/2 <= e^{-aT} r/(T - delta)",
    "varrho + delta D/2 <= rhs",
    source="repaired",
    note="docs/derivations/held-compensation.md, steps 6-8",
    when=_held,
)
def _spec_l32_held(cx, v, e):
    # (37)-(40) with the held mismatch: the tail deviation e^{aT} I_held must fit in
    # r T/(s - delta) - r T/s >= r delta/(T - delta) (s = tau - t_k in (delta, T]):
    # varrho + delta D/2 <= e^{-aT} r / (T - delta)
    if not (cx.T > cx.delta):  # N = 1: the candidate has no tail, (37)-(40) are vacuous
        return v, v, cx.ops.c(0)
    r = _r(cx, v)
    return _held_sides(cx, v, cx.ops.exp(-(cx.a * cx.T)) * r / (cx.T - cx.delta))


@_condition(
    "theorem1.1",
    "Theorem 1 (1)",
    lambda cx: "eta <= varrho (eta: " + cx.eta_used_source + ")",
    "eta <= varrho",
    when=_dob14,  # DOB (14): eta <= varrho
)
def _spec_thm11(cx, v, e):
    return cx.eta_used, v, v - cx.eta_used


@_condition(
    "theorem1.2",
    "Theorem 1 (2)",
    lambda cx: "eta <= varrho / sup_t ||e^{(W-LC)t}|| (eta: " + cx.eta_used_source + ")",
    "eta * peak <= varrho",
    when=lambda cx: not _dob14(cx) and cx.peak is not None,
)
def _spec_thm12(cx, v, e):
    lhs = cx.eta_used * cx.peak
    return lhs, v, v - lhs


@_condition(
    "observer.error_within_varrho",
    "Lemma 3 (1), (15), (22), (32)",
    lambda cx: (
        "the hypothesis of Lemma 3: sup_t |e_dv(t)| <= varrho, with sup_t |e_dv| "
        "bounded by " + cx.edv_note
    ),
    "sup|e_dv| <= varrho",
    source="proof",
    when=lambda cx: cx.edv_sup is not None,
)
def _spec_edv(cx, v, e):
    return cx.edv_sup, v, v - cx.edv_sup


@_condition(
    "remark2",
    "Remark 2, (26), (30)",
    lambda cx: (
        "the applied input u* - [dhat_v, 0] is in U for every u* in the tightened set: "
        + (
            "needs dhat_v = -varrho (shift reading)"
            if _shift(cx)
            else "sufficient: sup|dhat_v| <= varrho"
        )
    ),
    "sup|dhat_v| <= varrho",
    source="claim",
    when=lambda cx: cx.dhat_sup is not None or _shift(cx),
)
def _spec_remark2(cx, v, e):
    if cx.reading.tightening == "shift":
        # {u* - [dhat, 0] : u* in U - [varrho, 0]} = U - [varrho + dhat, 0] is inside U only if
        # dhat = -varrho; at t0, dhat(t0) = 0 (Algorithm 1), so the guarantee fails for varrho > 0.
        return v, cx.ops.c(0), -v
    # symmetric: |v* - dhat|/a + |w|/b <= 1 - (varrho - |dhat|)/a, so |dhat| <= varrho suffices.
    # sup|dhat| is only known to lie in [0, ub]: lhs reports ub, the margin enclosure is
    # [varrho - ub, varrho] (holds if varrho >= ub, inconclusive otherwise).
    ub = cx.dhat_sup
    return ub, v, v - cx.ops.hull0(ub)


#: id -> (formula, strict): the one definition of each varrho/eps-dependent condition.
FORMULAS: dict[str, tuple[Callable[[Any, Any, Any], tuple[Any, Any, Any]], bool]] = {
    e.spec.id: (e.spec.fn, e.spec.strict) for e in _TABLE
}


def _specs(cx: _Ctx) -> list[_Spec]:
    """The conditions of the table that apply to the context, their texts filled in."""
    return [
        dataclasses.replace(e.spec, statement=_text(e.statement, cx), note=_text(e.note, cx))
        for e in _TABLE
        if e.when is None or e.when(cx)
    ]


def float_margins(fcx: FloatCtx, ids: Any, v: float, e: float) -> dict[str, tuple[float, bool]]:
    """The table's formulas in floats: id -> (normalized margin, holds) for the ``ids`` given.

    The normalized margin is ``margin / max(|lhs|, |rhs|)`` (``margin`` when both are 0), as
    the certificate computes it from the lower end of the margin's enclosure.
    """
    out: dict[str, tuple[float, bool]] = {}
    for cid in ids:
        fn, strict = FORMULAS[cid]
        lhs, rhs, m = (float(x) for x in fn(fcx, v, e))
        if not (math.isfinite(lhs) and math.isfinite(rhs) and math.isfinite(m)):
            out[cid] = (math.nan, False)
            continue
        scale = max(abs(lhs), abs(rhs))
        out[cid] = (m / scale if scale > 0 else m, (m > 0) if strict else (m >= 0))
    return out


def grid_margins(fcx: FloatCtx, ids: Any, V: Any, E: Any) -> dict[str, Any]:
    """The table's margins (``>= 0``, or ``> 0`` for strict ids, means holds) on arrays of
    ``(varrho, eps)``, for the design maps; ``fcx.ops`` must be :data:`NUMPY_OPS`."""
    out = {}
    for cid in ids:
        fn, _strict = FORMULAS[cid]
        _, _, m = fn(fcx, V, E)
        out[cid] = np.broadcast_to(np.asarray(m, dtype=float), np.shape(V))
    return out


def _norm_margin(cx: _Ctx, s: _Spec, v: Any, e: Any) -> float:
    """Normalized margin (midpoint) of one spec, without building the record (fast path)."""
    lhs, rhs, m = s.fn(cx, v, e)
    if not (m.is_finite() and lhs.is_finite() and rhs.is_finite()):
        return math.nan
    mv = float(m.lower())
    scale = max(abs(float(lhs.mid())), abs(float(rhs.mid())))
    return mv / scale if scale > 0 else mv


def _in_objective(cx: _Ctx, s: _Spec) -> bool:
    """False for conditions whose margin is zero by construction (they cannot be improved)."""
    if s.id == "lemma1.eq11" and cx.reading.lambda_r == "tightened":
        return False
    return True


def _eval_spec(cx: _Ctx, s: _Spec, v: Any, e: Any) -> ConditionCheck:
    lhs, rhs, m = s.fn(cx, v, e)
    dep = ("varrho", "eps") if s.uses_eps else ("varrho",)
    c = s.check(lhs, rhs, m, depends_on=dep)
    if not _in_objective(cx, s):
        c = dataclasses.replace(c, in_objective=False)
    return c


def _varrho_dependent(cx: _Ctx, s: _Spec) -> bool:
    if s.id in ("lemma1.vr",):
        return cx.reading.lambda_r == "tightened"
    if s.id == "lemma1.eq11":
        return cx.reading.lambda_r == "literal"
    return True
