"""Conditions that do not depend on ``varrho`` or ``eps`` (Sec. IV-V), one function per paper
item: Lemma 1's gain intervals (:func:`lemma1_gain_intervals`) and (12) under (13) (derived
exactly, enclosed in arb), Proposition 1 for DOB (14) (:func:`proposition1_dob14`), Proposition 2
for DOB (19) (:func:`proposition2_exosystem`), Assumptions 1-2 (:func:`assumption1`,
:func:`assumption2`), the equation-consistency checks (6), (15), (20) (in
:mod:`~drmpc_verify.certify.consistency`), and the informational checks of printed numbers
(:func:`printed_gain_findings`, Sec. VI).  Each condition's text is a ``_Cond`` record.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.certify.consistency import consistency_checks
from drmpc_verify.certify.context import _Ctx, _exo_norm_arb
from drmpc_verify.certify.records import (
    ConditionCheck,
    _ball,
    _bounds,
    _Cond,
    _flint,
    verdict_of,
)
from drmpc_verify.paper.observers import pbh_margin
from drmpc_verify.rigorous.arb import up as _up

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "printed_gain_findings",
    "lemma1_gain_intervals",
    "proposition1_dob14",
    "proposition2_exosystem",
    "assumption1",
    "assumption2",
]


def printed_gain_findings(sc: Scenario) -> list[ConditionCheck]:
    """Informational checks of printed numbers (they do not enter the verdict).

    * ``robot.printed_b``: the printed ``b`` equals ``a / rho`` to its printed digits.

    * ``observer.printed_gain_rounding``: the printed gain equals the placed
      gain rounded to the printed number of decimals (half a unit of the last digit).
    * ``observer.printed_gain_poles``: the printed gain's eigenvalues are the
      requested poles to 1e-6 (relative).
    """
    out: list[ConditionCheck] = []
    if sc.robot.printed_b is not None:
        out.append(_printed_b_check(sc))
    if sc.observer.printed_L is not None and sc.observer.poles:  # only DOB (19) places poles
        out.extend(_printed_gain_checks(sc))
    return out


_PRINTED_B = _Cond(
    id="robot.printed_b",
    reference="(2), Sec. VI",
    statement="the printed b equals a / rho rounded to {digits} decimals",
    relation="|a/rho - b_printed| <= 0.5e-digits",
)
_PRINTED_ROUNDING = _Cond(
    id="observer.printed_gain_rounding",
    reference="Sec. VI",
    statement="the printed gain is the placed gain rounded to {digits} decimals",
    relation="max|L_printed - L_placed| <= 0.5e-digits",
)
_PRINTED_POLES = _Cond(
    id="observer.printed_gain_poles",
    reference="Sec. VI",
    statement="the printed gain places the requested poles (to 1e-6 relative)",
    relation="max |eig(W - L_printed C) - requested| <= tol",
)


def _printed_b_check(sc: Scenario) -> ConditionCheck:
    """``b = a / rho`` of (2) against the printed ``b`` (Sec. VI), in arb."""
    pb = sc.robot.printed_b
    assert pb is not None  # called only when the scenario carries a printed b
    digits = _decimals(pb)
    half = 0.5 * 10.0 ** (-digits)
    arb = _flint().arb
    b = arb(sc.robot.a) / arb(sc.robot.rho)
    dev = abs(b - arb(pb))
    note = f"a / rho = {float(b.mid()):.6f}, printed b = {pb!r}; the toolkit uses a / rho"
    return _PRINTED_B.at(digits=digits).check(dev, half, half - dev, note=note)


def _printed_gain_checks(sc: Scenario) -> list[ConditionCheck]:
    """The printed gain of DOB (19) (Sec. VI) against the gain placed exactly at the requested
    poles (Algorithm 1, step 1): rounding (exact, in arb) and its poles (floats)."""
    from fractions import Fraction

    from drmpc_verify.paper.observers import exosystem_W, place_gain_exact

    W = exosystem_W(sc.observer.frequencies)
    C = np.asarray(sc.observer.C)
    Lq = place_gain_exact(W, C, sc.observer.poles)
    Lc = [float(x) for x in Lq]
    Lp = np.asarray(sc.observer.printed_L)
    digits = max(_decimals(x) for x in Lp)
    arb = _flint().arb
    half = arb(5) / arb(10) ** (digits + 1)  # 0.5e-digits, not its float
    dq = max(abs(Fraction(float(x)) - q) for x, q in zip(Lp, Lq, strict=True))
    dev = arb(dq.numerator) / arb(dq.denominator)  # exact deviation from the exact gain
    note = f"placed gain {[round(float(x), 10) for x in Lc]}"
    rounding = _PRINTED_ROUNDING.at(digits=digits).check(dev, half, half - dev, note=note)
    ev = np.linalg.eigvals(W - np.outer(Lp, C))
    req = np.asarray(sc.observer.poles)
    dist = _pole_distance(ev, req)
    tol = 1e-6 * max(1.0, float(np.max(np.abs(req))))
    evs = sorted(ev, key=lambda z: (z.real, z.imag))
    note = "eigenvalues " + ", ".join(f"{z.real:.6f}{z.imag:+.6f}j" for z in evs)
    poles = _PRINTED_POLES.check(dist, tol, tol - dist, float_tol=tol, note=note)
    return [rounding, poles]


def _decimals(x: float) -> int:
    s = repr(float(x))
    if "e" in s or "E" in s:
        return 12
    return len(s.split(".")[1]) if "." in s else 0


def _pole_distance(ev: np.ndarray, req: np.ndarray) -> float:
    """Largest distance in the best matching of two pole sets (greedy on sorted lists; n small)."""
    from itertools import permutations

    evl, reql = list(ev), list(req)
    if len(evl) <= 6:
        return float(
            min(
                max(abs(e - r) for e, r in zip(perm, reql, strict=True))
                for perm in permutations(evl)
            )
        )
    evl.sort(key=lambda z: (z.real, z.imag))
    reql.sort(key=lambda z: (z.real, z.imag))
    return float(max(abs(e - r) for e, r in zip(evl, reql, strict=True)))


# --------------------------------------------------------------------------- static conditions
def _static_conditions(cx: _Ctx) -> list[ConditionCheck]:
    """Conditions that do not depend on ``varrho`` or ``eps``, in the certificate's order."""
    out = lemma1_gain_intervals(cx)
    out.append(_eq12_check(cx.sc))
    out.extend(cx.obs.type.stability_checks(cx))  # Proposition 1 or 2, the observer's own
    out.append(assumption1(cx))
    if "assumption2" in cx.obs.type.conditions:
        out.append(assumption2(cx))
    out.extend(consistency_checks(cx.sc))
    return out


