"""The role every disturbance observer plays: :class:`ObserverType`, and the records it uses.

An observer type is one variant of Sec. IV (DOB (14), DOB (19), ...).  It knows how its
scenario table reads and writes (:meth:`ObserverType.parse`, :meth:`ObserverType.to_table`),
how its gain is designed (:meth:`ObserverType.design`), its error dynamics ((15), (22):
:meth:`ObserverType.error_matrix`), its right-hand side and estimate as the simulator
integrates them (Algorithm 1: :meth:`ObserverType.initial_state`, :meth:`ObserverType.rhs`,
:meth:`ObserverType.estimate`, :meth:`ObserverType.casadi_state_estimate`), the float error
bound the monitors compare a run with (:meth:`ObserverType.error_bound`), which certificate
conditions apply to it (:attr:`ObserverType.conditions`, asked through
:meth:`ObserverType.applies`: the case of Theorem 1, Assumption 2, ...), which readings of
(30) it supports (:attr:`ObserverType.compensations`) and which scenario key holds the gain
the design search chooses (:attr:`ObserverType.gain_key`).  Adding an observer is one file
with a subclass plus ``@register`` (see :mod:`.registry`); nothing else compares observer
names or asks which observer it is.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from drmpc_verify.paper.observers.registry import observer_type

if TYPE_CHECKING:
    from drmpc_verify.scenario import Disturbance

__all__ = ["Observer", "ObserverDesign", "ObserverType", "sorted_poles"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Observer:
    """The observer of a scenario, as read from its ``[observer]`` table.

    ``kind`` names the registered :class:`ObserverType`.  DOB (14) uses ``L1``; DOB (19)
    uses the exosystem (18) ``frequencies`` and ``C`` and either the gain ``L`` (if
    given) or the ``poles`` to place.  ``printed_L`` is a gain printed in a paper,
    carried only so that the certificate can compare it with the computed one.
    """

    kind: str
    L1: float | None = None
    frequencies: tuple[float, ...] = ()
    C: tuple[float, ...] = ()
    poles: tuple[complex, ...] = ()
    L: tuple[float, ...] | None = None
    printed_L: tuple[float, ...] | None = None

    @property
    def m(self) -> int:
        """Number of exosystem frequencies (0 for an observer without exosystem)."""
        return len(self.frequencies)

    @property
    def type(self) -> ObserverType:
        """The registered :class:`ObserverType` of ``kind``."""
        return observer_type(self.kind)


@dataclass(frozen=True, slots=True, kw_only=True)
class ObserverDesign:
    """An observer as used by the simulator: ``A_err`` is the error matrix of (15) or (22).

    For DOB (14), ``A_err = [[-L1]]``; for DOB (19), ``A_err = W - L C``.
    ``requested_poles`` / ``achieved_poles`` follow SciPy's ``place_poles`` habit.
    """

    kind: str
    L1: float | None
    W: np.ndarray | None
    C: np.ndarray | None
    L: np.ndarray | None
    gain_source: str
    requested_poles: tuple[complex, ...]
    achieved_poles: tuple[complex, ...]
    #: the gain as exact rationals (DOB (19): placement in rational arithmetic, or the
    #: scenario's floats); ``L`` is its rounding to floats.  None: ``L`` itself is exact.
    L_exact: tuple[Fraction, ...] | None = None

    @property
    def type(self) -> ObserverType:
        """The registered :class:`ObserverType` of ``kind``."""
        return observer_type(self.kind)

    @property
    def A_err(self) -> np.ndarray:
        """Error matrix of the linear error dynamics ((15) or (22))."""
        return self.type.error_matrix(self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (poles as ``[re, im]`` pairs)."""

        def cl(z: Sequence[complex]) -> list[list[float]]:
            return [[float(np.real(x)), float(np.imag(x))] for x in z]

        return {
            "kind": self.kind,
            "L1": self.L1,
            "L": None if self.L is None else [float(x) for x in self.L],
            "gain_source": self.gain_source,
            "requested_poles": cl(self.requested_poles),
            "achieved_poles": cl(self.achieved_poles),
        }


