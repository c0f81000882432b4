"""The built-in monitors, registered in the order of the report (see :mod:`.registry`).

Each row of the tables below states one inequality of Sec. V / the appendix and reads its
sides from the quantities of :class:`~drmpc_verify.monitors.context.MonitorContext` (computed
once for the whole run); the module docstring of :mod:`drmpc_verify.monitors.core` describes
them and their tolerances.  A row's ``applies`` names the readings of the compensation
(ambiguity D) it is derived for, else its kind is ``"stronger"``: e.g. (34) with
``int |e_dv|`` is the proof's step for a continuously applied ``dhat_v``; under the held
compensation of Algorithm 1 the plant's mismatch is ``d_v - dhat_v(t_k)`` and the repaired
monitors (:mod:`.repaired`) state what is proved.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.monitors.bounds import (
    bound_34,
    bound_45,
    bound_47,
    dob19_transient_bound,
    rate_sup_upper,
)
from drmpc_verify.monitors.registry import Inequality, Sides, register, register_table

if TYPE_CHECKING:
    from drmpc_verify.monitors.context import MonitorContext
    from drmpc_verify.monitors.records import MonitorTrace

__all__: list[str] = []


_PEAKS: dict[bytes, float] = {}


def _certified_peak(A: np.ndarray) -> float:
    """Upper end of :func:`drmpc_verify.rigorous.transient.transient_peak` of ``A``, kept per
    matrix for the process (a campaign or a property run monitors many runs of one observer)."""
    from drmpc_verify.rigorous.transient import transient_peak

    A = np.ascontiguousarray(A, dtype=float)
    key = A.tobytes() + str(A.shape).encode()
    if key not in _PEAKS:
        if len(_PEAKS) > 64:
            _PEAKS.pop(next(iter(_PEAKS)))
        _PEAKS[key] = float(transient_peak(A).upper)
    return _PEAKS[key]


_DESIGNS: dict[Any, Any] = {}


def _observer_design(obs: Any) -> Any:
    """:func:`drmpc_verify.paper.observers.design_observer` of ``obs`` (a frozen, hashable
    :class:`~drmpc_verify.paper.observers.Observer`), kept for the process: the placement of
    DOB (19) runs in rational arithmetic, and a campaign worker monitors many runs of one
    observer.  The cached design's arrays are read-only."""
    from drmpc_verify.paper.observers import design_observer

    try:
        hit = _DESIGNS.get(obs)
    except TypeError:  # not hashable: no cache
        return design_observer(obs)
    if hit is None:
        hit = design_observer(obs)
        for arr in (hit.W, hit.C, hit.L):
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)
        if len(_DESIGNS) > 64:
            _DESIGNS.pop(next(iter(_DESIGNS)))
        _DESIGNS[obs] = hit
    return hit


def eaT(c: MonitorContext) -> float:
    """``e^{aT}`` of (35)-(49) for the run's scenario."""
    return math.exp(c.sc.robot.a * c.sc.horizon.T)


def _held_note() -> str:
    return (
        "(34) as printed bounds the deviation by int |e_dv| = int |d_v - dhat_v(tau)|; the "
        "plant receives u* - [dhat_v(t_k), 0] held over the step, so the mismatch is "
        "d_v(tau) - dhat_v(t_k)"
    )


# --------------------------------------------------------------------------- Theorem 1
@register("ocp.solved")
def _ocp_solved(c: MonitorContext) -> MonitorTrace:
    run = c.run
    solved_t, solved_l = c.t, np.where(np.asarray(run.success[: c.K], bool), 0.0, 1.0)
    if run.stopped_at is not None:  # the solve that stopped the run (no candidate to apply)
        solved_t = np.append(c.t, run.stopped_at)
        solved_l = np.append(solved_l, 1.0)
    return c.trace(
        "ocp.solved",
        reference="Theorem 1",
        kind="theorem",
        statement="Problem 1 was solved at t_k (solver success; a run that stopped because "
        "Problem 1 had no solution counts as a failure at that time)",
        at=solved_t,
        lhs=solved_l,
        rhs=0.0,
        tol=0.0,
    )


def _b45(c: MonitorContext, I: np.ndarray) -> np.ndarray:
    h = c.sc.horizon
    return bound_45(I, a=c.sc.robot.a, T=h.T, delta=h.delta, r=c.r, q2=c.q2)


def _b47(c: MonitorContext, I: np.ndarray) -> np.ndarray:
    return bound_47(I, a=c.sc.robot.a, T=c.sc.horizon.T, eps=c.eps, r=c.r)


def _b34(c: MonitorContext, I: np.ndarray) -> np.ndarray:
    return bound_34(I, c.sc.robot.a, c.sc.horizon.delta)


