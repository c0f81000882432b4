"""Design-time gain selection: gains, ``varrho`` and ``eps`` with the largest certified margin,
or a computed explanation of why no design certifies.

Given what a user cannot change (robot limits, reference, disturbance class and bound,
horizon and sampling period, the weights unless left free), :func:`design` chooses

* the terminal gains ``k1, k2`` of (13) inside Lemma 1's intervals (and, if free, the
  weights ``P, Q``),
* the observer gain: ``L1`` of DOB (14), or ``L`` of DOB (19) by a search over pole
  patterns and speeds (``"place"``) and/or a convex design (``"lmi"``), with the certified
  transient peak ``sup_t ||e^{(W-LC)t}||`` (:func:`~drmpc_verify.rigorous.transient.transient_peak`)
  in the objective,
* ``varrho`` and ``eps``,

to maximise the smallest normalized margin of the certificate (``"max-margin"``) or the
disturbance bound ``eta`` for which a certified design exists (``"max-eta"``).  Every
returned design is re-certified by :func:`~drmpc_verify.certify.certificate.certify`, independently
of how it was found; ``DesignResult.certificate_verdict`` is that certificate's verdict.

How the search works
--------------------
Every condition of Sec. V that depends on a decision variable reads ``lhs <= rhs`` with
positive sides, and the certificate's normalized margin ``(rhs - lhs)/max(|lhs|, |rhs|)``
equals ``psi(rhs/lhs)`` with ``psi(x) = 1 - 1/x`` for ``x >= 1`` and ``x - 1`` below:
a strictly increasing function of the ratio.  "Every normalized margin >= t" is therefore
"every ratio >= phi(t)" (``phi = psi^-1``), and for fixed terminal gains each such ratio
condition is a closed-form bound on ``varrho`` or on ``u = eps/r``: Theorem 1, the
observer-error and Remark 2 conditions bound ``varrho`` from below; Lemma 1's
``|vr|`` condition, (11) and Lemma 2 (under some readings) from above; Lemmas 3 (2) and
4 bound ``u`` from below, ``eps < r`` from above, and Lemma 3 (1) couples ``varrho`` and
``u`` through ``r(varrho)``, which is affine in ``varrho``.  The largest feasible level
``t`` is found by bisection, vectorised over a grid of ``(k1, k2)`` that is then zoomed.
Tolerances and the float model are the search's only; the answer is the certificate's.

``max-margin`` is a lexicographic maximin (leximin): the smallest margin is maximised, then,
with the conditions that cannot rise above it held at that level, the next smallest, and so
on (:attr:`DesignResult.margin_profile`).  The first stage alone is degenerate: ``eps`` must
lie in ``[r (T - delta)/T, r)`` (Lemma 3 (2) and (28)), which caps both margins at
``1 - sqrt(1 - delta/T)`` for *every* design (0.00627 for the paper's ``delta/T = 1/80``);
the later stages rank the designs.

DOB (19) enters the conditions only through the transient peak (Theorem 1 (2), the bound
on ``sup|e_dv|`` and Remark 2 all grow with it), so the observer is chosen first, as the
candidate with the smallest certified peak (ties: the faster decay).  The peak cannot be
below 1 (``t = 0``); it equals 1 exactly when ``W - LC`` is dissipative
(``(W - LC) + (W - LC)^T <= 0``), which, ``W`` being skew, holds iff ``L = lambda C^T``
with ``lambda >= 0``: this is the LMI's closed-form solution at ``alpha = 0``
(``P = I``, ``kappa = 1``), which the ``"lmi"`` method includes.

Ties are broken towards the scenario as given ("minimal change"): ``L1`` and the weights
keep their values when these are not binding; otherwise ``L1`` becomes the smallest gain
at which its own conditions are no tighter than the rest (it then appears among the
binding conditions), and the weights the nearest (in log scale) that are not binding.

Notes
-----
Implements the design problem of issue 5 on top of Lemma 1, Lemmas 3-4, Theorem 1 (1)-(2),
Remark 2, (15), (22), (32) as evaluated by :mod:`drmpc_verify.certify.conditions`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from drmpc_verify.design.explain import (
    _explain,
)
from drmpc_verify.design.maps import (
    EtaMap,
    PeakMap,
    RegionMap,
    eta_map,
    model_margins,
    peak_map,
    plot_eta_map,
    plot_peak_map,
    plot_region_map,
    region_map,
)
from drmpc_verify.design.model import (
    FIXABLE,
    OBJECTIVES,
    OBSERVER_METHODS,
    POLE_PATTERNS,
    _Pb,
    _phi,
    _progress_none,
)
from drmpc_verify.design.observer_search import (
    ObserverCandidate,
    _choose_observer,
    lmi_search,
    place_search,
)
from drmpc_verify.design.problem import (
    _build_pb,
)
from drmpc_verify.design.results import (
    DesignResult,
    Infeasibility,
    _rd_key,
    _round_up,
)
from drmpc_verify.design.solver import (
    _eta_floor,
    _param_limit,
    _Sol,
    _Solver,
)
from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.scenario import LAMBDA_R_READINGS, TIGHTENINGS, Reading

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "OBJECTIVES",
    "OBSERVER_METHODS",
    "FIXABLE",
    "POLE_PATTERNS",
    "ObserverCandidate",
    "place_search",
    "lmi_search",
    "Infeasibility",
    "DesignResult",
    "design",
    "RegionMap",
    "region_map",
    "plot_region_map",
    "PeakMap",
    "peak_map",
    "plot_peak_map",
    "EtaMap",
    "eta_map",
    "plot_eta_map",
    "model_margins",
]


# =========================================================================== design()
def _norm_fixed(fixed: Iterable[str] | str | None) -> frozenset[str]:
    if fixed is None:
        return frozenset()
    if isinstance(fixed, str):
        fixed = [x for x in fixed.replace(",", " ").split() if x]
    out = set()
    for f in fixed:
        if f not in FIXABLE:
            raise OptionError("fixed", f, list(FIXABLE))
        out.add(f)
    if "terminal" in out:
        out |= {"k1", "k2"}
    return frozenset(out)


def _l1_choice(
    pb: _Pb, sc: Scenario, sol: _Sol, t_last: float, prm: Mapping[str, Any]
) -> tuple[float, str]:
    """DOB (14) gain: the scenario's if its conditions do not bind, else the least that does not."""
    L1_0 = float(sc.observer.L1)  # type: ignore[arg-type]
    D = pb.D or 0.0
    if D <= 0:
        return L1_0, "kept: the disturbance rate bound is 0, any L1 > 0 satisfies (15)"
    rho = max(float(_phi(t_last)), 1.0) if math.isfinite(t_last) else 1.0
    v = max(sol.varrho, 1e-300)
    e0 = float(pb.edv(dict(prm, L1=None)))
    need = max(rho * D / float(prm["eta"]), D / max(e0, v / rho))
    if L1_0 >= need:
        return L1_0, f"kept: its conditions are not binding (needs L1 >= {need:.6g})"
    L1 = _round_up(need * (1 + 1e-9), 4)
    return L1, (
        f"raised from {L1_0!r}: the smallest gain (rounded up to 4 digits) at which "
        f"sup|d_v'|/L1 <= eta and the observer-error bound are no tighter than the rest"
    )


