"""How the claims are evaluated on one scenario: by running the closed loop and reading the online
monitors (:func:`closed_loop`), by integrating the nominal error dynamics (8) under the terminal
controller (13) (Lemma 1's invariance: :func:`omega_f_excursion`), or from a whole run (the
constraint-active interval of Sec. VI, monotone tracking, the convergence of Theorem 2).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np

from drmpc_verify.falsify.records import Claim, Outcome
from drmpc_verify.paper.observers import design_observer
from drmpc_verify.scenario import Scenario

__all__ = ["closed_loop", "error_state_pose", "omega_f_excursion"]


# --------------------------------------------------------------------------- closed loop
_REPORTS: OrderedDict[str, Any] = OrderedDict()


def closed_loop(
    sc: Scenario,
    *,
    q_reading: str = "sqrt",
    controller: str = "drmpc",
    duration: float | None = None,
) -> tuple[Any, Any]:
    """Simulate ``sc`` and monitor the run; both cached (runs are deterministic).

    The run comes from :func:`drmpc_verify.monitors.simulate_cached`; the report is kept (up to
    64) by scenario digest, controller, duration, ``q`` reading and run.

    Parameters
    ----------
    sc : Scenario
        The scenario to run (its observer, disturbance and readings are used as they are).
    q_reading : {"sqrt", "max"}, optional
        Reading of ``q`` in the value bounds (44)-(49) of the monitors; ``"sqrt"`` by default.
    controller : str, optional
        Name in the controller registry (``"drmpc"``, the paper's Algorithm 1, by default).
    duration : float, optional
        Simulated time (s), a multiple of ``delta``; default ``sc.simulation.duration``.

    Returns
    -------
    result : SimulationResult
        The closed-loop run.
    report : MonitorReport
        The online monitors evaluated on it (:func:`drmpc_verify.monitors.monitor`).
    """
    from drmpc_verify.monitors.core import monitor, simulate_cached

    res = simulate_cached(sc, controller=controller, duration=duration)
    key = f"{sc.digest()}|{controller}|{duration!r}|{q_reading}|{id(res)}"
    if key in _REPORTS:
        return res, _REPORTS[key]
    rep = monitor(res, scenario=sc, q_reading=q_reading)
    _REPORTS[key] = rep
    while len(_REPORTS) > 64:
        _REPORTS.popitem(last=False)
    return res, rep


def _from_monitors(name: str, rep: Any, monitors: Sequence[str]) -> Outcome:
    best: tuple[float, float, str | None, float | None] = (math.inf, math.inf, None, None)
    failed = False
    first: float | None = None
    first_mon: str | None = None
    for mname in monitors:
        if mname not in rep:
            continue
        tr = rep[mname]
        m = tr.margin - tr.tol if tr.strict else tr.margin + tr.tol
        ok = np.isfinite(m)
        if not ok.any():
            continue
        i = int(np.argmin(np.where(ok, m, np.inf)))
        scale = max(
            float(np.nanmax(np.abs(tr.lhs[ok]))), float(np.nanmax(np.abs(tr.rhs[ok]))), 1e-300
        )
        if m[i] < best[0]:
            best = (float(m[i]), float(m[i]) / scale, mname, float(tr.t[i]))
        if tr.ever_failed:
            failed = True
            if first is None or (
                tr.first_failure_time is not None and tr.first_failure_time < first
            ):
                first, first_mon = tr.first_failure_time, mname
    margin, norm, mon, _ = best
    if not math.isfinite(margin):
        return Outcome(
            claim=name,
            margin=math.nan,
            normalized=math.nan,
            failed=False,
            details={"note": "no monitor evaluated"},
        )
    if failed and first_mon is not None:
        mon = mon if mon is not None else first_mon
    return Outcome(
        claim=name,
        margin=margin,
        normalized=norm,
        failed=failed,
        monitor=mon,
        first_failure_time=first,
        details={"monitors": {m: rep[m].summary() for m in monitors if m in rep}},
    )


#: The monitor kinds a certificate stands for: the paper's conclusions, its proofs' steps and
#: the repaired steps of the held compensation (``stronger`` beliefs may fail).
PROMISED_KINDS = ("theorem", "proof", "repaired")


def _eval_certified_monitors(sc: Scenario, claim: Claim) -> Outcome:
    """``certified-implies-monitors``: no monitor of a kind in :data:`PROMISED_KINDS` fails.

    The run is the scenario's (its compensation reading is what the simulator applies).  With
    ``claim.name`` ending in ``-continuous`` the design was certified under the continuous
    reading and is run as Algorithm 1 runs it (held): the report is classified under the
    continuous reading, i.e. it checks what that certificate stands for on the held loop.
    """
    from drmpc_verify.monitors.core import monitor

    res, rep = closed_loop(sc, q_reading=claim.q_reading)
    if claim.name.endswith("-continuous"):
        rep = monitor(
            res, scenario=sc.with_reading(compensation="continuous"), q_reading=claim.q_reading
        )
    names = [n for n in rep.names if rep[n].kind in PROMISED_KINDS]
    return _from_monitors(claim.name, rep, names)


def _monitor_evaluator(sc: Scenario, claim: Claim) -> Outcome:
    _, rep = closed_loop(sc, q_reading=claim.q_reading)
    return _from_monitors(claim.name, rep, claim.monitors)


# --------------------------------------------------------------------------- analytic claims
def error_state_pose(sc: Scenario, p: Sequence[float], theta_rf: float) -> list[float]:
    """Follower pose at ``t0`` whose tracking error (4)-(5) is ``(p, theta_rf)``.

    Inverts ``p = R(theta_f)^T (p_r - p_f)``, ``theta_rf = theta_r - theta_f``
    (body convention) at the reference's initial pose.

    Parameters
    ----------
    sc : Scenario
        The scenario whose reference initial pose ``xi_r(t0)`` is used.
    p : (2,) sequence of float
        Wanted position error ``p_rf(t0)`` (m), in the body frame.
    theta_rf : float
        Wanted heading error ``theta_rf(t0)`` (rad).

    Returns
    -------
    list of float
        ``[x_f, y_f, theta_f]``, the follower pose ``xi_f(t0)``.

    Notes
    -----
    Inverts (4)-(5).
    """
    xr, yr, thr = sc.reference.pose0
    thf = thr - float(theta_rf)
    c, s = math.cos(thf), math.sin(thf)
    px, py = float(p[0]), float(p[1])
    # p_r - p_f = R(theta_f) p
    return [xr - (c * px - s * py), yr - (s * px + c * py), thf]


def _initial_error(sc: Scenario) -> tuple[np.ndarray, float]:
    from drmpc_verify.paper.kinematics import tracking_error

    p, th = tracking_error(
        np.asarray(sc.follower.pose0, float), np.asarray(sc.reference.pose0, float)
    )
    return np.asarray(p, float), float(th)


def omega_f_excursion(
    sc: Scenario, *, duration: float | None = None, h: float = 1e-3, varrho: float | None = None
) -> dict[str, Any]:
    """Integrate (8) under (13) from the scenario's initial error; track ``Omega_f``'s level.

    Returns ``{"level", "max_ratio", "t_max", "start_ratio", "p_norm_max_ratio"}``
    where ``ratio = (k1|x| + k2|y|) / ((a - varrho)(lambda_f - lambda_r))``
    (``> 1`` outside ``Omega_f``) and ``p_norm_max_ratio`` is the largest
    ``||p(t)|| / ||p(0)||`` (``<= 1`` is the invariance of balls, Lemma 4's proof).

    Parameters
    ----------
    sc : Scenario
        The scenario: gains ``k~1, k~2`` of (13), ``v_r``, ``omega_r``, ``rho``, ``a`` and the
        initial error (4)-(5) at ``t0``.
    duration : float, optional
        Integrated time (s); default ``sc.simulation.duration``.
    h : float, optional
        RK4 step (s), ``1e-3`` by default.
    varrho : float, optional
        ``varrho`` in the level ``(a - varrho)(lambda_f - lambda_r)`` of ``Omega_f``; default:
        the scenario's design value (:func:`drmpc_verify.certify.problem1_constants`).

    Notes
    -----
    Under (13), (8) reads ``x' = w y - k1 x``, ``y' = -w x - k2 y`` and
    ``theta_rf' = wr - w`` with ``w = (k2 y + vr sin theta_rf)/rho``.  RK4 with
    step ``h``.
    """
    from drmpc_verify.certify.constants import problem1_constants

    pc = problem1_constants(sc, varrho=varrho)
    k1, k2 = sc.terminal.k1, sc.terminal.k2
    vr, wr, rho, a = sc.reference.vr, sc.reference.wr, sc.robot.rho, sc.robot.a
    level = (a - pc.varrho) * (1.0 - pc.lambda_r)
    p0, th0 = _initial_error(sc)
    D = sc.simulation.duration if duration is None else float(duration)

    def f(s: np.ndarray) -> np.ndarray:
        w = (k2 * s[1] + vr * math.sin(s[2])) / rho
        return np.array([w * s[1] - k1 * s[0], -w * s[0] - k2 * s[1], wr - w])

    s = np.array([p0[0], p0[1], th0])
    n0 = math.hypot(p0[0], p0[1])
    start = (k1 * abs(s[0]) + k2 * abs(s[1])) / level
    mx, tmx, nmx = start, 0.0, 1.0
    steps = max(1, int(round(D / h)))
    for i in range(steps):
        a1 = f(s)
        a2 = f(s + 0.5 * h * a1)
        a3 = f(s + 0.5 * h * a2)
        a4 = f(s + h * a3)
        s = s + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        ratio = (k1 * abs(s[0]) + k2 * abs(s[1])) / level
        if ratio > mx:
            mx, tmx = ratio, (i + 1) * h
        if n0 > 0:
            nmx = max(nmx, math.hypot(s[0], s[1]) / n0)
    return {
        "level": level,
        "max_ratio": mx,
        "t_max": tmx,
        "start_ratio": start,
        "p_norm_max_ratio": nmx,
        "r": pc.r,
    }


def _eval_omega_f(sc: Scenario, claim: Claim) -> Outcome:
    ex = omega_f_excursion(sc, duration=claim.duration)
    if ex["start_ratio"] >= 1.0:
        return Outcome(
            claim=claim.name,
            margin=math.inf,
            normalized=math.inf,
            failed=False,
            details={"note": "initial error outside Omega_f: claim vacuous", **ex},
        )
    m = 1.0 - ex["max_ratio"]
    return Outcome(
        claim=claim.name,
        margin=float(m * ex["level"]),
        normalized=float(m),
        failed=bool(m < 0),
        monitor="omega_f.level",
        first_failure_time=ex["t_max"] if m < 0 else None,
        details=ex,
    )


def _eval_omega_r(sc: Scenario, claim: Claim) -> Outcome:
    ex = omega_f_excursion(sc, duration=claim.duration)
    m = 1.0 - ex["p_norm_max_ratio"]
    tol = 1e-9
    return Outcome(
        claim=claim.name,
        margin=m + tol,
        normalized=float(m),
        failed=bool(m + tol < 0),
        monitor="omega_r.norm",
        details=ex,
    )


# --------------------------------------------------------------------------- whole-run claims
_ACTIVE_TOL = 1e-6


def _eval_active_interval(sc: Scenario, claim: Claim) -> Outcome:
    """Sec. VI: (26) is active over t in [0, 0.7 s] (and only there), within one step."""
    _, rep = closed_loop(sc)
    t = rep.series["t"]
    idx = rep.series["index_26"]
    delta = sc.horizon.delta
    active = np.isfinite(idx) & (idx >= 1.0 - _ACTIVE_TOL)
    inside = t <= 0.7 + 1e-12
    # mismatches further than one step from the interval's end
    bad_out = active & (t > 0.7 + delta + 1e-12)
    bad_in = (~active) & (t < 0.7 - delta - 1e-12)
    mismatch = float((bad_out.sum() + bad_in.sum()) * delta)
    last_active = float(t[active].max()) if active.any() else None
    first_bad = None
    if bad_out.any() or bad_in.any():
        first_bad = float(t[bad_out | bad_in].min())
    return Outcome(
        claim=claim.name,
        margin=-mismatch,
        normalized=-mismatch / max(t[-1], delta),
        failed=bool(mismatch > 0),
        monitor="ocp.tightened_26(active)",
        first_failure_time=first_bad,
        details={
            "last_active_time": last_active,
            "varrho": sc.varrho,
            "eps": sc.eps,
            "reading": sc.reading.to_dict(),
            "active_fraction_in_[0,0.7]": float(active[inside].mean()) if inside.any() else None,
            "mismatch_seconds": mismatch,
        },
    )


def _eval_tracking_monotone(sc: Scenario, claim: Claim) -> Outcome:
    _, rep = closed_loop(sc)
    pn = rep.series["p_norm"]
    d = np.diff(pn)
    tol = 1e-9
    i = int(np.argmax(d)) if d.size else 0
    worst = float(-d[i]) if d.size else math.inf
    bad = d > tol
    return Outcome(
        claim=claim.name,
        margin=worst + tol,
        normalized=worst / max(pn.max(), 1e-300),
        failed=bool(bad.any()),
        monitor="p_norm(monotone)",
        first_failure_time=float(rep.series["t"][1:][bad][0]) if bad.any() else None,
    )


def _decay(series: np.ndarray, t: np.ndarray, window: float) -> tuple[float, float]:
    tail = t >= t[-1] - window
    return float(np.nanmax(series[tail])), float(np.nanmax(series[: max(1, int(tail.argmax()))]))


#: Floor of the finite-run convergence tests [m]: below it the OCP's cost (~ q T ||p||^2, about
#: 1e-9 at the paper's weights) is at the solver's tolerance.
CONVERGENCE_FLOOR = 1e-4


def _decay_margin(
    series: np.ndarray,
    t: np.ndarray,
    *,
    window: float = 1.0,
    factor: float = 0.1,
    floor: float = 0.0,
) -> tuple[float, float, float]:
    """``factor * max(series) + floor - max(series over the last window)`` and the two maxima."""
    s_ = np.asarray(series, dtype=float)
    tail = float(np.nanmax(s_[t >= t[-1] - window + 1e-12]))
    peak = float(np.nanmax(s_))
    return factor * peak + floor - tail, peak, tail


def _eval_offset_free(sc: Scenario, claim: Claim) -> Outcome:
    """Theorem 2 (2), narrowed to a finite run: e_dv decays 10x, ||p_rf|| at least halves."""
    _, rep = closed_loop(sc)
    t = rep.series["t"]
    m_p, p_peak, p_tail = _decay_margin(
        rep.series["p_norm"], t, factor=0.5, floor=CONVERGENCE_FLOOR
    )
    m_e, e_peak, e_tail = _decay_margin(rep.series["max_edv"], t, factor=0.1, floor=1e-9)
    base = _from_monitors(claim.name, rep, ("observer.bound_32",))
    cands = [
        (m_p / max(p_peak, 1e-300), m_p, "p_norm(decay x2)"),
        (m_e / max(e_peak, 1e-300), m_e, "max_edv(decay x10)"),
    ]
    if base.monitor is not None:
        cands.append((base.normalized, base.margin, base.monitor))
    norm, marg, mon = min(cands)
    return Outcome(
        claim=claim.name,
        margin=marg,
        normalized=norm,
        failed=bool(m_p < 0 or m_e < 0 or base.failed),
        monitor=mon,
        details={
            "p_norm_peak": p_peak,
            "p_norm_tail_max": p_tail,
            "edv_peak": e_peak,
            "edv_tail_max": e_tail,
        },
    )


def _eval_iss(sc: Scenario, claim: Claim) -> Outcome:
    """Theorem 2 (1), narrowed: V_k <= V_0 + sum_j sigma(delta b_j), b the ISS bound from (15)."""
    from drmpc_verify.certify.constants import problem1_constants
    from drmpc_verify.monitors.core import _q2, bound_49, rate_sup_upper

    _, rep = closed_loop(sc)
    pc = problem1_constants(sc)
    t = rep.series["t"]
    V = rep.series["V"]
    D = rate_sup_upper(sc)
    ot = sc.observer.type
    if D is None or not ot.applies("theorem1.1"):  # Theorem 2 (1): an observer ISS in d_v'
        return Outcome(
            claim=claim.name,
            margin=math.nan,
            normalized=math.nan,
            failed=False,
            details={"note": "needs DOB (14) and a known rate bound"},
        )
    e0 = float(abs(rep.series["max_edv"][0]))  # |e_dv| <= its max over the first step
    delta = sc.horizon.delta
    design = design_observer(sc.observer)
    b = np.maximum(
        ot.error_bound(design, t - t[0], e0, D),
        ot.error_bound(design, t - t[0] + delta, e0, D),
    )
    sigma = bound_49(
        delta * b,
        0.0,
        a=sc.robot.a,
        T=sc.horizon.T,
        delta=delta,
        eps=pc.eps,
        r=pc.r,
        q2=_q2(sc.weights.Q, "sqrt"),
    )
    allowed = V[0] + np.concatenate([[0.0], np.cumsum(sigma)[:-1]])
    qe = rep.series["quad_err"]
    tol = qe + qe[0] + 1e-9 + 1e-6 * np.abs(V[0])
    m = allowed + tol - V
    ok = np.isfinite(m)
    i = int(np.argmin(np.where(ok, m, np.inf)))
    failed = bool((m[ok] < 0).any())
    return Outcome(
        claim=claim.name,
        margin=float(m[i]),
        normalized=float(m[i]) / max(float(np.nanmax(np.abs(V))), 1e-300),
        failed=failed,
        monitor="V(ISS bound)",
        first_failure_time=float(t[ok][m[ok] < 0][0]) if failed else None,
        details={
            "sup_rate": D,
            "V0": float(V[0]),
            "V_end": float(V[np.isfinite(V)][-1]) if ok.any() else None,
        },
    )


def _eval_constant_converges(sc: Scenario, claim: Claim) -> Outcome:
    """Theorem 2 (1) with d' = 0: ISS reduces to convergence; ||p_rf|| at least halves."""
    _, rep = closed_loop(sc)
    t = rep.series["t"]
    m, peak, tail = _decay_margin(rep.series["p_norm"], t, factor=0.5, floor=CONVERGENCE_FLOOR)
    return Outcome(
        claim=claim.name,
        margin=m,
        normalized=m / max(peak, 1e-300),
        failed=bool(m < 0),
        monitor="p_norm(decay x2)",
        details={"p_norm_peak": peak, "p_norm_tail_max": tail},
    )
