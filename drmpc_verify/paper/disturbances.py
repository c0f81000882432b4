"""Disturbance signals ``d_v(t)`` for the closed loop (Assumption 1, (33)).

Every signal implements the :class:`Signal` protocol: ``value(t)`` and
``derivative(t)``, vectorised over NumPy arrays of times.  The simulator samples
signals at the integrator's stage times, so any Python callable works
(:class:`CallableSignal`).

From a scenario (:func:`signal_from_scenario`):

* ``"harmonic"``: the sum of the scenario's terms, as (33);
* ``"constant"``: ``d_v = value``;
* ``"bounded"``: a seeded random smooth signal with ``|d_v| <= eta`` and
  ``|d_v'| <= rate_bound`` *by construction*:
  ``d_v(t) = kappa sum_i a_i sin(c_i t + phi_i)`` with ``n_terms = 8`` terms,
  ``a_i ~ U(-1, 1)``, ``phi_i ~ U(0, 2 pi)``, slow frequencies
  ``c_i ~ U(0.05, 1.0)`` rad/s, and
  ``kappa = min(eta / sum|a_i|, rate_bound / sum|a_i c_i|)``; the triangle
  inequality gives both bounds.  ``rate_bound = 0`` gives a constant drawn from
  ``U(-eta, eta)``.  The same seed gives the same signal (NumPy ``default_rng``).

The declared bounds are *not* enforced on harmonic or constant signals: the
paper's own (33) has ``sup|d_v|`` slightly above its declared ``eta = 0.0042``;
that is a finding the certificate reports, not an input error.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from drmpc_verify.errors import ScenarioError

if TYPE_CHECKING:
    from drmpc_verify.scenario import Disturbance, Scenario

__all__ = [
    "Signal",
    "SumOfSines",
    "CallableSignal",
    "bounded_random_signal",
    "check_disturbance",
    "signal_from_scenario",
]


@runtime_checkable
class Signal(Protocol):
    """A scalar disturbance ``d_v(t)`` with its derivative (both vectorised in ``t``)."""

    def value(self, t: Any) -> Any:
        """``d_v(t)`` (m/s) at the time(s) ``t`` (s): a float or an array of ``t``'s shape."""
        ...

    def derivative(self, t: Any) -> Any:
        """``d_v'(t)`` (m/s^2) at the time(s) ``t`` (s), the rate of Proposition 1."""
        ...


@dataclass(frozen=True, slots=True, kw_only=True)
class SumOfSines:
    """``d(t) = offset + sum_i A_i sin(c_i t + phi_i)``.

    ``sup_abs`` and ``sup_rate`` are the triangle-inequality bounds
    ``|offset| + sum|A_i|`` and ``sum|A_i c_i|`` (upper bounds on ``sup|d|`` and
    ``sup|d'|``, attained for a single term).
    """

    amplitudes: tuple[float, ...]
    frequencies: tuple[float, ...]
    phases: tuple[float, ...]
    offset: float = 0.0
    kind: str = "harmonic"

    def value(self, t: Any) -> Any:
        """``d(t) = offset + sum_i A_i sin(c_i t + phi_i)``.

        ``t``: time(s) (s).  Returns ``d(t)`` (m/s), a float for a scalar ``t``, else an array
        of ``t``'s shape.
        """
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.offset)
        for A, c, ph in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            out = out + A * np.sin(c * t + ph)
        return out if out.ndim else float(out)

    def derivative(self, t: Any) -> Any:
        """``d'(t) = sum_i A_i c_i cos(c_i t + phi_i)``.

        ``t``: time(s) (s).  Returns ``d'(t)`` (m/s^2), a float for a scalar ``t``, else an
        array of ``t``'s shape.
        """
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape)
        for A, c, ph in zip(self.amplitudes, self.frequencies, self.phases, strict=True):
            out = out + A * c * np.cos(c * t + ph)
        return out if out.ndim else float(out)

    @property
    def sup_abs(self) -> float:
        """Triangle-inequality bound ``|offset| + sum|A_i|`` on ``sup_t |d(t)|`` (m/s).

        Compared with ``eta`` of Assumption 1; attained when there is a single term.
        """
        return abs(self.offset) + float(sum(abs(a) for a in self.amplitudes))

    @property
    def sup_rate(self) -> float:
        """Triangle-inequality bound ``sum|A_i c_i|`` on ``sup_t |d'(t)|`` (m/s^2).

        The rate that enters the ISS bound of Proposition 1 (DOB (14)).
        """
        pairs = zip(self.amplitudes, self.frequencies, strict=True)
        return float(sum(abs(a * c) for a, c in pairs))

    def to_dict(self) -> dict[str, Any]:
        """The signal as a JSON-safe dictionary.

        Returns
        -------
        dict
            ``kind``, ``form``, ``offset``, the term lists and the bounds ``sup_abs_bound`` and
            ``sup_rate_bound``.
        """
        return {
            "kind": self.kind,
            "form": "offset + sum A sin(c t + phi)",
            "offset": self.offset,
            "amplitudes": list(self.amplitudes),
            "frequencies": list(self.frequencies),
            "phases": list(self.phases),
            "sup_abs_bound": self.sup_abs,
            "sup_rate_bound": self.sup_rate,
        }


