"""Optional dependencies: a command whose extra is missing exits 2 with one line naming the
``pip install`` to run, and writes nothing.  The missing module is simulated by putting ``None``
in ``sys.modules`` of a fresh interpreter (what Python does for a module that cannot be
imported), so the test sees exactly what a user of a core-only install sees."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from drmpc_verify._extras import EXTRAS, check, require
from drmpc_verify.errors import DrmpcError, MissingExtraError

ROOT = Path(__file__).resolve().parents[2]


def _run_without(module: str, argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    code = (
        "import sys\n"
        f"sys.modules[{module!r}] = None\n"
        "from drmpc_verify.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    return subprocess.run(
        [sys.executable, "-c", code, *argv],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env={**__import__("os").environ, "PYTHONPATH": str(ROOT)},
    )


@pytest.mark.parametrize(
    ("module", "extra", "argv"),
    [
        ("nbclient", "report", ["report", "--quick", "--out", "R"]),
        ("hypothesis", "falsify", ["falsify", "--property", "input-in-U", "--budget", "2"]),
        (
            "matplotlib",
            "plot",
            ["simulate", "--preset", "paper-dob19", "-o", "run.npz", "--plot", "run.png"],
        ),
        ("cvxpy", "design", ["design", "--observer", "lmi", "-o", "d.toml"]),
        (
            "pyarrow",
            "campaign",
            ["campaign", str(ROOT / "examples" / "campaign-dob19-disturbance.toml"), "-o", "C"],
        ),
    ],
)
def test_missing_extra_exits_2_naming_the_install(tmp_path, module, extra, argv):
    r = _run_without(module, argv, tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ")
    assert f'pip install "drmpc_verify[{extra}]"' in lines[0]
    assert repr(module) in lines[0]
    assert list(tmp_path.iterdir()) == [], "nothing may be written"


def test_require_returns_the_module_or_a_one_line_error(monkeypatch):
    import json

    assert require("json", "a feature") is json
    monkeypatch.setitem(sys.modules, "cvxpy", None)
    with pytest.raises(MissingExtraError) as ei:
        check("the LMI search", "cvxpy")
    e = ei.value
    assert isinstance(e, DrmpcError) and isinstance(e, ImportError)
    assert (e.module, e.extra, e.name) == ("cvxpy", "design", "cvxpy")
    assert "\n" not in str(e) and 'pip install "drmpc_verify[design]"' in str(e)
    # a dotted module reports its top-level package
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(MissingExtraError, match=r"'pyarrow'.*drmpc_verify\[campaign\]"):
        require("pyarrow.parquet", "the results table")


def test_every_extra_named_by_the_helper_is_declared():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = meta["optional-dependencies"]
    for module, extra in EXTRAS.items():
        assert extra in extras, f"{module} -> [{extra}] is not an extra of pyproject.toml"
        flat = " ".join(extras[extra]).lower()
        dist = {"IPython": "ipykernel", "distributed": "dask[distributed]"}.get(module, module)
        assert dist.lower() in flat or "drmpc_verify[" in flat, (module, extra, extras[extra])
    # the core stays small: no Jupyter, no cvxpy, no plotting in `dependencies`
    core = " ".join(meta["dependencies"]).lower()
    for heavy in ("cvxpy", "matplotlib", "nbclient", "pyarrow", "dask", "hypothesis", "control"):
        assert heavy not in core
    # the test extra brings every other extra (CI installs `.[test]` only)
    assert "drmpc_verify[all]" in extras["test"]
    assert set(extras) >= {"design", "report", "campaign", "dask", "all", "test", "docs", "dev"}
