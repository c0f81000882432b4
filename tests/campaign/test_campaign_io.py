"""Campaign directories (issue 11): another campaign's directory is refused unless
``--force``, corrupt records are reported when resuming, workers exit with their parent,
and records follow the package's one JSON rule for non-finite numbers."""

from __future__ import annotations

import io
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
    flat_row,
    load_campaign,
    load_campaign_file,
    run_campaign,
    summarize,
)
from drmpc_verify.cli.main import main
from drmpc_verify.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
STAND_IN = "drmpc_verify.campaign:stand_in_task"


def _campaign(tmp_path: Path, name: str, *, options: str = "", file: str | None = None) -> Path:
    p = tmp_path / (file or f"{name}.toml")
    p.write_text(
        textwrap.dedent(
            f"""
            [campaign]
            name = "{name}"
            base = "paper-dob19"
            duration = 1.0
            task = "{STAND_IN}"
            [grid]
            "design.varrho" = [0.0, 0.5e-3, 0.01]
            [task_options]
            {options}
            """
        ),
        encoding="utf-8",
    )
    return p


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_a_directory_of_another_campaign_is_refused_unless_force(tmp_path, capsys):
    a = _campaign(tmp_path, "first")
    out = tmp_path / "X"
    run = run_campaign(load_campaign_file(a), out, executor="inline", progress=False)
    assert run.failing_monitor >= 1  # so that failures/ holds something to lose
    assert list((out / "failures").glob("*.toml"))
    before = _tree(out)

    b = _campaign(tmp_path, "other")
    assert main(["campaign", str(b), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "'first'" in err, err
    assert _tree(out) == before  # nothing replaced, nothing deleted
    with pytest.raises(ScenarioError, match="--force"):
        run_campaign(load_campaign_file(b), out, executor="inline", progress=False)
    assert _tree(out) == before

    # the same campaign, extended, is resumed (not refused)
    a2 = _campaign(tmp_path, "first", file="first-again.toml")
    again = run_campaign(load_campaign_file(a2), out, executor="inline", progress=False)
    assert again.reused == 3 and again.ran == 0

    # --force replaces it: the old campaign's records and failure files go
    assert main(["campaign", str(b), "-o", str(out), "-q", "--force", "--workers", "1"]) == 0
    res = load_campaign(out)
    assert res.name == "other" and res.complete
    ids = {r["task_id"] for r in res.records}
    assert {p.stem for p in (out / "tasks").glob("*.json")} == ids
    failing = {r["task_id"] for r in res.records if r["verdict"] == "fails"}
    assert {p.stem for p in (out / "failures").glob("*.toml")} == failing


def test_an_unreadable_manifest_is_refused_unless_force(tmp_path):
    a = _campaign(tmp_path, "first")
    out = tmp_path / "X"
    out.mkdir()
    (out / "campaign.json").write_text("{truncated")
    with pytest.raises(ScenarioError, match="campaign.json"):
        run_campaign(load_campaign_file(a), out, executor="inline", progress=False)
    run = run_campaign(load_campaign_file(a), out, executor="inline", progress=False, force=True)
    assert run.ran == 3


@pytest.mark.parametrize(
    ("damage", "why"),
    [
        (lambda t: t[: len(t) // 2], "truncated"),
        (lambda t: "", "empty"),
        (lambda t: json.dumps({"schema": "other/1"}), "not a"),
        (lambda t: t.replace('"status": "ok"', '"status": "?"'), "without a status"),
    ],
)
def test_resuming_reports_corrupt_records_and_reruns_them(tmp_path, damage, why):
    a = _campaign(tmp_path, "first")
    out = tmp_path / "X"
    first = run_campaign(load_campaign_file(a), out, executor="inline", progress=False)
    good = {p.name: p.read_bytes() for p in (out / "tasks").glob("*.json")}
    victim = sorted(good)[1]
    p = out / "tasks" / victim
    p.write_text(damage(p.read_text()))
    stream = io.StringIO()
    run = run_campaign(load_campaign_file(a), out, executor="inline", progress=False, stream=stream)
    msg = stream.getvalue()
    assert "1 corrupt task record" in msg and victim in msg and why in msg, msg
    assert run.corrupt == (Path(victim).stem,)
    assert (run.reused, run.ran) == (first.total - 1, 1)
    assert load_campaign(out).complete
    # re-run, the record is whole again (equal to the first one outside its timing)
    rec = json.loads(p.read_text())
    old = json.loads(good[victim])
    assert {k: v for k, v in rec.items() if k != "timing"} == {
        k: v for k, v in old.items() if k != "timing"
    }
    # a missing record is not corrupt
    p.unlink()
    stream = io.StringIO()
    run = run_campaign(load_campaign_file(a), out, executor="inline", progress=False, stream=stream)
    assert run.corrupt == () and "corrupt" not in stream.getvalue() and run.ran == 1


def test_records_write_non_finite_margins_as_strings_and_the_table_reads_them_back():
    rec = {
        "task_id": "t",
        "status": "ok",
        "verdict": "holds",
        "seed": 1,
        "params": {"controller": "drmpc", "duration": 1.0},
        "summary": {"x": "nan"},
        "monitors": {
            "a": {"verdict": "holds", "worst_margin": "inf"},
            "b": {"verdict": "fails", "worst_margin": "-inf"},
            "c": {"verdict": "holds", "worst_margin": 0.5},
        },
    }
    row = flat_row(rec)
    assert row["monitor.a.worst_margin"] == float("inf")
    assert row["monitor.b.worst_margin"] == float("-inf")
    assert row["summary.x"] != row["summary.x"]  # NaN
    s = summarize([rec])
    assert s["monitors"]["b"]["worst"]["worst_margin"] == "-inf"
    other = dict(rec, task_id="u", monitors={"a": {"verdict": "holds", "worst_margin": 0.1}})
    s = summarize([rec, other])
    assert s["monitors"]["a"]["worst"]["task_id"] == "u"  # 0.1 < inf


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        # pid (comm) state ppid ...: comm may hold spaces, so split after the last ')'
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid:
            out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_campaign_process_is_killed(tmp_path):
    f = _campaign(tmp_path, "sleepy", options="sleep_s = 60.0")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "drmpc_verify", "campaign", str(f), "-o", str(tmp_path / "o")]
        + ["--workers", "2", "-q"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _children(proc.pid)
            workers = [k for k in kids if "spawn_main" in Path(f"/proc/{k}/cmdline").read_text()]
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        assert len(workers) >= 2, "the campaign did not start its workers"
        time.sleep(1.0)  # the workers are inside their 60 s tasks
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.1)
        left = [w for w in workers if _alive(w)]
        assert not left, f"orphaned workers still running: {left}"
    finally:
        for w in workers:
            try:
                os.kill(w, signal.SIGKILL)
            except OSError:
                pass
        if proc.poll() is None:
            proc.kill()
