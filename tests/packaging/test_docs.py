"""The documentation site builds offline with warnings as errors, and shows what it promises:
the CLI reference of every subcommand (generated from the parsers), the API reference of every
public name, the certificate's fields, the derivations."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# sphinx, numpydoc and myst-parser come with the `test` extra: a missing one fails here (CI must
# build the documentation), it is not skipped
import sphinx  # noqa: E402,F401


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("docs")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            "-d",
            str(out / "doctrees"),
            str(ROOT / "docs"),
            str(out / "html"),
        ],
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert r.returncode == 0, f"sphinx failed:\n{r.stderr[-4000:]}"
    return out / "html"


@pytest.mark.slow
def test_cli_reference_has_every_subcommand_and_option(site):
    import argparse

    from drmpc_verify.cli import build_parser

    html = (site / "cli.html").read_text(encoding="utf-8")
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, parser in sub.choices.items():
        assert f'id="cli-{name}"' in html, name
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert flag in html, f"{name} {flag} missing from the CLI reference"


@pytest.mark.slow
def test_api_reference_has_every_public_name(site):
    from tests.packaging.test_docstrings import PACKAGES

    html = (site / "api.html").read_text(encoding="utf-8")
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if callable(obj):
                assert (
                    f"{pkg}.{name}" in html
                    or f'id="{pkg}.{name}"' in html
                    or (pkg == "drmpc_verify" and name in html)
                ), f"{pkg}.{name} missing from the API reference"


@pytest.mark.slow
def test_pages_exist_offline(site):
    for page in (
        "index",
        "getting-started",
        "readings",
        "cli",
        "api",
        "certificate",
        "formats",
        "derivations/index",
        "changelog",
    ):
        assert (site / f"{page}.html").exists(), page
    cert = (site / "certificate.html").read_text(encoding="utf-8")
    assert "schema_version" in cert and "conditions[].verdict" in cert
    derivations = sorted((ROOT / "docs" / "derivations").glob("*.md"))
    assert len(derivations) >= 2
    for d in derivations:
        assert (site / "derivations" / f"{d.stem}.html").exists(), d.name