# long-function: the public entry point; its numpydoc docstring (parameters, returns, raises,
# example) is 70 of the lines, the body is the sequence of stages, one call each
def design(
    scenario: Scenario,
    objective: str = "max-margin",
    observer_method: str = "both",
    fixed: Iterable[str] | str | None = ("weights",),
    reading: Reading | None = None,
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    min_decay: float | None = None,
    explain: bool = True,
    progress: Callable[[str], None] | None = None,
) -> DesignResult:
    """Choose gains, ``varrho`` and ``eps`` that satisfy every condition of the certificate.

    Parameters
    ----------
    scenario : Scenario
        Supplies what the user cannot change (robot, reference, disturbance, horizon,
        the weights unless free) and the starting values of the decision variables.
    objective : {"max-margin", "max-eta"}
        ``"max-margin"``: maximise the smallest normalized margin over all conditions
        (:attr:`Analysis.min_normalized_margin`), ties broken lexicographically (leximin).
        ``"max-eta"``: the largest disturbance bound ``eta`` for which a certified design
        exists, and that design (at ``eta_design = eta_max (1 - 1e-6)``).
    observer_method : {"place", "lmi", "both"}
        DOB (19) gain search (see :func:`place_search`, :func:`lmi_search`); ignored for DOB (14).
    fixed : iterable of str or str
        Decision variables kept at the scenario's values, from :data:`FIXABLE`
        (``"terminal"`` = ``k1`` and ``k2``; ``"observer"`` = ``L1`` or the DOB (19) gain).
        Default: the weights ``P, Q`` are fixed.
    reading : Reading, optional
        Default: the scenario's.  Recorded in the result's scenario.
    bounds : dict, optional
        Search boxes: ``"k1"``, ``"k2"`` (default: Lemma 1's interval), ``"P1"``, ``"P2"``,
        ``"Q1"``, ``"Q2"`` (free weights; default: the scenario's value / 10 to x 10).
    min_decay : float, optional
        DOB (19): required decay rate ``-max Re eig(W - LC)`` [1/s] (the certificate does not
        reward speed; without this the slowest-peak-free gain wins).
    explain : bool
        Compute the infeasibility explanation when no design certifies.
    progress : callable, optional
        Called with short status strings during long searches.

    Returns
    -------
    DesignResult
        Never raises because no design exists: ``success`` is False and ``infeasibility``
        says why.

    Raises
    ------
    OptionError, ScenarioError
        Bad options (unknown objective, method, fixed name, reading; a fixed ``varrho``/``eps``
        that the scenario does not set; bad bounds).

    Notes
    -----
    Implements the design problem of issue 5 for Lemma 1, Lemmas 3-4, Theorem 1, Remark 2,
    (15), (22) and (32); the search model is described in the module docstring, and the
    returned design is re-certified by :func:`~drmpc_verify.certify.certificate.certify`.

    Examples
    --------
    >>> from drmpc_verify import Reading, preset
    >>> res = design(preset("paper-dob14"), reading=Reading(tightening="symmetric",
    ...              lambda_r="tightened"))                                  # doctest: +SKIP
    >>> res.certificate_verdict, res.infeasibility.fixed_failures[0]["id"]  # doctest: +SKIP
    ('fails', 'assumption1')
    """
    from drmpc_verify.certify.certificate import certify
    from drmpc_verify.certify.conditions import analyse

    rd = reading if reading is not None else scenario.reading
    fx, bnds = _checked_options(objective, observer_method, rd, fixed, bounds, min_decay)
    prog = progress or _progress_none
    sc0 = scenario.with_reading(rd.tightening, rd.lambda_r, rd.compensation)
    prog("design: analysing the scenario")
    base = analyse(sc0, reading=rd)
    obs_free = "observer" not in fx
    pb = _build_pb(sc0, rd, base, fixed=fx, bounds=bnds, observer_free=obs_free)
    ob = _observer_stage(sc0, pb, obs_free, observer_method, min_decay, prog)
    solver = _Solver(pb)
    ids = pb.design_ids()
    dv = _decision_stage(pb, solver, sc0, objective, ids, obs_free, prog)
    sc_d = sc0.replace(_design_changes(sc0, rd, fx, objective, dv, ob.chosen))
    prog("design: re-certifying")
    cert = certify(sc_d)
    success = cert.verdict == "holds" and ob.problem is None
    values, old = _design_values(sc0, sc_d, dv, ob.chosen)
    requested = {
        "objective": objective,
        "observer_method": observer_method,
        "reading": rd.to_dict(),
        "fixed": sorted(fx),
        "bounds": bnds,
        "min_decay": min_decay,
        "values": old,
    }
    design_margin = _design_margin(pb, dv, sc_d, ids)
    infeas = None
    if not success:
        if explain:
            prog("design: explaining")
        infeas = _infeasibility(pb, solver, dv, ids, cert, sc_d, ob, objective, explain)
    eta_max = dv.eta_max
    if infeas is not None and infeas.critical.get("eta", {}).get("sup") is not None:
        eta_max = eta_max if eta_max is not None else infeas.critical["eta"]["sup"]
    if progress is not None:
        prog("")
    return DesignResult(
        objective=objective,
        observer_method=observer_method,
        reading=rd,
        fixed=tuple(sorted(fx)),
        requested=requested,
        design=values,
        scenario=sc_d,
        certificate=cert,
        certificate_verdict=cert.verdict,
        success=success,
        min_normalized_margin=float(cert.analysis.min_normalized_margin),
        binding_conditions=tuple(cert.analysis.binding_conditions()),
        design_margin=float(design_margin),
        margin_profile=tuple({"level": float(lv), "binding": list(b)} for lv, b in dv.stages),
        eta_max=eta_max,
        eta_design=dv.eta_design,
        transient_peak=_chosen_peak(sc_d),
        observer_candidates=tuple(ob.candidates),
        infeasibility=infeas,
        tradeoffs=_tradeoffs(ob),
        notes=_notes(pb, dv, ob.chosen),
    )


