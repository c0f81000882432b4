"""A structure-exploiting Newton solver for warm-started solves of a :class:`StageProblem`.

This is the ``"ssn"`` configuration's workhorse (and the fallback of ``"fast"`` where its
Riccati recursion, :mod:`drmpc_verify.mpc.riccati`, does not apply); it is *only* used from a warm
start (the shifted previous optimum), the cold solve at ``t_0`` and every failure
go to IPOPT (see :class:`drmpc_verify.mpc.ocp.OCP`).

Method
------
Semi-smooth Newton on the KKT conditions of Problem 1 (23)-(28) (or of the robust
baseline; :mod:`drmpc_verify.mpc.kkt`) with the complementarity written as the
nonsmooth equation (``c = 1``; rows normalised to O(1))

``mu_i - max(0, mu_i + h_i - ub_i) - min(0, mu_i + h_i - lb_i) = 0``,

which is the primal-dual active-set method: at every iterate the rows with
``mu_i + (h_i - ub_i) > 0`` (or ``mu_i + (h_i - lb_i) < 0``) are treated as
equalities at their bound, the others get ``mu_i = 0``, and one Newton step is
taken on the resulting equality-constrained KKT system with the *exact* Hessian
of the Lagrangian.  No line search: full steps from a warm start converge
locally superlinearly (quadratically once the active set is settled); outside
that region the solver gives up and says so.

The KKT matrix (stationarity, dynamics, ``x_0 = xi_f(t_k)``, active rows) is
assembled stage by stage by one compiled, mapped CasADi function (fixed
sparsity, ordered stage-wise so that it is banded) and solved by CasADi's sparse
QR (``linsol "qr"``, no pivoting needed for stability).

Convergence test (all in the scaled problem: objective times ``sigma``):
``||stationarity||_inf <= tol``, ``||equality residual||_inf <= tol`` and
``||NCP residual||_inf <= tol`` at the returned point (``tol = 1e-10`` by default),
which also certifies primal feasibility of every inequality to ``tol`` and the
sign of every multiplier.  Failure (returned with ``converged=False``): a
non-finite residual, a singular KKT matrix, growth of the residual by more than
``1e6`` over the initial one, or ``max_iter`` steps without convergence.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from drmpc_verify.mpc.compile import compile_function
from drmpc_verify.mpc.kkt import (
    POINT,
    NewtonResult,
    StageNewton,
    clipped,
    mx_point,
    stage_kkt,
    terminal_kkt,
    verdict,
)
from drmpc_verify.mpc.problem import StageProblem

__all__ = ["NewtonResult", "NewtonSolver"]


class NewtonSolver(StageNewton):
    """Semi-smooth Newton solver for one :class:`StageProblem` (build once, solve many times).

    Parameters as :class:`~drmpc_verify.mpc.kkt.StageNewton` (``compile``: the per-stage KKT
    block functions; the CasADi VM is several times slower).
    """

    def _build(self, compile: bool | str) -> None:
        prob = self.prob
        self.nyj = 8 + prob.nh
        t0 = time.perf_counter()
        blk_c, how1 = compile_function(_stage_block(prob), enable=compile)
        tblk_c, how2 = compile_function(_terminal_block(prob), enable=compile)
        self.compile_time = time.perf_counter() - t0
        self.compiled = how1 if how1 == how2 else f"{how1}/{how2}"
        sp_K, vidx = _kkt_sparsity(prob.N, prob.nh, prob.nhN)
        self.n_kkt = int(sp_K.size1())
        self.nnz_kkt = int(len(vidx))
        self._step, self._resid = _step_functions(prob, blk_c, tblk_c, sp_K, vidx)
        self._bind_buffers()

    def _bind_buffers(self) -> None:
        """Low-overhead calls through CasADi's buffer interface: numpy arrays whose C layout
        is the column-major layout of the CasADi matrices (hence transposed)."""
        N, nh, nhN = self.N, self.nh, self.nhN
        self._cur = [
            np.zeros((N, 5)),
            np.zeros(3),
            np.zeros((N + 1, 3)),
            np.zeros((N, nh)),
            np.zeros(nhN),
        ]
        self._nxt = [np.zeros_like(a) for a in self._cur]
        self._par = [np.zeros(3), np.zeros(3)]
        self._res = np.zeros(3)
        self._J = np.zeros(1)
        self._rbuf, self._reval = self._resid.buffer()
        self._sbuf, self._seval = self._step.buffer()
        for i, a in enumerate([*self._cur, *self._par]):
            self._rbuf.set_arg(i, a.data)
            self._sbuf.set_arg(i, a.data)
        self._rbuf.set_res(0, self._res.data)
        self._rbuf.set_res(1, self._J.data)
        for i, a in enumerate(self._nxt):
            self._sbuf.set_res(i, a.data)

    # ------------------------------------------------------------------ solve
    def _load(self, Z: Any, XN: Any, LAM: Any, MU: Any, MUN: Any, xi0: Any, xr: Any) -> None:
        cur = self._cur
        cur[0][:] = np.asarray(Z).T
        cur[1][:] = np.ravel(XN)
        cur[2][:] = np.asarray(LAM).T
        cur[3][:] = np.asarray(MU).T
        cur[4][:] = np.ravel(MUN)
        self._par[0][:] = np.ravel(xi0)
        self._par[1][:] = np.ravel(xr)

    def _iterate(self) -> tuple[str, int]:
        """Residual, test, step by sparse QR, until :func:`~drmpc_verify.mpc.kkt.verdict`."""
        cur, nxt = self._cur, self._nxt
        it = 0
        r0 = None
        res = self._res
        while True:
            self._reval()
            if self._rbuf.ret() != 0 or not np.all(np.isfinite(res)):
                return "non-finite residual", it
            rmax = float(res.max())
            if r0 is None:
                r0 = rmax
            done = verdict(rmax, r0, it, self.tol, self.max_iter)
            if done is not None:
                return done, it
            self._seval()
            if self._sbuf.ret() != 0:
                return "singular KKT matrix", it
            for c, n_ in zip(cur, nxt, strict=True):
                c[:] = n_
            it += 1

    def _point(self) -> dict[str, np.ndarray]:
        cur = self._cur
        blocks = [cur[0].T, cur[1], cur[2].T, cur[3].T, cur[4]]
        return {k: b.copy() for k, b in zip(POINT, blocks, strict=True)}

    def _residual(self) -> tuple[np.ndarray, float]:
        return self._res, float(self._J[0])


# ---------------------------------------------------------------------- the CasADi functions
def _symbols(nh: int) -> dict[str, Any]:
    """SX symbols of one stage's part of the primal-dual point (``zp``: ``z_{j-1}``)."""
    import casadi as ca

    return {
        "zp": ca.SX.sym("zp", 5),
        "z": ca.SX.sym("z", 5),
        "lam": ca.SX.sym("lam", 3),
        "lamn": ca.SX.sym("lamn", 3),
        "mu": ca.SX.sym("mu", nh),
        "sp": ca.SX.sym("sp"),
        "s": ca.SX.sym("s"),
        "lb": ca.SX.sym("lb", nh),
        "ub": ca.SX.sym("ub", nh),
        "xr": ca.SX.sym("xr", 3),
    }


