"""Installed size of the wheel, core and with extras, each in a fresh virtual environment.

Run: ``python benchmarks/bench_install.py [--extras report test ...] [--report-run]``
(default: the core only).  Builds the wheel of this checkout, installs it from the configured
package index (pip's cache helps) into a new venv per variant (no system site-packages), and
measures what ``pip install`` put into ``site-packages``: the total in MB (pip itself, about
10 MB, included and also given apart), the largest distributions and the package count.  In the
core venv it runs ``drmpc-verify certify --preset paper-dob19`` (must exit 0) and ``simulate``
(must exit 2 naming ``pip install "drmpc_verify[sim]"``: CasADi is not in the core); with
``--report-run`` the ``report`` venv runs ``drmpc-verify report --quick`` from an empty folder.
Figures go to ``benchmarks/results/install_size.json``.  Target (issue 14): core at most
~400 MB installed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import save

ROOT = Path(__file__).resolve().parents[1]
TARGET_MB = 400.0


def _mb(path: Path) -> float:
    if path.is_file():
        return path.stat().st_size / 1e6
    return (
        sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink()) / 1e6
    )


def _site(venv: Path) -> Path:
    return next((venv / "lib").glob("python*/site-packages"))


def _sizes(site: Path) -> dict[str, float]:
    """MB per top-level entry of ``site-packages`` (``.dist-info`` folders folded into 'meta')."""
    out: dict[str, float] = {}
    for p in site.iterdir():
        key = "dist-info" if p.name.endswith(".dist-info") else p.name
        out[key] = out.get(key, 0.0) + _mb(p)
    return out


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=3600)


def _install(whl: Path, variant: str, d: Path) -> tuple[Path, float]:
    venv = d / f"venv-{variant}"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    spec = str(whl) if variant == "core" else f"{whl}[{variant}]"
    t0 = time.perf_counter()
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", spec], check=True)
    return venv, time.perf_counter() - t0


def _core_commands(venv: Path, cwd: Path) -> dict:
    exe = str(venv / "bin" / "drmpc-verify")
    c = _run([exe, "certify", "--preset", "paper-dob19", "--format", "json"], cwd)
    s = _run([exe, "simulate", "--preset", "paper-dob19", "--duration", "1"], cwd)
    return {
        "certify_exit": c.returncode,
        "simulate_exit": s.returncode,
        "simulate_stderr": s.stderr.strip(),
        "simulate_names_sim_extra": 'pip install "drmpc_verify[sim]"' in s.stderr,
    }


def _report_command(venv: Path, d: Path) -> dict:
    empty = d / "empty"
    empty.mkdir()
    t0 = time.perf_counter()
    r = _run([str(venv / "bin" / "drmpc-verify"), "report", "--quick", "--out", "R"], empty)
    return {"report_exit": r.returncode, "report_s": time.perf_counter() - t0}


def measure(whl: Path, variant: str, d: Path, report_run: bool) -> dict:
    """Install ``whl`` (``variant``: ``core`` or an extra) in a fresh venv under ``d`` and
    return its figures."""
    venv, dt = _install(whl, variant, d)
    site = _site(venv)
    sizes = _sizes(site)
    pip_mb = sum(v for k, v in sizes.items() if k in ("pip", "setuptools", "_distutils_hack"))
    n = len(_run([str(venv / "bin" / "pip"), "list", "--format=freeze"], d).stdout.splitlines())
    row: dict = {
        "install_s": dt,
        "site_packages_mb": sum(sizes.values()),
        "pip_mb": pip_mb,
        "without_pip_mb": sum(sizes.values()) - pip_mb,
        "packages": n,
        "largest_mb": {k: round(v, 1) for k, v in sorted(sizes.items(), key=lambda kv: -kv[1])[:8]},
    }
    if variant == "core":
        row.update(_core_commands(venv, d))
    if variant == "report" and report_run:
        row.update(_report_command(venv, d))
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--extras", nargs="*", default=[], help="extras to measure besides the core")
    ap.add_argument(
        "--report-run", action="store_true", help="run `report --quick` in the report venv"
    )
    args = ap.parse_args(argv)
    figures: dict = {"target_core_mb": TARGET_MB}
    with tempfile.TemporaryDirectory(prefix="bench-install-") as tmp:
        d = Path(tmp)
        subprocess.run(
            [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(d), str(ROOT)],
            check=True,
        )
        (whl,) = d.glob("drmpc_verify-*.whl")
        for variant in ["core", *args.extras]:
            row = measure(whl, variant, d, args.report_run)
            figures[variant] = row
            print(
                f"{variant:>8}: {row['site_packages_mb']:7.1f} MB in site-packages "
                f"({row['without_pip_mb']:.1f} MB without pip), {row['packages']} packages; "
                "largest: " + ", ".join(f"{k} {v}" for k, v in row["largest_mb"].items())
            )
    if "core" in figures:
        c = figures["core"]
        met = c["site_packages_mb"] <= TARGET_MB
        print(
            f"core target <= ~{TARGET_MB:.0f} MB: {'met' if met else 'NOT met'}; certify exit "
            f"{c['certify_exit']}, simulate exit {c['simulate_exit']} "
            f"({'names' if c['simulate_names_sim_extra'] else 'does NOT name'} the sim extra)"
        )
    save("install_size", figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
