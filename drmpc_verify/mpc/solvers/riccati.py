"""``solver="riccati"``: as ``"ssn"``, but each Newton step is solved by the stage-wise
Riccati recursion of :mod:`drmpc_verify.mpc.riccati` (one compiled function per iteration);
where it does not apply or does not converge, the step is redone by :mod:`drmpc_verify.mpc.ssn`
(sparse QR of the whole KKT matrix), then IPOPT as for ``"ssn"``.  Same ``method`` labels
as ``"ssn"`` (``"newton"``); the status says which linear algebra converged
(``"Newton (Riccati): converged"``, ``"Newton (Riccati: <reason>; sparse QR): converged"``).
The default ``"fast"`` is this backend (:mod:`.fast`).  For the min-max baseline the same
as ``"ssn"``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from drmpc_verify.mpc.solvers.registry import register_solver
from drmpc_verify.mpc.solvers.ssn import SsnBackend

if TYPE_CHECKING:
    from drmpc_verify.mpc.ocp import OCP
    from drmpc_verify.mpc.solvers._base import NewtonOptions

__all__ = ["RiccatiBackend", "ssn_solver"]


def ssn_solver(ocp: OCP) -> Any:
    """The sparse-QR Newton solver of ``ocp`` (:class:`drmpc_verify.mpc.ssn.NewtonSolver`),
    built on first use: with the Riccati step it is needed only where the recursion does not
    apply, and building it costs about half the Riccati solver's build."""
    if ocp.newton is None:
        from drmpc_verify.mpc.ssn import NewtonSolver

        assert ocp._ssn_options is not None  # set by RiccatiBackend.build_newton
        ocp.newton = NewtonSolver(ocp.prob, **ocp._ssn_options.kwargs())
    return ocp.newton


class RiccatiBackend(SsnBackend):
    name = "riccati"
    description = "as fast: Newton steps by a stage-wise Riccati recursion (compiled), sparse QR where it does not apply"

    def build_newton(self, ocp: OCP, newton: NewtonOptions) -> None:
        """The Riccati solver now, the sparse-QR fallback on first use (:func:`ssn_solver`)."""
        from drmpc_verify.mpc.riccati import RiccatiSolver

        ocp._ssn_options = newton
        ocp.newton = None
        ocp.riccati = RiccatiSolver(ocp.prob, **newton.kwargs())
        ocp.compiled = f"riccati {ocp.riccati.compiled}; ssn on first use"

    def newton_step(self, ocp: OCP, args: tuple) -> tuple[Any, str, float, int]:
        assert ocp.riccati is not None  # built by build_newton (ocp.newton on first use)
        res = ocp.riccati.solve(*args)
        if res.converged:
            return res, " (Riccati)", 0.0, 0
        # the Riccati recursion does not apply (see mpc.riccati): the same Newton
        # method with the whole KKT matrix factorised
        tag = f" (Riccati: {res.status}; sparse QR)"
        return ssn_solver(ocp).solve(*args), tag, res.solve_time, res.iterations


register_solver(RiccatiBackend())
