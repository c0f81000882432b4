"""``solver="fatrop"``: fatrop with OCP structure detection, for cold and warm solves
(:func:`drmpc_verify.mpc.backends.make_fatrop`); the min-max baseline without structure."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from drmpc_verify.mpc.solvers._base import SolverBackend
from drmpc_verify.mpc.solvers.registry import register_solver

if TYPE_CHECKING:
    from drmpc_verify.mpc.minmax import MinMaxProblem

__all__ = ["FatropBackend"]


class FatropBackend(SolverBackend):
    name = "fatrop"
    description = "fatrop with OCP structure detection (tol 1e-6), cold and warm"
    quiet = True
    cold_method = "fatrop"
    minmax_method = "fatrop"

    def cold_solver(self, nlp: dict[str, Any], meta: dict[str, Any]) -> Any:
        from drmpc_verify.mpc.backends import make_fatrop

        return make_fatrop(nlp, meta["equality"], name="fatrop_cold")

    def minmax_solver(self, mm: MinMaxProblem) -> Any:
        from drmpc_verify.mpc.backends import make_fatrop

        return make_fatrop(mm.nlp, [], structured=False, name="fatrop_mm")


register_solver(FatropBackend())
