"""Why no design certifies: conflicts between conditions, critical parameters, readings,
verified repairs -- computed on the certificate's conditions, never guessed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.design.model import (
    _LEVEL_TOL,
    _Pb,
)
from drmpc_verify.design.results import (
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
from drmpc_verify.paper.observers import observer_type
from drmpc_verify.scenario import LAMBDA_R_READINGS, TIGHTENINGS, Reading

if TYPE_CHECKING:
    from drmpc_verify.certify.certificate import Certificate
    from drmpc_verify.scenario import Scenario


# =========================================================================== explanations
def _needs_text(cid: str, rng: tuple[float, float] | None, vcap: float) -> str:
    if rng is None:
        return f"{cid} fails for every choice of the decision variables"
    lo, hi = rng
    open_hi = hi >= vcap * (1 - 1e-9)
    if lo <= 0 and open_hi:
        return f"{cid} (constrains eps/r or the gains)"
    if lo <= 0:
        return f"{cid} needs varrho <= {hi:.6g}"
    if open_hi:
        return f"{cid} needs varrho >= {lo:.6g}"
    return f"{cid} needs {lo:.6g} <= varrho <= {hi:.6g}"


def _v_requirement(
    solver: _Solver, prm: Mapping[str, Any], cid: str | set[str]
) -> tuple[float, float] | None:
    """``[min, max]`` of varrho for which ``cid`` (one id or a set) holds for some gains."""
    pb = solver.pb
    g1, g2 = solver._axis_values(0, 24), solver._axis_values(1, 24)
    K1, K2 = np.meshgrid(g1, g2, indexing="ij")
    b = pb.bounds(
        np.zeros(K1.size), K1.ravel(), K2.ravel(), prm, {cid} if isinstance(cid, str) else set(cid)
    )
    ok = b["ok"]
    if not ok.any():
        return None
    lo = float(np.min(b["vlo"][ok]))
    hi = float(np.max(np.minimum(b["vhi"][ok], b["vcap"])))
    return (max(lo, 0.0), hi)


def _conflicts(
    solver: _Solver, prm: Mapping[str, Any], ids: Sequence[str], tol: float
) -> list[dict[str, Any]]:
    """Minimal sets of design-dependent conditions that no design satisfies together."""

    def level(active: set[str], coarse: bool) -> float:
        if coarse:
            return solver.maximin(prm, active, coarse=True).t
        k1, k2, t = solver.zoom(
            lambda a, b: solver.level(a, b, prm, active, nbis=34), starts=2, rounds=2
        )
        return t

    g1, g2 = solver._axis_values(0, 24), solver._axis_values(1, 24)
    K1, K2 = np.meshgrid(g1, g2, indexing="ij")
    k1s, k2s = K1.ravel(), K2.ravel()
    axis = solver.pb.axis_cache(k1s, k2s)
    zero = np.zeros(k1s.size)

    def confirmed(active: set[str]) -> float | None:
        # screening: is there a grid design with every member's margin >= 0?
        if solver.pb.bounds(zero, k1s, k2s, prm, active, False, None, axis)["ok"].any():
            return None
        t = level(active, False)
        return t if t < -tol else None

    pb = solver.pb
    vcap = pb.r_coeffs()[0] / pb.r_coeffs()[1] if pb.r_coeffs()[1] > 0 else math.inf
    out: list[dict[str, Any]] = []
    singles = []
    for c in ids:
        t = confirmed({c})
        if t is not None:
            singles.append(c)
            out.append({"kind": "single", "conditions": [c], "best_min_margin": t})
    rest = [c for c in ids if c not in singles]
    for i in range(len(rest)):
        for j in range(i + 1, len(rest)):
            t = confirmed({rest[i], rest[j]})
            if t is not None:
                out.append({"kind": "pair", "conditions": [rest[i], rest[j]], "best_min_margin": t})
    if not out:
        S = list(ids)
        for c in list(S):
            trial = [x for x in S if x != c]
            if trial and level(set(trial), False) <= tol:
                S = trial
        out.append(
            {"kind": "irreducible", "conditions": S, "best_min_margin": level(set(S), False)}
        )
    for cf in out:
        _annotate_conflict(cf, solver, prm, vcap)
    return out


def _annotate_conflict(
    cf: dict[str, Any], solver: _Solver, prm: Mapping[str, Any], vcap: float
) -> None:
    """What each member of the conflict ``cf`` needs of varrho, and the gap between them."""
    needs = {c: _v_requirement(solver, prm, c) for c in cf["conditions"]}
    cf["needs"] = {c: (list(r) if r is not None else None) for c, r in needs.items()}
    cf["needs_text"] = [_needs_text(c, needs[c], vcap) for c in cf["conditions"]]
    gap = None
    rs = [r for r in needs.values() if r is not None]
    if len(rs) == len(needs) and len(rs) >= 2:
        g = max(rs[a_][0] - rs[b_][1] for a_ in range(len(rs)) for b_ in range(len(rs)) if a_ != b_)
        gap = g if g > 0 else None
    if gap is None and len(cf["conditions"]) > 2:
        # the members that bound varrho from below against the others taken together
        low = [c for c in cf["conditions"] if (nd := needs[c]) is not None and nd[0] > 0]
        up = [c for c in cf["conditions"] if c not in low]
        if low and up:
            r_up = _v_requirement(solver, prm, set(up))
            r_low = _v_requirement(solver, prm, set(low))
            if r_up is not None and r_low is not None and r_low[0] > r_up[1]:
                gap = r_low[0] - r_up[1]
                cf["joint"] = {
                    "upper_members": up,
                    "varrho_max": r_up[1],
                    "lower_members": low,
                    "varrho_min": r_low[0],
                }
                cf["needs_text"] = [
                    f"{' + '.join(up)} together allow varrho <= {r_up[1]:.6g}",
                    f"{' + '.join(low)} need{'s' if len(low) == 1 else ''} "
                    f"varrho >= {r_low[0]:.6g}",
                ]
    cf["gap"] = gap


def _critical(solver: _Solver, prm: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """For eta, e0, delta, T: the set of values for which a design certifies (model)."""
    pb = solver.pb
    out: dict[str, dict[str, Any]] = {}
    eta_lo = _eta_floor(pb)
    sup, _, _ = _param_limit(solver, prm, "eta", eta_lo, pb.a)
    out["eta"] = {
        "current": pb.eta,
        "floor": eta_lo,
        "sup": sup,
        "unit": "m/s",
        "feasible": [eta_lo, sup] if sup is not None else None,
        "text": (
            f"a design certifies for {eta_lo:.6g} <= eta <= {sup:.6g} m/s (declared {pb.eta:.6g})"
            if sup is not None
            else "no disturbance bound eta admits a certified design"
        ),
    }
    if pb.has_edv() and pb.e0 is not None and (not pb.iss or pb.model != "bounded"):
        sup, _, _ = _param_limit(solver, prm, "e0", 1e-15, pb.a * 10.0, rounds=2, nbis=32)
        what = observer_type(pb.kind).initial_error
        out["e0"] = {
            "current": pb.e0,
            "sup": sup,
            "unit": "m/s",
            "feasible": [0.0, sup] if sup is not None else None,
            "text": (
                f"the largest initial observer error {what} that the rest allows "
                f"is {sup:.6g} (now {pb.e0:.6g})"
                if sup is not None
                else "no initial observer error, however small, admits a design"
            ),
        }
    sup, _, _ = _param_limit(solver, prm, "delta", pb.T * 1e-4, pb.T, rounds=2, nbis=32)
    out["delta"] = {
        "current": pb.delta,
        "sup": sup,
        "unit": "s",
        "feasible": [pb.T * 1e-4, sup] if sup is not None else None,
        "text": (
            f"at T = {pb.T:g} s a design certifies for delta <= {sup:.6g} s "
            f"(delta/T <= {sup / pb.T:.6g}; now {pb.delta:g} s; T/delta must "
            "also be an integer)"
            if sup is not None
            else f"no sampling period delta in [{pb.T * 1e-4:g}, {pb.T:g}] s admits a design"
        ),
    }
    sup, _, _ = _param_limit(solver, prm, "T", pb.delta, pb.delta * 1e4, rounds=2, nbis=32)
    out["T"] = {
        "current": pb.T,
        "sup": sup,
        "unit": "s",
        "feasible": [pb.delta, sup] if sup is not None else None,
        "text": (
            f"at delta = {pb.delta:g} s a design certifies for T <= {sup:.6g} s (now {pb.T:g} s)"
            if sup is not None
            else "no horizon T admits a design"
        ),
    }
    for v in out.values():
        cur, sup = v["current"], v.get("sup")
        v["restores"] = bool(sup is not None and cur is not None and cur > sup)
    return out


def _explain(
    pb: _Pb,
    solver: _Solver,
    prm: Mapping[str, Any],
    ids: Sequence[str],
    cert: Certificate,
    sol: _Sol,
    stages: Sequence[tuple[float, list[str]]],
    sc_d: Scenario,
    observer_problem: str | None,
    objective: str,
) -> Infeasibility:
    """Why no design certifies: fixed failures, conflicts, critical values, readings, a repair."""
    rd = Reading(tightening=pb.tight, lambda_r=pb.lam, compensation=pb.comp)
    tol = _LEVEL_TOL
    t_design = stages[0][0] if stages else sol.t
    ev = pb.evaluate(
        sol.k1, sol.k2, sc_d.varrho or sol.varrho, sc_d.eps or sol.eps, prm, sol.P, sol.Q
    )
    fixed_failures, mismatch = _fixed_failures(pb, cert, ids, ev)
    conflicts = _conflicts(solver, prm, ids, tol) if t_design <= tol else []
    critical = _critical(solver, prm)
    readings = _other_readings(pb, prm, tol)
    repair = None
    eta_ids = {"assumption1", "assumption2"}
    if (
        t_design > tol
        and fixed_failures
        and {f["id"] for f in fixed_failures} <= eta_ids
        and not mismatch
    ):
        repair = _eta_repair(pb, prm, ids, sc_d, critical["eta"]["sup"])
    summary = _summary(
        rd,
        cert,
        t_design,
        observer_problem,
        fixed_failures,
        conflicts,
        critical,
        readings,
        repair,
        mismatch,
    )
    return Infeasibility(
        reading=rd,
        summary=summary,
        fixed_failures=tuple(fixed_failures),
        conflicts=tuple(conflicts),
        critical=critical,
        readings=readings,
        repair=repair,
        mismatch=tuple(mismatch),
    )


def _fixed_failures(
    pb: _Pb, cert: Certificate, ids: Sequence[str], ev: Mapping[str, tuple[float, bool]]
) -> tuple[list[dict[str, Any]], list[str]]:
    """Failing conditions no decision variable changes (and what they need), and mismatches.

    A mismatch: the certificate fails a condition the model says holds (or, for one the
    model treats as design-independent, that held for the scenario as given).
    """
    fixed_failures = []
    mismatch = []
    for c in cert.analysis.conditions:
        if c.verdict == "holds" or not c.in_verdict:  # float checks block only when failing
            continue
        if c.id in ids:
            if c.id in ev and ev[c.id][1]:
                mismatch.append(c.id)
            continue
        base_holds = pb.const.get(c.id, (math.nan, False))[1]
        if c.id in pb.const and base_holds:
            # not modelled as design-dependent, yet it held for the scenario as given
            mismatch.append(c.id)
            continue
        if c.id == "assumption1" and pb.S is not None:
            needs = f"disturbance.eta >= sup|d_v| = {pb.S:.8g} m/s (declared {pb.eta:.6g})"
        elif c.id == "assumption2":
            needs = (
                f"disturbance.eta >= ||C|| ||d(t0)|| = {pb.Cnorm * pb.d0norm:.8g} m/s "
                f"(declared {pb.eta:.6g})"
                if pb.d0norm is not None and pb.Cnorm
                else "a disturbance generated by the exosystem (18) with the observer's "
                "frequencies (its state is unknown here)"
            )
        else:
            needs = c.statement
        fixed_failures.append(
            {
                "id": c.id,
                "verdict": c.verdict,
                "lhs": c.lhs,
                "rhs": c.rhs,
                "margin": c.margin,
                "needs": needs,
            }
        )
    return fixed_failures, mismatch


def _other_readings(pb: _Pb, prm: Mapping[str, Any], tol: float) -> dict[str, dict[str, Any]]:
    """Per reading (tightening x lambda_r): the model's design margin and whether it certifies."""
    import copy
    import itertools

    readings: dict[str, dict[str, Any]] = {}
    for tg, lm in itertools.product(TIGHTENINGS, LAMBDA_R_READINGS):
        pr = copy.copy(pb)
        pr.tight, pr.lam = tg, lm
        pr.const = {k: v for k, v in pb.const.items() if k != "lemma1.eq11"}
        s_r = _Solver(pr)
        t_r = s_r.maximin(prm, None, coarse=True).t
        t_full = s_r.maximin(prm, None, include_eta_ids=True, coarse=True).t
        readings[f"{tg}/{lm}"] = {
            "design_margin": t_r,
            "design_feasible": bool(t_r > tol),
            "certifies": bool(t_full > tol),
        }
    return readings


