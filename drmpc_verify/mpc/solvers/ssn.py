"""``solver="ssn"``: cold solves by IPOPT ``tol 1e-10``; warm solves by the semi-smooth Newton
method of :mod:`drmpc_verify.mpc.ssn` from the shifted previous primal-dual solution (KKT
residual ``<= 1e-10``), every step by a sparse QR factorisation of the whole KKT matrix; if
Newton does not converge, the cold IPOPT instance from the same primal guess
(``method="ipopt-fallback"``).  This was ``"fast"`` before the Riccati recursion
(:mod:`.fast`, :mod:`.riccati`); status ``"Newton: converged"``.  For the min-max baseline
(not a chain problem): IPOPT in the warm configuration, cold and warm."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.mpc.solvers._base import NewtonOptions, SolverBackend
from drmpc_verify.mpc.solvers.registry import register_solver

if TYPE_CHECKING:
    from drmpc_verify.mpc.ocp import OCP, OCPSolution

__all__ = ["SsnBackend"]


class SsnBackend(SolverBackend):
    name = "ssn"
    description = "semi-smooth Newton warm solves (sparse QR), IPOPT cold and as fallback"

    def build_newton(self, ocp: OCP, newton: NewtonOptions) -> None:
        """The sparse-QR Newton solver; its fallback is the cold IPOPT instance from the
        shifted primal guess (:meth:`SolverBackend.warm_solver`)."""
        from drmpc_verify.mpc.ssn import NewtonSolver

        ocp.newton = NewtonSolver(ocp.prob, **newton.kwargs())
        ocp.compiled = ocp.newton.compiled

    def newton_step(self, ocp: OCP, args: tuple) -> tuple[Any, str, float, int]:
        """The Newton solve: ``(result, status tag, time and iterations spent before it)``."""
        assert ocp.newton is not None  # built by build_newton
        return ocp.newton.solve(*args), "", 0.0, 0

    def solve_warm(
        self, ocp: OCP, wd: dict[str, Any], xi0: np.ndarray, t: float, xr: np.ndarray
    ) -> OCPSolution:
        args = (wd["Z"], wd["XN"], wd["LAM"], wd["MU"], wd["MUN"], xi0, xr)
        res, tag, spent, its = self.newton_step(ocp, args)
        if res.converged:
            wd2 = {"Z": res.Z, "XN": res.XN, "LAM": res.LAM, "MU": res.MU, "MUN": res.MUN}
            xi = np.vstack([res.Z[:3].T, res.XN[None, :]])
            return ocp._solution(
                t,
                xi0,
                res.Z[3:].T,
                xi,
                J=float(res.J),
                status=f"Newton{tag}: converged",
                success=True,
                iterations=its + res.iterations,
                solve_time=spent + res.solve_time,
                method="newton",
                warm_data=wd2,
            )
        w0, lam0 = ocp._to_nlp(wd)
        sol = ocp._solve_nlp(ocp._warm_solver, w0, lam0, xi0, t, xr, "ipopt-fallback")
        return replace(
            sol,
            status=f"Newton{tag}: {res.status}; IPOPT: {sol.status}",
            iterations=its + res.iterations + sol.iterations,
            solve_time=spent + res.solve_time + sol.solve_time,
        )


register_solver(SsnBackend())
