"""Everything the monitors read, computed once for a whole run: :class:`MonitorContext`.

:func:`build_context` evaluates, for all steps at once (NumPy over the steps, see
:mod:`drmpc_verify.monitors.nominal`), the exact cost (10) of every recorded optimum and its
quadrature error, the candidates (31) at every ``t_{k+1}`` with the constraints (26)-(28) on
them, the one-step deviations of Lemma 3, the value-function differences of (43)-(49), the
input indices of Remark 2 and (26), and the held-compensation mismatch under (30).  The
monitor definitions (:mod:`drmpc_verify.monitors.definitions`) only combine these arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.monitors.bounds import _q2, bound_49
from drmpc_verify.monitors.candidate import candidates_31
from drmpc_verify.monitors.nominal import (
    _ref_components,
    reference_at_nodes,
    rollout_zoh_batch,
    stage_cost_exact_batch,
)
from drmpc_verify.monitors.records import MonitorTrace
from drmpc_verify.monitors.rundata import RunData, _get

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = ["MonitorContext", "Tolerances", "build_context"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Tolerances:
    """Tolerances of the monitors (see :func:`drmpc_verify.monitors.monitor`)."""

    value_atol: float = 1e-9
    value_rtol: float = 1e-6
    state_atol: float = 1e-9
    input_atol: float = 1e-7
    edv_atol: float = 1e-9
    edv_rtol: float = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorContext:
    """A run, its scenario and constants, and the per-step quantities of the monitors.

    Attributes
    ----------
    sc : Scenario
    run : RunData
    K : int
        Steps of the run.
    t, tn : (K,) ndarray
        ``t_k`` and ``t_{k+1}``.
    ok : (K,) bool ndarray
        Steps with a solver success and a finite optimum (the others get ``NaN``).
    varrho, eps, r, q2 : float
        Constants of Problem 1 and ``q^2`` of (44)-(49) in the chosen ``q_reading``.
    tol : Tolerances
    q : dict of str -> (K,) ndarray
        The quantities (names as in the module docstring of :mod:`drmpc_verify.monitors.core`
        and ``MonitorReport.series``): ``V_exact``, ``quad_err``, ``stage_q0``,
        ``p_end_opt``, ``gap34``, ``c26``, ``c27``, ``c28``, ``p_kT``, ``p_end_c``,
        ``J_cand``, ``J_zoh_q``, ``dv1``, ``dv2``, ``I_e``, ``I_zoh``, ``Vn``, ``dV``,
        ``zoh_gap``, ``tol49``, ``rhs49``, ``rhs49_zoh``, ``idx_applied``, ``idx26`` and, with
        an OCP, ``ocp_J``, ``ocp_26``, ``ocp_27``, ``ocp_28``.
    has_ocp : bool
        Whether the OCP's own evaluation of the candidates is in ``q``.
    """

    sc: Scenario
    run: RunData
    K: int
    t: np.ndarray
    tn: np.ndarray
    ok: np.ndarray
    varrho: float
    eps: float
    r: float
    q2: float
    q_reading: str
    substeps: int
    tol: Tolerances
    q: dict[str, np.ndarray] = field(default_factory=dict)
    has_ocp: bool = False

    def trace(
        self,
        name: str,
        *,
        reference: str,
        kind: str,
        statement: str,
        at: str | np.ndarray,
        lhs: Any,
        rhs: Any,
        tol: Any = 0.0,
        strict: bool = False,
        note: str = "",
    ) -> MonitorTrace:
        """A :class:`MonitorTrace` evaluated at ``t_k`` (``at="now"``), ``t_{k+1}``
        (``at="next"``) or at the given times."""
        if isinstance(at, str):
            t = {"now": self.t, "next": self.tn}[at]
        else:
            t = at
        return MonitorTrace.build(
            name=name,
            reference=reference,
            kind=kind,
            statement=statement,
            t=t,
            lhs=lhs,
            rhs=rhs,
            tol=tol,
            strict=strict,
            note=note,
        )


def build_context(
    sc: Scenario,
    run: RunData,
    *,
    varrho: float | None,
    eps: float | None,
    q_reading: str,
    tol: Tolerances,
    substeps: int,
    quad_opts: Mapping[str, Any],
    ocp: Any = None,
    signal: Any = None,
) -> MonitorContext:
    """Compute every quantity of the monitors over the whole run (see the module docstring).

    ``varrho`` and ``eps`` default to the run's (:func:`drmpc_verify.certify.constants.problem1_constants`
    gives ``r``); ``q_reading`` is the reading of ``q`` in (44)-(49).
    """
    from drmpc_verify.certify.constants import problem1_constants

    pc = problem1_constants(
        sc, varrho=run.varrho if varrho is None else varrho, eps=run.eps if eps is None else eps
    )
    q2 = _q2(sc.weights.Q, q_reading)
    delta, N = sc.horizon.delta, sc.horizon.N
    K = int(run.u_opt.shape[0])
    t = np.asarray(run.t[:K], dtype=float)
    tn = t + delta
    u_opt = np.asarray(run.u_opt, dtype=float).reshape(K, N, 2)
    ok = np.asarray(run.success[:K], dtype=bool) & np.isfinite(u_opt).all(axis=(1, 2))
    idx = np.flatnonzero(ok)
    steps = _Steps(K=K, idx=idx, t=t, tn=tn, U=u_opt[idx])
    q: dict[str, np.ndarray] = {}
    opt = _optimum_costs(sc, run, steps, q)
    cb = candidates_31(
        sc,
        run.xi[idx + 1],
        tn[idx],
        steps.U,
        varrho=pc.varrho,
        eps=pc.eps,
        r=pc.r,
        substeps=substeps,
        quadrature=str(quad_opts.get("quadrature", "simpson")),
        quadrature_substeps=int(quad_opts.get("substeps", 2)),
        ref_tail=_tail_reference(sc, opt.ref, t, tn, idx) if N > 1 else None,
    )
    _candidate_quantities(q, cb, opt, steps)
    if ocp is not None:
        _ocp_quantities(q, ocp, run, tn, idx, cb.u_zoh, np.full(K, np.nan))
    # the mismatch the plant actually sees under (30): d_v(tau) - c_k with the held
    # compensation c_k = v*(t_k) - v_applied(t_k) (dhat_v(t_k) for drmpc, 0 without (30))
    held = u_opt[:, 0, 0] - np.asarray(run.u_applied, dtype=float)[:K].reshape(K, 2)[:, 0]
    q["I_zoh"] = zoh_mismatch(sc, t, held, delta, signal)
    # Lemma 3: one-step deviation of the state from the prediction
    d = run.xi[idx + 1] - opt.xs[:, 1]
    d[:, 2] = [math.remainder(x, 2 * math.pi) for x in d[:, 2].tolist()]
    q["gap34"] = steps.scatter(np.linalg.norm(d, axis=1))
    q["I_e"] = np.asarray(run.I_e[:K], dtype=float)
    _value_quantities(q, sc, np.asarray(run.V[:K], dtype=float), tol, pc.eps, pc.r, q2)
    _input_quantities(q, sc, run, u_opt, ok, pc.varrho)
    return MonitorContext(
        sc=sc,
        run=run,
        K=K,
        t=t,
        tn=tn,
        ok=ok,
        varrho=pc.varrho,
        eps=pc.eps,
        r=pc.r,
        q2=q2,
        q_reading=q_reading,
        substeps=substeps,
        tol=tol,
        q=q,
        has_ocp=ocp is not None,
    )


@dataclass(frozen=True, slots=True)
class _Steps:
    """The steps of a run: ``t_k``, ``t_{k+1}``, the solved ones ``idx`` and their optima ``U``."""

    K: int
    idx: np.ndarray
    t: np.ndarray
    tn: np.ndarray
    U: np.ndarray

    def scatter(self, vals: np.ndarray) -> np.ndarray:
        """(K,) with ``vals`` at the solved steps, NaN at the others."""
        out = np.full(self.K, np.nan)
        out[self.idx] = vals
        return out


@dataclass(frozen=True, slots=True)
class _Optimum:
    """The recorded optima's rollouts (7), the reference at their nodes, stage costs (10) and
    terminal errors."""

    xs: np.ndarray
    ref: tuple[np.ndarray, np.ndarray, np.ndarray]
    stage: np.ndarray
    p_end: np.ndarray


def _optimum_costs(sc: Scenario, run: RunData, steps: _Steps, q: dict[str, np.ndarray]) -> _Optimum:
    """The exact cost (10) of every recorded optimum, its quadrature error and its ``||p_T||``."""
    T, delta, N = sc.horizon.T, sc.horizon.delta, sc.horizon.N
    idx, K = steps.idx, steps.K
    xs = rollout_zoh_batch(run.xi[idx], steps.U, delta, sc.robot.rho)
    ref_opt = reference_at_nodes(sc, steps.t[idx], N)
    st_opt = stage_cost_exact_batch(sc, xs, steps.U, steps.t[idx], ref_opt)
    rx, ry, _ = _ref_components(sc, steps.t[idx] + T)
    xe = xs[:, -1]
    c, s = np.cos(xe[:, 2]), np.sin(xe[:, 2])
    dx, dy = rx - xe[:, 0], ry - xe[:, 1]
    pTx, pTy = c * dx + s * dy, -s * dx + c * dy
    q["V_exact"] = steps.scatter(st_opt[:, 0].sum(axis=1) + 0.5 * (pTx * pTx + pTy * pTy))
    q["stage_q0"] = steps.scatter(st_opt[:, 1, 0])
    p_end_opt = np.sqrt(pTx * pTx + pTy * pTy)
    q["p_end_opt"] = steps.scatter(p_end_opt)
    q["quad_err"] = np.abs(run.V[:K] - q["V_exact"])
    return _Optimum(xs=xs, ref=ref_opt, stage=st_opt, p_end=p_end_opt)


def _candidate_quantities(q: dict[str, np.ndarray], cb: Any, opt: _Optimum, steps: _Steps) -> None:
    """The candidates' (31) margins (26)-(28), errors and costs, and ``Delta V_1``, ``Delta V_2``
    of (43)."""
    sc_ = steps.scatter
    for key, val in (
        ("c26", cb.margin_26),
        ("c27", cb.margin_27),
        ("c28", cb.margin_28),
        ("p_kT", cb.p_at_kT),
        ("p_end_c", cb.p_end),
        ("J_cand", cb.cost),
        ("J_zoh_q", cb.cost_zoh_quadrature),
    ):
        q[key] = sc_(val)
    # Delta V_1 and Delta V_2 of (43), exactly.  Delta V_1 as printed integrates the
    # ||.||_Q^2 part only; the input part of the tail adds the (tiny) difference of
    # ||u_rf||_P^2 through theta_rf, so that Delta V_1 + Delta V_2 + Delta V_3 is
    # J(candidate) - V(t_k) exactly.
    if opt.stage.shape[2] > 1:
        q["dv1"] = sc_(cb.cost_tail[:, 0].sum(axis=1) - opt.stage[:, 0, 1:].sum(axis=1))
    else:
        q["dv1"] = sc_(np.zeros(steps.idx.size))
    pk = cb.terminal_p_end
    q["dv2"] = sc_(cb.terminal_cost + 0.5 * (pk * pk).sum(axis=1) - 0.5 * opt.p_end**2)


def _value_quantities(
    q: dict[str, np.ndarray],
    sc: Scenario,
    V: np.ndarray,
    tol: Tolerances,
    eps: float,
    r: float,
    q2: float,
) -> None:
    """``V(t_{k+1})``, ``Delta V``, the tolerance and the right-hand sides of (49)."""
    q["Vn"] = np.append(V[1:], np.nan) if V.size else np.zeros(0)  # V(t_{k+1})
    q["dV"] = q["Vn"] - V
    # (49) is derived for the continuous-time candidate (31); the OCP optimises over
    # piecewise-constant inputs with a quadrature of (10).  Its best guarantee is
    # V(t_{k+1}) <= J_OCP(ZOH form of (31)), which exceeds J((31)) by the discretisation gap.
    q["zoh_gap"] = np.fmax(q["J_zoh_q"] - q["J_cand"], 0.0)
    q["tol49"] = q["zoh_gap"] + q["quad_err"] + tol.value_atol + tol.value_rtol * np.abs(V)
    h = sc.horizon
    kw = {"a": sc.robot.a, "T": h.T, "delta": h.delta, "eps": eps, "r": r, "q2": q2}
    q["rhs49"] = bound_49(q["I_e"], q["stage_q0"], **kw)
    q["rhs49_zoh"] = bound_49(q["I_zoh"], q["stage_q0"], **kw)


def _input_quantities(
    q: dict[str, np.ndarray],
    sc: Scenario,
    run: RunData,
    u_opt: np.ndarray,
    ok: np.ndarray,
    varrho: float,
) -> None:
    """The index of the applied input in U (Remark 2) and of the first input in (26)."""
    from drmpc_verify.paper.terminal import tightened_index

    a, rho, K = sc.robot.a, sc.robot.rho, ok.size
    ua = np.asarray(run.u_applied, dtype=float)[:K].reshape(K, 2)
    q["idx_applied"] = np.abs(ua[:, 0]) / a + np.abs(ua[:, 1]) / (a / rho)
    u0 = u_opt[:, 0, :]
    q["idx26"] = np.where(ok, tightened_index(u0, a, rho, varrho, sc.reading.tightening), np.nan)


def _tail_reference(
    sc: Scenario,
    ref_opt: tuple[np.ndarray, np.ndarray, np.ndarray],
    t: np.ndarray,
    tn: np.ndarray,
    idx: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference at the nodes of the candidates' tails (31), from ``t_{k+1}``: the
    optimum's at ``t_{k+1}`` (``ref_opt``, first ``N - 1`` intervals) where that step was
    solved and ``t_k + delta == t_{k+1}`` in floats (the same node times), else evaluated."""
    N = ref_opt[0].shape[1]
    B = idx.size
    share = np.zeros(B, dtype=bool)
    if B > 1:
        nxt = idx[:-1] + 1
        share[:-1] = (idx[1:] == nxt) & (tn[idx[:-1]] == t[np.minimum(nxt, t.size - 1)])
    rows = np.flatnonzero(share)
    out = tuple(np.empty((B, N - 1, r.shape[2])) for r in ref_opt)
    for o, r in zip(out, ref_opt, strict=True):
        o[rows] = r[rows + 1, : N - 1]
    rest = np.flatnonzero(~share)
    if rest.size:
        for o, r in zip(out, reference_at_nodes(sc, tn[idx[rest]], N - 1), strict=True):
            o[rest] = r
    return out  # type: ignore[return-value]


