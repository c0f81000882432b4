"""The core install (no ``sim`` extra): ``certify`` and ``scenario`` never import CasADi, and a
command that needs it exits 2 naming ``pip install "drmpc_verify[sim]"``.

CasADi is made unimportable in a fresh interpreter by a ``sitecustomize`` module on
``PYTHONPATH`` that puts a meta-path finder in front of the import system (any ``import casadi``
or ``import casadi.<sub>`` raises ``ModuleNotFoundError``), which is what a user of
``pip install drmpc_verify`` sees.  The certificate computed there is compared with the one
computed here, with CasADi installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from drmpc_verify.certify.certificate import certify
from drmpc_verify.scenario import preset

ROOT = Path(__file__).resolve().parents[2]

BLOCKER = """
import importlib.abc
import sys


class _NoCasadi(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "casadi" or name.startswith("casadi."):
            raise ModuleNotFoundError(f"No module named {name!r} (blocked)", name=name)
        return None


sys.meta_path.insert(0, _NoCasadi())
"""


def _run(argv: list[str], tmp_path: Path, *, block: bool = True, code: str | None = None):
    site = tmp_path / "site"
    site.mkdir(exist_ok=True)
    if block:
        (site / "sitecustomize.py").write_text(BLOCKER, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}
    cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", "drmpc_verify"]
    return subprocess.run(
        [*cmd, *argv], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300
    )


def test_the_blocker_blocks(tmp_path):
    r = _run([], tmp_path, code="import casadi")
    assert r.returncode == 1 and "ModuleNotFoundError" in r.stderr and "blocked" in r.stderr


@pytest.mark.parametrize("name", ["paper-dob19", "paper-experiment-dob14"])
def test_certify_without_casadi_gives_the_same_certificate(tmp_path, name):
    r = _run(["certify", "--preset", name, "--format", "json"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout)
    want = certify(preset(name)).to_dict()
    assert got["verdict"] == want["verdict"] and got["counts"] == want["counts"]
    assert [(c["id"], c["verdict"]) for c in got["conditions"]] == [
        (c["id"], c["verdict"]) for c in want["conditions"]
    ]
    # the consistency residuals are computed without CasADi, and equal in the two processes
    for a, b in zip(got["conditions"], want["conditions"], strict=True):
        if a["id"].startswith("consistency."):
            assert a["lhs"] == b["lhs"], a["id"]


def test_certify_and_scenario_import_no_casadi(tmp_path):
    code = (
        "import sys\n"
        "from drmpc_verify.cli import main\n"
        "assert main(['certify', '--preset', 'paper-dob14', '-q', '-o', 'c.json']) == 0\n"
        "assert main(['certify', '-q']) == 0\n"
        "assert main(['scenario', '--preset', 'paper-dob19', '-o', 's.toml', '-q']) == 0\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'casadi'))\n"
    )
    r = _run([], tmp_path, block=False, code=code)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1] == "[]", "casadi was imported"


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--preset", "paper-dob19", "--duration", "1", "-o", "run.npz"],
        ["falsify", "--property", "input-in-U", "--budget", "2"],
        ["margins", "--preset", "paper-dob19", "--effect", "delay", "--seeds", "1"],
    ],
)
def test_a_command_that_needs_the_sim_extra_exits_2_naming_it(tmp_path, argv):
    r = _run(argv, tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "'casadi'" in lines[0] and 'pip install "drmpc_verify[sim]"' in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["site"], "nothing may be written"


def test_an_analytic_claim_falsifies_without_casadi(tmp_path):
    r = _run(["falsify", "--property", "omega-r-invariant", "--budget", "2", "-o", "F"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
