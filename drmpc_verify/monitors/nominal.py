"""The nominal model (7) in closed form, the exact cost (10) and the OCP's quadrature of it,
and the terminal controller (13) integrated on (7): one step at a time and batched over
steps (the monitors evaluate every step of a run at once)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify._docstrings import fill_doc
from drmpc_verify.arrays import readonly as _ro

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = [
    "rollout_zoh",
    "stage_cost_exact",
    "cost_exact",
    "cost_quadrature",
    "TerminalRollout",
    "rollout_terminal",
    "rollout_zoh_batch",
    "stage_cost_exact_batch",
    "reference_at_nodes",
    "cost_quadrature_batch",
    "rollout_terminal_batch",
]

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(5)


# --------------------------------------------------------------------------- nominal model
def _sinc(z: np.ndarray) -> np.ndarray:
    z = np.asarray(z, dtype=float)
    small = np.abs(z) < 1e-6
    zs = np.where(small, 1.0, z)
    return np.where(small, 1.0 - z * z / 6.0, np.sin(zs) / zs)


def _zoh_state(xi0: np.ndarray, v: Any, w: Any, s: Any, rho: float, dv: float = 0.0) -> np.ndarray:
    """Exact solution of (3) with constant ``(v, w)`` and constant ``dv`` after time ``s``.

    ``theta = theta0 + w s`` and, with ``m = theta0 + w s/2`` and
    ``S = sinc(w s / 2)``: ``x = x0 + s S ((v + dv) cos m - rho w sin m)``,
    ``y = y0 + s S ((v + dv) sin m + rho w cos m)``.  Broadcasts over ``s``.
    """
    s = np.asarray(s, dtype=float)
    th0 = xi0[..., 2]
    m = th0 + 0.5 * w * s
    S = s * _sinc(0.5 * w * s)
    vv = v + dv
    x = xi0[..., 0] + S * (vv * np.cos(m) - rho * w * np.sin(m))
    y = xi0[..., 1] + S * (vv * np.sin(m) + rho * w * np.cos(m))
    return np.stack([x, y, th0 + w * s], axis=-1)


@fill_doc
def rollout_zoh(xi0: Any, u_seq: Any, delta: float, rho: float) -> np.ndarray:
    """Exact rollout of the nominal model (7) under piecewise-constant inputs.

    Parameters
    ----------
    xi0 : (3,) array_like
        Initial follower state.
    %(u_seq)s
    delta : float
        Sampling period (s), the length of each interval.
    rho : float
        Half the wheel base (m) of (3).

    Returns
    -------
    (n + 1, 3) ndarray
        States at the interval boundaries.

    Notes
    -----
    Implements (7)/(25) in closed form (no integration error), see :func:`_zoh_state`.
    """
    u = np.asarray(u_seq, dtype=float).reshape(-1, 2)
    n = u.shape[0]
    out = np.empty((n + 1, 3))
    x, y, th = (float(v) for v in np.asarray(xi0, dtype=float).reshape(3))
    out[0] = (x, y, th)
    cos, sin = math.cos, math.sin
    for j, (v, w) in enumerate(u.tolist()):
        z = 0.5 * w * delta
        S = delta * ((1.0 - z * z / 6.0) if abs(z) < 1e-6 else sin(z) / z)
        m = th + z
        cm, sm = cos(m), sin(m)
        x += S * (v * cm - rho * w * sm)
        y += S * (v * sm + rho * w * cm)
        th += w * delta
        out[j + 1] = (x, y, th)
    return out


def _ref(sc: Scenario, t: Any) -> np.ndarray:
    from drmpc_verify.paper.kinematics import reference_pose

    return reference_pose(t, sc.reference.pose0, sc.reference.vr, sc.reference.wr)


def _err(xi: np.ndarray, xr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tracking error (4)-(5), body convention, row-wise: ``(p (n,2), theta_rf (n,))``."""
    xi = np.atleast_2d(xi)
    xr = np.atleast_2d(xr)
    th = xi[:, 2]
    dx, dy = xr[:, 0] - xi[:, 0], xr[:, 1] - xi[:, 1]
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1), xr[:, 2] - th


