# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Reproduction of Sec. VI
#
# The analogues of Figs. 3-10 of the paper from the toolkit's closed-loop simulator
# (`drmpc_verify.sim.simulate`, Algorithm 1 with Problem 1 solved at every sampling instant):
# the disturbance and both estimates, the optimal and applied inputs with the constraint
# index, the tracking errors `p_rf` and `p_fe`, and DRMPC against the baselines (robust MPC
# [34], min-max MPC [35]; same `T`, `delta`, `P`, `Q`, input set `U`, no state constraint
# (27)).  Beside each figure: the paper's stated observation, the reproduced one, and a
# computed comparison.  Where the paper leaves `varrho` free, the simulator uses the
# certificate's witness (stated below with each run).

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None

# %% tags=["remove-input"]

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

from drmpc_verify.report.build import (
    PAPER_ACTIVE_INTERVAL,
    cached_simulate,
    emit_summary,
    md,
    md_table,
    minmax_duration,
    sec6_claims,
    sec6_observations,
)
from drmpc_verify.report.notebook_support import start_notebook


def _log_ok(a):
    """Values for a log axis: exact zeros left out (NaN), nothing clipped."""
    a = np.asarray(a, dtype=float)
    return np.where(a > 0, a, np.nan)


SCENARIOS, LAYER_OK, MISSING = start_notebook("reproduction", SCENARIO_FILES)

# %% tags=["remove-input"]
# Durations: the scenario's own (60 s for the paper's presets), or DURATION; min-max MPC
# solves a min over inputs of a max over disturbance realisations at every step and is about
# ten times slower than Problem 1, so it is simulated over a shorter span.
RUNS, BASE = {}, {}
if LAYER_OK:
    for name, sc in SCENARIOS.items():
        dur = float(DURATION) if DURATION else sc.simulation.duration
        RUNS[name] = (sc, cached_simulate(sc, CACHE_DIR, controller="drmpc", duration=dur))
    base_name = next(
        (n for n in reversed(list(SCENARIOS)) if SCENARIOS[n].observer.type.applies("theorem1.2")),
        list(SCENARIOS)[-1],
    )
    base_sc, base_run = RUNS[base_name]
    bdur = float(base_run.metadata["duration"])
    BASE["robust"] = cached_simulate(base_sc, CACHE_DIR, controller="robust", duration=bdur)
    BASE["minmax"] = cached_simulate(
        base_sc, CACHE_DIR, controller="minmax", duration=minmax_duration(bdur, QUICK)
    )
    rows = []
    for name, (sc, r) in RUNS.items():
        c = r.metadata["constants"]
        s = r.summary()
        rows.append(
            [
                f"`{name}`",
                sc.observer.kind,
                f"{c['tightening']} / {c['lambda_r_reading']}",
                f"{c['varrho']:.6g} ({c['varrho_source']})",
                f"{c['eps']:.6g}",
                f"{c['r']:.6g}",
                f"{s.duration:g}",
                s.steps,
                str(s.all_solves_succeeded),
                f"{s.solve_time_ms['median']:.1f}",
            ]
        )
    for ctrl, r in BASE.items():
        s = r.summary()
        rows.append(
            [
                f"`{base_name}` ({ctrl})",
                "none (no compensation)",
                "input set U",
                "—",
                "—",
                "—",
                f"{s.duration:g}",
                s.steps,
                str(s.all_solves_succeeded),
                f"{s.solve_time_ms['median']:.1f}",
            ]
        )
    display(
        md(
            "The runs:\n\n"
            + md_table(
                [
                    "run",
                    "observer",
                    "reading (B / C)",
                    "varrho",
                    "eps",
                    "r",
                    "duration (s)",
                    "steps",
                    "all solves succeeded",
                    "median solve (ms)",
                ],
                rows,
            )
        )
    )

OBS = {n: sec6_observations(r, sc) for n, (sc, r) in RUNS.items()}
CLAIMS = sec6_claims(RUNS, BASE) if LAYER_OK else []


def show_claims(prefixes):
    rows = [
        [
            c["claim"],
            c["paper"],
            c["evidence"],
            {
                "reproduced": "reproduced",
                "refuted": "refuted",
                "not checkable": "not checkable",
            }[c["verdict"]],
        ]
        for c in CLAIMS
        if c["claim"].startswith(prefixes)
    ]
    if rows:
        display(
            md(md_table(["statement", "the paper says", "reproduced (computed)", "verdict"], rows))
        )