_CONT, _HELD = ("continuous",), ("held",)
_STATEMENT_34 = "||xi_f(t_{k+1}) - xi*_f(t_{k+1}|t_k)|| <= e^{a delta} int "
_STATEMENT_35 = "||p(t_k+T|t_{k+1})|| <= ||p*(t_k+T|t_k)|| + "
_AS_APPLIED = " with (30) as applied"

register_table(
    [
        # candidate (31): recursive feasibility (Theorem 1 via Lemmas 3-4)
        Inequality(
            "candidate.input_26",
            "(31), (26), Lemma 1",
            "theorem",
            "every input of the candidate (31) at t_{k+1} (tail and (13)) lies in the "
            "tightened set (26): index <= 1",
            "next",
            lambda c: (1.0 - c.q["c26"], 1.0, c.tol.input_atol),
        ),
        Inequality(
            "candidate.state_27",
            "(31), (27), Lemma 3 (2)",
            "theorem",
            "the candidate's nominal error satisfies ||p(t_{k+1}+j delta)|| <= r T/(j delta),"
            " j = 1..N",
            "next",
            lambda c: (-c.q["c27"], 0.0, c.tol.state_atol),
        ),
        Inequality(
            "candidate.terminal_28",
            "(31), (28), Lemma 4",
            "theorem",
            "the candidate ends in Omega_eps: ||p(t_{k+1}+T|t_{k+1})|| <= eps",
            "next",
            lambda c: (c.q["p_end_c"], c.eps, c.tol.state_atol),
        ),
        # Lemmas 3-4
        Inequality(
            "lemma3.eq34",
            "Lemma 3, (34)",
            "proof",
            _STATEMENT_34 + "|e_dv|",
            "next",
            lambda c: (c.q["gap34"], _b34(c, c.q["I_e"]), c.tol.state_atol),
            applies=_CONT,
        ),
        Inequality(
            "lemma3.eq34_zoh",
            "Lemma 3, (34)" + _AS_APPLIED,
            "proof",
            _STATEMENT_34 + "|d_v - dhat_v(t_k)| (the mismatch under the held compensation (30))",
            "next",
            lambda c: (c.q["gap34"], _b34(c, c.q["I_zoh"]), c.tol.state_atol),
            applies=_HELD,
            note=_held_note(),
        ),
        Inequality(
            "lemma3.eq35",
            "Lemma 3, (35)",
            "proof",
            _STATEMENT_35 + "e^{aT} int |e_dv| (measured)",
            "next",
            lambda c: (c.q["p_kT"], c.q["p_end_opt"] + eaT(c) * c.q["I_e"], c.tol.state_atol),
            applies=_CONT,
        ),
        Inequality(
            "lemma3.eq35_zoh",
            "Lemma 3, (35)" + _AS_APPLIED,
            "proof",
            _STATEMENT_35 + "e^{aT} int |d_v - dhat_v(t_k)|",
            "next",
            lambda c: (c.q["p_kT"], c.q["p_end_opt"] + eaT(c) * c.q["I_zoh"], c.tol.state_atol),
            applies=_HELD,
        ),
        Inequality(
            "lemma3.eq35_printed",
            "Lemma 3, (35)",
            "proof",
            _STATEMENT_35 + "varrho delta e^{aT} (as printed)",
            "next",
            lambda c: (
                c.q["p_kT"],
                c.q["p_end_opt"] + c.varrho * c.sc.horizon.delta * eaT(c),
                c.tol.state_atol,
            ),
            applies=("continuous", "predictive"),
        ),
        Inequality(
            "lemma3.eq36",
            "Lemma 3, (36)",
            "proof",
            "||p(t_k+T|t_{k+1})|| <= r",
            "next",
            lambda c: (c.q["p_kT"], c.r, c.tol.state_atol),
        ),
        Inequality(
            "lemma4.eq41",
            "Lemma 4, (41)",
            "proof",
            "||p(t_{k+1}+T|t_{k+1})|| <= ||p(t_k+T|t_{k+1})|| e^{-k delta} under (13)",
            "next",
            lambda c: (
                c.q["p_end_c"],
                c.q["p_kT"] * math.exp(-c.sc.terminal.k_min * c.sc.horizon.delta),
                c.tol.state_atol,
            ),
        ),
        # Theorem 2
        Inequality(
            "value.eq49",
            "Theorem 2, (49)",
            "theorem",
            "V(t_{k+1}) - V(t_k) <= rhs of (49) with the measured int |e_dv|",
            "next",
            lambda c: (c.q["dV"], c.q["rhs49"], c.q["tol49"]),
            applies=_CONT,
            names_q=True,
            note="tolerance = discretisation gap of the candidate, max(0, J_OCP(ZOH form of "
            "(31)) - J((31))), + quadrature error of V(t_k) + value_atol + value_rtol |V|",
        ),
        Inequality(
            "value.eq49_zoh",
            "(49)" + _AS_APPLIED,
            "proof",
            "V(t_{k+1}) - V(t_k) <= rhs of (49) with int |d_v - dhat_v(t_k)| in place of "
            "int |e_dv|",
            "next",
            lambda c: (c.q["dV"], c.q["rhs49_zoh"], c.q["tol49"]),
            applies=_HELD,
        ),
        Inequality(
            "value.eq43",
            "(43)",
            "proof",
            "V(t_{k+1}) <= J(candidate (31)): the optimum is at least as good as the "
            "candidate (the candidate in its ZOH form, costed by the OCP's own quadrature)",
            "next",
            lambda c: (
                c.q["Vn"],
                c.q["J_zoh_q"],
                c.tol.value_atol + c.tol.value_rtol * np.abs(c.q["Vn"]),
            ),
            note="the OCP optimises over piecewise-constant inputs, so the comparison is with "
            "the ZOH form of (31) ((13) evaluated at t_k + T and held) in the OCP's "
            "discretisation",
        ),
        Inequality(
            "value.eq45",
            "(44)-(45)",
            "proof",
            "Delta V_1 <= rhs of (45)",
            "next",
            lambda c: (c.q["dv1"], _b45(c, c.q["I_e"]), c.tol.value_atol),
            applies=_CONT,
            names_q=True,
        ),
        Inequality(
            "value.eq47",
            "(46)-(47), (12)",
            "proof",
            "Delta V_2 <= 1/2 e^{aT} (eps + r) int |e_dv|",
            "next",
            lambda c: (c.q["dv2"], _b47(c, c.q["I_e"]), c.tol.value_atol),
            applies=_CONT,
        ),
        Inequality(
            "value.eq45_zoh",
            "(44)-(45)" + _AS_APPLIED,
            "proof",
            "Delta V_1 <= rhs of (45) with int |d_v - dhat_v(t_k)|",
            "next",
            lambda c: (c.q["dv1"], _b45(c, c.q["I_zoh"]), c.tol.value_atol),
            applies=_HELD,
            names_q=True,
        ),
        Inequality(
            "value.eq47_zoh",
            "(46)-(47)" + _AS_APPLIED,
            "proof",
            "Delta V_2 <= 1/2 e^{aT} (eps + r) int |d_v - dhat_v(t_k)|",
            "next",
            lambda c: (c.q["dv2"], _b47(c, c.q["I_zoh"]), c.tol.value_atol),
            applies=_HELD,
        ),
        # inputs
        Inequality(
            "remark2.applied_in_U",
            "Remark 2, (2), (30)",
            "claim",
            "the applied input u* - [dhat_v, 0] lies in U: |v|/a + |w|/b <= 1",
            "now",
            lambda c: (c.q["idx_applied"], 1.0, c.tol.input_atol),
        ),
        Inequality(
            "ocp.tightened_26",
            "(26)",
            "proof",
            "the solver's first input lies in the tightened set (26)",
            "now",
            lambda c: (c.q["idx26"], 1.0, c.tol.input_atol),
        ),
        # observers
        Inequality(
            "observer.within_varrho",
            "Lemma 3 (1), Theorem 1",
            "proof",
            "max |e_dv| over [t_k, t_{k+1}] <= varrho",
            "now",
            lambda c: (
                c.run.max_edv[: c.K],
                c.varrho,
                c.tol.edv_atol + c.tol.edv_rtol * c.varrho,
            ),
        ),
    ]
)


