"""Kinematics of Sec. III: reference (1), input set (2), follower head point (3),
tracking error (4)-(5) and its dynamics (6), (8).

All functions take an array module ``xp`` (NumPy by default, or ``casadi``) so
that the same formula serves the simulator (NumPy/SciPy), the OCP (CasADi SX)
and the AD consistency checks.

Frame convention (ambiguity A)
------------------------------
(4) prints ``p_rf = R(theta_f)(p_r - p_f)`` with ``R = [[c, -s], [s, c]]``.
Differentiating (4) with that ``R`` does *not* give (6).  (6) is the
derivative of ``p_rf = R(theta_f)^T (p_r - p_f)`` (the reference expressed in
the follower's body frame), and then the disturbance enters as
``-[d_v, 0]`` (not ``+R B2 d_v`` as printed).  :func:`tracking_error` uses the
consistent convention ``"body"`` by default and offers ``"printed"``;
:mod:`drmpc_verify.certify.conditions` checks both by AD and reports which matches.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from drmpc_verify._docstrings import fill_doc

__all__ = [
    "FRAME_CONVENTIONS",
    "B1",
    "B2",
    "follower_rhs",
    "reference_rhs",
    "reference_pose",
    "rotation",
    "tracking_error",
    "error_rhs_eq6",
    "error_rhs_eq8",
    "constraint_index",
]

FRAME_CONVENTIONS = ("body", "printed")


def _xp(xp: Any):
    return np if xp is None else xp


def _column(xp: Any, *entries: Any) -> Any:
    """``entries`` as a NumPy vector, or a CasADi column when ``xp`` is casadi."""
    return np.array(entries) if xp is np else xp.vertcat(*entries)


@fill_doc
def B1(theta, rho: float, xp: Any = None):
    """Input matrix ``B1(theta)`` of (3): ``[[cos, -rho sin], [sin, rho cos], [0, 1]]``.

    Parameters
    ----------
    %(theta)s
    %(rho)s
    %(xp)s

    Returns
    -------
    (3, 2) ndarray or casadi.SX
        ``B1(theta)``; it maps ``u_f = [v_f, omega_f]`` to the head point's velocity.

    Notes
    -----
    Implements the input matrix of (3).
    """
    xp = _xp(xp)
    c, s = xp.cos(theta), xp.sin(theta)
    if xp is np:
        return np.array([[c, -rho * s], [s, rho * c], [0.0, 1.0]])
    return xp.vertcat(xp.horzcat(c, -rho * s), xp.horzcat(s, rho * c), xp.horzcat(0, 1))


@fill_doc
def B2(theta, xp: Any = None):
    """Disturbance direction ``B2(theta)`` of (3): ``[cos, sin, 0]^T``.

    It equals the first column of :func:`B1` (the disturbance is matched to ``v_f``).

    Parameters
    ----------
    %(theta)s
    %(xp)s

    Returns
    -------
    (3,) ndarray or casadi.SX
        ``B2(theta)``.

    Notes
    -----
    Implements the disturbance direction of (3).
    """
    xp = _xp(xp)
    c, s = xp.cos(theta), xp.sin(theta)
    return _column(xp, c, s, 0.0)


@fill_doc
def follower_rhs(xi, u, dv, rho: float, xp: Any = None):
    """Right-hand side of (3): ``B1(theta) u + B2(theta) d_v``.

    With ``dv = 0`` this is the nominal system (7), the dynamics (25) of Problem 1.

    Parameters
    ----------
    %(xi)s
    %(u)s
    %(dv)s
    %(rho)s
    %(xp)s

    Returns
    -------
    (3,) ndarray or casadi.SX
        ``xi_f'``.

    Notes
    -----
    Implements (3); (7) with ``dv = 0``.
    """
    xp = _xp(xp)
    th = xi[2]
    c, s = xp.cos(th), xp.sin(th)
    v, w = u[0], u[1]
    dx = (v + dv) * c - rho * w * s
    dy = (v + dv) * s + rho * w * c
    return _column(xp, dx, dy, w)


@fill_doc
def reference_rhs(xi_r, vr, wr, xp: Any = None):
    """Right-hand side of the reference unicycle (1).

    Parameters
    ----------
    xi_r : (3,) array_like or casadi.SX
        Reference pose ``xi_r = [x_r, y_r, theta_r]`` (m, m, rad).
    %(vr)s
    wr : float or casadi.SX
        Reference turn rate ``omega_r`` (rad/s); 0.04 in Sec. VI.
    %(xp)s

    Returns
    -------
    (3,) ndarray or casadi.SX
        ``xi_r' = [v_r cos theta_r, v_r sin theta_r, omega_r]``.

    Notes
    -----
    Implements (1).
    """
    xp = _xp(xp)
    th = xi_r[2]
    return _column(xp, vr * xp.cos(th), vr * xp.sin(th), wr)


def reference_pose(t, pose0, vr: float, wr: float) -> np.ndarray:
    """Closed-form solution of (1) for constant ``vr``, ``wr``.

    Parameters
    ----------
    t : float or (n,) array_like
        Times since the initial pose.
    pose0 : (3,) array_like
        ``[x_r(0), y_r(0), theta_r(0)]``.
    vr : float
        Reference forward speed ``v_r`` (m/s).
    wr : float
        Reference turn rate ``omega_r`` (rad/s); the straight-line formula is used when
        ``|wr| max(1, max|t|) < 1e-12``.

    Returns
    -------
    (3,) or (n, 3) ndarray
    """
    t_arr = np.asarray(t, dtype=float)
    x0, y0, th0 = (float(v) for v in pose0)
    th = th0 + wr * t_arr
    if abs(wr) * max(1.0, float(np.max(np.abs(t_arr))) if t_arr.size else 1.0) < 1e-12:
        x = x0 + vr * np.cos(th0) * t_arr
        y = y0 + vr * np.sin(th0) * t_arr
    else:
        # sin(th) - sin(th0) = 2 cos((th + th0)/2) sin(wr t / 2): well conditioned for small wr t.
        half = 0.5 * wr * t_arr
        sinc = np.where(
            np.abs(half) < 1e-8, 1.0 - half**2 / 6.0, np.sin(half) / np.where(half == 0, 1.0, half)
        )
        mid = th0 + half
        x = x0 + vr * t_arr * np.cos(mid) * sinc
        y = y0 + vr * t_arr * np.sin(mid) * sinc
    out = np.stack([x, y, th], axis=-1)
    return out


@fill_doc
def rotation(theta, convention: str = "body", xp: Any = None):
    """Rotation ``R(theta_f)`` used in (4), under one of the frame conventions.

    ``"printed"``: ``R = [[c, -s], [s, c]]`` as in the paper;
    ``"body"``: its transpose ``[[c, s], [-s, c]]``, the convention under which (6) holds
    (ambiguity A, see the module docstring).

    Parameters
    ----------
    %(theta)s
    convention : {"body", "printed"}, optional
        Which reading of ``R`` (one of :data:`FRAME_CONVENTIONS`); ``"body"`` by default.
    %(xp)s

    Returns
    -------
    (2, 2) ndarray or casadi.SX
        ``R(theta)``.

    Notes
    -----
    Implements the rotation of (4).
    """
    xp = _xp(xp)
    c, s = xp.cos(theta), xp.sin(theta)
    sg = 1.0 if convention == "body" else -1.0
    if xp is np:
        return np.array([[c, sg * s], [-sg * s, c]])
    return xp.vertcat(xp.horzcat(c, sg * s), xp.horzcat(-sg * s, c))


@fill_doc
def tracking_error(xi_f, xi_r, convention: str = "body", xp: Any = None):
    """Tracking error (4)-(5): ``(p_rf, theta_rf)``.

    Works row-wise on ``(n, 3)`` NumPy arrays too.

    Parameters
    ----------
    xi_f : (3,) or (n, 3) array_like, or casadi.SX
        Follower pose(s) ``[x_f, y_f, theta_f]`` (m, m, rad).
    xi_r : (3,) or (n, 3) array_like, or casadi.SX
        Reference pose(s) ``[x_r, y_r, theta_r]``, same shape as ``xi_f``.
    convention : {"body", "printed"}, optional
        Frame convention of :func:`rotation` (ambiguity A); ``"body"`` by default.
    %(xp)s

    Returns
    -------
    p_rf : (2,) or (n, 2) ndarray, or casadi.SX
        ``R(theta_f)(p_r - p_f)`` of (4) (m).
    theta_rf : float or (n,) ndarray, or casadi.SX
        ``theta_r - theta_f`` of (5) (rad), not wrapped.

    Notes
    -----
    Implements (4)-(5).
    """
    xp = _xp(xp)
    if xp is np:
        xi_f = np.asarray(xi_f, dtype=float)
        xi_r = np.asarray(xi_r, dtype=float)
        if xi_f.ndim == 2:
            th = xi_f[:, 2]
            dx = xi_r[:, 0] - xi_f[:, 0]
            dy = xi_r[:, 1] - xi_f[:, 1]
            c, s = np.cos(th), np.sin(th)
            sg = 1.0 if convention == "body" else -1.0
            p = np.stack([c * dx + sg * s * dy, -sg * s * dx + c * dy], axis=1)
            return p, xi_r[:, 2] - th
        dp = xi_r[:2] - xi_f[:2]
        return rotation(xi_f[2], convention) @ dp, xi_r[2] - xi_f[2]
    dp = xi_r[0:2] - xi_f[0:2]
    return xp.mtimes(rotation(xi_f[2], convention, xp), dp), xi_r[2] - xi_f[2]


@fill_doc
def error_rhs_eq6(
    p_rf, theta_rf, u, vr, dv, rho: float, *, disturbance_sign: float = -1.0, xp: Any = None
):
    """Right-hand side of (6), the tracking-error dynamics.

    ``disturbance_sign = -1`` gives the form consistent with (4) under the
    ``"body"`` convention (``-[d_v, 0]``); ``+1`` with the printed
    ``R(theta_f) B2(theta_f) d_v`` is available through
    :mod:`drmpc_verify.certify.conditions` for the consistency check.

    Parameters
    ----------
    p_rf : (2,) array_like or casadi.SX
        Position error ``p_rf = [x, y]`` of (4) (m).
    theta_rf : float or casadi.SX
        Heading error ``theta_rf`` of (5) (rad).
    u : (2,) array_like or casadi.SX
        Follower input ``u_f = [v_f, omega_f]`` (m/s, rad/s).
    %(vr)s
    dv : float or casadi.SX
        Disturbance ``d_v`` (m/s), Assumption 1.
    %(rho)s
    disturbance_sign : float, optional
        Sign with which ``d_v`` enters ``x'``: ``-1`` (default, consistent with (4) in the body
        frame) or ``+1``.
    %(xp)s

    Returns
    -------
    (2,) ndarray or casadi.SX
        ``p_rf' = [omega_f y - v_f + v_r cos theta_rf + sign d_v, -omega_f x - rho omega_f + v_r sin theta_rf]``.

    Notes
    -----
    Implements (6) (ambiguity A fixes the disturbance term).
    """
    xp = _xp(xp)
    x, y = p_rf[0], p_rf[1]
    v, w = u[0], u[1]
    dx = w * y - v + vr * xp.cos(theta_rf) + disturbance_sign * dv
    dy = -w * x - rho * w + vr * xp.sin(theta_rf)
    return _column(xp, dx, dy)


@fill_doc
def error_rhs_eq8(p_rf, theta_rf, u, vr, rho: float, xp: Any = None):
    """Nominal error dynamics (8): (6) with ``d_v = 0``.

    Parameters
    ----------
    %(p_rf_nominal)s
    %(theta_rf_nominal)s
    u : (2,) array_like or casadi.SX
        Nominal input ``u~_f = [v_f, omega_f]`` (m/s, rad/s).
    %(vr)s
    %(rho)s
    %(xp)s

    Returns
    -------
    p_rf_dot : (2,) ndarray or casadi.SX
        ``p~_rf'`` (m/s).

    Notes
    -----
    Implements (8), the dynamics Problem 1's cost (10) is evaluated on.
    """
    return error_rhs_eq6(p_rf, theta_rf, u, vr, 0.0, rho, xp=xp)


@fill_doc
def constraint_index(u, a: float, rho: float):
    """Constraint index ``|v|/a + |w|/b`` of (2), ``b = a / rho`` (<= 1 means ``u`` in U).

    Works on ``(2,)`` or ``(n, 2)`` arrays.

    Parameters
    ----------
    u : (2,) or (n, 2) array_like
        Input(s) ``[v, omega]`` (m/s, rad/s).
    %(a)s
    %(rho)s

    Returns
    -------
    float or (n,) ndarray
        The index, row by row.

    Notes
    -----
    Implements the input set (2).
    """
    u = np.asarray(u, dtype=float)
    b = a / rho
    return np.abs(u[..., 0]) / a + np.abs(u[..., 1]) / b


def wrap_angle(th: float) -> float:
    """Wrap to ``(-pi, pi]``."""
    w = math.remainder(th, 2 * math.pi)
    return math.pi if w == -math.pi else w
