"""Online monitors of a closed-loop DRMPC run: the proofs of Sec. V checked step by step.

Every monitor is a margin evaluated at every sampling instant of a run; a margin
``>= -tol`` means the inequality holds there.  The monitors test the *proof's
construction* directly, on the recorded run, independently of whether the
solver happened to succeed:

``candidate.input_26``, ``candidate.state_27``, ``candidate.terminal_28``
    Recursive feasibility witness (Theorem 1 via Lemmas 3-4).  At ``t_{k+1}`` the
    candidate (31) is built from the previous optimum: its tail
    ``u*(.|t_k)`` on ``[t_{k+1}, t_k + T)``, then the terminal controller (13)
    on ``[t_k + T, t_{k+1} + T)`` (a continuous feedback, integrated on the
    nominal error dynamics (8) for one ``delta``).  It is rolled out on the
    nominal model (7) from the *actual* state ``xi_f(t_{k+1})`` and every
    constraint of Problem 1 is evaluated on it: (26) on every input (for the
    feedback piece, on a dense grid), (27) at ``tau = t_{k+1} + j delta``,
    ``j = 1..N`` (the constraint is unbounded at ``j = 0``), (28) at the end.
``lemma3.eq34``, ``lemma3.eq35``, ``lemma3.eq35_printed``, ``lemma3.eq36``, ``lemma4.eq41``
    Lemma 3's one-step deviation (34) against ``e^{a delta} I_e`` (``I_e`` the
    measured ``int |e_dv|`` over the step), the terminal deviation (35) with the
    measured ``I_e`` and as printed (``varrho delta`` in place of ``I_e``), the
    bound (36) ``<= r``, and Lemma 4's one-step contraction (41).
``lemma3.eq34_zoh``, ``lemma3.eq35_zoh``, ``value.eq45_zoh``, ``value.eq47_zoh``, ``value.eq49_zoh``
    The same bounds with ``I_zoh = int |d_v(tau) - dhat_v(t_k)|`` in place of
    ``I_e``: under (30) the compensation ``dhat_v(t_k)`` is *held* over the step,
    so the plant's mismatch is ``d_v(tau) - dhat_v(t_k)``, not
    ``e_dv(tau) = d_v(tau) - dhat_v(tau)`` as the proof of (34) writes.  The held
    compensation is read from the run as ``v*(t_k) - v_applied(t_k)`` (so a run
    without (30) gets ``int |d_v|``); the integral is recomputed by adaptive
    quadrature (the simulator's ``int_abs_residual_dv`` is a Simpson rule on its
    RK4 stage times; the two agree to its accuracy).
``value.eq49``, ``value.eq43``, ``value.eq45``, ``value.eq47``
    Value-function decrease: ``Delta V = V(t_{k+1}) - V(t_k)`` against the
    right-hand side of (49) with the measured ``I_e``; and the pieces of the
    proof: the first inequality of (43) (``V(t_{k+1}) <= J(candidate)``, which
    needs the solver's optimum to be at least as good as the candidate), (45)
    and (47).
``remark2.applied_in_U``, ``ocp.tightened_26``, ``ocp.solved``
    Remark 2: the applied input ``u_f = u* - [dhat_v, 0]`` is in U; the solver's
    first input satisfies (26); the solver reported success.
``observer.within_varrho``, ``observer.iss_15`` (DOB (14)), ``observer.bound_32`` and
``observer.bound_32_certified`` (DOB (19))
    ``max |e_dv|`` over each step against ``varrho`` (Lemma 3's hypothesis),
    against the ISS bound from (15), and against ``||C e^{(W-LC)t}|| ||e_d(t0)||``
    (exact transient norm at each ``t``) and ``||C|| peak ||e_d(t0)||`` (the
    certified peak of :func:`drmpc_verify.rigorous.transient.transient_peak`).
``stronger.*``
    Claims stronger than the theorems, monitored so that their failures are
    visible: strict decrease of ``V``, ``|dhat_v| <= varrho``.

Readings and tolerances
-----------------------
* ``q`` in (44)-(49).  The proof uses ``||x||_Q <= q ||x||``; the sound reading
  is ``q^2 = max(Q)`` (``q_reading="sqrt"``, the default).  ``q_reading="max"``
  takes ``q = max(Q)`` (so ``q^2 = max(Q)^2``), which under-bounds ``||x||_Q``
  whenever ``max(Q) < 1`` and is offered to test that reading.
* The terminal weight is ``g(p) = 1/2 ||p||^2`` as printed in (10).
* The OCP's cost is a quadrature of the integral in (10), so the recorded
  ``V = J*`` differs from the exact value of (10) along the recorded optimal
  inputs.  The monitors recompute the exact (10) for each recorded optimum
  (closed-form rollout of the piecewise-constant inputs, Gauss-Legendre on each
  interval); ``|V_k - J_exact_k|`` is the quadrature error at step ``k`` and the
  tolerance of ``value.eq49`` is ``quad_err_k + zoh_gap_k + value_atol +
  value_rtol |V_k|``, where ``zoh_gap_k = max(0, J_OCP(ZOH form of (31)) -
  J((31)))``: (49) is derived for the continuous-time candidate, while the OCP
  optimises over piecewise-constant inputs with a quadrature of (10), so its
  guarantee is ``V(t_{k+1}) <= J_OCP(ZOH form of (31))`` (``value.eq43``, which
  compares like with like: :func:`cost_quadrature` replicates the OCP's rule,
  read from the result's metadata).  The recorded value series, the exact one
  and the gaps are in ``MonitorReport.series``.
* Rollouts of piecewise-constant inputs on the nominal model (7) are exact
  (closed form); the continuous feedback (13) is integrated by classical RK4
  with ``substeps`` steps per ``delta`` (error far below the tolerances).

Evaluation
----------
Every quantity is computed once for the whole run, vectorised over the steps
(:func:`drmpc_verify.monitors.context.build_context`; the batched rollouts of
:mod:`drmpc_verify.monitors.nominal` perform the same floating-point operations as the
step-by-step functions kept there); each monitor is a registered function of those arrays
(:mod:`drmpc_verify.monitors.registry`, :mod:`drmpc_verify.monitors.definitions`).

Storage
-------
:meth:`MonitorReport.save` writes JSON; when the simulator result offers no
place to attach a report, save it next to the result file as
``<result>.monitors.json`` (:func:`report_path_for`) and read it back with
:func:`load_report`.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

# Private names below stay importable from here for the callers of the one-module version
# (falsify, notebooks, tests): hence the F401 exemptions.
from drmpc_verify.monitors.bounds import (  # noqa: F401
    Q_READINGS,
    _q2,
    bound_34,
    bound_45,
    bound_47,
    bound_49,
    dob14_iss_bound,
    dob19_transient_bound,
    rate_sup_upper,
)
from drmpc_verify.monitors.candidate import Candidate, candidate_31  # noqa: F401
from drmpc_verify.monitors.context import (  # noqa: F401
    MonitorContext,
    Tolerances,
    _ocp_margins,
    build_context,
    quadrature_of,
    zoh_mismatch,
)
from drmpc_verify.monitors.nominal import (  # noqa: F401
    _GL_NODES,
    _GL_WEIGHTS,
    TerminalRollout,
    _err,
    _ref,
    _sinc,
    _zoh_state,
    cost_exact,
    cost_quadrature,
    rollout_terminal,
    rollout_zoh,
    stage_cost_exact,
)
from drmpc_verify.monitors.records import (  # noqa: F401
    MonitorReport,
    MonitorTrace,
    _ro,
    _unjf,
    load_report,
    report_path_for,
)
from drmpc_verify.monitors.registry import evaluate_all
from drmpc_verify.monitors.rundata import RunData, _get, run_data_from_result  # noqa: F401

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "Q_READINGS",
    "MonitorTrace",
    "MonitorReport",
    "RunData",
    "monitor",
    "monitor_run",
    "load_report",
    "report_path_for",
    "rollout_zoh",
    "rollout_terminal",
    "stage_cost_exact",
    "cost_exact",
    "cost_quadrature",
    "candidate_31",
    "bound_34",
    "bound_49",
    "bound_45",
    "bound_47",
    "dob14_iss_bound",
    "dob19_transient_bound",
    "rate_sup_upper",
    "simulate_cached",
]

_zoh_mismatch = zoh_mismatch
_quadrature_of = quadrature_of


def monitor(
    result: Any,
    *,
    scenario: Scenario,
    varrho: float | None = None,
    eps: float | None = None,
    q_reading: str = "sqrt",
    value_atol: float = 1e-9,
    value_rtol: float = 1e-6,
    state_atol: float = 1e-9,
    input_atol: float = 1e-7,
    edv_atol: float = 1e-9,
    edv_rtol: float = 1e-6,
    substeps: int = 32,
    ocp: Any = None,
    signal: Any = None,
) -> MonitorReport:
    """Evaluate every monitor on a closed-loop run.

    Parameters
    ----------
    result : SimulationResult or RunData
        The recorded run (see :class:`RunData` for the fields read).
    scenario : Scenario
        The scenario that was simulated.
    varrho, eps : float, optional
        Constants of Problem 1; default: those recorded in the result, else
        :func:`drmpc_verify.paper.terminal.problem1_constants` of the scenario.
    q_reading : {"sqrt", "max"}
        Reading of ``q`` in (44)-(49) (module notes).
    value_atol, value_rtol : float
        Solver tolerance on ``V`` added to the quadrature error (``value.*``).
    state_atol, input_atol, edv_atol : float
        Absolute tolerances of the state, input and observer monitors (the
        solver's constraint tolerance and the integrators' error).
    edv_rtol : float
        Relative tolerance of the observer bounds: the plant and observer are
        integrated by RK4 with ``plant_substeps`` steps per interval, whose
        error on ``e^{-L1 t}`` is ~1e-7 relative at the paper's ``L1 h``.
    ocp : object, optional
        An OCP with ``evaluate(xi0, t, u_seq) -> (J, margins)``; when given, the
        ZOH form of the candidate is also evaluated by the OCP itself
        (``candidate.ocp_*`` monitors).
    signal : drmpc_verify.paper.disturbances.Signal, optional
        The disturbance that was simulated (default: the scenario's,
        :func:`drmpc_verify.paper.disturbances.signal_from_scenario`); used for
        ``int |d_v - dhat_v(t_k)|``.
    substeps : int, optional
        RK4 steps per interval of the terminal piece (13) of the candidate (31) (32 by default).

    Returns
    -------
    MonitorReport
    """
    run = run_data_from_result(result)
    tol = Tolerances(
        value_atol=value_atol,
        value_rtol=value_rtol,
        state_atol=state_atol,
        input_atol=input_atol,
        edv_atol=edv_atol,
        edv_rtol=edv_rtol,
    )
    ctx = build_context(
        scenario,
        run,
        varrho=varrho,
        eps=eps,
        q_reading=q_reading,
        tol=tol,
        substeps=substeps,
        quad_opts=quadrature_of(result),
        ocp=ocp,
        signal=signal,
    )
    return _report(ctx, result)


def _report(ctx: MonitorContext, result: Any) -> MonitorReport:
    """Every registered monitor on the context; where an implementation effect broke a
    hypothesis (Sec. VI-B, :mod:`drmpc_verify.sim.hypotheses`) the traces say so."""
    from drmpc_verify.sim.hypotheses import qualify, violations

    traces = evaluate_all(ctx)
    settings = _settings(ctx)
    hyp = violations(result)
    if any(v is not None for v in hyp.values()):
        traces = qualify(traces, result)
        settings["hypotheses_broken_from"] = hyp
    return MonitorReport(
        traces={tr.name: tr for tr in traces}, settings=settings, series=_series(ctx)
    )


#: ``MonitorReport.series`` taken from the context's quantities: series name -> key of ``q``
_SERIES_OF_Q = {
    "V_exact": "V_exact",
    "quad_err": "quad_err",
    "I_e": "I_e",
    "I_zoh": "I_zoh",
    "rhs49": "rhs49",
    "rhs49_zoh": "rhs49_zoh",
    "dV": "dV",
    "J_candidate": "J_cand",
    "J_candidate_zoh_ocp": "J_zoh_q",
    "zoh_gap": "zoh_gap",
    "index_applied": "idx_applied",
    "index_26": "idx26",
}


def _series(ctx: MonitorContext) -> dict[str, np.ndarray]:
    """The per-step series of the report: ``t``, ``||p(t_k)||``, ``V`` and the quantities of
    the monitors (read-only copies)."""
    run, K, t = ctx.run, ctx.K, ctx.t
    xr = np.asarray(_ref(ctx.sc, t), dtype=float).reshape(-1, 3)
    p_norm = np.linalg.norm(_err(run.xi[:K], xr)[0], axis=1) if K else np.zeros(0)
    series = {"t": t, "p_norm": p_norm, "V": run.V[:K]}
    series.update({name: ctx.q[key] for name, key in _SERIES_OF_Q.items()})
    series.update({"max_edv": run.max_edv[:K], "dhat": run.dhat[:K]})
    return {name: _ro(v) for name, v in series.items()}


def _settings(ctx: MonitorContext) -> dict[str, Any]:
    """The constants, readings and tolerances the report was computed with."""
    sc = ctx.sc
    return {
        **{name: getattr(ctx, name) for name in ("varrho", "eps", "r", "q_reading", "q2")},
        **{name: getattr(sc.reading, name) for name in ("tightening", "lambda_r")},
        **{f.name: getattr(ctx.tol, f.name) for f in dataclasses.fields(ctx.tol)},
        "substeps": ctx.substeps,
        "scenario": sc.name,
        "scenario_digest": sc.digest(),
        "constraint_27_points": "tau = t_k + j delta, j = 1..N",
        "terminal_weight": "g = 1/2 ||p||^2",
    }


_SIM_CACHE: dict[str, Any] = {}
_SIM_CACHE_SIZE = 64


def simulate_cached(
    scenario: Scenario,
    *,
    controller: str = "drmpc",
    duration: float | None = None,
    **sim_kwargs: Any,
) -> Any:
    """:func:`drmpc_verify.sim.simulate`, memoised by scenario digest and arguments.

    Runs are deterministic, so properties that look at the same scenario (and a
    strategy that checks feasibility at ``t0`` by running it) share one run.

    Parameters
    ----------
    scenario : Scenario
        The scenario to run.
    controller : str, optional
        Name in the controller registry (``"drmpc"``, Algorithm 1, by default).
    duration : float, optional
        Simulated time (s), a multiple of ``delta``; default ``scenario.simulation.duration``.
    **sim_kwargs
        Passed on to :func:`drmpc_verify.sim.simulate` (part of the key).

    Returns
    -------
    SimulationResult
        The run (the same object for the same key; at most 64 are kept).
    """
    dur = float(duration) if duration is not None else scenario.simulation.duration
    key = f"{scenario.digest()}|{controller}|{dur!r}|{sorted(sim_kwargs.items())!r}"
    if key in _SIM_CACHE:
        res = _SIM_CACHE.pop(key)
    else:
        from drmpc_verify.sim import simulate

        res = simulate(scenario, controller=controller, duration=dur, **sim_kwargs)
        while len(_SIM_CACHE) >= _SIM_CACHE_SIZE:
            _SIM_CACHE.pop(next(iter(_SIM_CACHE)))
    _SIM_CACHE[key] = res
    return res


def monitor_run(scenario: Scenario, **sim_kwargs: Any) -> tuple[Any, MonitorReport]:
    """Simulate ``scenario`` (cached, :func:`simulate_cached`) and monitor the run."""
    res = simulate_cached(scenario, **sim_kwargs)
    kw = {k: sim_kwargs[k] for k in ("varrho", "eps") if k in sim_kwargs}
    return res, monitor(res, scenario=scenario, **kw)