def _stage_block(prob: StageProblem) -> Any:
    """``drmpc_kkt_stage``: the KKT blocks of stage ``j`` (rows: the gap (25) or (24) at
    ``j = 0``, stationarity in ``z_j``, the active rows of (26)-(27)), their right-hand side
    and the residuals of the convergence test."""
    import casadi as ca

    v = _symbols(prob.nh)
    zp, z, xr = v["zp"], v["z"], v["xr"]
    first = ca.SX.sym("first")
    xi0 = ca.SX.sym("xi0", 3)
    Fp, _, _ = prob.stage(zp[:3], zp[3:], xr, v["sp"])
    JFp = ca.jacobian(Fp, zp)
    x = z[:3]
    crow = first * (x - xi0) + (1 - first) * (x - Fp)
    k = stage_kkt(prob, z, v["lam"], v["lamn"], v["mu"], v["s"], v["lb"], v["ub"], xr)
    act = k.rows.act
    A_muz = ca.repmat(act, 1, 5) * k.Jh
    rhs = ca.vertcat(-crow, -k.gL, act * k.rows.bnd)
    ins = [zp, z, v["lam"], v["lamn"], v["mu"], v["sp"], v["s"], v["lb"], v["ub"], first, xi0, xr]
    blocks = [-(1 - first) * JFp, ca.SX.eye(3), k.E, k.H, -k.JF.T, k.Jh.T, A_muz]
    return ca.Function(
        "drmpc_kkt_stage",
        ins,
        [*map(ca.densify, blocks), act - 1, rhs, k.stat, crow, k.rows.ncp, k.L, k.h],
    )


