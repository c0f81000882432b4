"""Right-hand sides of the bounds of Sec. V and the appendix: (34), (45), (47), (49); the
ISS bound of (15) and the transient bound of (22)/(32) are the observers' own
(:mod:`drmpc_verify.paper.observers`), re-exported here."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify._docstrings import fill_doc
from drmpc_verify.errors import OptionError
from drmpc_verify.paper.observers import dob14_iss_bound, dob19_transient_bound

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "Q_READINGS",
    "bound_34",
    "bound_45",
    "bound_47",
    "bound_49",
    "rate_sup_upper",
    "dob14_iss_bound",
    "dob19_transient_bound",
]

#: Readings of ``q`` in (44)-(49): ``"sqrt"`` -> ``q^2 = max(Q)`` (sound),
#: ``"max"`` -> ``q = max(Q)``.
Q_READINGS = ("sqrt", "max")


# --------------------------------------------------------------------------- bounds
@fill_doc
def bound_34(I_e: Any, a: float, delta: float) -> np.ndarray:
    """Right-hand side of (34): ``e^{a delta} int_{t_k}^{t_{k+1}} |e_dv|``.

    Parameters
    ----------
    I_e : float or array_like
        ``I_e = int_{t_k}^{t_{k+1}} |e_dv(tau)| dtau`` per step (m), the measured integral of the
        estimation error.
    a : float
        Forward-speed limit ``a`` of (2), the Lipschitz constant ``L_f`` of Lemma 2 (m/s).
    %(delta)s

    Returns
    -------
    ndarray
        The bound on ``||xi_f(t_{k+1}) - xi~*_f(t_{k+1}|t_k)||`` (m), elementwise.

    Notes
    -----
    Implements (34) (Gronwall with ``L_f = a``).
    """
    return math.exp(a * delta) * np.asarray(I_e, dtype=float)


def _q2(Q: Sequence[float], q_reading: str) -> float:
    if q_reading not in Q_READINGS:
        raise OptionError("q_reading", q_reading, list(Q_READINGS))
    qm = float(max(Q))
    return qm if q_reading == "sqrt" else qm * qm


@fill_doc
def bound_45(I_e: Any, *, a: float, T: float, delta: float, r: float, q2: float) -> np.ndarray:
    """Right-hand side of (45), the bound on ``Delta V_1`` (with ``q^2`` given explicitly).

    ``2 q^2 r/(sqrt(2) a) I_e (T^2/delta - T)^{1/2} (e^{2aT} - e^{2a delta})^{1/2}
    + q^2/(2a) I_e^2 (e^{2aT} - e^{2a delta})``.

    Parameters
    ----------
    %(I_e)s
    %(a)s
    %(T)s
    %(delta)s
    %(r)s
    q2 : float
        ``q^2``, the reading of the largest state weight (see :data:`Q_READINGS`).

    Returns
    -------
    ndarray
        The bound on ``Delta V_1``, elementwise in ``I_e``.

    Notes
    -----
    Implements (45).
    """
    I = np.asarray(I_e, dtype=float)
    E = math.exp(2 * a * T) - math.exp(2 * a * delta)
    return (
        2 * q2 * r / (math.sqrt(2.0) * a) * I * math.sqrt(T * T / delta - T) * math.sqrt(E)
        + q2 / (2 * a) * I * I * E
    )


@fill_doc
def bound_47(I_e: Any, *, a: float, T: float, eps: float, r: float) -> np.ndarray:
    """Right-hand side of (47), the bound on ``Delta V_2``: ``1/2 e^{aT} (eps + r) I_e``.

    Parameters
    ----------
    %(I_e)s
    %(a)s
    %(T)s
    eps : float
        Terminal-region radius ``eps`` of (28) (m).
    %(r)s

    Returns
    -------
    ndarray
        The bound on ``Delta V_2``, elementwise in ``I_e``.

    Notes
    -----
    Implements (47).
    """
    return 0.5 * math.exp(a * T) * (eps + r) * np.asarray(I_e, dtype=float)


@fill_doc
def bound_49(
    I_e: Any, stage_q: Any, *, a: float, T: float, delta: float, eps: float, r: float, q2: float
) -> np.ndarray:
    """Right-hand side of (49).

    Parameters
    ----------
    I_e : array_like
        ``int_{t_k}^{t_{k+1}} |e_dv|`` (measured).
    stage_q : array_like
        ``int_{t_k}^{t_{k+1}} ||p*(tau|t_k)||_Q^2``.
    q2 : float
        ``q^2`` (see :data:`Q_READINGS`).
    %(a)s
    T, delta : float
        Prediction horizon and sampling period (s).
    eps, r : float
        Terminal-region radius of (28) and state-constraint radius of (27)-(28) (m).

    Notes
    -----
    Implements (49) = (48) + (47) + (45):
    ``-stage_q + 1/2 e^{aT}(eps + r) I_e + 2 q^2 r/(sqrt(2) a) I_e (T^2/delta - T)^{1/2}
    (e^{2aT} - e^{2a delta})^{1/2} + q^2/(2a) I_e^2 (e^{2aT} - e^{2a delta})``.
    """
    return (
        -np.asarray(stage_q, dtype=float)
        + bound_47(I_e, a=a, T=T, eps=eps, r=r)
        + bound_45(I_e, a=a, T=T, delta=delta, r=r, q2=q2)
    )


def rate_sup_upper(sc: Scenario) -> float | None:
    """An upper bound on ``sup_t |d_v'(t)|`` from the scenario's disturbance class.

    ``harmonic``: ``sum |A_i c_i|``; ``bounded``: the declared ``rate_bound``;
    ``constant``: 0.

    Parameters
    ----------
    sc : Scenario
        The scenario whose disturbance model is read.

    Returns
    -------
    float or None
        The bound on ``sup|d_v'|`` (m/s^2) of Proposition 1, or ``None`` when the model gives
        none (a ``bounded`` model without ``rate_bound``).
    """
    d = sc.disturbance
    if d.model == "harmonic":
        return float(sum(abs(h.amplitude * h.frequency) for h in d.terms))
    if d.model == "constant":
        return 0.0
    return None if d.rate_bound is None else float(d.rate_bound)
