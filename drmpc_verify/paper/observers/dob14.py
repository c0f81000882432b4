"""DOB (14) of Sec. IV-A: an observer of ``d_v`` itself, with gain ``L1`` (16).

Error dynamics (15): ``e_dv' = d_v' - L1 e_dv`` (``l1 B2 = L1``), ISS with respect to
``d_v'`` (Proposition 1); Theorem 1 (1) then asks ``eta <= varrho``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify import tables as v
from drmpc_verify.paper.kinematics import B1, B2
from drmpc_verify.paper.observers._base import Observer, ObserverDesign, ObserverType
from drmpc_verify.paper.observers.registry import register

if TYPE_CHECKING:
    from drmpc_verify.scenario import Disturbance

__all__ = ["Dob14", "q1", "ell1", "dob14_rhs", "dob14_iss_bound"]


@register
class Dob14(ObserverType):
    """DOB (14)-(17): ``z1' = -l1(xi) [B2 (q1 + z1) + B1 u]``, ``dhat_v = z1 + q1(xi)``."""

    name = "dob14"
    title = "DOB (14)"
    equation = "(14)"
    keys = frozenset({"L1"})
    conditions = ("observer.dob14_error_bound", "theorem1.1")
    compensations = ("held", "continuous")
    gain_key = "L1"
    initial_error = "|e_dv(t0)| = |d_v(t0)|"

    def parse(self, t: dict[str, Any], path: str) -> Observer:
        L1 = v.number(t, "L1", path, positive=True, ref="(16), Proposition 1")
        return Observer(kind=self.name, L1=L1)

    def to_table(self, obs: Observer) -> dict[str, Any]:
        return {"type": self.name, "L1": obs.L1}

    def example_table(self) -> dict[str, Any]:
        return {"type": self.name, "L1": 15.0}

    def disturbance_in_class(self, obs: Observer, dist: Disturbance) -> bool | None:
        # Assumption 1 (slowly varying d_v) is no exact class; (15) is exact for constants
        if dist.model == "harmonic":
            return None
        return dist.model == "constant"

    def design(self, obs: Observer) -> ObserverDesign:
        L1 = _gain(obs.L1)
        return ObserverDesign(
            kind=self.name,
            L1=obs.L1,
            W=None,
            C=None,
            L=None,
            gain_source="scenario",
            requested_poles=(complex(-L1),),
            achieved_poles=(complex(-L1),),
        )

    def error_matrix(self, design: ObserverDesign) -> np.ndarray:
        return np.array([[-_gain(design.L1)]])

    def state_size(self, design: ObserverDesign) -> int:
        return 1

    def initial_state(self, design: ObserverDesign, sigma0: float) -> np.ndarray:
        return np.array([-_gain(design.L1) * sigma0])

    def rhs(self, design: ObserverDesign, z: Any, sig: Any, grad: Any, b2: Any, b1u: Any) -> Any:
        L1 = _gain(design.L1)
        q = L1 * sig
        ell = L1 * grad
        return -ell @ (b2 * (q + z[0]) + b1u)

    def estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        return z[0] + _gain(design.L1) * sig

    def casadi_rhs(
        self, design: ObserverDesign, z: Any, sig: Any, grad: Any, b2: Any, b1u: Any
    ) -> Any:
        import casadi as ca

        L1 = _gain(design.L1)
        q = L1 * sig
        return -L1 * ca.mtimes(grad, b2 * (q + z[0]) + b1u)

    def casadi_estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        return z[0] + _gain(design.L1) * sig

    def error_bound(self, design: ObserverDesign, t: Any, e0: float, rate_sup: float) -> Any:
        return dob14_iss_bound(t, e0, rate_sup, _gain(design.L1))

    def certificate_error_bounds(
        self,
        sc: Any,
        design: ObserverDesign,
        quantities: dict[str, Any],
        data: Mapping[str, Any],
    ) -> dict[str, Any]:
        """Proposition 1: the scalar error of (15), pole ``-L1``."""
        from drmpc_verify.certify.context import proposition1_error_bounds

        return proposition1_error_bounds(
            sc, data["S"], data["D"], data["dv0"], data["eta_decl"], quantities
        )

    def stability_checks(self, cx: Any) -> list[Any]:
        """Proposition 1: ``-L1 < 0`` and, with a rate bound, ``sup|d_v'|/L1 <= eta``."""
        from drmpc_verify.certify.static import proposition1_dob14

        return proposition1_dob14(cx)