def _design_margin(pb: _Pb, dv: _Decision, sc_d: Scenario, ids: list[str]) -> float:
    """The model's smallest normalized margin over ``ids`` at the designed scenario's values."""
    ev = pb.evaluate(
        dv.sol.k1,
        dv.sol.k2,
        sc_d.varrho if sc_d.varrho is not None else dv.sol.varrho,
        sc_d.eps if sc_d.eps is not None else dv.sol.eps,
        dv.prm,
        dv.sol.P,
        dv.sol.Q,
    )
    return min((ev[i][0] for i in ids if i in ev and math.isfinite(ev[i][0])), default=math.nan)


def _infeasibility(
    pb: _Pb,
    solver: _Solver,
    dv: _Decision,
    ids: list[str],
    cert: Any,
    sc_d: Scenario,
    ob: _ObserverStage,
    objective: str,
    explain: bool,
) -> Infeasibility:
    """Why the design does not certify: the computed explanation, or a one-line summary."""
    if explain:
        return _explain(
            pb, solver, dv.prm, ids, cert, dv.sol, dv.stages, sc_d, ob.problem, objective
        )
    return Infeasibility(
        reading=Reading(tightening=pb.tight, lambda_r=pb.lam, compensation=pb.comp),
        summary=f"certificate verdict {cert.verdict}; explanation not computed (explain=False)",
    )