@dataclass(frozen=True, slots=True)
class CallableSignal:
    """Wrap user functions ``value(t)`` (and optionally ``derivative(t)``).

    Without ``derivative``, ``d'`` is approximated by a central difference with
    step ``h = 1e-6`` (only used for reporting, never by the simulator's dynamics).
    The functions must accept NumPy arrays of times (use ``np.vectorize`` if not).
    """

    fn: Callable[[Any], Any]
    dfn: Callable[[Any], Any] | None = None
    name: str = "callable"

    def value(self, t: Any) -> Any:
        """``d(t)``: the wrapped ``fn`` applied to ``t``.

        ``t``: time(s) (s).  Returns ``fn(t)`` (m/s).
        """
        return self.fn(t)

    def derivative(self, t: Any) -> Any:
        """``d'(t)``: ``dfn(t)``, or a central difference of ``fn`` with ``h = 1e-6``.

        ``t``: time(s) (s).  Returns ``d'(t)`` (m/s^2); the difference quotient is for
        reporting only.
        """
        if self.dfn is not None:
            return self.dfn(t)
        t = np.asarray(t, dtype=float)
        h = 1e-6
        return (np.asarray(self.fn(t + h)) - np.asarray(self.fn(t - h))) / (2 * h)

    def to_dict(self) -> dict[str, Any]:
        """The signal as a JSON-safe dictionary: ``{"kind": "callable", "name": name}``.

        Returns
        -------
        dict
            The functions themselves are not serialised.
        """
        return {"kind": "callable", "name": self.name}


def bounded_random_signal(
    eta: float,
    rate_bound: float,
    seed: int,
    *,
    n_terms: int = 8,
    freq_range: tuple[float, float] = (0.05, 1.0),
) -> SumOfSines:
    """Seeded random smooth signal, ``|d| <= eta`` and ``|d'| <= rate_bound`` by construction.

    ``d(t) = kappa sum_i a_i sin(c_i t + phi_i)`` with ``a_i ~ U(-1, 1)``,
    ``c_i ~ U(freq_range)``, ``phi_i ~ U(0, 2 pi)`` and
    ``kappa = min(eta / sum|a_i|, rate_bound / sum|a_i c_i|)`` (shaved by ``1e-12`` relative so
    that the bounds also hold in floating point).

    Parameters
    ----------
    eta : float
        Bound on ``|d_v|`` of Assumption 1 (m/s), finite and > 0.
    rate_bound : float
        Bound on ``|d_v'|`` (m/s^2), finite and >= 0 (Proposition 1); ``0`` gives a constant
        drawn from ``U(-eta, eta)``.
    seed : int
        Seed of NumPy's ``default_rng``: the same seed gives the same signal.
    n_terms : int, optional
        Number of sine terms (8 by default).
    freq_range : (float, float), optional
        Range of the frequencies ``c_i`` (rad/s), ``(0.05, 1.0)`` by default (slowly varying,
        Assumption 1).

    Returns
    -------
    SumOfSines
        With ``kind = "bounded-random"``.

    Raises
    ------
    ScenarioError
        If ``eta`` or ``rate_bound`` is out of range.
    """
    if not (math.isfinite(eta) and eta > 0):
        raise ScenarioError("disturbance.eta", eta, "a finite number > 0", "Assumption 1")
    if not (math.isfinite(rate_bound) and rate_bound >= 0):
        raise ScenarioError(
            "disturbance.rate_bound", rate_bound, "a finite number >= 0", "Proposition 1"
        )
    rng = np.random.default_rng(seed)
    if rate_bound == 0.0:
        return SumOfSines(
            amplitudes=(),
            frequencies=(),
            phases=(),
            offset=float(rng.uniform(-eta, eta)),
            kind="bounded-random",
        )
    a = rng.uniform(-1.0, 1.0, n_terms)
    c = rng.uniform(freq_range[0], freq_range[1], n_terms)
    ph = rng.uniform(0.0, 2 * math.pi, n_terms)
    kappa = min(eta / float(np.sum(np.abs(a))), rate_bound / float(np.sum(np.abs(a) * c)))
    # the triangle-inequality bounds must hold in floating point too: shave one ulp-ish
    kappa *= 1.0 - 1e-12
    return SumOfSines(
        amplitudes=tuple(float(x) for x in kappa * a),
        frequencies=tuple(float(x) for x in c),
        phases=tuple(float(x) for x in ph),
        kind="bounded-random",
    )


