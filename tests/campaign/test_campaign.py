"""Campaigns (issue 7): file format, task identity, executors, resume, failures, outputs, CLI.

Most properties are about the engine, so they use the cheap stand-in task
(:func:`drmpc_verify.campaign.engine.stand_in_task`); the executor-equivalence test runs
real closed-loop runs of a few simulated seconds.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from drmpc_verify.campaign.engine import (
    AXES,
    CONTROLLERS,
    comparable,
    load_campaign,
    load_campaign_file,
    parse_campaign,
    run_campaign,
    worker_cache,
)
from drmpc_verify.cli.main import main
from drmpc_verify.errors import ScenarioError
from drmpc_verify.scenario import load_scenario, preset

ROOT = Path(__file__).resolve().parents[2]
STAND_IN = "drmpc_verify.campaign:stand_in_task"


def _write(tmp_path: Path, text: str, name: str = "c.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def _stand_in_campaign(
    tmp_path: Path, *, options: str = "", draws: int = 2, name: str = "c.toml"
) -> Path:
    return _write(
        tmp_path,
        f"""
        [campaign]
        name = "standin"
        base = "paper-dob19"
        duration = 2.0
        seed = 11
        draws = {draws}
        task = "{STAND_IN}"

        [grid]
        "disturbance.frequency_scale" = [1.0, 1.25]
        controller = ["drmpc", "nominal"]

        [random]
        "disturbance.terms[0].phase" = {{ uniform = [0.0, 6.0] }}
        "follower.pose0[2]" = {{ uniform = [-3.0, 3.0] }}

        [task_options]
        {options}
        """,
        name,
    )


# --------------------------------------------------------------------------- format
def test_example_campaigns_parse_and_expand():
    files = sorted((ROOT / "examples").glob("campaign-*.toml"))
    assert files, "examples/campaign-*.toml is missing"
    for f in files:
        c = load_campaign_file(f)
        tasks = c.tasks()
        assert len(tasks) >= 2
        assert len({t.task_id for t in tasks}) == len(tasks)
        for t in tasks:
            assert t.scenario.simulation.duration == t.params["duration"]
            assert t.params["controller"] in CONTROLLERS


def test_expansion_is_grid_times_draws_and_applies_every_axis(tmp_path):
    c = load_campaign_file(_stand_in_campaign(tmp_path, draws=3))
    tasks = c.tasks()
    assert len(tasks) == 2 * 2 * 3
    base = preset("paper-dob19")
    for t in tasks:
        fs = t.params["disturbance.frequency_scale"]
        terms = t.scenario.disturbance.terms
        assert terms[0].frequency == base.disturbance.terms[0].frequency * fs
        assert terms[1].frequency == base.disturbance.terms[1].frequency * fs
        assert terms[0].phase == t.params["disturbance.terms[0].phase"]
        assert 0.0 <= terms[0].phase <= 6.0
        assert t.scenario.follower.pose0[2] == t.params["follower.pose0[2]"]
        assert t.scenario.follower.pose0[:2] == base.follower.pose0[:2]
        # frequency scale 1 keeps the disturbance inside DOB (19)'s class; 1.25 takes it out
        assert t.derived["in_observer_class"] is (fs == 1.0)
    # common random numbers: the same draws at every grid point
    phases = {}
    for t in tasks:
        key = (t.params["controller"], t.params["disturbance.frequency_scale"])
        phases.setdefault(key, []).append(t.params["disturbance.terms[0].phase"])
    assert len({tuple(v) for v in phases.values()}) == 1
    assert len(set(next(iter(phases.values())))) == 3


def test_extra_term_scales_poses_readings_and_design_axes(tmp_path):
    c = parse_campaign(
        {
            "campaign": {"name": "x", "base": "paper-dob14", "duration": 1.0},
            "grid": {
                "disturbance.amplitude_scale": [2.0],
                "disturbance.extra.amplitude": [0.001],
                "disturbance.extra.frequency": [0.3],
                "follower.pose0": [[0.1, 0.2, 0.3]],
                "reading.tightening": ["shift", "symmetric"],
                "design.varrho": [0.005],
                "design.eps": [0.05],
                "reference.pose0[0]": [0.5],
            },
        }
    )
    tasks = c.tasks()
    assert len(tasks) == 2
    base = preset("paper-dob14")
    for t in tasks:
        sc = t.scenario
        assert len(sc.disturbance.terms) == 3
        assert sc.disturbance.terms[0].amplitude == 2.0 * base.disturbance.terms[0].amplitude
        extra = sc.disturbance.terms[2]
        assert (extra.amplitude, extra.frequency, extra.phase) == (0.001, 0.3, 0.0)
        assert sc.follower.pose0 == (0.1, 0.2, 0.3)
        assert sc.reference.pose0[0] == 0.5
        assert (sc.varrho, sc.eps) == (0.005, 0.05)
    assert {t.scenario.reading.tightening for t in tasks} == {"shift", "symmetric"}


def test_task_ids_are_stable_hashes_of_the_parameters(tmp_path):
    a = load_campaign_file(_stand_in_campaign(tmp_path))
    b = load_campaign_file(_stand_in_campaign(tmp_path))
    assert [t.task_id for t in a.tasks()] == [t.task_id for t in b.tasks()]
    assert [t.params for t in a.tasks()] == [t.params for t in b.tasks()]
    # reordering the grid (axes and values) keeps every id; extending it keeps the old ones
    grid = {"controller": ["nominal", "drmpc"], "design.varrho": [0.01, 0.005]}
    head = {"name": "x", "base": "paper-dob19", "duration": 1.0, "task": STAND_IN}
    c1 = parse_campaign({"campaign": head, "grid": grid})
    c2 = parse_campaign(
        {
            "campaign": head,
            "grid": dict(reversed(list({k: list(reversed(v)) for k, v in grid.items()}.items()))),
        }
    )
    c3 = parse_campaign({"campaign": head, "grid": {**grid, "design.varrho": [0.005, 0.01, 0.02]}})
    ids1 = {t.task_id for t in c1.tasks()}
    assert ids1 == {t.task_id for t in c2.tasks()}
    assert ids1 < {t.task_id for t in c3.tasks()}
    # the seed of a task derives from its id; another master seed moves every draw
    c4 = load_campaign_file(
        _write(
            tmp_path,
            _stand_in_campaign(tmp_path).read_text().replace("seed = 11", "seed = 12"),
            "c4.toml",
        )
    )
    assert not ({t.task_id for t in c4.tasks()} & {t.task_id for t in a.tasks()})
    assert len({t.seed for t in a.tasks()}) == len(a.tasks())


BAD = {
    "malformed TOML": ("[campaign\nname = 'x'", "valid TOML"),
    "unknown table": ("[campaign]\nname='x'\nbase='paper-dob19'\n[grids]\nx=[1]", "grids"),
    "unknown key": ("[campaign]\nname='x'\nbase='paper-dob19'\nseeds=1", "campaign.seeds"),
    "unknown axis": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n'robot.a'=[0.1]",
        "grid.robot.a",
    ),
    "bad value": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n"
        "'disturbance.terms[0].amplitude'=[0.001, -1.0]",
        "grid.disturbance.terms[0].amplitude[1]",
    ),
    "no such term": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n'disturbance.terms[5].phase'=[0.0]",
        "disturbance.terms[5].phase",
    ),
    "duration off the grid": (
        "[campaign]\nname='x'\nbase='paper-dob19'\nduration=1.01",
        "campaign.duration",
    ),
    "varrho >= a": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n'design.varrho'=[0.5]",
        "grid.design.varrho",
    ),
    "bad distribution": (
        "[campaign]\nname='x'\nbase='paper-dob19'\ndraws=2\n[random]\n"
        "'design.eps'={gauss=[0.0, 1.0]}",
        "random.design.eps",
    ),
    "random without draws": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[random]\n'design.eps'={uniform=[0.01, 0.02]}",
        "campaign.draws",
    ),
    "unknown controller": (
        "[campaign]\nname='x'\nbase='paper-dob19'\ncontroller='lqr'",
        "campaign.controller",
    ),
    "unknown base": ("[campaign]\nname='x'\nbase='paper-dob99'", "campaign.base"),
    "unknown solver": (
        "[campaign]\nname='x'\nbase='paper-dob19'\nsolver='cplex'",
        "campaign.solver",
    ),
    "axis in set and grid": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[set]\n"
        "'design.eps'=0.05\n[grid]\n'design.eps'=[0.05]",
        "grid.design.eps",
    ),
    "unknown task option": (
        "[campaign]\nname='x'\nbase='paper-dob19'\n[task_options]\nmonitor={substep=4}",
        "task_options.monitor.substep",
    ),
    "bad name": ("[campaign]\nname='a b'\nbase='paper-dob19'", "campaign.name"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_campaign_files_exit_2_and_write_nothing(tmp_path, capsys, case):
    text, field = BAD[case]
    f = tmp_path / "bad.toml"
    f.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["campaign", str(f), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert field in err, err
    assert not out.exists()
    with pytest.raises(ScenarioError):
        load_campaign_file(f)


def test_bad_options_exit_2_and_write_nothing(tmp_path, capsys):
    f = _stand_in_campaign(tmp_path)
    out = tmp_path / "out"
    assert main(["campaign", str(f), "-o", str(out), "--scheduler", "tcp://x:1"]) == 2
    assert main(["campaign", str(f), "-o", str(out), "--workers", "0"]) == 2
    assert main(["campaign", str(tmp_path / "missing.toml"), "-o", str(out)]) == 2
    errs = capsys.readouterr().err.strip().splitlines()
    assert len(errs) == 3 and all(e.startswith("error: ") for e in errs)
    assert not out.exists()


def test_axes_table_names_every_pattern():
    for name in (
        "controller",
        "duration",
        "design.varrho",
        "design.eps",
        "reading.tightening",
        "reading.lambda_r",
        "disturbance.terms[i].amplitude",
        "disturbance.terms[i].frequency",
        "disturbance.terms[i].phase",
        "disturbance.frequency_scale",
        "disturbance.extra.frequency",
        "follower.pose0",
        "follower.pose0[k]",
    ):
        assert name in AXES


# --------------------------------------------------------------------------- engine
def test_failing_and_crashing_tasks_do_not_stop_the_campaign(tmp_path):
    f = _stand_in_campaign(
        tmp_path,
        options=(
            'fail_when = { controller = "nominal", "disturbance.frequency_scale" = 1.25 }\n'
            'die_when = { controller = "drmpc", "disturbance.frequency_scale" = 1.25 }'
        ),
        draws=2,
    )
    c = load_campaign_file(f)
    run = run_campaign(c, tmp_path / "out", executor="local", workers=2, progress=False)
    res = run.results
    assert run.total == 8 and run.ran == 8 and res.complete
    by = {
        (r["params"]["controller"], r["params"]["disturbance.frequency_scale"]): r
        for r in res.records
    }
    assert len(by) == 4
    raised = by[("nominal", 1.25)]
    assert raised["status"] == "failed"
    assert raised["error"]["type"] == "RuntimeError"
    assert "stand-in failure" in raised["error"]["message"]
    died = by[("drmpc", 1.25)]
    assert died["status"] == "failed" and died["error"]["type"] == "WorkerDied"
    for key in (("drmpc", 1.0), ("nominal", 1.0)):
        assert by[key]["status"] == "ok" and by[key]["summary"]["final_tracking_error"] > 0
    s = res.summary()
    assert s["failed"] == 4 and s["ok"] == 4
    assert {t["task_id"] for t in s["failed_tasks"]} == {
        r["task_id"] for r in res.records if r["status"] == "failed"
    }
    for r in res.records:
        if r["status"] == "failed":
            load_scenario(tmp_path / "out" / "errors" / f"{r['task_id']}.toml")


def test_dask_default_cluster_records_failures_and_equals_inline(tmp_path):
    f = _stand_in_campaign(
        tmp_path,
        options=('fail_when = { controller = "nominal", "disturbance.frequency_scale" = 1.25 }'),
    )
    a = run_campaign(
        load_campaign_file(f), tmp_path / "dask", executor="dask", workers=2, progress=False
    )
    b = run_campaign(load_campaign_file(f), tmp_path / "inline", executor="inline", progress=False)
    assert a.ran == b.ran == 8 and a.failed == b.failed == 2
    assert [comparable(r) for r in a.results.records] == [comparable(r) for r in b.results.records]
    assert {r["timing"]["omp_num_threads"] for r in a.results.records} == {"1"}


def test_dry_run_lists_the_tasks_and_writes_nothing(tmp_path, capsys):
    f = _stand_in_campaign(tmp_path)
    assert main(["campaign", str(f), "-o", str(tmp_path / "out"), "--dry-run"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == [t.task_id for t in load_campaign_file(f).tasks()]
    assert not (tmp_path / "out").exists()


def _records(d: Path) -> dict[str, dict]:
    return {r["task_id"]: comparable(r) for r in load_campaign(d).records}


def test_resume_after_a_killed_campaign_runs_only_the_missing_tasks(tmp_path):
    f = _stand_in_campaign(tmp_path, options="sleep_s = 0.25", draws=4)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drmpc_verify",
            "campaign",
            str(f),
            "-o",
            str(out),
            "--workers",
            "2",
            "-q",
        ],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            done = list((out / "tasks").glob("*.json")) if (out / "tasks").exists() else []
            if len(done) >= 4 or proc.poll() is not None:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its workers: our process group
        proc.wait()
    before = {p.name: p.read_bytes() for p in (out / "tasks").glob("*.json")}
    total = len(load_campaign_file(f).tasks())
    assert 4 <= len(before) < total, "the campaign was not interrupted in the middle"
    partial = load_campaign(out)
    assert not partial.complete and len(partial.missing) == total - len(before)

    run = run_campaign(load_campaign_file(f), out, workers=2, progress=False)
    assert (run.reused, run.ran) == (len(before), total - len(before))
    for name, data in before.items():  # the records from before are kept as they were
        assert (out / "tasks" / name).read_bytes() == data
    assert load_campaign(out).complete
    # and the records equal those of an uninterrupted campaign
    fresh = run_campaign(
        load_campaign_file(f), tmp_path / "fresh", executor="inline", progress=False
    )
    assert fresh.ran == total
    assert _records(out) == _records(tmp_path / "fresh")
    # a third run has nothing left to do
    again = run_campaign(load_campaign_file(f), out, workers=2, progress=False)
    assert (again.reused, again.ran) == (total, 0)


def test_outputs_table_summary_and_replayable_failures(tmp_path):
    f = _stand_in_campaign(tmp_path, draws=2)
    run = run_campaign(load_campaign_file(f), tmp_path / "out", executor="inline", progress=False)
    d = tmp_path / "out"
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pq.read_table(d / "results.parquet")
    assert table.num_rows == run.total == 8
    assert pacsv.read_csv(d / "results.csv").num_rows == 8
    res = load_campaign(d)
    assert res.table().num_rows == 8 and res.table().column_names == table.column_names
    rows = res.rows()
    for col in (
        "task_id",
        "status",
        "verdict",
        "seed",
        "param.controller",
        "param.duration",
        "param.disturbance.frequency_scale",
        "derived.in_observer_class",
        "summary.final_tracking_error",
        "monitor.tracking_bounded.verdict",
        "monitor.tracking_bounded.worst_margin",
        "timing.task_wall_s",
    ):
        assert col in rows[0], col
    assert "summary.solve_time_ms" not in rows[0]  # wall clock lives in timing
    summary = json.loads((d / "summary.json").read_text())
    assert summary == json.loads(json.dumps(res.summary()))
    m = summary["monitors"]["tracking_bounded"]
    margins = [r["monitors"]["tracking_bounded"]["worst_margin"] for r in res.records]
    assert m["runs"] == 8 and m["worst"]["worst_margin"] == min(margins)
    worst = res.record(m["worst"]["task_id"])
    assert worst["params"] == m["worst"]["params"]
    assert (
        m["held_fraction"]
        == sum(r["monitors"]["tracking_bounded"]["verdict"] == "holds" for r in res.records) / 8
    )
    assert "# Campaign standin" in (d / "summary.md").read_text()
    failing = [r for r in res.records if r["verdict"] == "fails"]
    assert failing  # the stand-in's observer monitor fails without a varrho
    assert sorted(p.stem for p in (d / "failures").glob("*.toml")) == sorted(
        r["task_id"] for r in failing
    )
    for r in failing:
        sc = load_scenario(d / "failures" / f"{r['task_id']}.toml")
        assert sc == res.scenario(r["task_id"])
        assert sc.simulation.duration == r["params"]["duration"]
        assert sc.digest() == r["scenario_digest"]


# --------------------------------------------------------------------------- closed loop
REAL = """
    [campaign]
    name = "equiv"
    base = "paper-dob19"
    duration = 2.0
    seed = 5
    draws = 2

    [set]
    "design.varrho" = 0.01

    [grid]
    "disturbance.frequency_scale" = [1.0, 1.3]

    [random]
    "disturbance.terms[0].phase" = { uniform = [0.0, 6.283185307179586] }
    "follower.pose0[2]" = { uniform = [-3.0, 0.0] }
    """


@pytest.fixture(scope="module")
def real_local(tmp_path_factory):
    """A small campaign of real closed-loop runs (2 s simulated each) on the local pool."""
    d = tmp_path_factory.mktemp("real")
    f = _write(d, REAL)
    run = run_campaign(
        load_campaign_file(f), d / "local", executor="local", workers=2, progress=False
    )
    return f, d, run


@pytest.mark.slow
def test_local_and_dask_give_identical_closed_loop_records(real_local):
    from distributed import LocalCluster

    f, d, run = real_local
    assert run.ran == 4 and run.failed == 0, [r["error"] for r in run.results.records]
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask_run = run_campaign(
            load_campaign_file(f),
            d / "dask",
            executor="dask",
            scheduler=cluster.scheduler_address,
            progress=False,
        )
    assert dask_run.ran == 4 and dask_run.failed == 0
    local = [comparable(r) for r in run.results.records]
    assert local == [comparable(r) for r in dask_run.results.records]
    for r in run.results.records + dask_run.results.records:
        assert r["timing"]["omp_num_threads"] == "1"
        assert r["summary"]["steps"] == 40 and r["summary"]["varrho"] == 0.01
        assert "solve_time_ms" in r["timing"] and "solve_time_ms" not in r["summary"]
        assert r["monitors"] and all(
            m["verdict"] in ("holds", "fails", "inconclusive") for m in r["monitors"].values()
        )
    # the four runs share one OCP structure: each worker built it once and reused it
    assert sum(r["timing"]["ocp_reused"] for r in run.results.records) >= 1
    # out of DOB (19)'s class at frequency scale 1.3, in it at 1.0
    assert {
        r["params"]["disturbance.frequency_scale"]: r["derived"]["in_observer_class"]
        for r in run.results.records
    } == {1.0: True, 1.3: False}


@pytest.mark.slow
def test_failure_files_replay_the_run_with_simulate(real_local, capsys):
    f, d, run = real_local
    res = run.results
    failing = [r for r in res.records if r["verdict"] == "fails"]
    rec = failing[0] if failing else res.records[0]
    path = d / "local" / ("failures" if failing else "errors") / f"{rec['task_id']}.toml"
    if not failing:  # no failure to replay: write the scenario as a failure file would be
        path = d / "replay.toml"
        res.scenario(rec["task_id"]).write_toml(path)
    capsys.readouterr()
    assert main(
        [
            "simulate",
            "--scenario",
            str(path),
            "--controller",
            rec["params"]["controller"],
            "--duration",
            str(rec["params"]["duration"]),
            "--format",
            "json",
            "-q",
        ]
    ) in (0, 1)
    replayed = json.loads(capsys.readouterr().out)
    for key in (
        "final_tracking_error",
        "max_applied_constraint_index",
        "failed_steps",
        "max_tracking_error_after_settling",
        "tightened_constraint_active_steps",
    ):
        assert replayed[key] == rec["summary"][key], key


def test_controllers_and_solvers_match_the_simulator():
    from drmpc_verify import mpc
    from drmpc_verify.campaign import engine as campaign

    assert campaign.CONTROLLERS == tuple(mpc.CONTROLLERS)
    assert campaign.SOLVERS == tuple(mpc.SOLVERS)


def test_worker_cache_builds_once_per_key():
    calls = []
    for _ in range(3):
        assert worker_cache(("test", 1), lambda: calls.append(1) or "solver") == "solver"
    worker_cache(("test", 2), lambda: calls.append(2) or "other")
    assert calls == [1, 2]


def test_a_pool_broken_before_a_submit_loses_no_task(tmp_path, monkeypatch):
    """The local executor's race: a worker dying between a wait and the next submit breaks
    the pool, and ``submit`` raises; the task it was given must stay queued for the next pool
    (before the fix it was dropped: 7 records of 8 under load)."""
    import concurrent.futures
    from concurrent.futures import Future
    from concurrent.futures.process import BrokenProcessPool

    from drmpc_verify.campaign.executors import _run_local
    from drmpc_verify.campaign.tasks import _payload

    class BreaksOnThirdSubmit:
        submits = 0

        def __init__(self, **kw):
            pass

        def submit(self, fn, payload):
            type(self).submits += 1
            if type(self).submits == 3:
                raise BrokenProcessPool("a child process terminated abruptly")
            fut: Future = Future()
            fut.set_result(fn(payload))
            return fut

        def shutdown(self, wait=True, cancel_futures=False):
            pass

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", BreaksOnThirdSubmit)
    c = load_campaign_file(_stand_in_campaign(tmp_path))
    payloads = [_payload(c, t) for t in c.tasks()]
    got: list[str] = []
    _run_local(payloads, 2, lambda rec: got.append(rec["task_id"]))
    assert BreaksOnThirdSubmit.submits == len(payloads) + 1
    assert sorted(got) == sorted(p["task_id"] for p in payloads)