_LEMMA1_PQ = _Cond(
    id="lemma1.pq{i}",
    reference="Lemma 1",
    statement="p{i} q{i} < 1/4",
    relation="lhs < rhs",
    strict=True,
)
_LEMMA1_K = _Cond(
    id="lemma1.k{i}",
    reference="Lemma 1",
    statement="k{i} in ((1 - sqrt(1 - 4 p{i} q{i}))/(2 p{i}), "
    "(1 + sqrt(1 - 4 p{i} q{i}))/(2 p{i}))",
    relation="distance to the nearer endpoint > 0",
    strict=True,
)
_LEMMA1_K_EMPTY = _Cond(
    id="lemma1.k{i}",
    reference="Lemma 1",
    statement="k{i} in the open interval of Lemma 1 (empty: p{i} q{i} >= 1/4)",
    relation="-(p k^2 - k + q) > 0",
    strict=True,
    note="the interval is empty",
)


def lemma1_gain_intervals(cx: _Ctx) -> list[ConditionCheck]:
    """Lemma 1: ``p_i q_i < 1/4`` and ``k_i`` inside the open interval of the roots of
    ``p k^2 - k + q = 0`` (where it is empty: ``-(p k^2 - k + q) > 0``), for ``i = 1, 2``."""
    arb = _flint().arb
    sc = cx.sc
    out: list[ConditionCheck] = []
    gains = (sc.terminal.k1, sc.terminal.k2)
    for i, (p, q, k) in enumerate(zip(sc.weights.P, sc.weights.Q, gains, strict=True), start=1):
        P_, Q_, k_ = arb(p), arb(q), arb(k)
        pq = P_ * Q_
        out.append(_LEMMA1_PQ.at(i=i).check(pq, arb(0.25), arb(0.25) - pq))
        disc = 1 - 4 * pq
        if disc > 0:
            sq = disc.sqrt()
            lo = 2 * Q_ / (1 + sq)
            hi = (1 + sq) / (2 * P_)
            near = lo if (k_ - lo) < (hi - k_) else hi
            out.append(_LEMMA1_K.at(i=i).check(k_, near, (k_ - lo).min(hi - k_)))
        else:
            val = -(P_ * k_ * k_ - k_ + Q_)
            out.append(_LEMMA1_K_EMPTY.at(i=i).check(P_ * k_ * k_ + Q_, k_, val))
    return out


