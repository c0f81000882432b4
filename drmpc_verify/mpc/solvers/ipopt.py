"""``solver="ipopt"``: warm-started IPOPT (the plain configuration of the solver comparison,
:func:`drmpc_verify.mpc.backends.make_ipopt` ``kind="warm"``); cold solves by IPOPT ``tol 1e-10``."""

from __future__ import annotations

from typing import Any

from drmpc_verify.mpc.solvers._base import SolverBackend
from drmpc_verify.mpc.solvers.registry import register_solver

__all__ = ["IpoptBackend"]


class IpoptBackend(SolverBackend):
    name = "ipopt"
    description = "warm-started IPOPT (primal-dual warm start, mu_init 1e-4)"

    def warm_solver(self, nlp: dict[str, Any], meta: dict[str, Any], cold: Any) -> Any:
        from drmpc_verify.mpc.backends import make_ipopt

        return make_ipopt(nlp, "warm", name="ipopt_warm")


register_solver(IpoptBackend())
