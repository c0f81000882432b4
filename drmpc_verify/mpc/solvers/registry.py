"""Solver backends looked up by name (like rockit's ``external/manager.py``).

:func:`get_solver` returns the backend of a name or raises an
:class:`~drmpc_verify.errors.OptionError` that lists the available ones; :func:`solver_names`
is what the CLI, :func:`drmpc_verify.sim.simulate`, :func:`drmpc_verify.mpc.build_ocp` and
campaigns offer and validate against.  Adding a backend: one file in
:mod:`drmpc_verify.mpc.solvers` with a :class:`~drmpc_verify.mpc.solvers._base.SolverBackend`
subclass and a :func:`register_solver` call, and its module name in :data:`BACKEND_MODULES`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from drmpc_verify.registry import Registry

if TYPE_CHECKING:
    from drmpc_verify.mpc.solvers._base import SolverBackend

__all__ = ["BACKEND_MODULES", "register_solver", "get_solver", "solver_names", "available_solvers"]

#: Modules whose import registers the backends, in the order the names are offered.
BACKEND_MODULES: tuple[str, ...] = (
    "drmpc_verify.mpc.solvers.fast",
    "drmpc_verify.mpc.solvers.ipopt",
    "drmpc_verify.mpc.solvers.fatrop",
    "drmpc_verify.mpc.solvers.sqp",
    "drmpc_verify.mpc.solvers.riccati",
    "drmpc_verify.mpc.solvers.ssn",
)


def _rank(backend: SolverBackend) -> int:
    # in the order of BACKEND_MODULES whatever the import order (fast imports riccati and
    # ssn); backends registered from elsewhere follow in the order they were registered
    mods = BACKEND_MODULES
    mod = type(backend).__module__
    return mods.index(mod) if mod in mods else len(mods)


_BACKENDS: Registry[SolverBackend] = Registry("solver backend", "solver", order=_rank)


def register_solver(backend: SolverBackend) -> SolverBackend:
    """Register ``backend`` under ``backend.name`` (unique)."""
    return _BACKENDS.add(backend.name, backend, replace_same_type=True)


def _load() -> None:
    for mod in BACKEND_MODULES:
        importlib.import_module(mod)


def available_solvers() -> dict[str, SolverBackend]:
    """Name -> backend, in the order of :data:`BACKEND_MODULES`."""
    _load()
    return dict(_BACKENDS.items())


def solver_names() -> tuple[str, ...]:
    """The names of the registered backends (the choices of ``solver=`` / ``--solver``)."""
    _load()
    return tuple(_BACKENDS.names())


def get_solver(name: object, *, field: str = "solver") -> SolverBackend:
    """The backend called ``name``; an :class:`~drmpc_verify.errors.OptionError` naming the
    choices otherwise."""
    _load()
    return _BACKENDS.get(name, option=field)
