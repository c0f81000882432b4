"""Bad input, table-driven, across every command (issue 11): each case must end with exit
status 2, exactly one ``error:`` line on stderr, no traceback, and the folder it ran in
byte-identical (no file changed, none created, none removed).

The way Hypothesis tests its argument validation: one table of refused inputs, one
assertion.  The CLI runs in-process (``main(argv)`` with stdout/stderr captured) so that a
few hundred cases take seconds; :func:`test_issue_reproducers_in_a_subprocess` runs the
issue's reproducers as a user would, in a fresh interpreter.

Every case is refused before any real work starts, so a case that is slow is itself a
finding (an option checked after the computation).
"""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from drmpc_verify.cli.main import main
from drmpc_verify.scenario import preset

ROOT = Path(__file__).resolve().parents[2]

#: A cheap, valid campaign (the stand-in task), for the campaign cases that break
#: something else than the file.
GOOD_CAMPAIGN = """\
[campaign]
name = "ok"
base = "paper-dob19"
duration = 1.0
task = "drmpc_verify.campaign:stand_in_task"
[grid]
"design.varrho" = [0.001]
"""


# --------------------------------------------------------------------------- the world
def _npz(path: Path, **arrays) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _make_world(d: Path) -> None:
    """Every input and pre-existing output the cases refer to (relative to ``d``)."""
    rng = np.random.default_rng(11)
    good = preset("paper-dob14").to_toml()
    (d / "good.toml").write_text(good)
    (d / "existing.json").write_text("previous content\n")
    (d / "existing.toml").write_text("previous content\n")
    (d / "run.npz").write_bytes(b"previous run\n")
    (d / "afile").write_text("a file, not a folder\n")
    (d / "adir").mkdir()
    (d / "adir" / "keep.txt").write_text("kept\n")
    (d / "rand.toml").write_bytes(rng.bytes(2000))
    (d / "latin1.toml").write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    (d / "empty.toml").write_bytes(b"")
    (d / "bad-syntax.toml").write_text("[robot\na = 0.13\n")
    (d / "not-a-scenario.toml").write_text("x = 1\n")
    (d / "nested.toml").write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    (d / "bom.toml").write_bytes(b"\xef\xbb\xbf" + good.encode())
    edits = {
        "neg-a.toml": ("[robot]\na = 0.13\n", "[robot]\na = -0.13\n"),
        "str-a.toml": ("[robot]\na = 0.13\n", "[robot]\na = 'abc'\n"),
        "inf-a.toml": ("[robot]\na = 0.13\n", "[robot]\na = inf\n"),
        "nan-a.toml": ("[robot]\na = 0.13\n", "[robot]\na = nan\n"),
        "huge-a.toml": ("[robot]\na = 0.13\n", "[robot]\na = 1e400\n"),
        "date-a.toml": ("[robot]\na = 0.13\n", "[robot]\na = 1979-05-27\n"),
        "unknown-key.toml": ("[robot]\n", "[robot]\nbogus = 1\n"),
        "bad-T.toml": ("T = 4.0", "T = 4.01"),
        "robot-scalar.toml": ("[robot]\na = 0.13\n", "robot = 3\n[robotx]\na = 0.13\n"),
        "bad-duration.toml": ("[simulation]\nduration = 60.0", "[simulation]\nduration = 60.033"),
    }
    for name, (old, new) in edits.items():
        assert old in good, (name, old)
        (d / name).write_text(good.replace(old, new, 1))
    # result files that are not simulation results
    (d / "e.npz").write_bytes(b"")
    (d / "rand.npz").write_bytes(rng.bytes(3000))
    (d / "text.npz").write_text("hello\n")
    _npz(d / "nometa.npz", t=np.zeros(3))
    _npz(d / "badmeta.npz", metadata=np.array("{not json"))
    _npz(d / "listmeta.npz", metadata=np.array("[1, 2]"))
    _npz(d / "schema.npz", metadata=np.array(json.dumps({"schema": "other/1"})))
    from drmpc_verify.sim.result import SCHEMA

    _npz(d / "noarrays.npz", metadata=np.array(json.dumps({"schema": SCHEMA})))
    np.save(d / "single.npy", np.zeros(3))
    (d / "single.npz").write_bytes((d / "single.npy").read_bytes())
    # campaign files
    (d / "ok.toml").write_text(GOOD_CAMPAIGN)
    camp = {
        "c-rand.toml": None,
        "c-empty.toml": "",
        "c-syntax.toml": "[campaign\nname = 'x'\n",
        "c-no-table.toml": "x = 1\n",
        "c-bad-name.toml": "[campaign]\nname = 'a b'\nbase = 'paper-dob19'\n",
        "c-no-base.toml": "[campaign]\nname = 'x'\nbase = 'missing.toml'\n",
        "c-bad-base.toml": "[campaign]\nname = 'x'\nbase = 'rand.toml'\n",
        "c-axis.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n'robot.a'=[0.1]\n",
        "c-duration.toml": "[campaign]\nname='x'\nbase='paper-dob19'\nduration=0.033\n",
        "c-duration-axis.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\nduration=[1.0, 0.033]\n",
        "c-neg-duration.toml": "[campaign]\nname='x'\nbase='paper-dob19'\nduration=-1.0\n",
        "c-inf-duration.toml": "[campaign]\nname='x'\nbase='paper-dob19'\nduration=inf\n",
        "c-controller.toml": "[campaign]\nname='x'\nbase='paper-dob19'\ncontroller='lqr'\n",
        "c-solver.toml": "[campaign]\nname='x'\nbase='paper-dob19'\nsolver='cplex'\n",
        "c-seed.toml": "[campaign]\nname='x'\nbase='paper-dob19'\nseed=-1\n",
        "c-draws.toml": "[campaign]\nname='x'\nbase='paper-dob19'\ndraws=0\n[random]\n'design.eps'={uniform=[0.01,0.02]}\n",
        "c-dist.toml": "[campaign]\nname='x'\nbase='paper-dob19'\ndraws=2\n[random]\n'design.eps'={gauss=[0.0,1.0]}\n",
        "c-task.toml": "[campaign]\nname='x'\nbase='paper-dob19'\ntask='not a task'\n",
        "c-options.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[task_options]\nbogus=1\n",
        "c-grid-empty.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n'design.eps'=[]\n",
        "c-grid-dup.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[grid]\n'design.eps'=[0.05,0.05]\n",
        "c-varrho.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[set]\n'design.varrho'=0.5\n",
        "c-pose.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[set]\n'follower.pose0'=[1,2]\n",
        "c-extra.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[set]\n'disturbance.extra.amplitude'=0.01\n",
        "c-unknown-table.toml": "[campaign]\nname='x'\nbase='paper-dob19'\n[grids]\nx=[1]\n",
    }
    for name, text in camp.items():
        if text is None:
            (d / name).write_bytes(rng.bytes(1500))
        else:
            (d / name).write_text(text)


