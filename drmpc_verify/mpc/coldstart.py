"""Cold starts of the chain OCPs (no previous optimum, e.g. at ``t_0``): :func:`cold_solve`.

1. **Initial guess**: the terminal controller (13) rolled out on the nominal model (7)
   from ``xi_f(t_k)``, evaluated at each grid node and held (ZOH), each input pulled
   towards the centre of the controller's input set (the tightened set (26) for Problem 1,
   ``U`` for the robust baseline) until it lies at 99 % of the set; the states are the
   exact flow (25) of those inputs, so the guess satisfies (24)-(26) exactly.  Measured on
   the paper's state (``benchmarks/bench_coldstart.py``): 11-12 IPOPT iterations for
   ``N = 80 ... 320`` where the guess ``x_j = xi_f(t_k)``, ``u_j = 0`` took 42 at ``N = 80``
   and 582 at ``N = 160`` (and ended in a worse local minimum there).
2. **Phase 1** when the guess violates a state or terminal row ((27), (28)): the smallest
   ``s >= 0`` such that every such row is ``<= 1 + s`` (rows in their normalised squared
   form, see :mod:`.problem`) subject to (24)-(26), by IPOPT from the guess.  ``s* > 1e-6``
   ends the solve: Problem 1 is reported infeasible with that number as the reason (a local
   minimum of IPOPT: evidence, not a proof); otherwise its solution is the initial guess of
   Problem 1.
3. The cold solver of the configuration (IPOPT ``tol 1e-10``, or fatrop) from that guess.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from drmpc_verify.mpc.ocp import OCP, OCPSolution

__all__ = ["PHASE1_TOL", "saturated_terminal_rollout", "cold_solve"]

#: Phase 1 result above which Problem 1 is reported infeasible (relative, squared rows).
PHASE1_TOL = 1e-6
_LEVEL = 0.99  # the guess's inputs at 99 % of the input set (strictly inside)


def cold_solve(ocp: OCP, xi0: np.ndarray, t: float, xr: np.ndarray) -> OCPSolution:
    """Solve a chain OCP without a previous optimum (module docstring); never raises."""
    method = ocp.backend.cold_method
    N = ocp.N
    U, X = saturated_terminal_rollout(ocp, xi0, t)
    w0 = np.zeros(ocp._nw)
    for j in range(N):
        w0[5 * j : 5 * j + 3] = X[j]
        w0[5 * j + 3 : 5 * j + 5] = U[j]
    w0[5 * N : 5 * N + 3] = X[N]
    _, _, H, hN = ocp._rollout(xi0, xr, U.T)
    meta = ocp._meta
    rows = np.r_[np.array(H.full()).T.ravel(), np.array(hN.full()).ravel()]
    ub = np.r_[ocp.prob.ubh.T.ravel(), ocp.prob.ubN]
    viol = float(np.max(rows - ub, initial=-np.inf))
    lam0 = np.zeros(ocp._ng)
    pre_time, pre_its, pre = 0.0, 0, ""
    if viol > 0:
        solver = _phase1_solver(ocp)
        t0 = time.perf_counter()
        out, st = ocp._call(
            solver,
            x0=np.r_[w0, viol],
            p=np.r_[xi0, xr],
            lbg=meta["lbg"],
            ubg=meta["ubg"],
            lbx=np.r_[np.full(ocp._nw, -np.inf), 0.0],
            lam_g0=lam0,
            lam_x0=np.zeros(ocp._nw + 1),
        )
        pre_time = float(st.get("t_wall_total", time.perf_counter() - t0))
        pre_its = max(int(st.get("iter_count", 0)), 0)
        w1 = np.array(out["x"]).ravel()
        s_star = float(w1[-1]) if np.all(np.isfinite(w1)) else np.nan
        if not (np.isfinite(s_star) and s_star <= PHASE1_TOL):
            reason = (
                f"infeasible: the initial guess (13) violates the state rows by {viol:.3g} and "
                f"phase 1 ({st.get('return_status')}, {pre_its} iterations) found no input "
                f"sequence in the input set with every state row <= 1 + {s_star:.3g} "
                f"({_binding_row(ocp, w1[:-1], xi0, xr)}; a local minimum of IPOPT, not a proof)"
            )
            sol = ocp._from_stats(
                t,
                xi0,
                U,
                X,
                float("nan"),
                {"success": False, "return_status": reason, "iter_count": pre_its},
                pre_time,
                "phase1",
                np.full(ocp._nw, np.nan),
                ocp._from_nlp(w0, lam0),
            )
            return sol
        w0 = w1[:-1]
        pre = f"phase 1 ({pre_its} iterations, s* = {s_star:.2g}); "
    sol = ocp._solve_nlp(ocp._cold, w0, lam0, xi0, t, xr, method)
    if not pre:
        return sol
    import dataclasses

    return dataclasses.replace(
        sol,
        status=pre + sol.status,
        iterations=pre_its + sol.iterations,
        solve_time=pre_time + sol.solve_time,
    )


def _input_set(ocp: OCP) -> tuple[np.ndarray, float]:
    """Centre ``c`` and level ``l`` of the controller's input set (the tightened set (26) or
    ``U``): ``|d_v|/a + |d_w|/b <= l``, ``d = u - c``, as its problem states them
    (``input_shift``, ``input_level`` of :mod:`.problem`)."""
    shift = float(ocp.info["input_shift"])
    return (np.array([-shift, 0.0]) if shift else np.zeros(2)), float(ocp.info["input_level"])


def saturated_terminal_rollout(
    ocp: OCP, xi0: np.ndarray, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """The initial guess of step 1 (module docstring): ``(U (N, 2), X (N + 1, 3))``.

    Notes
    -----
    (13) at each node ``t + j delta``, scaled towards the set's centre into (26) (or ``U``),
    then the exact flow of (7).
    """
    from drmpc_verify.mpc.transcription import exact_flow_np as _exact_flow_np

    N, delta = ocp.N, ocp.delta
    a, b = ocp._a, ocp._a / ocp._rho
    centre, level = _input_set(ocp)
    lim = _LEVEL * level
    X = np.empty((N + 1, 3))
    U = np.empty((N, 2))
    X[0] = xi0
    for j in range(N):
        u = ocp._terminal_input(X[j], t + j * delta)
        d = u - centre
        idx = abs(d[0]) / a + abs(d[1]) / b
        if not np.isfinite(idx):
            d, idx = np.zeros(2), 0.0
        if idx > lim:
            d = d * (lim / idx)
        U[j] = centre + d
        X[j + 1] = _exact_flow_np(X[j], U[j], delta, ocp._rho)
    return U, X


def _state_rows(ocp: OCP) -> np.ndarray:
    """Mask over the NLP's rows: the state and terminal rows ((27), (28), restricted sets)."""
    meta = ocp._meta
    mask = np.zeros(ocp._ng, dtype=bool)
    names = ocp.prob.row_names
    for i, nm in enumerate(names):
        if not nm.startswith("input"):
            mask[meta["idx_h"][:, i]] = True
    mask[meta["idx_hN"]] = True
    return mask


