"""The offline certificate: every condition of Sec. IV-V (Lemma 1, observers, Assumptions 1-2,
Lemmas 3-4, Theorem 1, Remark 2, consistency of (6), (15), (20)) evaluated in ball arithmetic
(``conditions``: ``analyse``, ``Analysis``, ``ConditionCheck``, ``Quantity``, verdicts), the
constants of Problem 1 at the design values or the certificate's witness (``constants``:
``problem1_constants``), and the ``Certificate`` with its JSON/Markdown rendering
(``certificate``: ``certify``).
"""

from drmpc_verify.certify import certificate, conditions, constants
from drmpc_verify.certify.certificate import *  # noqa: F403
from drmpc_verify.certify.conditions import *  # noqa: F403
from drmpc_verify.certify.constants import *  # noqa: F403

# the public names of each module, decided by its own ``__all__``
__all__ = [*certificate.__all__, *conditions.__all__, *constants.__all__]
