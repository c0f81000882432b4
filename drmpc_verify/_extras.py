"""Optional dependencies: one helper that imports a module of an extra or says what to install.

The extras are declared in ``pyproject.toml`` (``sim``, ``design``, ``plot``, ``falsify``,
``report``, ``campaign``, ``dask``).  Code that needs one imports it through :func:`require`, so a missing
package surfaces as :class:`~drmpc_verify.errors.MissingExtraError`: one line naming the
``pip install`` to run, which the CLI prints as ``error: ...`` with exit status 2.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from drmpc_verify.errors import MissingExtraError

__all__ = ["EXTRAS", "require", "check", "check_sim"]

#: Top-level module -> the extra that installs it.
EXTRAS: dict[str, str] = {
    # CasADi (Problem 1, the simulator): simulate, falsify, margins, campaign, report
    "casadi": "sim",
    "cvxpy": "design",
    "clarabel": "design",
    "matplotlib": "plot",
    "hypothesis": "falsify",
    "nbclient": "report",
    "nbconvert": "report",
    "nbformat": "report",
    "ipykernel": "report",
    "jupytext": "report",
    "IPython": "report",
    "pyarrow": "campaign",
    "pandas": "campaign",
    "distributed": "dask",
    "dask": "dask",
    "control": "test",
}


def require(module: str, feature: str, extra: str | None = None) -> ModuleType:
    """Import ``module`` (dotted names allowed) or raise a one-line install instruction.

    Parameters
    ----------
    module : str
        Module to import, e.g. ``"cvxpy"`` or ``"pyarrow.parquet"``.
    feature : str
        What needs it, for the message (e.g. ``"drmpc-verify design (LMI search)"``).
    extra : str, optional
        The extra that installs it (default: looked up in :data:`EXTRAS` by the top-level
        name).

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    MissingExtraError
        When the module (or one it imports) is not installed.
    """
    top = module.split(".")[0]
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        missing = (exc.name or top).split(".")[0]
        if missing != top and missing not in EXTRAS:
            raise  # a broken install of a present package, not a missing extra
        raise MissingExtraError(feature, missing, extra or EXTRAS.get(top, top)) from None


def check(feature: str, *modules: str, extra: str | None = None) -> None:
    """:func:`require` each of ``modules`` without returning them (fail before any work)."""
    for m in modules:
        require(m, feature, extra)


def check_sim(feature: str) -> None:
    """Fail before any work unless the ``sim`` extra (CasADi: Problem 1, the closed loop) is
    installed; ``feature`` names the command for the message."""
    check(feature, "casadi", extra="sim")
