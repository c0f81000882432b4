"""The closed loop with implementation effects: :func:`simulate_effects`.

:func:`drmpc_verify.sim.simulate` comes here when the scenario's ``[implementation]``
table turns an effect on (:mod:`drmpc_verify.implementation` states the models); with
every effect off it never does, so the paper's loop is untouched.  The true follower (3)
is integrated with the disturbance; the OCP and the DOB see what the real ones would see:

* at ``t_k`` the OCP is solved from the *measured* pose ``y_k = xi_f(t_k) + n`` (noise);
* the command ``u*(t_k|t_k)`` reaches the robot at ``t_k + tau`` (delay); the robot then
  applies (30) with its current DOB estimate and holds it until the next command arrives
  (zero input before the first one);
* the input goes through the wheels (saturation, quantisation) before it reaches (3);
* the DOB is fed the measured pose and the input the wheels actually apply; it runs in
  continuous time (integrated with the plant, its pose input held per noise frame) or at its
  own rate (forward Euler, or the exact solution with pose and input held).

Each sampling interval is split at the instants where something changes (a command
arrives, the DOB samples, a noise frame begins); every piece is integrated by RK4 with
``substeps`` steps (one CasADi function, compiled to C like the plant's).  Events at one
instant are processed in the order: DOB sample, OCP solve (at ``t_k``), command arrival.

Recorded in ``SimulationResult.implementation`` (``K`` steps):

================  ==========  ======================================================
name              shape       meaning
================  ==========  ======================================================
xi_measured       (K+1, 3)    the pose the OCP was given at ``t_k`` (true + noise)
noise             (K+1, 3)    ``xi_measured - xi_f``
u_command         (K, 2)      (30) formed on arrival of the command of ``t_k``,
                              before the wheels (NaN if it arrives after the end)
wheel_speeds      (K, 2)      ``[v_R, v_L]`` of that command after the wheels
u_plant_start     (K, 2)      the input the plant receives just after ``t_k``
u_plant_end       (K, 2)      the input the plant receives just before ``t_{k+1}``
dob_updates       (K,)        DOB samples taken in ``[t_k, t_{k+1})`` (0: continuous)
================  ==========  ======================================================

``u_applied[k]`` is the wheels' version of the command of ``t_k`` (``u_command`` after
the wheels); ``dhat[k]`` is the estimate the robot holds at ``t_k`` (after a DOB sample
at ``t_k``); ``int_abs_e_dv`` / ``max_abs_e_dv`` use the implemented estimate;
``int_abs_residual_dv`` is ``int |d_v + v_plant - v*(t_k|t_k)|`` over the step (the
linear-velocity mismatch the plan does not know about; Simpson on the RK4 stage times).

An implementation can destabilise the loop (e.g. a DOB sampled too slowly): a run stops
(``termination`` says so) when the follower is farther from the reference than
``max(1 m, 10 x`` the initial distance``)``.
"""

from __future__ import annotations

import functools
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.paper.observers import ObserverDesign, design_observer, observer_type
from drmpc_verify.sim import steps
from drmpc_verify.sim.assemble import assemble

if TYPE_CHECKING:
    from drmpc_verify.implementation import Implementation
    from drmpc_verify.scenario import Scenario
    from drmpc_verify.sim.result import SimulationResult

__all__ = [
    "simulate_effects",
    "wheels",
    "noise_frames",
    "DiscreteDob",
    "build_segment",
]

_EPS_T = 1e-9  # relative tolerance when instants are compared (in units of delta)


def simulate_effects(loop: steps.Loop) -> SimulationResult:
    """Closed loop of Algorithm 1 with the scenario's implementation effects (module docstring)."""
    return _EffectsLoop(loop).execute()