@fill_doc
def stage_cost_exact(
    sc: Scenario, xi_start: Any, u_seq: Any, t_start: float, xs: np.ndarray | None = None
) -> np.ndarray:
    """Exact integral of the stage cost of (10) on each interval of a ZOH input sequence.

    Returns ``(n,)``: ``int ||p||_Q^2 + ||u_rf||_P^2`` over each interval, with
    ``u_rf = [-v + vr cos theta_rf, -rho w + vr sin theta_rf]`` (8); and, as a
    second array, the ``||p||_Q^2`` part alone.  Gauss-Legendre with 5 nodes per
    interval on the closed-form trajectory (relative error ~1e-12 for the
    paper's time scales).  ``xs`` (the rollout of ``u_seq``) may be passed to
    avoid recomputing it.

    Parameters
    ----------
    %(sc_cost)s
    xi_start : (3,) array_like
        Nominal follower state ``xi~_f`` at ``t_start``.
    u_seq : (n, 2) array_like
        Inputs ``u~_f = [v, omega]`` held over consecutive intervals of length ``delta``.
    t_start : float
        Time of ``xi_start`` (s); the reference (1) is taken from there.
    xs : (n + 1, 3) ndarray, optional
        The rollout :func:`rollout_zoh` of ``u_seq`` from ``xi_start``, if already computed.

    Returns
    -------
    (2, n) ndarray
        Per interval: row 0 the integral of the stage cost of (10), row 1 its ``||p||_Q^2``
        part.

    Notes
    -----
    Implements the running cost of (10) on the nominal error (8).
    """
    u = np.asarray(u_seq, dtype=float).reshape(-1, 2)
    if xs is None:
        xs = rollout_zoh(xi_start, u, sc.horizon.delta, sc.robot.rho)
    return stage_cost_exact_batch(sc, xs[None], u[None], [t_start])[0]


@fill_doc
def cost_exact(sc: Scenario, xi_start: Any, u_seq: Any, t_start: float) -> float:
    """Exact value of (10) for a ZOH input sequence from ``xi_start`` at ``t_start``.

    Parameters
    ----------
    %(sc_cost)s
    %(xi_start)s
    u_seq : (n, 2) array_like
        Inputs held over consecutive intervals of length ``delta`` (``n = N`` for Problem 1).
    %(t_start)s

    Returns
    -------
    float
        ``int ||p~||_Q^2 + ||u~_rf||_P^2 + 1/2 ||p~(t_start + n delta)||^2``.

    Notes
    -----
    Implements (10) exactly (closed-form flow of (7), Gauss-Legendre running cost).
    """
    u = np.asarray(u_seq, dtype=float).reshape(-1, 2)
    st = stage_cost_exact(sc, xi_start, u, t_start)
    xs = rollout_zoh(xi_start, u, sc.horizon.delta, sc.robot.rho)
    pT, _ = _err(xs[-1], _ref(sc, t_start + sc.horizon.delta * u.shape[0]))
    return float(st[0].sum() + 0.5 * float(pT[0] @ pT[0]))


@fill_doc
def cost_quadrature(
    sc: Scenario,
    xi_start: Any,
    u_seq: Any,
    t_start: float,
    *,
    quadrature: str = "simpson",
    substeps: int = 2,
) -> float:
    """Value of (10) as the OCP computes it: composite quadrature of the running cost.

    Replicates the transcription documented in :mod:`drmpc_verify.mpc.transcription`
    (exact flow of (7), composite Simpson or trapezoid rule on ``substeps`` equal
    sub-intervals of each piece, terminal weight ``1/2 ||p(t + T)||^2``), so that the
    cost of an input sequence that the OCP did not evaluate (the ZOH form of the
    candidate (31)) can be compared with its ``V = J*``.

    Parameters
    ----------
    %(sc_cost)s
    %(xi_start)s
    %(u_seq)s
    %(t_start)s
    quadrature : {"simpson", "trapezoid"}, optional
        The OCP's rule (``"simpson"`` by default).
    substeps : int, optional
        Sub-intervals per piece (2 by default), as the OCP's.

    Returns
    -------
    float
        The value of (10) under the OCP's transcription.
    """
    u = np.asarray(u_seq, dtype=float).reshape(-1, 2)
    xs = rollout_zoh(xi_start, u, sc.horizon.delta, sc.robot.rho)
    J = cost_quadrature_batch(
        sc, xs[None], u[None], [t_start], quadrature=quadrature, substeps=substeps
    )
    return float(J[0])


