"""Hypothesis strategies for DRMPC designs, disturbances and initial states.

Public, so that users can write their own properties::

    from hypothesis import given
    from drmpc_verify.falsify.strategies import certified_scenarios

    @given(certified_scenarios(duration=2.0))
    def test_my_claim(sc):
        ...

Design of the strategies
------------------------
* **Certified by construction, not by filtering.**  :func:`certified_scenarios`
  draws the structural parameters (weights with ``p q < 1/4``, gains inside
  Lemma 1's open interval, observer, horizon), then a disturbance whose bound
  ``eta`` is a fraction of the largest ``varrho`` that Lemma 3 and Lemma 4 can
  admit (:func:`varrho_ceiling`, closed form), then ``varrho`` inside
  ``analyse(sc, eps=eps0).feasible_varrho`` (``eps0`` the smallest ``eps`` that
  Lemma 3 (2) and Lemma 4 admit half-way between ``eta``'s lower bound and the
  ceiling, so the set is not empty; fixing ``eps`` also skips the certificate's
  witness search, 5x faster) and ``eps`` inside
  ``analyse(sc, varrho=varrho).feasible_eps``.  The final design is certified
  again (``analyse(...).verdict == "holds"``); a design that is not (the interval
  end points are found by bisection on midpoints, so a value drawn very close to
  one may land outside) is rejected with ``assume``, which is rare.
* **Shrinking towards readable cases.**  Discrete choices are ``sampled_from``
  lists ordered simple-first (the paper's value first, then round numbers);
  positions inside an interval are fractions that shrink to ``1/2`` (the middle
  of the interval), then to round percentages.
* Only the readings under which a design can be certified are drawn by
  default: ``tightening = "symmetric"`` (the shift reading makes Remark 2 fail for
  every ``varrho > 0``) and ``lambda_r = "tightened"`` (the literal reading makes
  (13) leave the tightened set (26) for every ``varrho > 0``).  See
  ``drmpc-verify certify``.

Initial states for which Problem 1 is feasible at ``t0`` are checked with the
OCP (:func:`feasible_at_t0`): by default by running the scenario's closed loop,
whose first step solves Problem 1 at ``t0`` (the run is cached and reused by the
properties, so one OCP is built per example); or by building the OCP alone
(cached per design: the OCP does not depend on the initial state, the
disturbance or the observer).
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Sequence
from typing import Any

from hypothesis import assume
from hypothesis import strategies as st

from drmpc_verify.paper.observers import Observer, design_observer, observer_type, observer_types
from drmpc_verify.scenario import Scenario, preset

__all__ = [
    "fractions",
    "round_values_in",
    "gains",
    "weights",
    "horizons",
    "varrho_ceiling",
    "harmonic_disturbances",
    "bounded_disturbances",
    "constant_disturbances",
    "disturbances",
    "certified_scenarios",
    "follower_poses",
    "with_feasible_start",
    "follower_offsets",
    "harmonic_certifiable",
    "cached_ocp",
    "in_class_disturbance",
    "feasible_at_t0",
    "PAPER_HORIZON",
    "SHORT_HORIZONS",
]

#: The paper's (T, delta).
PAPER_HORIZON = (4.0, 0.05)
#: Horizons with fewer steps, for fast closed-loop properties (simple first).
SHORT_HORIZONS = ((2.0, 0.1), (2.0, 0.05), (3.0, 0.1), (4.0, 0.1))

_SIMPLE_FRACTIONS = (0.5, 0.25, 0.75, 0.1, 0.9)


def fractions(lo_pct: int = 1, hi_pct: int = 99) -> st.SearchStrategy[float]:
    """A position in an interval, as a fraction that shrinks to 1/2, then to round percentages.

    Parameters
    ----------
    lo_pct, hi_pct : int, optional
        Range (inclusive) of the percentages drawn after the simple fractions (1 and 99).
    """
    return st.one_of(
        st.sampled_from(_SIMPLE_FRACTIONS), st.integers(lo_pct, hi_pct).map(lambda i: i / 100.0)
    )


def round_values_in(
    lo: float,
    hi: float,
    *,
    first: Sequence[float] = (),
    steps: Sequence[float] = (1.0, 0.5, 0.1, 0.05, 0.01),
    limit: int = 60,
    open_interval: bool = True,
) -> list[float]:
    """Round numbers inside ``(lo, hi)``, coarse grid first (a simple-first ``sampled_from`` list).

    ``first`` values (e.g. the paper's) come first when they lie inside; then the multiples of
    each of ``steps`` (coarse to fine) until ``limit`` values are found; ``open_interval=False``
    includes the ends.  Never empty: the midpoint when no grid value is inside.
    """

    def inside(x: float) -> bool:
        return (lo < x < hi) if open_interval else (lo <= x <= hi)

    out: list[float] = [float(x) for x in first if inside(float(x))]
    for s in steps:
        k0 = math.floor(lo / s)
        k1 = math.ceil(hi / s)
        for k in range(k0, k1 + 1):
            x = round(k * s, 10)
            if inside(x) and x not in out:
                out.append(x)
        if len(out) >= limit:
            break
    if not out:
        out.append(0.5 * (lo + hi))
    return out[:limit]


def gains(p: float, q: float, *, first: Sequence[float] = (1.2,)) -> st.SearchStrategy[float]:
    """Terminal gains inside Lemma 1's open interval for weights ``p``, ``q`` (round values first).

    Notes
    -----
    Implements the gain condition of Lemma 1 through
    :func:`drmpc_verify.paper.terminal.gain_interval`.
    """
    from drmpc_verify.paper.terminal import gain_interval

    iv = gain_interval(p, q)
    if iv is None:
        return st.nothing()
    return st.sampled_from(round_values_in(iv[0], iv[1], first=first))


@st.composite
def weights(
    draw: Any, *, paper_first: bool = True
) -> tuple[tuple[float, float], tuple[float, float]]:
    """``(P, Q)`` diagonals with ``p_i q_i < 1/4`` (Lemma 1), the paper's ``(0.4, 0.2)`` first.

    ``paper_first=False`` puts 0.2 first instead of the paper's input weight 0.4 of (10).
    """
    ps = (0.4, 0.2, 0.5, 1.0, 0.1) if paper_first else (0.2, 0.4, 0.5, 1.0, 0.1)
    qs = (0.2, 0.1, 0.4, 0.05)
    P1 = draw(st.sampled_from(ps))
    P2 = draw(st.sampled_from((P1,) + tuple(x for x in ps if x != P1)))
    Q1 = draw(st.sampled_from([q for q in qs if P1 * q < 0.2]))
    Q2 = draw(st.sampled_from([Q1] + [q for q in qs if q != Q1 and P2 * q < 0.2]))
    assume(P2 * Q2 < 0.2)
    return (P1, P2), (Q1, Q2)


def horizons(
    choices: Sequence[tuple[float, float]] = (PAPER_HORIZON,) + SHORT_HORIZONS,
) -> st.SearchStrategy[tuple[float, float]]:
    """``(T, delta)`` pairs (s) of Problem 1 from ``choices``, simple (first) first."""
    return st.sampled_from(list(choices))


def varrho_ceiling(sc: Scenario) -> float:
    """Largest ``varrho`` for which some ``eps`` satisfies (28) and Lemmas 3 and 4 (closed form).

    For the design ``sc`` (``a``, ``vr``, ``T``, ``delta``, gains, ``lambda_r`` reading):
    with ``lambda_r`` in the tightened reading, ``r(varrho) = (a - varrho -
    sqrt(2)|vr|)/||k||`` is affine; the smallest admissible ``eps`` is
    ``r max(e^{-k delta}, 1 - delta/T)`` (Lemma 4, Lemma 3 (2)), and Lemma 3 (1)
    then reads ``varrho <= alpha r(varrho)`` with
    ``alpha = e^{-aT}(1 - max(e^{-k delta}, 1 - delta/T))/delta``, so
    ``varrho_max = alpha (a - sqrt(2)|vr|) / (||k|| + alpha)``.  Under the literal
    reading, ``r = (a - varrho)(1 - lam)/||k||`` with ``lam = sqrt(2)|vr|/a`` gives
    ``varrho_max = alpha a (1 - lam) / (||k|| + alpha (1 - lam))``.
    """
    a, vr = sc.robot.a, abs(sc.reference.vr)
    T, delta = sc.horizon.T, sc.horizon.delta
    K = sc.terminal.k_norm
    c = 1.0 - max(math.exp(-sc.terminal.k_min * delta), 1.0 - delta / T)
    alpha = math.exp(-a * T) * c / delta
    if sc.reading.lambda_r == "tightened":
        return max(alpha * (a - math.sqrt(2.0) * vr) / (K + alpha), 0.0)
    lam = math.sqrt(2.0) * vr / a
    return max(alpha * a * (1 - lam) / (K + alpha * (1 - lam)), 0.0)


@functools.lru_cache(maxsize=64)
def _peak(obs: Observer) -> float:
    from drmpc_verify.rigorous.transient import transient_peak

    return float(transient_peak(design_observer(obs).A_err).upper)


def _peak_of(sc: Scenario) -> float:
    return _peak(sc.observer)


# --------------------------------------------------------------------------- disturbances
_PHASES = (0.0, 1.0, 0.5, math.pi / 2, math.pi / 4, 2.0, 3.0)
_FREQS = (2.5, 1.25, 1.0, 0.5, 2.0, 5.0)


@st.composite
def harmonic_disturbances(
    draw: Any,
    *,
    eta: float,
    frequencies: Sequence[float] | None = None,
    C: Sequence[float] | None = None,
    max_terms: int = 2,
) -> dict[str, Any]:
    """A harmonic ``d_v`` (the form of (33)) with random amplitudes and phases, inside its class.

    Without ``C`` (DOB (14)): 1 to ``max_terms`` terms with ``sum |A_i| <= eta`` (Assumption 1).
    With the exosystem's ``frequencies`` and output ``C`` (DOB (19)): one term per
    frequency and ``||d|| <= eta / ||C||`` (Assumption 2, which implies
    Assumption 1), ``||d||`` the norm of the exosystem state (18) generating it.
    """
    if frequencies is None:
        n = draw(st.integers(1, max_terms))
        fr = []
        for _ in range(n):
            fr.append(draw(st.sampled_from([f for f in _FREQS if f not in fr])))
    else:
        fr = list(frequencies)
    n = len(fr)
    wts = [draw(st.sampled_from((1, 2, 3, 4))) for _ in range(n)]
    level = draw(fractions(lo_pct=5, hi_pct=100))
    terms = []
    if C is None:
        tot = float(sum(wts))
        amps = [level * eta * w / tot for w in wts]
    else:
        Cn = math.sqrt(sum(c * c for c in C))
        nrm = math.sqrt(sum(w * w for w in wts))
        # term i has exosystem amplitude R_i = A_i / |C_i|; ||d|| = sqrt(sum R_i^2)
        amps = [
            level * eta / Cn * (w / nrm) * math.hypot(C[2 * i], C[2 * i + 1])
            for i, w in enumerate(wts)
        ]
    for A, c in zip(amps, fr, strict=True):
        fn = draw(st.sampled_from(("sin", "cos")))
        ph = draw(st.sampled_from(_PHASES))
        terms.append(
            {"amplitude": float(A), "frequency": float(c), "phase": float(ph), "function": fn}
        )
    return {"model": "harmonic", "eta": float(eta), "terms": terms}


@st.composite
def bounded_disturbances(draw: Any, *, eta: float, rate_max: float | None = None) -> dict[str, Any]:
    """A bounded, slowly varying ``d_v`` (``|d_v| <= eta``, ``|d_v'| <= rate_bound``), by seed.

    The simulator draws the signal from ``seed`` inside both bounds.
    ``rate_bound`` is a fraction of ``rate_max`` (default ``eta``, i.e. a time
    scale of one second).
    """
    rm = eta if rate_max is None else rate_max
    rate = draw(fractions(lo_pct=1, hi_pct=100)) * rm
    seed = draw(st.integers(0, 1000))
    return {"model": "bounded", "eta": float(eta), "rate_bound": float(rate), "seed": int(seed)}


@st.composite
def constant_disturbances(draw: Any, *, eta: float) -> dict[str, Any]:
    """A constant ``d_v = s eta``, ``s`` in ``[-1, 1]`` (``1`` first)."""
    s = draw(
        st.one_of(
            st.sampled_from((1.0, -1.0, 0.5, -0.5, 0.0)),
            st.integers(-100, 100).map(lambda i: i / 100.0),
        )
    )
    return {"model": "constant", "eta": float(eta), "value": float(s * eta)}


def disturbances(
    sc: Scenario,
    *,
    eta: float | None = None,
    models: Sequence[str] | None = None,
    rate_max: float | None = None,
) -> st.SearchStrategy[dict[str, Any]]:
    """Disturbances inside the class of ``sc`` (the ``[disturbance]`` table, as a dict).

    DOB (19): harmonic at the exosystem's frequencies satisfying Assumption 2
    (the only class (19) is designed for).  DOB (14): ``models`` among
    ``"constant"``, ``"bounded"``, ``"harmonic"`` (default: all three, simple first);
    ``eta`` defaults to the scenario's, ``rate_max`` (the largest ``sup|d_v'|``) to ``eta``.
    """
    e = sc.disturbance.eta if eta is None else float(eta)
    if sc.observer.type.applies("assumption2"):  # generated by its exosystem (18)
        return harmonic_disturbances(eta=e, frequencies=sc.observer.frequencies, C=sc.observer.C)
    ms = list(models) if models is not None else ["constant", "bounded", "harmonic"]
    opts = []
    for m in ms:
        if m == "constant":
            opts.append(constant_disturbances(eta=e))
        elif m == "bounded":
            opts.append(bounded_disturbances(eta=e, rate_max=rate_max))
        elif m == "harmonic":
            opts.append(harmonic_disturbances(eta=e))
        else:
            from drmpc_verify.errors import OptionError

            raise OptionError("disturbance model", m, ["constant", "bounded", "harmonic"])
    return st.one_of(*opts)


# --------------------------------------------------------------------------- certified designs
def _as_scenario(base: str | Scenario | None) -> Scenario:
    if base is None:
        return preset("paper-dob14")
    if isinstance(base, Scenario):
        return base
    return preset(base)


_POLES = (
    (-1.0, -2.0, -1.5, -3.0),
    (-2.0, -4.0, -3.0, -6.0),
    (-1.0, -2.0, -3.0, -4.0),
    (-3.0, -4.0, -5.0, -6.0),
)
_L1S = (15.0, 10.0, 20.0, 5.0, 30.0)


# The steps below take ``draw`` and are called in this order by one composite, rather than
# being composites of their own: a composite adds a labelled span to every example, and the
# spans steer Hypothesis' mutator and shrinker, so the same seed would no longer draw (or
# shrink to) the same designs, and the stored counterexamples would not be found again.
@st.composite
def certified_scenarios(
    draw: Any,
    base: str | Scenario | None = None,
    *,
    observers: Sequence[str] | None = None,
    disturbance_models: Sequence[str] | None = None,
    horizon_choices: Sequence[tuple[float, float]] | None = None,
    vary_weights: bool = True,
    vary_gains: bool = True,
    vary_reference: bool = False,
    duration: float | None = None,
    tightening: str = "symmetric",
    lambda_r: str = "tightened",
    eta_fraction: st.SearchStrategy[float] | None = None,
    compensation: str = "held",
) -> Scenario:
    """Designs that the certificate certifies (``analyse(sc).verdict == "holds"``).

    Parameters
    ----------
    base : str or Scenario, optional
        Preset name or scenario providing the robot, reference, initial state and
        the defaults (default ``"paper-dob14"``).
    observers : sequence of str, optional
        Observers to draw from (DOB (19) uses the paper's exosystem, with poles
        drawn from a short list, the paper's first).  Default: both when
        :func:`harmonic_certifiable`, else DOB (14) only.
    disturbance_models : sequence, optional
        For DOB (14); see :func:`disturbances` (default: constant, bounded, and
        harmonic when :func:`harmonic_certifiable`).
    horizon_choices : sequence of (T, delta), optional
        Default: the base's horizon only.
    vary_weights, vary_gains, vary_reference : bool, optional
        Draw ``P``, ``Q`` of (10), the gains of (13) inside Lemma 1's interval, ``vr``, ``wr``
        of (1) (default: the first two); else keep the base's.
    duration : float, optional
        ``simulation.duration`` of the drawn scenario (a multiple of delta).
    tightening, lambda_r : str
        Reading (only the default pair can be certified; see the module notes).
    compensation : str
        Ambiguity D: the certificate's compensation reading (``"held"``, the default, adds
        the repaired conditions) and the compensation the drawn scenario is simulated with.
    eta_fraction : strategy, optional
        Fraction of the admissible ceiling used for ``eta`` (default :func:`fractions`).

    Notes
    -----
    ``varrho`` is drawn inside ``analyse(sc, eps=eps0).feasible_varrho`` and ``eps``
    inside ``analyse(sc, varrho=varrho).feasible_eps`` (module notes).  The follower's
    initial state is the base's; combine with :func:`with_feasible_start` to draw it.
    """
    b = _as_scenario(base)
    d = copy.deepcopy(b.to_dict())
    d.pop("design", None)
    d["reading"] = {"tightening": tightening, "lambda_r": lambda_r, "compensation": compensation}
    _draw_weights_and_gains(draw, d, b, vary_weights=vary_weights, vary_gains=vary_gains)
    hz = draw(horizons(horizon_choices or [(b.horizon.T, b.horizon.delta)]))
    d["horizon"] = {"T": hz[0], "delta": hz[1]}
    if vary_reference:
        d["reference"]["vr"] = draw(st.sampled_from((b.reference.vr, 0.01, 0.02, 0.0)))
        d["reference"]["wr"] = draw(st.sampled_from((b.reference.wr, 0.0, 0.02, 0.1)))
    observers, disturbance_models = _default_space(observers, disturbance_models)
    kind = draw(st.sampled_from(list(observers)))
    iss = observer_type(kind).applies("theorem1.1")  # Theorem 1 (1): the scalar gain L1 of (15)
    d["observer"] = _draw_observer(draw, b, kind, iss)
    dur = float(duration) if duration is not None else b.simulation.duration
    d["simulation"] = {"duration": _round_duration(dur, hz[1])}
    # a placeholder disturbance to build the structural scenario
    d["disturbance"] = {"model": "constant", "eta": 1e-6, "value": 0.0}
    sc0 = Scenario.from_dict(d)
    vmax = varrho_ceiling(sc0)
    assume(vmax > 0)
    frac = draw(eta_fraction if eta_fraction is not None else fractions(lo_pct=5, hi_pct=95))
    d["disturbance"] = _draw_disturbance(draw, sc0, iss, frac * vmax, disturbance_models)
    sc1 = Scenario.from_dict(d)
    varrho, eps = _draw_design_values(draw, sc1, 0.5 * (1.0 + frac) * vmax)
    sc2 = sc1.replace({"design.varrho": float(varrho), "design.eps": float(eps)})
    assume(_analyse(sc2).verdict == "holds")
    return sc2


def _default_space(
    observers: Sequence[str] | None, disturbance_models: Sequence[str] | None
) -> tuple[Sequence[str], Sequence[str]]:
    """The observers and DOB (14) disturbance models drawn from when not given: those the
    certificate can handle in this build (:func:`harmonic_certifiable`)."""
    if observers is None:
        observers = tuple(
            o.name
            for o in observer_types()
            if harmonic_certifiable() or not o.applies("assumption2")
        )
    if disturbance_models is None:
        disturbance_models = (
            ("constant", "bounded", "harmonic")
            if harmonic_certifiable()
            else ("constant", "bounded")
        )
    return observers, disturbance_models


def _draw_weights_and_gains(
    draw: Any, d: dict[str, Any], b: Scenario, *, vary_weights: bool, vary_gains: bool
) -> None:
    """Into ``d``: the weights ``(P, Q)`` and the terminal gains inside Lemma 1's interval
    (kept from ``b`` when not varied, then required to lie inside it)."""
    if vary_weights:
        P, Q = draw(weights())
        d["weights"] = {"P": list(P), "Q": list(Q)}
    P, Q = d["weights"]["P"], d["weights"]["Q"]
    if vary_gains:
        d["terminal"] = {
            "k1": draw(gains(P[0], Q[0], first=(b.terminal.k1,))),
            "k2": draw(gains(P[1], Q[1], first=(b.terminal.k2,))),
        }
    else:
        from drmpc_verify.paper.terminal import gain_interval

        for i, k in enumerate((b.terminal.k1, b.terminal.k2)):
            iv = gain_interval(P[i], Q[i])
            assume(iv is not None and iv[0] < k < iv[1])


def _draw_observer(draw: Any, b: Scenario, kind: str, iss: bool) -> dict[str, Any]:
    """The ``[observer]`` table of type ``kind``: DOB (14)'s gain ``L1`` (the base's first)
    or DOB (19)'s poles (the base's, else the paper's, first) on the paper's exosystem.
    ``iss``: Theorem 1 (1) applies (the scalar gain of (15)), else Theorem 1 (2)."""
    if iss:
        L1 = draw(
            st.sampled_from(
                (b.observer.L1,) + tuple(x for x in _L1S if x != b.observer.L1)
                if b.observer.kind == kind and b.observer.L1
                else _L1S
            )
        )
        return {"type": kind, "L1": L1}
    paper19 = preset("paper-dob19").observer
    o19 = b.observer if b.observer.kind == kind else paper19
    poles = draw(
        st.sampled_from(
            (tuple(z.real for z in o19.poles),)
            + tuple(p for p in _POLES if p != tuple(z.real for z in o19.poles))
        )
    )
    return {
        "type": kind,
        "frequencies": list(o19.frequencies),
        "C": list(o19.C),
        "poles": list(poles),
    }


def _draw_disturbance(
    draw: Any, sc0: Scenario, iss: bool, level: float, models: Sequence[str]
) -> dict[str, Any]:
    """A disturbance in the class of ``sc0``'s observer whose bound is ``level`` (a fraction of
    the ceiling of ``varrho``), itself for DOB (14) (with ``sup|d'| / L1 < eta``, (15)), and
    divided by ``1 + peak`` of ``e^{At}`` for DOB (19) (the transient bound (32))."""
    if iss:
        eta = level
        L1 = sc0.observer.L1
        dist = draw(disturbances(sc0, eta=eta, models=models, rate_max=eta * float(L1)))  # type: ignore[arg-type]
        if dist["model"] == "harmonic":
            D = sum(abs(t["amplitude"] * t["frequency"]) for t in dist["terms"])
            assume(D / float(L1) < eta)  # type: ignore[arg-type]
    else:
        peak = _peak_of(sc0)
        eta = level / (1.0 + peak)
        dist = draw(disturbances(sc0, eta=eta))
    return dist


def _draw_design_values(draw: Any, sc1: Scenario, v_mid: float) -> tuple[float, float]:
    """``varrho`` inside ``analyse(sc1, eps=eps0).feasible_varrho``, then ``eps`` inside
    ``analyse(sc1, varrho=varrho).feasible_eps`` (the module notes).

    ``eps0`` is the ``eps`` at which varrho's feasible set starts at ``v_mid``: Lemma 3 (2) /
    Lemma 4 binding there, half-way between eta's lower bound and the ceiling.
    """
    an = _analyse(sc1, eps=_eps_for(sc1, v_mid))
    feas = an.feasible_varrho
    assume(bool(feas))
    iv = feas[draw(st.integers(0, len(feas) - 1))] if len(feas) > 1 else feas[0]
    f_v = draw(fractions())
    varrho = iv[0] + f_v * (iv[1] - iv[0])
    an2 = _analyse(sc1, varrho=varrho)
    fe = an2.feasible_eps
    assume(bool(fe))
    ie = fe[draw(st.integers(0, len(fe) - 1))] if len(fe) > 1 else fe[0]
    f_e = draw(fractions())
    eps = ie[0] + f_e * (ie[1] - ie[0])
    return varrho, eps


_ANALYSES: dict[tuple[str, float | None, float | None], Any] = {}


def _analyse(sc: Scenario, varrho: float | None = None, eps: float | None = None) -> Any:
    """``analyse`` memoised by scenario digest (shrinking revisits the same designs often)."""
    from drmpc_verify.certify.conditions import analyse

    key = (sc.digest(), varrho, eps)
    if key not in _ANALYSES:
        if len(_ANALYSES) > 2048:
            _ANALYSES.clear()
        _ANALYSES[key] = analyse(sc, varrho=varrho, eps=eps)
    return _ANALYSES[key]


def _eps_for(sc: Scenario, varrho: float) -> float:
    """Smallest ``eps`` that Lemma 3 (2) and Lemma 4 admit at ``varrho``.

    ``eps_min = r max(e^{-k delta}, 1 - delta/T)`` (times ``1 + 1e-9`` for rounding).
    """
    from drmpc_verify.paper.terminal import r_value

    r = r_value(
        sc.robot.a, sc.reference.vr, sc.terminal.k1, sc.terminal.k2, varrho, sc.reading.lambda_r
    )
    m = max(math.exp(-sc.terminal.k_min * sc.horizon.delta), 1.0 - sc.horizon.delta / sc.horizon.T)
    return r * m * (1.0 + 1e-9)


def _round_duration(duration: float, delta: float) -> float:
    n = max(1, round(duration / delta))
    return round(n * delta, 12)


# --------------------------------------------------------------------------- initial states
_XS = (0.2, 0.0, 0.1, -0.1, 0.05, -0.05, 0.15, -0.2, 0.25, -0.15)
_THS = (
    -math.pi / 2,
    0.0,
    math.pi / 3,
    math.pi / 2,
    math.pi,
    -math.pi / 4,
    math.pi / 4,
    3 * math.pi / 4,
    -3 * math.pi / 4,
)


@st.composite
def follower_poses(
    draw: Any,
    *,
    xs: Sequence[float] = _XS,
    ys: Sequence[float] | None = None,
    thetas: Sequence[float] = _THS,
) -> tuple[float, float, float]:
    """Follower initial poses ``[x, y, theta]`` drawn from ``xs``, ``ys``, ``thetas``, the paper's ``[0.2, -0.2, -pi/2]`` first."""
    yv = tuple(ys) if ys is not None else (-0.2, 0.0, 0.1, -0.1, 0.05, -0.05, 0.15, 0.2, -0.15)
    return (
        draw(st.sampled_from(list(xs))),
        draw(st.sampled_from(list(yv))),
        draw(st.sampled_from(list(thetas))),
    )


def _ocp_key(sc: Scenario) -> str:
    import json

    d = sc.to_dict()
    keep = {
        k: d.get(k)
        for k in ("robot", "reference", "weights", "terminal", "horizon", "design", "reading")
    }
    return json.dumps(keep, sort_keys=True)


_OCP_CACHE: dict[str, Any] = {}


def cached_ocp(sc: Scenario, **kwargs: Any) -> Any:
    """``drmpc_verify.mpc.build_ocp(sc, **kwargs)`` for a design, cached.

    The OCP does not depend on ``xi_f(t0)``, the disturbance or the observer.
    """
    key = _ocp_key(sc) + repr(sorted(kwargs.items()))
    if key not in _OCP_CACHE:
        from drmpc_verify.mpc import build_ocp

        if len(_OCP_CACHE) > 32:
            _OCP_CACHE.pop(next(iter(_OCP_CACHE)))
        _OCP_CACHE[key] = build_ocp(sc, **kwargs)
    return _OCP_CACHE[key]


def feasible_at_t0(sc: Scenario, *, method: str = "simulate", **ocp_kwargs: Any) -> bool:
    """Whether Problem 1 has a solution at ``t0`` from ``sc.follower.pose0``, solved by the OCP.

    ``method="simulate"`` (default) runs the closed loop of the scenario
    (:func:`drmpc_verify.monitors.core.simulate_cached`: its first step solves Problem 1
    at ``t0`` from the initial state, and the run is kept for the properties that
    look at it, so the OCP is built once); ``method="ocp"`` builds the OCP alone
    (:func:`cached_ocp`) and solves it at ``t0``.
    """
    import numpy as np

    if method == "simulate":
        from drmpc_verify.monitors.core import simulate_cached

        res = simulate_cached(sc)
        return bool(res.steps >= 1 and bool(np.asarray(res.solver_success)[0]))
    if method != "ocp":
        from drmpc_verify.errors import OptionError

        raise OptionError("method", method, ["simulate", "ocp"])
    ocp = cached_ocp(sc, **ocp_kwargs)
    sol = ocp.solve(np.asarray(sc.follower.pose0, dtype=float), 0.0)
    return bool(_solution_ok(sol))


def _solution_ok(sol: Any) -> bool:
    """``OCPSolution.success`` (the solver's own verdict, as the OCP reads it)."""
    return bool(getattr(sol, "success", False))


_OFFSETS = (0.0, 0.1, -0.1, 0.05, -0.05, 0.15, -0.15, 0.2, -0.2)
_DTHS = (
    0.0,
    math.pi / 2,
    -math.pi / 2,
    math.pi,
    math.pi / 4,
    -math.pi / 4,
    3 * math.pi / 4,
    -3 * math.pi / 4,
)


@st.composite
def follower_offsets(
    draw: Any, *, offsets: Sequence[float] = _OFFSETS, headings: Sequence[float] = _DTHS
) -> tuple[float, float, float]:
    """Offsets ``(dx, dy, dtheta)`` of the follower from the reference's initial pose.

    Round values from ``offsets`` (m) and ``headings`` (rad), zero first (so that shrinking
    moves towards small initial errors).
    """
    return (
        draw(st.sampled_from(list(offsets))),
        draw(st.sampled_from(list(offsets))),
        draw(st.sampled_from(list(headings))),
    )


@st.composite
def with_feasible_start(
    draw: Any,
    scenarios: st.SearchStrategy[Scenario],
    *,
    poses: st.SearchStrategy[tuple[float, float, float]] | None = None,
    offsets: st.SearchStrategy[tuple[float, float, float]] | None = None,
    check: bool | str = True,
) -> Scenario:
    """Scenarios from ``scenarios`` with a follower initial state for which Problem 1 is feasible.

    The initial pose is drawn from ``poses`` (absolute) or, by default, as
    ``offsets`` from the reference's initial pose (:func:`follower_offsets`).
    Feasibility at ``t0`` is checked by solving Problem 1 with the OCP
    (:func:`feasible_at_t0`; ``check`` is ``True``/``"simulate"`` (default),
    ``"ocp"``, or ``False`` for no check); infeasible draws are rejected.
    """
    sc = draw(scenarios)
    if poses is not None:
        pose = [float(x) for x in draw(poses)]
    else:
        dx, dy, dth = draw(offsets if offsets is not None else follower_offsets())
        xr, yr, thr = sc.reference.pose0
        pose = [xr + dx, yr + dy, thr + dth]
    sc2 = sc.replace({"follower.pose0": pose})
    if check:
        assume(feasible_at_t0(sc2, method="simulate" if check is True else str(check)))
    return sc2


def harmonic_certifiable() -> bool:
    """Whether the certificate can handle harmonic disturbances in this build.

    :func:`drmpc_verify.certify.conditions.analyse` needs ``drmpc_verify.rigorous.harmonic``
    (certified ``sup |d_v|`` of a sum of sines) for harmonic models; DOB (19)
    designs are certifiable only with it.
    """
    import importlib.util

    return importlib.util.find_spec("drmpc_verify.rigorous.harmonic") is not None


@st.composite
def in_class_disturbance(
    draw: Any,
    scenario: Scenario,
    *,
    models: Sequence[str] | None = None,
    keep_certified: bool = True,
) -> Scenario:
    """The ``scenario`` with a new disturbance drawn inside its class (same ``eta``).

    ``models``: as :func:`disturbances`.  With ``keep_certified``, a draw that makes the
    certificate fail (e.g. a harmonic whose rate exceeds ``eta L1`` for DOB (14)) is rejected.
    """
    dist = draw(disturbances(scenario, models=models))
    sc = scenario.replace({"disturbance": dist})
    if keep_certified:
        assume(_analyse(sc).verdict == "holds")
    return sc