def _ocp_quantities(
    q: dict[str, np.ndarray],
    ocp: Any,
    run: RunData,
    tn: np.ndarray,
    idx: np.ndarray,
    u_zoh: np.ndarray,
    nan: np.ndarray,
) -> None:
    """The OCP's own cost and constraint margins of the ZOH form of every candidate."""
    q["ocp_J"] = nan.copy()
    for key in ("26", "27", "28"):
        q[f"ocp_{key}"] = nan.copy()
    for i, k in enumerate(idx.tolist()):
        J_o, marg = ocp.evaluate(run.xi[k + 1], float(tn[k]), u_zoh[i])
        q["ocp_J"][k] = float(J_o)
        for key, val in _ocp_margins(marg).items():
            q[f"ocp_{key}"][k] = val


#: Gauss-Legendre, 8 nodes on [-1, 1] (computed once, not per monitored run)
_GL8 = np.polynomial.legendre.leggauss(8)


def zoh_mismatch(
    sc: Scenario,
    t: np.ndarray,
    dhat: np.ndarray,
    delta: float,
    signal: Any = None,
    *,
    pieces: int = 4,
) -> np.ndarray:
    """``int_{t_k}^{t_{k+1}} |d_v(tau) - dhat_v(t_k)| dtau`` per step.

    The plant's mismatch under (30): the compensation ``dhat_v(t_k)`` is held
    over the step while ``d_v`` varies.  Composite Gauss-Legendre (``pieces``
    sub-intervals, 8 nodes each, vectorised over the steps) where the integrand
    keeps its sign on the sampled points.  On a sub-interval where it changes sign
    (the kink of ``|.|``) each sign change between consecutive samples is located by
    bisection (to round-off in ``tau``, all brackets at once) and Gauss-Legendre is applied
    on either side of it, where the integrand is smooth.
    """
    if signal is None:
        from drmpc_verify.paper.disturbances import signal_from_scenario

        signal = signal_from_scenario(sc)
    t = np.asarray(t, dtype=float)
    dk = np.asarray(dhat, dtype=float)[: t.size]
    nodes, weights = _GL8
    h = delta / pieces
    # sample points: (K, pieces, 8 + 2) -- the Gauss nodes and both ends of each piece
    loc = np.concatenate([[-1.0], nodes, [1.0]])
    starts = t[:, None] + h * np.arange(pieces)[None, :]
    pts = starts[:, :, None] + 0.5 * h * (loc[None, None, :] + 1.0)

    def value(x: np.ndarray) -> np.ndarray:
        return np.asarray(signal.value(x.reshape(-1)), dtype=float).reshape(x.shape)

    vals = value(pts) - dk[:, None, None]
    gauss = 0.5 * h * (np.abs(vals[:, :, 1:-1]) * weights[None, None, :]).sum(axis=2)
    mixed = (vals.max(axis=2) > 0) & (vals.min(axis=2) < 0)
    if mixed.any():
        gauss[mixed] = _kinked_pieces(value, vals[mixed], pts[mixed], dk, np.nonzero(mixed)[0])
    out = gauss.sum(axis=1)
    out[~np.isfinite(dk)] = np.nan
    return out


