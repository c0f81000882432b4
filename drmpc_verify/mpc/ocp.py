"""Problem 1 and the baselines as reusable solver objects: :func:`build_ocp`.

An :class:`OCP` is built once per scenario (the expensive part: CasADi graphs,
solver construction, the compiled Newton blocks) and solved at every sampling
instant with ``solve(xi0, t, warm)``; ``xi0 = xi_f(t_k)`` (24) and the reference
pose ``xi_r(t_k)`` (closed form of (1), from ``t``) are the only parameters.

Controllers (``controller=``), all with the scenario's ``T``, ``delta``, ``P``, ``Q``:

* ``"drmpc"`` and ``"nominal"``: Problem 1 (23)-(28), see :mod:`.problem`; the two
  differ only in the applied input (compensation (30) or none), which is the
  simulator's business.
* ``"robust"``: restricted-constraint robust MPC in the spirit of [34], see
  :func:`drmpc_verify.mpc.problem.robust_problem`.
* ``"minmax"``: scenario min-max MPC in the spirit of [35], see :mod:`.minmax`.

Solvers (``solver=``): the backends of :mod:`drmpc_verify.mpc.solvers`, looked up by name
(``"fast"``, the default, ``"ipopt"``, ``"fatrop"``, ``"sqp"``, ``"riccati"``, ``"ssn"``; each file there
says what it does for cold, warm and min-max solves).

See :mod:`.backends` for every option.  Nothing raises on a failed solve: the
returned :class:`OCPSolution` carries ``success``, ``status``, ``iterations`` and
``solve_time`` as read from the solver.

Cold start (no ``warm``, e.g. at ``t_0``) of the chain problems: from the terminal
controller's saturated rollout, with a phase 1 that reports Problem 1 infeasible with the
reason, see :mod:`.coldstart`.

Warm start (``warm=`` a previous :class:`OCPSolution` at ``t - delta``): inputs,
states and all multipliers shifted by one step; the new last input is the terminal
controller (13) at the previous predicted ``x_N`` and the new ``x_N`` its nominal
successor; ``x_0`` is set to the measured state.  The same shift gives the
candidate (31) (:meth:`OCP.candidate`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.arrays import readonly as _ro
from drmpc_verify.errors import OptionError
from drmpc_verify.jsonio import jsonable
from drmpc_verify.mpc.backends import quiet_stdout
from drmpc_verify.mpc.controllers import controller as lookup_controller
from drmpc_verify.mpc.controllers import controller_names
from drmpc_verify.mpc.problem import StageProblem, TranscriptionOptions, problem1, robust_problem
from drmpc_verify.mpc.solvers._base import NewtonOptions
from drmpc_verify.mpc.solvers.registry import get_solver, solver_names
from drmpc_verify.mpc.transcription import exact_flow_np as _exact_flow_np
from drmpc_verify.paper import kinematics as model
from drmpc_verify.paper.terminal import terminal_control, tightened_index

if TYPE_CHECKING:
    from drmpc_verify.mpc.riccati import RiccatiSolver
    from drmpc_verify.mpc.ssn import NewtonSolver
    from drmpc_verify.paper.terminal import Problem1Constants
    from drmpc_verify.scenario import Scenario

__all__ = ["CONTROLLERS", "SOLVERS", "OCPSolution", "OCP", "build_ocp"]

CONTROLLERS = tuple(controller_names())
#: Names of the solver backends (:mod:`drmpc_verify.mpc.solvers`), in the order offered.
SOLVERS = solver_names()


def build_ocp(
    scenario: Scenario,
    constants: Problem1Constants | None = None,
    *,
    solver: str = "fast",
    controller: str = "drmpc",
    varrho: float | None = None,
    eps: float | None = None,
    integrator: str = "exact",
    quadrature: str = "simpson",
    substeps: int = 2,
    state_constraint: str = "grid",
    objective_scale: float = 100.0,
    compile: bool | str = True,
    newton_tol: float = 1e-10,
    newton_max_iter: int = 10,
    minmax_scenarios: tuple[float, ...] | None = None,
) -> OCP:
    """Build the OCP of ``controller`` for ``scenario`` once; solve it many times.

    Parameters
    ----------
    scenario : Scenario
    constants : Problem1Constants, optional
        From :func:`drmpc_verify.paper.terminal.problem1_constants`; computed from the
        scenario (and ``varrho`` / ``eps`` overrides) when omitted.
    varrho, eps : float, optional
        Overrides of the design's ``varrho`` (m/s) and ``eps`` (m) when ``constants`` is
        omitted (the tightening (26) and the terminal region (28)).
    solver : str
        A backend of :mod:`drmpc_verify.mpc.solvers` (:data:`SOLVERS`; default ``"fast"``).
    controller : {"drmpc", "nominal", "robust", "minmax"}
    integrator, quadrature, substeps, state_constraint, objective_scale
        Discretisation, see :mod:`drmpc_verify.mpc.transcription` and
        :class:`~drmpc_verify.mpc.problem.TranscriptionOptions`.
    compile : bool or "cached-only"
        Compile the Newton solver's stage blocks to C (cached); ``"cached-only"``: use
        compiled code only if it is in the cache (:func:`drmpc_verify.mpc.compile.compile_policy`,
        which :func:`drmpc_verify.sim.simulate` applies to short runs).
    newton_tol, newton_max_iter
        Convergence test of the Newton solvers (``"fast"``, ``"riccati"``, ``"ssn"``).
    minmax_scenarios : tuple of float, optional
        Disturbance scenarios of the min-max baseline (default ``(-eta, 0, eta)``).

    Returns
    -------
    OCP
    """
    from drmpc_verify.validation import check_integer, check_number

    lookup_controller(controller)
    get_solver(solver)
    _check_overrides(scenario, varrho, eps)
    check_integer("substeps", substeps, minimum=1)
    check_number("objective_scale", objective_scale, positive=True)
    if constants is None:
        from drmpc_verify.certify.constants import problem1_constants

        constants = problem1_constants(scenario, varrho=varrho, eps=eps)
    opts = TranscriptionOptions(
        integrator=integrator,
        quadrature=quadrature,
        substeps=substeps,
        state_constraint=state_constraint,
        objective_scale=objective_scale,
    )
    newton = NewtonOptions(compile=compile, tol=newton_tol, max_iter=newton_max_iter)
    return OCP(
        scenario,
        constants,
        controller=controller,
        solver=solver,
        options=opts,
        newton=newton,
        minmax_scenarios=minmax_scenarios,
    )


def _check_overrides(scenario: Scenario, varrho: float | None, eps: float | None) -> None:
    """The ``varrho`` (26) and ``eps`` (28) overrides of :func:`build_ocp`, if given."""
    from drmpc_verify.validation import check_number

    if varrho is not None:
        check_number(
            "varrho", varrho, nonneg=True, below=scenario.robot.a, below_name="robot.a", ref="(26)"
        )
    if eps is not None:
        check_number("eps", eps, positive=True, ref="(28)")


@dataclass(frozen=True, slots=True, kw_only=True)
class OCPSolution:
    """One solve of the OCP at time ``t`` from state ``xi0``.

    Attributes
    ----------
    t : float
        ``t_k``.
    xi0 : (3,) ndarray
        ``xi_f(t_k)``, the initial state (24).
    u : (N, 2) ndarray
        Input sequence ``u~(t_k + j delta | t_k)`` (29), piecewise constant.
    xi : (N+1, 3) ndarray
        Predicted nominal states at the grid nodes (multiple-shooting nodes; for
        min-max the ``d = 0`` scenario under the common first input and that
        scenario's later inputs).
    p_rf : (N+1, 2) ndarray
        Predicted body-frame tracking error (4) at the grid nodes.
    J : float
        Cost (10) of this solution, unscaled (``V(t_k) = J*`` when ``success``;
        for min-max the worst-case scenario cost ``gamma``).
    status, success, iterations, solve_time
        As read from the solver (``solve_time`` in seconds, wall clock).
    method : str
        ``"newton"``, ``"ipopt-cold"``, ``"ipopt-fallback"``, ``"ipopt"``, ``"fatrop"``,
        ``"sqp"`` or ``"candidate(31)"`` (not a solve: the shifted previous plan).
    margins : dict
        ``"input"`` (N,): ``1 - index`` of the controller's input set (tightened
        set (26) for Problem 1, ``U`` for the baselines); ``"state"`` (N,):
        ``r T/(j delta) - ||p_rf(t_k + j delta)||``, ``j = 1..N`` (Problem 1 only,
        else ``None``); ``"terminal"``: terminal radius minus ``||p_rf(t_k + T)||``.
        Non-negative means satisfied (metres for state and terminal).
    warm_data : dict
        Opaque primal-dual data for warm starts.
    """

    t: float
    xi0: np.ndarray
    u: np.ndarray
    xi: np.ndarray
    p_rf: np.ndarray
    J: float
    status: str
    success: bool
    iterations: int
    solve_time: float
    method: str
    margins: dict[str, Any]
    warm_data: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def u0(self) -> np.ndarray:
        """The first input ``u~*(t_k | t_k)``."""
        return self.u[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (no warm-start data)."""
        m = {
            k: (None if v is None else (float(v) if np.ndim(v) == 0 else np.asarray(v).tolist()))
            for k, v in self.margins.items()
        }
        return {
            "t": self.t,
            "xi0": self.xi0.tolist(),
            "u": self.u.tolist(),
            "xi": self.xi.tolist(),
            "p_rf": self.p_rf.tolist(),
            "J": self.J,
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "method": self.method,
            "margins": m,
        }