def _eta_repair(
    pb: _Pb, prm: Mapping[str, Any], ids: Sequence[str], sc_d: Scenario, sup: float | None
) -> dict[str, Any] | None:
    """Only Assumptions 1-2 fail: the design at the smallest eta they allow, re-certified."""
    import copy

    from drmpc_verify.certify.certificate import certify

    floor = _eta_floor(pb)
    eta_rep = _round_up(floor * (1 + 1e-12), 4)
    if sup is None or not (floor <= eta_rep <= sup):
        return None
    pr = copy.copy(pb)
    pr.eta = eta_rep
    s_r = _Solver(pr)
    prm_r = dict(prm, eta=eta_rep)
    sol_r, _st = s_r.leximin(prm_r, ids)
    ch = {
        "terminal.k1": sol_r.k1,
        "terminal.k2": sol_r.k2,
        "design.varrho": sol_r.varrho,
        "design.eps": sol_r.eps,
        "disturbance.eta": eta_rep,
        "name": f"{sc_d.name}-eta{eta_rep:g}",
        "description": sc_d.description + f" Repaired: disturbance.eta = {eta_rep!r}.",
    }
    if pb.weights_free:
        ch["weights.P"], ch["weights.Q"] = list(sol_r.P), list(sol_r.Q)
    sc_r = sc_d.replace(ch)
    cr = certify(sc_r)
    return {
        "changes": {"disturbance.eta": eta_rep},
        "certificate_verdict": cr.verdict,
        "min_normalized_margin": cr.analysis.min_normalized_margin,
        "binding_conditions": cr.analysis.binding_conditions(),
        "design": {
            "k1": sol_r.k1,
            "k2": sol_r.k2,
            "varrho": sol_r.varrho,
            "eps": sol_r.eps,
        },
        "scenario": sc_r,
    }


