"""Online monitors of the theorems' claims on a closed-loop run: the candidate (31), Lemma 3
(34)-(36), the decrease bound (49), Remark 2, input constraints and the observer bounds.

Modules: :mod:`.core` (:func:`monitor`, the entry point), :mod:`.context` (every quantity of
a run computed once, vectorised over the steps), :mod:`.registry` and :mod:`.definitions`
(one registered function per monitor), :mod:`.nominal` (closed-form rollouts of (7), the
cost (10), the terminal controller (13); per step and batched), :mod:`.candidate` (31),
:mod:`.bounds` ((34)-(49), (15), (32)), :mod:`.records` (traces, reports, JSON),
:mod:`.rundata` (what is read from a run).
"""

from drmpc_verify.monitors import core
from drmpc_verify.monitors.context import MonitorContext
from drmpc_verify.monitors.core import *  # noqa: F403
from drmpc_verify.monitors.registry import register, registered

# the entry point's public names are those of :mod:`.core`, decided by its ``__all__``
__all__ = ["MonitorContext", "register", "registered", *core.__all__]
