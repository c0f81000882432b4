"""CLI: exit codes, bad input gives a one-line error and writes nothing, --check gating."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from drmpc_verify.cli.main import main


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "drmpc_verify", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


def test_certify_preset_json_to_file(tmp_path):
    out = tmp_path / "c.json"
    assert main(["certify", "--preset", "paper-dob19", "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["scenario"]["name"] == "paper-dob19"


def test_check_exit_codes(tmp_path):
    # the paper preset fails (e.g. Assumption 1): --check must say so with 1
    assert (
        main(["certify", "--preset", "paper-dob14", "--check", "-o", str(tmp_path / "x.json")]) == 1
    )
    # a design that certifies: exit 0
    from drmpc_verify import preset

    sc = preset("paper-dob14").replace(
        {
            "disturbance": {"model": "bounded", "eta": 0.003, "rate_bound": 0.01},
            "design": {},
            "reading.tightening": "symmetric",
            "reading.lambda_r": "tightened",
        }
    )
    f = tmp_path / "ok.toml"
    sc.write_toml(f)
    assert main(["certify", "--scenario", str(f), "--check", "-o", str(tmp_path / "y.json")]) == 0


@pytest.mark.parametrize(
    "edit",
    [
        ("[robot]\na = 0.13\n", "[robot]\na = -0.13\n"),
        ("T = 4.0", "T = 4.01"),
        ("[robot]\n", "[robot]\nbogus = 1\n"),
        ("poles = [\n", "poles = [\n    0.5,\n"),
        ("[robot]\n", "[robot\n"),
    ],
)
def test_bad_scenario_exit_2_and_nothing_written(tmp_path, edit):
    src = tmp_path / "s.toml"
    assert main(["scenario", "--preset", "paper-dob19", "-o", str(src)]) == 0
    text = src.read_text()
    assert edit[0] in text, edit
    src.write_text(text.replace(edit[0], edit[1], 1))
    out = tmp_path / "cert.json"
    out.write_text("previous content")
    res = run("certify", "--scenario", str(src), "-o", str(out))
    assert res.returncode == 2
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), res.stderr
    assert out.read_text() == "previous content"
    assert not list(tmp_path.glob(".cert.json.*"))


def test_bad_options_exit_2(tmp_path):
    assert run("certify", "--preset", "nope").returncode == 2
    assert run("certify", "--preset", "paper-dob14", "--varrho", "nan").returncode == 2
    assert run("certify", "--reading-tightening", "sideways").returncode == 2
    out = tmp_path / "z.json"
    assert (
        run("certify", "--preset", "paper-dob14", "--varrho", "-1", "-o", str(out)).returncode == 2
    )
    assert not out.exists()


def test_no_arguments_prints_table():
    res = run("certify")
    assert res.returncode == 0
    assert "paper-dob14" in res.stdout and "paper-dob19" in res.stdout


def test_help_documents_options():
    res = run("certify", "--help")
    for opt in (
        "--check",
        "--reading-tightening",
        "--reading-lambda-r",
        "--varrho",
        "--eps",
        "--format",
        "--scenario",
        "--preset",
    ):
        assert opt in res.stdout
