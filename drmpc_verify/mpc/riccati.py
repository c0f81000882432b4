"""The warm Newton step of :mod:`.ssn` solved by a stage-wise Riccati recursion.

Same method as :class:`drmpc_verify.mpc.ssn.NewtonSolver` (semi-smooth Newton on
the KKT conditions of a :class:`~drmpc_verify.mpc.problem.StageProblem`, exact
Hessian, primal-dual active set from the NCP function, full steps, the same
convergence test), but the linear system of each step is not assembled and
factorised as a sparse matrix: it is the KKT system of the equality-constrained
QP

``min sum_j 1/2 dz_j' H_j dz_j + g_j' dz_j + 1/2 dx_N' H_N dx_N + g_N' dx_N``
``s.t. dx_0 = xi0 - x_0,  dx_{j+1} = A_j dx_j + B_j du_j + c_j,  active rows linearised``

(``c_j = F(z_j) - x_{j+1}`` the gap of (25)), solved by a backward Riccati
recursion, a forward sweep and a backward sweep for the multipliers of the
dynamics.  Everything -- the derivatives of every stage (one mapped CasADi
function), the three sweeps (``mapaccum``), the residual of the convergence
test -- is one CasADi function compiled to C, so a Newton iteration is one call.

Constraint rows
---------------
* *mixed* rows (they depend on ``u_j``, e.g. the input rows (26)) enter the stage
  QP of stage ``j``;
* *pure state* rows of stage ``j >= 1`` (the state rows (27)) and the terminal rows
  (28) are written through the dynamics of the stage before,
  ``J_x (A_{j-1} dx_{j-1} + B_{j-1} du_{j-1} + c_{j-1}) = e`` (an exact row
  operation: the same primal step and the same multipliers of the rows; the
  multipliers of the dynamics follow from the original stationarity equations).

At each stage the active rows are kept by a mask, like :mod:`.ssn`: a row with
``mu_i + h_i - ub_i > 0`` (or ``mu_i + h_i - lb_i < 0``) is an equality at its
bound, the others get ``mu_i = 0``.  The stage QP in ``du_j`` (and the row
multipliers) is a small dense system solved by CasADi's QR.

When the method cannot apply
----------------------------
The recursion needs, at every stage, the reduced Hessian of the stage QP positive
definite on the null space of its active rows and those rows of full rank in
``u_j`` (e.g. not both input rows of (26) *and* a state row of the next stage
active at once).  Where that fails the step is not finite, or does not converge,
and :meth:`RiccatiSolver.solve` says so (``converged=False``): the caller falls
back to :class:`~drmpc_verify.mpc.ssn.NewtonSolver` (see
:class:`drmpc_verify.mpc.ocp.OCP`), which factorises the whole KKT matrix.  An
active pure state row at stage 0 (a row on the fixed ``x_0``) is such a case.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drmpc_verify.mpc import kkt
from drmpc_verify.mpc.compile import cached_function
from drmpc_verify.mpc.problem import BIG, StageProblem

__all__ = ["RiccatiSolver"]

# common subexpression elimination in the SX stage functions: the same operations, fewer of
# them (the stage derivatives: 2196 -> 1771 instructions for Problem 1)
_SX_OPTS: dict[str, Any] = {"cse": True}


class RiccatiSolver(kkt.StageNewton):
    """Riccati-based semi-smooth Newton solver for one :class:`StageProblem`.

    Parameters as :class:`~drmpc_verify.mpc.kkt.StageNewton` (``compile``: the whole
    iteration, one function).
    """

    def _build(self, compile: bool | str) -> None:
        prob = self.prob
        rows = _row_classes(prob)
        self.row_classes = {"mixed": rows.im, "state": rows.ip}
        # layout of the flat primal-dual vector W (column-major blocks, as CasADi's vec)
        self._shapes = [(5, prob.N), (3, 1), (3, prob.N + 1), (prob.nh, prob.N), (prob.nhN, 1)]
        self._o = np.cumsum([0] + [r_ * c_ for r_, c_ in self._shapes]).tolist()
        built: dict[str, Any] = {}

        def get(name: str) -> Any:
            if not built:
                built.update(_iteration_functions(prob, rows, self._shapes, self._o))
            return built[name]

        # the compiled functions are cached under a digest of everything they depend on: a
        # cached copy is loaded without building the graph
        key = _cache_key(prob)
        t0 = time.perf_counter()
        self._iter, how1 = cached_function("ric_iter", key, lambda: get("ric_iter"), enable=compile)
        self._resid, how2 = cached_function(
            "ric_resid", key, lambda: get("ric_resid"), enable=compile
        )
        self.build_time = time.perf_counter() - t0
        self.compiled = how1 if how1 == how2 else f"{how1}/{how2}"
        self._bind_buffers(int(self._o[-1]))

    def _bind_buffers(self, nW: int) -> None:
        """The flat point, its successor, the parameters and the residuals as numpy arrays
        bound to the compiled functions' buffers (one call per evaluation, no copies)."""
        self._w = np.zeros(nW)  # current point
        self._wn = np.zeros(nW)  # after one Newton step
        self._p = np.zeros(6)  # xi0, xr
        self._info = np.zeros(5)  # residual (3), J, active state row at stage 0
        self._buf, self._eval = self._iter.buffer()
        self._buf.set_arg(0, self._w.data)
        self._buf.set_arg(1, self._p.data)
        self._buf.set_res(0, self._wn.data)
        self._buf.set_res(1, self._info.data)
        self._rbuf, self._reval = self._resid.buffer()
        self._rbuf.set_arg(0, self._w.data)
        self._rbuf.set_arg(1, self._p.data)
        self._rbuf.set_res(0, self._info[:4].data)

    def _views(self, w: np.ndarray) -> list[np.ndarray]:
        """``Z, XN, LAM, MU, MUN`` as views of a flat vector (layout of the functions)."""
        o = self._o
        return [
            w[o[k] : o[k + 1]].reshape(c_, r_).T if c_ > 1 else w[o[k] : o[k + 1]]
            for k, (r_, c_) in enumerate(self._shapes)
        ]

    def _load(self, Z: Any, XN: Any, LAM: Any, MU: Any, MUN: Any, xi0: Any, xr: Any) -> None:
        for v, a_ in zip(self._views(self._w), (Z, XN, LAM, MU, MUN), strict=True):
            v[...] = np.reshape(a_, v.shape)
        self._p[:3] = np.ravel(xi0)
        self._p[3:] = np.ravel(xr)

    def step(
        self, Z: Any, XN: Any, LAM: Any, MU: Any, MUN: Any, xi0: Any, xr: Any
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """One evaluation of the iteration function (for tests): the point after one Newton
        step as ``[Z, XN, LAM, MU, MUN]`` and ``[residual (3), J, bad]`` at the given point."""
        self._load(Z, XN, LAM, MU, MUN, xi0, xr)
        self._eval()
        return [v.copy() for v in self._views(self._wn)], self._info.copy()

    # ------------------------------------------------------------------ solve
    def _iterate(self) -> tuple[str, int]:
        """Residual, test, Riccati step, until :func:`~drmpc_verify.mpc.kkt.verdict`.

        The iteration function returns the residual at the point and the step; after a step
        the residual at the new point is evaluated alone (first derivatives only), and the
        full iteration is called again only if that point has not converged."""
        it = 0
        r0 = None
        info = self._info
        full = True
        while True:
            if full:
                self._eval()  # residual and J at w, Newton step into wn
                ok = self._buf.ret() == 0
            else:
                self._reval()  # residual and J at w only
                ok = self._rbuf.ret() == 0
            rmax = float(info[:3].max())
            if not ok or not math.isfinite(rmax):
                return "non-finite residual", it
            if r0 is None:
                r0 = rmax
            done = kkt.verdict(rmax, r0, it, self.tol, self.max_iter)
            if done is not None:
                return done, it
            if not full:
                full = True
                continue
            if info[4] != 0:
                return "active state row at stage 0", it
            if not math.isfinite(float(self._wn.sum())):
                return "singular stage QP", it
            self._w[:] = self._wn
            it += 1
            full = False

    def _point(self) -> dict[str, np.ndarray]:
        return dict(zip(kkt.POINT, self._views(self._w.copy()), strict=True))

    def _residual(self) -> tuple[np.ndarray, float]:
        return self._info[:3], float(self._info[3])


# ---------------------------------------------------------------------- the CasADi functions
@dataclass(frozen=True, slots=True)
class _Rows:
    """Row classes of a stage (module docstring): ``im`` mixed rows (they depend on ``u_j``,
    e.g. (26)), ``ip`` pure state rows (e.g. (27)); ``nq`` rows written through the dynamics
    of a stage (pure state rows of the next stage or the terminal rows (28), padded),
    so ``len(im) + nq`` rows in a stage QP."""

    nh: int
    nhN: int
    im: tuple[int, ...]
    ip: tuple[int, ...]
    nq: int


def _row_classes(prob: StageProblem) -> _Rows:
    """Split the stage rows by the sparsity of ``dh/du``."""
    import casadi as ca

    xs, us = ca.SX.sym("x", 3), ca.SX.sym("u", 2)
    xrs, ss = ca.SX.sym("xr", 3), ca.SX.sym("s")
    _, _, hs = prob.stage(xs, us, xrs, ss)
    rows_u = set(ca.jacobian(hs, us).sparsity().row())
    im = tuple(i for i in range(prob.nh) if i in rows_u)
    ip = tuple(i for i in range(prob.nh) if i not in rows_u)
    nq = max(len(ip), prob.nhN)
    return _Rows(prob.nh, prob.nhN, im, ip, nq)


def _cache_key(prob: StageProblem) -> str:
    """Digest of what the compiled functions depend on: the source of this module and of
    :mod:`drmpc_verify.mpc.kkt`, the stage and terminal functions, sizes, bounds, objective
    scale."""
    src = b"".join(Path(m).read_bytes() for m in (__file__, kkt.__file__))
    bounds = (prob.lbh, prob.ubh, prob.lbN, prob.ubN, prob.offsets)
    return "|".join(
        [
            hashlib.sha256(src).hexdigest(),
            prob.stage.serialize(),
            prob.terminal.serialize(),
            repr((prob.N, prob.nh, prob.nhN, float(prob.sigma), float(prob.delta), BIG)),
            hashlib.sha256(
                b"".join(np.ascontiguousarray(a_, dtype=float).tobytes() for a_ in bounds)
            ).hexdigest(),
        ]
    )


def _pad(m: Any, rows: int) -> Any:
    """``m`` with zero rows below it up to ``rows`` rows."""
    import casadi as ca

    return ca.vertcat(m, ca.SX.zeros(rows - m.shape[0], m.shape[1])) if rows else m


def _stage_functions(prob: StageProblem, R: _Rows) -> tuple[Any, Any]:
    """``ric_stage``: at stage ``j``, the linearised dynamics ``A_j, B_j`` and gap ``c_j`` of
    (25), the Hessian and gradient of the stage Lagrangian, the mixed rows (26) with their
    activity and ``bound - h``, the pure state rows (27) (padded to ``nq``), ``J_x'`` of every
    row and the residuals of the convergence test; ``ric_stage_res``: the residuals and
    the cost alone."""
    import casadi as ca

    nh, im, ip, nq = R.nh, list(R.im), list(R.ip), R.nq
    z = ca.SX.sym("z", 5)
    xn = ca.SX.sym("xn", 3)  # x_{j+1}
    lam, lamn = ca.SX.sym("lam", 3), ca.SX.sym("lamn", 3)
    mu, s = ca.SX.sym("mu", nh), ca.SX.sym("s")
    lb, ub = ca.SX.sym("lb", nh), ca.SX.sym("ub", nh)
    xr = ca.SX.sym("xr", 3)
    k = kkt.stage_kkt(prob, z, lam, lamn, mu, s, lb, ub, xr)
    act, e = k.rows.act, k.rows.bnd
    c = k.F - xn
    residuals = [
        ca.fmax(ca.mmax(ca.fabs(k.stat)), 0),
        ca.fmax(ca.mmax(ca.fabs(c)), 0),
        ca.fmax(ca.mmax(ca.fabs(k.rows.ncp)), 0) if nh else ca.SX(0),
        k.L,
    ]
    blocks = [
        k.JF[:, :3],
        k.JF[:, 3:],
        k.H,
        k.gL,
        c,
        k.Jh[im, :] if im else ca.SX.zeros(0, 5),
        act[im] if im else ca.SX.zeros(0),
        e[im] if im else ca.SX.zeros(0),
        _pad(k.Jh[ip, :3], nq) if ip else ca.SX.zeros(nq, 3),
        _pad(act[ip], nq) if ip else ca.SX.zeros(nq),
        _pad(e[ip], nq) if ip else ca.SX.zeros(nq),
        k.Jh[:, :3].T,  # Jx' of every row (multipliers of the dynamics)
    ]
    ins = [z, xn, lam, lamn, mu, s, lb, ub, xr]
    stage_d = ca.Function("ric_stage", ins, [*map(ca.densify, blocks), *residuals], _SX_OPTS)
    return stage_d, ca.Function("ric_stage_res", ins, residuals, _SX_OPTS)


def _terminal_functions(prob: StageProblem, R: _Rows) -> tuple[Any, Any]:
    """``ric_terminal``: Hessian and gradient at ``x_N``, the terminal rows (28) (padded to
    ``nq``) with activity and ``bound - h``, ``J_x'`` and the residuals; ``ric_terminal_res``:
    the residuals and the cost alone."""
    import casadi as ca

    nhN, nq = R.nhN, R.nq
    xN, lam = ca.SX.sym("xN", 3), ca.SX.sym("lam", 3)
    muN = ca.SX.sym("muN", nhN)
    lbN, ubN = ca.SX.sym("lbN", nhN), ca.SX.sym("ubN", nhN)
    xr = ca.SX.sym("xr", 3)
    k = kkt.terminal_kkt(prob, xN, lam, muN, lbN, ubN, xr)
    residuals = [
        ca.mmax(ca.fabs(k.stat)),
        ca.mmax(ca.fabs(k.rows.ncp)) if nhN else ca.SX(0),
        k.L,
    ]
    blocks = [k.H, k.gL, _pad(k.Jh, nq), _pad(k.rows.act, nq), _pad(k.rows.bnd, nq), k.Jh.T]
    ins = [xN, lam, muN, lbN, ubN, xr]
    term_d = ca.Function("ric_terminal", ins, [*map(ca.densify, blocks), *residuals], _SX_OPTS)
    return term_d, ca.Function("ric_terminal_res", ins, residuals, _SX_OPTS)


def _riccati_step(R: _Rows) -> Any:
    """``ric_back``: one step of the backward Riccati recursion, from the cost-to-go
    ``(P, p)`` of ``x_{j+1}`` to that of ``x_j``, through the stage QP in ``du_j`` with its
    active rows ``C dx + D du = ee`` (mixed rows, and the rows ``J_q`` of the next stage
    written through the dynamics); also the feedback ``du = K dx + k`` and the rows'
    multipliers ``Kmu dx + kmu``."""
    import casadi as ca

    nm, nq = len(R.im), R.nq
    P, p = ca.SX.sym("P", 3, 3), ca.SX.sym("p", 3)
    A, B = ca.SX.sym("A", 3, 3), ca.SX.sym("B", 3, 2)
    Hs, g, cs = ca.SX.sym("H", 5, 5), ca.SX.sym("g", 5), ca.SX.sym("c", 3)
    Jms, ams, ems = ca.SX.sym("Jm", nm, 5), ca.SX.sym("am", nm), ca.SX.sym("em", nm)
    Jqs, aqs, eqs = ca.SX.sym("Jq", nq, 3), ca.SX.sym("aq", nq), ca.SX.sym("eq", nq)
    AB = ca.horzcat(A, B)
    Q = Hs + AB.T @ P @ AB
    q = g + AB.T @ (P @ cs + p)
    Qxx, Qux, Quu = Q[:3, :3], Q[3:, :3], Q[3:, 3:]
    qx, qu = q[:3], q[3:]
    C = ca.vertcat(Jms[:, :3], Jqs @ A)
    D = ca.vertcat(Jms[:, 3:], Jqs @ B)
    ee = ca.vertcat(ems, eqs - Jqs @ cs)
    a = ca.vertcat(ams, aqs)
    Da = ca.diag(a) @ D
    M = ca.blockcat([[Quu, Da.T], [Da, ca.diag(a - 1)]])
    R0 = ca.vertcat(-qu, a * ee)
    R1 = ca.vertcat(-Qux, -ca.diag(a) @ C)
    sol = ca.solve(M, ca.horzcat(R0, R1))
    k, K = sol[:2, 0], sol[:2, 1:]
    kmu, Kmu = sol[2:, 0], sol[2:, 1:]
    Pn = Qxx + Qux.T @ K + K.T @ Qux + K.T @ Quu @ K
    Pn = 0.5 * (Pn + Pn.T)
    pn = qx + Qux.T @ k + K.T @ (Quu @ k + qu)
    return ca.Function(
        "ric_back",
        [P, p, A, B, Hs, g, cs, Jms, ams, ems, Jqs, aqs, eqs],
        [Pn, pn, K, k, Kmu, kmu],
        _SX_OPTS,
    )


def _forward_step(R: _Rows) -> Any:
    """``ric_fwd``: one step of the forward sweep, ``dx_{j+1} = A dx_j + B du_j + c_j`` with
    the feedback of :func:`_riccati_step`; also ``dz_j`` and the rows' multipliers."""
    import casadi as ca

    dx, A, B = ca.SX.sym("dx", 3), ca.SX.sym("A", 3, 3), ca.SX.sym("B", 3, 2)
    cs = ca.SX.sym("c", 3)
    Ks, ks = ca.SX.sym("K", 2, 3), ca.SX.sym("k", 2)
    nr = len(R.im) + R.nq  # rows of a stage QP
    Kmus, kmus = ca.SX.sym("Kmu", nr, 3), ca.SX.sym("kmu", nr)
    du = Ks @ dx + ks
    return ca.Function(
        "ric_fwd",
        [dx, A, B, cs, Ks, ks, Kmus, kmus],
        [A @ dx + B @ du + cs, ca.vertcat(dx, du), Kmus @ dx + kmus],
        _SX_OPTS,
    )


def _dynamics_multipliers(R: _Rows) -> Any:
    """``ric_lam``: the multiplier of (25) into stage ``j`` from the stationarity in ``x_j``,
    ``lam_j = A_j' lam_{j+1} - (g_x + (H dz)_x + J_x' mu_j)`` (backward sweep)."""
    import casadi as ca

    lnx, A = ca.SX.sym("lnx", 3), ca.SX.sym("A", 3, 3)
    Hs, g, dz = ca.SX.sym("H", 5, 5), ca.SX.sym("g", 5), ca.SX.sym("dz", 5)
    JxT, mus = ca.SX.sym("JxT", 3, R.nh), ca.SX.sym("mu", R.nh)
    lam_j = A.T @ lnx - (g[:3] + (Hs @ dz)[:3] + JxT @ mus)
    return ca.Function("ric_lam", [lnx, A, Hs, g, dz, JxT, mus], [lam_j], _SX_OPTS)


def _rcols(Mx: Any, w: int, N: int) -> Any:
    """The ``N`` column blocks of width ``w`` of ``Mx`` in reverse order (backward sweeps)."""
    idx = [jj * w + i for jj in range(N - 1, -1, -1) for i in range(w)]
    return Mx[:, idx]


def _sweeps(R: _Rows, N: int, Zm: Any, XI0m: Any, d: Any, t: Any) -> tuple[Any, ...]:
    """The Newton step from the stage outputs ``d`` and the terminal outputs ``t``: backward
    Riccati recursion, forward sweep, the rows' multipliers in their original order and the
    backward sweep for the multipliers of (25).  Returns ``(dZ, dx_N, LAM, MU, MU_N)``."""
    import casadi as ca

    back, fwd, lamf = _riccati_step(R), _forward_step(R), _dynamics_multipliers(R)
    (dA, dB, dH, dg, dc, dJm, dam, dem, dJp, dap, dep, dJxT) = d[:12]
    (tH, tg, tJq, taq, teq, tJxT) = t[:6]
    # pushed rows of stage j: pure state rows of stage j+1, terminal rows for j = N-1
    Jq_all = ca.horzcat(dJp[:, 3 : N * 3], tJq)
    aq_all = ca.horzcat(dap[:, 1:], taq)
    eq_all = ca.horzcat(dep[:, 1:], teq)
    stage_args = [(dA, 3), (dB, 2), (dH, 5), (dg, 1), (dc, 1), (dJm, 5), (dam, 1), (dem, 1)]
    pushed = [(Jq_all, 3), (aq_all, 1), (eq_all, 1)]
    bo = back.mapaccum("ric_back_acc", N, [0, 1], [0, 1])(
        tH, tg, *[_rcols(m, w, N) for m, w in stage_args + pushed]
    )
    _, _, Kr, kr, Kmur, kmur = bo
    fo = fwd.mapaccum("ric_fwd_acc", N)(
        XI0m - Zm[:3, 0],
        dA,
        dB,
        dc,
        *[_rcols(m, w, N) for m, w in ((Kr, 3), (kr, 1), (Kmur, 3), (kmur, 1))],
    )
    dXs, dZ, MUr = fo  # dXs: dx_1..dx_N; dZ: dz_0..dz_{N-1}; MUr: (nr, N)
    dxN = dXs[:, N - 1]
    MUn, MUNn = _row_multipliers(R, N, MUr)
    lamN = -(tH @ dxN + tg + tJxT @ MUNn)
    lo_ = lamf.mapaccum("ric_lam_acc", N)(
        lamN,
        *[_rcols(m, w, N) for m, w in ((dA, 3), (dH, 5), (dg, 1), (dZ, 1), (dJxT, R.nh))],
        _rcols(MUn, 1, N),
    )
    LAMn = ca.horzcat(_rcols(lo_, 1, N), lamN)
    return dZ, dxN, LAMn, MUn, MUNn


def _row_multipliers(R: _Rows, N: int, MUr: Any) -> tuple[Any, Any]:
    """The multipliers of the stage rows in their original order (mixed rows from their own
    stage, pure state rows of stage ``j >= 1`` from stage ``j-1``'s pushed rows, stage 0's
    zero) and of the terminal rows (stage ``N-1``'s pushed rows)."""
    import casadi as ca

    nm, np_ = len(R.im), len(R.ip)
    mu_m = MUr[:nm, :]
    mu_q = MUr[nm:, :]
    if np_:
        mu_p = ca.horzcat(ca.MX.zeros(np_, 1), mu_q[:np_, : N - 1])
    rows = [mu_m[R.im.index(i), :] if i in R.im else mu_p[R.ip.index(i), :] for i in range(R.nh)]
    MUn = ca.vertcat(*rows) if R.nh else ca.MX.zeros(0, N)
    return MUn, mu_q[: R.nhN, N - 1]


def _iteration_functions(
    prob: StageProblem, R: _Rows, shapes: list[tuple[int, int]], o_: list[int]
) -> dict[str, Any]:
    """``ric_iter`` (``W, P -> W after one Newton step, [residual (3), J, bad0]`` at ``W``)
    and ``ric_resid`` (``W, P -> [residual (3), J]``), ``W`` the flat primal-dual vector
    ``[vec Z, XN, vec LAM, vec MU, MUN]`` and ``P = [xi0, xr]``."""
    import casadi as ca

    N = prob.N
    stage_d, stage_r = _stage_functions(prob, R)
    term_d, term_r = _terminal_functions(prob, R)
    ins = kkt.mx_point(prob)
    Zm, XNm, LAMm, MUm, MUNm, XI0m, XRm = ins
    XNXT = ca.horzcat(Zm[:3, 1:], XNm)
    S, LB, UB = ca.DM(prob.offsets).T, kkt.clipped(prob.lbh), kkt.clipped(prob.ubh)
    sargs = [Zm, XNXT, LAMm[:, :N], LAMm[:, 1:], MUm, S, LB, UB, XRm]
    targs = [XNm, LAMm[:, N], MUNm, kkt.clipped(prob.lbN), kkt.clipped(prob.ubN), XRm]
    d = stage_d.map(N, "serial")(*sargs)
    t = term_d(*targs)

    def residual(rs: Any, rg: Any, rn: Any, rsN: Any, rnN: Any) -> Any:
        # convergence test (as ssn): stationarity, equalities, NCP
        return ca.vertcat(
            ca.fmax(ca.mmax(rs), rsN),
            ca.fmax(ca.mmax(rg), ca.mmax(ca.fabs(Zm[:3, 0] - XI0m))),
            ca.fmax(ca.mmax(rn), rnN),
        )

    dZ, dxN, LAMn, MUn, MUNn = _sweeps(R, N, Zm, XI0m, d, t)
    # a pure state row active at stage 0 cannot be handled here (x_0 is fixed)
    bad0 = ca.mmax(d[9][:, 0]) if len(R.ip) else ca.MX(0)
    res = residual(d[12], d[13], d[14], t[6], t[7])
    blocks = ca.Function(
        "ric_iter_blocks",
        ins,
        [Zm + dZ, XNm + dxN, LAMn, MUn, MUNn, res, ca.sum2(d[15]) + t[8], bad0],
    )
    dr = stage_r.map(N, "serial")(*sargs)
    tr = term_r(*targs)
    resid = ca.Function(
        "ric_resid_blocks",
        ins,
        [residual(dr[0], dr[1], dr[2], tr[0], tr[1]), ca.sum2(dr[3]) + tr[2]],
    )
    # one flat primal-dual vector in and out (one copy per iteration on the Python side)
    Wm = ca.MX.sym("W", int(o_[-1]))
    Pm = ca.MX.sym("P", 6)
    parts = [ca.reshape(Wm[o_[k] : o_[k + 1]], shp[0], shp[1]) for k, shp in enumerate(shapes)]
    args_ = [*parts, Pm[:3], Pm[3:]]
    bo_ = blocks(*args_)
    Wn = ca.vertcat(*[ca.vec(v) for v in bo_[:5]])
    it_fun = ca.Function("ric_iter", [Wm, Pm], [Wn, ca.vertcat(*bo_[5:])])
    res_fun = ca.Function("ric_resid", [Wm, Pm], [ca.vertcat(*resid(*args_))])
    return {"ric_iter": it_fun, "ric_resid": res_fun}
