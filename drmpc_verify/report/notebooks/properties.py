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
# # Properties and counterexamples
#
# What the property-based falsification (`drmpc-verify falsify`, built on the online monitors
# of `drmpc_verify.monitors.core`) found.  Each claim is a statement of the paper (its theorems,
# the steps of their proofs, Remark 2) or a belief stronger than the theorems; a
# counterexample is a scenario (design, initial state and disturbance) on which the claim's
# monitors fail.  The stored counterexamples (`drmpc_verify/falsify/counterexamples/*.toml`, each with its
# JSON report) are replayed here in the closed loop: the claim is evaluated again, the
# deciding monitor is plotted against its tolerance, and the run is shown.

# %% tags=["parameters"]
SCENARIO_FILES = {}
SOURCE = "presets"
QUICK = False
DURATION = None
CACHE_DIR = None
COUNTEREXAMPLES_DIR = None  # default: the ones shipped with the package

# %% tags=["remove-input"]
import json
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

from drmpc_verify.falsify import STORED_COUNTEREXAMPLES
from drmpc_verify.report.build import (
    emit_summary,
    fmt,
    md,
    md_table,
)
from drmpc_verify.report.notebook_support import start_notebook

SCENARIOS, LAYER_OK, MISSING = start_notebook("properties", SCENARIO_FILES)
CX_DIR = Path(COUNTEREXAMPLES_DIR) if COUNTEREXAMPLES_DIR else STORED_COUNTEREXAMPLES

# %% [markdown]
# ## The claims

# %% tags=["remove-input"]
if LAYER_OK:
    from drmpc_verify.falsify.search import CLAIMS

    rows = [
        [f"`{c.name}`", c.kind, c.reference, c.statement, ", ".join(c.monitors) or "(own)"]
        for c in CLAIMS.values()
    ]
    n_paper = sum(c.kind in ("theorem", "proof", "claim") for c in CLAIMS.values())
    display(
        md(
            f"{len(CLAIMS)} claims ({n_paper} from the paper, the others stronger beliefs "
            "or analytic properties):\n\n"
            + md_table(["claim", "kind", "reference", "statement", "monitors"], rows)
        )
    )

# %% [markdown]
# ## The claims on the report's scenarios
#
# Every claim evaluated on each scenario of this report as it is (the falsifier's searches
# start from certified designs; the paper's own design is *not* certified, see the
# certificate report, so a failure here refutes the claim for that design, not the
# theorem).  Normalized margin below zero: the claim fails on that scenario.  Quick mode
# shortens every run to at most 1 s and uses the first scenario only.