class OCP:
    """A built OCP; use :func:`build_ocp`."""

    def __init__(
        self,
        scenario: Scenario,
        constants: Problem1Constants,
        *,
        controller: str,
        solver: str,
        options: TranscriptionOptions,
        newton: NewtonOptions | None = None,
        minmax_scenarios: tuple[float, ...] | None = None,
    ) -> None:
        self.ctl = lookup_controller(controller)
        self.backend = get_solver(solver)
        t_build = time.perf_counter()
        self.scenario = scenario
        self.constants = constants
        self.controller = controller
        self.solver = solver
        self.options = options
        self.N = scenario.horizon.N
        self.delta = scenario.horizon.delta
        self.T = scenario.horizon.T
        sc = scenario
        self._a, self._rho = sc.robot.a, sc.robot.rho
        self._vr, self._wr = sc.reference.vr, sc.reference.wr
        self._k1, self._k2 = sc.terminal.k1, sc.terminal.k2
        self._pose_r0 = np.array(sc.reference.pose0, dtype=float)
        # closed form of (1) relative to xi_r(t): offsets s_j = j delta, j = 0..N
        s_off = np.arange(self.N + 1) * self.delta
        half = 0.5 * self._wr * s_off
        with np.errstate(invalid="ignore", divide="ignore"):
            sinc = np.where(np.abs(half) < 1e-8, 1.0 - half**2 / 6.0, np.sin(half) / half)
        self._ref_s, self._ref_half, self._ref_vs = s_off, half, self._vr * s_off * sinc
        self.kind = "chain" if self.ctl.chain else "minmax"
        self.newton: NewtonSolver | None = None
        self._phase1: Any = None  # the phase-1 feasibility solver (mpc.coldstart), built on demand
        self.riccati: RiccatiSolver | None = None
        self._ssn_options: NewtonOptions | None = None  # ssn built on first use
        self.compiled = "n/a"
        if self.ctl.chain:
            self._build_chain(newton or NewtonOptions())
        else:
            self._build_minmax(minmax_scenarios)
        self.build_time = time.perf_counter() - t_build

    # ------------------------------------------------------------------ construction
    def _build_chain(self, newton: NewtonOptions) -> None:
        import casadi as ca

        if self.ctl.problem1:
            prob = problem1(self.scenario, self.constants, self.options)
        else:
            prob = robust_problem(self.scenario, self.constants, self.options)
        self.prob: StageProblem = prob
        self.info = dict(prob.info)
        self._gap_sign = self.backend.gap_sign
        nlp, meta = prob.nlp(gap_sign=self._gap_sign)
        self._meta = meta
        self._nw = nlp["x"].shape[0]
        self._ng = nlp["g"].shape[0]
        self._cold = None
        self._warm_solver = None
        self.backend.build_chain(self, nlp, meta, newton)
        # rollout: (xi0, xr, U[2xN]) -> (X[3xN+1], J, H[nh x N], hN)
        xi0 = ca.SX.sym("xi0", 3)
        xr = ca.SX.sym("xr", 3)
        U = ca.SX.sym("U", 2, self.N)
        X = [xi0]
        J = 0
        Hs = []
        for j in range(self.N):
            F, L, h = prob.stage(X[-1], U[:, j], xr, float(j * self.delta))
            X.append(F)
            J += L
            Hs.append(h)
        LN, hN = prob.terminal(X[-1], xr)
        self._rollout = ca.Function(
            "rollout", [xi0, xr, U], [ca.horzcat(*X), J + LN, ca.horzcat(*Hs), hN]
        )

    def _build_minmax(self, scenarios: tuple[float, ...] | None) -> None:
        from drmpc_verify.mpc.minmax import minmax_problem

        mm = minmax_problem(self.scenario, self.constants, self.options, scenarios)
        self.mm = mm
        self.info = dict(mm.info)
        self.backend.build_minmax(self, mm)

    # ------------------------------------------------------------------ helpers
    def reference(self, t: float) -> np.ndarray:
        """``xi_r(t)`` (closed form of (1), as :func:`drmpc_verify.paper.kinematics.reference_pose`)."""
        t = float(t)
        x0, y0, th0 = self._pose_r0
        half = 0.5 * self._wr * t
        sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-8 else math.sin(half) / half
        mid = th0 + half
        return np.array(
            [
                x0 + self._vr * t * math.cos(mid) * sinc,
                y0 + self._vr * t * math.sin(mid) * sinc,
                th0 + self._wr * t,
            ]
        )

    def _p_rf(self, xi: np.ndarray, t: float) -> np.ndarray:
        """Body-frame error (4) of predicted states ``xi[j]`` against ``xi_r(t + j delta)``."""
        xr = self.reference(t)
        n = xi.shape[0]
        m = xr[2] + self._ref_half[:n]
        rx = xr[0] + self._ref_vs[:n] * np.cos(m)
        ry = xr[1] + self._ref_vs[:n] * np.sin(m)
        c, s = np.cos(xi[:, 2]), np.sin(xi[:, 2])
        dx, dy = rx - xi[:, 0], ry - xi[:, 1]
        return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)

    def _terminal_input(self, xN: np.ndarray, t_end: float) -> np.ndarray:
        """Terminal controller (13) at the predicted end state, reference at ``t_end``."""
        ref = self.reference(t_end)
        p, th = model.tracking_error(xN, ref, "body")
        return terminal_control(p, th, self._k1, self._k2, self._vr, self._rho)

    def input_index(self, u: np.ndarray) -> np.ndarray:
        """Index of the controller's own input set (<= 1 inside)."""
        if self.ctl.problem1:
            c = self.constants
            return tightened_index(u, self._a, self._rho, c.varrho, c.tightening)
        return model.constraint_index(u, self._a, self._rho)

    def _margins(self, u: np.ndarray, p: np.ndarray) -> dict[str, Any]:
        nrm = np.linalg.norm(p, axis=1)
        m: dict[str, Any] = {"input": _ro(1.0 - self.input_index(u))}
        if self.ctl.problem1:
            j = np.arange(1, self.N + 1)
            m["state"] = _ro(self.constants.r * self.T / (j * self.delta) - nrm[1:])
            m["terminal"] = float(self.constants.eps - nrm[-1])
        else:
            m["state"] = None
            m["terminal"] = float(self.info["terminal_radius"] - nrm[-1])
        return m

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, xi0: Any, t: float, u_seq: Any) -> tuple[float, dict[str, Any]]:
        """Cost (10) and margins of (26)-(28) of any input sequence, same discretisation.

        Parameters
        ----------
        xi0 : (3,) array_like
            Initial state ``xi_f(t)``.
        t : float
            Time of the prediction (the reference is taken at ``t + j delta``).
        u_seq : (N, 2) array_like

        Returns
        -------
        J : float
            Unscaled cost of the nominal prediction (for min-max: the maximum over
            the scenarios of the cost with ``u_seq`` applied open loop in each).
        margins : dict
            As :attr:`OCPSolution.margins`, computed on the nominal (``d = 0``)
            prediction (for min-max, the minimum over the scenarios).
        """
        J, margins, _ = self._evaluate(xi0, t, u_seq)
        return J, margins

    def _evaluate(self, xi0: Any, t: float, u_seq: Any) -> tuple[float, dict[str, Any], np.ndarray]:
        xi0 = np.asarray(xi0, dtype=float).reshape(3)
        U = np.asarray(u_seq, dtype=float)
        if U.shape != (self.N, 2):
            raise OptionError("u_seq.shape", U.shape, f"({self.N}, 2)")
        xr = self.reference(t)
        if self.ctl.chain:
            X, J, _, _ = self._rollout(xi0, xr, U.T)
            xi = np.array(X.full()).T
            p = self._p_rf(xi, t)
            return float(J), self._margins(U, p), xi
        Js, margins_list, xi_nom = [], [], None
        for d in self.mm.scenarios:
            X, J, _ = self.mm.rollout(xi0, xr, U.T, d)
            xi = np.array(X.full()).T
            p = self._p_rf(xi, t)
            Js.append(float(J))
            margins_list.append(self._margins(U, p))
            if d == 0.0 or xi_nom is None:
                xi_nom = xi
        m = {
            "input": margins_list[0]["input"],
            "state": None,
            "terminal": float(min(ml["terminal"] for ml in margins_list)),
        }
        return max(Js), m, xi_nom  # type: ignore[return-value]

    # ------------------------------------------------------------------ candidate (31)
    def candidate(self, prev: OCPSolution) -> np.ndarray:
        """Candidate (31) at ``prev.t + delta``: the tail of ``prev.u`` then (13).

        The last piece is the terminal controller (13) evaluated at the previous
        predicted terminal state ``xi~(t_k + T | t_k)`` and held over
        ``[t_k + T, t_{k+1} + T)``.
        """
        u_last = self._terminal_input(prev.xi[-1], prev.t + self.T)
        return np.vstack([prev.u[1:], u_last[None, :]])

    def candidate_solution(self, prev: OCPSolution, xi0: Any, t: float, status: str) -> OCPSolution:
        """The candidate (31) as a plan from the actual state (used when a solve fails)."""
        u = self.candidate(prev)
        J, margins, xi = self._evaluate(xi0, t, u)
        wd = self._shift(prev, np.asarray(xi0, dtype=float), t) if self.ctl.chain else {}
        if self.ctl.chain:
            # the plan's own states are the rollout from the actual state
            wd["Z"][:3, :] = xi[:-1].T
            wd["Z"][3:, :] = u.T
            wd["XN"] = xi[-1].copy()
        else:
            wd = self._shift_minmax(prev, np.asarray(xi0, dtype=float))
        return self._solution(
            float(t),
            xi0,
            u,
            xi,
            margins=margins,
            J=float(J),
            status=status,
            success=False,
            iterations=0,
            solve_time=0.0,
            method="candidate(31)",
            warm_data=wd,
        )

    # ------------------------------------------------------------------ warm start data
    def _shift(self, prev: OCPSolution, xi0: np.ndarray, t: float) -> dict[str, Any]:
        wd = prev.warm_data
        Z, XN = wd["Z"], wd["XN"]
        LAM, MU, MUN = wd["LAM"], wd["MU"], wd["MUN"]
        if abs(t - (prev.t + self.delta)) <= 1e-9 * max(1.0, abs(t)):
            u_last = self._terminal_input(XN, prev.t + self.T)
            xN_new = _exact_flow_np(XN, u_last, self.delta, self._rho)
            Zn = np.hstack([Z[:, 1:], np.r_[XN, u_last][:, None]])
            XNn = xN_new
            LAMn = np.hstack([LAM[:, 1:], LAM[:, -1:]])
            MUn = np.hstack([MU[:, 1:], MU[:, -1:]])
            MUNn = MUN.copy()
        else:
            Zn, XNn, LAMn, MUn, MUNn = Z.copy(), XN.copy(), LAM.copy(), MU.copy(), MUN.copy()
        Zn = Zn.copy()
        Zn[:3, 0] = xi0
        return {"Z": Zn, "XN": np.array(XNn, dtype=float), "LAM": LAMn, "MU": MUn, "MUN": MUNn}

    def _to_nlp(self, wd: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        meta = self._meta
        w = np.r_[wd["Z"].T.ravel(), wd["XN"]]
        lam = np.zeros(self._ng)
        lam[meta["idx_x0"]] = wd["LAM"][:, 0]
        lam[meta["idx_gap"]] = self._gap_sign * wd["LAM"][:, 1:].T
        lam[meta["idx_h"]] = wd["MU"].T
        lam[meta["idx_hN"]] = wd["MUN"]
        return w, lam

    def _from_nlp(self, w: np.ndarray, lam: np.ndarray) -> dict[str, Any]:
        meta = self._meta
        N = self.N
        Z = w[:-3].reshape(N, 5).T.copy()
        LAM = np.zeros((3, N + 1))
        LAM[:, 0] = lam[meta["idx_x0"]]
        LAM[:, 1:] = self._gap_sign * lam[meta["idx_gap"]].T
        return {
            "Z": Z,
            "XN": w[-3:].copy(),
            "LAM": LAM,
            "MU": lam[meta["idx_h"]].T.copy(),
            "MUN": lam[meta["idx_hN"]].copy(),
        }

    def _shift_minmax(self, prev: OCPSolution, xi0: np.ndarray) -> dict[str, Any]:
        """Shift every scenario's plan and multipliers by one step (last ones repeated)."""
        mm = self.mm
        w = np.array(prev.warm_data.get("w", np.zeros(mm.n_w)), dtype=float)
        lam = np.array(prev.warm_data.get("lam_g", np.zeros(mm.lbg.size)), dtype=float)
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(lam))):
            w, lam = np.zeros(mm.n_w), np.zeros(mm.lbg.size)
        wn, ln = w.copy(), lam.copy()
        s0 = mm.scenarios.index(0.0) if 0.0 in mm.scenarios else 0
        if mm.N > 1:
            wn[mm.idx_u0] = w[mm.idx_u[s0, 0]]
            ln[mm.rows_in0] = lam[mm.rows_in[s0, 0]]
        for s in range(len(mm.scenarios)):
            if mm.N > 2:
                wn[mm.idx_u[s, :-1].ravel()] = w[mm.idx_u[s, 1:].ravel()]
                ln[mm.rows_in[s, :-1].ravel()] = lam[mm.rows_in[s, 1:].ravel()]
            wn[mm.idx_x[s, :-1].ravel()] = w[mm.idx_x[s, 1:].ravel()]
            ln[mm.rows_gap[s, :-1].ravel()] = lam[mm.rows_gap[s, 1:].ravel()]
        return {"w": wn, "lam_g": ln}

    # ------------------------------------------------------------------ solve
    def solve(self, xi0: Any, t: float, warm: OCPSolution | None = None) -> OCPSolution:
        """Solve the OCP at time ``t`` from state ``xi0``.

        Parameters
        ----------
        xi0 : (3,) array_like
            Measured follower state ``xi_f(t_k)`` (24).
        t : float
            ``t_k``.
        warm : OCPSolution, optional
            Previous solution (normally at ``t - delta``), shifted as described in
            the module docstring.  ``None``: cold solve.
        """
        xi0 = np.asarray(xi0, dtype=float).reshape(3)
        if not np.all(np.isfinite(xi0)):
            raise OptionError("xi0", xi0.tolist(), "a finite state")
        t = float(t)
        xr = self.reference(t)
        if not self.ctl.chain:
            return self._solve_minmax(xi0, t, xr, warm)
        if warm is None:
            from drmpc_verify.mpc.coldstart import cold_solve

            return cold_solve(self, xi0, t, xr)
        wd = self._shift(warm, xi0, t)
        return self.backend.solve_warm(self, wd, xi0, t, xr)

    def _call(self, solver: Any, **kw: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        """Call an nlpsol; an exception inside the solver becomes a failed status."""
        try:
            if self.backend.quiet:
                with quiet_stdout():
                    out = solver(**kw)
            else:
                out = solver(**kw)
        except RuntimeError as exc:
            msg = str(exc).strip().splitlines()[-1][:160] if str(exc).strip() else "RuntimeError"
            nan = np.full(int(kw["x0"].size), np.nan)
            return (
                {"x": nan, "lam_g": np.full(int(kw["lbg"].size), np.nan), "f": np.nan},
                {
                    "success": False,
                    "return_status": f"exception in solver: {msg}",
                    "iter_count": -1,
                },
            )
        st = dict(solver.stats())
        rs = st.get("return_status")
        if not isinstance(rs, str):  # fatrop reports an integer flag
            flag = st.get("fatrop", {}).get("return_flag", rs)
            st["return_status"] = f"fatrop return_flag {flag}" + (
                "" if st.get("success") else " (not converged)"
            )
        return out, st

    def _solve_nlp(
        self,
        solver: Any,
        w0: np.ndarray,
        lam0: np.ndarray,
        xi0: np.ndarray,
        t: float,
        xr: np.ndarray,
        method: str,
    ) -> OCPSolution:
        meta = self._meta
        t0 = time.perf_counter()
        out, st = self._call(
            solver,
            x0=w0,
            p=np.r_[xi0, xr],
            lbg=meta["lbg"],
            ubg=meta["ubg"],
            lam_g0=lam0,
            lam_x0=np.zeros(self._nw),
        )
        wall = time.perf_counter() - t0
        w = np.array(out["x"]).ravel()
        lam = np.array(out["lam_g"]).ravel()
        wd = self._from_nlp(w, lam)
        xi = np.vstack([wd["Z"][:3].T, wd["XN"][None, :]])
        u = wd["Z"][3:].T
        return self._from_stats(
            t, xi0, u, xi, float(out["f"]) / self.prob.sigma, st, wall, method, w, wd
        )

    def _from_stats(
        self,
        t: float,
        xi0: np.ndarray,
        u: np.ndarray,
        xi: np.ndarray,
        J: float,
        st: dict,
        wall: float,
        method: str,
        w: np.ndarray,
        warm_data: Any,
    ) -> OCPSolution:
        """An :class:`OCPSolution` from an nlpsol call: status, iterations and time read from
        the solver's stats (CasADi does not raise on failure), success only with finite ``w``."""
        ok = bool(st.get("success", False)) and bool(np.all(np.isfinite(w)))
        return self._solution(
            t,
            xi0,
            u,
            xi,
            J=J,
            status=str(st.get("return_status", "unknown")),
            success=ok,
            iterations=int(st.get("iter_count", -1)),
            solve_time=float(st.get("t_wall_total", wall)),
            method=method,
            warm_data=warm_data,
        )

    def _solution(
        self,
        t: float,
        xi0: Any,
        u: np.ndarray,
        xi: np.ndarray,
        *,
        margins: dict[str, Any] | None = None,
        **fields: Any,
    ) -> OCPSolution:
        """An :class:`OCPSolution` of the plan ``(u, xi)`` at ``t``: arrays copied read-only,
        ``p_rf`` (4) of the plan and, unless given, its margins of (26)-(28); ``fields`` are
        the solver's record (``J``, ``status``, ``success``, ``iterations``, ``solve_time``,
        ``method``, ``warm_data``)."""
        p = self._p_rf(xi, t)
        return OCPSolution(
            t=t,
            xi0=_ro(xi0),
            u=_ro(u),
            xi=_ro(xi),
            p_rf=_ro(p),
            margins=self._margins(u, p) if margins is None else margins,
            **fields,
        )

    def _solve_minmax(
        self, xi0: np.ndarray, t: float, xr: np.ndarray, warm: OCPSolution | None
    ) -> OCPSolution:
        mm = self.mm
        if warm is None:
            w0 = np.zeros(mm.n_w)
            w0[mm.idx_x.ravel()] = np.tile(xi0, mm.idx_x.size // 3)
            lam0 = np.zeros(mm.lbg.size)
            solver, method = self._cold, self.backend.minmax_method
        else:
            wd = self._shift_minmax(warm, xi0)
            w0, lam0 = wd["w"], wd["lam_g"]
            solver, method = self._warm_solver, self.backend.minmax_method
        t0 = time.perf_counter()
        out, st = self._call(
            solver,
            x0=w0,
            p=np.r_[xi0, xr],
            lbg=mm.lbg,
            ubg=mm.ubg,
            lam_g0=lam0,
            lam_x0=np.zeros(mm.n_w),
        )
        wall = time.perf_counter() - t0
        w = np.array(out["x"]).ravel()
        lam = np.array(out["lam_g"]).ravel()
        s0 = mm.scenarios.index(0.0) if 0.0 in mm.scenarios else 0
        u = (
            np.vstack([w[mm.idx_u0][None, :], w[mm.idx_u[s0].reshape(-1, 2)]])
            if mm.N > 1
            else w[mm.idx_u0][None, :]
        )
        xi = np.vstack([xi0[None, :], w[mm.idx_x[s0].reshape(-1, 3)]])
        return self._from_stats(
            t, xi0, u, xi, float(w[mm.idx_gamma]), st, wall, method, w, {"w": w, "lam_g": lam}
        )

    # ------------------------------------------------------------------ description
    def describe(self) -> dict[str, Any]:
        """JSON-safe description for result metadata and reports."""
        return {
            "controller": self.controller,
            "solver": self.solver,
            "N": self.N,
            "delta": self.delta,
            "T": self.T,
            "transcription": self.options.to_dict(),
            "constants": self.constants.to_dict(),
            "problem": jsonable(self.info),
            "compiled": self.compiled,
            "build_time_s": self.build_time,
        }