def _checked_options(
    objective: str,
    observer_method: str,
    rd: Reading,
    fixed: Iterable[str] | str | None,
    bounds: Mapping[str, tuple[float, float]] | None,
    min_decay: float | None,
) -> tuple[frozenset[str], dict[str, tuple[float, float]]]:
    """Validate :func:`design`'s options; returns the fixed names and the search boxes."""
    if objective not in OBJECTIVES:
        raise OptionError("objective", objective, list(OBJECTIVES))
    if observer_method not in OBSERVER_METHODS:
        raise OptionError("observer_method", observer_method, list(OBSERVER_METHODS))
    if rd.tightening not in TIGHTENINGS:
        raise OptionError("reading.tightening", rd.tightening, list(TIGHTENINGS))
    if rd.lambda_r not in LAMBDA_R_READINGS:
        raise OptionError("reading.lambda_r", rd.lambda_r, list(LAMBDA_R_READINGS))
    fx = _norm_fixed(fixed)
    bnds = dict(bounds or {})
    for key, val in bnds.items():
        if key not in ("k1", "k2", "P1", "P2", "Q1", "Q2"):
            raise OptionError("bounds", key, ["k1", "k2", "P1", "P2", "Q1", "Q2"])
        if not (
            isinstance(val, (tuple, list))
            and len(val) == 2
            and all(isinstance(x, (int, float)) and math.isfinite(x) for x in val)
            and 0 < val[0] < val[1]
        ):
            raise ScenarioError(f"bounds.{key}", val, "a pair (lo, hi) with 0 < lo < hi")
        bnds[key] = (float(val[0]), float(val[1]))
    if min_decay is not None and not (
        isinstance(min_decay, (int, float)) and math.isfinite(min_decay) and min_decay >= 0
    ):
        raise ScenarioError("min_decay", min_decay, "a finite number >= 0 [1/s]", "(22)")
    return fx, bnds


@dataclass(slots=True)
class _ObserverStage:
    """The observer gain search of :func:`design` (Theorem 1 (2) only)."""

    candidates: list[ObserverCandidate] = field(default_factory=list)
    sweep: list[dict[str, Any]] = field(default_factory=list)
    chosen: ObserverCandidate | None = None
    problem: str | None = None