def _kinked_pieces(
    value: Any, vals: np.ndarray, pts: np.ndarray, dk: np.ndarray, rows: np.ndarray
) -> np.ndarray:
    """``int |d_v - c|`` over pieces where the sampled integrand changes sign (see above)."""
    nodes, weights = _GL8
    c = dk[rows]
    # brackets: consecutive samples with a strict sign change
    sign_change = (vals[:, :-1] * vals[:, 1:]) < 0
    pi, si = np.nonzero(sign_change)
    lo, hi = pts[pi, si].copy(), pts[pi, si + 1].copy()
    flo = vals[pi, si].copy()
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        done = (mid <= lo) | (mid >= hi)
        if done.all():
            break
        fm = value(mid) - c[pi]
        left = np.sign(fm) == np.sign(flo)
        lo = np.where(left & ~done, mid, lo)
        flo = np.where(left & ~done, fm, flo)
        hi = np.where(~left & ~done, mid, hi)
    roots = 0.5 * (lo + hi)
    # every piece at once: its breakpoints [start, sorted roots, end], padded with the end
    # (zero-length sub-intervals, which add exactly 0)
    P = vals.shape[0]
    counts = np.bincount(pi, minlength=P)
    order = np.lexsort((roots, pi))
    pos = np.arange(order.size) - np.repeat(np.cumsum(counts) - counts, counts)
    br = np.repeat(pts[:, -1:], int(counts.max(initial=0)) + 2, axis=1)
    br[:, 0] = pts[:, 0]
    br[pi[order], pos + 1] = roots[order]
    a, b = br[:, :-1], br[:, 1:]
    x = 0.5 * (a + b)[..., None] + 0.5 * (b - a)[..., None] * nodes
    f = np.abs(value(x) - c[:, None, None])
    return (0.5 * (b - a) * (f @ weights)).sum(axis=1)


