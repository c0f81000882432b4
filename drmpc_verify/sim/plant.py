"""True follower (3) and disturbance observer (14) or (19), integrated together.

Over one sampling interval ``[t_k, t_k + delta)`` with the applied input held:

* state ``X = [xi_f (3), z (1 for DOB (14), 2m for DOB (19)), I (1)]``;
* ``xi_f' = B1(theta) u + B2(theta) d_v(t)`` (3);
* DOB (14): ``z1' = -l1(xi) [B2 (q1 + z1) + B1 u]``, ``dhat_v = z1 + q1(xi)`` (16);
* DOB (19): ``z2' = (W - l2 B2 C) z2 + W q2 - l2 (B2 C q2 + B1 u)``,
  ``dhat = z2 + q2(xi)``, ``dhat_v = C dhat`` (21);
* ``I' = |e_dv|``, ``e_dv = d_v - dhat_v``, so ``I(t_{k+1}) = int_{t_k}^{t_{k+1}} |e_dv|``
  (``I`` restarts at 0 every interval).

The observer sees the applied input (Algorithm 1, step 4) and runs in every
configuration (only ``"drmpc"`` feeds its estimate back).

Compensation (ambiguity D, :class:`~drmpc_verify.scenario.Reading`): ``"held"`` integrates
with the applied input ``u = u* - [dhat_v(t_k), 0]`` given (held over the step);
``"continuous"`` is given ``u*`` and applies ``v = v* - dhat_v(t)`` with the observer's
current estimate inside every RK4 stage; ``"predictive"`` is given ``u*`` and the samples
``c(tau) = C e^{W (tau - t_k)} dhat(t_k)`` at the stage times (an extra input of ``step``)
and applies ``v = v* - c(tau)``.

Integrator (stated): classical fixed-step RK4 with ``substeps`` steps per interval
(default 40, ``h = delta/40 = 1.25 ms`` for the paper's ``delta``), one CasADi Function
per interval, compiled to C (cached, :mod:`drmpc_verify.mpc.compile`; the CasADi VM if
no compiler).  ``d_v`` enters as samples at the RK4 stage times ``t_k + i h/2``,
``i = 0..2 substeps`` (so any Python signal can be used).  Measured against SciPy
``solve_ivp`` (DOP853, ``rtol = 1e-13``) over one interval of the paper's fastest
turn (``w = -3.25 rad/s``): state error ``2.4e-9`` with 20 substeps, ``1.5e-10`` with 40
(fourth order; the error sits in the observer state ``z``, which is
``O(L1 |p_f|)`` and cancels against ``q(xi)`` in ``dhat_v = z + q``).  The test suite
checks ``1e-9`` against ``rtol = 1e-10``.  ``max |e_dv|`` is taken over the
``substeps + 1`` RK4 step points of the interval.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.paper.observers import design_observer

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = ["Plant", "build_plant", "plant_rhs_numpy"]


def _obs_terms(xi: Any, L: Any, xp: Any) -> tuple[Any, Any]:
    """``s(xi) = x cos th + y sin th`` and its gradient ``[cos, sin, y cos - x sin]``."""
    c, s = xp.cos(xi[2]), xp.sin(xi[2])
    return xi[0] * c + xi[1] * s, (c, s, xi[1] * c - xi[0] * s)


def plant_rhs_numpy(scenario: Scenario) -> Any:
    """Right-hand side ``f(t, X, u, d)`` of ``[xi, z, I]`` in NumPy (the tests' reference)."""
    design = design_observer(scenario.observer)
    rho = scenario.robot.rho

    def f(t: float, X: np.ndarray, u: np.ndarray, d: float) -> np.ndarray:
        return _rhs_np(X, u, d, design, rho)

    return f


def _rhs_np(X: np.ndarray, u: np.ndarray, d: float, design: Any, rho: float) -> np.ndarray:
    xi = X[:3]
    v, w = u
    th = xi[2]
    c, s = np.cos(th), np.sin(th)
    dxi = np.array([(v + d) * c - rho * w * s, (v + d) * s + rho * w * c, w])
    sig, (g0, g1, g2) = _obs_terms(xi, None, np)
    b1u = np.array([c * v - rho * s * w, s * v + rho * c * w, w])
    grad = np.array([g0, g1, g2])
    ot = design.type
    z = X[3 : 3 + ot.state_size(design)]
    b2 = np.array([c, s, 0.0])
    dz = ot.rhs(design, z, sig, grad, b2, b1u)
    dhat = ot.estimate(design, z, sig)
    return np.array([*dxi, *np.atleast_1d(dz), abs(d - dhat)])


@dataclass(frozen=True, slots=True, kw_only=True)
class Plant:
    """Compiled one-interval integrator; see the module docstring."""

    kind: str
    nz: int
    substeps: int
    delta: float
    step: Any  # Function (X0[n], u[2], dsamp[2M+1] (, csamp[2M+1])) -> (X1, maxabs_e, dhat_end)
    dhat_fun: Any  # Function (X[n]) -> dhat_v
    init_z: Any  # callable xi0 -> z(t0) = -q(xi0)
    compiled: str = "n/a"
    compensation: str = "held"
    dhat_vec_fun: Any = None  # DOB (19): Function (X[n]) -> dhat (2m), for "predictive"

    @property
    def n(self) -> int:
        return 3 + self.nz + 1

    def sample_times(self, t0: float) -> np.ndarray:
        """RK4 stage times of the interval starting at ``t0`` (length ``2 substeps + 1``)."""
        return t0 + np.arange(2 * self.substeps + 1) * (self.delta / (2 * self.substeps))

    def to_dict(self) -> dict[str, Any]:
        return {
            "integrator": "RK4 (fixed step)",
            "substeps": self.substeps,
            "h": self.delta / self.substeps,
            "observer": self.kind,
            "compiled": self.compiled,
            "disturbance_samples": "RK4 stage times t_k + i h/2",
            "compensation": self.compensation,
        }


def build_plant(
    scenario: Scenario,
    *,
    substeps: int = 40,
    compile: bool | str = True,
    compensation: str = "held",
) -> Plant:
    """Build the (compiled) plant + observer integrator for ``scenario``.

    Parameters
    ----------
    compensation : {"held", "continuous", "predictive"}
        How ``step`` applies the compensation (module docstring); ``"held"`` for
        controllers without (30) (they pass ``u = u*`` and get no compensation).
    """
    import casadi as ca

    from drmpc_verify.mpc.compile import compile_function
    from drmpc_verify.scenario import check_compensation

    check_compensation(compensation, scenario.observer.kind)
    design = design_observer(scenario.observer)
    delta = scenario.horizon.delta
    ot = design.type
    nz = ot.state_size(design)
    n = 3 + nz + 1
    u = ca.SX.sym("u", 2)
    rhs, dhat_of = _plant_model(design, scenario.robot.rho, compensation, u)
    M = int(substeps)
    step = _interval_function(
        rhs,
        dhat_of,
        u,
        n=n,
        M=M,
        h=delta / M,
        predictive=compensation == "predictive",
        name=f"drmpc_plant_{design.kind}_{M}"
        + ("" if compensation == "held" else f"_{compensation}"),
    )
    step, how = compile_function(step, enable=compile)
    X = ca.SX.sym("X", n)
    dhat_fun = ca.Function("dhat", [X], [dhat_of(X)])
    dhat_vec_fun = None
    sig_X, _ = _obs_terms(X[:3], None, ca)
    dhat_vec = ot.casadi_state_estimate(design, X[3 : 3 + nz], sig_X)
    if dhat_vec is not None:  # the estimate of the exosystem state, dhat = z2 + q2(xi) (19), (21)
        dhat_vec_fun = ca.Function("dhat_vec", [X], [dhat_vec])

    def init_z(xi0: Any) -> np.ndarray:
        xi0 = np.asarray(xi0, dtype=float)
        sig = xi0[0] * np.cos(xi0[2]) + xi0[1] * np.sin(xi0[2])
        return ot.initial_state(design, sig)

    return Plant(
        kind=design.kind,
        nz=nz,
        substeps=M,
        delta=delta,
        step=step,
        dhat_fun=dhat_fun,
        init_z=init_z,
        compiled=how,
        compensation=compensation,
        dhat_vec_fun=dhat_vec_fun,
    )


def _plant_model(design: Any, rho: float, compensation: str, u: Any) -> tuple[Any, Any]:
    """``rhs(X, d_v, c)`` of ``[xi_f, z, I]`` (module docstring) with the input ``u`` (a
    symbol) and the compensation applied as ``compensation`` says, and ``dhat_of(X)``."""
    import casadi as ca

    ot = design.type
    nz = ot.state_size(design)

    def dhat_of(Xs: Any) -> Any:
        sig, _ = _obs_terms(Xs[:3], None, ca)
        return ot.casadi_estimate(design, Xs[3 : 3 + nz], sig)

    def rhs(Xs: Any, dd: Any, cc: Any = None) -> Any:
        xi = Xs[:3]
        v, w = u[0], u[1]
        if compensation == "continuous":
            v = v - dhat_of(Xs)  # (30) with dhat_v(t) applied continuously
        elif compensation == "predictive":
            v = v - cc  # (30) with C e^{W (t - t_k)} dhat(t_k)
        c, s = ca.cos(xi[2]), ca.sin(xi[2])
        dxi = ca.vertcat((v + dd) * c - rho * w * s, (v + dd) * s + rho * w * c, w)
        sig, (g0, g1, g2) = _obs_terms(xi, None, ca)
        grad = ca.horzcat(g0, g1, g2)
        b1u = ca.vertcat(c * v - rho * s * w, s * v + rho * c * w, w)
        b2 = ca.vertcat(c, s, 0)
        dz = ot.casadi_rhs(design, Xs[3 : 3 + nz], sig, grad, b2, b1u)
        e = dd - dhat_of(Xs)
        return ca.vertcat(dxi, dz, ca.fabs(e))

    return rhs, dhat_of


def _interval_function(
    rhs: Any, dhat_of: Any, u: Any, *, n: int, M: int, h: float, predictive: bool, name: str
) -> Any:
    """``step(X0, u, d_samples (, c_samples)) -> (X1, max |e_dv|, dhat_v(X1))``: one RK4
    substep as a function (:func:`rk4_step`), folded over the ``M`` substeps of an interval
    (compact compiled code); ``max |e_dv|`` over the substeps' ends and the start."""
    import casadi as ca

    Xs = ca.SX.sym("Xs", n)
    d3 = ca.SX.sym("d3", 3)
    us = ca.SX.sym("us", 2)
    c3 = ca.SX.sym("c3", 3)
    Xn = rk4_step(rhs, Xs, h, d3, c3)
    ins = [Xs, d3, c3, u] if predictive else [Xs, d3, u]
    sub = ca.Function("rk4_substep", ins, [Xn, ca.fabs(d3[2] - dhat_of(Xn))])
    ins_u = [Xs, d3, c3, us] if predictive else [Xs, d3, us]
    sub = ca.Function("rk4_substep_u", ins_u, sub(*ins_u))
    fold = sub.mapaccum("rk4_fold", M, [0], [0])
    X0 = ca.MX.sym("X0", n)
    um = ca.MX.sym("u", 2)
    ds = ca.MX.sym("ds", 2 * M + 1)
    if predictive:
        cs = ca.MX.sym("cs", 2 * M + 1)
        Xall, eall = fold(X0, stage_samples(ds, M), stage_samples(cs, M), um)
    else:
        Xall, eall = fold(X0, stage_samples(ds, M), um)
    Xc = Xall[:, -1]
    emax = ca.fmax(ca.fabs(ds[0] - dhat_of(X0)), ca.mmax(eall))
    return ca.Function(
        name, [X0, um, ds, cs] if predictive else [X0, um, ds], [Xc, emax, dhat_of(Xc)]
    )


def rk4_step(rhs: Any, X: Any, h: Any, d3: Any, c3: Any = None) -> Any:
    """One classical RK4 step of ``X' = rhs(X, d (, c))``, the inputs sampled at the start,
    the midpoint (twice) and the end of the step: ``d3 = [d(t), d(t + h/2), d(t + h)]``."""
    args = [(d3[i],) if c3 is None else (d3[i], c3[i]) for i in (0, 1, 2)]
    k1 = rhs(X, *args[0])
    k2 = rhs(X + h / 2 * k1, *args[1])
    k3 = rhs(X + h / 2 * k2, *args[1])
    k4 = rhs(X + h * k3, *args[2])
    return X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def stage_samples(v: Any, M: int) -> Any:
    """The ``2M + 1`` samples ``v`` at the RK4 stage times of ``M`` steps as a 3 x M matrix:
    row ``j`` holds the start, midpoint and end sample of step ``j``."""
    import casadi as ca

    return ca.vertcat(v[0 : 2 * M : 2].T, v[1 : 2 * M : 2].T, v[2 : 2 * M + 1 : 2].T)