def _observer_stage(
    sc0: Scenario,
    pb: _Pb,
    obs_free: bool,
    observer_method: str,
    min_decay: float | None,
    prog: Callable[[str], None],
) -> _ObserverStage:
    """DOB (19): the gain with the smallest certified transient peak (32); sets ``pb.peak``."""
    out = _ObserverStage()
    if not (sc0.observer.type.applies("theorem1.2") and obs_free):
        return out
    if observer_method in ("place", "both"):
        pc, out.sweep = place_search(sc0, min_decay=min_decay, progress=prog)
        out.candidates += pc
    if observer_method in ("lmi", "both"):
        out.candidates += lmi_search(sc0, certify_all=False, min_decay=min_decay, progress=prog)
    out.chosen = _choose_observer(out.candidates, min_decay)
    if out.chosen is None:
        out.problem = (
            f"no DOB (19) candidate of method '{observer_method}' reaches the "
            f"decay rate min_decay = {min_decay!r} 1/s"
        )
        out.chosen = _choose_observer(out.candidates, None)
    if out.chosen is None:
        raise ScenarioError(
            "observer", observer_method, "a method that finds a Hurwitz gain", "(22)"
        )
    pb.peak = out.chosen.peak_upper
    return out


@dataclass(slots=True, kw_only=True)
class _Decision:
    """The decision variables of :func:`design`: the leximin solution and how it was reached."""

    sol: _Sol
    stages: list[tuple[float, list[str]]]
    prm: dict[str, Any]
    eta_max: float | None
    eta_design: float | None
    L1: float | None
    l1_note: str


def _decision_stage(
    pb: _Pb,
    solver: _Solver,
    sc0: Scenario,
    objective: str,
    ids: list[str],
    obs_free: bool,
    prog: Callable[[str], None],
) -> _Decision:
    """``max-eta``: bisection on eta; then the leximin over ``(k1, k2, varrho, eps)``; then ``L1``."""
    prm = pb.params()
    eta_max = eta_design = None
    if objective == "max-eta":
        prog("design: bisection on eta")
        eta_lo = _eta_floor(pb)
        eta_max, _k1, _k2 = _param_limit(solver, prm, "eta", eta_lo, pb.a, rounds=4)
        if eta_max is not None:
            eta_design = max(eta_lo, eta_max * (1.0 - 1e-6))
            prm = pb.params(eta=eta_design)
            pb.eta = eta_design
    prog("design: leximin over (k1, k2, varrho, eps)")
    sol, stages = solver.leximin(prm, ids)
    t_last = stages[-1][0] if stages else sol.t
    L1 = None
    l1_note = ""
    if sc0.observer.type.applies("theorem1.1"):
        if obs_free:
            L1, l1_note = _l1_choice(pb, sc0, sol, t_last, prm)
        else:
            L1 = float(sc0.observer.L1)  # type: ignore[arg-type]
        prm = dict(prm, L1=L1)
    return _Decision(
        sol=sol,
        stages=stages,
        prm=prm,
        eta_max=eta_max,
        eta_design=eta_design,
        L1=L1,
        l1_note=l1_note,
    )


def _design_changes(
    sc0: Scenario,
    rd: Reading,
    fx: frozenset[str],
    objective: str,
    dv: _Decision,
    chosen: ObserverCandidate | None,
) -> dict[str, Any]:
    """The changes that turn ``sc0`` into the designed scenario (for ``Scenario.replace``)."""
    sol = dv.sol
    ch: dict[str, Any] = {
        "terminal.k1": sol.k1,
        "terminal.k2": sol.k2,
        "design.varrho": sol.varrho,
        "design.eps": sol.eps,
    }
    if "weights" not in fx:
        ch["weights.P"] = list(sol.P)
        ch["weights.Q"] = list(sol.Q)
    if sc0.observer.type.applies("theorem1.1"):
        ch["observer.L1"] = dv.L1
    elif chosen is not None:
        ch["observer.L"] = list(chosen.L)
        ch["observer.poles"] = (
            [_pole_str(z) for z in chosen.requested_poles] if chosen.requested_poles else None
        )
    if dv.eta_design is not None:
        ch["disturbance.eta"] = dv.eta_design
    ch["name"] = f"{sc0.name}-design"
    ch["description"] = (
        f"Design by drmpc_verify.design.search (objective {objective}, reading "
        f"{_rd_key(rd)}) from scenario '{sc0.name}'."
    )
    if (
        not math.isfinite(sol.varrho)
        or not math.isfinite(sol.eps)
        or not sol.eps > 0
        or not (0 <= sol.varrho < sc0.robot.a)
    ):
        ch.pop("design.varrho")
        ch.pop("design.eps")
        ch["design"] = {}
    return ch


