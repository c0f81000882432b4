"""DOB (19) gain search: pole placement over patterns and speeds (``place_search``) and the
LMI design (``lmi_search``), each candidate with its certified transient peak (Theorem 1 (2), (32)).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.design.model import (
    POLE_PATTERNS,
    _progress_none,
)
from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.jsonio import jsonable

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario


# =========================================================================== DOB (19) gain
@dataclass(frozen=True, slots=True, kw_only=True)
class ObserverCandidate:
    """One DOB (19) gain considered by the search, with its certified transient peak.

    Attributes
    ----------
    method : {"place", "lmi", "scenario"}
        How the gain was found.  ``"lmi"`` with ``alpha == 0`` is the LMI's closed-form
        solution ``P = I``, ``L = lambda C^T`` (``kappa = 1``).
    label : str
        Short description (pattern and scale, or alpha).
    L : tuple of float
        The gain (2m,).
    requested_poles, achieved_poles : tuple of complex
        Requested (placement only) and achieved eigenvalues of ``W - L C``.
    decay_rate : float
        ``-max Re eig(W - L C)`` (floating point).
    peak_lower, peak_upper, t_peak : float
        Certified enclosure of ``sup_t ||e^{(W-LC)t}||_2`` (:func:`transient_peak`).
    pattern, scale : str, float or None
        Pole pattern and pole-scaling factor (placement).
    alpha, kappa, kappa_checked, lmi_status : float, float, float, str or None
        LMI: decay rate, the solver's ``kappa`` (peak bound ``sqrt(kappa)``), ``cond(P)`` of
        the returned ``P`` when ``(W-LC)^T P + P (W-LC) <= 0`` was verified (else None), status.
    """

    method: str
    label: str
    L: tuple[float, ...]
    achieved_poles: tuple[complex, ...]
    decay_rate: float
    peak_lower: float
    peak_upper: float
    t_peak: float
    requested_poles: tuple[complex, ...] = ()
    pattern: str | None = None
    scale: float | None = None
    alpha: float | None = None
    kappa: float | None = None
    kappa_checked: float | None = None
    lmi_status: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The candidate as a JSON-safe dictionary (one key per field).

        Returns
        -------
        dict
            Complex poles and non-finite numbers under the package's JSON rule.
        """
        return {
            "method": self.method,
            "label": self.label,
            "L": list(self.L),
            "requested_poles": jsonable(list(self.requested_poles)),
            "achieved_poles": jsonable(list(self.achieved_poles)),
            "decay_rate": jsonable(self.decay_rate),
            "peak_lower": jsonable(self.peak_lower),
            "peak_upper": jsonable(self.peak_upper),
            "t_peak": jsonable(self.t_peak),
            "pattern": self.pattern,
            "scale": jsonable(self.scale),
            "alpha": jsonable(self.alpha),
            "kappa": jsonable(self.kappa),
            "kappa_checked": jsonable(self.kappa_checked),
            "lmi_status": self.lmi_status,
        }


