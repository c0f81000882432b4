"""Disturbance observers of Sec. IV-A/B behind one registry: DOB (14) and DOB (19) with (18).

Each observer is an :class:`ObserverType` (``_base``: scenario table, gain design, error
matrix of (15)/(22), right-hand side and estimate for Algorithm 1, float error bound,
certificate conditions) in a file of its own (``dob14``: (14)-(17), Proposition 1;
``dob19``: (18)-(22), Proposition 2, with pole placement, detectability and the exosystem
state), registered by name in ``registry`` (:func:`observer_type` lists what exists when a
name is unknown).  Public names: ``Observer``, ``ObserverDesign``, ``ObserverType``,
``register``, ``observer_type``, ``observer_names``, ``observer_types``,
``design_observer``, ``scenario_observer``, ``Dob14``, ``Dob19``, ``exosystem_W``,
``pbh_margin``, ``place_gain``, ``place_gain_exact``, ``error_matrix_exact``, ``q1``, ``ell1``, ``q2``, ``ell2``, ``dob14_rhs``,
``dob19_rhs``, ``exosystem_state``, ``dob14_iss_bound``, ``dob19_transient_bound``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from drmpc_verify.paper.observers._base import Observer, ObserverDesign, ObserverType
from drmpc_verify.paper.observers.dob14 import Dob14, dob14_iss_bound, dob14_rhs, ell1, q1
from drmpc_verify.paper.observers.dob19 import (
    Dob19,
    dob19_rhs,
    dob19_transient_bound,
    ell2,
    exosystem_state,
    exosystem_W,
    pbh_margin,
    place_gain,
    place_gain_exact,
    q2,
)
from drmpc_verify.paper.observers.registry import (
    observer_names,
    observer_type,
    observer_types,
    register,
)

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "Observer",
    "ObserverDesign",
    "ObserverType",
    "register",
    "observer_type",
    "observer_names",
    "observer_types",
    "design_observer",
    "scenario_observer",
    "Dob14",
    "Dob19",
    "exosystem_W",
    "pbh_margin",
    "place_gain",
    "place_gain_exact",
    "error_matrix_exact",
    "q1",
    "ell1",
    "q2",
    "ell2",
    "dob14_rhs",
    "dob19_rhs",
    "exosystem_state",
    "dob14_iss_bound",
    "dob19_transient_bound",
]


def design_observer(obs: Observer) -> ObserverDesign:
    """Design the observer of a scenario: DOB (14) as given, DOB (19) by placement or given ``L``.

    Parameters
    ----------
    obs : Observer
        The scenario's ``[observer]`` record; its registered type does the design.

    Returns
    -------
    ObserverDesign
        The gain (``L1`` of (16), or ``L`` of (21) with ``W``, ``C`` of (18)) and the error
        matrix of (15) or (22).
    """
    return obs.type.design(obs)


def scenario_observer(scenario: Scenario) -> ObserverDesign:
    """Shortcut: :func:`design_observer` of ``scenario.observer``.

    Parameters
    ----------
    scenario : Scenario
        The scenario whose ``[observer]`` record is designed.

    Returns
    -------
    ObserverDesign
    """
    return design_observer(scenario.observer)


def error_matrix_exact(design: ObserverDesign) -> list[list[Any]]:
    """The error matrix of (15) or (22) in exact rational arithmetic (list of rows of Fraction).

    Nothing is rounded: ``W - L C`` from the exactly placed gain (or the scenario's floats);
    the certificate encloses it in arb.  Dispatches to
    :meth:`ObserverType.error_matrix_exact` of the design's observer type.

    Parameters
    ----------
    design : ObserverDesign
        A designed observer (:func:`design_observer`).

    Returns
    -------
    list of list of fractions.Fraction
        ``[[-L1]]`` for DOB (14) (the scalar (15)), ``W - L C`` for DOB (19) (22).
    """
    return design.type.error_matrix_exact(design)