def _edv_tol(c: MonitorContext, bound: Any) -> Any:
    """The observer monitors' tolerance on a bound of ``|e_dv|``."""
    return c.tol.edv_atol + c.tol.edv_rtol * bound


def _iss_15(c: MonitorContext) -> Sides | None:
    """DOB (14): (15) is ISS in ``d_v'``; the bound is monotone in ``t`` between ``|e0|`` and
    ``D/L1``, so its max over a step is at an end."""
    obs = _observer_design(c.sc.observer) if c.K else None
    D = rate_sup_upper(c.sc)
    if obs is None or not obs.type.applies("theorem1.1") or D is None:
        return None
    t0, e0 = float(c.t[0]), float(c.run.e_dv[0])
    b = np.maximum(
        obs.type.error_bound(obs, c.t - t0, e0, D),
        obs.type.error_bound(obs, c.t + c.sc.horizon.delta - t0, e0, D),
    )
    return c.run.max_edv[: c.K], b, _edv_tol(c, b)


def _exosystem_start(c: MonitorContext) -> tuple[Any, float] | None:
    """DOB (19) (Theorem 1 (2)): its design and ``||e_d(t0)|| = ||d(t0)||`` (``dhat(t0) = 0``
    by Algorithm 1), None for another observer or a disturbance without exosystem state."""
    from drmpc_verify.paper.observers import exosystem_state

    obs = _observer_design(c.sc.observer) if c.K else None
    if obs is None or obs.type.applies("theorem1.1"):
        return None
    sc = c.sc
    d0 = exosystem_state(sc.disturbance, sc.observer.frequencies, sc.observer.C, float(c.t[0]))
    return None if d0 is None else (obs, float(np.linalg.norm(d0)))


