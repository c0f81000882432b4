"""The offline conditions of the paper, evaluated rigorously: Lemma 1, Lemma 2 as used in
(34), the observers (Propositions 1-2), Assumptions 1-2, Lemmas 3-4, Theorem 1 and
Remark 2; plus the sets of ``varrho`` and ``eps`` for which they hold.

Every margin is computed in ball arithmetic (python-flint ``arb``, 128 bits)
from the scenario's floats taken as exact binary numbers, and rounded
outward.  A verdict is ``holds`` only when the whole enclosure of the margin
lies on the right side of zero, ``fails`` only when it lies entirely on the
wrong side, and ``inconclusive`` otherwise.  Quantities that come from a
computation rather than a formula (the transient peak of ``W - LC``, the
supremum of a harmonic disturbance) enter as certified enclosures from
:mod:`drmpc_verify.rigorous.transient` and :mod:`drmpc_verify.rigorous.harmonic`.

Each condition records its ``source``: ``"paper"`` for a condition the paper
states, ``"proof"`` for an obligation that the paper's proofs use without
stating it (e.g. that the terminal controller's inputs stay inside the
*tightened* input set (26), or Lemma 2's Lipschitz constant for inputs in the
tightened set), ``"repaired"`` for a condition that replaces a step of the proofs
which does not hold for the loop as Algorithm 1 runs it (under
``reading.compensation == "held"``: ``lemma3.1_held``, ``lemma3.2_held``,
``docs/derivations/held-compensation.md``).  All enter the verdict: a ``holds`` must
mean the proof goes through.

The equation-consistency checks (``consistency.*``) derive (6), (15), (20) by
algorithmic differentiation with CasADi and compare with the printed forms at
random points.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from drmpc_verify.certify.context import _build_ctx
from drmpc_verify.certify.records import (
    PREC,
    VERDICTS,
    ConditionCheck,
    Quantity,
    _flint,
    verdict_of,
    worst_verdict,
)
from drmpc_verify.certify.sets import _gap, _intersect, _maximise, _mid_margin, _solve_set
from drmpc_verify.certify.static import _static_conditions, printed_gain_findings
from drmpc_verify.certify.table import (
    _eval_spec,
    _in_objective,
    _lam_r,
    _norm_margin,
    _r,
    _Spec,
    _specs,
    _varrho_dependent,
    lemma31_bound,
)
from drmpc_verify.scenario import LAMBDA_R_READINGS, TIGHTENINGS, Reading, check_compensation

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "VERDICTS",
    "ConditionCheck",
    "Quantity",
    "Analysis",
    "analyse",
    "verdict_of",
    "worst_verdict",
]


# --------------------------------------------------------------------------- analysis
@dataclass(frozen=True, slots=True, kw_only=True)
class Analysis:
    """Result of :func:`analyse`: every condition at the chosen ``varrho``, ``eps``.

    Attributes
    ----------
    conditions : tuple of ConditionCheck
        All conditions (static, then those depending on ``varrho``/``eps``).
    checks : tuple of ConditionCheck
        Informational findings about printed numbers (do not enter the verdict).
    varrho, eps : float
        The values the conditions were evaluated at; ``*_source`` says where they
        came from (``scenario``, ``argument`` or ``witness``).
    feasible_varrho : list of [lo, hi]
        Set of ``varrho`` in ``[0, a)`` where every ``varrho``-dependent
        condition holds (at the chosen ``eps``); ``feasible_varrho_paper``: the
        same for the conditions the paper states (``source == "paper"``).
    varrho_sets : dict
        Each ``varrho``-dependent condition's own set.
    conflicts : list of dict
        When ``feasible_varrho`` is empty: pairs of conditions whose sets are
        disjoint, with the gap between them.
    feasible_eps : list of [lo, hi]
        Set of ``eps`` where every ``eps``-dependent condition holds at ``varrho``.
    """

    scenario: Scenario
    reading: Reading
    varrho: float
    eps: float
    varrho_source: str
    eps_source: str
    quantities: dict[str, Quantity]
    conditions: tuple[ConditionCheck, ...]
    checks: tuple[ConditionCheck, ...]
    feasible_varrho: list[list[float]]
    feasible_varrho_paper: list[list[float]]
    varrho_sets: dict[str, list[list[float]]]
    witness_varrho: float
    conflicts: list[dict[str, Any]]
    feasible_eps: list[list[float]]
    verdict: str

    def condition(self, cid: str) -> ConditionCheck:
        """The condition with id ``cid``.

        Parameters
        ----------
        cid : str
            A condition id (as in :attr:`conditions`).

        Returns
        -------
        ConditionCheck

        Raises
        ------
        KeyError
            If no condition has that id.
        """
        for c in self.conditions:
            if c.id == cid:
                return c
        raise KeyError(cid)

    @property
    def min_normalized_margin(self) -> float:
        """Smallest normalized margin over the conditions in the objective (NaN if none is finite).

        The design searches maximise it; the conditions attaining it are :meth:`binding_conditions`.
        """
        vals = [
            c.normalized_margin
            for c in self.conditions
            if c.in_objective and math.isfinite(c.normalized_margin)
        ]
        return min(vals) if vals else math.nan

    def binding_conditions(self, rtol: float = 1e-6) -> list[str]:
        """Ids of the conditions whose normalized margin is (within ``rtol``) the smallest.

        Parameters
        ----------
        rtol : float, optional
            Relative tolerance on :attr:`min_normalized_margin` (``1e-6`` by default, at least
            absolute ``rtol``).

        Returns
        -------
        list of str
            In the order of :attr:`conditions`; only conditions in the objective with a finite
            margin.
        """
        m = self.min_normalized_margin
        return [
            c.id
            for c in self.conditions
            if c.in_objective
            and math.isfinite(c.normalized_margin)
            and c.normalized_margin <= m + rtol * max(1, abs(m))
        ]


def analyse(
    scenario: Scenario,
    *,
    reading: Reading | None = None,
    varrho: float | None = None,
    eps: float | None = None,
) -> Analysis:
    """Evaluate every offline condition of the paper on a design.

    Parameters
    ----------
    scenario : Scenario
    reading : Reading, optional
        Overrides ``scenario.reading``.
    varrho, eps : float, optional
        Override the scenario's values.  Where neither gives a value, the
        witness is used: the value in ``[0, a)`` (resp. in ``(0, r)``) with the
        largest smallest normalized margin over the conditions that depend on it.

    Returns
    -------
    Analysis
    """
    fl = _flint()
    old = fl.ctx.prec
    fl.ctx.prec = PREC
    try:
        return _analyse(scenario, reading or scenario.reading, varrho, eps)
    finally:
        fl.ctx.prec = old


def _analyse(sc: Scenario, reading: Reading, varrho: float | None, eps: float | None) -> Analysis:
    """:func:`analyse` at the working precision: the static conditions, then the table's at
    the chosen (or witness) ``varrho``, ``eps``, with the sets where they hold."""
    _check_arguments(sc, reading, varrho, eps)
    arb = _flint().arb
    cx = _build_ctx(sc, reading)
    static = _static_conditions(cx)
    search = _Search(cx, _specs(cx))
    v_src = (
        "argument" if varrho is not None else ("scenario" if sc.varrho is not None else "witness")
    )
    e_src = "argument" if eps is not None else ("scenario" if sc.eps is not None else "witness")
    v_fix = varrho if varrho is not None else sc.varrho
    e_fix = eps if eps is not None else sc.eps
    v_use = float(v_fix) if v_fix is not None else search.witness_varrho(e_fix)
    e_use = float(e_fix) if e_fix is not None else search.best_eps(v_use)
    vsets = search.sets_at(lambda v: e_use)
    feas = search.feasible(vsets, search.vdep)
    # ---- evaluate at (v_use, e_use)
    V, E = arb(v_use), arb(e_use)
    conds = tuple(static + [_eval_spec(cx, s, V, E) for s in search.specs])
    q = dict(cx.quantities)
    q.update(_design_quantities(cx, V, E))
    q["varrho"] = Quantity.exact("varrho", v_use, "(26), Lemma 3", f"source: {v_src}")
    q["eps"] = Quantity.exact("eps", e_use, "(28)", f"source: {e_src}")
    if cx.edv_sup is not None:
        q["estimation_error_bound"] = Quantity.of_ball(
            "estimation_error_bound", cx.edv_sup, "(15), (22), (32)", cx.edv_note
        )
    return Analysis(
        scenario=sc,
        reading=reading,
        varrho=v_use,
        eps=e_use,
        varrho_source=v_src,
        eps_source=e_src,
        quantities=q,
        conditions=conds,
        checks=tuple(printed_gain_findings(sc)),
        feasible_varrho=feas,
        feasible_varrho_paper=search.feasible(vsets, search.paper_specs),
        varrho_sets=vsets,
        witness_varrho=v_use,
        conflicts=[] if feas else _conflicts(vsets),
        feasible_eps=search.eps_set(v_use),
        verdict=worst_verdict([c.verdict for c in conds if c.in_verdict]),
    )


def _check_arguments(
    sc: Scenario, reading: Reading, varrho: float | None, eps: float | None
) -> None:
    """The readings (ambiguities A-D) and the overrides: ``varrho in [0, a)`` (Problem 1),
    ``eps > 0`` (28); a bad one raises with the field, the value and the relation expected."""
    from drmpc_verify.errors import OptionError, ScenarioError

    if reading.tightening not in TIGHTENINGS:
        raise OptionError("reading.tightening", reading.tightening, list(TIGHTENINGS))
    if reading.lambda_r not in LAMBDA_R_READINGS:
        raise OptionError("reading.lambda_r", reading.lambda_r, list(LAMBDA_R_READINGS))
    check_compensation(reading.compensation, sc.observer.kind)
    for nm, val in (("varrho", varrho), ("eps", eps)):
        if val is not None and not (isinstance(val, (int, float)) and math.isfinite(val)):
            raise ScenarioError(f"design.{nm}", val, "a finite number")
    if varrho is not None and not (0 <= varrho < sc.robot.a):
        raise ScenarioError(
            "design.varrho", varrho, f"in [0, robot.a = {sc.robot.a!r})", "r in Problem 1"
        )
    if eps is not None and not eps > 0:
        raise ScenarioError("design.eps", eps, "> 0", "(28)")


class _Search:
    """The sets of ``varrho`` and ``eps`` where the table's conditions hold, and the witness
    (the largest smallest normalized margin), for one context."""

    def __init__(self, cx: Any, specs: list[_Spec]) -> None:
        self.cx, self.specs, self.a = cx, specs, cx.sc.robot.a
        self.vdep = [s for s in specs if _varrho_dependent(cx, s)]
        e_specs = [s for s in specs if s.uses_eps]
        self.e_up = [s for s in e_specs if s.id in ("lemma3.2", "lemma4")]  # increase in eps
        self.e_dn = [s for s in e_specs if s.id in ("eps_lt_r", "lemma3.1", "lemma3.1_held")]
        self.paper_specs = [s for s in self.vdep if s.source == "paper"]
        self.obj_specs = [s for s in self.vdep if _in_objective(cx, s)]
        self.obj_paper = [s for s in self.paper_specs if _in_objective(cx, s)]
        self.best_eps = functools.lru_cache(maxsize=4096)(self._best_eps)

    def min_norm(self, v: float, e: float, which: Sequence[_Spec]) -> float:
        """The smallest normalized margin of ``which`` at ``(v, e)`` (NaN counts as -1)."""
        worst = math.inf
        arb = _flint().arb
        V, E = arb(v), arb(e)
        for s in which:
            nm = _norm_margin(self.cx, s, V, E)
            worst = min(worst, nm if math.isfinite(nm) else -1.0)
        return worst

    def _best_eps(self, v: float) -> float:
        """Maximin over eps at fixed varrho: the crossing of the increasing and decreasing margins."""
        r = float(_r(self.cx, _flint().arb(v)).mid())
        if not r > 0:
            return 1e-12
        lo, hi = 1e-9 * r, r * (1 - 1e-12)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if self.min_norm(v, mid, self.e_up) < self.min_norm(v, mid, self.e_dn):
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def sets_at(self, e_for: Callable[[float], float]) -> dict[str, list[list[float]]]:
        """Each varrho-dependent condition's set in ``[0, a)`` at ``eps = e_for(varrho)``."""

        def margin_of(spec: Any) -> Callable[[float], float]:
            return lambda v: _mid_margin(self.cx, spec, v, e_for(v))

        return {s.id: _solve_set(margin_of(s), 0.0, self.a, s.strict) for s in self.vdep}

    def feasible(
        self, vs: dict[str, list[list[float]]], which: Sequence[_Spec]
    ) -> list[list[float]]:
        """The intersection of the sets of ``which`` in ``[0, a)``."""
        out: list[list[float]] = [[0.0, self.a]]
        for s in which:
            out = _intersect(out, vs[s.id])
        return out

    def witness_varrho(self, e_fix: float | None) -> float:
        """The witness ``varrho``: the largest smallest normalized margin, searched in the most
        demanding set that is non-empty: all conditions; else the paper's stated ones; else
        ``[0, a)``.  With ``eps`` free, the maximin over ``(varrho, eps)`` (eps by
        :meth:`best_eps`)."""
        a = self.a
        score: Callable[[float], float]
        if e_fix is not None:
            vs0 = self.sets_at(lambda v: float(e_fix))
            f_all, f_pap = self.feasible(vs0, self.vdep), self.feasible(vs0, self.paper_specs)
            if f_all:
                region, which = f_all, self.obj_specs
            elif f_pap:
                region, which = f_pap, self.obj_paper
            else:
                region, which = [[0.0, a]], self.obj_paper or self.obj_specs

            def score(v: float) -> float:
                return self.min_norm(v, float(e_fix), which)
        else:
            # all conditions first, then the paper's stated ones if no varrho satisfies all
            region = [[0.0, a]]
            which = self.obj_specs

            def score(v: float) -> float:
                return self.min_norm(v, self.best_eps(v), which)

            _, s_try = _maximise(score, 0.0, a)
            if s_try < 0 and self.obj_paper:
                which = self.obj_paper
        best_v, best_s = None, -math.inf
        for lo_i, hi_i in region:
            v_i, s_i = _maximise(score, lo_i, hi_i)
            if s_i > best_s:
                best_v, best_s = v_i, s_i
        return float(best_v)  # type: ignore[arg-type]

    def eps_set(self, v_use: float) -> list[list[float]]:
        """The set of ``eps`` where every eps-dependent condition holds at ``v_use``."""
        cx = self.cx
        r_use = float(_r(cx, _flint().arb(v_use)).mid())
        feps: list[list[float]] = [[0.0, max(r_use, 0.0) * 4 + 1e-12]]

        def eps_margin_of(spec: Any) -> Callable[[float], float]:
            return lambda e: _mid_margin(cx, spec, v_use, e) if e > 0 else -1.0

        for s in self.specs:
            if s.uses_eps:
                st = _solve_set(eps_margin_of(s), 1e-15, max(r_use, 1e-12) * 4, s.strict, n=64)
                feps = _intersect(feps, st)
        return feps