# %% [markdown]
# ## Figs. 3 and 6: the disturbance and its estimates
#
# The disturbance (33) and the estimates of DOB (14) (no model of the disturbance, gain $L_1$)
# and DOB (19) (exosystem (18) with the known frequencies); below, the estimation error on a
# log scale with the static level $\sup|\dot{d}_v| / L_1$ that (15) predicts for DOB (14).

# %% tags=["remove-input"]
if LAYER_OK:
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    first = next(iter(RUNS.values()))[1]
    axes[0].plot(first.t, 1e3 * first.d, "k", lw=1.4, label="d_v (33)")
    for k, (name, (sc, r)) in enumerate(RUNS.items()):
        lab = f"{name}: DOB ({'14' if sc.observer.kind == 'dob14' else '19'})"
        axes[0].plot(r.t, 1e3 * r.dhat, color=f"C{k}", lw=1, label=f"estimate, {lab}")
        # exact zeros have no place on a log axis: they are left out, nothing is clipped
        e_abs = np.abs(np.asarray(r.e_dv, dtype=float))
        axes[1].semilogy(
            r.t, np.where(e_abs > 0, e_abs, np.nan), color=f"C{k}", lw=1, label=f"|e_dv|, {lab}"
        )
        if sc.observer.type.applies("theorem1.1") and sc.disturbance.model == "harmonic":
            from drmpc_verify.report.build import sampled_rate_sup

            lvl = sampled_rate_sup(sc) / sc.observer.L1
            axes[1].axhline(
                lvl, color=f"C{k}", ls="--", lw=0.9, label=f"sup|d_v'|/L1 = {lvl:.2e} ({name})"
            )
    axes[0].set_ylabel("d_v, estimate (mm/s)")
    # legends beside the axes: inside, they covered the curves
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[1].set_ylabel("|e_dv| (m/s, log)")
    axes[1].set_xlabel("t (s)")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[0].set_title("Disturbance and estimates (analogue of Figs. 3 and 6)")
    fig.tight_layout()
    plt.show()
    show_claims(("Fig. 3", "Fig. 6"))

# %% [markdown]
# ## Figs. 4 and 7: optimal and applied inputs, constraint index
#
# The first input of each optimal plan $\tilde{u}^*(t_k|t_k)$ and the applied input
# $u_f = \tilde{u}^* - [\hat{d}_v, 0]^T$ (30); the index of the tightened set (26) for
# $\tilde{u}^*$ (1 on its boundary) and the index $|v|/a + |\omega|/b$ of $\mathcal{U}$ for the
# applied input (above 1: outside $\mathcal{U}$).  Shaded: the interval over which (26) is
# active in the run; hatched: the paper's $t \in [0, 0.7]$ s.

# %% tags=["remove-input"]
if LAYER_OK:
    for name, (sc, r) in RUNS.items():
        K = r.steps
        tk = r.t[:K]
        o = OBS[name]
        zoom = min(3.0, o["duration"])
        fig, axes = plt.subplots(2, 2, figsize=(12, 6.5))
        ax = axes[0, 0]
        ax.step(tk, r.u_star[:, 0], where="post", label="v of u* (optimal)")
        ax.step(tk, r.u_applied[:, 0], where="post", label="v of u_f (applied, (30))")
        ax.set_ylabel("v (m/s)")
        ax.legend()
        ax = axes[0, 1]
        ax.step(tk, r.u_star[:, 1], where="post", label="ω of u*")
        ax.step(tk, r.u_applied[:, 1], where="post", ls="--", label="ω of u_f")
        ax.set_ylabel("ω (rad/s)")
        ax.legend()
        for j, ax in enumerate(axes[1]):
            ax.step(
                tk,
                r.tightened_index_u_star,
                where="post",
                label="index of the tightened set (26), u*",
            )
            ax.step(tk, r.index_applied, where="post", label="index of U, applied u_f")
            ax.axhline(1.0, color="k", lw=0.8)
            if o["active_interval"] is not None:
                ax.axvspan(
                    *o["active_interval"],
                    color="C2",
                    alpha=0.2,
                    label=f"(26) active: [{o['active_interval'][0]:.2f}, "
                    f"{o['active_interval'][1]:.2f}] s",
                )
            ax.axvspan(
                *PAPER_ACTIVE_INTERVAL,
                fill=False,
                hatch="//",
                edgecolor="C3",
                label="paper: [0, 0.7] s",
            )
            ax.set_ylabel("constraint index (-)")
            ax.set_xlabel("t (s)")
            if j == 1:
                ax.set_xlim(0, zoom)
                ax.set_title(f"first {zoom:g} s")
            ax.legend(loc="lower right")
        for ax in axes[0]:
            ax.set_xlabel("t (s)")
        fig.suptitle(
            f"{name}: inputs and constraint index (analogue of Fig. "
            f"{'4' if sc.observer.kind == 'dob14' else '7'})"
        )
        fig.tight_layout()
        plt.show()
    show_claims(("Fig. 4", "Fig. 7"))