def _phase1_solver(ocp: OCP) -> Any:
    """IPOPT for ``min s`` s.t. (24)-(26) and state rows ``<= 1 + s`` (built once per OCP)."""
    if getattr(ocp, "_phase1", None) is None:
        import casadi as ca

        from drmpc_verify.mpc.backends import make_ipopt

        nlp, _ = ocp.prob.nlp(gap_sign=ocp._gap_sign)
        s = ca.SX.sym("s")
        mask = ca.DM(_state_rows(ocp).astype(float))
        nlp1 = {
            "x": ca.vertcat(nlp["x"], s),
            "p": nlp["p"],
            "f": s,
            "g": nlp["g"] - mask * s,
        }
        ocp._phase1 = make_ipopt(nlp1, "cold", tol=1e-9, name="phase1")
    return ocp._phase1


def _binding_row(ocp: OCP, w: np.ndarray, xi0: np.ndarray, xr: np.ndarray) -> str:
    """Which state row is largest at the phase-1 point, in words (the reason of infeasibility)."""
    N = ocp.N
    if not np.all(np.isfinite(w)):
        return "no finite point"
    U = np.reshape(w[: 5 * N], (N, 5))[:, 3:]
    _, _, H, hN = ocp._rollout(xi0, xr, U.T)
    H = np.array(H.full())
    names = ocp.prob.row_names
    best, where = float(np.array(hN.full()).ravel()[0]), "the terminal row (28) at j = N"
    for i, nm in enumerate(names):
        if nm.startswith("input"):
            continue
        j = int(np.argmax(H[i]))
        if H[i, j] > best:
            best, where = float(H[i, j]), f"row {nm} at j = {j}"
    ratio = float(np.sqrt(max(best, 0.0)))
    return f"largest: {where}, ||p_rf|| = {ratio:.4g} x its bound"
