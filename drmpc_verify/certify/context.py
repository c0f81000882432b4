"""The arb context of one analysis: the varrho-independent data of a scenario (robot, horizon,
disturbance sup and rate sup, observer error bounds, transient peak) as balls, computed once.

Implements the data of Assumptions 1-2, (15), (22), (32) used by the conditions.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.certify.records import ConditionCheck, Quantity, _ball, _bounds, _flint
from drmpc_verify.paper.observers import ObserverDesign, design_observer, error_matrix_exact
from drmpc_verify.scenario import Reading

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario


# --------------------------------------------------------------------------- context
@dataclass(slots=True)
class _Ctx:
    """ϱ-independent data, as arb balls and floats, computed once per analysis."""

    sc: Scenario
    reading: Reading
    obs: ObserverDesign
    a: Any
    rho: Any
    vr: Any
    T: Any
    delta: Any
    K: Any  # sqrt(k1^2 + k2^2)
    kmin: Any
    eta_decl: Any
    S: Any | None  # sup |d_v| enclosure (None if unknown)
    S_note: str
    D: Any | None  # sup |d_v'| enclosure
    D_note: str
    e0: Any | None  # |e_dv(t0)| bound (dob14) or ||e_d(t0)|| (dob19)
    eta_used: Any
    eta_used_source: str
    peak: Any | None  # sup ||e^{(W-LC)t}|| enclosure (dob19)
    Cnorm: Any | None
    d0norm: Any | None
    edv_sup: Any | None  # bound on sup_t |e_dv(t)|
    edv_note: str
    dhat_sup: Any | None  # upper bound on sup_t |dhat_v(t)|
    quantities: dict[str, Quantity] = field(default_factory=dict)
    ops: Any = None  # the formulas' arithmetic: ARB_OPS (set by _build_ctx)
    static: list[ConditionCheck] = field(default_factory=list)
    checks: list[ConditionCheck] = field(default_factory=list)


def _build_ctx(sc: Scenario, reading: Reading) -> _Ctx:
    """The context of one analysis: the scenario's numbers as balls, then the data of
    Assumption 1 (33), the ``eta`` of Theorem 1, Lemma 1's intervals and the observer's error
    bounds ((15) for DOB (14); (22), (32) for DOB (19)), with their quantities."""
    from drmpc_verify.certify.table import ARB_OPS

    arb = _flint().arb
    k1, k2 = arb(sc.terminal.k1), arb(sc.terminal.k2)
    eta_decl = arb(sc.disturbance.eta)
    obs = design_observer(sc.observer)
    quantities: dict[str, Quantity] = {}
    dist = assumption1_data(sc, quantities)
    dv0 = dist.pop("dv0")
    eta_used, eta_used_source = theorem1_eta(sc, dist["S"], eta_decl, quantities)
    lemma1_intervals(sc, quantities)
    # the observer's own: Proposition 1 (15) for DOB (14), Proposition 2 (22), (32) for DOB (19)
    errors = obs.type.certificate_error_bounds(
        sc, obs, quantities, {"S": dist["S"], "D": dist["D"], "dv0": dv0, "eta_decl": eta_decl}
    )
    return _Ctx(
        ops=ARB_OPS,
        sc=sc,
        reading=reading,
        obs=obs,
        a=arb(sc.robot.a),
        rho=arb(sc.robot.rho),
        vr=arb(abs(sc.reference.vr)),
        T=arb(sc.horizon.T),
        delta=arb(sc.horizon.delta),
        K=(k1 * k1 + k2 * k2).sqrt(),
        kmin=arb(sc.terminal.k_min),
        eta_decl=eta_decl,
        eta_used=eta_used,
        eta_used_source=eta_used_source,
        quantities=quantities,
        **dist,
        **errors,
    )


def assumption1_data(sc: Scenario, quantities: dict[str, Quantity]) -> dict[str, Any]:
    """Assumption 1 data, (33): enclosures of ``sup|d_v|`` (``S``) and ``sup|d_v'|`` (``D``)
    with notes, and ``|d_v(t0)|`` (``dv0``) where known; records their quantities.

    Harmonic model: :func:`~drmpc_verify.rigorous.harmonic.harmonic_sup` on the scenario's
    floats as exact (cos terms as cos, no pi/2 added in floats); constant: exact; bounded:
    only the declared ``eta`` and rate bound.
    """
    arb = _flint().arb
    dist = sc.disturbance
    if dist.model == "harmonic":
        from drmpc_verify.rigorous.harmonic import harmonic_sup, phasor

        terms = [(t.amplitude, t.frequency, t.phase, t.function) for t in dist.terms]
        es = harmonic_sup(terms, derivative=0)
        ed = harmonic_sup(terms, derivative=1)
        S_note = f"sup over t >= 0 of the harmonic model ({es.method})"
        D_note = f"sup over t >= 0 of the derivative ({ed.method})"
        at = f"; attained at t = {es.t_at!r}" if es.t_at is not None else ""
        for name, enc, ref, note in (
            ("disturbance_sup", es, "Assumption 1, (33)", S_note + at),
            ("disturbance_rate_sup", ed, "Proposition 1, (15)", D_note),
        ):
            mid = 0.5 * (enc.lower + enc.upper)
            quantities[name] = Quantity(
                name=name, value=mid, lower=enc.lower, upper=enc.upper, reference=ref, note=note
            )
        # |d_v(t0)|, t0 = 0: sum A fn(phi) in arb (= sum of the Y parts of the phasors)
        acc = arb(0)
        for amp, _c, phi, fn in terms:
            acc += phasor(amp, phi, fn)[1]
        S, D = _ball(es.lower, es.upper), _ball(ed.lower, ed.upper)
        return {"S": S, "S_note": S_note, "D": D, "D_note": D_note, "dv0": abs(acc)}
    if dist.model == "constant":
        assert dist.value is not None  # parse sets the value of a constant disturbance
        S = abs(arb(dist.value))
        quantities["disturbance_sup"] = Quantity.exact(
            "disturbance_sup", abs(dist.value), "Assumption 1"
        )
        quantities["disturbance_rate_sup"] = Quantity.exact("disturbance_rate_sup", 0.0, "(15)")
        S_note, D_note = "constant disturbance", "constant disturbance: d_v' = 0"
        return {"S": S, "S_note": S_note, "D": arb(0), "D_note": D_note, "dv0": S}
    # bounded: only eta and the rate bound are known
    quantities["disturbance_sup"] = Quantity(
        name="disturbance_sup",
        value=None,
        lower=None,
        upper=dist.eta,
        reference="Assumption 1",
        note="bounded model: declared bound only",
    )
    rate = dist.rate_bound
    quantities["disturbance_rate_sup"] = Quantity(
        name="disturbance_rate_sup",
        value=rate,
        lower=None,
        upper=rate,
        reference="(15)",
        note="declared rate bound",
    )
    S_note = "bounded model: only the declared eta is known"
    return {
        "S": None,
        "S_note": S_note,
        "D": arb(rate),
        "D_note": "declared rate bound",
        "dv0": None,
    }


def theorem1_eta(
    sc: Scenario, S: Any | None, eta_decl: Any, quantities: dict[str, Quantity]
) -> tuple[Any, str]:
    """The ``eta`` Theorem 1 is evaluated with: the declared one, or the true ``sup|d_v|``
    where it is known and larger (Assumption 1 then fails); records both quantities."""
    if S is not None and not (S <= eta_decl):
        eta_used = S.max(eta_decl) if hasattr(S, "max") else S
        source = "true sup|d_v| (exceeds the declared eta)"
    else:
        eta_used, source = eta_decl, "declared eta"
    eta = sc.disturbance.eta
    quantities["eta_declared"] = Quantity.exact("eta_declared", eta, "Assumption 1, Sec. VI")
    quantities["eta_used"] = Quantity.of_ball("eta_used", eta_used, "Theorem 1", source)
    return eta_used, source


def lemma1_intervals(sc: Scenario, quantities: dict[str, Quantity]) -> None:
    """Lemma 1's open gain intervals ``(2 q/(1 + s), (1 + s)/(2 p))``, ``s = sqrt(1 - 4 p q)``
    (the roots of ``p k^2 - k + q = 0``), enclosed endpoint by endpoint; empty if ``p q >= 1/4``."""
    arb = _flint().arb
    for i, (p, q) in enumerate(zip(sc.weights.P, sc.weights.Q, strict=True), start=1):
        P_, Q_ = arb(p), arb(q)
        disc = 1 - 4 * P_ * Q_
        name = f"k{i}_interval"
        if not disc > 0:
            quantities[name] = Quantity(
                name=name,
                value=None,
                lower=None,
                upper=None,
                reference="Lemma 1",
                note="empty: p q >= 1/4",
            )
            continue
        sq = disc.sqrt()
        blo, bhi = _bounds(2 * Q_ / (1 + sq)), _bounds((1 + sq) / (2 * P_))
        quantities[name] = Quantity(
            name=name,
            value=[blo[1], bhi[1]],
            lower=[blo[0], bhi[0]],
            upper=[blo[2], bhi[2]],
            reference="Lemma 1",
            note="open interval (lower root, upper root) of p k^2 - k + q = 0; "
            "lower/upper enclose each endpoint",
        )


def _no_error_bounds() -> dict[str, Any]:
    keys = ("peak", "Cnorm", "d0norm", "edv_sup", "dhat_sup", "e0")
    return {**dict.fromkeys(keys), "edv_note": ""}


def proposition1_error_bounds(
    sc: Scenario,
    S: Any | None,
    D: Any | None,
    dv0: Any | None,
    eta_decl: Any,
    quantities: dict[str, Quantity],
) -> dict[str, Any]:
    """DOB (14), Proposition 1: the error of (15) is scalar with pole ``-L1``; bounds on
    ``|e_dv(t0)|``, ``sup_t |e_dv|`` and ``sup_t |dhat_v|``; records the gain and the pole."""
    gain = sc.observer.L1
    assert gain is not None  # a DOB (14) record always carries its gain
    L1 = _flint().arb(gain)
    quantities["observer_gain"] = Quantity.exact("observer_gain", gain, "(16), Sec. VI")
    quantities["observer_eigenvalues"] = Quantity(
        name="observer_eigenvalues",
        value=[[-gain, 0.0]],
        lower=-gain,
        upper=-gain,
        reference="(15): l1 B2 = L1",
        note="error pole of (15); lower/upper enclose the largest real part",
    )
    out = _no_error_bounds()
    if D is not None and dv0 is not None:
        # (15): e' = d' - L1 e, e(t0) = d_v(t0) (dhat(t0) = 0 by Algorithm 1), hence
        # |e(t)| <= e^{-L1 t}|e0| + (1 - e^{-L1 t}) sup|d'|/L1 <= max(|e0|, sup|d'|/L1).
        out["e0"] = dv0
        out["edv_sup"] = dv0.max(D / L1)
        out["edv_note"] = "max(|e_dv(t0)|, sup|d_v'|/L1) from (15) with e_dv(t0) = d_v(t0)"
    elif D is not None:
        out["e0"] = eta_decl
        out["edv_sup"] = eta_decl.max(D / L1)
        out["edv_note"] = "max(eta, sup|d_v'|/L1) from (15), |e_dv(t0)| = |d_v(t0)| <= eta"
    # dhat' = L1 (d_v - dhat), dhat(t0) = 0: a positive-kernel low-pass of d_v.
    out["dhat_sup"] = S if S is not None else eta_decl
    return out


def proposition2_error_bounds(
    sc: Scenario, obs: ObserverDesign, S: Any | None, quantities: dict[str, Quantity]
) -> dict[str, Any]:
    """DOB (19), Proposition 2: ``sup_t ||e^{(W - LC)t}||`` (Theorem 1 (2), (32)), the
    eigenvalues of ``W - L C`` (22), ``||C||``, the exosystem state's norm (Assumption 2) and
    ``sup_t |e_dv| <= ||C|| peak ||d(t0)||``; records their quantities."""
    assert obs.W is not None and obs.C is not None and obs.L is not None
    arb = _flint().arb
    # W - L C exactly (rational), enclosed in arb: the gain as placed exactly (or the
    # scenario's floats), never W - L C rounded in floats
    A = error_matrix_exact(obs)
    out = _no_error_bounds()
    out["peak"], pk_lo, pk_hi, pk_note = _peak_enclosure(A)
    quantities["transient_peak"] = _peak_quantity(
        "transient_peak", pk_lo, pk_hi, "Theorem 1 (2), (32)", pk_note
    )
    L = [float(x) for x in obs.L]
    quantities["observer_gain"] = Quantity.exact(
        "observer_gain", L, "(22), Algorithm 1", f"gain source: {obs.gain_source}"
    )
    quantities["observer_eigenvalues"] = _eigenvalue_quantity(
        "observer_eigenvalues",
        A,
        "(22)",
        "eigenvalues of W - L C (midpoints); lower/upper enclose "
        "the largest real part (rigorous, acb eig)",
    )
    poles = [[z.real, z.imag] for z in obs.requested_poles]
    quantities["requested_poles"] = Quantity(
        name="requested_poles", value=poles, lower=None, upper=None, reference="Algorithm 1, step 1"
    )
    Cv = [arb(c) for c in obs.C]
    out["Cnorm"] = Cnorm = sum((c * c for c in Cv), arb(0)).sqrt()
    _, d0norm = _exo_norm_arb(sc)
    if d0norm is not None:
        out["d0norm"] = out["e0"] = d0norm
        quantities["exosystem_state_norm"] = Quantity.of_ball(
            "exosystem_state_norm",
            d0norm,
            "Assumption 2, (18)",
            "||d(t)|| of the exosystem state generating the disturbance (constant in t)",
        )
        # e_d(t0) = d(t0) (dhat(t0) = 0), |e_dv| = |C e^{At} e_d(t0)| <= ||C|| peak ||d0||.
        if out["peak"] is not None:  # None: W - L C proved not Hurwitz, e_d unbounded
            out["edv_sup"] = edv_sup = Cnorm * out["peak"] * d0norm
            out["edv_note"] = "||C|| sup_t||e^{(W-LC)t}|| ||d(t0)|| from (22) with e_d(t0) = d(t0)"
            if S is not None:
                out["dhat_sup"] = S + edv_sup
    if sc.observer.printed_L is not None:
        _printed_gain_quantities(sc, obs, quantities)
    return out


def _eigenvalue_quantity(name: str, A: Any, reference: str, note: str) -> Quantity:
    """The eigenvalues of ``A`` (midpoints) with ``[lower, upper]`` enclosing the largest real
    part (:func:`_eig_enclosure`)."""
    re_max, eigs = _eig_enclosure(A)
    return Quantity(
        name=name, value=eigs, lower=re_max[0], upper=re_max[2], reference=reference, note=note
    )


def _peak_quantity(name: str, lo: float, hi: float, reference: str, note: str) -> Quantity:
    """A transient peak ``[lo, hi]`` (value: the midpoint, ``None`` when unbounded)."""
    value = 0.5 * (lo + hi) if math.isfinite(hi) else None
    return Quantity(name=name, value=value, lower=lo, upper=hi, reference=reference, note=note)


def _exo_norm_arb(sc: Scenario) -> tuple[str, Any]:
    """``(status, ||d(t0)||)`` in arb: per frequency, ``|sum A e^{i phi}| / ||C_i||``.

    ``status`` is ``"in"`` when the disturbance is generated by (18) with the observer's
    frequencies (every other frequency's merged phasor is exactly zero), ``"out"`` when some
    other frequency's phasor is certainly nonzero, ``"unknown"`` when a cancellation cannot be
    decided; the norm is None unless ``"in"``.  Phasors come from
    :func:`~drmpc_verify.rigorous.harmonic.phasor` (cos terms by exact identities).
    """
    from drmpc_verify.rigorous.harmonic import phasor

    fl = _flint()
    arb = fl.arb
    if sc.disturbance.model != "harmonic":
        return "out", None
    freqs = list(sc.observer.frequencies)
    acc: dict[float, list[Any]] = {c: [arb(0), arb(0)] for c in freqs}
    for t in sc.disturbance.terms:
        if t.amplitude == 0.0:
            continue
        X, Y = phasor(t.amplitude, t.phase, t.function)
        if t.frequency == 0.0:
            X = arb(0)  # a constant term is Y = A fn(phi) alone
        slot = acc.setdefault(t.frequency, [arb(0), arb(0)])
        slot[0] += X
        slot[1] += Y
    status = "in"
    for c, (X, Y) in acc.items():
        if c in freqs or (X.is_zero() and Y.is_zero()):
            continue
        if X.contains(0) and Y.contains(0):
            status = "unknown"
        else:
            return "out", None
    if status != "in":
        return status, None
    tot = arb(0)
    for i, c in enumerate(freqs):
        re, im = acc[c]
        g2 = arb(sc.observer.C[2 * i]) ** 2 + arb(sc.observer.C[2 * i + 1]) ** 2
        tot += (re * re + im * im) / g2
    return "in", tot.sqrt()


def _peak_enclosure(A: list[list[Any]]) -> tuple[Any, float, float, str]:
    """``(ball, lower, upper, note)`` for ``sup_t ||e^{At}||`` of an exact rational matrix.

    :func:`~drmpc_verify.rigorous.transient.transient_peak` on the arb enclosure of ``A``;
    if the Hurwitz property cannot be proven there, the eigenvector bound (32) at adaptive
    precision (:func:`~drmpc_verify.rigorous.matrix.eigvec_peak_bound`); else ``[1, inf]``
    (conditions using the peak are then ``inconclusive``).  Proved instability gives
    ``None`` (``observer.hurwitz`` fails).
    """
    from drmpc_verify.errors import ScenarioError
    from drmpc_verify.rigorous.matrix import (
        HurwitzUnprovenError,
        NotHurwitzError,
        eigvec_peak_bound,
    )
    from drmpc_verify.rigorous.transient import transient_peak

    arb = _flint().arb
    unbounded = arb(1, math.inf)
    try:
        enc = transient_peak(
            _flint().arb_mat([[arb(q.numerator) / arb(q.denominator) for q in row] for row in A])
        )
    except HurwitzUnprovenError as exc:
        why = str(exc)
    except NotHurwitzError as exc:
        return None, math.nan, math.inf, f"not Hurwitz: {exc}"
    except ScenarioError as exc:
        why = str(exc)
    else:
        return (
            _ball(enc.lower, enc.upper),
            enc.lower,
            enc.upper,
            f"sup_t ||e^{{(W-LC)t}}||_2, attained (lower) at t = {enc.t_peak!r}; "
            f"relative width {enc.rel_width:.2e}; {enc.method}",
        )
    ub = eigvec_peak_bound(A)
    if ub is None:
        return unbounded, 1.0, math.inf, f"no upper bound proved ({why})"
    return (
        _ball(1.0, ub),
        1.0,
        ub,
        f"branch and bound unavailable ({why}); upper = ||R||_F ||R^-1||_F from a rigorous "
        "eigenvector enclosure at adaptive precision, the bound (32); lower = ||e^{A 0}|| = 1",
    )


def _eig_enclosure(A: Any) -> tuple[tuple[float, float, float], list[list[float]]]:
    """Rigorous enclosure of max Re(eig(A)) and the eigenvalue midpoints.

    ``A`` is an exact rational matrix (list of lists of Fraction), a float matrix (exact)
    or an ``arb_mat``; ``acb_mat.eig`` at adaptive precision
    (:func:`~drmpc_verify.rigorous.matrix.eigenvalue_enclosure`).  When the eigenvalues
    cannot be isolated, the enclosure is ``(-inf, nan, inf)`` (no verdict).
    """
    from drmpc_verify.rigorous.matrix import eigenvalue_enclosure

    ev = eigenvalue_enclosure(A)
    if ev is None:
        return (-math.inf, math.nan, math.inf), []
    res = [_bounds(z.real) for z in ev]
    lo = max(r[0] for r in res)
    i = int(np.argmax([r[1] for r in res]))
    top = max(r[2] for r in res)
    lst = sorted([[float(z.real.mid()), float(z.imag.mid())] for z in ev])
    return (lo, res[i][1], top), lst


def _printed_gain_quantities(
    sc: Scenario, obs: ObserverDesign, quantities: dict[str, Quantity]
) -> None:
    """Eigenvalues of ``W - L_printed C`` and, where stable, its transient peak (Sec. VI)."""
    assert obs.W is not None and obs.C is not None and obs.L is not None
    Lp = np.asarray(sc.observer.printed_L, dtype=float)
    Ap = error_matrix_exact(dataclasses.replace(obs, L=Lp, L_exact=None))  # exact, not floats
    q = _eigenvalue_quantity(
        "printed_gain_eigenvalues", Ap, "Sec. VI", "eigenvalues of W - L_printed C"
    )
    quantities["printed_gain_eigenvalues"] = q
    if q.upper < 0:
        _, lo, hi, note = _peak_enclosure(Ap)
        quantities["transient_peak_printed_gain"] = _peak_quantity(
            "transient_peak_printed_gain", lo, hi, "Sec. VI, Theorem 1 (2)", note
        )