# %% [markdown]
# ## Figs. 5 and 8: tracking errors
#
# The tracking error $p_{rf}$ (4) in the follower's frame, and
# $p_{fe} = p_f(t_{k+1}) - \tilde{p}^*_f(t_{k+1}|t_k)$, the one-step gap between the actual
# position and the optimal prediction (the effect of the estimation error on the applied input).

# %% tags=["remove-input"]
if LAYER_OK:
    for name, (sc, r) in RUNS.items():
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
        axes[0].plot(r.t, r.p_rf[:, 0], label="x_rf")
        axes[0].plot(r.t, r.p_rf[:, 1], label="y_rf")
        axes[0].set_ylabel("p_rf (m)")
        axes[0].legend()
        tk = r.t[: r.steps]
        axes[1].semilogy(r.t, _log_ok(np.linalg.norm(r.p_rf, axis=1)), label="‖p_rf‖")
        axes[1].semilogy(tk, _log_ok(np.linalg.norm(r.p_fe, axis=1)), label="‖p_fe‖")
        axes[1].set_ylabel("norm (m, log)")
        axes[1].legend()
        for ax in axes:
            ax.set_xlabel("t (s)")
        fig.suptitle(
            f"{name}: tracking (analogue of Fig. {'5' if sc.observer.kind == 'dob14' else '8'})"
        )
        fig.tight_layout()
        plt.show()
    show_claims(("Fig. 5", "Fig. 8"))

# %% [markdown]
# ## Figs. 9 and 10: DRMPC against robust MPC [34] and min-max MPC [35]
#
# Inputs and tracking errors of the two baselines next to DRMPC on the same scenario.  The
# paper does not state the baselines in full; the toolkit's versions are described in
# `drmpc_verify.mpc` (restricted-constraint robust MPC; min-max over the disturbance bound).

# %% tags=["remove-input"]
if LAYER_OK:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    runs = {"DRMPC (applied)": base_run, **{f"{k} MPC": v for k, v in BASE.items()}}
    for k, (lab, r) in enumerate(runs.items()):
        tk = r.t[: r.steps]
        axes[0].step(tk, r.u_applied[:, 0], where="post", color=f"C{k}", label=lab)
        axes[1].step(tk, r.u_applied[:, 1], where="post", color=f"C{k}", label=lab)
        axes[2].semilogy(r.t, _log_ok(np.linalg.norm(r.p_rf, axis=1)), color=f"C{k}", label=lab)
    axes[0].set_ylabel("v (m/s)")
    axes[1].set_ylabel("ω (rad/s)")
    axes[2].set_ylabel("‖p_rf‖ (m, log)")
    for ax in axes:
        ax.set_xlabel("t (s)")
        ax.legend()
    axes[0].set_title("applied linear velocity (Fig. 9)")
    axes[1].set_title("applied angular velocity (Fig. 9)")
    axes[2].set_title(f"tracking error (Fig. 10), {base_name}")
    fig.tight_layout()
    plt.show()
    show_claims(("Figs. 9-10",))

