"""What the reproduction and audit reports compare with Sec. VI: observations measured on
closed-loop runs (:func:`sec6_observations`) and the paper's figure-by-figure claims checked
against them (:func:`sec6_claims`; Figs. 3-10, the constraint-active interval
:data:`PAPER_ACTIVE_INTERVAL`, the baselines [34], [35]).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario


__all__ = ["PAPER_ACTIVE_INTERVAL", "sec6_observations", "sampled_rate_sup", "sec6_claims"]

PAPER_ACTIVE_INTERVAL = (0.0, 0.7)


def sec6_observations(
    result: Any, scenario: Scenario, *, settling_time: float | None = None
) -> dict[str, Any]:
    """The quantities behind the qualitative statements of Sec. VI, computed from one run.

    Parameters
    ----------
    result : SimulationResult
        A closed-loop run (any controller).
    scenario : Scenario
        The scenario that was simulated (for the observer gain).
    settling_time : float, optional
        Start of the "after the transient" window (default: the summary's, a third of the
        duration).

    Returns
    -------
    dict
        JSON-safe numbers: the constraint-active interval of the controller's own input set
        and its distance to the paper's ``[0, 0.7 s]`` (``interval_error``: the larger
        endpoint difference), the largest applied index over that interval and over the run,
        the estimation error ``|e_dv|``, the tracking error ``||p_rf||`` and ``||p_fe||`` at
        the start, after settling and over the last tenth of the run, and the total variation
        of the applied inputs per second.
    """
    s = result.summary(settling_time)
    dur = float(result.metadata["duration"])
    iv = s.tightened_constraint_active_interval
    pa = PAPER_ACTIVE_INTERVAL
    return {
        "controller": s.controller,
        "duration": dur,
        "delta": result.delta,
        "settling_time": s.settling_time,
        "all_solves_succeeded": s.all_solves_succeeded,
        "input_set": s.input_set,
        "active_interval": iv,
        "active_steps": s.tightened_constraint_active_steps,
        "active_contiguous": s.tightened_constraint_active_contiguous,
        "paper_interval": list(pa),
        "interval_error": None if iv is None else max(abs(iv[0] - pa[0]), abs(iv[1] - pa[1])),
        **_signal_observations(result, s.settling_time, dur, iv),
    }


def _finite_max(a: Any) -> float | None:
    """The largest finite entry of ``a`` (``None`` when there is none)."""
    import numpy as np

    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.max(a)) if a.size else None


def _signal_observations(
    result: Any, ts: float, dur: float, iv: list[float] | None
) -> dict[str, Any]:
    """The applied index (over the run, over the active interval ``iv``), ``||p_rf||``,
    ``||p_fe||`` and ``|e_dv|`` at the start, after ``ts`` and over the last tenth of the run,
    and the total variation of the applied inputs per second (:func:`sec6_observations`)."""
    import numpy as np

    mx = _finite_max
    K = result.steps
    t = np.asarray(result.t, dtype=float)
    tk = t[:K]
    w = max(dur / 10.0, result.delta)
    tail = t >= dur - w - 1e-12
    tail_k = tk >= dur - w - 1e-12
    after = t >= ts - 1e-12
    pn = np.linalg.norm(np.asarray(result.p_rf, dtype=float), axis=1)
    pfe = np.linalg.norm(np.asarray(result.p_fe, dtype=float), axis=1)
    e = np.abs(np.asarray(result.e_dv, dtype=float))
    ua = np.asarray(result.u_applied, dtype=float)
    ia = np.asarray(result.index_applied, dtype=float)
    in_interval = None
    if iv is not None and K:
        in_interval = mx(ia[(tk >= iv[0] - 1e-12) & (tk < iv[1] - 1e-12)])
    return {
        "max_applied_index": mx(ia),
        "max_applied_index_in_interval": in_interval,
        "p0": float(pn[0]),
        "p_max_after": mx(pn[after]),
        "p_tail": mx(pn[tail]),
        "p_final": float(pn[-1]),
        "p_rms_after": float(np.sqrt(np.nanmean(pn[after] ** 2))),
        "pfe_max": mx(pfe),
        "pfe_tail": mx(pfe[tail_k]),
        "e0": float(e[0]),
        "e_max": mx(e),
        "e_max_after": mx(e[after]),
        "e_tail": mx(e[tail]),
        "tv_v_per_s": float(np.sum(np.abs(np.diff(ua[:, 0]))) / dur) if K > 1 else None,
        "tv_w_per_s": float(np.sum(np.abs(np.diff(ua[:, 1]))) / dur) if K > 1 else None,
    }


def _window_metrics(result: Any, t0: float, t1: float) -> dict[str, float]:
    """RMS of ``||p_rf||`` over ``[t0, t1]`` and total variation per second of the applied ``v``
    over ``[0, t1]`` (the windows of a comparison between two runs)."""
    import numpy as np

    t = np.asarray(result.t, dtype=float)
    K = result.steps
    pn = np.linalg.norm(np.asarray(result.p_rf, dtype=float), axis=1)
    w = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    ua = np.asarray(result.u_applied, dtype=float)[:, 0]
    k1 = int(np.sum(t[:K] < t1 - 1e-12))
    return {
        "p_rms": float(np.sqrt(np.nanmean(pn[w] ** 2))),
        "tv_v_per_s": float(np.sum(np.abs(np.diff(ua[:k1]))) / t1) if k1 > 1 else math.nan,
    }


def sampled_rate_sup(scenario: Scenario) -> float | None:
    """``sup|d_v'|`` of a harmonic disturbance on a dense grid of one common period.

    Used only to compare a run with the static error of (15) (``sup|d_v'|/L1``); the
    certificate encloses the same supremum rigorously.

    Parameters
    ----------
    scenario : Scenario
        The scenario; only a harmonic disturbance (the form of (33)) gives a value.

    Returns
    -------
    float or None
        The largest sampled ``|d_v'|`` (m/s^2) over two periods of the slowest term (200001
        points); ``0.0`` when every term is constant; ``None`` for a non-harmonic model.
    """
    import numpy as np

    d = scenario.disturbance
    if d.model != "harmonic" or not d.terms:
        return None
    f = [h.frequency for h in d.terms if h.frequency > 0]
    if not f:
        return 0.0
    t = np.linspace(0.0, 2 * math.pi / min(f) * 2.0, 200001)
    rate = np.zeros_like(t)
    for h in d.terms:
        A, c, phi = h.as_sine()
        rate += A * c * np.cos(c * t + phi)
    return float(np.max(np.abs(rate)))


def sec6_claims(
    drmpc_runs: Mapping[str, tuple[Scenario, Any]],
    baselines: Mapping[str, Any] | None = None,
    reference_run: str | None = None,
) -> list[dict[str, Any]]:
    """The qualitative statements of Sec. VI, each with the paper's words, the computed
    evidence and a verdict (``reproduced`` / ``refuted`` / ``not checkable``).

    Parameters
    ----------
    drmpc_runs : mapping name -> (scenario, result)
        DRMPC runs; DOB (14) runs answer Figs. 3-5, DOB (19) runs Figs. 6-8.
    baselines : mapping controller -> result, optional
        Runs of ``"robust"`` and ``"minmax"`` (Figs. 9-10), compared with the DRMPC run
        ``reference_run`` (default: the last DOB (19) run, else the last run).
    reference_run : str, optional
        Name in ``drmpc_runs`` of the DRMPC run the baselines are compared with.

    Notes
    -----
    Criteria (stated in each row's evidence): the active interval agrees when both ends are
    within one sampling period of ``[0, 0.7 s]``; "u_f in U" means an applied index
    ``<= 1 + 1e-6``; "stable" / "converges" means the last tenth of the run is below a tenth /
    a hundredth of the initial value; the DOB (14) static error "depends on the derivative"
    when the largest error after settling is between half and 1.01 times ``sup|d_v'|/L1``.
    """
    obs = {n: (sc, res, sec6_observations(res, sc)) for n, (sc, res) in drmpc_runs.items()}
    rows: list[dict[str, Any]] = []
    for n, (sc, _, o) in obs.items():
        if sc.observer.type.applies("theorem1.1"):  # DOB (14): Figs. 3-5; DOB (19): Figs. 6-8
            rows += [_fig3_row(n, sc, o), *_interval_rows(n, o, "Fig. 4"), _fig5_row(n, o)]
        else:
            rows += [_fig6_row(n, o), *_interval_rows(n, o, "Fig. 7"), _fig8_row(n, sc, o)]
    if baselines:
        names = list(obs)
        ref = reference_run or next(
            (n for n in reversed(names) if obs[n][0].observer.type.applies("theorem1.2")), names[-1]
        )
        rows.append(_baselines_row(ref, obs[ref], baselines))
    return rows


def _row(claim: str, where: str, paper: str, evidence: str, verdict: str, **num: Any) -> dict:
    """One row of :func:`sec6_claims` (``num``: the numbers behind the verdict)."""
    return {
        "claim": claim,
        "where": where,
        "paper": paper,
        "evidence": evidence,
        "verdict": verdict,
        "numbers": num,
    }


def _last_tenth(o: dict[str, Any]) -> float:
    """The length of the run's last tenth (at least one sampling period), in seconds."""
    return max(o["duration"] / 10, o["delta"])


def _interval_rows(n: str, o: dict[str, Any], fig: str) -> list[dict[str, Any]]:
    """Figs. 4 and 7: the interval over which (26) is active, and ``u_f in U`` over it."""
    iv, tol = o["active_interval"], o["delta"] + 1e-9
    claim = f"{fig}: (26) is active over t ∈ [0, 0.7 s] (`{n}`)"
    paper = "active over t ∈ [0, 0.7 s]"
    if iv is None:
        active = _row(
            claim, f"Sec. VI, {fig}", paper, "(26) is never active in this run", "refuted"
        )
    else:
        active = _row(
            claim,
            f"Sec. VI, {fig}",
            paper,
            f"active over [{iv[0]:.2f}, {iv[1]:.2f}] s ({o['active_steps']} steps"
            f"{'' if o['active_contiguous'] else ', not contiguous'}); ends differ from the "
            f"paper's by up to {o['interval_error']:.2f} s (agreement: within δ = "
            f"{o['delta']} s)",
            "reproduced" if o["interval_error"] <= tol else "refuted",
            interval=iv,
        )
    mi = o["max_applied_index_in_interval"]
    inside = _row(
        f"{fig}: during that interval the applied input satisfies u_f ∈ U (`{n}`)",
        f"Sec. VI, {fig}, Remark 2",
        "u_f ∈ U is also satisfied",
        "no active interval"
        if mi is None
        else f"largest index |v|/a + |ω|/b of the applied input there: {mi:.4f} (over the whole "
        f"run: {o['max_applied_index']:.4f})",
        "not checkable" if mi is None else ("reproduced" if mi <= 1 + 1e-6 else "refuted"),
        max_index=mi,
    )
    return [active, inside]


def _fig3_row(n: str, sc: Scenario, o: dict[str, Any]) -> dict[str, Any]:
    """Fig. 3: the DOB (14) error against the ISS level ``sup|d_v'|/L1`` of (15)."""
    rate = sampled_rate_sup(sc)
    if rate is None:
        return _row(
            f"Fig. 3: the DOB (14) error converges to a neighbourhood set by d_v' (`{n}`)",
            "Sec. VI, Fig. 3",
            "bounded, converges to a neighbourhood of the origin",
            "the disturbance is not harmonic: sup|d_v'| is not computed here",
            "not checkable",
        )
    L1 = sc.observer.L1
    assert L1 is not None  # a DOB (14) record always carries its gain
    lvl = rate / L1
    ok = o["e_max_after"] <= 1.01 * lvl and o["e_max_after"] >= 0.5 * lvl
    return _row(
        f"Fig. 3: the DOB (14) estimation error is bounded, converges to a "
        f"neighbourhood of the origin, and the static error depends on d_v' (`{n}`)",
        "Sec. VI, Fig. 3",
        "bounded; converges to a neighbourhood; the static error "
        "depends on the derivative of the disturbance",
        f"|e_dv(0)| = {o['e0']:.2e}, max |e_dv| = {o['e_max']:.2e} m/s; after "
        f"t = {o['settling_time']:.3g} s max |e_dv| = {o['e_max_after']:.2e} against "
        f"the ISS level sup|d_v'|/L1 = {rate:.3e}/{sc.observer.L1:g} = {lvl:.2e} of "
        f"(15) (ratio {o['e_max_after'] / lvl:.3f})",
        "reproduced" if ok else "refuted",
        ratio=o["e_max_after"] / lvl,
    )


def _fig5_row(n: str, o: dict[str, Any]) -> dict[str, Any]:
    """Fig. 5: the closed loop with DOB (14) is stable (``||p_rf||`` below a tenth of its start)."""
    stable = o["all_solves_succeeded"] and o["p_tail"] < 0.1 * o["p0"]
    return _row(
        f"Fig. 5: the closed loop with DOB (14) is stable (`{n}`)",
        "Sec. VI, Fig. 5",
        "the closed-loop system is stable",
        f"‖p_rf‖ from {o['p0']:.3g} m to {o['p_tail']:.2e} m over the last "
        f"{_last_tenth(o):.3g} s; every solve "
        f"{'succeeded' if o['all_solves_succeeded'] else 'did NOT succeed'}; "
        f"‖p_fe‖ ≤ {o['pfe_tail']:.2e} m there",
        "reproduced" if stable else "refuted",
    )


def _fig6_row(n: str, o: dict[str, Any]) -> dict[str, Any]:
    """Fig. 6: the DOB (19) estimate approaches the disturbance (last tenth below 1e-2 of max)."""
    ok = o["e_tail"] <= 0.01 * o["e_max"]
    return _row(
        f"Fig. 6: the DOB (19) estimate approaches the disturbance asymptotically (`{n}`)",
        "Sec. VI, Fig. 6",
        "the estimate approaches the actual disturbance asymptotically",
        f"max |e_dv| = {o['e_max']:.2e} m/s; over the last "
        f"{_last_tenth(o):.3g} s: {o['e_tail']:.2e} "
        f"({o['e_tail'] / o['e_max']:.1e} of the maximum; convergence: below 1e-2)",
        "reproduced" if ok else "refuted",
    )


def _fig8_row(n: str, sc: Scenario, o: dict[str, Any]) -> dict[str, Any]:
    """Fig. 8: ``p_rf`` and ``p_fe`` converge to the origin (with the ZOH floor of the held
    compensation, ``sup|d_v'| delta^2 / 2``, stated when the disturbance is harmonic)."""
    rate = sampled_rate_sup(sc)
    zoh = None if rate is None else rate * o["delta"] ** 2 / 2
    ok = (
        o["all_solves_succeeded"]
        and o["p_tail"] <= 0.01 * o["p0"]
        and o["pfe_tail"] <= 0.01 * max(o["pfe_max"], 1e-300)
    )
    return _row(
        f"Fig. 8: p_rf and p_fe converge to the origin (`{n}`)",
        "Sec. VI, Fig. 8",
        "p_rf and p_fe converge to the origin",
        f"‖p_rf‖: {o['p0']:.3g} m at t = 0, {o['p_tail']:.2e} m over the last tenth; "
        f"‖p_fe‖: max {o['pfe_max']:.2e} m, {o['pfe_tail']:.2e} m over the last tenth "
        "(convergence: below 1e-2 of the initial / largest value)"
        + (
            f". The compensation d̂_v(t_k) is held over each interval while d_v varies, "
            f"which alone leaves ‖p_fe‖ of the order of sup|d_v'| δ²/2 = "
            f"{zoh:.1e} m even with an exact estimate"
            if zoh
            else ""
        ),
        "reproduced" if ok else "refuted",
    )


def _baselines_row(
    ref: str, reference: tuple[Scenario, Any, dict[str, Any]], baselines: Mapping[str, Any]
) -> dict[str, Any]:
    """Figs. 9-10: robust MPC [34] and min-max MPC [35] against the DRMPC run ``ref``, over
    the same windows (a baseline may be run shorter than DRMPC)."""
    sc_ref, r_ref, _ = reference
    parts, smooth, worse, durations = [], [], [], []
    for ctrl, rb in baselines.items():
        ob = sec6_observations(rb, sc_ref)
        durations.append(float(ob["duration"]))
        mb = _window_metrics(rb, ob["settling_time"], ob["duration"])
        mr = _window_metrics(r_ref, ob["settling_time"], ob["duration"])
        smooth.append(mb["tv_v_per_s"] < mr["tv_v_per_s"])
        worse.append(mb["p_rms"] > mr["p_rms"])
        parts.append(
            f"{ctrl}: input variation {mb['tv_v_per_s']:.2e} m/s² (DRMPC "
            f"{mr['tv_v_per_s']:.2e}), RMS ‖p_rf‖ over [{ob['settling_time']:.3g}, "
            f"{ob['duration']:g}] s {mb['p_rms']:.2e} m (DRMPC {mr['p_rms']:.2e})"
        )
    span = ", ".join(f"{d:g}" for d in sorted(set(durations)))
    return _row(
        "Figs. 9-10: robust MPC [34] and min-max MPC [35] have smoother inputs and track "
        f"worse than DRMPC (`{ref}`; over runs of {span} s: the verdict depends on the run "
        "length)",
        "Sec. VI, Figs. 9-10",
        "the control signals of both schemes are relatively smooth ... which leads to poor "
        "tracking performance",
        "; ".join(parts) + " (smoothness: total variation of the applied v per second). "
        f"Computed over runs of {span} s only: the comparison is a statement about that "
        "window, and a longer run can reverse it",
        "reproduced" if all(smooth) and all(worse) else "refuted",
        duration=sorted(set(durations)),
    )
