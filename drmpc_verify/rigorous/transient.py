"""Rigorous enclosures of the transient peak ``sup_{t>=0} ||e^{At}||_2`` of a Hurwitz matrix.

Theorem 1 (2) needs ``max_{t>=t0} ||e^{(W-LC)(t-t0)}||`` for the DOB (19); the
paper bounds it through (32) by ``||Theta|| ||Theta^{-1}||``, which can be far from
the peak.  This module computes the peak itself, as a certified interval
``[lower, upper]``: ``lower`` is a guaranteed lower bound of ``||e^{A t_peak}||_2``
(hence of the supremum) and ``upper`` a guaranteed upper bound of the supremum.

Every bound that enters ``lower`` or ``upper`` is computed in ball arithmetic
(python-flint ``arb``/``arb_mat``); floating point (NumPy) is used only to *guess*
eigenvalues, eigenvectors and the location of the peak, and every guess is then
certified or discarded.  The float entries of ``A`` are taken as exact.

Proof method (:func:`transient_peak`)
--------------------------------------
1. Hurwitz certificate.  ``P`` solving ``A^T P + P A = -I`` is computed in floats
   (Kronecker form) and taken as exact; ``P > 0`` and ``A^T P + P A < 0`` are then
   proved by ball Cholesky factorisations (every pivot certainly positive).  If
   that fails (``kappa(P)`` up to ~1e20 defeats a float ``P``), ``P`` is recomputed
   by an arb solve at twice the precision, the Kronecker matrix being formed in arb
   (its float diagonal ``A_ii + A_jj`` rounds).  Then ``V = x^T P x`` is a strict
   Lyapunov function, so ``A`` is Hurwitz, and since ``V`` is non-increasing,
   ``||e^{At}||^2 <= lambda_max(E_j^T P E_j) / lambda_min(P)`` for all
   ``t >= t_j`` (``E_j = e^{A t_j}``): this is the *tail bound*, and with
   ``t_j = 0`` the a-priori bound ``kappa(P) = lambda_max(P)/lambda_min(P)``
   (``lambda_min(P) >= 1/lambda_max(P^{-1})``, accurate even for huge ``kappa``).
2. Fast path.  If ``lambda_max(A + A^T) <= 0`` is proved (log-norm
   ``mu2(A) <= 0``), ``||e^{At}|| <= e^{mu2 t} <= 1 = ||e^{A 0}||``: the
   enclosure is ``[1, 1]`` at ``t = 0``.
3. Interval bound.  With ``S(t) = e^{A^T t} e^{A t}`` and ``D(X) = A^T X + X A``,
   ``S(a + s) = e^{A^T s} S(a) e^{A s}`` and ``S^{(k)}(a + s) = e^{A^T s} D^k(S(a))
   e^{A s}``.  Taylor's theorem for ``x^T S(a+s) x`` (``|x| = 1``) gives, for
   ``s`` in ``[0, h]``::

       ||e^{A(a+s)}||^2 <= max(lmax(S_0), lmax(S_0 + h S_1))
                           + sum_{k=2}^{K-1} h^k/k! ||S_k||
                           + h^K/K! ||S_K|| rho(h),

   where ``S_k = D^k(S(a))`` (``K = 5``); the first-order part is linear in ``s``
   (its maximum over ``[0, h]`` is at an end point) and ``rho(h) >=
   sup_{s<=h} ||e^{As}||^2`` is ``min(e^{2 max(mu2, 0) h}, kappa(P), G)`` with ``G``
   an upper bound of the whole supremum already proved (during the first sweep,
   the bound proved on ``[0, a] >= [0, h]``).  This is the brief's second-order
   bound with the *matrix function* ``S`` expanded instead of ``g(s)`` with
   ``c2 = ||A^T(A+A^T) + (A+A^T)A||``: the brief's bound is correct, but its error
   term ``h^2 c2 ||E||^2 / 2`` scales with ``||A||^2``, which for non-normal ``A``
   exceeds the actual curvature of ``S`` by orders of magnitude (``A = [[-1, 1000],
   [0, -2]]``: ``c2 ~ 2e6`` against ``||S''|| / ||S|| ~ 4`` at the peak), so the
   number of intervals would explode.  The midpoint of ``s -> lmax(S_0 + s S_1)``
   is bounded by convexity from the parent interval before it is computed.
4. Certified eigenvalue bounds.  ``lmax(M) <= mu`` for a ball matrix enclosing a
   symmetric matrix is proved by all coefficients of ``det(y I - (M - mu I))``
   being certainly ``>= 0`` (a real-rooted polynomial with nonnegative
   coefficients has no positive root), else by a ball Cholesky factorisation of
   ``mu I - M``; ``mu`` is a float estimate plus a slack of 4e-15 relative,
   enlarged on failure, with the Frobenius norm as the last resort.  Lower bounds
   are Rayleigh quotients ``v^T S v / v^T v`` computed in arb.
5. Enclosures of ``e^{At}``.  ``arb_mat.exp`` afresh at each grid point of the
   sweep (propagating ``E_{k+1} = E_k e^{Ah}`` suffers from the wrapping effect:
   radii grew by 1e140 over 200 steps on a non-normal 5x5), at doubled precision
   when the ball of ``||E||_F^2`` is wider than ``2^(-0.6 prec)`` relative (Arb's
   squarings lose accuracy polynomially in ``||A|| t`` for non-normal ``A``);
   bisection midpoints use ``S(m) = F^T S(a) F`` with a cached ``F = e^{A h/2}``
   when ``h ||A||_F <= 1/4`` (step ``h/2 <= 1/(8 ||A||_F)``).  Times are exact dyadic balls.
6. Branch and bound on ``[0, t_tail]``: a sweep on a dyadic grid that starts at
   ``~1/(8 ||A||_F)`` and doubles up to ``T_slow/16`` (so fast transients are
   resolved), stopping at the first grid point where the certified tail bound is
   below the current lower bound; then intervals are split (largest upper bound
   first; those below ``lower (1 + rtol/2)`` are discarded) until
   ``max upper <= lower (1 + rtol)``.  The lower bound is the best certified grid
   point, refined by a safeguarded Newton search on ``f'(t) = v^T S_1 v`` and
   certified again at the reported float ``t_peak``.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from flint import arb, arb_mat

from drmpc_verify.errors import ScenarioError
from drmpc_verify.jsonio import fields_dict
from drmpc_verify.rigorous._newton import newton_max
from drmpc_verify.rigorous.matrix import (
    _INF,
    _SCALE_FREE,
    HurwitzUnprovenError,
    NotHurwitzError,
    _chol_pd,
    _coeffs_nonneg,
    _down,
    _eigh,
    _fadd,
    _fmul,
    _frobenius_upper,
    _kron_sum_arb,
    _lmax_upper,
    _lmin_lower,
    _max_real_eig_lower,
    _precision,
    _rayleigh_lower,
    _scale_exponent,
    _to_float,
    _up,
    _validate_square,
)

__all__ = [
    "TransientEnclosure",
    "transient_peak",
]

#: order of the Taylor expansion of S(a + s) used on intervals (remainder of order K)
_TAYLOR_ORDER = 5


@dataclass(frozen=True, slots=True, kw_only=True)
class TransientEnclosure:
    """Certified enclosure of ``sup_{t>=0} ||e^{At}||_2``.

    Attributes
    ----------
    lower : float
        Certified lower bound of ``||e^{A t_peak}||_2``, hence of the supremum.
    upper : float
        Certified upper bound of the supremum (rounded outward).
    t_peak : float
        Time (exact float) at which ``lower`` is attained.
    rel_width : float
        ``(upper - lower) / lower`` (rounded up).
    intervals : int
        Number of time intervals whose bound was computed (branch and bound).
    t_tail : float
        For ``t >= t_tail`` the Lyapunov tail bound is ``<= lower`` (when the
        search ran to completion; otherwise the tail bound enters ``upper``).
    method : str
        Short description of the proof.

    Notes
    -----
    Implements the enclosure of ``max_t ||e^{(W-LC)t}||`` needed by Theorem 1 (2)
    (a sharp replacement of (32)).
    """

    lower: float
    upper: float
    t_peak: float
    rel_width: float
    intervals: int
    t_tail: float
    method: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the fields (plain numbers and strings)."""
        return fields_dict(self)


