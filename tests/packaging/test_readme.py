"""The README's "Typical session" runs top to bottom, as written, in an empty folder: every
command exits 0 and leaves the files the next one reads.  The README's Quick start is two shell
blocks, the second of which is what ``.ci/run`` runs."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _session() -> list[list[str]]:
    m = re.search(r"Typical session[^\n]*:\n\n```\n(.*?)```", README, flags=re.S)
    assert m, "README has no Typical session block"
    cmds = []
    for line in m.group(1).splitlines():
        line = line.split("  #", 1)[0].strip()
        if line:
            cmds.append(shlex.split(line))
    return cmds


def test_quick_start_is_two_blocks_and_ci_runs_the_second():
    m = re.search(r"## Quick start\n(.*?)\n## ", README, flags=re.S)
    assert m
    blocks = re.findall(r"```sh\n(.*?)```", m.group(1), flags=re.S)
    assert len(blocks) == 2
    assert "pip install" in blocks[0] and "drmpc-verify certify --preset paper-dob19" in blocks[0]
    assert blocks[1].strip() == "python -m pytest -q"
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m pytest -q" in ci.splitlines()
    # CI installs what the Quick start installs
    extras = re.search(r'pip install -e "\.\[([^\]]*)\]"', blocks[0]).group(1)
    assert f'pip install -e ".[{extras}]"' in ci


def test_session_commands_are_drmpc_verify_commands():
    cmds = _session()
    assert len(cmds) >= 5
    assert all(c[0] == "drmpc-verify" for c in cmds)


@pytest.mark.slow
def test_typical_session_runs_top_to_bottom(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HYPOTHESIS_PROFILE": "ci"}
    for cmd in _session():
        argv = [sys.executable, "-m", "drmpc_verify", *cmd[1:]]
        r = subprocess.run(
            argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=1800
        )
        assert r.returncode == 0, f"{shlex.join(cmd)} exited {r.returncode}: {r.stderr[-1500:]}"
    for f in ("mine.toml", "d.toml", "run.npz", "run.png", "reports/index.html"):
        assert (tmp_path / f).exists(), f"{f} was not written"


def test_design_without_a_design_says_why_on_one_stderr_line(tmp_path, capsys):
    """Piped stdout (JSON): stderr still names the binding condition and the value to change."""
    from drmpc_verify.cli import main

    assert main(["scenario", "--preset", "paper-dob14", "-o", str(tmp_path / "p.toml")]) == 0
    capsys.readouterr()
    argv = ["design", "--scenario", str(tmp_path / "p.toml"), "--format", "json"]
    argv += ["--reading-tightening", "symmetric", "--reading-lambda-r", "tightened"]
    assert main([*argv, "-o", str(tmp_path / "d.toml")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    line = err[0]
    assert line.startswith("no certified design under reading symmetric/tightened")
    assert "assumption1 fails whatever the design" in line
    # the repair is recomputed: the smallest eta above sup|d_v| of (33), rounded up
    from drmpc_verify.rigorous.harmonic import harmonic_sup
    from drmpc_verify.scenario import preset

    terms = [h.as_sine() for h in preset("paper-dob14").disturbance.terms]
    sup = harmonic_sup([(a, c, p) for a, c, p in terms]).upper
    m = re.search(r"with disturbance\.eta = ([0-9.e-]+) the design re-certifies", line)
    assert m, line
    assert sup <= float(m.group(1)) <= sup + 1e-6
    assert not (tmp_path / "d.toml").exists()
    # the value it names works: written with --set, the design certifies
    fixed = tmp_path / "fixed.toml"
    assert (
        main(
            [
                "scenario",
                "--preset",
                "paper-dob14",
                "--set",
                f"disturbance.eta={m.group(1)}",
                "-o",
                str(fixed),
            ]
        )
        == 0
    )
    argv[2] = str(fixed)
    assert main([*argv, "-o", str(tmp_path / "d.toml")]) == 0
    assert main(["certify", "--check", "--scenario", str(tmp_path / "d.toml")]) == 0


def test_scenario_set_changes_and_validates(tmp_path, capsys):
    from drmpc_verify.cli import main
    from drmpc_verify.scenario import load_scenario

    out = tmp_path / "s.toml"
    assert (
        main(
            [
                "scenario",
                "--preset",
                "paper-dob19",
                "--set",
                "disturbance.eta=0.005",
                "--set",
                "design.varrho=0.01",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    sc = load_scenario(out)
    assert sc.disturbance.eta == 0.005 and sc.varrho == 0.01
    for bad in ("disturbance.eta=-1", "disturbance.nope=1", "eta"):
        assert (
            main(
                [
                    "scenario",
                    "--preset",
                    "paper-dob19",
                    "--set",
                    bad,
                    "-o",
                    str(tmp_path / "x.toml"),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ")
    assert not (tmp_path / "x.toml").exists()
