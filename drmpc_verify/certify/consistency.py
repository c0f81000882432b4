"""Equation-consistency checks of Sec. III-IV: (6) from (4)-(5) along (1), (3) (ambiguity A);
(15) from (14), (16); (20) and (22) from (19), (21); the matched disturbance of (3), (30).

Each check differentiates the paper's formulas at random points and compares the result with
the equation the paper prints.  The derivatives are taken by complex-step differentiation in
NumPy: for a function ``f`` analytic near the real point ``x`` (all of these are polynomials in
the states and ``cos``/``sin`` of the heading),

    ``f'(x) v = Im f(x + i h v) / h + O(h^2 |f'''|)``,

with no subtraction, so at ``h = 1e-30`` the truncation term is far below rounding and the
result is the derivative to rounding -- the same numbers forward-mode AD gives, without CasADi
(which is not a core dependency: the ``sim`` extra brings it).  These are floating-point checks
(``method = "float"``, tolerance ``float_tol``): they can only fail or be inconclusive, never
hold.  Public entry point: :func:`consistency_checks`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from drmpc_verify.certify.records import ConditionCheck, _make_check
from drmpc_verify.paper.kinematics import B1, B2, follower_rhs, reference_rhs, rotation
from drmpc_verify.paper.observers import design_observer, exosystem_W
from drmpc_verify.paper.observers.dob14 import q1
from drmpc_verify.paper.observers.dob19 import q2

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = ["consistency_checks", "complex_step", "complex_step_jacobian"]

#: Absolute tolerance of the residuals at unit scale (scaled by the gains where stated).
TOL = 1e-12
#: The complex step: small enough that ``h^2`` terms vanish below rounding.
STEP = 1e-30


def consistency_checks(sc: Scenario) -> list[ConditionCheck]:
    """The four ``consistency.*`` checks of a scenario, in certificate order.

    Parameters
    ----------
    sc : Scenario
        The design; its robot radius ``rho`` and observer gains enter.

    Returns
    -------
    list of ConditionCheck
        ``consistency.eq6``, ``consistency.eq15``, ``consistency.eq20``,
        ``consistency.matched`` (floating-point checks: ``fails`` or ``inconclusive``).

    Notes
    -----
    Implements the derivations of (6), (15), (20), (22) and the matching of (3) by
    differentiation at random points (seeded: the same points every run).
    """
    rng = np.random.default_rng(6)
    pts = [rng.uniform(-1, 1, 12) for _ in range(40)]
    return [
        _check_eq6(sc, pts),
        _check_eq15(sc, pts),
        _check_eq20(sc, rng),
        _check_matched(sc, rng),
    ]


def complex_step(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Directional derivative ``f'(x) v`` of an analytic ``f`` by the complex step.

    Parameters
    ----------
    f : callable
        NumPy function of a real vector that also accepts a complex one (no ``abs``,
        ``conj`` or comparisons of its argument).
    x, v : (n,) array_like
        Point and direction (real).

    Returns
    -------
    ndarray
        ``Im f(x + i h v) / h`` with ``h =`` :data:`STEP`: the derivative to rounding.
    """
    xc = np.asarray(x, dtype=float) + 1j * STEP * np.asarray(v, dtype=float)
    return np.imag(f(xc)) / STEP


def complex_step_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """Jacobian ``df/dx`` (output shape + ``(n,)``) by :func:`complex_step` along each axis."""
    x = np.asarray(x, dtype=float)
    return np.stack([complex_step(f, x, e) for e in np.eye(x.size)], axis=-1)


def _float_check(
    id: str,
    reference: str,
    statement: str,
    relation: str,
    residual: float,
    tol: float,
    note: str = "",
) -> ConditionCheck:
    """A consistency check of the paper's equations: ``residual <= tol`` in floating point
    (``fails`` or ``inconclusive``, never ``holds``)."""
    return _make_check(
        id=id,
        reference=reference,
        statement=statement,
        relation=relation,
        lhs=residual,
        rhs=tol,
        margin=tol - residual,
        strict=False,
        source="paper",
        float_tol=tol,
        note=note,
    )


