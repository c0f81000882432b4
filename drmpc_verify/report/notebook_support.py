"""The first cell of every report notebook, in one call: :func:`start_notebook`.

Each report (Sec. VI reproduction, the audit of the paper's claims, the certificate, the
design trade-offs, the properties) starts the same way: the figure style, the scenarios it is
about (:func:`~drmpc_verify.report.build.load_scenarios`), and, when it is built against a
layer of the toolkit that this build lacks, a note and a ``layer-missing`` summary instead of
the report.  What differs per report is data, in :data:`REQUIREMENTS`.
Public names: :func:`start_notebook`, :class:`NotebookStart`, :class:`Requirement`,
:data:`REQUIREMENTS`, :data:`FIGURE_STYLE`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "start_notebook",
    "NotebookStart",
    "Requirement",
    "REQUIREMENTS",
    "FIGURE_STYLE",
]

#: The matplotlib style of every report figure.
FIGURE_STYLE: dict[Any, Any] = {  # (keys typed as Any: matplotlib types them as literals)
    "figure.dpi": 100,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 8,
    "axes.titlesize": 10,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class Requirement:
    """What a report needs of the toolkit, and what it says when that is missing.

    Attributes
    ----------
    needs : tuple of str
        Layers as ``"pkg.module:attr"`` (:func:`~drmpc_verify.report.build.layer_status`).
    layer : str
        The layer's name in the note (``"design layer"``).
    short : str
        Its name in the index line (``"not built: <short> missing (...)"``).
    consequence : str
        The rest of the note (Markdown): what the report cannot show, what it is built against.
    quiet_runtime_warnings : bool
        Silence NumPy's ``RuntimeWarning`` (the grids of the certificate and the audit
        evaluate conditions where they overflow, on purpose).
    """

    needs: tuple[str, ...] = ()
    layer: str = ""
    short: str = ""
    consequence: str = ""
    quiet_runtime_warnings: bool = False


#: The requirement of each report, by notebook name (a report not listed needs nothing).
REQUIREMENTS: dict[str, Requirement] = {
    "audit": Requirement(quiet_runtime_warnings=True),
    "certificate": Requirement(quiet_runtime_warnings=True),
    "design": Requirement(
        needs=(
            "drmpc_verify.design.search:design",
            "drmpc_verify.design.search:peak_map",
            "drmpc_verify.design.search:eta_map",
        ),
        layer="design layer",
        short="design layer",
        consequence="this report has nothing to show. It is built against `design(scenario, "
        "...) -> DesignResult`, `peak_map` and `eta_map`, and fills in when they exist.",
    ),
    "properties": Requirement(
        needs=(
            "drmpc_verify.falsify.search:evaluate_claim",
            "drmpc_verify.monitors.core:monitor",
            "drmpc_verify.sim:simulate",
        ),
        layer="falsification layer",
        short="falsification layer",
        consequence="no counterexample can be replayed. This report is built against "
        "`drmpc_verify.falsify.search` (`evaluate_claim`, `closed_loop`) and the monitors, and "
        "fills in when they exist.",
    ),
    "reproduction": Requirement(
        needs=("drmpc_verify.sim:simulate",),
        layer="closed-loop simulator",
        short="simulator layer",
        consequence="no figure of Sec. VI can be reproduced. This report is built against "
        "`simulate(scenario, controller=..., duration=...)` and fills in when it exists.",
    ),
}


class NotebookStart(NamedTuple):
    """What :func:`start_notebook` returns (a tuple, so that a notebook unpacks it in one line).

    Attributes
    ----------
    scenarios : dict of str to Scenario
        The scenarios the report is about, by name.
    layer_ok : bool
        Whether every layer the report needs is present.
    missing : list of str
        The missing layers, each with the reason.
    """

    scenarios: dict[str, Scenario]
    layer_ok: bool
    missing: list[str]


def start_notebook(name: str, scenario_files: Mapping[str, str] | None = None) -> NotebookStart:
    """Set up report ``name``: figure style, its scenarios, and the layers it needs.

    Parameters
    ----------
    name : str
        The notebook (a key of :data:`REQUIREMENTS`, else it needs nothing).
    scenario_files : mapping of str to str, optional
        The injected ``SCENARIO_FILES`` (name -> TOML path); empty or ``None``: every preset.

    Returns
    -------
    NotebookStart
        ``(scenarios, layer_ok, missing)``.  When a layer is missing, the note and the
        ``layer-missing`` summary have been displayed; the report shows nothing else.
    """
    import matplotlib.pyplot as plt
    from IPython.display import display

    from drmpc_verify.report.build import emit_summary, layer_status, load_scenarios, md

    req = REQUIREMENTS.get(name, Requirement())
    plt.rcParams.update(FIGURE_STYLE)
    if req.quiet_runtime_warnings:
        warnings.filterwarnings("ignore", category=RuntimeWarning)
    layer_ok, missing = layer_status(*req.needs)
    scenarios = load_scenarios(scenario_files)
    if not layer_ok:
        what = "; ".join(missing)
        display(
            md(
                f"**The {req.layer} ({what}) is not in this build of the toolkit**: {req.consequence}"
            )
        )
        emit_summary(
            f"not built: {req.short} missing ({what})", status="layer-missing", missing=missing
        )
    return NotebookStart(scenarios, layer_ok, missing)