def _snapshot(d: Path) -> dict[str, bytes | None]:
    """Every entry under ``d``: file -> bytes, folder -> None."""
    out: dict[str, bytes | None] = {}
    for root, dirs, files in os.walk(d):
        for n in dirs:
            out[os.path.relpath(os.path.join(root, n), d)] = None
        for n in files:
            p = os.path.join(root, n)
            out[os.path.relpath(p, d)] = Path(p).read_bytes()
    return out


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad-inputs")
    _make_world(d)
    return d


# --------------------------------------------------------------------------- the table
# Bad output paths: {ext} is replaced by a suffix the option accepts.
BAD_FILE_OUTPUTS = {
    "is-a-dir": "adir",
    "parent-is-a-file": "afile/x{ext}",
    "ancestor-is-a-file": "afile/sub/x{ext}",
    "unwritable": "/proc/x{ext}",
    "unwritable-missing-parent": "/proc/nonexistent/x{ext}",
    "special-file": "/dev/null",
    "empty": "",
}
BAD_DIR_OUTPUTS = {
    "is-a-file": "afile",
    "parent-is-a-file": "afile/sub",
    "unwritable": "/proc/x",
    "unwritable-root": "/proc",
    "empty": "",
}
BAD_SCENARIOS = {
    "missing": "missing.toml",
    "directory": "adir",
    "random-bytes": "rand.toml",
    "latin-1": "latin1.toml",
    "empty": "empty.toml",
    "syntax": "bad-syntax.toml",
    "not-a-scenario": "not-a-scenario.toml",
    "nested-deeply": "nested.toml",
    "bom": "bom.toml",
    "negative-a": "neg-a.toml",
    "string-a": "str-a.toml",
    "inf-a": "inf-a.toml",
    "nan-a": "nan-a.toml",
    "overflowing-a": "huge-a.toml",
    "date-a": "date-a.toml",
    "unknown-key": "unknown-key.toml",
    "T-not-multiple": "bad-T.toml",
    "robot-not-a-table": "robot-scalar.toml",
    "duration-off-grid": "bad-duration.toml",
}
#: Commands that read --scenario, with the arguments that make the rest valid.
SCENARIO_COMMANDS = {
    "certify": ["certify"],
    "simulate": ["simulate", "--duration", "0.1", "-q"],
    "falsify": ["falsify", "--property", "recursive-feasibility", "--budget", "1"],
    "design": ["design"],
    "report": ["report", "--quick", "--out", "R"],
    "margins": ["margins", "--effect", "delay", "--executor", "inline"],
}
#: (command prefix, option, suffix the option accepts, kind)
OUTPUTS = [
    (["certify", "--preset", "paper-dob14"], "-o", ".json", "file"),
    (["certify", "--preset", "paper-dob14", "--check"], "-o", ".json", "file"),
    (["certify"], "-o", ".txt", "file"),
    (["scenario", "--preset", "paper-dob14"], "-o", ".toml", "file"),
    (["simulate", "--duration", "0.1", "-q"], "-o", ".npz", "file"),
    (["simulate", "--duration", "0.1", "-q", "-o", "new.npz"], "--plot", ".png", "file"),
    (["monitor", "run.npz"], "-o", ".json", "file"),
    (["design"], "-o", ".toml", "file"),
    (["falsify", "--property", "recursive-feasibility", "--budget", "1"], "-o", "", "dir"),
    (["report", "--quick"], "--out", "", "dir"),
    (["campaign", "ok.toml", "-q"], "-o", "", "dir"),
    (["margins", "--effect", "delay", "--executor", "inline"], "-o", ".md", "file"),
    (["margins", "--effect", "delay", "--executor", "inline"], "--failing", ".toml", "file"),
    (
        ["margins", "--effect", "delay", "--effect2", "noise", "--executor", "inline"],
        "--plot",
        ".png",
        "file",
    ),
]
OPTIONS = {
    "certify": [
        ["--preset", "nope"],
        ["--preset", "paper-dob14", "--scenario", "good.toml"],
        ["--varrho", "nan"],
        ["--varrho", "inf"],
        ["--varrho", "-1", "--preset", "paper-dob14"],
        ["--varrho", "abc"],
        ["--eps", "0", "--preset", "paper-dob14"],
        ["--eps", "-1", "--preset", "paper-dob14"],
        ["--eps", "abc"],
        ["--format", "xml"],
        ["--reading-tightening", "sideways"],
        ["--reading-lambda-r", "loose"],
        ["--bogus"],
        ["extra-positional"],
        ["--scenario"],
        ["--scenario", ""],
    ],
    "scenario": [
        [],
        ["--preset", "nope"],
        ["--preset"],
        ["--preset", "paper-dob14", "extra"],
        ["--preset", "paper-dob14", "--bogus"],
    ],
    "simulate": [
        ["--controller", "lqr"],
        ["--solver", "cplex"],
        ["--duration", "0.07"],
        ["--duration", "0.033"],
        ["--duration", "-1"],
        ["--duration", "0"],
        ["--duration", "abc"],
        ["--duration", "inf"],
        ["--duration", "nan"],
        ["--duration", "1e400"],
        ["--duration", "1e-300"],
        ["--varrho", "-0.001"],
        ["--varrho", "0.5"],
        ["--varrho", "nan"],
        ["--eps", "0"],
        ["--eps", "-1"],
        ["--eps", "abc"],
        ["--format", "xml"],
        ["--settling-time", "-1"],
        ["--settling-time", "abc"],
        ["--preset", "paper-dob99"],
        ["--reading-tightening", "sideways"],
        ["-o", "run.txt"],
        ["--plot", "p.jpg"],
        ["-q", "--bogus"],
    ],
    "monitor": [
        [],
        ["missing.npz"],
        ["adir"],
        ["e.npz"],
        ["rand.npz"],
        ["text.npz"],
        ["nometa.npz"],
        ["badmeta.npz"],
        ["listmeta.npz"],
        ["schema.npz"],
        ["noarrays.npz"],
        ["single.npz"],
        ["good.toml"],
        ["run.npz", "--q-reading", "cube"],
        ["run.npz", "--format", "xml"],
        ["run.npz", "-o", "report.txt"],
        ["nometa.npz", "-o", "new.json"],
    ],
    "falsify": [
        [],
        ["--property", "nope"],
        ["--property", "recursive-feasibility", "--budget", "0"],
        ["--property", "recursive-feasibility", "--budget", "-1"],
        ["--property", "recursive-feasibility", "--budget", "abc"],
        ["--property", "recursive-feasibility", "--shrink-budget", "-1"],
        ["--property", "recursive-feasibility", "--duration", "0.033"],
        ["--property", "recursive-feasibility", "--duration", "0.05"],
        ["--property", "recursive-feasibility", "--duration", "-1"],
        ["--property", "recursive-feasibility", "--duration", "0"],
        ["--property", "recursive-feasibility", "--duration", "nan"],
        ["--property", "recursive-feasibility", "--duration", "inf"],
        ["--property", "recursive-feasibility", "--duration", "abc"],
        ["--property", "recursive-feasibility", "--preset", "paper-dob14", "--duration", "0.033"],
        ["--property", "recursive-feasibility", "--replay"],
        ["--property", "recursive-feasibility", "--seed", "abc"],
        ["--property", "recursive-feasibility", "--preset", "nope"],
    ],
    "design": [
        ["--objective", "max-fun"],
        ["--observer", "guess"],
        ["--min-decay", "nan"],
        ["--min-decay", "-1"],
        ["--min-decay", "abc"],
        ["--format", "xml"],
        ["--preset", "nope"],
        ["--reading-lambda-r", "loose"],
    ],
    "report": [
        ["--notebook", "nope", "--out", "R"],
        ["--notebooks-dir", "missing-dir", "--out", "R"],
        ["--notebooks-dir", "afile", "--out", "R"],
        ["--duration", "0.033", "--out", "R"],
        ["--duration", "-1", "--out", "R"],
        ["--duration", "0", "--out", "R"],
        ["--duration", "nan", "--out", "R"],
        ["--duration", "inf", "--out", "R"],
        ["--duration", "abc", "--out", "R"],
        ["--quick", "--duration", "0.07", "--out", "R"],
        ["--preset", "nope", "--out", "R"],
    ],
    "campaign": [
        [],
        ["missing.toml"],
        ["adir"],
        *([f] for f in (
            "c-rand.toml", "c-empty.toml", "c-syntax.toml", "c-no-table.toml",
            "c-bad-name.toml", "c-no-base.toml", "c-bad-base.toml", "c-axis.toml",
            "c-duration.toml", "c-duration-axis.toml", "c-neg-duration.toml",
            "c-inf-duration.toml", "c-controller.toml", "c-solver.toml", "c-seed.toml",
            "c-draws.toml", "c-dist.toml", "c-task.toml", "c-options.toml",
            "c-grid-empty.toml", "c-grid-dup.toml", "c-varrho.toml", "c-pose.toml",
            "c-extra.toml", "c-unknown-table.toml", "rand.toml", "good.toml",
        )),
        ["ok.toml", "--workers", "0"],
        ["ok.toml", "--workers", "abc"],
        ["ok.toml", "--scheduler", "tcp://127.0.0.1:1"],
        ["ok.toml", "--executor", "ray"],
        ["ok.toml", "--executor", "dask", "--scheduler", "tcp://x:1", "--workers", "2"],
    ],
    "margins": [
        [],
        ["--effect", "wind"],
        ["--effect", "delay", "--seeds", "0"],
        ["--effect", "delay", "--steps", "0"],
        ["--effect", "delay", "--workers", "0"],
        ["--effect", "delay", "--duration", "0.033"],
        ["--effect", "delay", "--duration", "-1"],
        ["--effect", "delay", "--hi", "nan"],
        ["--effect", "delay", "--plot", "r.png"],
        ["--effect", "delay", "--scheduler", "tcp://x:1"],
        ["--effect", "delay", "--reading-compensation", "sometimes"],
        ["--effect", "delay", "--preset", "nope"],
        ["--effect", "delay", "--format", "xml"],
    ],
}  # fmt: skip
#: Top-level usage errors.
TOP = [["frobnicate"], ["--bogus"], ["certify", "--format"]]
#: Cases that feed standard input: (argv, stdin bytes).
STDIN_CASES = {
    "certify-stdin-random": (["certify", "--scenario", "-"], np.random.default_rng(3).bytes(999)),
    "certify-stdin-empty": (["certify", "--scenario", "-"], b""),
    "simulate-stdin-syntax": (["simulate", "--scenario", "-", "--duration", "0.1"], b"[robot\n"),
    "design-stdin-latin1": (["design", "--scenario", "-"], "a = 'caf\xe9'\n".encode("latin-1")),
    "report-stdin-bad": (["report", "--scenario", "-", "--out", "R"], b"x = 1\n"),
    "campaign-stdin-random": (["campaign", "-"], np.random.default_rng(4).bytes(500)),
}