def _conflicts(vsets: dict[str, list[list[float]]]) -> list[dict[str, Any]]:
    """When no varrho satisfies every condition: the pairs of conditions whose sets are
    disjoint (with the gap between them), and the conditions that fail for every varrho."""
    conflicts: list[dict[str, Any]] = []
    ids = list(vsets)
    for i in range(len(ids)):
        for j in range(i + 1, len(ids)):
            A_, B_ = vsets[ids[i]], vsets[ids[j]]
            if not _intersect(A_, B_):
                sets = {ids[i]: A_, ids[j]: B_}
                conflicts.append(
                    {"conditions": [ids[i], ids[j]], "sets": sets, "gap": _gap(A_, B_)}
                )
    for sid, st in vsets.items():
        if not st:
            conflicts.append(
                {
                    "conditions": [sid],
                    "sets": {sid: []},
                    "gap": None,
                    "note": "fails for every varrho in [0, a)",
                }
            )
    return conflicts


def _design_quantities(cx: Any, V: Any, E: Any) -> dict[str, Quantity]:
    """The quantities at the design values: ``lambda_r`` (Lemma 1), ``r`` (27), the levels of
    ``Omega_f`` and ``Omega``, Lemma 3 (1)'s bound on varrho, and under held compensation the
    constants of Theorem 2 (:func:`~drmpc_verify.certify.held.held_quantities`)."""
    lam = _lam_r(cx, V)
    r = _r(cx, V)
    rows = (
        ("lambda_r", lam, "Lemma 1, Problem 1", f"reading: {cx.reading.lambda_r}"),
        ("r", r, "Problem 1, (27)", "r = (a - varrho)(1 - lambda_r)/sqrt(k1^2 + k2^2)"),
        (
            "omega_f_level",
            (cx.a - V) * (1 - lam),
            "Lemma 3, Omega_f",
            "Omega_f = {k1|x| + k2|y| < (a - varrho)(1 - lambda_r)}",
        ),
        (
            "omega_level",
            cx.a * (1 - _flint().arb(2).sqrt() * cx.vr / cx.a),
            "Lemma 1, Omega",
            "Omega = {k1|x| + k2|y| < a(1 - lambda_r)} with lambda_f = 1, lambda_r as in Lemma 1",
        ),
        (
            "lemma3_varrho_bound",
            lemma31_bound(cx, V, E),
            "Lemma 3 (1)",
            "e^{-aT}(r - eps)/delta",
        ),
    )
    q = {nm: Quantity.of_ball(nm, val, ref, note) for nm, val, ref, note in rows}
    if cx.reading.compensation == "held":
        from drmpc_verify.certify.held import held_quantities

        q.update(held_quantities(cx, V, E, r))
    return q