def _eq6_residual(pts: Sequence[np.ndarray], rho: float, convention: str, sign: float) -> float:
    """Largest ``||d/dt p_rf - (6)||_inf`` over ``pts`` under one frame convention of (4) and
    the printed disturbance term ``sign R B2 d_v``."""

    def p_of(s: np.ndarray) -> np.ndarray:
        # (4): p_rf = R(theta_f) (p_r - p_f), s = (xi_f, xi_r)
        return rotation(s[2], convention) @ (s[3:5] - s[0:2])

    worst = 0.0
    for z in pts:
        xf, xr = z[0:3] * [1, 1, math.pi], z[3:6] * [1, 1, math.pi]
        u, dv, vr, wr = z[6:8], z[8], z[9], z[10]
        state = np.concatenate([xf, xr])
        rate = np.concatenate([follower_rhs(xf, u, dv, rho), reference_rhs(xr, vr, wr)])
        pdot = complex_step(p_of, state, rate)
        p, thrf = p_of(state), xr[2] - xf[2]
        nominal = np.array(
            [
                u[1] * p[1] - u[0] + vr * math.cos(thrf),
                -u[1] * p[0] - rho * u[1] + vr * math.sin(thrf),
            ]
        )
        dterm = sign * (rotation(xf[2], convention) @ B2(xf[2])[0:2]) * dv
        worst = max(worst, float(np.max(np.abs(pdot - nominal - dterm))))
    return worst


def _check_eq6(sc: Scenario, pts: Sequence[np.ndarray]) -> ConditionCheck:
    """``consistency.eq6``: (6) is the derivative of (4)-(5) along (1), (3) under some frame
    convention (ambiguity A); the residual of each convention tried is in the note."""
    rho = sc.robot.rho
    variants = {
        "printed R, printed +R B2 d_v": _eq6_residual(pts, rho, "printed", 1.0),
        "body R^T, printed +R B2 d_v": _eq6_residual(pts, rho, "body", 1.0),
        "body R^T, -R B2 d_v": _eq6_residual(pts, rho, "body", -1.0),
    }
    consistent = [k for k, v in variants.items() if v <= TOL]
    best = min(variants.values())
    note = "; ".join(f"{k}: residual {v:.1e}" for k, v in variants.items())
    return _float_check(
        "consistency.eq6",
        "(4)-(6), ambiguity A",
        "(6) is the time derivative of (4)-(5) along (1), (3) under some frame convention "
        "(AD, 40 random points); consistent: " + (", ".join(consistent) if consistent else "none"),
        "min residual <= 1e-12",
        best,
        TOL,
        note + ". As printed (R = [[c, -s], [s, c]]) (6) does not follow from (4); it follows "
        "with R^T (the follower's body frame) and the disturbance entering as "
        "-[d_v, 0] = -R^T B2 d_v",
    )


def _check_eq15(sc: Scenario, pts: Sequence[np.ndarray]) -> ConditionCheck:
    """``consistency.eq15``: along (3), ``d/dt dhat_v = z1' + l1 xi'`` with (14), (16), so
    ``e' = d_v' - dhat_v'`` must equal (15) ``d_v' - l1 B2 e``, and ``l1 B2 = L1``."""
    rho = sc.robot.rho
    L1 = sc.observer.L1 if sc.observer.L1 is not None else 1.0
    w15 = gain_dev = 0.0
    for z in pts:
        xf, u, dv, z1, ddot = z[0:3], z[3:5], z[5], z[6], z[7]
        q = q1(xf, L1)
        l1 = complex_step_jacobian(lambda x: q1(x, L1), xf)
        b2 = B2(xf[2])
        z1dot = -l1 @ (b2 * (q + z1) + B1(xf[2], rho) @ u)  # (14)
        dhat_dot = z1dot + l1 @ follower_rhs(xf, u, dv, rho)
        e = dv - (z1 + q)
        resid = (ddot - dhat_dot) - (ddot - (l1 @ b2) * e)  # minus (15)
        w15 = max(w15, abs(float(resid)))
        gain_dev = max(gain_dev, abs(float(l1 @ b2) - L1))
    g15 = 1.0 + abs(L1)
    tol15 = TOL * g15 * g15  # round-off grows with the gain (inf, not OverflowError)
    worst = max(w15, gain_dev)
    return _float_check(
        "consistency.eq15",
        "(14)-(17)",
        "(15) follows from (14), (16) along (3) (AD), and l1 B2 = L1 for every xi",
        "max residual <= 1e-12 (1 + L1)^2",
        worst,
        tol15,
        f"residual {w15:.1e}; |l1 B2 - L1| {gain_dev:.1e}",
    )