def _cases() -> list[tuple[str, list[str], bytes | None]]:
    cases: list[tuple[str, list[str], bytes | None]] = []
    for cmd, head in SCENARIO_COMMANDS.items():
        for what, f in BAD_SCENARIOS.items():
            cases.append((f"{cmd}-scenario-{what}", [*head, "--scenario", f], None))
    for head, opt, ext, kind in OUTPUTS:
        table = BAD_FILE_OUTPUTS if kind == "file" else BAD_DIR_OUTPUTS
        for what, path in table.items():
            name = f"{' '.join(head[:1])}{'-check' if '--check' in head else ''}{opt}-{what}"
            if head == ["certify"]:
                name = f"certify-table{opt}-{what}"
            cases.append((name, [*head, opt, path.format(ext=ext)], None))
    for cmd, variants in OPTIONS.items():
        for i, extra in enumerate(variants):
            cases.append((f"{cmd}-option-{i:02d}-{'_'.join(extra)[:40]}", [cmd, *extra], None))
    for argv in TOP:
        cases.append((f"top-{'_'.join(argv)}", argv, None))
    for name, (argv, data) in STDIN_CASES.items():
        cases.append((name, argv, data))
    ids = [c[0] for c in cases]
    assert len(ids) == len(set(ids)), [i for i in ids if ids.count(i) > 1]
    return cases


