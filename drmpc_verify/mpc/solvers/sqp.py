"""``solver="sqp"``: CasADi ``sqpmethod`` with the structure-exploiting QP solver ``hpipm``
for warm solves (:func:`drmpc_verify.mpc.backends.make_sqp`); cold solves by IPOPT (SQP from
a cold start at ``t_0`` is not reliable here).  Not offered for the min-max baseline."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from drmpc_verify.errors import OptionError
from drmpc_verify.mpc.solvers._base import SolverBackend
from drmpc_verify.mpc.solvers.registry import register_solver

if TYPE_CHECKING:
    from drmpc_verify.mpc.minmax import MinMaxProblem

__all__ = ["SqpBackend"]


class SqpBackend(SolverBackend):
    name = "sqp"
    description = "sqpmethod + hpipm warm, IPOPT cold (chain problems only)"
    gap_sign = -1.0  # hpipm's convention for the gap rows
    quiet = True

    def warm_solver(self, nlp: dict[str, Any], meta: dict[str, Any], cold: Any) -> Any:
        from drmpc_verify.mpc.backends import make_sqp

        return make_sqp(nlp, structured=True)

    def minmax_solver(self, mm: MinMaxProblem) -> Any:
        raise OptionError(
            "solver",
            "sqp",
            "fast, ipopt or fatrop for controller 'minmax' "
            "(hpipm needs a chain-structured OCP; qrqp took seconds per solve "
            "already on Problem 1)",
        )


register_solver(SqpBackend())