def _eq20_exosystem(sc: Scenario) -> tuple[tuple[float, ...], np.ndarray, np.ndarray]:
    """Frequencies, ``C`` and ``L`` of (18)-(21): the design's, or a generic 1-frequency
    exosystem for an observer without one (DOB (14))."""
    if sc.observer.frequencies:  # the observer's own exosystem (18)
        obs = design_observer(sc.observer)
        return (
            tuple(sc.observer.frequencies),
            np.asarray(sc.observer.C, dtype=float),
            np.asarray(obs.L, dtype=float).reshape(-1),
        )
    return (1.0,), np.array([1.0, 0.0]), np.array([1.0, 0.5])


def _eq20_residuals(
    z: np.ndarray, W: np.ndarray, C: np.ndarray, L: np.ndarray, rho: float
) -> tuple[float, float]:
    """``||e_d' - (20)||_inf`` and ``||e_d' - (22)||_inf`` at one point ``z = (xi, u, z2, d)``,
    with ``e_d' = W d - dhat'`` along (3) under ``d_v = C d``."""
    n = W.shape[0]
    xf, u, z2, d = z[0:3], z[3:5], z[5 : 5 + n], z[5 + n : 5 + 2 * n]
    qq = q2(xf, L)
    l2 = complex_step_jacobian(lambda x: q2(x, L), xf)  # (n, 3)
    b2 = B2(xf[2])
    A20 = W - np.outer(l2 @ b2, C)
    z2dot = A20 @ z2 + W @ qq - l2 @ (b2 * float(C @ qq) + B1(xf[2], rho) @ u)  # (19)
    dhat_dot = z2dot + l2 @ follower_rhs(xf, u, float(C @ d), rho)
    ed = d - (z2 + qq)
    edot = W @ d - dhat_dot
    r20 = edot - A20 @ ed
    r22 = edot - (W - np.outer(L, C)) @ ed
    return float(np.max(np.abs(r20))), float(np.max(np.abs(r22)))


def _check_eq20(sc: Scenario, rng: np.random.Generator) -> ConditionCheck:
    """``consistency.eq20``: (20) and (22) follow from (19), (21) along (3) with ``d_v = C d``
    (40 random points drawn from ``rng``)."""
    freqs, C, L = _eq20_exosystem(sc)
    W = exosystem_W(freqs)
    n = W.shape[0]
    w20 = w22 = 0.0
    for _ in range(40):
        r20, r22 = _eq20_residuals(rng.uniform(-1, 1, 5 + 2 * n), W, C, L, sc.robot.rho)
        w20, w22 = max(w20, r20), max(w22, r22)
    worst = max(w20, w22)
    # round-off of the residual scales with the gain and the frequencies
    g20 = 1.0 + float(np.max(np.abs(L)))
    tol20 = TOL * g20 * g20 * (1.0 + max(freqs))  # inf, not OverflowError, at extremes
    return _float_check(
        "consistency.eq20",
        "(18)-(22)",
        "(20) and (22) follow from (19), (21) along (3) with d_v = C d (AD)"
        + (
            ""
            if sc.observer.frequencies
            else " (checked on a generic 1-frequency exosystem: this design uses "
            f"{sc.observer.type.title})"
        ),
        "max residual <= 1e-12 (1 + |L|)^2 (1 + max c)",
        worst,
        tol20,
        f"residual (20): {w20:.1e}; (22): {w22:.1e}",
    )


def _check_matched(sc: Scenario, rng: np.random.Generator) -> ConditionCheck:
    """``consistency.matched``: ``B1(theta) [d, 0]^T = B2(theta) d`` (3), so the compensation
    (30) cancels the disturbance (20 random ``(theta, d)`` drawn from ``rng``)."""
    rho = sc.robot.rho
    wm = max(
        float(np.max(np.abs(B1(t, rho) @ np.array([s, 0.0]) - B2(t) * s)))
        for t, s in rng.uniform(-4, 4, (20, 2))
    )
    return _float_check(
        "consistency.matched",
        "(3), (30)",
        "the disturbance is matched: B1(theta) [d, 0]^T = B2(theta) d, so (30) cancels it",
        "max residual <= 1e-12",
        wm,
        TOL,
    )
