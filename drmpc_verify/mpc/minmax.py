"""Min-max MPC baseline in the spirit of [35], as a tractable scenario (epigraph) program.

The paper does not state it; this is what is implemented (controller ``"minmax"``):

* disturbance scenarios ``d in {-eta, 0, +eta}`` (default; ``scenarios=`` to change),
  each constant over the horizon, entering the prediction exactly as in (3)
  (``v + d`` in the exact flow of :mod:`.transcription`);
* one input sequence per scenario with a **common first input**
  (``u^s(t_k|t_k) = u(t_k|t_k)`` for all ``s``: non-anticipativity; later inputs may
  react to the scenario, a closed-loop min-max approximation);
* epigraph form: ``min gamma`` s.t. ``J^s <= gamma`` for every scenario, ``J^s`` the
  cost (10) of scenario ``s`` with the same quadrature as Problem 1;
* per Sec. VI: every input in ``U`` (2), no state constraint (27), no compensation;
  each scenario's terminal error satisfies ``||p_rf^s(t_k + T)|| <= eps`` (28).

The applied input is the common first input.  ``V = gamma*`` (the worst-case cost).
Variables (multiple shooting) ``[u_0, (x^s_1, u^s_1, ..., x^s_N) for s, gamma]``;
``x^s_0 = xi_f(t_k)`` is substituted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.mpc.problem import TranscriptionOptions, piece_cost, terminal_function
from drmpc_verify.mpc.transcription import nodes_flow

if TYPE_CHECKING:
    from drmpc_verify.paper.terminal import Problem1Constants
    from drmpc_verify.scenario import Scenario

__all__ = ["MinMaxProblem", "minmax_problem"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MinMaxProblem:
    """The scenario NLP and the index maps needed to read and shift its solutions."""

    N: int
    delta: float
    T: float
    scenarios: tuple[float, ...]
    nlp: dict[str, Any]
    lbg: np.ndarray
    ubg: np.ndarray
    n_w: int
    idx_u0: np.ndarray  # (2,)
    idx_x: np.ndarray  # (S, N, 3): x^s_1..x^s_N
    idx_u: np.ndarray  # (S, N-1, 2): u^s_1..u^s_{N-1}
    idx_gamma: int
    rows_in0: np.ndarray  # (2,) rows of (2) on the common first input
    rows_in: np.ndarray  # (S, N-1, 2) rows of (2) on u^s_1..u^s_{N-1}
    rows_gap: np.ndarray  # (S, N, 3) dynamics rows x^s_{j+1} - F
    rows_end: np.ndarray  # (S, 2) terminal (28) and epigraph rows
    rollout: Any  # Function (xi0, xr, U[2xN], d) -> (X[3xN+1], J, hN)
    sigma: float
    eps: float
    options: TranscriptionOptions
    info: dict[str, Any]


def minmax_problem(
    scenario: Scenario,
    constants: Problem1Constants,
    opts: TranscriptionOptions | None = None,
    scenarios: tuple[float, ...] | None = None,
) -> MinMaxProblem:
    """Build the min-max scenario program (see the module docstring)."""
    opts = opts or TranscriptionOptions()
    eta = scenario.disturbance.eta
    ds = tuple(float(d) for d in (scenarios if scenarios is not None else (-eta, 0.0, eta)))
    hz = scenario.horizon
    eps = constants.eps
    stage_fn, term, xr = _scenario_functions(scenario, opts, eps)
    stage_fns = [
        lambda xx, uu, rr, dd, j=j: stage_fn(xx, uu, rr, dd, j * hz.delta) for j in range(hz.N)
    ]
    epi = _Epigraph(hz.N, len(ds))
    nlp = epi.build(ds, stage_fns, term, scenario, opts.objective_scale, xr)
    return MinMaxProblem(
        N=hz.N,
        delta=hz.delta,
        T=hz.T,
        scenarios=ds,
        nlp=nlp,
        lbg=np.array(epi.lbg, float),
        ubg=np.array(epi.ubg, float),
        n_w=epi.nw,
        idx_u0=np.array([0, 1]),
        idx_x=epi.idx_x,
        idx_u=epi.idx_u,
        idx_gamma=epi.nw - 1,
        rows_in0=np.array([0, 1]),
        rows_in=epi.rows_in,
        rows_gap=epi.rows_gap,
        rows_end=epi.rows_end,
        rollout=_rollout(hz.N, stage_fns, term),
        sigma=opts.objective_scale,
        eps=eps,
        options=opts,
        info={
            "input_set": "U",
            "state_constraint": False,
            "scenarios": list(ds),
            "terminal_radius": eps,
            "common_first_input": True,
        },
    )


def _scenario_functions(scenario: Scenario, opts: TranscriptionOptions, eps: float) -> tuple:
    """``mm_stage (x, u, xr, d, s) -> (F, L)``: the exact flow of (3) under a constant
    disturbance ``d`` and the cost (10) of one piece (the quadrature nodes at offsets
    ``i delta / M``); ``mm_term``: the terminal cost and the row (28) of radius ``eps``;
    the symbol ``xr``, which the NLP uses as its parameter (so that the scenarios share
    the terminal reference, see :func:`~drmpc_verify.mpc.problem.terminal_function`)."""
    import casadi as ca

    delta, M = scenario.horizon.delta, opts.substeps
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 2)
    xr = ca.SX.sym("xr", 3)
    d = ca.SX.sym("d")
    sj = ca.SX.sym("s")
    xs = nodes_flow(x, u, delta, M, scenario.robot.rho, opts.integrator, d)
    L, _ = piece_cost(scenario, opts, xs, u, xr, sj, [i * delta / M for i in range(M + 1)])
    stage_fn = ca.Function("mm_stage", [x, u, xr, d, sj], [xs[-1], L])
    return stage_fn, terminal_function(scenario, eps, "mm_term", xr=xr), xr


class _Epigraph:
    """The variables and rows of the epigraph NLP in the order of the module docstring, with
    the index maps of :class:`MinMaxProblem`."""

    def __init__(self, N: int, S: int) -> None:
        self.w: list[Any] = []
        self.g: list[Any] = []
        self.lbg: list[float] = []
        self.ubg: list[float] = []
        self.nw = 0
        self.ng = 0
        self.idx_x = np.zeros((S, N, 3), dtype=int)
        self.idx_u = np.zeros((S, max(N - 1, 0), 2), dtype=int)
        self.rows_in = np.zeros((S, max(N - 1, 0), 2), dtype=int)
        self.rows_gap = np.zeros((S, N, 3), dtype=int)
        self.rows_end = np.zeros((S, 2), dtype=int)

    def var(self, v: Any) -> list[int]:
        """Append the variable ``v``; its indices in ``w``."""
        self.w.append(v)
        n = int(v.shape[0])
        self.nw += n
        return list(range(self.nw - n, self.nw))

    def rows(self, expr: Any, lb: list[float], ub: list[float]) -> list[int]:
        """Append the rows ``lb <= expr <= ub``; their indices in ``g``."""
        self.g.append(expr)
        self.lbg += lb
        self.ubg += ub
        self.ng += len(lb)
        return list(range(self.ng - len(lb), self.ng))

    def input_rows(self, uu: Any, a: float, b: float) -> list[int]:
        """The four inequalities of ``U`` (2) as two two-sided rows."""
        import casadi as ca

        al, be = uu[0] / a, uu[1] / b
        return self.rows(ca.vertcat(al + be, al - be), [-1.0, -1.0], [1.0, 1.0])

    def build(
        self,
        ds: tuple[float, ...],
        stage_fns: list[Any],
        term: Any,
        sc: Scenario,
        sig: float,
        xr: Any,
    ) -> dict[str, Any]:
        """Common first input, one chain per scenario (inputs in ``U``, dynamics, (28), the
        epigraph row ``sigma (J^s - gamma) <= 0``), then ``gamma``; ``xr`` is the
        parameter ``xi_r(t_k)``.  Returns the NLP for ``nlpsol``."""
        import casadi as ca

        a, b = sc.robot.a, sc.robot.b
        xi0 = ca.SX.sym("xi0", 3)
        u0 = ca.SX.sym("u0", 2)
        gamma = ca.SX.sym("gamma")
        self.var(u0)
        self.input_rows(u0, a, b)
        for si, dval in enumerate(ds):
            xk = xi0
            Js = 0
            for j in range(len(stage_fns)):
                uk = u0
                if j > 0:
                    uk = ca.SX.sym(f"u{si}_{j}", 2)
                    self.idx_u[si, j - 1] = self.var(uk)
                    self.rows_in[si, j - 1] = self.input_rows(uk, a, b)
                F, L = stage_fns[j](xk, uk, xr, dval)
                Js += L
                xk = ca.SX.sym(f"x{si}_{j + 1}", 3)
                self.idx_x[si, j] = self.var(xk)
                self.rows_gap[si, j] = self.rows(xk - F, [0.0] * 3, [0.0] * 3)
            LN, hN = term(xk, xr)
            Js += LN
            end = self.rows(hN, [-np.inf], [1.0])
            end += self.rows(sig * (Js - gamma), [-np.inf], [0.0])
            self.rows_end[si] = end
        self.var(gamma)
        return {
            "x": ca.vertcat(*self.w),
            "p": ca.vertcat(xi0, xr),
            "f": sig * gamma,
            "g": ca.vertcat(*self.g),
        }


def _rollout(N: int, stage_fns: list[Any], term: Any) -> Any:
    """``mm_rollout (xi0, xr, U[2xN], d) -> (X[3xN+1], J, hN)``: one input sequence under
    one constant disturbance."""
    import casadi as ca

    xi0 = ca.SX.sym("xi0", 3)
    xr = ca.SX.sym("xr", 3)
    d = ca.SX.sym("d")
    U = ca.SX.sym("U", 2, N)
    X = [xi0]
    Jr = 0
    for j in range(N):
        F, L = stage_fns[j](X[-1], U[:, j], xr, d)
        Jr += L
        X.append(F)
    LN, hN = term(X[-1], xr)
    return ca.Function("mm_rollout", [xi0, xr, U, d], [ca.horzcat(*X), Jr + LN, hN])