def _exo(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    from drmpc_verify.paper.observers import exosystem_W

    return exosystem_W(sc.observer.frequencies), np.asarray(sc.observer.C, dtype=float)


def _ref_speed(sc: Scenario) -> float:
    """Speed of scale 1: mean |pole| of the scenario's poles, else the largest frequency."""
    if sc.observer.poles:
        return float(np.mean([abs(z) for z in sc.observer.poles]))
    return float(max(sc.observer.frequencies))


def _pattern(sc: Scenario, name: str) -> np.ndarray | None:
    """Unit pole pattern (mean modulus 1)."""
    n = 2 * sc.observer.m
    if name == "scenario":
        if not sc.observer.poles:
            return None
        z = np.asarray(sc.observer.poles, dtype=complex)
    elif name == "butterworth":
        # conjugate pairs built explicitly (exact conjugates), plus -1 when n is odd
        th = math.pi / 2 + (2 * np.arange(n // 2) + 1) * math.pi / (2 * n)
        half = np.exp(1j * th)
        z = np.concatenate([half, np.conj(half)] + ([np.array([-1.0 + 0j])] if n % 2 else []))
    elif name == "real":
        z = -np.arange(1, n + 1, dtype=float) + 0j
    else:
        raise OptionError("pole pattern", name, list(POLE_PATTERNS))
    return z / np.mean(np.abs(z))


def _candidate(
    method: str, label: str, L: np.ndarray, W: np.ndarray, C: np.ndarray, rtol: float, **kw: Any
) -> ObserverCandidate | None:
    from drmpc_verify.rigorous.matrix import NotHurwitzError
    from drmpc_verify.rigorous.transient import transient_peak

    A = W - np.outer(L, C)
    ev = np.linalg.eigvals(A)
    if not np.all(np.isfinite(ev)) or float(np.max(ev.real)) >= 0:
        return None
    try:
        enc = transient_peak(A, rtol=rtol)
    except NotHurwitzError:
        return None
    return ObserverCandidate(
        method=method,
        label=label,
        L=tuple(float(x) for x in L),
        achieved_poles=tuple(sorted((complex(z) for z in ev), key=lambda z: (z.real, z.imag))),
        decay_rate=float(-np.max(ev.real)),
        peak_lower=float(enc.lower),
        peak_upper=float(enc.upper),
        t_peak=float(enc.t_peak),
        **kw,
    )


def _place_candidate(
    sc: Scenario, pattern: str, scale: float, rtol: float
) -> ObserverCandidate | None:
    from drmpc_verify.paper.observers import place_gain

    W, C = _exo(sc)
    shape = _pattern(sc, pattern)
    if shape is None:
        return None
    poles = shape * scale * _ref_speed(sc)
    try:
        L = place_gain(W, C, list(poles))
    except (ScenarioError, np.linalg.LinAlgError):
        return None
    req = tuple(sorted((complex(z) for z in poles), key=lambda z: (z.real, z.imag)))
    return _candidate(
        "place",
        f"{pattern} poles x{scale:.4g}",
        L,
        W,
        C,
        rtol,
        requested_poles=req,
        pattern=pattern,
        scale=float(scale),
    )


def _float_peak(A: np.ndarray) -> float:
    """Floating-point estimate of ``sup_t ||e^{At}||_2`` (ranking only, never reported as a bound).

    Samples ``e^{At} = V e^{Lambda t} V^-1`` on a time grid covering 14 time constants of the
    slowest mode, then densely around the best sample.
    """
    ev, V = np.linalg.eig(A)
    a = float(-np.max(ev.real))
    if not a > 0:
        return math.inf
    if np.linalg.cond(V) > 1e10:
        import scipy.linalg

        def batch(ts: np.ndarray) -> np.ndarray:
            return np.array([np.linalg.norm(scipy.linalg.expm(A * float(t)), 2) for t in ts])

        n1, n2 = 300, 30
    else:
        Vi = np.linalg.inv(V)

        def batch(ts: np.ndarray) -> np.ndarray:
            E = ((V[None, :, :] * np.exp(np.outer(ts, ev))[:, None, :]) @ Vi[None, :, :]).real
            lam = np.linalg.eigvalsh(np.swapaxes(E, 1, 2) @ E)
            return np.sqrt(np.maximum(lam[:, -1], 0.0))

        n1, n2 = 600, 200
    ts = np.linspace(0.0, 14.0 / a, n1)
    vals = batch(ts)
    j = int(np.argmax(vals))
    fine = np.linspace(ts[max(j - 1, 0)], ts[min(j + 1, n1 - 1)], n2)
    return float(max(np.max(vals), np.max(batch(fine)), 1.0))


def place_search(
    sc: Scenario,
    *,
    patterns: Sequence[str] | None = None,
    scales: Sequence[float] | None = None,
    refine: int = 12,
    rtol: float = 1e-6,
    certify_all: bool = False,
    min_decay: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[ObserverCandidate], list[dict[str, Any]]]:
    """DOB (19) gains by pole placement over pole patterns and speeds, with certified peaks.

    Parameters
    ----------
    sc : Scenario
        A DOB (19) scenario (its exosystem (18) and, for the ``"scenario"`` pattern, its poles).
    patterns : sequence of str, optional
        Subset of :data:`POLE_PATTERNS`; each is normalised to mean pole modulus 1 and scaled
        by ``scale * s_ref`` with ``s_ref`` the mean ``|pole|`` of the scenario's poles (so
        scale 1 of the ``"scenario"`` pattern is the scenario's own design).
    scales : sequence of float, optional
        Pole-scaling factors (default: 13 factors from 1/8 to 8).
    refine : int
        Golden-section steps on ``log(scale)`` around each pattern's best grid point.
    certify_all : bool
        Enclose the peak of every grid point (for maps).  Otherwise a floating-point
        estimate ranks the scales and only each pattern's best scale is enclosed.
    min_decay : float, optional
        Rank only gains with ``-max Re eig(W - LC) >= min_decay`` [1/s].
    rtol : float, optional
        Requested relative width ``(upper - lower)/lower`` of each certified peak enclosure
        (:func:`~drmpc_verify.rigorous.transient.transient_peak`), ``1e-6`` by default.
    progress : callable, optional
        Called with a one-line text before each evaluation (the progress lines of ``design``).

    Returns
    -------
    candidates : list of ObserverCandidate
        Certified candidates (their ``peak_lower``/``peak_upper`` are certified).
    sweep : list of dict
        The floating-point ranking data (``pattern``, ``scale``, ``peak_estimate``).

    Notes
    -----
    Implements step 1 of Algorithm 1 with the transient peak of (22) (Theorem 1 (2)) in
    the objective: the candidates' peaks come from
    :func:`~drmpc_verify.rigorous.transient.transient_peak`.
    """
    W, C = _exo(sc)
    ref = _ref_speed(sc)
    patterns = (
        list(patterns)
        if patterns is not None
        else [p for p in POLE_PATTERNS if p != "scenario" or sc.observer.poles]
    )
    scales = list(scales) if scales is not None else list(np.geomspace(0.125, 8.0, 13))
    prog = progress or _progress_none
    out: list[ObserverCandidate] = []
    sweep: list[dict[str, Any]] = []
    est = _PlacementEstimate(sc, W, C, ref, min_decay, sweep)
    for pi, pat in enumerate(patterns):
        if _pattern(sc, pat) is None:
            continue
        head = f"design: placement {pat} ({pi + 1}/{len(patterns)})"
        prog(head)
        if certify_all:
            vals = _certified_row(sc, pat, scales, rtol, min_decay, out, prog, head)
        else:
            vals = [est(pat, float(s)) for s in scales]
        if not np.isfinite(vals).any():
            continue
        j = int(np.argmin(vals))
        s_best = _golden_refine(functools.partial(est.at_log, pat), scales, vals, j, refine)
        cand = _place_candidate(sc, pat, s_best, rtol)
        if cand is not None and not any(c.label == cand.label for c in out):
            out.append(cand)
    return out, sweep


class _PlacementEstimate:
    """Float peak estimate of the gain placed at ``pattern x scale x s_ref`` (ranking only).

    Each evaluation is recorded in ``sweep``; a gain slower than ``min_decay`` ranks ``inf``.
    """

    def __init__(
        self,
        sc: Scenario,
        W: np.ndarray,
        C: np.ndarray,
        ref: float,
        min_decay: float | None,
        sweep: list[dict[str, Any]],
    ) -> None:
        self.sc, self.W, self.C, self.ref = sc, W, C, ref
        self.min_decay, self.sweep = min_decay, sweep

    def __call__(self, pat: str, s: float) -> float:
        from drmpc_verify.paper.observers import place_gain

        W, C = self.W, self.C
        shape = _pattern(self.sc, pat)
        try:
            L = place_gain(W, C, list(np.asarray(shape) * s * self.ref))
        except (ScenarioError, np.linalg.LinAlgError):
            return math.inf
        A = W - np.outer(L, C)
        v = _float_peak(A)
        dec = float(-np.max(np.linalg.eigvals(A).real))
        self.sweep.append(
            {"pattern": pat, "scale": float(s), "peak_estimate": v, "decay_rate": dec}
        )
        return v if (self.min_decay is None or dec >= self.min_decay) else math.inf

    def at_log(self, pat: str, x: float) -> float:
        """The estimate at the scale ``e^x``."""
        return self(pat, math.exp(x))


def _certified_row(
    sc: Scenario,
    pat: str,
    scales: Sequence[float],
    rtol: float,
    min_decay: float | None,
    out: list[ObserverCandidate],
    prog: Callable[[str], None],
    head: str,
) -> list[float]:
    """The certified peak of every scale of ``pat`` (candidates appended to ``out``)."""
    row = []
    for si, s in enumerate(scales):
        prog(f"{head} scale {si + 1}/{len(scales)}")
        cand = _place_candidate(sc, pat, float(s), rtol)
        if cand is not None:
            out.append(cand)
            row.append(
                cand.peak_upper if min_decay is None or cand.decay_rate >= min_decay else math.inf
            )
        else:
            row.append(math.inf)
    return row


def _golden_refine(
    f: Callable[[float], float],
    scales: Sequence[float],
    vals: Sequence[float],
    j: int,
    refine: int,
) -> float:
    """Golden-section steps on ``f(log s)`` between the neighbours of grid point ``j``.

    Returns the best scale seen (``scales[j]`` unless a refined one is strictly better).
    """
    s_best = float(scales[j])
    if refine <= 0:
        return s_best
    lo = math.log(scales[max(j - 1, 0)])
    hi = math.log(scales[min(j + 1, len(scales) - 1)])
    g = (math.sqrt(5.0) - 1.0) / 2.0
    memo: dict[float, float] = {}

    def fm(x: float) -> float:
        if x not in memo:
            memo[x] = f(x)
        return memo[x]

    for _ in range(refine):
        c_, d_ = hi - g * (hi - lo), lo + g * (hi - lo)
        if fm(c_) <= fm(d_):
            hi = d_
        else:
            lo = c_
    x_best = min(memo, key=memo.get) if memo else math.log(s_best)  # type: ignore[arg-type]
    if memo and memo[x_best] < vals[j]:
        s_best = math.exp(x_best)
    return s_best


def lmi_search(
    sc: Scenario,
    *,
    alphas: Sequence[float] | None = None,
    rtol: float = 1e-6,
    include_dissipative: bool = True,
    certify_all: bool = True,
    min_decay: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[ObserverCandidate]:
    """DOB (19) gains from the LMI ``P W + W^T P - Y C - C^T Y^T + 2 alpha P <= 0``.

    For each decay rate ``alpha``: find ``P > 0``, ``Y`` with the LMI and
    ``I <= P <= kappa I``, minimising ``kappa`` (cvxpy + Clarabel); ``L = P^{-1} Y``.  Then
    ``||e^{(W-LC)t}|| <= sqrt(kappa) e^{-alpha t}``.  The solver's answer is only a candidate:
    a status other than ``optimal`` (e.g. ``optimal_inaccurate``) discards it, the peak is
    enclosed by :func:`~drmpc_verify.rigorous.transient.transient_peak`, and ``kappa_checked`` is
    ``cond(P)`` when ``(W-LC)^T P + P (W-LC) <= 0`` holds for the returned ``P``.

    At ``alpha = 0`` the LMI is solved in closed form: ``P = I``, ``Y = lambda C^T`` gives
    ``W + W^T - 2 lambda C^T C = -2 lambda C^T C <= 0`` (W is skew) and ``kappa = 1``, its
    lower limit; ``lambda`` is chosen to maximise the decay rate (rounded to a dyadic number
    so that ``W - L C`` is exact in floating point when ``C`` is).

    With ``certify_all=False`` only the alpha = 0 gain and the alpha > 0 gain with the smallest
    floating-point peak estimate (among those with decay rate ``>= min_decay``, if given) are
    enclosed (and returned); the others are ranked only.

    Parameters
    ----------
    sc : Scenario
        A DOB (19) scenario (its exosystem (18)).
    alphas : sequence of float, optional
        Decay rates ``alpha`` (1/s) of the LMI; default 7 rates from ``s_ref/64`` to ``2 s_ref``
        (``s_ref`` the mean ``|pole|`` of the scenario's poles), plus ``min_decay`` when given.
    rtol : float, optional
        As in :func:`place_search`.
    include_dissipative : bool, optional
        Also return the closed-form ``alpha = 0`` gain ``L = lambda C^T`` (``True`` by default).
    certify_all : bool, optional
        Enclose the peak of every gain (``True`` by default).
    min_decay : float, optional
        Required decay rate ``-max Re eig(W - LC)`` (1/s) for the ranked gains.
    progress : callable, optional
        As in :func:`place_search`.

    Returns
    -------
    list of ObserverCandidate
        The certified candidates.

    Notes
    -----
    Implements a convex design of the gain of (22) for Theorem 1 (2).
    """
    from drmpc_verify._extras import require

    cp = require("cvxpy", "the LMI observer search of `design`")
    require("clarabel", "the LMI observer search of `design`")

    W, C = _exo(sc)
    ref = _ref_speed(sc)
    alphas = list(alphas) if alphas is not None else list(ref * np.geomspace(1 / 64, 2.0, 7))
    if min_decay is not None and min_decay > 0 and min_decay not in alphas:
        alphas.append(float(min_decay))  # the least peak bound for exactly the required rate
    prog = progress or _progress_none
    out: list[ObserverCandidate] = []
    if include_dissipative:
        prog("design: LMI alpha = 0 (closed form)")
        cand = _dissipative_candidate(W, C, ref, rtol)
        if cand is not None:
            out.append(cand)
    pending = _lmi_gains(cp, W, C, alphas, prog)
    if not certify_all and pending:
        pending = _best_estimate(pending, W, C, min_decay)
    return out + _lmi_candidates(pending, W, C, rtol)


def _lmi_candidates(
    pending: list[_Pending], W: np.ndarray, C: np.ndarray, rtol: float
) -> list[ObserverCandidate]:
    """The LMI gains with their certified peaks (those that enclose)."""
    out: list[ObserverCandidate] = []
    for alpha, L, kv, kchk, status in pending:
        cand = _candidate(
            "lmi",
            f"alpha = {alpha:.4g}",
            L,
            W,
            C,
            rtol,
            alpha=alpha,
            kappa=kv,
            kappa_checked=kchk,
            lmi_status=status,
        )
        if cand is not None:
            out.append(cand)
    return out


def _dissipative_candidate(
    W: np.ndarray, C: np.ndarray, ref: float, rtol: float
) -> ObserverCandidate | None:
    """The closed-form ``alpha = 0`` gain ``L = lambda C^T`` with the fastest decay (kappa = 1)."""
    c2 = float(C @ C)

    def decay(lam: float) -> float:
        return float(-np.max(np.linalg.eigvals(W - lam * np.outer(C, C)).real))

    lo, hi = math.log(ref * 1e-3 / c2), math.log(ref * 1e3 / c2)
    xs = np.linspace(lo, hi, 41)
    j = int(np.argmax([decay(math.exp(x)) for x in xs]))
    a_, b_ = xs[max(j - 1, 0)], xs[min(j + 1, 40)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(40):
        c_, d_ = b_ - g * (b_ - a_), a_ + g * (b_ - a_)
        if decay(math.exp(c_)) >= decay(math.exp(d_)):
            b_ = d_
        else:
            a_ = c_
    lam = math.exp(0.5 * (a_ + b_))
    lam_d = max(round(lam * 64.0), 1) / 64.0
    lam = lam_d if decay(lam_d) >= 0.99 * decay(lam) else lam
    return _candidate(
        "lmi",
        f"alpha = 0: L = {lam:g} C^T (P = I, kappa = 1)",
        lam * C,
        W,
        C,
        rtol,
        alpha=0.0,
        kappa=1.0,
        kappa_checked=1.0,
        lmi_status="closed form",
    )


_Pending = tuple[float, np.ndarray, float, "float | None", str]


def _lmi_gains(
    cp: Any, W: np.ndarray, C: np.ndarray, alphas: Sequence[float], prog: Callable[[str], None]
) -> list[_Pending]:
    """``(alpha, L, kappa, kappa_checked, status)`` of each LMI the solver solves optimally."""
    n = W.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, 1))
    kap = cp.Variable()
    al = cp.Parameter(nonneg=True)
    Cm = C.reshape(1, -1)
    M = P @ W + W.T @ P - Y @ Cm - Cm.T @ Y.T + 2 * al * P
    prob = cp.Problem(
        cp.Minimize(kap), [P >> np.eye(n), P << kap * np.eye(n), 0.5 * (M + M.T) << 0]
    )
    pending: list[tuple[float, np.ndarray, float, float | None, str]] = []
    for i, alpha in enumerate(alphas):
        prog(f"design: LMI alpha {i + 1}/{len(alphas)}")
        al.value = float(alpha)
        try:
            prob.solve(solver=cp.CLARABEL)
        except (cp.error.SolverError, ValueError):
            continue
        if prob.status != cp.OPTIMAL or P.value is None or Y.value is None:
            continue
        Pv = 0.5 * (P.value + P.value.T)
        try:
            L = np.linalg.solve(Pv, Y.value).ravel()
        except np.linalg.LinAlgError:
            continue
        A = W - np.outer(L, C)
        lyap = A.T @ Pv + Pv @ A
        evP = np.linalg.eigvalsh(Pv)
        kchk = (
            float(evP[-1] / evP[0])
            if evP[0] > 0 and float(np.max(np.linalg.eigvalsh(0.5 * (lyap + lyap.T)))) <= 0
            else None
        )
        pending.append((float(alpha), L, float(kap.value), kchk, str(prob.status)))
    return pending


def _best_estimate(
    pending: list[_Pending], W: np.ndarray, C: np.ndarray, min_decay: float | None
) -> list[_Pending]:
    """The LMI gain with the smallest float peak estimate (decay rate ``>= min_decay``)."""
    est = []
    for _a, L_, *_r in pending:
        A_ = W - np.outer(L_, C)
        dec = float(-np.max(np.linalg.eigvals(A_).real))
        est.append(_float_peak(A_) if min_decay is None or dec >= min_decay else math.inf)
    return [pending[int(np.argmin(est))]] if np.isfinite(est).any() else []


def _choose_observer(
    cands: Sequence[ObserverCandidate], min_decay: float | None
) -> ObserverCandidate | None:
    ok = [c for c in cands if min_decay is None or c.decay_rate >= min_decay]
    if not ok:
        return None
    return min(ok, key=lambda c: (c.peak_upper, -c.decay_rate))