def sorted_poles(z: Any) -> tuple[complex, ...]:
    """Poles as a tuple of complex numbers sorted by (real part, imaginary part)."""
    return tuple(sorted((complex(x) for x in z), key=lambda c: (c.real, c.imag)))


class ObserverType(abc.ABC):
    """One disturbance observer of Sec. IV; subclass, then ``@register`` the subclass.

    Attributes
    ----------
    name : str
        The scenario's ``observer.type`` (``"dob14"``).
    title : str
        How reports name it (``"DOB (14)"``).
    equation : str
        The equation that defines it (``"(14)"``), the reference of its table errors.
    keys : frozenset of str
        The keys its ``[observer]`` table may hold besides ``type``.
    conditions : tuple of str
        Ids of the observer-specific certificate conditions that apply to it: the case of
        Theorem 1 (``"theorem1.1"``: the error is ISS in ``d_v'`` with a scalar gain ``L1``,
        as (15); ``"theorem1.2"``: it decays from ``e_d(t0)`` with the transient peak (32)),
        ``"assumption2"`` (an exosystem state (18) generates the disturbance), ...
    compensations : tuple of str
        The readings of (30) it supports (``"predictive"`` needs an exosystem (18) to
        extrapolate the estimate with, :meth:`casadi_state_estimate`).
    gain_key : str
        The ``[observer]`` key of the gain the design search chooses (``"L1"``, ``"L"``).
    initial_error : str
        How explanations name the initial estimation error and what it equals under
        Algorithm 1 (``"|e_dv(t0)| = |d_v(t0)|"``).
    """

    name: ClassVar[str]
    title: ClassVar[str]
    equation: ClassVar[str]
    keys: ClassVar[frozenset[str]]
    conditions: ClassVar[tuple[str, ...]]
    compensations: ClassVar[tuple[str, ...]] = ("held", "continuous")
    gain_key: ClassVar[str]
    initial_error: ClassVar[str]

    def applies(self, condition: str) -> bool:
        """Whether the certificate condition ``condition`` (an id of :attr:`conditions`) applies.

        The one question code outside the registry asks about an observer's theory: e.g.
        ``applies("theorem1.1")`` selects the float/arb model of Theorem 1 (1) (error ISS in
        ``d_v'``, bound ``max(|e_dv(t0)|, sup|d_v'|/L1)``), ``applies("theorem1.2")`` that of
        Theorem 1 (2) (transient peak of the error matrix), ``applies("assumption2")`` the
        exosystem-state bound.
        """
        return condition in self.conditions

    # ------------------------------------------------------------------ scenario table
    @abc.abstractmethod
    def parse(self, t: dict[str, Any], path: str) -> Observer:
        """Validate the ``[observer]`` table ``t`` (keys already checked) into an :class:`Observer`."""

    @abc.abstractmethod
    def to_table(self, obs: Observer) -> dict[str, Any]:
        """The ``[observer]`` table of ``obs`` (inverse of :meth:`parse`), ``type`` first."""

    def example_table(self) -> dict[str, Any]:
        """A minimal valid ``[observer]`` table (for tests and documentation)."""
        raise NotImplementedError

    @abc.abstractmethod
    def disturbance_in_class(self, obs: Observer, dist: Disturbance) -> bool | None:
        """Whether ``dist`` is in the class the observer is exact for; ``None``: no exact class."""

    # ------------------------------------------------------------------ design
    @abc.abstractmethod
    def design(self, obs: Observer) -> ObserverDesign:
        """The gain of ``obs`` as used by the simulator and the certificate."""

    @abc.abstractmethod
    def error_matrix(self, design: ObserverDesign) -> np.ndarray:
        """Matrix ``A`` of the linear error dynamics ``e' = A e`` (+ input) of the observer."""

    def error_matrix_exact(self, design: ObserverDesign) -> list[list[Fraction]]:
        """:meth:`error_matrix` in exact rational arithmetic, for the certificate.

        The default takes the float matrix as exact, which is right only when it is formed
        without rounding (``[[-L1]]``); an observer whose matrix is a product of floats
        (``W - L C``) overrides it.
        """
        return [[Fraction(float(x)) for x in row] for row in self.error_matrix(design)]

    # ------------------------------------------------------------------ Algorithm 1
    @abc.abstractmethod
    def state_size(self, design: ObserverDesign) -> int:
        """Length of the observer state ``z``."""

    @abc.abstractmethod
    def initial_state(self, design: ObserverDesign, sigma0: float) -> np.ndarray:
        """``z(t0) = -q(xi_f(t0))`` (Algorithm 1), from ``sigma0 = x cos th + y sin th``."""

    @abc.abstractmethod
    def rhs(self, design: ObserverDesign, z: Any, sig: Any, grad: Any, b2: Any, b1u: Any) -> Any:
        """``z'`` in NumPy: ``sig = x cos th + y sin th``, ``grad`` its gradient (3,),
        ``b2 = B2(th)`` (3,), ``b1u = B1(th) u`` (3,)."""

    @abc.abstractmethod
    def estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        """``dhat_v`` in NumPy from the observer state ``z``."""

    @abc.abstractmethod
    def casadi_rhs(
        self, design: ObserverDesign, z: Any, sig: Any, grad: Any, b2: Any, b1u: Any
    ) -> Any:
        """:meth:`rhs` on CasADi symbols (``grad`` a 1x3 row, ``b2``/``b1u`` 3x1)."""

    @abc.abstractmethod
    def casadi_estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        """:meth:`estimate` on CasADi symbols."""

    def casadi_state_estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        """The estimate of the exosystem state ``dhat = z + q(xi)`` on CasADi symbols, or None.

        The ``"predictive"`` reading of (30) extrapolates it with (18); the default (an
        observer of ``d_v`` itself) has none.
        """
        return None

    # ------------------------------------------------------------------ certificate
    @abc.abstractmethod
    def certificate_error_bounds(
        self,
        sc: Any,
        design: ObserverDesign,
        quantities: dict[str, Any],
        data: Mapping[str, Any],
    ) -> dict[str, Any]:
        """The certificate's bounds on the estimation error, in ball arithmetic.

        ``data`` holds the enclosures ``S``, ``D`` of ``sup|d_v|``, ``sup|d_v'|`` (None if
        unknown), ``dv0`` of ``|d_v(t0)|`` and ``eta_decl``, the declared eta.  Returns the keys
        ``e0``, ``edv_sup``, ``edv_note``, ``dhat_sup``, ``peak``, ``Cnorm``, ``d0norm`` of
        the certificate's context (None where they do not apply) and records the observer's
        quantities (gain, error eigenvalues, ...) in ``quantities``.  The paper's two are
        :func:`drmpc_verify.certify.context.proposition1_error_bounds` and
        :func:`~drmpc_verify.certify.context.proposition2_error_bounds`.
        """

    @abc.abstractmethod
    def stability_checks(self, cx: Any) -> list[Any]:
        """The certificate's checks that the error dynamics are stable (and detectable).

        ``cx`` is the certificate's context; the paper's two are
        :func:`drmpc_verify.certify.static.proposition1_dob14` and
        :func:`~drmpc_verify.certify.static.proposition2_exosystem`.
        """

    # ------------------------------------------------------------------ bounds
    @abc.abstractmethod
    def error_bound(self, design: ObserverDesign, t: Any, e0: float, rate_sup: float) -> Any:
        """Float bound on ``|e_dv(t0 + t)|`` from the error dynamics ((15) or (22), (32)).

        ``e0`` bounds the initial error (``|e_dv(t0)|`` or ``||e_d(t0)||``); ``rate_sup``
        bounds ``sup|d_v'|`` (used only by observers whose error is driven by ``d_v'``).
        """