_DOB14_HURWITZ = _Cond(
    id="observer.hurwitz",
    reference="Proposition 1, (15), (17)",
    statement="the error pole -l1 B2 = -L1 of (15) is in the open LHP",
    relation="-L1 < 0",
    strict=True,
)
_DOB14_ERROR_BOUND = _Cond(
    id="observer.dob14_error_bound",
    reference="Theorem 1 proof, (15), Proposition 1",
    statement="the proof of Theorem 1 uses ||e_dv|| <= eta for DOB (14); with "
    "e_dv(t0) = d_v(t0) (Algorithm 1) and (15) this needs "
    "sup|d_v'| / L1 <= eta, i.e. L1 >= sup|d_v'| / eta",
    relation="sup|d_v'|/L1 <= eta",
    source="proof",
)


def proposition1_dob14(cx: _Ctx) -> list[ConditionCheck]:
    """Proposition 1 for DOB (14): the pole ``-L1`` of (15) is stable, and the bound
    ``sup|d_v'| / L1 <= eta`` the proof of Theorem 1 uses (when ``sup|d_v'|`` is known)."""
    arb = _flint().arb
    L1 = arb(cx.sc.observer.L1)
    out = [_DOB14_HURWITZ.check(-L1, arb(0), L1)]
    if cx.D is not None:
        lhs = cx.D / L1
        out.append(_DOB14_ERROR_BOUND.check(lhs, cx.eta_decl, cx.eta_decl - lhs, note=cx.D_note))
    return out


_EXO_HURWITZ = _Cond(
    id="observer.hurwitz",
    reference="Proposition 2, (22)",
    statement="W - L C is Hurwitz (rigorous eigenvalue enclosure)",
    relation="max Re eig(W - L C) < 0",
    strict=True,
)
_EXO_DETECTABLE = _Cond(
    id="observer.detectable",
    reference="Proposition 2, (18)",
    statement="(C, W) detectable; W has all eigenvalues on the imaginary axis, so this is "
    "observability: exact test (distinct frequencies, nonzero C pair per block); "
    "margin: smallest PBH singular value",
    relation="min sigma_min([lambda I - W; C]) > 0",
    strict=True,
)


def proposition2_exosystem(cx: _Ctx) -> list[ConditionCheck]:
    """Proposition 2 for DOB (19): ``W - L C`` Hurwitz (22) from the rigorous eigenvalue
    enclosure, and ``(C, W)`` detectable (18) with the PBH margin enclosed in arb."""
    arb = _flint().arb
    re = cx.quantities["observer_eigenvalues"]
    if math.isfinite(re.lower) and math.isfinite(re.upper):
        top = _ball(re.lower, re.upper)
        lhs_e, m_e = top, -top
    else:  # eigenvalues could not be isolated: no rigorous verdict
        lhs_e, m_e = arb("nan"), arb("nan")
    W, C = cx.obs.W, cx.obs.C
    assert W is not None and C is not None  # an exosystem design carries W and C
    pm = _pbh_margin_arb(W, C)
    note = (
        "validated exactly when the scenario was loaded; the margin is enclosed in "
        f"arb (float estimate {pbh_margin(W, C):.6g})"
    )
    return [
        _EXO_HURWITZ.check(lhs_e, arb(0), m_e),
        _EXO_DETECTABLE.check(pm, 0.0, pm, note=note),
    ]


def _pbh_margin_arb(W: np.ndarray, C: np.ndarray) -> Any:
    """Ball enclosure of ``min_j sigma_min([i c_j I - W; C])`` (Proposition 2, PBH test).

    ``W`` and ``C`` are exact floats and the eigenvalues of the exosystem ``W`` are exactly
    ``+-i c_j`` (its off-diagonal entries).  With ``N = i w I - W``,
    ``N^H N + C^T C = (w^2 I + W^T W + C^T C) + i w (W - W^T)``; its smallest eigenvalue
    is that of the real symmetric embedding ``[[A, -B], [B, A]]``, bounded below by a
    certified eigenvalue bound and above by a Rayleigh quotient, both in arb.
    """
    from flint import arb_mat

    from drmpc_verify.rigorous.matrix import _lmin_lower

    arb = _flint().arb
    n = W.shape[0]
    Wa = arb_mat(W.tolist())
    Ca = arb_mat([[float(x)] for x in np.asarray(C).reshape(-1)])
    WtW = Wa.transpose() * Wa + Ca * Ca.transpose()
    freqs = sorted({abs(float(W[i, i + 1])) for i in range(0, n - 1, 2)})
    best = None
    for w in freqs:
        wa = arb(w)
        E = arb_mat(2 * n, 2 * n)
        for i in range(n):
            for j in range(n):
                a = WtW[i, j] + (wa * wa if i == j else arb(0))
                b = wa * (Wa[i, j] - Wa[j, i])
                E[i, j] = a
                E[n + i, n + j] = a
                E[i, n + j] = -b
                E[n + i, j] = b
        lo = max(_lmin_lower(E), 0.0)
        Ef = np.array([[float(E[i, j].mid()) for j in range(2 * n)] for i in range(2 * n)])
        hi = arb("inf")
        if np.all(np.isfinite(Ef)):  # float guess of the eigenvector (extremes: none)
            try:
                v = np.linalg.eigh(0.5 * (Ef + Ef.T))[1][:, 0]
            except np.linalg.LinAlgError:
                v = None
            if v is not None:
                vm = arb_mat([[float(x)] for x in v])
                q = (vm.transpose() * E * vm)[0, 0] / (vm.transpose() * vm)[0, 0]
                if q.is_finite():
                    hi = q.upper()
        ball = arb(lo).union(arb(hi)).nonnegative_part().sqrt()
        best = ball if best is None else (ball if ball.upper() < best.lower() else best.min(ball))
    return best