def _summary(
    rd: Reading,
    cert: Certificate,
    t_design: float,
    observer_problem: str | None,
    fixed_failures: Sequence[Mapping[str, Any]],
    conflicts: Sequence[Mapping[str, Any]],
    critical: Mapping[str, Mapping[str, Any]],
    readings: Mapping[str, Mapping[str, Any]],
    repair: Mapping[str, Any] | None,
    mismatch: Sequence[str],
) -> str:
    """The explanation in prose, one sentence per finding."""
    tol = _LEVEL_TOL
    key = _rd_key(rd)
    parts: list[str] = []
    if observer_problem:
        parts.append(observer_problem + ".")
    if fixed_failures:
        parts.append(
            f"No design certifies under reading {key}: "
            + "; ".join(
                f"{f['id']} {f['verdict']} whatever the design ({f['needs']})"
                for f in fixed_failures
            )
            + "."
        )
    if conflicts:
        parts.append(_conflicts_text(key, conflicts))
    elif t_design > tol and not fixed_failures and not mismatch and not observer_problem:
        parts.append(
            f"The search found a design with smallest design-dependent margin "
            f"{t_design:.4g}, but the certificate's verdict is {cert.verdict}."
        )
    crit_txt = [v["text"] for k, v in critical.items() if k == "eta" or v.get("restores")]
    if crit_txt:
        parts.append("What the rest allows: " + "; ".join(crit_txt) + ".")
    others = [
        f"{k}: "
        + (
            "a design certifies"
            if v["certifies"]
            else (
                "designs exist but a design-independent condition fails"
                if v["design_feasible"]
                else "no design"
            )
        )
        + f" (design margin {v['design_margin']:.3g})"
        for k, v in readings.items()
        if k != key
    ]
    parts.append("Other readings: " + "; ".join(others) + ".")
    if repair is not None:
        parts.append(
            f"With disturbance.eta = {repair['changes']['disturbance.eta']!r} (the "
            f"smallest bound that the disturbance allows, rounded up) the design "
            f"k1 = {repair['design']['k1']:.6g}, k2 = {repair['design']['k2']:.6g}, "
            f"varrho = {repair['design']['varrho']:.6g}, "
            f"eps = {repair['design']['eps']:.6g} "
            f"re-certifies with verdict {repair['certificate_verdict']} (smallest margin "
            f"{repair['min_normalized_margin']:.4g})."
        )
    if mismatch:
        parts.append(
            "The certificate fails on " + ", ".join(mismatch) + " for the chosen design "
            "although the search's model says they hold (or, for checks the model treats "
            "as design-independent, they held for the scenario as given): a "
            "model/certificate disagreement, reported rather than hidden."
        )
    return " ".join(parts)


def _conflicts_text(key: str, conflicts: Sequence[Mapping[str, Any]]) -> str:
    """The sentence on the (first four) conflicts of the reading ``key``."""
    txt = []
    for cf in conflicts[:4]:
        s_ = " and ".join(cf["needs_text"])
        if cf.get("gap"):
            s_ += f" (gap {cf['gap']:.6g} m/s in varrho)"
        txt.append(s_ + f" [best smallest margin {cf['best_min_margin']:.3g}]")
    more = f" (and {len(conflicts) - 4} more conflicts)" if len(conflicts) > 4 else ""
    return (
        f"No choice of the decision variables certifies under reading {key} because "
        + "; ".join(txt)
        + more
        + "."
    )