def transient_peak(
    A: Any, *, rtol: float = 1e-8, prec: int = 106, max_intervals: int = 200000
) -> TransientEnclosure:
    """Certified enclosure of ``sup_{t>=0} ||e^{At}||_2`` for a Hurwitz matrix ``A``.

    Parameters
    ----------
    A : (n, n) array_like or arb_mat
        Real Hurwitz matrix (float entries are taken as exact), e.g. ``W - L C``; or a ball
        matrix, and then the enclosure holds for every matrix in it (``W - L C`` formed in
        arb from an exactly placed gain).  Matrices with ``max|A_ij|`` outside
        ``2^-64 ... 2^64`` are rescaled by an exact power of two (the peak is invariant under
        time scaling) and the times mapped back.
    rtol : float, optional
        Requested relative width ``(upper - lower)/lower``.
    prec : int, optional
        Working precision of the ball arithmetic in bits (restored afterwards).
    max_intervals : int, optional
        Budget of interval bounds; when it is exhausted the (wider) enclosure proved
        so far is returned and ``method`` says so.

    Returns
    -------
    TransientEnclosure
        ``lower <= ||e^{A t_peak}||_2 <= sup_t ||e^{At}||_2 <= upper``.

    Raises
    ------
    NotHurwitzError
        If ``A`` is not a finite real square matrix, or if it is proved not Hurwitz (an
        eigenvalue enclosure in ``Re >= 0``).
    HurwitzUnprovenError
        (a subclass) if the Hurwitz property cannot be proven at this precision.
    ScenarioError
        If an option is out of range, or the peak time of an extreme (rescaled) matrix is
        not representable as a float.

    Notes
    -----
    Implements ``max_{t>=t0} ||e^{(W-LC)(t-t0)}||`` of Theorem 1 (2) (the paper bounds
    it by (32)).  The proof method is described in the module docstring.
    """
    a, Aa_in = _float_guesses(A)
    _check_options(rtol, prec, max_intervals)
    # sup_t ||e^{At}|| is invariant under time scaling: for A = 2^e B the peak of A at time
    # t is the peak of B at 2^e t.  Very large or small matrices are scaled by an exact power
    # of two (the float guesses would overflow or underflow otherwise) and the times mapped back.
    e = _scale_exponent(a)
    if abs(e) <= _SCALE_FREE:
        e = 0
    a_exact = a
    if e:
        # float guesses of 2^-e A (entries may underflow: guesses only); the ball matrix is
        # the exact 2^-e A (arb exponents do not underflow), so nothing is lost
        with np.errstate(under="ignore"):
            a = np.ldexp(a, -e)
    with _precision(prec):
        Ab = Aa_in
        if e:
            base = Aa_in if Aa_in is not None else arb_mat(a_exact.tolist())
            Ab = base * arb(2) ** (-e)
        enc = _Solver(a, float(rtol), max_intervals, prec, Ab).run()
    return _times_mapped_back(enc, e) if e else enc