CASES = _cases()


def test_the_table_has_at_least_200_bad_inputs():
    assert len(CASES) >= 200, len(CASES)


@pytest.mark.parametrize(("name", "argv", "stdin"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_cleanly(world, monkeypatch, capsys, name, argv, stdin):
    monkeypatch.chdir(world)
    if stdin is not None:
        monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin)))
    before = _snapshot(world)
    rc = main(argv)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and "Traceback" not in out
    after = _snapshot(world)
    assert sorted(after) == sorted(before), set(after) ^ set(before)
    changed = [k for k in before if before[k] != after[k]]
    assert not changed, changed


# --------------------------------------------------------------------------- subprocess
#: The reproducers of issue 11, each as a user types it (run in a fresh interpreter).
REPRODUCERS = [
    "certify --preset paper-dob14 -o /proc/x.json",
    "scenario --preset paper-dob14 -o afile/s.toml",
    "certify --preset paper-dob14 -o adir",
    "certify --preset paper-dob14 --check -o adir",
    "report --quick --out /proc/rep",
    "certify --scenario rand.toml",
    "monitor e.npz",
    "simulate --preset paper-dob14 --duration 0.1 -o run.npz --plot afile/p.png -q",
    "falsify --property recursive-feasibility --duration 0.033",
    "report --duration 0.033 --out R",
    "campaign c-duration.toml -o X",
]


