"""Rigorous enclosures of the supremum of harmonic signals (Assumption 1, (33)).

Assumption 1 bounds the disturbance, ``|d_v(t)| <= eta``; Proposition 1 and
Theorem 2 need ``sup |d_v'|``.  For the harmonic model of Sec. VI,
``d(t) = sum_i A_i sin(c_i t + phi_i)`` (e.g. (33)), :func:`harmonic_sup` returns a
certified interval ``[lower, upper]`` for ``sup_{t >= 0} |d^{(m)}(t)|``, ``m = 0, 1``.
Every bound is computed in ball arithmetic (python-flint ``arb``); floats only
guess where the maximum is.  The float inputs are taken as exact numbers.

Method
------
1. Terms of equal frequency are merged exactly: ``sum_i A_i sin(c t + phi_i) =
   X sin(c t) + Y cos(c t)`` with ``X = sum A_i cos(phi_i)``, ``Y = sum A_i sin(phi_i)``.
   The derivative maps ``(X, Y) -> (-c Y, c X)``; frequency 0 is a constant.
2. Frequencies are grouped into commensurability classes: ``c_j`` joins a class of
   fundamental ``w`` when the *exact* rational ``c_j / w`` (floats are rationals)
   equals its ``Fraction.limit_denominator(10**6)`` and the new fundamental
   ``gcd(w, c_j)`` keeps every harmonic number below ``2000``.
3. One class (periodic signal).  With ``t = 2 pi u / w`` the signal is a
   trigonometric polynomial in ``u`` of period 1, evaluated with ``sin_pi/cos_pi``
   at exact dyadic ``u`` (so ``pi`` never enters a grid point).  Branch and bound
   over ``[0, 1]``: on an interval of width ``h`` centred at ``u_c``,
   ``|f(u)| <= |f(u_c)| + |f'(u_c)| h/2 + M2 h^2/8`` with
   ``M2 = sum_i (2 pi k_i)^2 sqrt(X_i^2 + Y_i^2) >= sup|f''|``.  The lower bound is a
   certified evaluation at the reported float time ``t_at`` (located by a
   safeguarded Newton search).
4. Several classes (quasi-periodic signal).  ``upper = max_s sum_k sup(s f_k)``
   (``s = +-1``) is an upper bound for any phases.  For the lower bound: the exact
   ratio of the fundamentals of the classes merged so far and the next class is
   ``a/b`` in lowest terms, so the times at which the first group is at its
   certified near-maximum meet every phase of the next class within ``T_k/(2b)``;
   the next class then loses at most ``|f_k'| T_k/(2b) + M2_k (T_k/(2b))^2/2``.
   The supremum is approached at times of order ``b T``; ``t_at`` is not reported.
   This is rigorous for the literal float frequencies; for frequencies meant as
   irrational numbers (``sqrt(2)``) the same number is the Kronecker supremum.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from flint import arb

from drmpc_verify.errors import ScenarioError
from drmpc_verify.jsonio import fields_dict
from drmpc_verify.rigorous._newton import newton_max
from drmpc_verify.rigorous.arb import down, precision, up

__all__ = ["SupEnclosure", "harmonic_sup", "phasor"]

_PREC = 128
#: largest denominator accepted when testing two frequencies for commensurability
_MAX_DEN = 10**6
#: largest harmonic number inside one class (bounds the cost of the branch and bound)
_MAX_HARMONIC = 2000
#: budget of interval evaluations per branch and bound
_MAX_EVALS = 200000
_INF = math.inf


@dataclass(frozen=True, slots=True, kw_only=True)
class SupEnclosure:
    """Certified enclosure of ``sup_{t >= 0} |d^{(m)}(t)|`` of a harmonic signal.

    Attributes
    ----------
    lower : float
        Certified lower bound of the supremum (rounded down).
    upper : float
        Certified upper bound of the supremum (rounded up).
    t_at : float or None
        Float time with ``|d^{(m)}(t_at)| >= lower`` (certified), or None when the
        supremum is only approached at very large times (quasi-periodic signal).
    method : str
        How the enclosure was proved.
    periodic : bool
        True if the signal is periodic (one commensurability class).

    Notes
    -----
    Implements ``sup |d_v|`` of Assumption 1 (and ``sup |d_v'|``) for (33).
    """

    lower: float
    upper: float
    t_at: float | None
    method: str
    periodic: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the fields (plain numbers and strings)."""
        return fields_dict(self)


def phasor(A: float, phi: float, function: str = "sin") -> tuple[arb, arb]:
    """Ball enclosures of ``(X, Y)`` with ``A fn(c t + phi) = X sin(c t) + Y cos(c t)``.

    Parameters
    ----------
    A, phi : float
        Amplitude and phase, taken as exact.
    function : {"sin", "cos"}

    Returns
    -------
    (arb, arb)
        ``sin``: ``(A cos phi, A sin phi)``; ``cos``: ``(-A sin phi, A cos phi)``.

    Notes
    -----
    The cos -> sin conversion uses the exact identities ``cos(x) = sin(x + pi/2)``, i.e.
    ``cos(phi + pi/2) = -sin(phi)``, ``sin(phi + pi/2) = cos(phi)``: no ``pi/2`` is ever added
    to a phase (in floats that rounds; for a phase of ``1e10`` it moved ``sup|d_v|`` of (33)
    by 5e-13).  Arb's ``sin_cos`` reduces an exact argument modulo ``2 pi`` with as many bits
    of ``pi`` as its exponent needs, so huge phases stay accurate.
    """
    s, co = arb(phi).sin_cos()
    a = arb(A)
    if function == "cos":
        return -a * s, a * co
    return a * co, a * s


def harmonic_sup(
    terms: Sequence[tuple[float, float, float] | tuple[float, float, float, str]],
    *,
    derivative: int = 0,
    rtol: float = 1e-9,
) -> SupEnclosure:
    """Certified enclosure of ``sup_{t>=0} |d^{(m)}(t)|``, ``d = sum_i A_i sin(c_i t + phi_i)``.

    Parameters
    ----------
    terms : sequence of (A, c, phi) or (A, c, phi, function)
        Amplitude, angular frequency ``c >= 0`` and phase of each term (floats, taken
        as exact), and ``function`` in {"sin", "cos"} (default "sin"); ``c = 0`` is the
        constant ``A fn(phi)``.  (33) is ``[(0.0024, 2.5, 1.0), (0.0019, 1.25, 0.0, "cos")]``
        (pass cos terms as such: a phase shifted by ``pi/2`` in floats is not the same signal).
    derivative : {0, 1}, optional
        ``m``: bound the signal (0) or its time derivative (1).
    rtol : float, optional
        Requested relative width ``(upper - lower)/lower`` (periodic case).

    Returns
    -------
    SupEnclosure
        ``lower <= sup_{t>=0} |d^{(m)}(t)| <= upper``.

    Raises
    ------
    ScenarioError
        If a term is malformed, a frequency is negative, or an option is out of range.

    Notes
    -----
    Implements ``sup |d_v|`` of Assumption 1 for (33) and ``sup |d_v'|`` used with (15).
    The proof is described in the module docstring.
    """
    tl = _validate(terms, derivative, rtol)
    with _precision(_PREC):
        return _harmonic_sup(tl, int(derivative), float(rtol))


# --------------------------------------------------------------------------- helpers


_precision, _up, _down = precision, up, down


def _frac_gcd(a: Fraction, b: Fraction) -> Fraction:
    """Greatest common divisor of two positive rationals (``a, b`` are integer multiples)."""
    return Fraction(
        math.gcd(a.numerator * b.denominator, b.numerator * a.denominator),
        a.denominator * b.denominator,
    )


def _arb_frac(x: Fraction) -> arb:
    return arb(x.numerator) / arb(x.denominator)


class _Class:
    """A commensurability class: ``f(t) = sum_i X_i sin(k_i w t) + Y_i cos(k_i w t)``."""

    def __init__(self, c: float, X: arb, Y: arb) -> None:
        self.w = Fraction(c)
        self.members: list[tuple[float, arb, arb]] = [(c, X, Y)]

    def try_add(self, c: float, X: arb, Y: arb) -> bool:
        r = Fraction(c) / self.w
        if r.limit_denominator(_MAX_DEN) != r:
            return False
        w = _frac_gcd(self.w, Fraction(c))
        ks = [Fraction(ci) / w for ci, _, _ in self.members] + [Fraction(c) / w]
        if max(ks) > _MAX_HARMONIC:
            return False
        self.w = w
        self.members.append((c, X, Y))
        return True

    def harmonics(self) -> list[tuple[int, arb, arb]]:
        out = []
        for c, X, Y in self.members:
            k = Fraction(c) / self.w
            assert k.denominator == 1
            out.append((int(k), X, Y))
        return out


class _PeriodicBB:
    """Branch and bound for ``sup_u s(f(u) + const)`` (or ``|.|``) over one period ``u in [0,1]``.

    ``f(u) = sum_i X_i sin(2 pi k_i u) + Y_i cos(2 pi k_i u)``.
    """

    def __init__(
        self, harm: list[tuple[int, arb, arb]], const: arb, mode: str, rtol: float
    ) -> None:
        self.harm = harm
        self.const = const
        self.mode = mode  # "abs", "max" (sup f) or "min" (sup -f)
        self.rtol = rtol
        two_pi = 2 * arb.pi()
        M2 = arb(0)
        for k, X, Y in harm:
            M2 += (two_pi * k) ** 2 * (X * X + Y * Y).nonnegative_part().sqrt()
        self.M2 = M2
        self.evals = 0
        self.best_lo = -_INF
        self.best_u: arb = arb(0)
        self.kmax = max(k for k, _, _ in harm)
        self.Xf = [(k, float(X.mid()), float(Y.mid())) for k, X, Y in harm]
        self.cf = float(const.mid())

    def eval(self, u: arb) -> tuple[arb, arb]:
        """Enclosures of ``g(u)`` and ``g'(u)`` where ``g = f + const`` (``-f - const`` for min)."""
        f = self.const
        d = arb(0)
        two_pi = 2 * arb.pi()
        for k, X, Y in self.harm:
            s, c = arb.sin_cos_pi(2 * k * u)
            f = f + X * s + Y * c
            d = d + (two_pi * k) * (X * c - Y * s)
        if self.mode == "min":
            return -f, -d
        return f, d

    def value_lower(self, g: arb) -> arb:
        return abs(g) if self.mode == "abs" else g

    def interval_upper(self, uc: arb, h: arb) -> float:
        self.evals += 1
        g, d = self.eval(uc)
        v = self.value_lower(g)
        lo = _down(v)
        if lo > self.best_lo:
            self.best_lo, self.best_u = lo, uc
        return _up(v + abs(d) * h / 2 + self.M2 * h * h / 8)

    # float guesses (no proof)
    def _f(self, u: float) -> tuple[float, float, float]:
        f, d1, d2 = self.cf, 0.0, 0.0
        for k, X, Y in self.Xf:
            a = 2 * math.pi * k
            s, c = math.sin(a * u), math.cos(a * u)
            f += X * s + Y * c
            d1 += a * (X * c - Y * s)
            d2 -= a * a * (X * s + Y * c)
        if self.mode == "min":
            return -f, -d1, -d2
        if self.mode == "abs" and f < 0:
            return -f, -d1, -d2
        return f, d1, d2

    def newton(self, u0: float, half: float) -> float:
        """Float guess of a local maximum of ``g`` in ``[u0 - half, u0 + half]`` (no proof)."""

        def converged(u: float, un: float, lo: float, hi: float) -> bool:
            return abs(un - u) <= 1e-16 * max(1.0, abs(u))

        best_u, best_f, u = newton_max(self._f, u0, u0 - half, u0 + half, 40, converged)
        f, _, _ = self._f(u)
        if f > best_f:
            best_u = u
        return best_u

    def run(self) -> tuple[float, float, arb, bool]:
        """Returns ``(lower, upper, u_best, complete)``; ``g(u_best) >= lower`` is certified."""
        n0 = 16
        while n0 < 8 * self.kmax:
            n0 *= 2
        h = arb(1) / n0  # exact dyadic
        heap: list[tuple[float, int, arb, arb]] = []
        serial = 0
        for j in range(n0):
            uc = (arb(j) + arb(0.5)) * h
            U = self.interval_upper(uc, h)
            serial += 1
            heap.append((-U, serial, uc, h))
        heapq.heapify(heap)
        # refine the lower bound near the best grid point
        ub = float(self.best_u.mid())
        us = self.newton(ub, float(h.mid()))
        g, _ = self.eval(arb(us))
        lo = _down(self.value_lower(g))
        if lo > self.best_lo:
            self.best_lo, self.best_u = lo, arb(us)
        disc = -_INF
        complete = True
        final = -_INF

        def tol() -> float:
            return self.rtol * max(abs(self.best_lo), 1e-300)

        while heap:
            negU, _, uc, hh = heapq.heappop(heap)
            U = -negU
            final = max(U, disc)
            if U <= self.best_lo + tol():
                break
            if self.evals >= _MAX_EVALS:
                complete = False
                break
            h2 = hh / 2
            for c in (uc - h2 / 2, uc + h2 / 2):
                Uc = self.interval_upper(c, h2)
                if Uc <= self.best_lo + 0.5 * tol():
                    disc = max(disc, Uc)
                else:
                    serial += 1
                    heapq.heappush(heap, (-Uc, serial, c, h2))
            final = disc
        else:
            final = disc
        return self.best_lo, max(final, self.best_lo), self.best_u, complete


# --------------------------------------------------------------------------- public API


def _validate(terms: Any, derivative: Any, rtol: Any) -> list[tuple[float, float, float, str]]:
    if derivative not in (0, 1) or isinstance(derivative, bool):
        raise ScenarioError("derivative", derivative, "0 or 1")
    if not (
        isinstance(rtol, (int, float))
        and not isinstance(rtol, bool)
        and math.isfinite(rtol)
        and 0 < rtol <= 0.5
    ):
        raise ScenarioError("rtol", rtol, "a float in (0, 0.5]")
    try:
        seq = list(terms)
    except TypeError:
        raise ScenarioError(
            "terms", terms, "a sequence of (A, c, phi) or (A, c, phi, 'sin'|'cos') tuples", "(33)"
        ) from None
    out = []
    for i, term in enumerate(seq):
        try:
            items = list(term)
            fn = "sin"
            if len(items) == 4:
                fn = items.pop()
            if fn not in ("sin", "cos"):
                raise ValueError(fn)
            A, c, phi = (float(x) for x in items)
        except (TypeError, ValueError):
            raise ScenarioError(
                f"terms[{i}]",
                term,
                "a tuple (A, c, phi) of three real numbers, optionally with 'sin' or 'cos'",
                "(33)",
            ) from None
        if not (math.isfinite(A) and math.isfinite(c) and math.isfinite(phi)):
            raise ScenarioError(f"terms[{i}]", term, "finite A, c, phi", "(33)")
        if c < 0:
            raise ScenarioError(
                f"terms[{i}].c", c, ">= 0 (write A sin(-ct+phi) as -A sin(ct-phi))", "(33)"
            )
        out.append((A, c, phi, fn))
    return out


def _eval_signal(groups: dict[float, tuple[arb, arb]], t: float) -> arb:
    ta = arb(t)
    acc = arb(0)
    for c, (X, Y) in groups.items():
        if c == 0.0:
            acc += Y
        else:
            s, co = (arb(c) * ta).sin_cos()
            acc += X * s + Y * co
    return acc


def _harmonic_sup(
    terms: list[tuple[float, float, float, str]], derivative: int, rtol: float
) -> SupEnclosure:
    groups: dict[float, tuple[arb, arb]] = {}
    for A, c, phi, fn in terms:
        dX, dY = phasor(A, phi, fn)
        X, Y = groups.get(c, (arb(0), arb(0)))
        groups[c] = (X + dX, Y + dY)
    if derivative == 1:
        groups = {c: (-arb(c) * Y, arb(c) * X) for c, (X, Y) in groups.items() if c != 0.0}
    groups = {c: XY for c, XY in groups.items() if not (XY[0].is_zero() and XY[1].is_zero())}
    what = "|d'|" if derivative else "|d|"
    if not groups:
        return SupEnclosure(
            lower=0.0,
            upper=0.0,
            t_at=0.0,
            periodic=True,
            method=f"{what} is identically zero (terms cancel exactly)",
        )
    const = groups.get(0.0, (arb(0), arb(0)))[1]
    freqs = sorted(c for c in groups if c != 0.0)
    if not freqs:
        v = abs(const)
        return SupEnclosure(
            lower=_down(v), upper=_up(v), t_at=0.0, periodic=True, method=f"{what} is constant"
        )
    classes: list[_Class] = []
    for c in freqs:
        X, Y = groups[c]
        if not any(cl.try_add(c, X, Y) for cl in classes):
            classes.append(_Class(c, X, Y))

    if len(classes) == 1 and len(classes[0].members) == 1 and const.is_zero():
        # one sinusoid X sin(ct) + Y cos(ct) = R sin(ct + psi): sup = R, at ct + psi = pi/2
        c, X, Y = classes[0].members[0]
        R = (X * X + Y * Y).nonnegative_part().sqrt()
        psi = arb.atan2(Y, X) if not (X.contains(0) and Y.contains(0)) else arb(0)
        period = 2 * arb.pi() / arb(c)
        t_at = float(((arb.pi() / 2 - psi) / arb(c)).mid()) % float(period.mid())
        lower = max(_down(abs(_eval_signal(groups, t_at))), 0.0)
        return SupEnclosure(
            lower=lower,
            upper=_up(R),
            t_at=t_at,
            periodic=True,
            method=f"single sinusoid of frequency {c:.6g} rad/s: sup = "
            "sqrt(X^2 + Y^2) (upper), lower certified at t_at",
        )
    if len(classes) == 1:
        cl = classes[0]
        bb = _PeriodicBB(cl.harmonics(), const, "abs", rtol)
        lo, up, u_best, complete = bb.run()
        w = _arb_frac(cl.w)
        period = 2 * arb.pi() / w
        t_at = float((u_best * period).mid()) % float(period.mid())
        # the reported lower bound is certified at the float t_at itself
        lower = _down(abs(_eval_signal(groups, t_at)))
        ks = [k for k, _, _ in cl.harmonics()]
        method = (
            f"periodic, fundamental w = {float(cl.w):.6g} rad/s (harmonics {ks}); "
            f"branch and bound over one period in arb ({bb.evals} intervals, "
            "|f(u)| <= |f(uc)| + |f'(uc)| h/2 + M2 h^2/8); lower certified at t_at"
        )
        if not complete:
            method += "; evaluation budget exhausted (honest, wider enclosure)"
        return SupEnclosure(
            lower=max(lower, 0.0), upper=up, t_at=t_at, periodic=True, method=method
        )
    return _quasi_periodic(classes, groups, const, rtol)


def _class_sup(cl: _Class, mode: str, rtol: float) -> tuple[arb, arb, arb, arb, arb]:
    """``(lower, upper, t, |f'(t)| bound, M2_t)`` for ``sup s f`` of one class (s = +-1).

    ``t`` is a time at which ``s f(t) >= lower`` (certified), ``M2_t >= sup |f''|`` in
    time units.
    """
    harm = cl.harmonics()
    w = _arb_frac(cl.w)
    M2t = arb(0)
    for k, X, Y in harm:
        M2t += (w * k) ** 2 * (X * X + Y * Y).nonnegative_part().sqrt()
    if len(harm) == 1:
        # a single sinusoid: sup s f = R exactly, attained where f' = 0 exactly
        k, X, Y = harm[0]
        R = (X * X + Y * Y).nonnegative_part().sqrt()
        return R, R, arb(0), arb(0), M2t
    bb = _PeriodicBB(harm, arb(0), mode, rtol)
    lo, up, u_best, _ = bb.run()
    g, d = bb.eval(u_best)
    # d is the derivative in u; in time units d/dt = (w / 2 pi) d/du
    dt = abs(d) * w / (2 * arb.pi())
    return arb(lo), arb(up), u_best, dt, M2t


def _quasi_periodic(
    classes: list[_Class], groups: dict[float, tuple[arb, arb]], const: arb, rtol: float
) -> SupEnclosure:
    best_lo = -_INF
    best_up = -_INF
    denoms: list[int] = []
    for sign, mode in ((1, "max"), (-1, "min")):
        data = [_class_sup(cl, mode, rtol) for cl in classes]
        upper = sum((d[1] for d in data), arb(0)) + sign * const
        lower = data[0][0] + sign * const
        g = classes[0].w
        denoms = []
        for cl, (lo_k, _, _, dk, m2k) in zip(classes[1:], data[1:], strict=True):
            ratio = cl.w / g  # = T_{1..k-1} / T_k = a/b
            b = ratio.denominator
            denoms.append(b)
            eps = arb.pi() / (_arb_frac(cl.w) * b)  # T_k / (2 b)
            dev = dk * eps + m2k * eps * eps / 2
            lower += lo_k - dev
            g = _frac_gcd(g, cl.w)
        best_up = max(best_up, _up(upper))
        best_lo = max(best_lo, _down(lower))
    lo = max(best_lo, 0.0)
    # a certified value at a sampled float time can beat a weak lattice bound
    # (rationally dependent classes): then the lower bound is attained at t_at
    t_s, v_s = _sample_best(groups, [float(cl.w) for cl in classes])
    t_at = None
    if v_s > lo:
        lo, t_at = v_s, t_s
    ws = ", ".join(f"{float(cl.w):.6g}" for cl in classes)
    dens = ", ".join(str(b) if b < 10**9 else f"~1e{len(str(b)) - 1}" for b in denoms)
    method = (
        f"quasi-periodic: {len(classes)} commensurability classes (fundamentals {ws} "
        f"rad/s); upper = sum of the class suprema (valid for any phases); "
    )
    if t_at is None:
        method += (
            f"lower = lattice bound, rigorous for the literal float frequencies (exact "
            f"ratio denominators {dens}): approached only at times of order "
            f"denominator x period, so t_at=None; equals the Kronecker supremum when "
            f"the frequencies are rationally independent"
        )
    else:
        method += (
            f"lower certified at the sampled time t_at (the lattice bound, with ratio "
            f"denominators {dens}, was weaker: classes may be rationally dependent)"
        )
    return SupEnclosure(lower=lo, upper=max(best_up, lo), t_at=t_at, periodic=False, method=method)


def _sample_best(groups: dict[float, tuple[arb, arb]], ws: list[float]) -> tuple[float, float]:
    """Best float-sampled time over a few slow periods, certified in arb: ``(t, lower)``."""
    import numpy as np

    T = 2 * math.pi / min(ws) * 64
    fast = max(c for c in groups)
    n = int(min(200000, max(4096, 16 * T * fast / (2 * math.pi))))
    t = np.linspace(0.0, T, n)
    v = np.zeros_like(t)
    for c, (X, Y) in groups.items():
        v += float(X.mid()) * np.sin(c * t) + float(Y.mid()) * np.cos(c * t)
    i = int(np.argmax(np.abs(v)))
    ts = float(t[i])
    return ts, max(_down(abs(_eval_signal(groups, ts))), 0.0)
