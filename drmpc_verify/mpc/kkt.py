"""The KKT conditions of a :class:`~drmpc_verify.mpc.problem.StageProblem`, stage by stage.

What the two warm Newton solvers share (:mod:`drmpc_verify.mpc.ssn`: every step by sparse
QR of the whole KKT matrix; :mod:`drmpc_verify.mpc.riccati`: every step by a Riccati
recursion): the CasADi SX expressions of the KKT conditions of Problem 1 (23)-(28) (or of
the robust baseline) at one stage and at the terminal node, the primal-dual point as MX
blocks, the record of a solve (:class:`NewtonResult`) and the convergence test.

Stage ``j``, ``z_j = (x_j, u_j)``, Lagrangian (objective scale ``sigma``)
``sigma L_j(z_j) + lam_j' x_j - lam_{j+1}' F(z_j) + mu_j' h_j(z_j)``: the multiplier
``lam_0`` belongs to ``x_0 = xi_f(t_k)`` (24), ``lam_{j+1}`` to the gap of (25), ``mu_j``
to the rows (26)-(27) of the stage; the terminal node has ``sigma L_N(x_N) + mu_N' h_N`` with
the terminal row (28).  Complementarity is the NCP function
``mu_i - max(0, mu_i + h_i - ub_i) - min(0, mu_i + h_i - lb_i)`` (``c = 1``), whose active
set (:func:`row_activity`) is the primal-dual active set of both solvers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.mpc.problem import BIG

if TYPE_CHECKING:
    from drmpc_verify.mpc.problem import StageProblem

__all__ = [
    "POINT",
    "StageNewton",
    "NewtonResult",
    "RowActivity",
    "StageKKT",
    "TerminalKKT",
    "row_activity",
    "stage_kkt",
    "terminal_kkt",
    "mx_point",
    "clipped",
    "verdict",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class NewtonResult:
    """Outcome of a Newton solve (:meth:`drmpc_verify.mpc.ssn.NewtonSolver.solve`,
    :meth:`drmpc_verify.mpc.riccati.RiccatiSolver.solve`); arrays in the solvers' layout.

    Attributes
    ----------
    converged : bool
    status : str
        ``"converged"`` or why not (see :func:`verdict` and the solvers).
    iterations : int
        Newton steps taken.
    residual : (3,) tuple of float
        Stationarity, equality and NCP residuals at the returned point (scaled problem).
    Z : (5, N) ndarray
        Columns ``(x_j, u_j)``.
    XN : (3,) ndarray
    LAM : (3, N+1) ndarray
        Multipliers of ``x_0 = xi0`` (24) and of the gaps (25).
    MU : (nh, N) ndarray
    MUN : (nhN,) ndarray
    J : float
        Unscaled cost at the returned point.
    solve_time : float
        Seconds, wall clock.
    """

    converged: bool
    status: str
    iterations: int
    residual: tuple[float, float, float]
    Z: np.ndarray
    XN: np.ndarray
    LAM: np.ndarray
    MU: np.ndarray
    MUN: np.ndarray
    J: float
    solve_time: float


#: Names of the blocks of a primal-dual point, as in :class:`NewtonResult`.
POINT = ("Z", "XN", "LAM", "MU", "MUN")


class StageNewton:
    """What the Newton solvers share: options, sizes and the shape of a solve.

    A subclass builds its CasADi functions in ``_build(compile)`` and provides ``_load``
    (the guess into its buffers), ``_iterate`` (the Newton loop: ``(status, iterations)``),
    ``_point`` (the blocks :data:`POINT` of the last iterate, by name) and ``_residual`` (the
    residuals (3) and the unscaled cost there).

    Parameters
    ----------
    prob : StageProblem
    compile : bool or "cached-only"
        Compile the CasADi functions to C (cached, see :mod:`drmpc_verify.mpc.compile`);
        ``False`` evaluates them in CasADi's virtual machine (same numbers, slower).
    tol : float
        Tolerance of the convergence test (scaled problem).
    max_iter : int
        Newton steps before giving up.
    """

    def __init__(
        self,
        prob: StageProblem,
        *,
        compile: bool | str = True,
        tol: float = 1e-10,
        max_iter: int = 10,
    ) -> None:
        self.prob = prob
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.N, self.nh, self.nhN = prob.N, prob.nh, prob.nhN
        self._build(compile)

    def _build(self, compile: bool | str) -> None:
        raise NotImplementedError

    def _load(self, Z: Any, XN: Any, LAM: Any, MU: Any, MUN: Any, xi0: Any, xr: Any) -> None:
        raise NotImplementedError

    def _iterate(self) -> tuple[str, int]:
        raise NotImplementedError

    def _point(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _residual(self) -> tuple[np.ndarray, float]:
        raise NotImplementedError

    def solve(
        self,
        Z: np.ndarray,
        XN: np.ndarray,
        LAM: np.ndarray,
        MU: np.ndarray,
        MUN: np.ndarray,
        xi0: np.ndarray,
        xr: np.ndarray,
    ) -> NewtonResult:
        """Run Newton from the given primal-dual guess; never raises on numerical failure.

        Shapes: ``Z (5, N)``, ``XN (3,)``, ``LAM (3, N+1)``, ``MU (nh, N)``, ``MUN (nhN,)``;
        ``xi0 = xi_f(t_k)`` (24), ``xr = xi_r(t_k)``.
        """
        t0 = time.perf_counter()
        self._load(Z, XN, LAM, MU, MUN, xi0, xr)
        status, it = self._iterate()
        point = self._point()
        res, J = self._residual()
        return NewtonResult(
            converged=status == "converged",
            status=status,
            iterations=it,
            residual=(float(res[0]), float(res[1]), float(res[2])),
            **point,
            J=float(J),
            solve_time=time.perf_counter() - t0,
        )


def verdict(rmax: float, r0: float, it: int, tol: float, max_iter: int) -> str | None:
    """The convergence test of both solvers at a residual ``rmax`` (``r0`` the first one)
    after ``it`` steps: ``"converged"`` (``rmax <= tol``), ``"diverged"`` (growth by more
    than ``1e6``), ``"max_iter"``, or ``None`` (take another step)."""
    if rmax <= tol:
        return "converged"
    if rmax > 1e6 * max(r0, 1.0):
        return "diverged"
    if it >= max_iter:
        return "max_iter"
    return None


@dataclass(frozen=True, slots=True)
class RowActivity:
    """The primal-dual active set of rows ``lb <= h <= ub`` with multipliers ``mu`` (SX).

    ``up`` / ``lo``: the row is an equality at its upper / lower bound; ``act``: either;
    ``bnd``: ``bound - h`` on active rows, ``0`` elsewhere; ``ncp``: the NCP residual.
    """

    up: Any
    lo: Any
    act: Any
    bnd: Any
    ncp: Any


def row_activity(mu: Any, h: Any, lb: Any, ub: Any) -> RowActivity:
    """The active set of the NCP function (module docstring) at ``(h, mu)``."""
    import casadi as ca

    up = mu + (h - ub) > 0
    lo = mu + (h - lb) < 0
    act = ca.fmax(up, lo)
    bnd = ca.if_else(up, ub - h, ca.if_else(lo, lb - h, ca.SX.zeros(h.shape[0])))
    ncp = mu - ca.fmax(0, mu + h - ub) - ca.fmin(0, mu + h - lb)
    return RowActivity(up, lo, act, bnd, ncp)


@dataclass(frozen=True, slots=True)
class StageKKT:
    """The KKT expressions of one stage (SX), see :func:`stage_kkt`."""

    F: Any  # successor (25)
    L: Any  # stage cost (10), unscaled
    h: Any  # stage rows (26)-(27)
    JF: Any  # dF/dz (3, 5)
    Jh: Any  # dh/dz (nh, 5)
    gL: Any  # sigma dL/dz
    H: Any  # Hessian of the stage Lagrangian in z
    E: Any  # d x_j / d z_j (5, 3)
    stat: Any  # stationarity in z_j
    rows: RowActivity


def stage_kkt(
    prob: StageProblem, z: Any, lam: Any, lamn: Any, mu: Any, s: Any, lb: Any, ub: Any, xr: Any
) -> StageKKT:
    """Stationarity and active set of stage ``j`` (offset ``s = j delta``) at ``z_j``, with
    ``lam = lam_j``, ``lamn = lam_{j+1}``, ``mu = mu_j``, rows ``lb <= h <= ub``."""
    import casadi as ca

    F, L, h = prob.stage(z[:3], z[3:], xr, s)
    JF = ca.jacobian(F, z)
    Jh = ca.jacobian(h, z)
    gL = prob.sigma * ca.gradient(L, z)
    H = ca.hessian(prob.sigma * L - ca.dot(lamn, F) + ca.dot(mu, h), z)[0]
    E = ca.vertcat(ca.SX.eye(3), ca.SX.zeros(2, 3))
    stat = gL + E @ lam - JF.T @ lamn + Jh.T @ mu
    return StageKKT(F, L, h, JF, Jh, gL, H, E, stat, row_activity(mu, h, lb, ub))


@dataclass(frozen=True, slots=True)
class TerminalKKT:
    """The KKT expressions of the terminal node (SX), see :func:`terminal_kkt`."""

    L: Any  # terminal cost, unscaled
    h: Any  # terminal row (28)
    Jh: Any  # dh_N/dx_N
    gL: Any  # sigma dL_N/dx_N
    H: Any  # Hessian of the terminal Lagrangian
    stat: Any  # stationarity in x_N
    rows: RowActivity


def terminal_kkt(
    prob: StageProblem, xN: Any, lam: Any, muN: Any, lbN: Any, ubN: Any, xr: Any
) -> TerminalKKT:
    """Stationarity and active set at ``x_N`` (``lam = lam_N``, ``muN`` of (28))."""
    import casadi as ca

    LN, hN = prob.terminal(xN, xr)
    JhN = ca.jacobian(hN, xN)
    gLN = prob.sigma * ca.gradient(LN, xN)
    HN = ca.hessian(prob.sigma * LN + ca.dot(muN, hN), xN)[0]
    statN = gLN + lam + JhN.T @ muN
    return TerminalKKT(LN, hN, JhN, gLN, HN, statN, row_activity(muN, hN, lbN, ubN))


def mx_point(prob: StageProblem) -> list[Any]:
    """MX symbols of the primal-dual point and the parameters:
    ``[Z (5, N), XN (3), LAM (3, N+1), MU (nh, N), MUN (nhN), xi0 (3), xr (3)]``."""
    import casadi as ca

    N = prob.N
    return [
        ca.MX.sym("Z", 5, N),
        ca.MX.sym("XN", 3),
        ca.MX.sym("LAM", 3, N + 1),
        ca.MX.sym("MU", prob.nh, N),
        ca.MX.sym("MUN", prob.nhN),
        ca.MX.sym("xi0", 3),
        ca.MX.sym("xr", 3),
    ]


def clipped(bound: np.ndarray) -> Any:
    """A bound as a CasADi DM, infinite entries replaced by ``+-BIG``."""
    import casadi as ca

    return ca.DM(np.clip(bound, -BIG, BIG))