# --------------------------------------------------------------------------- main solver


class _Point:
    """Data at one grid time ``t``: ``S = e^{A^T t} e^{A t}``, its derivatives, guesses."""

    __slots__ = ("t", "ta", "S", "D1", "nrm", "Sf", "D1f", "est", "lam0", "tr")

    def __init__(self, ta: arb, S: arb_mat, Aa: arb_mat, order: int) -> None:
        self.ta = ta  # the time, as a ball (exact for dyadic grids)
        self.t = float(ta.mid())  # float label of the time
        self.S = S
        X = S
        derivs = []
        for _ in range(order):
            W = X * Aa
            X = W + W.transpose()
            derivs.append(X)
        self.D1 = derivs[0]
        # nrm[k] >= ||D^k S||_2 for k = 1..order (nrm[0] unused)
        self.nrm = [0.0] + [_frobenius_upper(Dk) for Dk in derivs]
        self.Sf = _to_float(S)
        self.Sf = 0.5 * (self.Sf + self.Sf.T)
        self.D1f: np.ndarray | None = None
        self.est = -_INF  # float estimate of lambda_max(S)
        self.lam0: float | None = None  # certified upper bound of lambda_max(S)
        self.tr = _up(S.trace())  # lambda_max(S) <= tr(S) (S is positive semidefinite)


class _Interval:
    __slots__ = ("a", "h", "pt", "U", "tight", "lam1")

    def __init__(self, a: float, h: float, pt: _Point, U: float, tight: bool, lam1: float) -> None:
        self.a = a
        self.h = h
        self.pt = pt
        self.U = U
        self.tight = tight
        self.lam1 = lam1  # upper bound of lambda_max(S_0 + h S_1) used in U


