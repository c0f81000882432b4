"""Stage-structured optimal control problems: Problem 1 (Sec. IV-C) and the robust baseline.

A :class:`StageProblem` is the common shape the solvers work on:

* decision variables ``z_j = (x_j, u_j)``, ``j = 0..N-1``, and ``x_N`` (multiple shooting;
  ``x_j`` is the nominal state ``xi~_f(t_k + j delta | t_k)``);
* equality constraints ``x_0 = xi_f(t_k)`` (24) and ``x_{j+1} = F(x_j, u_j)`` (25);
* stage rows ``lb_j <= h(x_j, u_j; s_j) <= ub_j`` and terminal rows
  ``lbN <= h_N(x_N) <= ubN``;
* objective ``sigma * (sum_j L_j(x_j, u_j) + L_N(x_N))`` with ``sigma`` the
  objective scale (a numerical device only: every cost reported is unscaled).

Parameters of every solve: ``xi0 = xi_f(t_k)`` and ``xr = xi_r(t_k)``; the
reference over the horizon follows in closed form (:func:`reference_offset`).

Problem 1 rows (controllers ``"drmpc"`` and ``"nominal"``)
----------------------------------------------------------
* (26), four linear inequalities written as two two-sided rows
  (``|alpha| + |beta| <= c  <=>  |alpha + beta| <= c and |alpha - beta| <= c``),
  ``beta = w / b``:

  - ``"shift"`` (literal ``U ⊖ {[varrho, 0]}``): ``alpha = (v + varrho)/a``, ``c = 1``;
  - ``"symmetric"``: ``alpha = v / a``, ``c = 1 - varrho/a``.

* (27) ``||p_rf(tau)|| <= r T / (tau - t_k)`` in the squared, normalised form
  ``||p_rf||^2 ((tau - t_k)/(r T))^2 <= 1`` at the grid nodes ``tau = t_k + j delta``,
  ``j = 1..N-1`` (the row at ``j = 0`` is identically ``0 <= 1``; at ``j = N`` it is
  ``||p_rf|| <= r``, merged into the terminal row below).  With
  ``state_constraint="substeps"`` it is also imposed at the quadrature nodes inside
  each piece.
* (28) ``||p_rf(t_k + T)|| <= eps`` as ``||p_rf||^2 / rho_N^2 <= 1`` with
  ``rho_N = min(eps, r)`` (the paper requires ``eps < r``, then ``rho_N = eps``;
  if a scenario has ``eps >= r``, (27) at ``j = N`` is the binding one).

Robust baseline (controller ``"robust"``), in the spirit of [34] (restricted constraints)
---------------------------------------------------------------------------------------
The paper does not state it; this is the standard restricted-constraint form.
Per Sec. VI: input set ``U`` (``alpha = v/a``, ``c = 1``), no state constraint (27),
no compensation.  Every state constraint of the prediction is tightened by the
reachable-error bound of the open-loop prediction at its prediction time ``s``:
since ``d_v`` enters (3) only through ``B2 = [cos, sin, 0]^T``, the heading is not
affected and, under the same input, ``||p_f - p~_f||(s) <= int_0^s |d_v| <= eta s``;
``||p_rf||`` is invariant under the rotation, so the bound on the tracking error is
``beta(s) = eta s`` (exact, sharper than the Grönwall bound ``(eta/a)(e^{a s} - 1)``
of Lemma 2).  With (27) removed the only state constraint is the terminal set,
so the problem imposes ``||p_rf(t_k + T)|| <= eps - eta T``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.mpc.transcription import (
    INTEGRATORS,
    QUADRATURES,
    body_error,
    nodes_flow,
    quadrature_weights,
    reference_offset,
    running_cost,
)

if TYPE_CHECKING:
    from drmpc_verify.paper.terminal import Problem1Constants
    from drmpc_verify.scenario import Scenario

__all__ = [
    "STATE_CONSTRAINT_NODES",
    "TranscriptionOptions",
    "StageProblem",
    "problem1",
    "robust_problem",
    "piece_cost",
    "terminal_function",
]

STATE_CONSTRAINT_NODES = ("grid", "substeps")
BIG = 1e20  # stands for an infinite bound inside the Newton solver


def problem1(
    scenario: Scenario, constants: Problem1Constants, opts: TranscriptionOptions | None = None
) -> StageProblem:
    """Problem 1 (23)-(28) as a :class:`StageProblem` (see the module docstring).

    Raises
    ------
    ScenarioError
        If ``r <= 0`` (then (27) and Lemma 1's region are empty) or ``varrho >= a``.
    """
    opts = opts or TranscriptionOptions()
    a = scenario.robot.a
    vrho, r, eps = constants.varrho, constants.r, constants.eps
    if not (0.0 <= vrho < a):
        raise ScenarioError("varrho", vrho, f"0 <= varrho < robot.a = {a!r}", "(26)")
    if not r > 0:
        raise ScenarioError(
            "r", r, "> 0 (r = (a - varrho)(1 - lambda_r)/sqrt(k1^2 + k2^2))", "Problem 1"
        )
    if not eps > 0:
        raise ScenarioError("eps", eps, "> 0", "(28)")
    if constants.tightening == "shift":
        shift, c_in = vrho, 1.0
    else:
        shift, c_in = 0.0, 1.0 - vrho / a
    rho_N = min(eps, r)
    return _chain_problem(
        "problem1",
        scenario,
        opts,
        alpha_shift=shift,
        c_input=c_in,
        state_radius=r,
        terminal_radius=rho_N,
        terminal_row="terminal(28)",
        info={
            "input_set": f"tightened-{constants.tightening}",
            "input_shift": shift,
            "input_level": c_in,
            "state_constraint": True,
            "r": r,
            "eps": eps,
            "terminal_radius": rho_N,
            "varrho": vrho,
        },
    )


def robust_problem(
    scenario: Scenario, constants: Problem1Constants, opts: TranscriptionOptions | None = None
) -> StageProblem:
    """Restricted-constraint robust MPC in the spirit of [34] (see the module docstring).

    Raises
    ------
    ScenarioError
        If the tightened terminal radius ``eps - eta T`` is not positive.
    """
    opts = opts or TranscriptionOptions()
    eps = constants.eps
    eta, T = scenario.disturbance.eta, scenario.horizon.T
    radius = eps - eta * T
    if not radius > 0:
        raise ScenarioError(
            "eps",
            eps,
            f"> eta T = {eta * T!r} so that the restricted terminal set "
            "||p_rf(t_k+T)|| <= eps - eta T is not empty",
            "robust MPC [34]",
        )
    return _chain_problem(
        "robust",
        scenario,
        opts,
        alpha_shift=0.0,
        c_input=1.0,
        state_radius=None,
        terminal_radius=radius,
        terminal_row="terminal(restricted)",
        info={
            "input_set": "U",
            "input_shift": 0.0,
            "input_level": 1.0,
            "state_constraint": False,
            "eps": eps,
            "terminal_radius": radius,
            "tightening_rate": eta,
            "reachable_error_bound": "beta(s) = eta s",
        },
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class TranscriptionOptions:
    """How the continuous-time problem is discretised (see :mod:`.transcription`)."""

    integrator: str = "exact"
    quadrature: str = "simpson"
    substeps: int = 2
    state_constraint: str = "grid"
    objective_scale: float = 100.0

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise OptionError("integrator", self.integrator, list(INTEGRATORS))
        if self.quadrature not in QUADRATURES:
            raise OptionError("quadrature", self.quadrature, list(QUADRATURES))
        if self.state_constraint not in STATE_CONSTRAINT_NODES:
            raise OptionError(
                "state_constraint", self.state_constraint, list(STATE_CONSTRAINT_NODES)
            )
        if (
            isinstance(self.substeps, bool)
            or not isinstance(self.substeps, int)
            or self.substeps < 1
        ):
            raise OptionError("substeps", self.substeps, "an integer >= 1")
        if self.quadrature == "simpson" and self.substeps % 2:
            raise OptionError("substeps", self.substeps, "an even integer for quadrature 'simpson'")
        if not (math.isfinite(self.objective_scale) and self.objective_scale > 0):
            raise OptionError("objective_scale", self.objective_scale, "a finite number > 0")

    def to_dict(self) -> dict[str, Any]:
        """The options by name, JSON-safe."""
        return asdict(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class StageProblem:
    """A chain-structured OCP (see the module docstring).

    Attributes
    ----------
    stage : casadi.Function
        ``(x[3], u[2], xr[3], s) -> (F[3], L, h[nh])``; ``s = j delta`` is the stage's
        time offset inside the horizon.
    terminal : casadi.Function
        ``(x[3], xr[3]) -> (L_N, h_N[nhN])``.
    lbh, ubh : (nh, N) ndarray
        Bounds of the stage rows (``-inf`` allowed).
    lbN, ubN : (nhN,) ndarray
    row_names : tuple of str
        What each stage row is, e.g. ``("input+", "input-", "state")``.
    """

    name: str
    N: int
    delta: float
    T: float
    stage: Any
    terminal: Any
    lbh: np.ndarray
    ubh: np.ndarray
    lbN: np.ndarray
    ubN: np.ndarray
    row_names: tuple[str, ...]
    terminal_row_names: tuple[str, ...]
    sigma: float
    options: TranscriptionOptions
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def nh(self) -> int:
        return int(self.lbh.shape[0])

    @property
    def nhN(self) -> int:
        return int(self.lbN.shape[0])

    @property
    def offsets(self) -> np.ndarray:
        return np.arange(self.N) * self.delta

    # ------------------------------------------------------------------ NLP for nlpsol
    def nlp(self, *, gap_sign: float = 1.0) -> tuple[dict[str, Any], dict[str, Any]]:
        """The problem as an SX NLP for ``nlpsol``, variables and rows ordered stage-wise.

        Variables ``w = [x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N]``; rows
        ``[gap_0, (x_0 - xi0), h_0, gap_1, h_1, ..., gap_{N-1}, h_{N-1}, h_N]`` with
        ``gap_j = gap_sign (x_{j+1} - F(x_j, u_j))`` (fatrop wants ``+1``, hpipm ``-1``).
        Parameters ``p = [xi0, xr]``.  Returns ``(nlp, meta)``, ``meta`` holding
        bounds, the equality flags and index maps.
        """
        import casadi as ca

        N, nh = self.N, self.nh
        X = [ca.SX.sym(f"x{j}", 3) for j in range(N + 1)]
        U = [ca.SX.sym(f"u{j}", 2) for j in range(N)]
        xi0 = ca.SX.sym("xi0", 3)
        xr = ca.SX.sym("xr", 3)
        w, g, lbg, ubg, eq = [], [], [], [], []
        f = 0
        idx_gap, idx_h = [], []
        row = 0
        for j in range(N):
            w += [X[j], U[j]]
            F, L, h = self.stage(X[j], U[j], xr, float(j * self.delta))
            f += L
            g.append(gap_sign * (X[j + 1] - F))
            lbg += [0.0] * 3
            ubg += [0.0] * 3
            eq += [True] * 3
            idx_gap.append(np.arange(row, row + 3))
            row += 3
            if j == 0:
                g.append(X[0] - xi0)
                lbg += [0.0] * 3
                ubg += [0.0] * 3
                eq += [True] * 3
                idx_x0 = np.arange(row, row + 3)
                row += 3
            g.append(h)
            lbg += list(self.lbh[:, j])
            ubg += list(self.ubh[:, j])
            eq += [False] * nh
            idx_h.append(np.arange(row, row + nh))
            row += nh
        w.append(X[N])
        LN, hN = self.terminal(X[N], xr)
        f += LN
        g.append(hN)
        lbg += list(self.lbN)
        ubg += list(self.ubN)
        eq += [False] * self.nhN
        idx_hN = np.arange(row, row + self.nhN)
        nlp = {
            "x": ca.vertcat(*w),
            "p": ca.vertcat(xi0, xr),
            "f": self.sigma * f,
            "g": ca.vertcat(*g),
        }
        meta = {
            "lbg": np.array(lbg, float),
            "ubg": np.array(ubg, float),
            "equality": eq,
            "idx_gap": np.array(idx_gap),
            "idx_x0": idx_x0,
            "idx_h": np.array(idx_h),
            "idx_hN": idx_hN,
            "gap_sign": gap_sign,
        }
        return nlp, meta


def _stage_functions(
    scenario: Scenario,
    opts: TranscriptionOptions,
    *,
    alpha_shift: float,
    state_radius: float | None,
    terminal_radius: float,
) -> tuple:
    """Build the SX stage and terminal functions shared by Problem 1 and the robust baseline."""
    import casadi as ca

    a, rho = scenario.robot.a, scenario.robot.rho
    b = scenario.robot.b
    delta, T = scenario.horizon.delta, scenario.horizon.T
    M = opts.substeps
    x = ca.SX.sym("x", 3)
    u = ca.SX.sym("u", 2)
    xr = ca.SX.sym("xr", 3)
    s = ca.SX.sym("s")
    h = delta / M
    xs = nodes_flow(x, u, delta, M, rho, opts.integrator)
    L, refs = piece_cost(scenario, opts, xs, u, xr, s, [i * h for i in range(M + 1)])
    alpha = (u[0] + alpha_shift) / a
    beta = u[1] / b
    rows = [alpha + beta, alpha - beta]
    names = ["input(alpha+beta)", "input(alpha-beta)"]
    if state_radius is not None:
        p0, _ = body_error(x, refs[0])
        rows.append(ca.sumsqr(p0) * (s / (state_radius * T)) ** 2)
        names.append("state(27)@grid")
        if opts.state_constraint == "substeps":
            for i in range(1, M):
                pi_, _ = body_error(xs[i], refs[i])
                rows.append(ca.sumsqr(pi_) * ((s + i * h) / (state_radius * T)) ** 2)
                names.append(f"state(27)@substep{i}")
    stage = ca.Function(
        "stage",
        [x, u, xr, s],
        [xs[-1], L, ca.vertcat(*rows)],
        ["x", "u", "xr", "s"],
        ["F", "L", "h"],
    )
    return stage, terminal_function(scenario, terminal_radius), tuple(names)


def piece_cost(
    scenario: Scenario,
    opts: TranscriptionOptions,
    xs: list[Any],
    u: Any,
    xr: Any,
    s: Any,
    node_offsets: list[float],
) -> tuple[Any, list[Any]]:
    """The running part of the cost (10) over one piece by the quadrature of ``opts``.

    ``xs[i]`` is the state at the node ``t_k + s + node_offsets[i]`` (``s`` symbolic: the
    piece's offset in the horizon), ``u`` the piece's input, ``xr = xi_r(t_k)``; the
    reference at the nodes is the closed form of (1) with a symbolic offset.  Returns the
    cost (SX) and the reference at the nodes.
    """
    sc = scenario
    wts = quadrature_weights(opts.quadrature, opts.substeps, sc.horizon.delta)
    vr, wr = sc.reference.vr, sc.reference.wr
    L = 0
    refs = []
    for i, off in enumerate(node_offsets):
        ref_i = _reference_symbolic(xr, s + off, vr, wr)
        refs.append(ref_i)
        L += wts[i] * running_cost(xs[i], u, ref_i, sc.weights.P, sc.weights.Q, vr, sc.robot.rho)
    return L, refs


def terminal_function(
    scenario: Scenario, radius: float, name: str = "terminal", *, xr: Any = None
) -> Any:
    """``(x, xr) -> (L_N, h_N)``: the terminal cost of (10) and the terminal row
    ``||p_rf(t_k + T)||^2 / radius^2 <= 1`` ((28) for Problem 1 and the min-max baseline).

    ``xr``: the SX symbol to use for ``xi_r(t_k)`` (default a new one).  Called with that
    same symbol, CasADi reuses the nodes that depend on it alone (the reference at
    ``t_k + T``) instead of evaluating them again.
    """
    import casadi as ca

    sc = scenario
    x = ca.SX.sym("x", 3)
    xr = ca.SX.sym("xr", 3) if xr is None else xr
    pN, _ = body_error(x, reference_offset(xr, sc.horizon.T, sc.reference.vr, sc.reference.wr))
    return ca.Function(
        name, [x, xr], [0.5 * ca.sumsqr(pN), ca.sumsqr(pN) / radius**2], ["x", "xr"], ["L", "h"]
    )


def _reference_symbolic(xr: Any, s: Any, vr: float, wr: float) -> Any:
    """Closed-form reference (1) at ``t_k + s`` for a symbolic offset ``s``."""
    import casadi as ca

    from drmpc_verify.mpc.transcription import sinc

    half = wr * s / 2
    S = sinc(half)
    m = xr[2] + half
    return ca.vertcat(
        xr[0] + vr * s * S * ca.cos(m), xr[1] + vr * s * S * ca.sin(m), xr[2] + wr * s
    )


def _bounds(N: int, nh_input: int, n_state: int, c_input: float) -> tuple[np.ndarray, np.ndarray]:
    lb = np.vstack([np.full((nh_input, N), -c_input), np.full((n_state, N), -np.inf)])
    ub = np.vstack([np.full((nh_input, N), c_input), np.full((n_state, N), 1.0)])
    return lb, ub


def _chain_problem(
    name: str,
    scenario: Scenario,
    opts: TranscriptionOptions,
    *,
    alpha_shift: float,
    c_input: float,
    state_radius: float | None,
    terminal_radius: float,
    terminal_row: str,
    info: dict[str, Any],
) -> StageProblem:
    """The :class:`StageProblem` with input rows ``|alpha +- beta| <= c_input`` (26) or (2),
    the state rows (27) if ``state_radius`` is given and the terminal row of radius
    ``terminal_radius`` (28)."""
    stage, term, names = _stage_functions(
        scenario,
        opts,
        alpha_shift=alpha_shift,
        state_radius=state_radius,
        terminal_radius=terminal_radius,
    )
    N = scenario.horizon.N
    lb, ub = _bounds(N, 2, len(names) - 2, c_input)
    return StageProblem(
        name=name,
        N=N,
        delta=scenario.horizon.delta,
        T=scenario.horizon.T,
        stage=stage,
        terminal=term,
        lbh=lb,
        ubh=ub,
        lbN=np.array([-np.inf]),
        ubN=np.array([1.0]),
        row_names=names,
        terminal_row_names=(terminal_row,),
        sigma=opts.objective_scale,
        options=opts,
        info=info,
    )