def _design_values(
    sc0: Scenario, sc_d: Scenario, dv: _Decision, chosen: ObserverCandidate | None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(values, old)``: what was chosen (with the names that ``changed``) and what was given."""
    sol = dv.sol
    values: dict[str, Any] = {
        "k1": sol.k1,
        "k2": sol.k2,
        "P": list(sol.P),
        "Q": list(sol.Q),
        "varrho": sc_d.varrho,
        "eps": sc_d.eps,
    }
    old: dict[str, Any] = {
        "k1": sc0.terminal.k1,
        "k2": sc0.terminal.k2,
        "P": list(sc0.weights.P),
        "Q": list(sc0.weights.Q),
        "varrho": sc0.varrho,
        "eps": sc0.eps,
    }
    if sc0.observer.type.applies("theorem1.1"):
        values["L1"] = dv.L1
        old["L1"] = sc0.observer.L1
    else:
        values["L"] = list(sc_d.observer.L) if sc_d.observer.L is not None else None
        values["poles"] = [complex(z) for z in sc_d.observer.poles] or None
        values["observer_method"] = chosen.method if chosen is not None else "scenario"
        values["observer_label"] = chosen.label if chosen is not None else "scenario's gain"
        old["L"] = list(sc0.observer.L) if sc0.observer.L is not None else None
        old["poles"] = [complex(z) for z in sc0.observer.poles] or None
    if dv.eta_design is not None:
        values["eta"] = dv.eta_design
    old["eta"] = sc0.disturbance.eta
    values["changed"] = sorted(
        k for k in values if k in old and k != "changed" and values[k] != old[k]
    )
    return values, old


def _chosen_peak(sc_d: Scenario) -> dict[str, Any] | None:
    """Theorem 1 (2): the certified enclosure of the designed gain's transient peak (32)."""
    if not sc_d.observer.type.applies("theorem1.2"):
        return None
    from drmpc_verify.paper.observers import design_observer
    from drmpc_verify.rigorous.transient import transient_peak

    tp = transient_peak(design_observer(sc_d.observer).A_err).to_dict()
    tp["reference"] = "Theorem 1 (2), (32)"
    return tp


def _notes(pb: _Pb, dv: _Decision, chosen: ObserverCandidate | None) -> tuple[str, ...]:
    """What the result should say besides its numbers (the L1 choice, the DOB (19) gain, ...)."""
    notes: list[str] = []
    if dv.l1_note:
        notes.append(f"L1 {dv.l1_note}")
    if chosen is not None:
        notes.append(
            f"DOB (19) gain: {chosen.method}, {chosen.label}; certified peak "
            f"[{chosen.peak_lower:.6g}, {chosen.peak_upper:.6g}], decay rate "
            f"{chosen.decay_rate:.4g} 1/s"
        )
    beta = (pb.T - pb.delta) / pb.T
    cap = 1.0 - math.sqrt(beta)
    st = dv.stages
    if st and {"eps_lt_r", "lemma3.2"} <= set(st[0][1]) and pb.e_fixed is None:
        notes.append(
            f"the first leximin stage is structural: eps in [r (T - delta)/T, r) caps "
            f"the margins of eps < r and Lemma 3 (2) at 1 - sqrt(1 - delta/T) = {cap:.6g} "
            "for every design; later stages rank the designs"
        )
    return tuple(notes)


def _tradeoffs(ob: _ObserverStage) -> dict[str, Any]:
    """The observer search's trade-off data: the sweep's estimates and every candidate."""
    return {
        "observer_sweep_estimates": ob.sweep,
        "observer_sweep": [
            {
                "method": c.method,
                "pattern": c.pattern,
                "scale": c.scale,
                "alpha": c.alpha,
                "peak_lower": c.peak_lower,
                "peak_upper": c.peak_upper,
                "decay_rate": c.decay_rate,
                "kappa": c.kappa,
            }
            for c in ob.candidates
        ],
    }


def _pole_str(z: complex) -> float | str:
    z = complex(z)
    if z.imag == 0.0:
        return z.real
    return f"{z.real!r}{'+' if z.imag >= 0 else '-'}{abs(z.imag)!r}j"