def _bound_32(c: MonitorContext) -> Sides | None:
    """(22), (32): the exact transient norm on a grid of each step, plus what the grid may
    miss of the sup (at most h/2 max |d/dt bound|, with a margin)."""
    start = _exosystem_start(c)
    if start is None:
        return None
    obs, ed0 = start
    A, C = obs.A_err, np.asarray(obs.C, dtype=float)
    delta, sub = c.sc.horizon.delta, 8
    grid = (c.t - float(c.t[0]))[:, None] + delta * np.linspace(0.0, 1.0, sub + 1)[None, :]
    vals = dob19_transient_bound(grid.reshape(-1), A, C, ed0).reshape(grid.shape)
    dvals = dob19_transient_bound(
        grid.reshape(-1), A, (C.reshape(1, -1) @ A).reshape(-1), ed0
    ).reshape(grid.shape)
    slack = 0.5 * (delta / sub) * dvals.max(axis=1) * 1.5
    return c.run.max_edv[: c.K], vals.max(axis=1) + slack, _edv_tol(c, vals.max(axis=1) + slack)


def _bound_32_certified(c: MonitorContext) -> Sides | None:
    """(32) with the certified peak of ``||e^{(W-LC)t}||``."""
    start = _exosystem_start(c)
    if start is None:
        return None
    obs, ed0 = start
    bound = float(np.linalg.norm(np.asarray(obs.C, dtype=float))) * _certified_peak(obs.A_err) * ed0
    return c.run.max_edv[: c.K], bound, _edv_tol(c, bound)


register_table(
    [
        Inequality(
            "observer.iss_15",
            "(15), Proposition 1",
            "theorem",
            "max |e_dv| over each step <= max over the step of e^{-L1 t}|e_dv(t0)| + "
            "sup|d'|/L1 (1 - e^{-L1 t})",
            "now",
            _iss_15,
            note=lambda c: f"sup|d'| <= {rate_sup_upper(c.sc)!r} from the disturbance class",
        ),
        Inequality(
            "observer.bound_32",
            "(22), (32)",
            "theorem",
            "max |e_dv| over each step <= max over the step of ||C e^{(W-LC)t}|| ||e_d(t0)||",
            "now",
            _bound_32,
            note="e_d(t0) = d(t0) (z2(t0) = -q2(xi_f(t0)), Algorithm 1)",
        ),
        Inequality(
            "observer.bound_32_certified",
            "(32), Theorem 1 (2)",
            "theorem",
            "max |e_dv| over each step <= ||C|| sup_t ||e^{(W-LC)t}|| ||e_d(t0)|| (certified peak)",
            "now",
            _bound_32_certified,
        ),
    ]
)


register_table(
    [
        # claims stronger than the theorems
        Inequality(
            "stronger.strict_decrease",
            "(none: stronger than Theorem 2)",
            "stronger",
            "V decreases strictly at every step: V(t_{k+1}) < V(t_k)",
            "next",
            lambda c: (c.q["dV"], 0.0, 0.0),
            strict=True,
        ),
        Inequality(
            "stronger.dhat_within_varrho",
            "(none: stronger than Remark 2)",
            "stronger",
            "|dhat_v(t_k)| <= varrho",
            "now",
            lambda c: (np.abs(c.run.dhat[: c.K]), c.varrho, c.tol.edv_atol),
        ),
        # with an OCP: the ZOH candidate in the OCP's own discretisation (feasible, not better)
        Inequality(
            "candidate.ocp_feasible",
            "(31), (26)-(28)",
            "proof",
            "the ZOH form of the candidate (31) satisfies the OCP's own constraints",
            "next",
            lambda c: (
                (
                    -np.fmin(np.fmin(c.q["ocp_26"], c.q["ocp_27"]), c.q["ocp_28"]),
                    0.0,
                    c.tol.state_atol,
                )
                if c.has_ocp
                else None
            ),
        ),
        Inequality(
            "candidate.ocp_optimality",
            "(43)",
            "proof",
            "V(t_{k+1}) <= J_OCP(ZOH candidate): the solver found a point at least "
            "as good as the candidate in its own discretization",
            "next",
            lambda c: (
                (
                    c.q["Vn"],
                    c.q["ocp_J"],
                    c.tol.value_atol + c.tol.value_rtol * np.abs(c.q["ocp_J"]),
                )
                if c.has_ocp
                else None
            ),
        ),
    ]
)