class _Solver:
    def __init__(
        self,
        A: np.ndarray,
        rtol: float,
        max_intervals: int,
        prec: int,
        Aa: arb_mat | None = None,
    ) -> None:
        # A: float guesses (midpoints); Aa: the matrix (or a ball matrix containing it) that
        # every bound is proved for
        self.A = A
        self.n = A.shape[0]
        self.rtol = rtol
        self.max_intervals = max_intervals
        self.prec = prec
        self.Aa = arb_mat(A.tolist()) if Aa is None else Aa
        self.AT = self.Aa.transpose()
        self.K = _TAYLOR_ORDER
        self.count = 0
        self.lower_sq = 1.0  # ||e^{A 0}||^2 = 1 exactly
        self.t_peak = 0.0
        self.refinements = 0
        self.exp_cache: dict[float, arb_mat] = {}
        self.nA = float(np.linalg.norm(A))
        # relative radius of e^{At} accepted before the precision is raised
        self.exp_rtol = arb(2.0 ** (-0.6 * min(prec, 106)))
        self.refined_sq = 1.0

    # ---- certificates -------------------------------------------------------------

    def _lyapunov(self) -> None:
        """Prove ``P > 0`` and ``A^T P + P A < 0`` for a computed ``P`` (else raise)."""
        n = self.n
        A = self.A
        re_max = float(np.max(np.linalg.eigvals(A).real))
        I = np.eye(n)
        # A^T P + P A = -I, row-major vec: (A^T (x) I + I (x) A^T) vec(P) = -vec(I)
        Kron = np.kron(A.T, I) + np.kron(I, A.T)
        Pa: arb_mat | None
        for attempt in ("float", "arb"):
            if attempt == "float":
                try:
                    P = np.linalg.solve(Kron, -I.reshape(-1)).reshape(n, n)
                except np.linalg.LinAlgError:
                    continue
                if not np.all(np.isfinite(P)):
                    continue
                Pa = arb_mat((0.5 * (P + P.T)).tolist())
            else:
                Pa = self._lyapunov_arb()
                if Pa is None:
                    continue
            M = self.AT * Pa + Pa * self.Aa
            if _chol_pd(-M) and _chol_pd(Pa):
                self.P = Pa
                # lambda_min(P) >= 1/lambda_max(P^{-1}): accurate even when kappa(P) is
                # huge, where a float estimate of lambda_min(P) is not
                nu = _lmin_lower(Pa)
                try:
                    lam_inv = _lmax_upper(Pa.inv())
                    if lam_inv > 0 and math.isfinite(lam_inv):
                        nu = max(nu, _down(1 / arb(lam_inv)))
                except (ZeroDivisionError, ValueError):
                    pass
                self.nu = nu if nu > 0 else 0.0
                self.kappa = _up(arb(_lmax_upper(Pa)) / arb(nu)) if nu > 0 else _INF
                return
        top = _max_real_eig_lower(self.Aa)
        if top is not None and top >= 0:
            raise NotHurwitzError(
                f"A ({n}x{n}): not Hurwitz, max Re(eig) >= {top:.3e} >= 0 (rigorous eigenvalue "
                "enclosure); expected all eigenvalues in Re < 0 [Theorem 1 (2)]"
            )
        raise HurwitzUnprovenError(
            f"A ({n}x{n}): Hurwitz property could not be proven (float max Re(eig) = "
            f"{re_max:.3e}; no Lyapunov certificate at {self.prec} bits); try a larger prec "
            "[Theorem 1 (2)]"
        )

    def _lyapunov_arb(self) -> arb_mat | None:
        """Lyapunov solution from a solve at twice the precision (for ill-conditioned A).

        The midpoints are kept at that precision (rounding them to floats would spoil
        the residual when ``kappa(P)`` is large); symmetry is imposed exactly.
        """
        n = self.n
        with _precision(2 * self.prec):
            # the Kronecker sum is formed in arb from the (ball) matrix itself (the float sum
            # A_ii + A_jj rounds, which kappa(P) ~ 1e20 would amplify)
            Kron = _kron_sum_arb(self.AT)
            try:
                sol = Kron.solve(arb_mat([[-x] for x in np.eye(n).reshape(-1)]))
            except (ZeroDivisionError, ValueError):
                return None
            mids = [e.mid() for e in sol.entries()]
            if not all(m.is_finite() for m in mids):
                return None
            P = arb_mat(n, n)
            for i in range(n):
                for j in range(n):
                    P[i, j] = (mids[i * n + j] + mids[j * n + i]) / 2
        return P

    # ---- building blocks ----------------------------------------------------------

    def _rho(self, h: float, G: float) -> float:
        """Upper bound of ``sup_{s in [0, h]} ||e^{As}||^2``."""
        e = _up((arb(2) * arb(self.mu_plus) * arb(h)).exp())
        return min(e, self.kappa, G)

    def _new_point(
        self, ta: arb, S_prev: arb_mat | None = None, step: float = 0.0
    ) -> tuple[_Point, arb_mat | None]:
        """Point data at ``ta``; ``S = F^T S_prev F`` with ``F = e^{A step}`` if ``step`` is short.

        Long steps recompute ``e^{At}`` afresh: propagating ``E_{k+1} = E_k e^{Ah}``
        suffers from the wrapping effect (ball radii grow geometrically for
        non-normal ``A``).  For ``step ||A||_F <= 1/8`` the growth of the radii along
        a chain of halving steps is at most ``e^{2 sum h ||A||} <= e^{1/2}``.
        """
        E: arb_mat | None
        if S_prev is not None and step * self.nA <= 0.125:
            F = self.exp_cache.get(step)
            if F is None:
                F = (self.Aa * arb(step)).exp()
                self.exp_cache[step] = F
            S = F.transpose() * S_prev * F
            E = None
        else:
            E, S = self._expm_arb(ta)
        pt = _Point(ta, S, self.Aa, self.K)
        wV = _eigh(pt.Sf)
        if wV is None:
            pt.est = _INF  # no usable guess: the bounds fall back to trace / Frobenius
            return pt, E
        w, V = wV
        pt.est = float(w[-1])
        if pt.est > self.lower_sq * (1.0 + 1e-15):
            lo = _rayleigh_lower(S, V[:, -1])
            if lo > self.lower_sq:
                self.lower_sq = lo
                self.t_peak = pt.t
        return pt, E

    def _poly(self, pt: _Point, h: float, G: float) -> float:
        """Upper bound of the terms of order >= 2 (Taylor part and remainder)."""
        K = self.K
        total = 0.0
        p = h
        for k in range(2, K + 1):
            p = math.nextafter(_fmul(p, h) / k, _INF)  # >= h^k / k!
            term = _fmul(p, pt.nrm[k])
            if k == K:
                term = _fmul(term, self._rho(h, G))
            total = _fadd(total, term)
        return total

    def _lam0(self, pt: _Point) -> float:
        if pt.lam0 is None:
            if math.isfinite(pt.est):
                pt.lam0 = min(_lmax_upper(pt.S, pt.est, float(np.linalg.norm(pt.Sf))), pt.tr)
            else:
                pt.lam0 = pt.tr
        return pt.lam0

    def _lam1_tight(self, pt: _Point, h: float) -> float:
        M = pt.S + arb(h) * pt.D1
        if pt.D1f is None:
            D1f = _to_float(pt.D1)
            pt.D1f = 0.5 * (D1f + D1f.T)
        Mf = pt.Sf + h * pt.D1f
        wV = _eigh(Mf)
        if wV is None:
            return _frobenius_upper(M)
        return _lmax_upper(M, float(wV[0][-1]), float(np.linalg.norm(Mf)))

    def _bound(
        self, pt: _Point, h: float, G: float, *, tight: bool, lam1_hint: float | None = None
    ) -> _Interval:
        self.count += 1
        poly = self._poly(pt, h, G)
        if tight:
            lam0 = self._lam0(pt)
            lam1 = self._lam1_tight(pt, h)
        else:
            lam0 = pt.lam0 if pt.lam0 is not None else pt.tr
            lam1 = _fadd(lam0, _fmul(h, pt.nrm[1]))
            if lam1_hint is not None:
                lam1 = min(lam1, lam1_hint)
        U = _fadd(max(lam0, lam1), poly)
        return _Interval(pt.t, h, pt, U, tight, lam1)

    def _tighten(self, iv: _Interval, G: float) -> _Interval:
        self.count += 1
        poly = self._poly(iv.pt, iv.h, G)
        lam0 = self._lam0(iv.pt)
        lam1 = min(self._lam1_tight(iv.pt, iv.h), iv.lam1)
        return _Interval(iv.a, iv.h, iv.pt, _fadd(max(lam0, lam1), poly), True, lam1)

    def _tail_sq(self, E: arb_mat, bound_needed: float | None) -> float | None:
        """Certified ``lambda_max(E^T P E)/lambda_min(P)``, or None if it cannot meet the need."""
        if not self.nu > 0:
            return None if bound_needed is not None else _INF
        T = E.transpose() * self.P * E
        Tf = _to_float(T)
        Tf = 0.5 * (Tf + Tf.T)
        wV = _eigh(Tf)
        if wV is None:
            return (
                None if bound_needed is not None else _up(arb(_frobenius_upper(T)) / arb(self.nu))
            )
        est = float(wV[0][-1])
        if bound_needed is not None and est / self.nu > bound_needed * (1.0 - 1e-9):
            return None
        mu = _lmax_upper(T, est, float(np.linalg.norm(Tf)))
        val = _up(arb(mu) / arb(self.nu))
        if bound_needed is not None and val > bound_needed:
            return None
        return val

    def _expm_arb(self, t: float | arb) -> tuple[arb_mat, arb_mat]:
        """Enclosures of ``E = e^{At}`` and ``S = E^T E``, at raised precision if needed.

        Arb's scaling and squaring loses a constant factor of relative accuracy per
        squaring when ``A`` is far from normal, i.e. accuracy falls polynomially in
        ``||A|| t``; doubling the precision (up to 16 times) restores it.  The test
        is on ``tr S = ||E||_F^2`` (one scalar), a heuristic: soundness never depends
        on it, only the width of the balls does.
        """
        ta = t if isinstance(t, arb) else arb(t)
        prec = self.prec
        E = (self.Aa * ta).exp()
        S = E.transpose() * E
        for _ in range(4):
            tr = S.trace()
            if tr.rad() <= self.exp_rtol * abs(tr.mid()):
                break
            prec *= 2
            with _precision(prec):
                E = (self.Aa * ta).exp()
            S = E.transpose() * E
        return E, S

    def _fderivs(self, t: float) -> tuple[float, float, float]:
        """Float guesses of ``f, f', f''`` for ``f(t) = lambda_max(S(t))`` (no proof)."""
        E, _ = self._expm_arb(t)
        Ef = _to_float(E)
        A = self.A
        S = Ef.T @ Ef
        wV = _eigh(S)
        if wV is None:
            return -_INF, 0.0, 0.0
        w, V = wV
        v = V[:, -1]
        lam = float(w[-1])
        S1 = A.T @ S + S @ A
        S2 = A.T @ S1 + S1 @ A
        S1v = S1 @ v
        f1 = float(v @ S1v)
        f2 = float(v @ S2 @ v)
        for i in range(len(w) - 1):
            gap = lam - float(w[i])
            if gap > 1e-14 * max(abs(lam), 1e-300):
                f2 += 2.0 * float(V[:, i] @ S1v) ** 2 / gap
        return lam, f1, f2

    def _refine(self, t0: float, lo: float, hi: float) -> None:
        """Safeguarded Newton search of a local maximum of ``f`` in ``[lo, hi]``; certify it.

        ``f'(t) = v^T S_1 v`` and ``f'' = v^T S_2 v + 2 sum_i (u_i^T S_1 v)^2/(lambda_1 -
        lambda_i)`` (eigenvalue perturbation theory) in floats; a bisection step on the
        sign of ``f'`` replaces every Newton step that leaves the bracket.  Only the
        final point matters, and it is certified in arb.
        """
        lo = max(lo, 0.0)
        if not hi > lo:
            return
        t = min(max(t0, lo), hi)

        def converged(t: float, tn: float, lo: float, hi: float) -> bool:
            return abs(tn - t) <= 4e-16 * max(abs(t), 1e-300) or hi - lo <= 1e-15 * max(hi, 1e-300)

        best_t, _, _ = newton_max(self._fderivs, t, lo, hi, 60, converged)
        E, S = self._expm_arb(best_t)
        Sf = _to_float(S)
        wV = _eigh(0.5 * (Sf + Sf.T))
        lo_sq = _rayleigh_lower(S, wV[1][:, -1]) if wV is not None else -_INF
        self.refinements += 1
        if lo_sq > self.lower_sq:
            self.lower_sq = lo_sq
            self.t_peak = best_t
        self.refined_sq = self.lower_sq

    # ---- driver -------------------------------------------------------------------

    def setup(self) -> bool:
        """Certificates (Hurwitz, kappa(P), log-norm); True if ``mu2(A) <= 0`` is proved."""
        self._lyapunov()
        B = self.Aa + self.AT
        if _coeffs_nonneg(B, strict=False):
            return True
        lam = _lmax_upper(B)
        self.mu_plus = max(lam / 2.0, 0.0)  # >= max(mu2(A), 0)
        return lam <= 0.0

    def run(self) -> TransientEnclosure:
        """The enclosure: log-norm shortcut, else sweep (phase A), local refinement of the
        lower bound, branch and bound (phase B) and the final certification of the pair."""
        if self.setup():
            return TransientEnclosure(
                lower=1.0,
                upper=1.0,
                t_peak=0.0,
                rel_width=0.0,
                intervals=0,
                t_tail=0.0,
                method="Lyapunov-certified Hurwitz; log-norm mu2(A) <= 0 proved in arb, so "
                "||e^{At}|| <= e^{mu2 t} <= 1 = ||e^{A 0}||",
            )
        tau0, hmax, hmin = self._steps()
        intervals, tail_sq, t_tail, complete = self._sweep(tau0, hmax)
        # ---- local refinement of the lower bound near the best grid point
        tb = self.t_peak
        step = hmax
        for iv in intervals:
            if iv.a <= tb <= iv.a + iv.h:
                step = iv.h
                break
        self._refine(tb, tb - step, min(tb + step, t_tail))
        final_U, searched = self._branch_and_bound(intervals, tail_sq, t_tail, hmin)
        return self._result(final_U, t_tail, complete and searched)

    def _steps(self) -> tuple[float, float, float]:
        """``(tau0, hmax, hmin)``: the first step (a power of two below ``1/(8 ||A||)``), the
        largest (about 1/16 of the slowest time constant) and the smallest step of the grid."""
        nA = float(np.linalg.norm(self.A))
        eig = np.linalg.eigvals(self.A)
        slow = float(np.min(np.abs(eig.real)))
        slow = max(slow, 1e-12 * nA)
        tau0 = 2.0 ** math.floor(math.log2(0.125 / max(nA, 1e-300)))
        hmax_target = (1.0 / slow) / 16.0
        m = max(0, math.floor(math.log2(max(hmax_target / tau0, 1.0))))
        m = min(m, 900)
        return tau0, tau0 * 2.0**m, tau0 * 2.0**-60

    def _sweep(self, tau0: float, hmax: float) -> tuple[list[_Interval], float, float, bool]:
        """Phase A: bound intervals forward (steps doubling up to ``hmax``) until the Lyapunov
        tail bound is below the lower bound; ``(intervals, tail_sq, t_tail, complete)``."""
        intervals: list[_Interval] = []
        ta = arb(0)
        pt, E = self._new_point(ta)
        h = tau0
        runmax = 0.0
        while True:
            # [0, h] is covered by the intervals already bounded when h <= t
            G = runmax if (pt.t >= h and runmax > 0.0) else _INF
            iv = self._bound(pt, h, G, tight=False)
            intervals.append(iv)
            runmax = max(runmax, iv.U)
            ta = ta + arb(h)
            pt, E = self._new_point(ta)
            assert E is not None  # no S_prev: e^{At} is computed afresh
            # lambda_max(E^T P E)/lambda_min(P) >= ||E||^2: no use trying before ||E|| < lower
            val = self._tail_sq(E, self.lower_sq) if pt.est < self.lower_sq else None
            if val is not None:
                return intervals, val, _up(ta), True
            if self.count >= self.max_intervals:
                val = self._tail_sq(E, None)
                return intervals, _INF if val is None else val, _up(ta), False
            if h < hmax and 2.0 * h <= pt.t:
                h = 2.0 * h

    def _branch_and_bound(
        self, intervals: list[_Interval], tail_sq: float, t_tail: float, hmin: float
    ) -> tuple[float, bool]:
        """Phase B: split the interval of the largest upper bound until every bound is within
        ``rtol`` of the lower bound; ``(the largest upper bound left, complete)``."""
        heap: list[tuple[float, int, _Interval]] = []
        disc = tail_sq  # max of the upper bounds of everything no longer in the heap
        serial = 0

        def thr_split() -> float:
            return self.lower_sq * (1.0 + 0.5 * self.rtol) ** 2

        def thr_stop() -> float:
            return self.lower_sq * (1.0 + self.rtol) ** 2

        def offer(iv: _Interval) -> None:
            nonlocal disc, serial
            if iv.U <= thr_split():
                disc = max(disc, iv.U)
            else:
                serial += 1
                heapq.heappush(heap, (-iv.U, serial, iv))

        for iv in intervals:
            offer(iv)
        final_U = disc
        while heap:
            negU, _, iv = heapq.heappop(heap)
            U = -negU
            # every interval left in the heap has an upper bound <= U
            final_U = max(U, disc)
            if U <= thr_stop():
                break
            G = final_U  # a proved bound of sup_t ||e^{At}||^2, hence of rho(h)
            if not iv.tight:
                offer(self._tighten(iv, G))
                final_U = disc
                continue
            if self.count >= self.max_intervals or iv.h <= hmin:
                return final_U, False
            h2 = 0.5 * iv.h
            ptm = self._new_point(iv.pt.ta + arb(h2), iv.pt.S, h2)[0]
            # convexity of s -> lambda_max(S0 + s S1): the midpoint value is below the chord
            hint = _fadd(0.5 * iv.pt.lam0, 0.5 * iv.lam1) if iv.pt.lam0 is not None else None
            offer(self._bound(iv.pt, h2, G, tight=False, lam1_hint=hint))
            offer(self._bound(ptm, h2, G, tight=False))
            final_U = disc
            if (
                self.lower_sq > self.refined_sq * (1.0 + 0.125 * self.rtol)
                and self.refinements < 12
            ):
                tb = self.t_peak
                self._refine(tb, tb - 2 * h2, min(tb + 2 * h2, t_tail))
        return final_U, True

    def _result(self, final_U: float, t_tail: float, complete: bool) -> TransientEnclosure:
        """The enclosure, with the pair ``(t_peak, lower)`` certified once more from
        ``e^{A t_peak}`` itself and the bounds rounded outward."""
        _, Sp = self._expm_arb(self.t_peak)
        Spf = _to_float(Sp)
        wV = _eigh(0.5 * (Spf + Spf.T))
        rec = _rayleigh_lower(Sp, wV[1][:, -1]) if wV is not None else -_INF
        if rec >= 1.0:
            self.lower_sq = rec
        else:  # cannot happen for a certified grid point; fall back to t = 0 (norm 1)
            self.lower_sq, self.t_peak = 1.0, 0.0
        lower = _down(arb(self.lower_sq).sqrt())
        upper = _up(arb(max(final_U, self.lower_sq)).sqrt())
        rel = _up((arb(upper) - arb(lower)) / arb(lower))
        method = (
            f"Lyapunov-certified Hurwitz (kappa(P) <= {self.kappa:.3g}); branch and "
            f"bound on [0, {t_tail:.4g}] with order-{self.K} Taylor bounds of "
            f"e^(A's) S e^(As) in arb ({self.prec} bits); Lyapunov tail beyond"
        )
        if not complete:
            method += "; stopped at max_intervals (honest, wider enclosure)"
        return TransientEnclosure(
            lower=lower,
            upper=upper,
            t_peak=float(self.t_peak),
            rel_width=max(rel, 0.0),
            intervals=self.count,
            t_tail=float(t_tail),
            method=method,
        )