@dataclass(frozen=True, slots=True, kw_only=True)
class TerminalRollout:
    """The terminal controller (13) applied for one interval on the nominal model (7).

    ``xi`` (m+1, 3) states on the RK4 grid ``t``; ``u`` (m+1, 2) the inputs of (13)
    there; ``p`` (m+1, 2) the tracking errors; ``cost`` the integral of the
    stage cost of (10) over the interval (Simpson on the RK4 grid).
    """

    t: np.ndarray
    xi: np.ndarray
    u: np.ndarray
    p: np.ndarray
    cost: float
    cost_q: float

    @classmethod
    def row(cls, batch: dict[str, np.ndarray], i: int) -> TerminalRollout:
        """Row ``i`` of :func:`rollout_terminal_batch`'s arrays."""
        return cls(
            t=_ro(batch["t"][i]),
            xi=_ro(batch["xi"][i]),
            u=_ro(batch["u"][i]),
            p=_ro(batch["p"][i]),
            cost=float(batch["cost"][i]),
            cost_q=float(batch["cost_q"][i]),
        )


@fill_doc
def rollout_terminal(
    sc: Scenario,
    xi_start: Any,
    t_start: float,
    duration: float | None = None,
    *,
    substeps: int = 32,
) -> TerminalRollout:
    """Integrate the nominal model (7) under the terminal controller (13) from ``xi_start``.

    Parameters
    ----------
    %(sc_cost)s
    xi_start : (3,) array_like
        Nominal follower state at ``t_start``.
    t_start : float
        Start time (s), the reference (1) is taken from there.
    duration : float, optional
        Integrated time (s); default one sampling period ``delta`` (the terminal piece of (31)).
    substeps : int, optional
        RK4 steps over ``duration`` (32 by default; raised to an even number >= 2 for
        Simpson's rule on the RK4 grid).

    Returns
    -------
    TerminalRollout
        States, inputs of (13), errors and the stage cost over the interval.

    Notes
    -----
    Implements (13) in closed loop with (7): ``v = k1 x + vr cos theta``,
    ``w = (k2 y + vr sin theta)/rho`` evaluated continuously (classical RK4,
    ``substeps`` steps per interval).
    """
    d = rollout_terminal_batch(sc, [xi_start], [t_start], duration, substeps=substeps)
    return TerminalRollout.row(d, 0)


# --------------------------------------------------------------------------- batched over steps
# The batched functions below evaluate the functions above for many steps at once with the
# same floating-point operations in the same order (NumPy's sin/cos are the C library's, as
# ``math``'s), so that the monitors of a whole run agree with the step-by-step evaluation to
# round-off (tests/monitors/test_monitors_vectorized.py compares them on stored runs).
_CHUNK = 48  # steps per block: keeps the (steps, N, nodes) temporaries in cache


def rollout_zoh_batch(xi0: Any, u_seq: Any, delta: float, rho: float) -> np.ndarray:
    """:func:`rollout_zoh` for many initial states and input sequences at once.

    Parameters
    ----------
    xi0 : (B, 3) array_like
    u_seq : (B, n, 2) array_like

    Returns
    -------
    (B, n + 1, 3) ndarray

    Notes
    -----
    Implements (7)/(25) in closed form, as :func:`rollout_zoh`.
    """
    x0 = np.asarray(xi0, dtype=float).reshape(-1, 3)
    u = np.asarray(u_seq, dtype=float)
    if u.ndim != 3:
        u = u.reshape(x0.shape[0], -1, 2)
    B, n = u.shape[:2]
    out = np.empty((B, n + 1, 3))
    out[:, 0] = x0
    if n == 0:
        return out
    # the recursion th_{j+1} = th_j + w_j delta (then x, y likewise) as cumulative sums:
    # np.cumsum adds in sequence, so the values are those of the step-by-step loop
    v, w = u[:, :, 0], u[:, :, 1]
    out[:, 1:, 2] = w * delta
    th = np.cumsum(out[:, :, 2], axis=1)  # th_0 .. th_n
    z = 0.5 * w * delta
    small = np.abs(z) < 1e-6
    S = delta * np.where(small, 1.0 - z * z / 6.0, np.sin(z) / np.where(small, 1.0, z))
    m = th[:, :-1] + z
    cm, sm = np.cos(m), np.sin(m)
    rw = rho * w
    out[:, 1:, 0] = S * (v * cm - rw * sm)
    out[:, 1:, 1] = S * (v * sm + rw * cm)
    np.cumsum(out[:, :, 0], axis=1, out=out[:, :, 0])
    np.cumsum(out[:, :, 1], axis=1, out=out[:, :, 1])
    out[:, :, 2] = th
    return out