_OCP_KEYS = {"input": "26", "state": "27", "terminal": "28"}


def quadrature_of(result: Any) -> dict[str, Any]:
    """The OCP's quadrature (rule, substeps) from a result's metadata; the defaults otherwise."""
    md = _get(result, ("metadata",))
    tr: dict[str, Any] = {}
    if isinstance(md, Mapping):
        tr = (md.get("ocp") or {}).get("transcription") or {}
    return {
        "quadrature": str(tr.get("quadrature", "simpson")),
        "substeps": int(tr.get("substeps", 2)),
    }


def _ocp_margins(marg: Any) -> dict[str, float]:
    """Smallest margin of each constraint group from the OCP's ``evaluate``.

    Accepts :attr:`drmpc_verify.mpc.OCPSolution.margins` (keys ``input``, ``state``,
    ``terminal``) or keys naming the equations (``"26"``, ``"27"``, ``"28"``).
    """
    out = {"26": math.nan, "27": math.nan, "28": math.nan}
    items = (
        marg.items() if isinstance(marg, Mapping) else zip(("26", "27", "28"), marg, strict=False)
    )
    for key, val in items:
        tag = _OCP_KEYS.get(str(key))
        if tag is None:
            tag = next((t_ for t_ in ("26", "27", "28") if t_ in str(key)), None)
        if tag is None or val is None:
            continue
        arr = np.asarray(val, dtype=float).reshape(-1)
        if arr.size:
            out[tag] = float(np.min(arr))
    return out