def _terminal_block(prob: StageProblem) -> Any:
    """``drmpc_kkt_terminal``: the same for the terminal node (gap into ``x_N``,
    stationarity in ``x_N``, the active row (28))."""
    import casadi as ca

    nhN = prob.nhN
    v = _symbols(prob.nh)
    zp, sp, xr = v["zp"], v["sp"], v["xr"]
    xN = ca.SX.sym("xN", 3)
    muN = ca.SX.sym("muN", nhN)
    lbN = ca.SX.sym("lbN", nhN)
    ubN = ca.SX.sym("ubN", nhN)
    Fp, _, _ = prob.stage(zp[:3], zp[3:], xr, sp)
    JFp = ca.jacobian(Fp, zp)
    crowN = xN - Fp
    k = terminal_kkt(prob, xN, v["lam"], muN, lbN, ubN, xr)
    actN = k.rows.act
    rhsN = ca.vertcat(-crowN, -k.gL, actN * k.rows.bnd)
    blocks = [-JFp, ca.SX.eye(3), ca.SX.eye(3), k.H, k.Jh.T, ca.repmat(actN, 1, 3) * k.Jh]
    return ca.Function(
        "drmpc_kkt_terminal",
        [zp, xN, v["lam"], muN, sp, lbN, ubN, xr],
        [*map(ca.densify, blocks), actN - 1, rhsN, k.stat, crowN, k.rows.ncp, k.L, k.h],
    )


def _stage_layout(nh: int) -> tuple[tuple[int, int, int, int, int, bool], ...]:
    """Where the blocks of :func:`_stage_block` go in the KKT matrix, in the order of its
    outputs: ``(rows, cols, row offset, stage of the columns relative to the rows', column
    offset, diagonal)``; the unknowns of stage ``j`` are ``lam_j (3), z_j (5), mu_j (nh)``."""
    return (
        (3, 5, 0, -1, 3, False),  # -dF/dz_{j-1} (none at j = 0: x_0 = xi0)
        (3, 3, 0, 0, 3, False),  # I on x_j
        (5, 3, 3, 0, 0, False),  # E lam_j
        (5, 5, 3, 0, 3, False),  # Hessian
        (5, 3, 3, 1, 0, False),  # -JF' lam_{j+1}
        (5, nh, 3, 0, 8, False),  # Jh' mu_j
        (nh, 5, 8, 0, 3, False),  # active rows
        (nh, 1, 8, 0, 8, True),  # act - 1 on mu_j
    )


def _terminal_layout(nhN: int) -> tuple[tuple[int, int, int, int, int, bool], ...]:
    """The same for :func:`_terminal_block` (unknowns ``lam_N (3), x_N (3), mu_N (nhN)``)."""
    return (
        (3, 5, 0, -1, 3, False),  # -dF/dz_{N-1}
        (3, 3, 0, 0, 3, False),  # I on x_N
        (3, 3, 3, 0, 0, False),  # lam_N
        (3, 3, 3, 0, 3, False),  # Hessian
        (3, nhN, 3, 0, 6, False),  # JhN' mu_N
        (nhN, 3, 6, 0, 3, False),  # active row (28)
        (nhN, 1, 6, 0, 6, True),  # act - 1 on mu_N
    )


