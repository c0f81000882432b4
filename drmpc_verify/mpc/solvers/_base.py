"""The role of a solver backend: :class:`SolverBackend` (build the solvers of an OCP, solve warm).

A backend is one file in this package: a subclass that sets its name and labels and says
which ``nlpsol`` instances it uses (:meth:`SolverBackend.cold_solver`,
:meth:`~SolverBackend.warm_solver`, :meth:`~SolverBackend.minmax_solver`;
:mod:`drmpc_verify.mpc.backends` holds their options) and, for the Newton backends, what
it builds besides (:meth:`~SolverBackend.build_newton`), plus one
:func:`~drmpc_verify.mpc.solvers.registry.register_solver` call.
:class:`~drmpc_verify.mpc.ocp.OCP` calls it at three points: building a chain problem
(Problem 1, robust baseline), building the min-max baseline, and a warm solve (from the
shifted previous solution).  Cold solves go through :mod:`drmpc_verify.mpc.coldstart` with
the backend's ``ocp._cold`` solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from drmpc_verify.mpc.minmax import MinMaxProblem
    from drmpc_verify.mpc.ocp import OCP, OCPSolution

__all__ = ["NewtonOptions", "SolverBackend"]


@dataclass(frozen=True, slots=True, kw_only=True)
class NewtonOptions:
    """Options of the Newton solvers (:mod:`drmpc_verify.mpc.ssn`, :mod:`drmpc_verify.mpc.riccati`).

    Attributes
    ----------
    compile : bool or "cached-only"
        Compile their CasADi functions to C (:mod:`drmpc_verify.mpc.compile`).
    tol : float
        Tolerance of the convergence test (scaled problem).
    max_iter : int
        Newton steps before giving up.
    """

    compile: bool | str = True
    tol: float = 1e-10
    max_iter: int = 10

    def kwargs(self) -> dict[str, Any]:
        """``compile=, tol=, max_iter=`` for the solvers' constructors."""
        return {"compile": self.compile, "tol": self.tol, "max_iter": self.max_iter}


class SolverBackend:
    """Base class of the solver backends (see the module docstring).

    Class attributes
    ----------------
    name : str
        The ``solver=`` name.
    description : str
        One line for ``--help`` and error messages.
    gap_sign : float
        Sign of the gap rows ``gap_sign (x_{j+1} - F)`` of the NLP (hpipm wants ``-1``).
    quiet : bool
        Silence C-level stdout around calls (fatrop and hpipm print).
    cold_method, minmax_method : str
        ``OCPSolution.method`` of a cold chain solve and of every min-max solve.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    gap_sign: ClassVar[float] = 1.0
    quiet: ClassVar[bool] = False
    cold_method: ClassVar[str] = "ipopt-cold"
    minmax_method: ClassVar[str] = "ipopt"

    # ------------------------------------------------------------------ construction
    def build_chain(
        self, ocp: OCP, nlp: dict[str, Any], meta: dict[str, Any], newton: NewtonOptions
    ) -> None:
        """Set ``ocp._cold`` (cold solves) and ``ocp._warm_solver`` from
        :meth:`cold_solver` and :meth:`warm_solver`, then :meth:`build_newton`."""
        ocp._cold = self.cold_solver(nlp, meta)
        ocp._warm_solver = self.warm_solver(nlp, meta, ocp._cold)
        self.build_newton(ocp, newton)

    def cold_solver(self, nlp: dict[str, Any], meta: dict[str, Any]) -> Any:
        """The ``nlpsol`` of cold chain solves; default: IPOPT ``tol 1e-10``."""
        from drmpc_verify.mpc.backends import make_ipopt

        return make_ipopt(nlp, "cold", name="ipopt_cold")

    def warm_solver(self, nlp: dict[str, Any], meta: dict[str, Any], cold: Any) -> Any:
        """The ``nlpsol`` of warm chain solves (or of the Newton backends' fallback); default:
        the cold instance (a second IPOPT instance costs as much to build, ~0.6 s)."""
        return cold

    def build_newton(self, ocp: OCP, newton: NewtonOptions) -> None:
        """Build what the backend needs besides ``nlpsol`` (the Newton backends); default
        nothing."""

    def build_minmax(self, ocp: OCP, mm: MinMaxProblem) -> None:
        """Set ``ocp._cold`` and ``ocp._warm_solver`` for the min-max baseline: one instance
        (:meth:`minmax_solver`) for both."""
        ocp._cold = self.minmax_solver(mm)
        ocp._warm_solver = ocp._cold

    def minmax_solver(self, mm: MinMaxProblem) -> Any:
        """The ``nlpsol`` of the min-max baseline; default: IPOPT in the warm configuration
        without bound relaxation (a second instance for warm solves costs ~2 s to build and
        this one converges from cold too)."""
        from drmpc_verify.mpc.backends import make_ipopt

        return make_ipopt(mm.nlp, "warm", exact_bounds=True, name="ipopt_mm")

    # ------------------------------------------------------------------ solving
    def solve_warm(
        self, ocp: OCP, wd: dict[str, Any], xi0: np.ndarray, t: float, xr: np.ndarray
    ) -> OCPSolution:
        """Solve the chain OCP from the shifted primal-dual data ``wd``; default: the warm
        ``nlpsol`` from it, labelled with the backend's name."""
        w0, lam0 = ocp._to_nlp(wd)
        return ocp._solve_nlp(ocp._warm_solver, w0, lam0, xi0, t, xr, self.name)
