"""Packaging: the wheel carries what the commands need outside the source tree.

``test_wheel_reports_outside_the_repository`` builds the wheel, installs it with the ``report``
extra into a temporary virtual environment and runs ``drmpc-verify certify`` and
``drmpc-verify report --quick`` from an empty folder, as a pip user would.  The environment sees
the machine's site-packages (``--system-site-packages``), so the dependencies resolve without a
download, while the package itself comes only from the wheel (checked: it is imported from the
venv, and the source tree is not on the path).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


def _cli(venv: Path, cwd: Path, *argv: str, timeout: float = 600) -> subprocess.CompletedProcess:
    """``drmpc-verify *argv`` of the venv ``venv``, run in ``cwd`` with a clean environment."""
    return subprocess.run(
        [str(venv / "bin" / "drmpc-verify"), *argv],
        cwd=cwd,
        env=_clean_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
        check=True,
        env=_clean_env(),
        timeout=600,
    )
    (whl,) = out.glob("drmpc_verify-*.whl")
    return whl


@pytest.mark.slow
def test_wheel_contents(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for nb in ("certificate", "reproduction", "audit", "design", "properties"):
        assert f"drmpc_verify/report/notebooks/{nb}.py" in names
    assert "drmpc_verify/py.typed" in names
    assert any(n.startswith("drmpc_verify/falsify/counterexamples/") for n in names)
    assert "drmpc_verify/falsify/claims.toml" in names  # the claim registry's table
    assert not any(n.startswith(("tests/", "notebooks/", "benchmarks/")) for n in names)
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(wheel).read(meta).decode()
    from drmpc_verify import __version__

    assert f"Version: {__version__}" in text  # the one version source
    assert "License-Expression: MIT" in text
    lic = [n for n in names if n.endswith("/LICENSE")]
    assert lic, "LICENSE is not in the wheel"
    # the core requirements are exactly pyproject's `dependencies`
    core = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    req = [
        ln[len("Requires-Dist: ") :] for ln in text.splitlines() if ln.startswith("Requires-Dist")
    ]
    assert sorted(r for r in req if "extra ==" not in r) == sorted(core)


@pytest.mark.slow
def test_wheel_reports_outside_the_repository(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, timeout=300
    )
    py = venv / "bin" / "python"
    env = _clean_env()
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "--no-build-isolation", f"{wheel}[report]"],
        check=True,
        env=env,
        timeout=900,
    )
    work = tmp_path / "empty"
    work.mkdir()
    where = subprocess.run(
        [str(py), "-c", "import drmpc_verify, sys; print(drmpc_verify.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert Path(where).is_relative_to(venv), f"imported from {where}, not from the wheel"
    r = _cli(venv, work, "certify", "--preset", "paper-dob19", "--format", "json")
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["scenario"]
    r = _cli(venv, work, "report", "--quick", "--out", "R", "-q", timeout=1800)
    assert r.returncode == 0, r.stderr[-2000:]
    index = json.loads((work / "R" / "index.json").read_text(encoding="utf-8"))
    assert [e["name"] for e in index["reports"]] == [
        "certificate",
        "reproduction",
        "audit",
        "design",
        "properties",
    ]
    props = (work / "R" / "properties.html").read_text(encoding="utf-8")
    assert "No stored counterexample" not in props  # the shipped counterexamples were replayed


#: Distributions of the optional extras that the core install must not pull in (what made it
#: 1.2 GB; its size in MB against the ~400 MB target is measured by benchmarks/bench_install.py).
EXTRAS_ONLY = (
    "casadi",
    "cvxpy",
    "clarabel",
    "nbconvert",
    "nbclient",
    "matplotlib",
    "pandas",
    "pyarrow",
    "dask",
    "control",
    "ipykernel",
)


@pytest.mark.slow
def test_core_wheel_certifies_in_a_fresh_venv_without_the_extras(wheel, tmp_path):
    """``pip install <wheel>`` into a venv that sees nothing of this machine's packages (the
    dependencies come from the package index; pip's cache helps): ``certify`` gives the same
    verdicts as here, ``simulate`` names the ``sim`` extra, CasADi is absent, and no
    distribution of an optional extra is installed.  Its size in MB (target ~400) is measured
    by ``benchmarks/bench_install.py``, not here."""
    from drmpc_verify.certify.certificate import certify
    from drmpc_verify.scenario import preset

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    env = _clean_env()
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", str(wheel)], check=True, env=env, timeout=1800
    )
    work = tmp_path / "empty"
    work.mkdir()

    def run(*argv: str) -> subprocess.CompletedProcess:
        return _cli(venv, work, *argv)

    probe = "import importlib.util as u; print(u.find_spec('casadi') is None)"
    absent = subprocess.run([str(py), "-c", probe], capture_output=True, text=True, env=env)
    assert absent.stdout.strip() == "True", "casadi was installed with the core"
    r = run("certify", "--preset", "paper-dob19", "--format", "json")
    assert r.returncode == 0, r.stderr[-2000:]
    got, want = json.loads(r.stdout), certify(preset("paper-dob19")).to_dict()
    assert [(c["id"], c["verdict"]) for c in got["conditions"]] == [
        (c["id"], c["verdict"]) for c in want["conditions"]
    ]
    s = run("simulate", "--preset", "paper-dob19", "--duration", "1")
    assert s.returncode == 2 and 'pip install "drmpc_verify[sim]"' in s.stderr, s.stderr
    names = "import importlib.metadata as m; print(*sorted(d.metadata['Name'].lower() for d in m.distributions()))"
    installed = set(
        subprocess.run(
            [str(py), "-c", names], capture_output=True, text=True, env=env
        ).stdout.split()
    )
    assert {"drmpc_verify", "numpy", "python-flint"} <= installed, installed  # the probe saw them
    pulled = sorted(installed & set(EXTRAS_ONLY))
    assert not pulled, f"the core install pulled in extras' distributions: {pulled}"
    assert list(work.iterdir()) == []
