"""Problem 1 (Sec. IV-C) in CasADi, and the robust / min-max baselines of Sec. VI.

* :mod:`.transcription` -- exact discretisation of (7)/(25), quadrature of (10);
* :mod:`.problem` -- Problem 1 (23)-(28) and the robust baseline as stage problems;
* :mod:`.minmax` -- the min-max baseline (scenario epigraph program);
* :mod:`.kkt` -- the KKT conditions of (23)-(28) per stage, what the Newton solvers share;
* :mod:`.ssn` -- the warm-started Newton solver (sparse QR of the KKT matrix, ``"ssn"``);
* :mod:`.riccati` -- its Newton step by a stage-wise Riccati recursion (``"fast"``, ``"riccati"``);
* :mod:`.coldstart` -- the cold start at ``t_0`` (terminal-controller guess, phase 1);
* :mod:`.compile` -- CasADi functions compiled to C once and cached;
* :mod:`.backends` -- the ``nlpsol`` configurations (IPOPT, fatrop, sqpmethod);
* :mod:`.ocp` -- :func:`build_ocp`, :class:`OCP`, :class:`OCPSolution`;
* :mod:`.controllers` -- the controllers by name (drmpc, nominal, robust, minmax), a registry;
* :mod:`.solvers` -- the solver backends by name, one file each, a registry.

Public names: ``CONTROLLERS``, ``SOLVERS`` (the registries' names), ``OCP``, ``OCPSolution``,
``build_ocp``.

CasADi is imported only when an OCP is built.
"""

from __future__ import annotations

from drmpc_verify.mpc.ocp import CONTROLLERS, OCP, SOLVERS, OCPSolution, build_ocp

__all__ = ["CONTROLLERS", "SOLVERS", "OCP", "OCPSolution", "build_ocp"]
