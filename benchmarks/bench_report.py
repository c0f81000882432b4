"""Wall time of the report build: quick mode (budget 2 min) and full mode (budget 10 min).

Run: ``python benchmarks/bench_report.py [--quick-only] [--notebook NAME ...]``.  Builds into a
temporary folder (nothing in ``reports/`` is touched) through the same
:func:`drmpc_verify.report.build.build_reports` that ``drmpc-verify report`` uses, and prints the
total and per-notebook times against the budgets (the budget that used to be a timed assertion
in ``tests/report/test_report.py``).  Figures go to ``benchmarks/results/report.json``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

from _results import save

from drmpc_verify.report.build import build_reports

BUDGET = {"quick": 120.0, "full": 600.0}


def run(mode: str, notebooks: list[str] | None, figures: dict) -> float:
    with tempfile.TemporaryDirectory(prefix=f"bench-report-{mode}-") as d:
        t0 = time.perf_counter()
        b = build_reports(None, notebooks=notebooks, out_dir=d, quick=(mode == "quick"))
        total = time.perf_counter() - t0
    print(
        f"{mode:>5} build: {total:7.1f} s (budget {BUDGET[mode]:.0f} s) "
        f"{'OK' if total <= BUDGET[mode] else 'OVER BUDGET'}"
    )
    for r in b.reports:
        print(
            f"        {r.name:<13} {r.seconds:7.1f} s  {r.figures:2d} figures  [{r.status}] "
            f"{r.line}"
        )
    figures[mode] = {
        "seconds": total,
        "budget_s": BUDGET[mode],
        "within_budget": total <= BUDGET[mode],
        "reports": {r.name: {"seconds": r.seconds, "figures": r.figures} for r in b.reports},
    }
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick-only", action="store_true", help="skip the full build")
    ap.add_argument("--notebook", action="extend", nargs="+", dest="notebooks", metavar="NAME")
    args = ap.parse_args(argv)
    over = False
    figures: dict = {"notebooks": args.notebooks or "all"}
    t = run("quick", args.notebooks, figures)
    over |= t > BUDGET["quick"]
    if not args.quick_only:
        t = run("full", args.notebooks, figures)
        over |= t > BUDGET["full"]
    save("report", figures)
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
