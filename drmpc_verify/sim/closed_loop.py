"""The closed loop of Algorithm 1: :func:`simulate`.

At every ``t_k = k delta`` (Algorithm 1, on-line stage):

1. measure ``xi_f(t_k)``; ``dhat_v(t_k)`` from the observer state;
2. solve the OCP of the controller from ``xi_f(t_k)`` (warm-started from the plan
   of ``t_{k-1}``);
3. if the solve failed: apply the candidate (31) built from the previous plan (the
   step is flagged ``candidate_applied`` and keeps the solver's status); if there is
   no previous plan (``k = 0``) the run stops cleanly (``termination`` says why);
   nothing is relaxed and nothing is dropped;
4. apply ``u = u*(t_k|t_k) - [dhat_v(t_k), 0]`` (30) for ``"drmpc"``, ``u = u*`` for the
   other controllers, held over ``[t_k, t_{k+1})``, to the true follower (3) with the
   disturbance and to the observer (see :mod:`drmpc_verify.sim.plant`).  The
   compensation follows ``scenario.reading.compensation`` (ambiguity D): ``"held"`` as
   just said (Algorithm 1, step 4); ``"continuous"`` applies ``dhat_v(t)`` of the
   observer continuously inside the sample (``u*`` held); ``"predictive"`` (DOB (19))
   applies ``C e^{W (t - t_k)} dhat(t_k)``.  ``u_applied`` records the input at ``t_k``,
   ``int_abs_residual_dv`` the integral of what the plant's velocity really misses,
   ``|d_v(tau) - c(tau)|`` with ``c`` the compensation applied;
5. record everything (:class:`~drmpc_verify.sim.result.SimulationResult`).

Algorithm 1, step 1: ``z(t_0) = -q(xi_f(t_0))``, so ``dhat_v(t_0) = 0``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.sim.assemble import _COMP_TEXT, assemble
from drmpc_verify.sim.plant import build_plant
from drmpc_verify.sim.result import SimulationResult
from drmpc_verify.sim.steps import Buffered, Loop, Run, simpson_weights

if TYPE_CHECKING:
    from drmpc_verify.paper.disturbances import Signal
    from drmpc_verify.scenario import Scenario

__all__ = ["default_substeps", "simulate", "steps_for"]


def simulate(
    scenario: Scenario,
    *,
    controller: str = "drmpc",
    duration: float | None = None,
    solver: str = "fast",
    varrho: float | None = None,
    eps: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    signal: Signal | None = None,
    plant_substeps: int | None = None,
    ocp_options: dict[str, Any] | None = None,
) -> SimulationResult:
    """Run the closed loop of Algorithm 1 (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
    controller : {"drmpc", "nominal", "robust", "minmax"}
    duration : float, optional
        Seconds; an integer multiple of ``delta``.  Default ``scenario.simulation.duration``.
    solver : {"fast", "ipopt", "fatrop", "sqp", "riccati", "ssn"}
    varrho, eps : float, optional
        Override the scenario's (or the certificate's) design values, see
        :func:`drmpc_verify.paper.terminal.problem1_constants`.
    progress : callable, optional
        Called as ``progress(k, K)`` after each step.
    signal : Signal, optional
        Disturbance to simulate instead of :func:`drmpc_verify.paper.disturbances.signal_from_scenario`.
    plant_substeps : int, optional
        RK4 steps per sampling interval for the plant and observer.  Default
        (:func:`default_substeps`): 40, more for a stiff observer (``delta`` times the
        observer error's largest eigenvalue modulus above 1.5), so that the integration
        error of ``e_dv`` stays below the monitors' tolerances.
    ocp_options : dict, optional
        Extra keyword arguments of :func:`drmpc_verify.mpc.build_ocp`.  ``compile`` defaults
        to :func:`drmpc_verify.mpc.compile.compile_policy` of the run's length (compiled C for
        150 steps or more, else only if already cached); it also applies to the plant.

    Returns
    -------
    SimulationResult
    """
    loop = _prepare(
        scenario,
        controller=controller,
        duration=duration,
        solver=solver,
        varrho=varrho,
        eps=eps,
        progress=progress,
        signal=signal,
        plant_substeps=plant_substeps,
        ocp_options=ocp_options,
    )
    if scenario.implementation.active:  # implementation effects: a loop of its own
        from drmpc_verify.sim.effects import simulate_effects

        return simulate_effects(loop)
    return _paper_loop(loop)


def default_substeps(scenario: Scenario) -> int:
    """RK4 substeps per sample: 40, or ``ceil(delta |lambda|_max / 0.0375)`` if larger.

    ``|lambda|_max`` is the largest eigenvalue modulus of the observer error dynamics ((15):
    ``L1``; (22): ``W - LC``).  40 substeps keep ``h |lambda|`` at 0.0375 for the paper's
    DOB (14) (``L1 = 15``, ``delta = 0.05``); at ``L1 = 30``, ``delta = 0.1`` they gave an
    error of 2e-9 on ``e_dv`` (against 8e-12 with 160), above the monitors' ``edv_atol``.
    """
    from drmpc_verify.paper.observers import design_observer

    A = np.atleast_2d(np.asarray(design_observer(scenario.observer).A_err, dtype=float))
    lam = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
    return max(40, math.ceil(scenario.horizon.delta * lam / 0.0375))


def steps_for(scenario: Scenario, duration: float | None) -> tuple[float, int]:
    """Validate ``duration`` (default: the scenario's) and return ``(duration, K)``.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its ``horizon.delta`` and ``simulation.duration``).
    duration : float or None
        Simulated time (s); ``None``: the scenario's.

    Returns
    -------
    duration : float
        The validated duration (s).
    K : int
        Number of sampling steps, ``duration / delta``.

    Raises
    ------
    ScenarioError
        If the duration is not a positive, finite integer multiple of ``delta``.
    """
    from drmpc_verify.validation import check_duration

    dur = scenario.simulation.duration if duration is None else duration
    dur, K = check_duration(dur, scenario.horizon.delta, name="duration")
    from drmpc_verify.limits import check_budget, run_budget

    # refuse before allocating K x (N + 1) predicted states (1e9 s asked for 149 GiB)
    check_budget(run_budget(K, scenario.horizon.N), "duration")
    return dur, K


def _prepare(
    scenario: Scenario,
    *,
    controller: str,
    duration: float | None,
    solver: str,
    varrho: float | None,
    eps: float | None,
    progress: Callable[[int, int], None] | None,
    signal: Signal | None,
    plant_substeps: int | None,
    ocp_options: dict[str, Any] | None,
) -> Loop:
    """Validate :func:`simulate`'s arguments and build the OCP (Algorithm 1, off-line stage)."""
    from drmpc_verify.certify.constants import problem1_constants
    from drmpc_verify.limits import LongRunWarning, long_run_message, run_budget
    from drmpc_verify.mpc import SOLVERS, build_ocp
    from drmpc_verify.mpc.compile import compile_policy
    from drmpc_verify.mpc.controllers import controller as lookup_controller
    from drmpc_verify.paper.disturbances import signal_from_scenario

    ctl = lookup_controller(controller)
    if solver not in SOLVERS:
        raise OptionError("solver", solver, list(SOLVERS))
    if plant_substeps is None:
        plant_substeps = default_substeps(scenario)
    if (
        isinstance(plant_substeps, bool)
        or not isinstance(plant_substeps, int)
        or plant_substeps < 1
    ):
        raise OptionError("plant_substeps", plant_substeps, "an integer >= 1")
    dur, K = steps_for(scenario, duration)
    msg = long_run_message(run_budget(K, scenario.horizon.N))
    if msg is not None:
        warnings.warn(msg, LongRunWarning, stacklevel=3)
    t_wall0 = time.perf_counter()
    sig = signal if signal is not None else signal_from_scenario(scenario)
    constants = problem1_constants(scenario, varrho=varrho, eps=eps)
    # short runs do not pay for the C compiler: compiled code only if already cached
    ocp_kw = {"compile": compile_policy(K), **(ocp_options or {})}
    ocp = build_ocp(scenario, constants, solver=solver, controller=controller, **ocp_kw)
    if (
        scenario.implementation.active
        and ctl.compensates
        and scenario.reading.compensation != "held"
    ):
        raise ScenarioError(
            "reading.compensation",
            scenario.reading.compensation,
            "'held' when [implementation] effects are on (the robot holds (30) between commands)",
            "(30), Sec. VI-B",
        )
    return Loop(
        scenario=scenario,
        ocp=ocp,
        sig=sig,
        constants=constants,
        controller=controller,
        compensates=ctl.compensates,
        solver=solver,
        duration=dur,
        K=K,
        substeps=plant_substeps,
        compile=ocp_kw["compile"],
        progress=progress,
        t_wall0=t_wall0,
    )


def _paper_loop(loop: Loop) -> SimulationResult:
    """Algorithm 1's on-line stage at every ``t_k`` (module docstring), the plant and the
    observer integrated together over each interval (:mod:`.plant`)."""
    sc, ocp, sig, K = loop.scenario, loop.ocp, loop.sig, loop.K
    comp_mode = sc.reading.compensation if loop.compensates else "held"
    plant = build_plant(sc, substeps=loop.substeps, compensation=comp_mode, compile=loop.compile)
    run = Run(loop, build_time=time.perf_counter() - loop.t_wall0)
    rec = run.rec
    t, dhat = rec["t"], rec["dhat"]
    X = np.zeros(plant.n)
    X[:3] = sc.follower.pose0
    X[3 : 3 + plant.nz] = plant.init_z(X[:3])  # Algorithm 1, step 1: z(t0) = -q(xi_f(t0))
    X[-1] = 0.0
    step = Buffered(plant.step)  # low-overhead plant calls
    Xin, uin, din = step.args[:3]
    Xout, emax_out, dhat_out = step.res
    CeW = _prediction_rows(sc, plant) if comp_mode == "predictive" else None
    # composite Simpson weights on the 2M+1 RK4 stage times (spacing h/2)
    simpson_w = simpson_weights(2 * plant.substeps + 1) * (
        sc.horizon.delta / (2 * plant.substeps) / 3.0
    )
    rec["xi_f"][0] = X[:3]
    dhat[0] = float(plant.dhat_fun(X))
    run.start()
    for k in range(K):
        tk = t[k]
        if not run.solve(ocp, k, X[:3].copy(), tk):
            break
        us = np.array(run.plan.u[0], dtype=float)
        ua = us.copy()
        if loop.compensates:
            ua[0] -= dhat[k]  # (30)
        rec["u_app"][k] = ua
        if CeW is not None:
            step.args[3][:] = CeW @ np.asarray(plant.dhat_vec_fun(X), dtype=float).reshape(-1)
        # plant + observer over [t_k, t_{k+1})
        Xin[:] = X
        Xin[-1] = 0.0
        uin[:] = ua if comp_mode == "held" else us
        din[:] = np.asarray(sig.value(plant.sample_times(tk)), dtype=float)
        if not step():
            run.stop(tk, k, "the plant integration failed")
            break
        X = Xout.copy()
        # what the compensation leaves in (3): d_v(tau) - comp(tau); held: comp = dhat_v(t_k)
        # (or 0 without (30)); continuous: dhat_v(tau), i.e. int |e_dv|; predictive: the samples
        if comp_mode == "continuous":
            res = float(X[-1])
        else:
            comp = step.args[3] if CeW is not None else (dhat[k] if loop.compensates else 0.0)
            res = float(simpson_w @ np.abs(din - comp))
        rec["xi_f"][k + 1] = X[:3]
        dhat[k + 1] = dhat_out[0]
        run.record_interval(k, X, int_e=X[-1], int_res=res, max_e=emax_out[0])
        if loop.progress is not None:
            loop.progress(k + 1, K)
    return assemble(
        loop,
        run,
        plant_desc=plant.to_dict(),
        compensation=_COMP_TEXT[comp_mode] if loop.compensates else "none: u = u*",
    )


def _prediction_rows(sc: Scenario, plant: Any) -> np.ndarray:
    """``C e^{W s}`` at the RK4 stage times ``s`` of an interval (the predictive reading of
    (30), DOB (19)); ``W`` is skew, so ``e^{Ws}`` is exact by SciPy's expm to ~1e-16."""
    from scipy.linalg import expm

    from drmpc_verify.paper.observers import design_observer

    Wm = np.asarray(design_observer(sc.observer).W, dtype=float)
    Cm = np.asarray(sc.observer.C, dtype=float)
    return np.array([Cm @ expm(Wm * float(si)) for si in plant.sample_times(0.0)])
