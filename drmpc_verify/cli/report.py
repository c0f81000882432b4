"""``drmpc-verify report``: execute the report notebooks headless and build HTML reports.

Exit status: 0 built; 1 a notebook failed (``error:`` names the notebook, the cell and the
exception; nothing is written); 2 bad input (checked before any notebook starts: the
scenario, the notebook names, ``--out``, and ``--duration`` under the rule of every
command that simulates).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from drmpc_verify.cli._common import Command, add_scenario_source

__all__ = ["COMMAND", "run"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``report``, in ``--help`` order."""
    add_scenario_source(p)
    p.add_argument(
        "--notebook",
        metavar="NAME",
        action="extend",
        nargs="+",
        dest="notebooks",
        help="build only these notebooks (certificate, reproduction, audit, design, "
        "properties); repeatable",
    )
    p.add_argument(
        "--out", metavar="DIR", default="reports", help="output folder (default: reports)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="quick mode: 10 s simulations and coarse grids (the test-suite mode)",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulated seconds per closed-loop run, a multiple of delta (default: 10 with "
        "--quick, else the scenario's simulation.duration)",
    )
    p.add_argument(
        "--notebooks-dir",
        metavar="DIR",
        help="folder of the notebooks (default: the ones installed with the package)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify report``; returns the exit status (see the module docstring)."""
    from pathlib import Path

    from drmpc_verify.errors import OptionError, ReportError
    from drmpc_verify.io import STDIO, check_output_dir
    from drmpc_verify.progress import Progress
    from drmpc_verify.report.build import build_reports
    from drmpc_verify.scenario import load_scenario, preset

    source: Any = None
    if args.scenario == STDIO:
        source = load_scenario(STDIO)
    elif args.scenario is not None:
        load_scenario(args.scenario)  # bad input -> ScenarioError -> exit 2, nothing built
        source = Path(args.scenario)
    elif args.preset is not None:
        preset(args.preset)  # validate before anything starts
        source = args.preset
    if args.notebooks_dir and not Path(args.notebooks_dir).is_dir():
        raise OptionError("--notebooks-dir", args.notebooks_dir, "an existing folder")
    check_output_dir(args.out, "--out")

    bar = Progress("report", enabled=not args.quiet, plain_every=0, bar=False)
    try:
        build = build_reports(
            source,
            notebooks=args.notebooks,
            out_dir=args.out,
            quick=args.quick,
            progress=(lambda msg: bar.update(message=msg)) if bar.active else None,
            notebooks_dir=args.notebooks_dir,
            duration=args.duration,
        )
    except ReportError as exc:
        bar.close()
        print(f"error: {exc}", file=sys.stderr)
        return 1
    bar.close()
    for r in build.reports:
        print(f"{r.name:<13} {r.html}  {r.line}")
    print(f"index: {build.index} ({build.seconds:.1f} s)")
    return 0


COMMAND = Command(
    name="report",
    help="execute the notebooks of notebooks/ and build HTML reports",
    description="Execute the report notebooks (jupytext percent scripts in notebooks/) "
    "headless, with the scenario and durations injected as parameters, and export "
    "each as a self-contained HTML file with embedded figures, plus an index.html "
    "with one line of verdicts per report. Without --preset/--scenario the reports "
    "cover every preset. A cell that raises stops the build: nothing is written. "
    "Exit status: 0 built; 1 a notebook failed; 2 bad input.",
    options=_options,
    run=run,
    quiet="no progress on stderr",
)