def _float_guesses(A: Any) -> tuple[np.ndarray, arb_mat | None]:
    """``(float matrix, ball matrix or None)`` of the argument of :func:`transient_peak`,
    validated: a finite real square matrix (floats exact) or a finite ``arb_mat``."""
    if not isinstance(A, arb_mat):
        return _validate_square(A), None
    if A.nrows() != A.ncols() or A.nrows() == 0:
        raise NotHurwitzError(
            f"A: shape ({A.nrows()}, {A.ncols()}); expected a non-empty square (n, n) matrix"
        )
    if not all(e.is_finite() for e in A.entries()):
        raise NotHurwitzError("A: non-finite ball entries; expected a finite real matrix")
    a = _to_float(A)
    if not np.all(np.isfinite(a)):
        raise ScenarioError("A", "entries beyond the float range", "entries of magnitude < 1.8e308")
    return a, A


def _check_options(rtol: Any, prec: Any, max_intervals: Any) -> None:
    """The options of :func:`transient_peak` (field, value, expected range)."""
    if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and 0.0 < rtol <= 0.5):
        raise ScenarioError("rtol", rtol, "a float in (0, 0.5]")
    if not (isinstance(prec, int) and 53 <= prec <= 4096):
        raise ScenarioError("prec", prec, "an integer number of bits in [53, 4096]")
    if not (isinstance(max_intervals, int) and max_intervals >= 1):
        raise ScenarioError("max_intervals", max_intervals, "an integer >= 1")


def _times_mapped_back(enc: TransientEnclosure, e: int) -> TransientEnclosure:
    """The enclosure of ``2^-e A`` as that of ``A``: times scaled by ``2^-e`` (the tail time
    rounded up); raises when the peak time is not representable."""
    t_peak = math.ldexp(enc.t_peak, -e)
    t_tail = enc.t_tail
    if math.isfinite(t_tail):  # rounded up: the tail statement holds beyond it
        t_tail = math.ldexp(enc.t_tail, -e)
        if math.ldexp(t_tail, e) < enc.t_tail:
            t_tail = math.nextafter(t_tail, _INF)
    if enc.t_peak != 0.0 and (
        not math.isfinite(t_peak) or t_peak == 0.0 or math.ldexp(t_peak, e) != enc.t_peak
    ):
        raise ScenarioError(
            "A",
            f"scale 2^{e}",
            "a scale at which the peak time is a normal float (the certified lower bound is "
            f"attained at t = {enc.t_peak!r} * 2^{-e}, which is not representable)",
            "Theorem 1 (2)",
        )
    return dataclasses.replace(
        enc,
        t_peak=t_peak,
        t_tail=t_tail,
        method=enc.method + f"; computed for 2^{-e} A (exact rescaling, times mapped back)",
    )
