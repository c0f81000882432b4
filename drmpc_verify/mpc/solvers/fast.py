"""``solver="fast"`` (the default): the :mod:`.riccati` backend -- cold solves by IPOPT
``tol 1e-10``; warm solves by the semi-smooth Newton method of :mod:`drmpc_verify.mpc.ssn`
from the shifted previous primal-dual solution (KKT residual ``<= 1e-10``), each Newton step
solved by the stage-wise Riccati recursion of :mod:`drmpc_verify.mpc.riccati`; where that
does not apply or does not converge, the same Newton method with the whole KKT matrix
factorised (sparse QR, the ``"ssn"`` backend); then the cold IPOPT instance from the same
primal guess (``method="ipopt-fallback"``).  Newton solves are labelled
``method="newton"``; the status says which linear algebra converged.  For the min-max
baseline (not a chain problem): IPOPT in the warm configuration, cold and warm.

The Riccati step is the default because it gives the same applied inputs as ``"ssn"`` to
``1e-8`` on full closed loops of both presets and at random warm states
(``tests/mpc/test_riccati.py``) in a fraction of the time (``benchmarks/bench_simulate.py``)."""

from __future__ import annotations

from drmpc_verify.mpc.solvers.registry import register_solver
from drmpc_verify.mpc.solvers.riccati import RiccatiBackend

__all__ = ["FastBackend"]


class FastBackend(RiccatiBackend):
    name = "fast"
    description = (
        "semi-smooth Newton warm solves (Riccati recursion, sparse QR where it does not "
        "apply), IPOPT cold and as fallback"
    )


register_solver(FastBackend())
