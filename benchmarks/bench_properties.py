"""Wall time of the property suite (``pytest -m properties``) under the ``ci`` Hypothesis profile.

Run: ``python benchmarks/bench_properties.py [--profile ci] [--budget 300] [-- PYTEST_ARGS...]``.
Runs ``pytest -m properties tests/falsify/test_properties.py`` in a subprocess with
``HYPOTHESIS_PROFILE`` set (default ``ci``), BLAS/OpenMP pinned to one thread, the
example database and pytest's cache disabled (so the timing does not depend on earlier
runs), and prints the wall time, the slowest tests and the outcome against the budget
(default 300 s: the property suite must leave room for the rest of the CI suite; the
hard ceiling is 600 s on 2 cores).  Exit status: pytest's, or 3 when over budget.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

from _results import save

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="ci", help="Hypothesis profile (default ci)")
    ap.add_argument("--budget", type=float, default=300.0, help="seconds (default 300)")
    ap.add_argument("pytest_args", nargs="*", help="extra pytest arguments (after --)")
    args = ap.parse_args(argv)
    env = dict(
        os.environ,
        HYPOTHESIS_PROFILE=args.profile,
        OMP_NUM_THREADS="1",
        OPENBLAS_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
    )
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-m",
        "properties",
        "tests/falsify/test_properties.py",
        "-q",
        "-p",
        "no:cacheprovider",
        "--durations=10",
        "-o",
        "console_output_style=classic",
        *args.pytest_args,
    ]
    t0 = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    # CPU of the pytest process (and its compilers): on a loaded machine the wall time is
    # mostly waiting for a core, the CPU time is not
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    out = proc.stdout
    tail = out.strip().splitlines()
    summary = tail[-1] if tail else ""
    slow = re.findall(r"^\s*([\d.]+)s call\s+(\S+)", out, flags=re.M)
    print(
        f"property suite, profile {args.profile}: {wall:.1f} s wall "
        f"(budget {args.budget:.0f} s) {'OK' if wall <= args.budget else 'OVER BUDGET'}; "
        f"CPU {cpu:.1f} s; load average {os.getloadavg()}"
    )
    print(f"  {summary}")
    for sec, name in slow[:10]:
        print(f"  {float(sec):7.1f} s  {name.split('::')[-1]}")
    save(
        "properties",
        {
            "profile": args.profile,
            "wall_s": wall,
            "cpu_s": cpu,
            "budget_s": args.budget,
            "within_budget": wall <= args.budget,
            "pytest_summary": summary,
            "returncode": proc.returncode,
            "slowest": [[float(sec), name.split("::")[-1]] for sec, name in slow[:10]],
        },
    )
    if proc.returncode != 0:
        sys.stdout.write(out[-4000:])
        sys.stderr.write(proc.stderr[-2000:])
        return proc.returncode
    return 0 if wall <= args.budget else 3


if __name__ == "__main__":
    sys.exit(main())
