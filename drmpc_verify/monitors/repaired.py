"""Monitors of the repaired conditions (kind ``repaired``): held compensation (30).

Under ``reading.compensation == "held"`` (Algorithm 1, step 4) the certificate adds the
repaired conditions of ``docs/derivations/held-compensation.md``; each is checked here on a
run with the measured terms in place of their a priori bounds:

``held.mismatch``
    Step 2: the measured held mismatch ``I_held = int |d_v - dhat_v(t_k)|`` (the monitors'
    quadrature ``I_zoh``) is at most ``delta |e_dv(t_k)| + delta^2/2 sup|d_v'|``.
``lemma3.1_held``
    (34)-(36) repaired: ``e^{aT} I_held <= r - eps``.
``lemma3.2_held``
    (37)-(40) repaired: ``e^{aT} I_held <= r delta / (T - delta)``.
``theorem2.held_eq49``
    (49) repaired with the a priori bound of step 2 at the measured ``|e_dv(t_k)|``:
    ``V(t_{k+1}) - V(t_k) <= -int ||p*||_Q^2 + sigma(delta |e_dv(t_k)| + delta^2/2 sup|d_v'|)``.
``theorem2.held_decrease``
    Theorem 2 under held: ``V(t_{k+1}) <= V(t_k)`` at every step with
    ``||p_rf(t_k)|| > rho*_k = alpha^{-1}(sigma_k)`` (:func:`drmpc_verify.certify.held.radius`);
    not evaluated (``NaN``) at the other steps.

Every one returns ``None`` (does not apply) for a run under another compensation.

Under ``"predictive"`` (DOB (19), derivation step 13) the plant's residual is
``C e^{W(tau - t_k)} e_d(t_k)``, bounded like ``e_dv``; the proof steps are checked with the
simulator's recorded residual integral ``I_pred = int |d_v - c|`` (``int_abs_residual_dv``):

``predictive.mismatch``
    ``I_pred <= delta varrho`` (the hypothesis of Lemma 3 for the residual).
``predictive.eq34``, ``predictive.eq35``
    (34), (35) with ``I_pred`` in place of ``int |e_dv|``.
``predictive.eq49``
    (49) with ``I_pred``.
Tolerances: the value monitors use the tolerance of ``value.eq49``; the mismatch monitors the
observer tolerances (RK4 on ``e_dv``, quadrature of ``I_held``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from drmpc_verify.monitors.bounds import bound_49, rate_sup_upper
from drmpc_verify.monitors.definitions import eaT
from drmpc_verify.monitors.registry import Inequality, Sides, register, register_table

if TYPE_CHECKING:
    from drmpc_verify.monitors.context import MonitorContext
    from drmpc_verify.monitors.records import MonitorTrace

__all__: list[str] = []

_REF = "docs/derivations/held-compensation.md"


def _held(c: MonitorContext) -> bool:
    return c.sc.reading.compensation == "held"


def _apriori(c: MonitorContext) -> np.ndarray | None:
    """``delta |e_dv(t_k)| + delta^2/2 sup|d_v'|`` per step (step 2) under held (30), or None
    (another compensation, or no rate bound)."""
    D = rate_sup_upper(c.sc) if _held(c) else None
    if D is None:
        return None
    d = c.sc.horizon.delta
    return d * np.abs(np.asarray(c.run.e_dv[: c.K], dtype=float)) + 0.5 * d * d * D


def _sigma(c: MonitorContext, I: np.ndarray) -> np.ndarray:
    """``sigma(I)`` of (49): its right-hand side without the stage cost."""
    h = c.sc.horizon
    kw = {"a": c.sc.robot.a, "T": h.T, "delta": h.delta, "eps": c.eps, "r": c.r, "q2": c.q2}
    return bound_49(I, np.zeros_like(I), **kw)


def _pred(c: MonitorContext) -> np.ndarray | None:
    """``I_pred = int |d_v - c|`` per step under predictive (30), else None."""
    if c.sc.reading.compensation != "predictive" or c.run.I_res is None:
        return None
    return np.asarray(c.run.I_res[: c.K], dtype=float)


def _mismatch_sides(c: MonitorContext) -> Sides | None:
    ib = _apriori(c)
    if ib is None:
        return None
    return c.q["I_zoh"], ib, c.tol.edv_atol * c.sc.horizon.delta + c.tol.edv_rtol * ib


def _eq49_held_sides(c: MonitorContext) -> Sides | None:
    ib = _apriori(c)
    if ib is None:
        return None
    return c.q["dV"], -c.q["stage_q0"] + _sigma(c, ib), c.q["tol49"]


def _pred_mismatch_sides(c: MonitorContext) -> Sides | None:
    ip = _pred(c)
    if ip is None:
        return None
    d = c.sc.horizon.delta
    return ip, d * c.varrho, c.tol.edv_atol * d + c.tol.edv_rtol * d * c.varrho


def _if_held(sides: Callable[[MonitorContext], Sides]) -> Callable[[MonitorContext], Sides | None]:
    """``sides`` on a run under held (30), None on the others."""
    return lambda c: sides(c) if _held(c) else None


def _if_pred(
    sides: Callable[[MonitorContext, np.ndarray], Sides],
) -> Callable[[MonitorContext], Sides | None]:
    """``sides(c, I_pred)`` on a run under predictive (30), None on the others."""

    def fn(c: MonitorContext) -> Sides | None:
        ip = _pred(c)
        return None if ip is None else sides(c, ip)

    return fn


_MEASURED = " with the measured mismatch)"

register_table(
    [
        Inequality(
            "held.mismatch",
            "(34) under held (30), " + _REF + " step 2",
            "repaired",
            "int |d_v - dhat_v(t_k)| over [t_k, t_{k+1}] <= delta |e_dv(t_k)| + "
            "delta^2/2 sup|d_v'|",
            "now",
            _mismatch_sides,
        ),
        Inequality(
            "lemma3.1_held",
            "Lemma 3 (1), (34)-(36) under held (30)",
            "repaired",
            "e^{aT} int |d_v - dhat_v(t_k)| <= r - eps (the certified lemma3.1_held" + _MEASURED,
            "next",
            _if_held(lambda c: (eaT(c) * c.q["I_zoh"], c.r - c.eps, c.tol.state_atol)),
        ),
        Inequality(
            "lemma3.2_held",
            "Lemma 3 (2), (37)-(40) under held (30)",
            "repaired",
            "e^{aT} int |d_v - dhat_v(t_k)| <= r delta/(T - delta) (the certified "
            "lemma3.2_held" + _MEASURED,
            "next",
            _if_held(
                lambda c: (
                    eaT(c) * c.q["I_zoh"],
                    c.r * c.sc.horizon.delta / (c.sc.horizon.T - c.sc.horizon.delta),
                    c.tol.state_atol,
                )
            ),
        ),
        Inequality(
            "theorem2.held_eq49",
            "(49) under held (30), " + _REF + " steps 9-11",
            "repaired",
            "V(t_{k+1}) - V(t_k) <= -int ||p*||_Q^2 + sigma(delta |e_dv(t_k)| + "
            "delta^2/2 sup|d_v'|)",
            "next",
            _eq49_held_sides,
        ),
    ]
)


@register("theorem2.held_decrease")
def _decrease(c: MonitorContext) -> MonitorTrace | None:
    ib = _apriori(c)
    if ib is None:
        return None
    from drmpc_verify.certify.held import radius
    from drmpc_verify.certify.table import FLOAT_OPS
    from drmpc_verify.monitors.nominal import _err, _ref

    sc = c.sc
    fcx = SimpleNamespace(
        sc=sc,
        ops=FLOAT_OPS,
        a=sc.robot.a,
        T=sc.horizon.T,
        delta=sc.horizon.delta,
        vr=abs(sc.reference.vr),
        reading=sc.reading,
    )
    sig = _sigma(c, ib)
    rho = np.array([float(radius(fcx, c.varrho, float(s_))) for s_ in sig])
    p = np.linalg.norm(_err(c.run.xi[: c.K], _ref(sc, c.t))[0], axis=1)
    lhs = np.where(p > rho, c.q["dV"], np.nan)
    return c.trace(
        "theorem2.held_decrease",
        reference="Theorem 2 under held (30), " + _REF + " step 12",
        kind="repaired",
        statement="V(t_{k+1}) <= V(t_k) whenever ||p_rf(t_k)|| > rho*_k = alpha^{-1}(sigma_k) "
        "(ultimate bound: ISS w.r.t. d_v')",
        at="next",
        lhs=lhs,
        rhs=0.0,
        tol=c.q["tol49"],
        note="evaluated only at the steps outside the radius",
    )


register_table(
    [
        Inequality(
            "predictive.mismatch",
            "(34) under predictive (30), " + _REF + " step 13",
            "repaired",
            "int |d_v - C e^{W(tau - t_k)} dhat(t_k)| over [t_k, t_{k+1}] <= delta varrho",
            "now",
            _pred_mismatch_sides,
        ),
        Inequality(
            "predictive.eq34",
            "Lemma 3, (34) under predictive (30)",
            "repaired",
            "||xi_f(t_{k+1}) - xi*_f(t_{k+1}|t_k)|| <= e^{a delta} int |d_v - c| "
            "(c the predictive compensation)",
            "next",
            _if_pred(
                lambda c, ip: (
                    c.q["gap34"],
                    math.exp(c.sc.robot.a * c.sc.horizon.delta) * ip,
                    c.tol.state_atol,
                )
            ),
        ),
        Inequality(
            "predictive.eq35",
            "Lemma 3, (35) under predictive (30)",
            "repaired",
            "||p(t_k+T|t_{k+1})|| <= ||p*(t_k+T|t_k)|| + e^{aT} int |d_v - c|",
            "next",
            _if_pred(lambda c, ip: (c.q["p_kT"], c.q["p_end_opt"] + eaT(c) * ip, c.tol.state_atol)),
        ),
        Inequality(
            "predictive.eq49",
            "Theorem 2, (49) under predictive (30)",
            "repaired",
            "V(t_{k+1}) - V(t_k) <= rhs of (49) with int |d_v - c| in place of int |e_dv|",
            "next",
            _if_pred(lambda c, ip: (c.q["dV"], -c.q["stage_q0"] + _sigma(c, ip), c.q["tol49"])),
        ),
    ]
)