@pytest.mark.parametrize("cmd", REPRODUCERS)
def test_issue_reproducers_in_a_subprocess(tmp_path, cmd):
    _make_world(tmp_path)
    before = _snapshot(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    res = subprocess.run(
        [sys.executable, "-m", "drmpc_verify", *cmd.split()],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("error: "), res.stderr
    assert "Traceback" not in res.stderr
    assert _snapshot(tmp_path) == before


def test_no_file_outputs_when_simulate_plot_fails_after_an_earlier_run(tmp_path):
    """The issue's worst case: an earlier run.npz was overwritten before the plot failed."""
    (tmp_path / "afile").write_text("x")
    run = tmp_path / "run.npz"
    assert main(["simulate", "--duration", "0.1", "-q", "-o", str(run), "--format", "json"]) == 0
    blob = run.read_bytes()
    rc = main(
        [
            "simulate",
            "--duration",
            "0.2",
            "-q",
            "-o",
            str(run),
            "--plot",
            str(tmp_path / "afile/p.png"),
        ]
    )
    assert rc == 2
    assert run.read_bytes() == blob


def test_help_of_the_package_is_unchanged():
    """``python -m drmpc_verify --help`` lists the same commands, in the same order."""
    res = subprocess.run(
        [sys.executable, "-m", "drmpc_verify", "--help"], capture_output=True, text=True
    )
    assert res.returncode == 0
    listed = [m.group(1) for ln in res.stdout.splitlines() if (m := re.match(r"^    (\w+) ", ln))]
    assert listed == [
        "certify", "scenario", "simulate", "falsify", "monitor", "design", "report", "campaign",
        "margins",
    ]  # fmt: skip


def test_campaign_stdin_and_scenario_stdin_work(tmp_path, monkeypatch, capsys):
    """``-`` reads standard input (the good cases of the stdin rows above)."""
    monkeypatch.setattr(
        sys, "stdin", io.TextIOWrapper(io.BytesIO(preset("paper-dob19").to_toml().encode()))
    )
    assert main(["certify", "--scenario", "-", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["scenario"]["name"] == "paper-dob19"
    monkeypatch.setattr(
        sys, "stdin", io.TextIOWrapper(io.BytesIO(textwrap.dedent(GOOD_CAMPAIGN).encode()))
    )
    assert main(["campaign", "-", "--dry-run", "-o", str(tmp_path / "c")]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1