_ASSUMPTION1 = _Cond(
    id="assumption1",
    reference="Assumption 1, (33)",
    statement="the disturbance respects the declared bound: sup|d_v| <= eta",
    relation="sup|d_v| <= eta",
)
_ASSUMPTION1_DECLARED = _Cond(
    id="assumption1",
    reference="Assumption 1",
    statement="sup|d_v| <= eta (bounded model: holds by declaration)",
    relation="sup|d_v| <= eta",
)


def assumption1(cx: _Ctx) -> ConditionCheck:
    """Assumption 1, (33): ``sup|d_v| <= eta`` from the enclosure of the disturbance's sup;
    for a bounded model it holds by declaration (and does not enter the objective)."""
    if cx.S is not None:
        return _ASSUMPTION1.check(cx.S, cx.eta_decl, cx.eta_decl - cx.S, note=cx.S_note)
    c = _ASSUMPTION1_DECLARED.check(cx.eta_decl, cx.eta_decl, 0, note=cx.S_note)
    return dataclasses.replace(c, in_objective=False)


_ASSUMPTION2 = _Cond(
    id="assumption2",
    reference="Assumption 2, (18)",
    statement="the exosystem state is bounded: ||d|| <= eta / ||C||",
    relation="||d|| <= eta/||C||",
)


def assumption2(cx: _Ctx) -> ConditionCheck:
    """Assumption 2, (18): the exosystem state ``d`` generating the disturbance satisfies
    ``||d|| <= eta / ||C||``; ``inconclusive`` (or ``fails``) when no such state is known."""
    sc = cx.sc
    if cx.d0norm is not None and cx.Cnorm is not None:
        rhs = cx.eta_decl / cx.Cnorm
        return _ASSUMPTION2.check(cx.d0norm, rhs, rhs - cx.d0norm)
    status = _exo_norm_arb(sc)[0]
    why = (
        "the disturbance model is not harmonic: its exosystem state is unknown"
        if sc.disturbance.model == "bounded"
        else "whether terms at frequencies outside the observer's cancel exactly could "
        "not be decided in ball arithmetic"
        if status == "unknown"
        else "the disturbance is not generated by (18) with the observer's frequencies"
    )
    inconcl = sc.disturbance.model == "bounded" or status == "unknown"
    c = _ASSUMPTION2
    return ConditionCheck(
        id=c.id,
        reference=c.reference,
        statement=c.statement,
        relation=c.relation,
        lhs=math.nan,
        rhs=float(sc.disturbance.eta),
        margin=math.nan,
        margin_lower=-math.inf,
        margin_upper=math.inf if inconcl else -math.inf,
        normalized_margin=math.nan,
        strict=False,
        verdict="inconclusive" if inconcl else "fails",
        source="paper",
        note=why,
    )


# --------------------------------------------------------------------------- (12), rigorous
class _ArbXp:
    """The few array-namespace functions the model uses, on arb balls (for :func:`_eq12_check`)."""

    @staticmethod
    def cos(x):
        return x.cos()

    @staticmethod
    def sin(x):
        return x.sin()

    @staticmethod
    def vertcat(*xs):
        return list(xs)


