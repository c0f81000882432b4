"""Problem data of the design search: the float model ``_Pb`` built from a scenario's analysis."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.design.model import (
    _Pb,
)
from drmpc_verify.errors import ScenarioError
from drmpc_verify.paper.observers import observer_type
from drmpc_verify.scenario import Reading

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario


# =========================================================================== problem data
def _harmonic_at0(sc: Scenario) -> float:
    """``|d_v(t0)|``, ``t0 = 0``: the initial DOB (14) error (Algorithm 1 starts with dhat = 0)."""
    acc = 0.0
    for term in sc.disturbance.terms:
        A, _c, phi = term.as_sine()
        acc += A * math.sin(phi)
    return abs(acc) * (1.0 + 4e-16) + 1e-300


def _q_upper(an: Any, name: str) -> float | None:
    q = an.quantities.get(name)
    if q is None or q.upper is None:
        return None
    up = q.upper
    if isinstance(up, (list, tuple)):
        return None
    return float(up) if math.isfinite(float(up)) else None


def _build_pb(
    sc: Scenario,
    reading: Reading,
    base: Any,
    *,
    fixed: frozenset[str],
    bounds: Mapping[str, tuple[float, float]],
    observer_free: bool,
) -> _Pb:
    """The float model of the certificate's conditions for ``sc`` under ``reading``.

    ``base`` is the certificate's analysis of ``sc``: its upper bounds on ``sup|d_v|``,
    ``sup|d_v'|``, ``||d(t0)||`` and the transient peak enter the model, and its other
    conditions (those no decision variable changes) are kept as constants.
    """
    dist = sc.disturbance
    ot = observer_type(sc.observer.kind)
    S = _q_upper(base, "disturbance_sup") if dist.model != "bounded" else None
    D = _q_upper(base, "disturbance_rate_sup")
    if dist.model == "bounded":
        D = float(dist.rate_bound)  # type: ignore[arg-type]
    e0, d0norm, Cnorm = _initial_error(sc, base)
    weights_free = "weights" not in fixed
    L1 = None
    if ot.applies("theorem1.1") and not observer_free:
        L1 = float(sc.observer.L1)  # type: ignore[arg-type]
    v_fixed, e_fixed = _fixed_design(sc, fixed)
    pb = _Pb(
        kind=sc.observer.kind,
        tight=reading.tightening,
        lam=reading.lambda_r,
        comp=reading.compensation,
        a=float(sc.robot.a),
        vr=abs(float(sc.reference.vr)),
        T=float(sc.horizon.T),
        delta=float(sc.horizon.delta),
        eta=float(dist.eta),
        model=dist.model,
        S=S,
        D=D,
        e0=e0,
        d0norm=d0norm,
        Cnorm=Cnorm,
        P=(float(sc.weights.P[0]), float(sc.weights.P[1])),
        Q=(float(sc.weights.Q[0]), float(sc.weights.Q[1])),
        weights_free=weights_free,
        wgrid=_weight_grid(sc, bounds, weights_free),
        k_fixed=tuple(  # type: ignore[arg-type]
            getattr(sc.terminal, k) if (k in fixed or "terminal" in fixed) else None
            for k in ("k1", "k2")
        ),
        k_bounds=(bounds.get("k1"), bounds.get("k2")),
        L1=L1,
        peak=_q_upper(base, "transient_peak") if ot.applies("theorem1.2") else None,
        v_fixed=v_fixed,
        e_fixed=e_fixed,
    )
    skip = set(pb.design_ids()) | set(pb.eta_ids())
    if observer_free:
        skip |= {"observer.hurwitz"}
    for c in base.conditions:
        if c.id in skip:
            continue
        nmv = c.normalized_margin if c.in_objective else math.nan
        # a float check that does not fail does not block (it never "holds", see records)
        pb.const[c.id] = (float(nmv), c.verdict == "holds" or not c.in_verdict)
    return pb


def _initial_error(sc: Scenario, base: Any) -> tuple[float | None, float | None, float | None]:
    """``(e0, ||d(t0)||, ||C||)``: the bound on the initial estimation error of Algorithm 1.

    Theorem 1 (1), (15): ``|e_dv(t0)| = |d_v(t0)|`` (``eta`` for a bounded model); Theorem 1
    (2), (22): ``||e_d(t0)|| = ||d(t0)||`` from the analysis, with ``||C||`` rounded up.
    """
    dist = sc.disturbance
    if sc.observer.type.applies("theorem1.1"):
        if dist.model == "harmonic":
            return _harmonic_at0(sc), None, None
        if dist.model == "constant":
            return abs(float(dist.value)), None, None  # type: ignore[arg-type]
        return float(dist.eta), None, None
    Cnorm = float(np.linalg.norm(np.asarray(sc.observer.C, dtype=float))) * (1 + 4e-16)
    d0norm = _q_upper(base, "exosystem_state_norm")
    return d0norm, d0norm, Cnorm


def _weight_grid(
    sc: Scenario, bounds: Mapping[str, tuple[float, float]], free: bool
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Per axis ``(p, q)`` candidates: a 25 x 25 log grid (+ the scenario's) if free, else its own."""
    grids = []
    for i in range(2):
        p0, q0 = float(sc.weights.P[i]), float(sc.weights.Q[i])
        if free:
            plo, phi_ = bounds.get(f"P{i + 1}", (p0 / 10.0, p0 * 10.0))
            qlo, qhi = bounds.get(f"Q{i + 1}", (q0 / 10.0, q0 * 10.0))
            PG, QG = np.meshgrid(
                np.geomspace(plo, phi_, 25), np.geomspace(qlo, qhi, 25), indexing="ij"
            )
            pg, qg = np.append(PG.ravel(), p0), np.append(QG.ravel(), q0)
        else:
            pg, qg = np.array([p0]), np.array([q0])
        grids.append((pg, qg))
    return grids[0], grids[1]


def _fixed_design(sc: Scenario, fixed: frozenset[str]) -> tuple[float | None, float | None]:
    """``varrho`` (26) and ``eps`` (28) kept at the scenario's values when ``fixed`` says so."""
    v_fixed = e_fixed = None
    if "varrho" in fixed:
        if sc.varrho is None:
            raise ScenarioError(
                "design.varrho",
                "<missing>",
                "a value when fixed= contains 'varrho'",
                "(26), Lemma 3",
            )
        v_fixed = float(sc.varrho)
    if "eps" in fixed:
        if sc.eps is None:
            raise ScenarioError(
                "design.eps", "<missing>", "a value when fixed= contains 'eps'", "(28)"
            )
        e_fixed = float(sc.eps)
    return v_fixed, e_fixed