def _gain(L1: float | None) -> float:
    if L1 is None:  # a DOB (14) record always has L1 (parse and design set it)
        raise ValueError("DOB (14) needs the gain L1")
    return float(L1)


def q1(xi: Any, L1: float, xp: Any = None) -> Any:
    """(16): ``q1 = L1 (x cos th + y sin th)``.

    Parameters
    ----------
    xi : (3,) array_like or casadi.SX
        Follower pose ``xi_f = [x, y, theta]`` (m, m, rad).
    L1 : float
        Observer gain ``L1`` of (16) (1/s); 15 in Sec. VI.
    xp : module, optional
        Array module: NumPy when ``None`` (the default) or ``casadi`` (then the arguments may be
        SX/MX symbols and the result is a CasADi column).

    Returns
    -------
    float or casadi.SX
        ``q1(xi)`` (m/s).

    Notes
    -----
    Implements ``q1`` of (16); ``d^_v = z1 + q1`` in (14).
    """
    xp = np if xp is None else xp
    return L1 * (xi[0] * xp.cos(xi[2]) + xi[1] * xp.sin(xi[2]))


def ell1(xi: Any, L1: float) -> np.ndarray:
    """(16): ``l1 = dq1/dxi = L1 [cos th, sin th, y cos th - x sin th]``.

    Parameters
    ----------
    xi : (3,) array_like
        Follower pose ``xi_f = [x, y, theta]`` (m, m, rad).
    L1 : float
        Observer gain ``L1`` of (16) (1/s).

    Returns
    -------
    (3,) ndarray
        The row ``l1(xi)``; ``l1 B2 = L1`` gives the error dynamics (15).
    """
    c, s = math.cos(xi[2]), math.sin(xi[2])
    return L1 * np.array([c, s, xi[1] * c - xi[0] * s])


def dob14_rhs(z1: float, xi: Any, u: Any, L1: float, rho: float) -> float:
    """(14): ``z1' = -l1(xi) [B2 (q1 + z1) + B1 u]``; ``dhat_v = z1 + q1``.

    Parameters
    ----------
    z1 : float
        Observer state ``z1`` (m/s).
    xi : (3,) array_like
        Follower pose ``xi_f = [x, y, theta]`` (m, m, rad).
    u : (2,) array_like
        Applied input ``u_f = [v_f, omega_f]`` (m/s, rad/s).
    L1 : float
        Observer gain ``L1`` of (16) (1/s).
    rho : float
        Half the wheel base, the offset of the head point (m); 0.0267 m in Sec. VI.

    Returns
    -------
    float
        ``z1'`` (m/s^2).

    Notes
    -----
    Implements (14) with ``q1``, ``l1`` of (16).
    """
    th = xi[2]
    return float(-ell1(xi, L1) @ (B2(th) * (q1(xi, L1) + z1) + B1(th, rho) @ np.asarray(u)))


def dob14_iss_bound(t: Any, e0: float, rate_sup: float, L1: float) -> np.ndarray:
    """ISS bound of (15) for DOB (14): ``e^{-L1 t}|e0| + sup|d'|/L1 (1 - e^{-L1 t})``.

    Parameters
    ----------
    t : array_like
        Time since ``t0`` (s).
    e0 : float
        ``|e_dv(t0)|``.
    rate_sup : float
        A bound on ``sup|d_v'|``.
    L1 : float
        The gain (16).

    Notes
    -----
    (15) with ``l1 B2 = L1`` is ``e' = d' - L1 e``; variation of constants gives
    the bound (Proposition 1).  ``t`` is measured from ``t0``.
    """
    t = np.asarray(t, dtype=float)
    ex = np.exp(-L1 * t)
    return ex * abs(e0) + rate_sup / L1 * (1.0 - ex)