def _eq12_check(sc: Scenario) -> ConditionCheck:
    """(12) on the terminal region under (13): ``g' + L <= 0``, rigorously.

    Derivation (exact): under (13), ``v = k1 x + vr cos th``, ``w = (k2 y + vr sin th)/rho``,
    the nominal error dynamics (8) become ``x' = w y - k1 x``, ``y' = -w x - k2 y``, so with
    ``g = ||p||^2 / 2``, ``g' = x x' + y y' = -k1 x^2 - k2 y^2`` (the ``w`` terms cancel) and
    ``u_rf = (-v + vr cos th, -rho w + vr sin th) = (-k1 x, -k2 y)``.  Hence
    ``g' + L = sum_i (p_i k_i^2 - k_i + q_i) x_i^2`` for every ``th``, ``vr``: a quadratic
    form in ``p`` alone with Hessian ``H = 2 diag(p_i k_i^2 - k_i + q_i)``, and (12) holds on
    any region iff ``lambda_max(H) = 2 max_i (p_i k_i^2 - k_i + q_i) <= 0``.  ``H`` is
    enclosed in arb from the scenario's floats.  The derivation is checked against the
    toolkit's own model ((8) in :func:`~drmpc_verify.paper.kinematics.error_rhs_eq8`, (13)
    in :func:`~drmpc_verify.paper.terminal.terminal_control`) evaluated in arb at exact
    points (``p`` in ``{e1, e2, e1 + e2, 0}``, three ``th``, ``vr``): ``g' + L`` must overlap
    ``p^T H p / 2`` there, else the verdict is ``inconclusive``.  This does not use Lemma 1's
    interval formula (the Lemma 1 checks do).
    """
    from drmpc_verify.paper.kinematics import error_rhs_eq8
    from drmpc_verify.paper.terminal import terminal_control

    arb = _flint().arb
    k = (arb(sc.terminal.k1), arb(sc.terminal.k2))
    P = [arb(x) for x in sc.weights.P]
    Q = [arb(x) for x in sc.weights.Q]
    diag = [2 * (P[i] * k[i] * k[i] - k[i] + Q[i]) for i in range(2)]
    lam = diag[0].max(diag[1])
    m = -lam
    # the derivation against the model, in arb at exact points
    rho = sc.robot.rho
    worst = arb(0)
    agree = True
    for th, vr in ((0.3, 0.015), (-1.1, -0.7), (2.9, 1.3)):
        tha, vra = arb(th), arb(vr)
        for x, y in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.0, 0.0)):
            p = (arb(x), arb(y))
            u = terminal_control(p, tha, sc.terminal.k1, sc.terminal.k2, vra, rho, xp=_ArbXp)
            pd = error_rhs_eq8(p, tha, u, vra, rho, xp=_ArbXp)
            gdot = p[0] * pd[0] + p[1] * pd[1]
            urf = (-u[0] + vra * tha.cos(), -arb(rho) * u[1] + vra * tha.sin())
            # x * x, not x ** 2 (arb's ** of a ball containing 0 is nan)
            sq = [p[0] * p[0], p[1] * p[1], urf[0] * urf[0], urf[1] * urf[1]]
            L = Q[0] * sq[0] + Q[1] * sq[1] + P[0] * sq[2] + P[1] * sq[3]
            form = (diag[0] * sq[0] + diag[1] * sq[1]) / 2
            res = gdot + L - form
            agree = agree and res.contains(0)
            worst = worst.max(abs(res))
    lo, mid, hi = _bounds(m)
    lv = _bounds(lam)[1]
    verdict = verdict_of(lo, hi, False) if agree else "inconclusive"
    note = (
        f"Hessian of g' + L in p: 2 diag(p_i k_i^2 - k_i + q_i) = "
        f"diag({float(diag[0].mid()):.12g}, {float(diag[1].mid()):.12g}) (exact derivation, "
        "enclosed in arb); the model's g' + L minus the quadratic form, in arb at 12 exact "
        f"points: |residual| <= {_up(worst):.1e} ("
        + (
            "contains 0 everywhere"
            if agree
            else "does NOT contain 0: derivation and model disagree"
        )
        + ")"
    )
    return ConditionCheck(
        id="lemma1.eq12",
        reference="Definition 1 (12), Lemma 1, (13)",
        statement="g' + L <= 0 under (13) on the terminal region: g' + L is the quadratic form "
        "sum_i (p_i k_i^2 - k_i + q_i) x_i^2 (derived exactly from (8), (10), (13); "
        "independent of Lemma 1's interval formula)",
        relation="lambda_max(Hessian of g' + L) <= 0",
        lhs=lv,
        rhs=0.0,
        margin=mid,
        margin_lower=lo,
        margin_upper=hi,
        normalized_margin=lo / abs(lv) if lv != 0 else lo,
        strict=False,
        verdict=verdict,
        source="paper",
        note=note,
    )