# %% [markdown]
# ## Figs. 12 and 13: the E-puck experiment (Sec. VI-B), in simulation
#
# The presets `paper-experiment-dob14` / `-dob19`: the task and disturbance (33) of
# Sec. VI with plausible E-puck implementation effects (motion-capture pose noise, Wi-Fi
# delay, DOB sampled on the robot, stepper wheels; *inputs* with their sources in
# `drmpc_verify.implementation`, the paper prints none), over seeded noise realisations.
# Left: x-y trajectories of the reference and the follower (every seed); middle and right:
# the tracking error over time, median over the seeds with the min-max band, with and
# without the pose noise.  The audit report evaluates the two claims of Sec. VI-B on these
# runs.

# %% tags=["remove-input"]
if LAYER_OK:
    from drmpc_verify.experiment import PRESETS as EX_PRESETS
    from drmpc_verify.experiment import report_settings, rms_window, run_experiment

    def _sim_ex(sc, duration):
        return cached_simulate(sc, CACHE_DIR, controller="drmpc", duration=duration)

    EX = run_experiment(
        simulate=_sim_ex, **report_settings(QUICK, float(DURATION) if DURATION else None)
    )
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for j, name in enumerate(EX_PRESETS):
        lab = "DOB (14)" if name.endswith("14") else "DOB (19)"
        for i, r in enumerate(EX.runs[name].values()):
            if j == 0 and i == 0:
                axes[0].plot(r.xi_r[:, 0], r.xi_r[:, 1], "k--", lw=1, label="reference")
            axes[0].plot(
                r.xi_f[:, 0],
                r.xi_f[:, 1],
                color=f"C{j}",
                lw=0.8,
                alpha=0.7,
                label=f"follower, {lab}" if i == 0 else None,
            )
        E = np.array([np.linalg.norm(r.p_rf, axis=1) for r in EX.runs[name].values()])
        t = next(iter(EX.runs[name].values())).t
        ax = axes[1 + j]
        ax.semilogy(t, _log_ok(np.median(E, axis=0)), color=f"C{j}", label=f"{lab}, median")
        ax.fill_between(
            t,
            _log_ok(E.min(axis=0)),
            _log_ok(E.max(axis=0)),
            color=f"C{j}",
            alpha=0.25,
            label=f"min-max over {len(EX.seeds)} seeds",
        )
        q = EX.no_noise[name]
        ax.semilogy(
            q.t,
            _log_ok(np.linalg.norm(q.p_rf, axis=1)),
            color="0.4",
            lw=0.8,
            label="same, without pose noise",
        )
        ax.set_xlabel("t (s)")
        ax.set_ylabel("‖p_rf‖ (m, log)")
        ax.set_title(f"tracking error, {name} (Fig. {12 + j})")
        ax.legend(fontsize=7)
    axes[0].set_aspect("equal")
    axes[0].set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    axes[0].set_title("x-y trajectories (Figs. 12-13)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    plt.show()
    w0 = EX.duration / 3
    rows = []
    for name in EX_PRESETS:
        v = [rms_window(r, w0) for r in EX.runs[name].values()]
        rows.append(
            [
                name,
                f"{1e3 * np.mean(v):.3f}",
                f"{1e3 * np.min(v):.3f}",
                f"{1e3 * np.max(v):.3f}",
                f"{1e3 * rms_window(EX.no_noise[name], w0):.3f}",
            ]
        )
    display(md(f"RMS of ‖p_rf‖ over t ∈ [{w0:g}, {EX.duration:g}] s (mm):"))
    display(md(md_table(["preset", "mean over seeds", "min", "max", "without noise"], rows)))

# %% tags=["remove-input"]
if LAYER_OK:
    n_rep = sum(c["verdict"] == "reproduced" for c in CLAIMS)
    n_ref = sum(c["verdict"] == "refuted" for c in CLAIMS)
    ivs = ", ".join(
        f"{n} [{o['active_interval'][0]:.2f}, {o['active_interval'][1]:.2f}] s"
        if o["active_interval"]
        else f"{n} never"
        for n, o in OBS.items()
    )
    emit_summary(
        f"{len(CLAIMS)} observations of Sec. VI: {n_rep} reproduced, {n_ref} refuted; "
        f"(26) active: {ivs} (paper: [0, 0.7] s)",
        claims=[{k: c[k] for k in ("claim", "verdict")} for c in CLAIMS],
        observations=OBS,
    )