# %% tags=["remove-input"]
EVAL = []
if LAYER_OK:
    from drmpc_verify.falsify.search import evaluate_claim

    cap = 1.0 if QUICK else math.inf
    for name, sc in list(SCENARIOS.items())[: 1 if QUICK else None]:
        for c in CLAIMS.values():
            if sc.observer.kind not in c.observers or (
                c.disturbance_models and sc.disturbance.model not in c.disturbance_models
            ):
                continue
            dur = min(c.duration, cap)
            out = evaluate_claim(c.name, sc.replace({"simulation.duration": dur}))
            EVAL.append(
                {
                    "scenario": name,
                    "claim": c.name,
                    "kind": c.kind,
                    "duration": dur,
                    "margin": out.margin,
                    "normalized": out.normalized,
                    "failed": out.failed,
                    "monitor": out.monitor,
                    "first_failure_time": out.first_failure_time,
                }
            )
    if EVAL:
        names = list(dict.fromkeys(e["claim"] for e in EVAL))
        scen = list(dict.fromkeys(e["scenario"] for e in EVAL))
        fig, ax = plt.subplots(figsize=(10, 0.9 + 0.32 * len(names)))
        hgt = 0.8 / len(scen)
        for k, sn in enumerate(scen):
            ys, xs, cs = [], [], []
            for i, cn in enumerate(names):
                e = next((x for x in EVAL if x["claim"] == cn and x["scenario"] == sn), None)
                if e is None or not math.isfinite(e["normalized"]):
                    continue
                ys.append(i + (k - (len(scen) - 1) / 2) * hgt)
                xs.append(float(np.clip(e["normalized"], -1.0, 1.0)))
                cs.append("#c0392b" if e["failed"] else f"C{k}")
            ax.barh(ys, xs, height=hgt, color=cs, label=sn)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_yticks(range(len(names)))
        ax.set_yticklabels(names, fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("normalized margin of the claim (-), clipped to [-1, 1]; red: fails")
        ax.set_title("Each claim on each scenario of the report")
        ax.legend(loc="lower right")
        fig.tight_layout()
        plt.show()
        rows = [
            [
                f"`{e['scenario']}`",
                f"`{e['claim']}`",
                e["kind"],
                fmt(e["duration"]),
                fmt(e["margin"]),
                "fails" if e["failed"] else "holds",
                e["monitor"] or "—",
                fmt(e["first_failure_time"]),
            ]
            for e in EVAL
        ]
        display(
            md(
                md_table(
                    [
                        "scenario",
                        "claim",
                        "kind",
                        "run (s)",
                        "margin",
                        "on this scenario",
                        "deciding monitor",
                        "first failure t (s)",
                    ],
                    rows,
                )
            )
        )

# %% [markdown]
# ## Stored counterexamples, replayed

# %% tags=["remove-input"]
REPLAYS = []
if LAYER_OK:
    from drmpc_verify.falsify.search import closed_loop, evaluate_claim, get_claim
    from drmpc_verify.scenario import load_scenario

    reports = sorted(CX_DIR.glob("*.json")) if CX_DIR.is_dir() else []
    if not reports:
        display(
            md(
                f"No stored counterexample in `{CX_DIR}`: the falsification runs whose "
                "results are kept there found none, or none has been stored yet."
            )
        )
    for rp in reports:
        rep = json.loads(rp.read_text(encoding="utf-8"))
        toml = rp.with_name(rep.get("scenario_file", rp.stem + ".toml"))
        name = rep.get("property", rp.stem)
        if not toml.exists():
            REPLAYS.append({"file": rp.name, "property": name, "status": "scenario file missing"})
            continue
        sc = load_scenario(toml)
        claim = get_claim(name)
        out = evaluate_claim(name, sc)
        REPLAYS.append(
            {
                "file": toml.name,
                "property": name,
                "kind": claim.kind,
                "reference": claim.reference,
                "stored_margin": rep.get("margin"),
                "replayed_margin": out.margin,
                "still_fails": bool(out.failed),
                "monitor": out.monitor,
                "first_failure_time": out.first_failure_time,
                "scenario": sc,
                "claim": claim,
                "outcome": out,
                "examples_tried": rep.get("examples_tried"),
                "seed": rep.get("seed"),
            }
        )
    if REPLAYS:
        rows = [
            [
                f"`{r['file']}`",
                f"`{r['property']}`",
                r.get("kind", "—"),
                r.get("reference", "—"),
                fmt(r.get("stored_margin")),
                fmt(r.get("replayed_margin")),
                ("still refutes" if r.get("still_fails") else "no longer fails")
                if "still_fails" in r
                else r["status"],
                r.get("monitor") or "—",
                fmt(r.get("first_failure_time")),
            ]
            for r in REPLAYS
        ]
        display(
            md(
                md_table(
                    [
                        "file",
                        "claim",
                        "kind",
                        "reference",
                        "stored margin",
                        "replayed margin",
                        "replay",
                        "deciding monitor",
                        "first failure t (s)",
                    ],
                    rows,
                )
            )
        )

# %% tags=["remove-input"]
if LAYER_OK:
    from drmpc_verify.monitors.core import run_data_from_result
    from drmpc_verify.paper.kinematics import reference_pose, tracking_error

    for r in REPLAYS:
        if "outcome" not in r:
            continue
        sc, claim, out = r["scenario"], r["claim"], r["outcome"]
        if not (claim.monitors and claim.evaluator is None):
            # no trace to plot: say what was evaluated instead of drawing empty axes
            display(
                md(
                    f"`{r['property']}` is evaluated by its own procedure, not by a monitor over "
                    f"a run: margin {fmt(out.margin)} "
                    f"({'still fails' if out.failed else 'no longer fails'})."
                )
            )
            continue
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
        ax = axes[0]
        res, mrep = closed_loop(sc, q_reading=claim.q_reading)
        mon = out.monitor or claim.monitors[0]
        tr = mrep[mon]
        ax.plot(tr.t, tr.margin, label=f"margin of {mon}")
        ax.plot(tr.t, -tr.tol, "k--", lw=0.8, label="−tolerance (fails below)")
        if tr.first_failure_time is not None:
            ax.axvline(
                tr.first_failure_time,
                color="C3",
                ls=":",
                label=f"first failure t = {tr.first_failure_time:.3g} s",
            )
        ax.set_ylabel("margin = rhs − lhs (units of the inequality)")
        ax.set_title(f"{r['property']}: {tr.reference}")
        ax.legend()
        run = run_data_from_result(res)
        xr = reference_pose(run.t, sc.reference.pose0, sc.reference.vr, sc.reference.wr)
        p, _ = tracking_error(run.xi[: len(run.t)], xr)
        axes[1].plot(run.t, np.linalg.norm(p, axis=1), label="‖p_rf‖")
        axes[1].set_ylabel("‖p_rf‖ (m)")
        axes[1].set_title(f"the run of {r['file']}")
        axes[1].legend()
        ax.set_xlabel("t (s)")
        axes[1].set_xlabel("t (s)")
        fig.tight_layout()
        plt.show()

# %% tags=["remove-input"]
if LAYER_OK:
    n = len([r for r in REPLAYS if "outcome" in r])
    still = sum(1 for r in REPLAYS if r.get("still_fails"))
    paper = sorted(
        {
            r["property"]
            for r in REPLAYS
            if r.get("still_fails") and r.get("kind") in ("theorem", "proof", "claim")
        }
    )
    fails = sorted({f"{e['claim']} ({e['scenario']})" for e in EVAL if e["failed"]})
    emit_summary(
        f"{n} stored counterexample(s), {still} still refute on replay"
        + (f"; paper claims refuted: {', '.join(paper)}" if paper else "")
        + f"; on the report's scenarios {len(fails)} of {len(EVAL)} claim evaluations "
        "fail",
        counterexamples=n,
        still_failing=still,
        paper_claims_refuted=paper,
        scenario_failures=fails,
    )
