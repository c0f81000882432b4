"""Closed loop of Algorithm 1 (Sec. IV-C, VI): the true follower (3) with the observer (14) or
(19) of the registry, the compensation (30), implementation effects (Sec. VI-B), results.

* :mod:`.plant` -- follower + observer integrated together over one interval;
* :mod:`.closed_loop` -- :func:`simulate`;
* :mod:`.effects` -- the loop with implementation effects (noise, delay, quantization, DOB rate);
* :mod:`.steps` -- what both loops share: the OCP step with the candidate (31) fallback, the records;
* :mod:`.assemble` -- the result of either loop from its arrays;
* :mod:`.result` -- :class:`SimulationResult`, :class:`SimulationSummary`, file format;
* :mod:`.plot` -- :func:`plot_result` (matplotlib, Agg).

Public names: ``simulate``, ``steps_for``, ``SimulationResult``, ``SimulationSummary``,
``load_result``, ``SCHEMA``.
"""

from __future__ import annotations

from drmpc_verify.sim.closed_loop import simulate, steps_for
from drmpc_verify.sim.result import SCHEMA, SimulationResult, SimulationSummary, load_result

__all__ = [
    "SCHEMA",
    "SimulationResult",
    "SimulationSummary",
    "load_result",
    "simulate",
    "steps_for",
]