def _ref_components(sc: Scenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x_r, y_r, theta_r`` at times ``t`` (any shape), as
    :func:`drmpc_verify.paper.kinematics.reference_pose` computes them.

    The same floating-point operations as ``reference_pose``, on fewer temporaries: the
    series branch of the sinc is evaluated only where ``|w_r t / 2| < 1e-8``.
    """
    x0, y0, th0 = (float(v) for v in sc.reference.pose0)
    vr, wr = sc.reference.vr, sc.reference.wr
    t = np.asarray(t, dtype=float)
    th = th0 + wr * t
    # |w_r| max(1, max|t|) < 1e-12: max|t| is needed only when |w_r| < 1e-12
    straight = False
    if abs(wr) < 1e-12:
        tmax = max(float(t.max()), -float(t.min())) if t.size else 1.0
        straight = abs(wr) * max(1.0, tmax) < 1e-12
    if straight:
        return x0 + vr * np.cos(th0) * t, y0 + vr * np.sin(th0) * t, th
    half = 0.5 * wr * t
    sinc = np.sin(half)
    small = np.abs(half) < 1e-8
    if small.any():
        sinc /= np.where(half == 0, 1.0, half)
        sinc[small] = 1.0 - half[small] ** 2 / 6.0
    else:
        sinc /= half
    mid = half
    mid += th0
    vt = vr * t
    xr = vt * np.cos(mid)
    xr *= sinc
    xr += x0
    vt *= np.sin(mid)
    vt *= sinc
    vt += y0
    return xr, vt, th


def _sinc_fast(z: np.ndarray) -> np.ndarray:
    """:func:`_sinc` (the same values) with the series branch only where ``|z| < 1e-6``."""
    out = np.sin(z)
    small = np.abs(z) < 1e-6
    if small.any():
        out /= np.where(small, 1.0, z)
        zs = z[small]
        out[small] = 1.0 - zs * zs / 6.0
    else:
        out /= z
    return out


def _node_times(t_start: np.ndarray, n: int, delta: float, s: np.ndarray) -> np.ndarray:
    """``t_start + j delta + s`` (B, n, len(s)): the times of the nodes ``s`` of every interval."""
    return t_start[:, None, None] + delta * np.arange(n)[None, :, None] + s


def reference_at_nodes(
    sc: Scenario, t_start: Any, n: int, s: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference pose ``x_r, y_r, theta_r`` at the Gauss-Legendre nodes of
    :func:`stage_cost_exact_batch` (or the offsets ``s``) of ``n`` intervals from each
    ``t_start`` (B,): three (B, n, len(s)) arrays, for ``ref=`` of that function.

    Notes
    -----
    The reference of (1)-(2) in closed form, as :func:`_ref_components`; a rollout whose nodes
    fall at the same times (the candidate's tail at ``t_{k+1}`` and the optimum at
    ``t_{k+1}``) can reuse the values instead of evaluating them again.
    """
    delta = sc.horizon.delta
    if s is None:
        s = 0.5 * delta * (_GL_NODES + 1.0)
    t0 = np.asarray(t_start, dtype=float).reshape(-1)
    B = t0.shape[0]
    out = tuple(np.empty((B, n, len(s))) for _ in range(3))
    for a in range(0, B, _CHUNK):
        sl = slice(a, a + _CHUNK)
        for o, r in zip(out, _ref_components(sc, _node_times(t0[sl], n, delta, s)), strict=True):
            o[sl] = r
    return out  # type: ignore[return-value]


def _node_costs(
    sc: Scenario,
    xs: np.ndarray,
    u: np.ndarray,
    t_start: np.ndarray,
    s: np.ndarray,
    ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``||p||_Q^2`` and ``||u_rf||_P^2`` of (10) at offsets ``s`` inside every interval.

    ``xs`` (B, >= n, 3) interval start states, ``u`` (B, n, 2), ``t_start`` (B,); returns two
    (B, n, len(s)) arrays.  ``ref``: the reference at the nodes (:func:`reference_at_nodes`),
    if already computed.
    """
    delta, rho, vr = sc.horizon.delta, sc.robot.rho, sc.reference.vr
    Q = np.asarray(sc.weights.Q, dtype=float)
    P = np.asarray(sc.weights.P, dtype=float)
    n = u.shape[1]
    v, w = u[:, :, 0:1], u[:, :, 1:2]
    x0, y0, th0 = xs[:, :n, 0:1], xs[:, :n, 1:2], xs[:, :n, 2:3]
    # _zoh_state, in place (the same operations: a + b == b + a, -(a b) == (-a) b)
    z = 0.5 * w * s
    S = _sinc_fast(z)
    S *= s
    m = z
    m += th0
    cm, sm = np.cos(m), np.sin(m)
    rw = rho * w
    x = v * cm
    x -= rw * sm
    x *= S
    x += x0
    y = v * sm
    y += rw * cm
    y *= S
    y += y0
    th = w * s
    th += th0
    # _err against the reference at t_start + j delta + s
    if ref is None:
        rx, ry, rth = _ref_components(sc, _node_times(t_start, n, delta, s))
    else:
        rx, ry, rth = ref  # read only: the differences below are new arrays
    c, sn = np.cos(th), np.sin(th)
    dx = rx - x
    dy = ry - y
    px = c * dx
    px += sn * dy
    py = c * dy
    py -= sn * dx
    thr = rth - th  # theta_rf
    e1 = vr * np.cos(thr)
    e1 -= v
    e2 = vr * np.sin(thr)
    e2 -= rw
    px *= px
    px *= Q[0]
    py *= py
    py *= Q[1]
    px += py
    e1 *= e1
    e1 *= P[0]
    e2 *= e2
    e2 *= P[1]
    e1 += e2
    return px, e1


def _wsum(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``(a * w).sum(axis=-1)`` for a short last axis, summed in sequence
    (``((x_0 + x_1) + x_2) + ...``, the order NumPy's reduction takes for these shapes: the
    same values on the stored runs), without the (..., len(w)) temporary."""
    rest = a[..., 0] * w[0]
    for i in range(1, w.size):
        rest += a[..., i] * w[i]
    return rest


def stage_cost_exact_batch(
    sc: Scenario,
    xs: Any,
    u_seq: Any,
    t_start: Any,
    ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """:func:`stage_cost_exact` for many rollouts at once.

    Parameters
    ----------
    xs : (B, n + 1, 3) array_like
        Rollouts of ``u_seq`` (:func:`rollout_zoh_batch`).
    u_seq : (B, n, 2) array_like
    t_start : (B,) array_like
    ref : tuple of three (B, n, 5) ndarray, optional
        The reference at the nodes (:func:`reference_at_nodes` of ``t_start``), if known.

    Returns
    -------
    (B, 2, n) ndarray
        Per interval: the integral of the stage cost of (10), and of its ``||p||_Q^2`` part.
    """
    delta = sc.horizon.delta
    xs = np.asarray(xs, dtype=float)
    u = np.asarray(u_seq, dtype=float)
    t0 = np.asarray(t_start, dtype=float).reshape(-1)
    s = 0.5 * delta * (_GL_NODES + 1.0)
    wq = 0.5 * delta * _GL_WEIGHTS
    B, n = u.shape[:2]
    out = np.empty((B, 2, n))
    for a in range(0, B, _CHUNK):
        sl = slice(a, a + _CHUNK)
        r = None if ref is None else tuple(a_[sl] for a_ in ref)
        lq, lp = _node_costs(sc, xs[sl], u[sl], t0[sl], s, r)  # type: ignore[arg-type]
        lp += lq
        out[sl, 0] = _wsum(lp, wq)
        out[sl, 1] = _wsum(lq, wq)
    return out


def _ocp_weights(quadrature: str, M: int, h: float) -> np.ndarray:
    """Weights of the OCP's composite rule on ``M`` sub-intervals of length ``h``
    (:mod:`drmpc_verify.mpc.transcription`): trapezoid, or Simpson (``M`` even)."""
    if quadrature == "trapezoid":
        return np.array([h / 2] + [h] * (M - 1) + [h / 2])
    return np.array([h / 3 * (1 if i in (0, M) else (4 if i % 2 else 2)) for i in range(M + 1)])


def cost_quadrature_batch(
    sc: Scenario,
    xs: Any,
    u_seq: Any,
    t_start: Any,
    *,
    quadrature: str = "simpson",
    substeps: int = 2,
) -> np.ndarray:
    """:func:`cost_quadrature` for many input sequences at once, from their rollouts.

    ``xs`` (B, n + 1, 3) the rollouts of ``u_seq`` (B, n, 2) from ``t_start`` (B,); returns (B,).
    """
    delta = sc.horizon.delta
    xs = np.asarray(xs, dtype=float)
    u = np.asarray(u_seq, dtype=float)
    t0 = np.asarray(t_start, dtype=float).reshape(-1)
    B, n = u.shape[:2]
    M = int(substeps)
    h = delta / M
    w = _ocp_weights(quadrature, M, h)
    s_ = h * np.arange(M + 1)
    out = np.empty(B)
    for a in range(0, B, _CHUNK):
        sl = slice(a, a + _CHUNK)
        lq, lp = _node_costs(sc, xs[sl], u[sl], t0[sl], s_)
        out[sl] = ((lq + lp) * w).reshape(lq.shape[0], -1).sum(axis=1)
    rx, ry, _ = _ref_components(sc, t0 + delta * n)
    xe = xs[:, -1]
    c, sn = np.cos(xe[:, 2]), np.sin(xe[:, 2])
    dx, dy = rx - xe[:, 0], ry - xe[:, 1]
    px, py = c * dx + sn * dy, -sn * dx + c * dy
    return out + 0.5 * (px * px + py * py)


def rollout_terminal_batch(
    sc: Scenario,
    xi_start: Any,
    t_start: Any,
    duration: float | None = None,
    *,
    substeps: int = 32,
) -> dict[str, np.ndarray]:
    """:func:`rollout_terminal` from many states and times at once.

    Returns a dict with the fields of :class:`TerminalRollout` stacked over the rows:
    ``t`` (B, m+1), ``xi`` (B, m+1, 3), ``u`` and ``p`` (B, m+1, 2), ``cost`` and ``cost_q`` (B,).

    Notes
    -----
    Implements (13) in closed loop with (7) (classical RK4, ``substeps`` steps rounded up to
    an even number, Simpson's rule for the cost on the RK4 grid).
    """
    law = _TerminalLaw(sc)
    T = sc.horizon.delta if duration is None else float(duration)
    m = max(2, int(substeps))
    if m % 2:
        m += 1
    h = T / m
    X0 = np.asarray(xi_start, dtype=float).reshape(-1, 3)
    ts = np.asarray(t_start, dtype=float).reshape(-1)[:, None] + h * np.arange(m + 1)[None, :]
    # the reference at the RK4 nodes, each evaluated once (the stage at t + h/2 twice before)
    r_nodes = law.ref(ts)
    xs = _rk4_terminal(law, X0, h, r_nodes, law.ref(ts[:, :-1] + 0.5 * h), law.ref(ts[:, :-1] + h))
    v, w, px, py, th = law.ctrl(xs[..., 0], xs[..., 1], xs[..., 2], r_nodes)
    Q, P = sc.weights.Q, sc.weights.P
    e1, e2 = -v + law.vr * np.cos(th), -law.rho * w + law.vr * np.sin(th)
    lq = Q[0] * px * px + Q[1] * py * py
    lt = lq + P[0] * e1 * e1 + P[1] * e2 * e2
    wsimp = np.ones(m + 1)
    wsimp[1:-1:2] = 4.0
    wsimp[2:-1:2] = 2.0
    wsimp *= h / 3.0
    return {
        "t": ts,
        "xi": xs,
        "u": np.stack([v, w], axis=-1),
        "p": np.stack([px, py], axis=-1),
        "cost": lt @ wsimp,
        "cost_q": lq @ wsimp,
    }


Ref3 = tuple[Any, Any, Any]


class _TerminalLaw:
    """The terminal controller (13) on the nominal model (7) for one scenario, on arrays."""

    def __init__(self, sc: Scenario) -> None:
        self.k1, self.k2 = sc.terminal.k1, sc.terminal.k2
        self.vr, self.wr = sc.reference.vr, sc.reference.wr
        self.rho = sc.robot.rho
        self.pose0 = tuple(float(v) for v in sc.reference.pose0)

    def ref(self, t: Any) -> Ref3:
        """The reference pose (1) in closed form at the times ``t``."""
        xr0, yr0, thr0 = self.pose0
        vr, wr = self.vr, self.wr
        z = 0.5 * wr * t
        small = np.abs(z) < 1e-8
        S = t * np.where(small, 1.0 - z * z / 6.0, np.sin(z) / np.where(small, 1.0, z))
        mm = thr0 + z
        return xr0 + vr * S * np.cos(mm), yr0 + vr * S * np.sin(mm), thr0 + wr * t

    def ctrl(self, x: Any, y: Any, th_f: Any, r: Ref3, cs: Any = None) -> tuple[Any, ...]:
        """``(v, w, p_x, p_y, theta_rf)``: (13) at the follower pose against the reference
        ``r``; ``cs`` the cosine and sine of ``th_f`` when known."""
        xr, yr, thr = r
        c, s = (np.cos(th_f), np.sin(th_f)) if cs is None else cs
        dx, dy = xr - x, yr - y
        px, py = c * dx + s * dy, -s * dx + c * dy
        th = thr - th_f
        v = self.k1 * px + self.vr * np.cos(th)
        w = (self.k2 * py + self.vr * np.sin(th)) / self.rho
        return v, w, px, py, th

    def f(self, x: Any, y: Any, th_f: Any, r: Ref3) -> tuple[Any, Any, Any]:
        """The right-hand side of (7) under (13)."""
        c, s = np.cos(th_f), np.sin(th_f)  # once for the control law and the kinematics
        v, w, _, _, _ = self.ctrl(x, y, th_f, r, (c, s))
        rho = self.rho
        return v * c - rho * w * s, v * s + rho * w * c, w


def _rk4_terminal(
    law: _TerminalLaw, X0: np.ndarray, h: float, r_nodes: Ref3, r_mid: Ref3, r_end: Ref3
) -> np.ndarray:
    """Classical RK4 of (7) under (13) from every row of ``X0`` (B, 3), with the reference at
    the grid nodes, the midpoints and the ends of the steps; returns (B, m+1, 3)."""
    m = r_mid[0].shape[1]
    xs = np.empty((X0.shape[0], m + 1, 3))
    xs[:, 0] = X0
    X = [X0[:, 0], X0[:, 1], X0[:, 2]]
    f = law.f
    for i in range(m):
        rm = tuple(a[:, i] for a in r_mid)
        a1 = f(X[0], X[1], X[2], tuple(a[:, i] for a in r_nodes))
        a2 = f(X[0] + 0.5 * h * a1[0], X[1] + 0.5 * h * a1[1], X[2] + 0.5 * h * a1[2], rm)
        a3 = f(X[0] + 0.5 * h * a2[0], X[1] + 0.5 * h * a2[1], X[2] + 0.5 * h * a2[2], rm)
        a4 = f(X[0] + h * a3[0], X[1] + h * a3[1], X[2] + h * a3[2], tuple(a[:, i] for a in r_end))
        X = [X[q] + h / 6.0 * (a1[q] + 2 * a2[q] + 2 * a3[q] + a4[q]) for q in range(3)]
        for q in range(3):
            xs[:, i + 1, q] = X[q]
    return xs
