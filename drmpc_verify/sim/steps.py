"""The steps of Algorithm 1 that both closed loops share (Sec. IV-C): :class:`Run`.

:mod:`.closed_loop` (the paper's loop) and :mod:`.effects` (the loop with implementation
effects, Sec. VI-B) differ in what happens inside a sampling interval; at every ``t_k`` they
both solve the OCP and fall back on the candidate (31) (:meth:`Run.solve`, Algorithm 1,
steps 2-3), record the interval (:meth:`Run.record_interval`) into the same preallocated arrays
(:func:`new_records`), call their compiled integrator through CasADi's buffer interface
(:class:`Buffered`), weigh RK4 stage samples by Simpson's rule (:func:`simpson_weights`) and
end in the same :class:`~drmpc_verify.sim.result.SimulationResult`
(:func:`drmpc_verify.sim.assemble.assemble`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = ["Buffered", "Loop", "Run", "new_records", "simpson_weights", "stopped"]


class Run:
    """A run in progress: its records (:func:`new_records`), the plan in force, how far it got
    and why it ended; :func:`drmpc_verify.sim.assemble.assemble` makes the result of it."""

    def __init__(self, loop: Loop, build_time: float) -> None:
        sc = loop.scenario
        self.rec = new_records(loop.K, sc.horizon.N, sc.horizon.delta)
        self.build_time = build_time  # s of set-up before the loop
        self.plan: Any = None
        self.k_done = 0
        self.termination = "completed"
        self.t_loop0 = time.perf_counter()

    def start(self) -> None:
        """The loop starts now (its timing)."""
        self.t_loop0 = time.perf_counter()

    def solve(self, ocp: Any, k: int, y: np.ndarray, tk: float) -> bool:
        """Algorithm 1, steps 2-3 at ``t_k``: the plan to apply (:attr:`plan`), recorded in
        ``rec[.][k]``.

        Solves the OCP from the measured pose ``y`` (warm-started from the plan of
        ``t_{k-1}``); if the solve fails, the candidate (31) built from that plan.  False when
        the solve failed at the first step (no previous optimum for the candidate: the run
        stops, :attr:`termination` says why).
        """
        rec, plan = self.rec, self.plan
        sol = ocp.solve(y, tk, warm=plan)
        rec["status"][k] = sol.status
        rec["method"][k] = sol.method
        rec["success"][k] = sol.success
        rec["iters"][k] = sol.iterations
        rec["stime"][k] = sol.solve_time
        if sol.success:
            plan = sol
            rec["V"][k] = sol.J
        elif plan is None:
            self.stop(
                tk,
                k,
                f"the OCP has no solution ({sol.status}) and there is no previous optimum for "
                "the candidate (31)",
            )
            return False
        else:
            plan = ocp.candidate_solution(plan, y, tk, status=sol.status)
            rec["cand"][k] = True
            rec["method"][k] = "candidate(31)"
        rec["u_star"][k] = plan.u[0]
        rec["J_plan"][k] = plan.J
        rec["pred_xi"][k] = plan.xi
        rec["pred_u"][k] = plan.u
        self.plan = plan
        return True

    def stop(self, t: float, k: int, why: str) -> None:
        """The run stops at ``t`` (step ``k``) because ``why``."""
        self.termination = stopped(t, k, why)

    def record_interval(
        self, k: int, X: np.ndarray, *, int_e: float, int_res: float, max_e: float
    ) -> None:
        """Record the interval ``[t_k, t_{k+1})`` that ended in the plant state ``X``:
        ``int |e_dv|``, the residual's integral, ``max |e_dv|`` and the position error against
        the plan; the run has done ``k + 1`` steps."""
        rec = self.rec
        rec["int_e"][k] = int_e
        rec["int_res"][k] = int_res
        rec["max_e"][k] = max_e
        rec["p_fe"][k] = X[:2] - self.plan.xi[1, :2]
        self.k_done = k + 1


def stopped(t: float, k: int, why: str) -> str:
    """The termination message of a run stopped at ``t`` (step ``k``)."""
    return f"stopped at t = {t:g} s (step {k}): {why}"


def new_records(K: int, N: int, delta: float) -> dict[str, np.ndarray]:
    """The arrays a loop of ``K`` steps (horizon ``N``) fills, NaN (or empty) until recorded."""
    return {
        "t": np.arange(K + 1) * delta,
        "xi_f": np.full((K + 1, 3), np.nan),
        "dhat": np.full(K + 1, np.nan),
        "u_star": np.full((K, 2), np.nan),
        "u_app": np.full((K, 2), np.nan),
        "V": np.full(K, np.nan),
        "J_plan": np.full(K, np.nan),
        "status": np.empty(K, dtype=object),
        "method": np.empty(K, dtype=object),
        "success": np.zeros(K, dtype=bool),
        "iters": np.zeros(K, dtype=int),
        "stime": np.zeros(K),
        "cand": np.zeros(K, dtype=bool),
        "int_e": np.full(K, np.nan),
        "int_res": np.full(K, np.nan),
        "max_e": np.full(K, np.nan),
        "p_fe": np.full((K, 2), np.nan),
        "pred_xi": np.full((K, N + 1, 3), np.nan),
        "pred_u": np.full((K, N, 2), np.nan),
    }


def simpson_weights(n: int) -> np.ndarray:
    """Composite Simpson weights ``[1, 4, 2, 4, ..., 2, 4, 1]`` on ``n`` (odd) equally spaced
    points, without the factor ``h/3``."""
    w = np.full(n, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    return w


class Buffered:
    """A CasADi ``Function`` evaluated through its buffer interface on preallocated arrays.

    ``args[i]`` and ``res[i]`` are the arrays bound to input and output ``i`` (sizes from the
    function); write the inputs in place, call, read the outputs (low call overhead in a loop).
    """

    def __init__(self, F: Any) -> None:
        self._buf, self._eval = F.buffer()
        self.args = [np.zeros(F.nnz_in(i)) for i in range(F.n_in())]
        self.res = [np.zeros(F.nnz_out(i)) for i in range(F.n_out())]
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, a.data)
        for i, a in enumerate(self.res):
            self._buf.set_res(i, a.data)

    def __call__(self) -> bool:
        """Evaluate; whether it succeeded with a finite first output."""
        self._eval()
        return self._buf.ret() == 0 and bool(np.all(np.isfinite(self.res[0])))


@dataclass(frozen=True, slots=True, kw_only=True)
class Loop:
    """What a closed loop is run with: the validated arguments of :func:`drmpc_verify.sim.simulate`
    and what it built (the OCP, the disturbance, the constants of Problem 1)."""

    scenario: Scenario
    ocp: Any
    sig: Any
    constants: Any
    controller: str
    compensates: bool
    solver: str
    duration: float
    K: int
    substeps: int
    compile: Any
    progress: Callable[[int, int], None] | None
    t_wall0: float
