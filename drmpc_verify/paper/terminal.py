"""Lemma 1: terminal-gain intervals, terminal regions and the terminal controller (13);
and the constants ``lambda_r``, ``r``, ``Omega_f`` of Problem 1 under each reading.

Float functions here serve the OCP and the simulator; the certificate
recomputes every condition in rigorous interval arithmetic
(:mod:`drmpc_verify.certify.conditions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify._docstrings import fill_doc
from drmpc_verify.errors import OptionError
from drmpc_verify.jsonio import fields_dict

if TYPE_CHECKING:
    pass

__all__ = [
    "TIGHTENINGS",
    "LAMBDA_R_READINGS",
    "gain_interval",
    "lambda_r",
    "r_value",
    "terminal_control",
    "tightened_index",
    "Problem1Constants",
]

#: Readings of ambiguity B, the tightened input set (26).
TIGHTENINGS = ("shift", "symmetric")
#: Readings of ambiguity C, ``lambda_r`` inside ``r`` (Problem 1).
LAMBDA_R_READINGS = ("literal", "tightened")


def gain_interval(p: float, q: float) -> tuple[float, float] | None:
    """Open interval of Lemma 1 for ``k_i``: roots of ``p k^2 - k + q = 0``.

    Returns ``None`` when ``p q >= 1/4`` (no admissible gain).

    Parameters
    ----------
    p, q : float
        Input and state weights ``p_i``, ``q_i`` of the cost (10) (diagonal entries of ``P``,
        ``Q``).

    Returns
    -------
    (float, float) or None
        The interval's ends (1/s).

    Notes
    -----
    Implements the gain condition of Lemma 1,
    ``k in ((1 - sqrt(1 - 4pq)) / 2p, (1 + sqrt(1 - 4pq)) / 2p)``.  The lower
    root is computed as ``2q / (1 + sqrt(1 - 4pq))`` to avoid cancellation.
    """
    disc = 1.0 - 4.0 * p * q
    if not disc > 0:
        return None
    sq = math.sqrt(disc)
    return (2.0 * q / (1.0 + sq), (1.0 + sq) / (2.0 * p))


def lambda_r(a: float, vr: float, varrho: float, reading: str) -> float:
    """``lambda_r = sqrt(2) |vr| / a`` (``"literal"``) or ``/ (a - varrho)`` (``"tightened"``).

    Parameters
    ----------
    a : float
        Forward-speed limit ``a`` of the input set (2) (m/s).
    vr : float
        Reference forward speed ``v_r`` (m/s); Lemma 1 uses ``max|v_r|``.
    varrho : float
        Design bound ``varrho`` on the DOB estimation error (m/s), used by the tightened reading.
    reading : {"literal", "tightened"}
        Reading of ambiguity C (one of :data:`LAMBDA_R_READINGS`).

    Returns
    -------
    float
        ``lambda_r`` (dimensionless).

    Raises
    ------
    OptionError
        If ``reading`` is not one of :data:`LAMBDA_R_READINGS`.

    Notes
    -----
    Lemma 1 defines ``lambda_r`` with ``a``; ambiguity C asks whether Problem 1's
    ``r`` keeps it (literal) or applies Lemma 1 to the tightened set (``a - varrho``).
    """
    if reading not in LAMBDA_R_READINGS:
        raise OptionError("reading.lambda_r", reading, list(LAMBDA_R_READINGS))
    base = a if reading == "literal" else a - varrho
    return math.sqrt(2.0) * abs(vr) / base


@fill_doc
def r_value(a: float, vr: float, k1: float, k2: float, varrho: float, reading: str) -> float:
    """``r = (a - varrho)(1 - lambda_r) / sqrt(k1^2 + k2^2)`` of Problem 1 (with ``lambda_f = 1``).

    Parameters
    ----------
    %(a)s
    vr : float
        Reference forward speed ``v_r`` (m/s).
    k1, k2 : float
        Terminal-controller gains ``k~1``, ``k~2`` of (13) (1/s).
    varrho : float
        Design bound ``varrho`` on the DOB estimation error (m/s).
    reading : {"literal", "tightened"}
        Reading of ambiguity C for ``lambda_r`` (see :func:`lambda_r`).

    Returns
    -------
    float
        The state-constraint radius ``r`` (m) of (27)-(28).

    Notes
    -----
    Implements the definition of ``r`` below (28).
    """
    return (a - varrho) * (1.0 - lambda_r(a, vr, varrho, reading)) / math.hypot(k1, k2)


@fill_doc
def terminal_control(p_rf, theta_rf, k1: float, k2: float, vr: float, rho: float, xp: Any = None):
    """Terminal controller (13): ``v = k1 x + vr cos th``, ``w = (k2 y + vr sin th) / rho``.

    Under (13) the nominal error dynamics (8) become ``x' = w y - k1 x``,
    ``y' = -w x - k2 y`` (Lemma 4's proof).

    Parameters
    ----------
    %(p_rf_nominal)s
    %(theta_rf_nominal)s
    k1, k2 : float
        Terminal gains ``k~1``, ``k~2`` (1/s), in the intervals of Lemma 1.
    %(vr)s
    %(rho)s
    %(xp)s

    Returns
    -------
    u_f : (2,) ndarray or casadi.SX
        The terminal input ``u~_f = [v, omega]`` (m/s, rad/s).

    Notes
    -----
    Implements (13).
    """
    xp = np if xp is None else xp
    v = k1 * p_rf[0] + vr * xp.cos(theta_rf)
    w = (k2 * p_rf[1] + vr * xp.sin(theta_rf)) / rho
    if xp is np:
        return np.array([v, w])
    return xp.vertcat(v, w)


@fill_doc
def tightened_index(u, a: float, rho: float, varrho: float, tightening: str):
    """Index of the tightened input set (26); ``<= 1`` means ``u`` is in the set.

    ``"shift"``: ``U ⊖ {[varrho, 0]}`` read literally, ``|v + varrho|/a + |w|/b``;
    ``"symmetric"``: ``(|v| + varrho)/a + |w|/b``.

    Parameters
    ----------
    u : (2,) or (n, 2) array_like
        Input(s) ``[v, omega]`` (m/s, rad/s).
    %(a)s
    rho : float
        Half the wheel base (m); ``b = a / rho``.
    varrho : float
        Design bound ``varrho`` on the DOB estimation error (m/s), the tightening of (26).
    tightening : {"shift", "symmetric"}
        Reading of ambiguity B (one of :data:`TIGHTENINGS`).

    Returns
    -------
    float or (n,) ndarray
        The index, row by row.

    Raises
    ------
    OptionError
        If ``tightening`` is not one of :data:`TIGHTENINGS`.

    Notes
    -----
    Implements (26) under either reading of ambiguity B.
    """
    if tightening not in TIGHTENINGS:
        raise OptionError("reading.tightening", tightening, list(TIGHTENINGS))
    u = np.asarray(u, dtype=float)
    b = a / rho
    if tightening == "shift":
        return np.abs(u[..., 0] + varrho) / a + np.abs(u[..., 1]) / b
    return (np.abs(u[..., 0]) + varrho) / a + np.abs(u[..., 1]) / b


@dataclass(frozen=True, slots=True, kw_only=True)
class Problem1Constants:
    """The numbers Problem 1 needs: ``varrho``, ``eps``, ``r``, ``lambda_r`` and the reading.

    ``varrho_source`` / ``eps_source`` say whether a value came from the
    scenario, an argument or the certificate's witness.
    """

    varrho: float
    eps: float
    r: float
    lambda_r: float
    tightening: str
    lambda_r_reading: str
    varrho_source: str
    eps_source: str

    def to_dict(self) -> dict[str, Any]:
        """The constants as a JSON-safe dictionary (one key per field).

        Returns
        -------
        dict
            ``varrho``, ``eps``, ``r``, ``lambda_r`` (floats), the two readings and the two sources
            (strings).
        """
        return fields_dict(self)