def _place(
    layout: tuple[tuple[int, int, int, int, int, bool], ...],
    stages: range,
    nyj: int,
    base: int,
    coo: tuple[list[int], list[int], list[int]],
) -> int:
    """Append the COO entries ``(row, col, index into the blocks' values)`` of ``layout`` at
    ``stages`` (values column-major, stage after stage); return the next value index."""
    rows, cols, vidx = coo
    for r_, c_, row0, dstage, col0, diag in layout:
        for jl, j in enumerate(stages):
            if j + dstage < 0:
                continue
            for bcol in range(c_):
                for arow in range(r_):
                    rows.append(j * nyj + row0 + arow)
                    cols.append((j + dstage) * nyj + col0 + (arow if diag else bcol))
                    vidx.append(base + (jl * c_ + bcol) * r_ + arow)
        base += r_ * c_ * len(stages)
    return base


def _kkt_sparsity(N: int, nh: int, nhN: int) -> tuple[Any, np.ndarray]:
    """The (banded, stage-wise ordered) sparsity of the KKT matrix and, per nonzero in
    CasADi's column-major order, its index into the block functions' stacked values."""
    import casadi as ca

    nyj = 8 + nh
    coo: tuple[list[int], list[int], list[int]] = ([], [], [])
    base = _place(_stage_layout(nh), range(N), nyj, 0, coo)
    _place(_terminal_layout(nhN), range(N, N + 1), nyj, base, coo)
    n = N * nyj + 6 + nhN
    rows_a, cols_a, vidx = (np.array(c) for c in coo)
    order = np.lexsort((rows_a, cols_a))
    rows_a, cols_a, vidx = rows_a[order], cols_a[order], vidx[order]
    key = cols_a.astype(np.int64) * n + rows_a
    if np.any(np.diff(key) == 0):
        raise AssertionError("duplicate KKT entries (layout bug)")
    colind = np.zeros(n + 1, dtype=np.int64)
    np.add.at(colind, cols_a + 1, 1)
    colind = np.cumsum(colind)
    return ca.Sparsity(n, n, [int(c) for c in colind], [int(r) for r in rows_a]), vidx


def _step_functions(
    prob: StageProblem, blk: Any, tblk: Any, sp_K: Any, vidx: np.ndarray
) -> tuple[Any, Any]:
    """``ssn_step`` (the point after one Newton step: the KKT matrix assembled from the
    mapped stage blocks, solved by sparse QR) and ``ssn_resid`` (the residuals of the
    convergence test and the unscaled cost at the point)."""
    import casadi as ca

    N, nyj = prob.N, 8 + prob.nh
    ins = mx_point(prob)
    Zm, XNm, LAMm, MUm, MUNm, XI0m, XRm = ins
    offs = prob.offsets
    S = ca.DM(offs).T
    SP = ca.DM(np.r_[0.0, offs[:-1]]).T
    FIRST = ca.DM(np.r_[1.0, np.zeros(N - 1)]).T
    ZP = ca.horzcat(ca.MX.zeros(5, 1), Zm[:, :-1])
    mapped = blk.map(N, "serial")
    LB, UB = clipped(prob.lbh), clipped(prob.ubh)
    outs = mapped(ZP, Zm, LAMm[:, :N], LAMm[:, 1:], MUm, SP, S, LB, UB, FIRST, XI0m, XRm)
    touts = tblk(
        Zm[:, -1], XNm, LAMm[:, N], MUNm, float(offs[-1]), clipped(prob.lbN), clipped(prob.ubN), XRm
    )
    V = ca.vertcat(*[ca.vec(o) for o in outs[:8]], *[ca.vec(o) for o in touts[:7]])
    K = ca.MX(sp_K, V[[int(i) for i in vidx]])
    y = ca.solve(K, ca.vertcat(ca.vec(outs[8]), touts[7]), "qr")
    Y = ca.reshape(y[: N * nyj], nyj, N)
    yN = y[N * nyj :]
    step = ca.Function(
        "ssn_step",
        ins,
        [Zm + Y[3:8, :], XNm + yN[3:6], ca.horzcat(Y[0:3, :], yN[0:3]), Y[8:, :], yN[6:]],
    )
    res = ca.vertcat(
        *[ca.fmax(ca.mmax(ca.fabs(outs[i])), ca.mmax(ca.fabs(touts[i - 1]))) for i in (9, 10, 11)]
    )
    J = ca.sum2(outs[12]) + touts[11]
    return step, ca.Function("ssn_resid", ins, [res, J])
