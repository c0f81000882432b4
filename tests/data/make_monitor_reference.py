"""Regenerate the stored runs and monitor reports of ``tests/monitors/test_monitors_vectorized.py``.

The reports were written by the per-step implementation of the monitors (commit 5cbb87a,
``drmpc_verify/monitors/core.py`` before the vectorisation); rerunning this script with the
current code rewrites them with the current implementation, which defeats their purpose:
only rerun it to add a case, from that commit (``git worktree add /tmp/ref 5cbb87a``).

Usage: ``python tests/data/make_monitor_reference.py`` (writes ``tests/data/monitor_runs/``).
"""

from __future__ import annotations

import gzip
from pathlib import Path

OUT = Path(__file__).parent / "monitor_runs"

# name -> (preset, replacements, simulate kwargs)
CASES = {
    "dob14": ("paper-dob14", {}, {"varrho": 0.0083, "duration": 2.0}),
    "dob19": (
        "paper-dob19",
        {"reading.lambda_r": "tightened"},
        {"varrho": 0.00845, "duration": 2.0},
    ),
    "nominal": (
        "paper-dob14",
        {
            "disturbance": {"model": "bounded", "eta": 0.003, "rate_bound": 0.01},
            "design": {},
            "reading.tightening": "symmetric",
            "reading.lambda_r": "tightened",
        },
        {"controller": "nominal", "duration": 2.0},
    ),
}

# report name -> (run, monitor kwargs; "ocp": True builds the run's OCP for candidate.ocp_*)
REPORTS = {
    "dob14": ("dob14", {}),
    "dob14-qmax": ("dob14", {"q_reading": "max"}),
    "dob14-ocp": ("dob14", {"ocp": True}),
    "dob19": ("dob19", {}),
    "nominal": ("nominal", {}),
}


def monitor_kwargs(report: str, res) -> dict:
    """The keyword arguments of ``monitor`` for a stored report (builds the OCP if asked)."""
    run, kw = REPORTS[report]
    kw = dict(kw)
    if kw.pop("ocp", False):
        from drmpc_verify.mpc import build_ocp

        md = res.metadata
        kw["ocp"] = build_ocp(
            scenario_of(run),
            controller=md["controller"],
            varrho=md["constants"]["varrho"],
            eps=md["constants"]["eps"],
        )
    return kw


def scenario_of(name: str):
    from drmpc_verify.scenario import preset

    pre, repl, _ = CASES[name]
    sc = preset(pre)
    if repl:
        sc = sc.replace(repl)
    return sc


def main() -> None:
    from drmpc_verify.monitors import monitor
    from drmpc_verify.sim import simulate

    OUT.mkdir(parents=True, exist_ok=True)
    for name, (_, _, kw) in CASES.items():
        sc = scenario_of(name)
        res = simulate(sc, **kw)
        res.save(OUT / f"{name}.npz")
        print(name, res.steps, res.metadata["termination"])
    from drmpc_verify.sim import load_result

    for rname, (run, _) in REPORTS.items():
        res = load_result(OUT / f"{run}.npz")
        rep = monitor(res, scenario=scenario_of(run), **monitor_kwargs(rname, res))
        (OUT / f"{rname}.monitors.json.gz").write_bytes(gzip.compress(rep.to_json().encode()))
        print(rname, rep.failed())


if __name__ == "__main__":
    main()