# --------------------------------------------------------------------------- wheels
def wheels(
    u: Any, rho: float, limit: float | None, step: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Wheel-level actuation of ``u = [v, w]``.

    Wheel speeds ``v_R = v + rho w``, ``v_L = v - rho w`` are saturated at ``+-limit`` and
    rounded to the nearest multiple of ``step`` (toward zero if rounding would pass the
    limit); returns ``(u_out, [v_R, v_L])`` with ``u_out = [(v_R + v_L)/2, (v_R - v_L)/(2 rho)]``.
    """
    v, w = float(u[0]), float(u[1])
    ws = np.array([v + rho * w, v - rho * w])
    if limit is None and not (step is not None and step > 0):
        return np.array([v, w]), ws
    if limit is not None:
        ws = np.clip(ws, -limit, limit)
    if step is not None and step > 0:
        q = np.round(ws / step)
        if limit is not None:
            qmax = math.floor(limit / step * (1 + 1e-12))
            q = np.clip(q, -qmax, qmax)
        ws = q * step
    return np.array([0.5 * (ws[0] + ws[1]), (ws[0] - ws[1]) / (2.0 * rho)]), ws


# --------------------------------------------------------------------------- noise
def noise_frames(impl: Implementation, duration: float) -> np.ndarray:
    """Noise of every motion-capture frame over ``[0, duration]``: ``(J, 3)``, frame ``j`` at ``j / rate``.

    White: i.i.d. normal; band-limited: the stationary first-order Gauss-Markov process
    ``n_{j+1} = a n_j + sqrt(1 - a^2) std w_j``, ``a = exp(-2 pi cutoff / rate)``.  Seeded by
    ``implementation.seed`` (NumPy ``default_rng``).
    """
    nz = impl.noise
    J = int(math.floor(duration * nz.rate * (1 + 1e-12))) + 2
    std = np.asarray(nz.std, dtype=float)
    rng = np.random.default_rng(impl.seed)
    w = rng.standard_normal((J, 3))
    if nz.model == "white":
        return w * std
    a = math.exp(-2.0 * math.pi * float(nz.cutoff) / nz.rate)  # type: ignore[arg-type]
    out = np.empty((J, 3))
    out[0] = w[0]
    c = math.sqrt(1.0 - a * a)
    for j in range(1, J):
        out[j] = a * out[j - 1] + c * w[j]
    return out * std


# --------------------------------------------------------------------------- discrete DOB
class DiscreteDob:
    """DOB (14) or (19) sampled at period ``h``: forward Euler or exact ZOH.

    ``z' = f(z, xi, u)`` of (14)/(19) is affine in ``z`` with the constant matrix
    ``A = -l B2``: ``-L1`` for (14) (``l1 B2 = L1``) and ``W - L C`` for (19)
    (``l2 B2 = L``); ``f = A z + b(xi, u)``.  Euler: ``z+ = z + h f``; ZOH: ``z+ = e^{Ah} z +
    (int_0^h e^{As} ds) b`` (one matrix exponential of the augmented matrix, SciPy).  The
    estimate is ``dhat_v = C (z + q(y))`` at the sample's measured pose ``y``.

    Notes
    -----
    Implements (14), (16) and (19), (21) sampled; Algorithm 1, step 1 initialises
    ``z(t0) = -q(y(t0))``.
    """

    def __init__(self, scenario: Scenario, h: float, method: str) -> None:
        from scipy.linalg import expm

        d = design_observer(scenario.observer)
        self.design, self.type = d, d.type
        self.rho = scenario.robot.rho
        self.kind = d.kind
        self.h, self.method = float(h), method
        self.A = np.asarray(d.type.error_matrix(d), dtype=float)  # -l B2: (15) or (22)
        n = self.A.shape[0]
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = self.A
        M[:n, n:] = np.eye(n)
        E = expm(M * self.h)
        self.Phi, self.Gamma = E[:n, :n], E[:n, n:]
        self.z = np.zeros(n)

    def _terms(self, y: np.ndarray) -> tuple[float, np.ndarray, float, float]:
        c, s = math.cos(y[2]), math.sin(y[2])
        return y[0] * c + y[1] * s, np.array([c, s, y[1] * c - y[0] * s]), c, s

    def init(self, y: np.ndarray) -> None:
        """``z(t0) = -q(y(t0))`` (Algorithm 1, step 1)."""
        sig, *_ = self._terms(y)
        self.z = np.asarray(self.type.initial_state(self.design, sig), dtype=float)

    def estimate(self, y: np.ndarray) -> float:
        """``dhat_v = C (z + q(y))`` at the measured pose ``y``."""
        sig, *_ = self._terms(y)
        return float(self.type.estimate(self.design, self.z, sig))

    def f(self, z: np.ndarray, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Right-hand side of (14) / (19) at the measured pose ``y`` and the input ``u``."""
        sig, grad, c, s = self._terms(y)
        b1u = np.array([c * u[0] - self.rho * s * u[1], s * u[0] + self.rho * c * u[1], u[1]])
        b2 = np.array([c, s, 0.0])
        return np.atleast_1d(self.type.rhs(self.design, z, sig, grad, b2, b1u))

    def advance(self, y: np.ndarray, u: np.ndarray) -> None:
        if self.method == "euler":
            self.z = self.z + self.h * self.f(self.z, y, u)
        else:
            b = self.f(np.zeros_like(self.z), y, u)  # f = A z + b
            self.z = self.Phi @ self.z + self.Gamma @ b


# --------------------------------------------------------------------------- segment integrator
@functools.lru_cache(maxsize=8)
def _segment_cached(key: tuple) -> tuple[Any, int]:
    kind, L1, L, W, C, rho, M, continuous = key
    return _build_segment(kind, L1, L, W, C, rho, M, continuous)


def build_segment(scenario: Scenario, *, substeps: int, continuous_dob: bool) -> tuple[Any, int]:
    """RK4 integrator of (3) (+ the continuous DOB with a held pose offset) over one piece.

    Returns ``(F, n)``: ``F(X[n], u[2], noise[3], dhat[1], dsamp[2M+1], h) -> (X+, max|e|,
    dhat+)`` with ``X = [xi, z (continuous DOB only), I]``, ``I' = |d_v - dhat_v|``; the DOB
    sees ``xi + noise``; a sampled DOB's estimate enters as ``dhat`` (held).
    """
    d = design_observer(scenario.observer)
    key = (
        d.kind,
        None if d.L1 is None else float(d.L1),
        None if d.L is None else tuple(float(x) for x in d.L),
        None if d.W is None else tuple(map(tuple, np.asarray(d.W, dtype=float).tolist())),
        None if d.C is None else tuple(float(x) for x in d.C),
        float(scenario.robot.rho),
        int(substeps),
        bool(continuous_dob),
    )
    return _segment_cached(key)


def _build_segment(kind, L1, L, W, C, rho, M, continuous) -> tuple[Any, int]:  # noqa: ANN001
    import casadi as ca

    from drmpc_verify.mpc.compile import compile_function
    from drmpc_verify.sim.plant import rk4_step, stage_samples

    ot = observer_type(kind)
    design = ObserverDesign(  # the observer as the cache key holds it
        kind=kind,
        L1=L1,
        W=None if W is None else np.array(W, dtype=float),
        C=None if C is None else np.array(C, dtype=float),
        L=None if L is None else np.array(L, dtype=float),
        gain_source="cache key",
        requested_poles=(),
        achieved_poles=(),
    )
    nz = ot.state_size(design) if continuous else 0
    n = 3 + nz + 1
    Xs = ca.SX.sym("X", n)
    u = ca.SX.sym("u", 2)
    nv = ca.SX.sym("noise", 3)
    dh = ca.SX.sym("dh", 1)
    hs = ca.SX.sym("h", 1)
    d3 = ca.SX.sym("d3", 3)

    def terms(xi: Any) -> tuple[Any, Any]:
        c, s = ca.cos(xi[2]), ca.sin(xi[2])
        return xi[0] * c + xi[1] * s, ca.horzcat(c, s, xi[1] * c - xi[0] * s)

    def dhat_of(X: Any) -> Any:
        if not continuous:
            return dh
        sig, _ = terms(X[:3] + nv)
        return ot.casadi_estimate(design, X[3 : 3 + nz], sig)

    def rhs(X: Any, dd: Any) -> Any:
        xi = X[:3]
        v, w = u[0], u[1]
        c, s = ca.cos(xi[2]), ca.sin(xi[2])
        dxi = ca.vertcat((v + dd) * c - rho * w * s, (v + dd) * s + rho * w * c, w)
        parts = [dxi]
        if continuous:
            y = xi + nv  # the DOB's pose input: the measurement
            cy, sy = ca.cos(y[2]), ca.sin(y[2])
            sig, grad = terms(y)
            b1u = ca.vertcat(cy * v - rho * sy * w, sy * v + rho * cy * w, w)
            b2 = ca.vertcat(cy, sy, 0)
            parts.append(ot.casadi_rhs(design, X[3 : 3 + nz], sig, grad, b2, b1u))
        parts.append(ca.fabs(dd - dhat_of(X)))
        return ca.vertcat(*parts)

    Xn = rk4_step(rhs, Xs, hs / M, d3)
    sub = ca.Function("seg_substep", [Xs, d3, u, nv, dh, hs], [Xn, ca.fabs(d3[2] - dhat_of(Xn))])
    fold = sub.mapaccum("seg_fold", M, [0], [0])
    X0 = ca.MX.sym("X0", n)
    um, nm, dm, hm = ca.MX.sym("u", 2), ca.MX.sym("n", 3), ca.MX.sym("dh", 1), ca.MX.sym("h", 1)
    ds = ca.MX.sym("ds", 2 * M + 1)
    Xall, eall = fold(X0, stage_samples(ds, M), um, nm, dm, hm)
    Xc = Xall[:, -1]
    dfun = ca.Function("seg_dhat", [Xs, nv, dh], [dhat_of(Xs)])
    e0 = ca.fabs(ds[0] - dfun(X0, nm, dm))
    emax = ca.fmax(e0, ca.mmax(eall))
    tag = f"drmpc_seg_{kind}_{M}_{'c' if continuous else 'd'}"
    F = ca.Function(tag, [X0, um, nm, dm, ds, hm], [Xc, emax, dfun(Xc, nm, dm)])
    F, _how = compile_function(F)
    return F, n


# --------------------------------------------------------------------------- the loop
class _Measurement:
    """The motion-capture frames: the pose the OCP and the DOB see at ``t`` is ``xi + n_j``,
    ``n_j`` the noise of the frame that began last (:func:`noise_frames`)."""

    def __init__(self, impl: Implementation, duration: float) -> None:
        self.noisy = impl.noise.active
        self.frames = noise_frames(impl, duration) if self.noisy else np.zeros((1, 3))
        self.rate = impl.noise.rate

    def frame(self, t: float) -> int:
        """Index of the frame at ``t``."""
        return int(math.floor(t * self.rate + _EPS_T)) if self.noisy else 0

    def noise(self, t: float) -> np.ndarray:
        """The noise of the frame at ``t`` (zero without noise)."""
        return self.frames[self.frame(t)] if self.noisy else np.zeros(3)

    def __call__(self, xi: np.ndarray, t: float) -> np.ndarray:
        """The measured pose of ``xi`` at ``t``."""
        return xi + self.frames[self.frame(t)] if self.noisy else xi.copy()


class _EffectsLoop:
    """The state of one run with implementation effects, and its steps (one per method)."""

    def __init__(self, loop: steps.Loop) -> None:
        sc = loop.scenario
        impl = sc.implementation
        self.loop, self.sc, self.impl = loop, sc, impl
        self.delta = sc.horizon.delta
        self.continuous = not impl.dob.active
        F, n = build_segment(sc, substeps=loop.substeps, continuous_dob=self.continuous)
        self.obs = design_observer(sc.observer)
        self.nzc = n - 4
        self.M = int(loop.substeps)
        self.run = steps.Run(loop, build_time=time.perf_counter() - loop.t_wall0)
        self.measure = _Measurement(impl, loop.duration)
        self.dob = None
        if not self.continuous:
            self.dob = DiscreteDob(sc, float(impl.dob.period), impl.dob.discretization)  # type: ignore[arg-type]
        self.hd = self.dob.h if self.dob is not None else math.inf
        tau = impl.delay.tau
        self.m_del = int(math.floor(tau / self.delta + _EPS_T))
        f_del = tau - self.m_del * self.delta
        self.f_del = 0.0 if f_del < _EPS_T * self.delta else f_del
        self.rec = self.run.rec
        K = loop.K
        self.ia = {
            "xi_measured": np.full((K + 1, 3), np.nan),
            "noise": np.full((K + 1, 3), np.nan),
            "u_command": np.full((K, 2), np.nan),
            "wheel_speeds": np.full((K, 2), np.nan),
            "u_plant_start": np.full((K, 2), np.nan),
            "u_plant_end": np.full((K, 2), np.nan),
            "dob_updates": np.zeros(K),
        }
        self.X = np.zeros(n)
        self.X[:3] = sc.follower.pose0
        y0 = self.measure(self.X[:3], 0.0)
        if self.continuous:
            sig0 = y0[0] * math.cos(y0[2]) + y0[1] * math.sin(y0[2])
            self.X[3 : 3 + self.nzc] = self.obs.type.initial_state(self.obs, sig0)
        else:
            self.dob.init(y0)  # type: ignore[union-attr]
        self.dh_held = 0.0  # a sampled DOB's current estimate
        self.next_dob = 0  # index of the next DOB sample
        self.samples = 0  # DOB samples taken in the current interval
        self.u_plant = np.zeros(2)  # wheels at rest until the first command arrives
        self.cmds: dict[int, np.ndarray] = {}  # u*(t_i|t_i), kept until they arrive
        self.seg = steps.Buffered(F)
        self.simp = steps.simpson_weights(2 * self.M + 1)
        self.grid = np.arange(2 * self.M + 1) / (2 * self.M)
        self.pr0 = np.array(sc.reference.pose0, dtype=float)
        # a run whose follower leaves the task by far is stopped (an unstable implementation)
        self.diverge_at = max(1.0, 10.0 * float(np.hypot(*(self.X[:2] - self.ref_xy(0.0)))))

    # ------------------------------------------------------------------ the robot
    def current_dhat(self, tt: float) -> float:
        """The estimate the robot holds at ``tt``."""
        if not self.continuous:
            return self.dh_held
        X, obs = self.X, self.obs
        y = X[:3] + self.measure.noise(tt)
        sg = y[0] * math.cos(y[2]) + y[1] * math.sin(y[2])
        return float(obs.type.estimate(obs, X[3 : 3 + self.nzc], sg))

    def dob_sample(self, tt: float) -> None:
        """A sample of the discrete DOB at ``tt``: its estimate, then its update."""
        y = self.measure(self.X[:3], tt)
        self.dh_held = self.dob.estimate(y)  # type: ignore[union-attr]
        self.dob.advance(y, self.u_plant)  # type: ignore[union-attr]
        self.next_dob += 1
        self.samples += 1

    def arrive(self, i: int, tt: float) -> None:
        """The command of ``t_i`` arrives at ``tt``: (30) with the current estimate, the wheels."""
        us = self.cmds.pop(i)
        ua = us.copy()
        if self.loop.compensates:
            ua[0] -= self.current_dhat(tt)
        self.ia["u_command"][i] = ua
        w = self.impl.wheels
        self.u_plant, ws = wheels(ua, self.sc.robot.rho, w.limit, w.step)
        self.ia["wheel_speeds"][i] = ws
        self.rec["u_app"][i] = self.u_plant

    def ref_xy(self, tt: float) -> np.ndarray:
        """The reference position at ``tt`` (1)."""
        from drmpc_verify.paper import kinematics as model

        r = self.sc.reference
        return np.asarray(model.reference_pose(np.array([tt]), self.pr0, r.vr, r.wr)).reshape(-1)[
            :2
        ]

    # ------------------------------------------------------------------ one interval
    def events(self, tk: float, arrival: bool) -> list[tuple[float, int, str]]:
        """Breakpoints inside ``(t_k, t_{k+1})`` as offsets from ``t_k``, in the order of the
        module docstring: the command's arrival, DOB samples, noise frames (continuous DOB)."""
        end = tk + self.delta - _EPS_T * self.delta
        events: list[tuple[float, int, str]] = []
        if self.f_del > 0.0 and arrival:
            events.append((self.f_del, 1, "arrive"))
        if self.dob is not None:
            j = self.next_dob
            while j * self.hd < end:
                events.append((j * self.hd - tk, 0, "dob"))
                j += 1
        if self.continuous and self.measure.noisy:
            j = self.measure.frame(tk) + 1
            while j / self.measure.rate < end:
                events.append((j / self.measure.rate - tk, 2, "frame"))
                j += 1
        events.sort()
        return events

    def piece(self, t0: float, L: float, us: np.ndarray) -> tuple[float, float, float] | None:
        """Integrate (3) (+ the continuous DOB) over ``[t0, t0 + L)`` with the input held;
        returns ``(int |e_dv|, max |e_dv|, int |d_v + v_plant - v*|)`` or None on failure."""
        seg = self.seg
        Xin, uin, nin, dhin, din, hin = seg.args
        dsv = np.asarray(self.loop.sig.value(t0 + self.grid * L), dtype=float)
        Xin[:] = self.X
        Xin[-1] = 0.0
        uin[:] = self.u_plant
        nin[:] = self.measure.noise(t0) if self.continuous else 0.0
        dhin[0] = self.dh_held
        din[:] = dsv
        hin[0] = L
        if not seg():
            return None
        Xout, eout, _ = seg.res
        self.X = Xout.copy()
        res = float((self.simp * (L / (6 * self.M))) @ np.abs(dsv + self.u_plant[0] - us[0]))
        return float(Xout[-1]), float(eout[0]), res

    def interval(self, k: int, tk: float, us: np.ndarray) -> tuple[float, float, float] | None:
        """``[t_k, t_{k+1})`` piece by piece between the events; the integrals and the max of
        :meth:`piece` over the interval, or None if a piece failed."""
        i_arr = k - self.m_del  # the command that arrives in this interval (at offset f_del)
        if self.f_del == 0.0 and i_arr in self.cmds:
            self.arrive(i_arr, tk)
        self.ia["u_plant_start"][k] = self.u_plant
        I_tot, e_max, res_int = 0.0, 0.0, 0.0
        o = 0.0
        for o_next, _, kind in [*self.events(tk, i_arr in self.cmds), (self.delta, 9, "end")]:
            L = o_next - o
            if L > _EPS_T * self.delta:
                # t_k + o + grid L: the piece's RK4 stage times
                got = self.piece(tk + o, L, us)
                if got is None:
                    return None
                I_tot += got[0]
                e_max = max(e_max, got[1])
                res_int += got[2]
                o = o_next
            if kind == "dob":
                self.dob_sample(tk + o_next)
            elif kind == "arrive":
                self.arrive(i_arr, tk + o_next)
        return I_tot, e_max, res_int

    def record_state(self, k: int, tk: float) -> None:
        """``xi_f(t_k)``, its measurement and the robot's estimate at ``t_k``."""
        X = self.X
        yk = self.measure(X[:3], tk)
        self.rec["xi_f"][k] = X[:3]
        self.ia["xi_measured"][k] = yk
        self.ia["noise"][k] = yk - X[:3]
        self.rec["dhat"][k] = self.current_dhat(tk)

    # ------------------------------------------------------------------ the run
    def execute(self) -> SimulationResult:
        """Every step (events at ``t_k``: DOB sample, then the OCP, then a command arrival)."""
        loop, run, delta = self.loop, self.run, self.delta
        run.start()
        for k in range(loop.K):
            tk = self.rec["t"][k]
            self.samples = 0
            if self.dob is not None and self.next_dob * self.hd <= tk + _EPS_T * delta:
                self.dob_sample(tk)
            self.record_state(k, tk)
            if not run.solve(loop.ocp, k, self.ia["xi_measured"][k].copy(), tk):
                break
            us = np.array(run.plan.u[0], dtype=float)
            self.cmds[k] = us
            got = self.interval(k, tk, us)
            if got is None:
                run.stop(tk, k, "the plant integration failed")
                break
            self.ia["u_plant_end"][k] = self.u_plant
            I_tot, e_max, res_int = got
            run.record_interval(k, self.X, int_e=I_tot, int_res=res_int, max_e=e_max)
            gap = float(np.hypot(*(self.X[:2] - self.ref_xy(tk + delta))))
            if gap > self.diverge_at:
                run.stop(
                    tk + delta,
                    k + 1,
                    f"the closed loop diverged (distance to the reference {gap:.3g} m > "
                    f"{self.diverge_at:.3g} m)",
                )
                break  # (the step's DOB samples are not recorded)
            self.ia["dob_updates"][k] = self.samples
            if loop.progress is not None:
                loop.progress(k + 1, loop.K)
        return self.result()

    def result(self) -> SimulationResult:
        """The state at the end, the implementation's records, the result."""
        Kd = self.run.k_done
        self.record_state(Kd, self.rec["t"][Kd])
        K = self.loop.K
        arrays = {k_: (v[: Kd + 1] if v.shape[0] == K + 1 else v[:Kd]) for k_, v in self.ia.items()}
        comp = (
            "(30) on the robot: u = u*(t_k|t_k) - [dhat_v, 0] with the DOB's estimate when the "
            "command arrives (t_k + tau), held until the next one; then the wheels"
            if self.loop.compensates
            else "none: u = u*, delayed and through the wheels"
        )
        plant_desc = {
            "integrator": "RK4 (fixed step) per piece between events",
            "substeps_per_piece": self.M,
            "observer": self.obs.kind,
            "observer_discretization": self.impl.dob.discretization,
            "disturbance_samples": "RK4 stage times of each piece",
        }
        return assemble(
            self.loop,
            self.run,
            plant_desc=plant_desc,
            compensation=comp,
            implementation=self.impl.describe(),
            implementation_arrays=arrays,
        )
