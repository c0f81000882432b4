"""The candidate (31) at ``t_{k+1}`` and the constraints (26)-(28) evaluated on it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.arrays import readonly as _ro
from drmpc_verify.monitors.nominal import (
    TerminalRollout,
    _ref_components,
    _zoh_state,
    cost_quadrature_batch,
    rollout_terminal_batch,
    rollout_zoh_batch,
    stage_cost_exact_batch,
)

__all__ = ["Candidate", "candidate_31", "CandidateBatch", "candidates_31"]

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario


# --------------------------------------------------------------------------- candidate (31)
@dataclass(frozen=True, slots=True, kw_only=True)
class Candidate:
    """The candidate (31) at ``t_{k+1}`` and its constraint margins.

    Attributes
    ----------
    u_tail : (N-1, 2) ndarray
        ``u*(.|t_k)`` on ``[t_{k+1}, t_k + T)``.
    xi_tail : (N, 3) ndarray
        Nominal rollout of the tail from ``xi_f(t_{k+1})``.
    terminal : TerminalRollout
        (13) on ``[t_k + T, t_{k+1} + T)`` from ``xi_tail[-1]``.
    u_zoh : (N, 2) ndarray
        The candidate as a piecewise-constant sequence (the tail, then (13)
        evaluated at ``t_k + T`` and held), i.e. what a ZOH OCP can represent.
    p_norm : (N + 1,) ndarray
        ``||p(t_{k+1} + j delta | t_{k+1})||``, ``j = 0..N``.
    index_26 : float
        Largest index of the tightened set (26) over all candidate inputs.
    margin_26, margin_27, margin_28 : float
        ``1 - index_26``; ``min_j (r T / (j delta) - p_norm[j])``, ``j >= 1``;
        ``eps - p_norm[N]``.
    p_at_kT : float
        ``||p(t_k + T | t_{k+1})||`` (for (35)-(36) and (41)).
    cost : float
        Exact value of (10) for the candidate.
    """

    u_tail: np.ndarray
    xi_tail: np.ndarray
    terminal: TerminalRollout
    u_zoh: np.ndarray
    p_norm: np.ndarray
    index_26: float
    margin_26: float
    margin_27: float
    margin_28: float
    p_at_kT: float
    cost: float
    cost_tail: np.ndarray


def candidate_31(
    sc: Scenario,
    xi_next: Any,
    t_next: float,
    u_opt_prev: Any,
    *,
    varrho: float,
    eps: float,
    r: float,
    substeps: int = 32,
) -> Candidate:
    """Build the candidate (31) at ``t_{k+1}`` and evaluate Problem 1's constraints on it.

    Parameters
    ----------
    xi_next : (3,) array_like
        Actual follower state ``xi_f(t_{k+1})``.
    t_next : float
        ``t_{k+1}``.
    u_opt_prev : (N, 2) array_like
        The optimum ``u*(.|t_k)`` computed at ``t_k``.
    varrho, eps, r : float
        Constants of Problem 1 (:func:`drmpc_verify.paper.terminal.problem1_constants`).
    sc : Scenario
        The scenario (horizon, robot, reference, weights, terminal gains and readings).
    substeps : int, optional
        RK4 steps per interval of the terminal piece (13) (32 by default).

    Notes
    -----
    Implements (31) and the constraints (26)-(28); (27) is evaluated at
    ``tau = t_{k+1} + j delta``, ``j = 1..N`` (it is unbounded at ``j = 0``).
    """
    N = sc.horizon.N
    u_prev = np.asarray(u_opt_prev, dtype=float).reshape(1, N, 2)
    kw = {"varrho": varrho, "eps": eps, "r": r, "substeps": substeps}
    cb = candidates_31(sc, [xi_next], [t_next], u_prev, **kw)  # type: ignore[arg-type]
    return Candidate(
        u_tail=_ro(u_prev[0, 1:]),
        xi_tail=_ro(cb.xi_tail[0]),
        terminal=TerminalRollout.row(cb.terminal, 0),
        u_zoh=_ro(cb.u_zoh[0]),
        p_norm=_ro(cb.p_norm[0]),
        index_26=float(cb.index_26[0]),
        margin_26=float(cb.margin_26[0]),
        margin_27=float(cb.margin_27[0]),
        margin_28=float(cb.margin_28[0]),
        p_at_kT=float(cb.p_at_kT[0]),
        cost=float(cb.cost[0]),
        cost_tail=_ro(cb.cost_tail[0]),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class CandidateBatch:
    """The candidates (31) of many steps (:func:`candidates_31`), one row per step.

    Attributes
    ----------
    margin_26, margin_27, margin_28, p_at_kT, cost : (B,) ndarray
        As in :class:`Candidate`.
    p_end : (B,) ndarray
        ``||p(t_{k+1} + T | t_{k+1})||`` (``Candidate.p_norm[-1]``).
    cost_tail : (B, 2, N-1) ndarray
        ``Candidate.cost_tail`` per row.
    terminal_cost, terminal_p_end : (B,), (B, 2) ndarray
        ``Candidate.terminal.cost`` and ``Candidate.terminal.p[-1]``.
    u_zoh : (B, N, 2) ndarray
        The ZOH forms.
    cost_zoh_quadrature : (B,) ndarray
        :func:`drmpc_verify.monitors.nominal.cost_quadrature` of each ZOH form from ``xi_next``.
    index_26 : (B,) ndarray
    xi_tail : (B, N, 3) ndarray
    p_norm : (B, N + 1) ndarray
        As in :class:`Candidate`.
    terminal : dict of str -> ndarray
        :func:`drmpc_verify.monitors.nominal.rollout_terminal_batch` of the rows.
    """

    margin_26: np.ndarray
    margin_27: np.ndarray
    margin_28: np.ndarray
    p_at_kT: np.ndarray
    p_end: np.ndarray
    cost: np.ndarray
    cost_tail: np.ndarray
    terminal_cost: np.ndarray
    terminal_p_end: np.ndarray
    u_zoh: np.ndarray
    cost_zoh_quadrature: np.ndarray
    index_26: np.ndarray
    xi_tail: np.ndarray
    p_norm: np.ndarray
    terminal: dict[str, np.ndarray]


def candidates_31(
    sc: Scenario,
    xi_next: Any,
    t_next: Any,
    u_opt_prev: Any,
    *,
    varrho: float,
    eps: float,
    r: float,
    substeps: int = 32,
    quadrature: str = "simpson",
    quadrature_substeps: int = 2,
    ref_tail: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> CandidateBatch:
    """:func:`candidate_31` for many steps at once, with the OCP-quadrature cost of the ZOH form.

    Parameters
    ----------
    xi_next : (B, 3) array_like
        Actual states ``xi_f(t_{k+1})``.
    t_next : (B,) array_like
    u_opt_prev : (B, N, 2) array_like
        The optima ``u*(.|t_k)``.
    quadrature, quadrature_substeps
        The OCP's rule (:func:`drmpc_verify.monitors.nominal.cost_quadrature`).
    ref_tail : tuple of three (B, N - 1, 5) ndarray, optional
        The reference at the nodes of the tail's intervals
        (:func:`drmpc_verify.monitors.nominal.reference_at_nodes` of ``t_next``), if known.

    Notes
    -----
    Implements (31) and the constraints (26)-(28), as :func:`candidate_31`, with the same
    floating-point operations per row.
    """
    delta, N = sc.horizon.delta, sc.horizon.N
    xn = np.asarray(xi_next, dtype=float).reshape(-1, 3)
    tn = np.asarray(t_next, dtype=float).reshape(-1)
    u_tail = np.asarray(u_opt_prev, dtype=float).reshape(xn.shape[0], N, 2)[:, 1:]
    # (31): the tail of the optimum from xi_f(t_{k+1}), then (13) for one interval
    xi_tail = rollout_zoh_batch(xn, u_tail, delta, sc.robot.rho)  # (B, N, 3): t_{k+1} .. t_k + T
    term = rollout_terminal_batch(
        sc, xi_tail[:, -1], tn + (N - 1) * delta, delta, substeps=substeps
    )
    p_norm = _error_norms(sc, xi_tail, tn, term["p"][:, -1])
    # (26)-(28) on it
    u_all = np.concatenate([u_tail, term["u"]], axis=1)
    index_26 = np.max(_tightened(sc, u_all, varrho), axis=1)
    j = np.arange(1, N + 1)
    m27 = np.min(r * sc.horizon.T / (j * delta) - p_norm[:, 1:], axis=1)
    # its exact cost (10), and the OCP's quadrature of its ZOH form
    u_zoh = np.concatenate([u_tail, term["u"][:, :1]], axis=1)
    if N > 1:
        st = stage_cost_exact_batch(sc, xi_tail, u_tail, tn, ref_tail)
    else:
        st = np.zeros((xn.shape[0], 2, 0))
    pe = term["p"][:, -1]
    cost = st[:, 0].sum(axis=1) + term["cost"] + 0.5 * (pe * pe).sum(axis=1)
    Jq = _zoh_quadrature(sc, xi_tail, u_zoh, tn, quadrature, quadrature_substeps)
    return CandidateBatch(
        margin_26=1.0 - index_26,
        margin_27=m27,
        margin_28=eps - p_norm[:, -1],
        p_at_kT=p_norm[:, -2],
        p_end=p_norm[:, -1],
        cost=cost,
        cost_tail=st,
        terminal_cost=term["cost"],
        terminal_p_end=pe,
        u_zoh=u_zoh,
        cost_zoh_quadrature=Jq,
        index_26=index_26,
        xi_tail=xi_tail,
        p_norm=p_norm,
        terminal=term,
    )


def _tightened(sc: Scenario, u: np.ndarray, varrho: float) -> np.ndarray:
    """The index of the tightened input set (26) of every input."""
    from drmpc_verify.paper.terminal import tightened_index

    return tightened_index(u, sc.robot.a, sc.robot.rho, varrho, sc.reading.tightening)


def _error_norms(
    sc: Scenario, xi_tail: np.ndarray, tn: np.ndarray, p_end: np.ndarray
) -> np.ndarray:
    """``||p(t_{k+1} + j delta | t_{k+1})||``, ``j = 0..N`` (B, N + 1): the tail's errors (4)-(5)
    at its nodes, then the terminal piece's at its end ``p_end`` (B, 2)."""
    N = xi_tail.shape[1]
    rx, ry, _ = _ref_components(sc, tn[:, None] + sc.horizon.delta * np.arange(N)[None, :])
    c, sn = np.cos(xi_tail[..., 2]), np.sin(xi_tail[..., 2])
    dx, dy = rx - xi_tail[..., 0], ry - xi_tail[..., 1]
    p_tail = np.stack([c * dx + sn * dy, -sn * dx + c * dy], axis=-1)
    return np.concatenate(
        [np.linalg.norm(p_tail, axis=-1), np.linalg.norm(p_end, axis=-1)[:, None]], axis=1
    )


def _zoh_quadrature(
    sc: Scenario,
    xi_tail: np.ndarray,
    u_zoh: np.ndarray,
    tn: np.ndarray,
    quadrature: str,
    substeps: int,
) -> np.ndarray:
    """The OCP's quadrature of (10) for the ZOH forms (B,): their rollout is the tail's, then
    (13) evaluated at ``t_k + T`` and held for one interval."""
    delta, rho = sc.horizon.delta, sc.robot.rho
    last = _zoh_state(xi_tail[:, -1], u_zoh[:, -1, 0], u_zoh[:, -1, 1], delta, rho)
    xs_zoh = np.concatenate([xi_tail, last[:, None, :]], axis=1)
    return cost_quadrature_batch(sc, xs_zoh, u_zoh, tn, quadrature=quadrature, substeps=substeps)
