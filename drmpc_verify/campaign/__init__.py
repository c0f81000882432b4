"""Campaigns: many closed-loop runs of Algorithm 1 (Sec. VI) over grids or seeded draws of
scenario fields, readings and controllers, on local processes or Dask, resumable, with
per-task records, a results table and a per-monitor summary of the Sec. V claims
(``spec``/``parse``: the campaign file; ``tasks``, ``executors``, ``records``, ``engine``).
Public names: ``run_campaign``, ``load_campaign``, ``parse_campaign``, ``Campaign``,
``CampaignResults``, ``TaskPool``, ``closed_loop_task`` and the constants in ``__all__``.
"""

from drmpc_verify.campaign import engine
from drmpc_verify.campaign.engine import *  # noqa: F403 (re-exported: __all__)
from drmpc_verify.campaign.executors import *  # noqa: F403
from drmpc_verify.campaign.parse import *  # noqa: F403
from drmpc_verify.campaign.records import *  # noqa: F403
from drmpc_verify.campaign.spec import *  # noqa: F403
from drmpc_verify.campaign.tasks import *  # noqa: F403

#: The public names of the package: the engine's, which are every module's.
__all__: list[str] = []
__all__ += engine.__all__
