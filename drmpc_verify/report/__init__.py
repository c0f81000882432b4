"""Executable notebook reports of Sec. VI and of the toolkit's own findings: ``build_reports``
runs the notebooks (certificate, reproduction of Sec. VI (Figs. 3-10), audit of the paper's
claims, design, properties) into standalone HTML (``build``; execution in ``execute``, HTML
export in ``html``), with the Sec. VI observations and claims the reports check
(``sec6``: ``sec6_observations``, ``sec6_claims``, ``PAPER_ACTIVE_INTERVAL``), the first cell
of every notebook (``notebook_support``: ``start_notebook``, the layers each report needs) and
the helpers the notebooks import (``emit_summary``, ``md``, ``md_table``, ``fmt``,
``layer_status``, ``load_scenarios``, ``cached_simulate``).  Public names: ``build.__all__``
and ``notebook_support.__all__``.
"""

from drmpc_verify.report import build, notebook_support
from drmpc_verify.report.build import *  # noqa: F403
from drmpc_verify.report.notebook_support import *  # noqa: F403

__all__ = [*build.__all__, *notebook_support.__all__]