def check_disturbance(dist: Disturbance) -> None:
    """Reject clearly broken disturbance parameters (never the presets' findings).

    Parameters
    ----------
    dist : Disturbance
        The scenario's ``[disturbance]`` record (model, ``eta`` of Assumption 1, ``rate_bound``,
        terms or value).

    Raises
    ------
    ScenarioError
        On non-finite or negative bounds, negative amplitudes or frequencies, a
        ``"bounded"`` model without a usable ``rate_bound``, or a ``"constant"``
        model without a finite value.
    """
    if not (math.isfinite(dist.eta) and dist.eta > 0):
        raise ScenarioError("disturbance.eta", dist.eta, "a finite number > 0", "Assumption 1")
    if dist.rate_bound is not None and not (
        math.isfinite(dist.rate_bound) and dist.rate_bound >= 0
    ):
        raise ScenarioError(
            "disturbance.rate_bound", dist.rate_bound, "a finite number >= 0", "Proposition 1"
        )
    if dist.model == "harmonic":
        if not dist.terms:
            raise ScenarioError("disturbance.terms", [], "a non-empty list of terms", "(33)")
        for i, h in enumerate(dist.terms):
            for name in ("amplitude", "frequency", "phase"):
                v = getattr(h, name)
                if not math.isfinite(v) or (name != "phase" and v < 0):
                    raise ScenarioError(
                        f"disturbance.terms[{i}].{name}",
                        v,
                        "a finite number" + ("" if name == "phase" else " >= 0"),
                        "(33)",
                    )
    elif dist.model == "constant":
        if dist.value is None or not math.isfinite(dist.value):
            raise ScenarioError("disturbance.value", dist.value, "a finite number", "Assumption 1")
    elif dist.model == "bounded":
        if dist.rate_bound is None:
            raise ScenarioError(
                "disturbance.rate_bound",
                None,
                "a bound >= 0 on |d_v'| (the random signal needs it)",
                "Proposition 1",
            )
    else:
        raise ScenarioError("disturbance.model", dist.model, "one of harmonic, bounded, constant")


def signal_from_scenario(scenario: Scenario) -> SumOfSines:
    """The disturbance signal the scenario describes (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario; its ``[disturbance]`` table is checked (:func:`check_disturbance`).

    Returns
    -------
    SumOfSines
        ``kind`` ``"harmonic"`` (the terms of (33)), ``"constant"`` or ``"bounded-random"``.

    Raises
    ------
    ScenarioError
        On broken disturbance parameters.
    """
    dist = scenario.disturbance
    check_disturbance(dist)
    if dist.model == "harmonic":
        A, c, ph = zip(*(h.as_sine() for h in dist.terms), strict=True)
        return SumOfSines(
            amplitudes=tuple(A), frequencies=tuple(c), phases=tuple(ph), kind="harmonic"
        )
    if dist.model == "constant":
        return SumOfSines(
            amplitudes=(),
            frequencies=(),
            phases=(),
            offset=float(dist.value),  # type: ignore[arg-type]
            kind="constant",
        )
    return bounded_random_signal(dist.eta, float(dist.rate_bound), dist.seed)  # type: ignore[arg-type]
