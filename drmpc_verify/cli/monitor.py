"""``drmpc-verify monitor RESULT.npz``: the online monitors of a saved closed-loop run.

Evaluates :func:`drmpc_verify.monitors.core.monitor` on a result saved by ``drmpc-verify
simulate -o`` (the scenario is read from the result's metadata) and writes the report next
to it, ``RESULT.npz.monitors.json`` (:func:`drmpc_verify.monitors.core.report_path_for`), or
to ``-o``.  Exit status: 0; with ``--check`` 1 when a monitor of the paper's claims (not the
``stronger.*`` ones) failed; 2 bad input (an unreadable or foreign result file, an unusable
output path; nothing written).
"""

from __future__ import annotations

import argparse
import sys

from drmpc_verify.cli._common import Command, note

__all__ = ["COMMAND", "run"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``monitor``, in ``--help`` order."""
    p.add_argument("result", metavar="RUN.npz", help="a result written by simulate -o")
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE.json",
        help="where to write the report (default RUN.npz.monitors.json)",
    )
    p.add_argument(
        "--q-reading",
        choices=["sqrt", "max"],
        default="sqrt",
        help="reading of q in (44)-(49): q^2 = max(Q) (sqrt, sound; default) or q = max(Q) (max)",
    )
    p.add_argument(
        "--format",
        choices=["text", "json"],
        default="text",
        help="summary on stdout (default text)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 when a monitor of the paper's claims (not stronger.*) failed",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify monitor``; returns the exit status (see the module docstring)."""
    from drmpc_verify.errors import ScenarioError
    from drmpc_verify.io import check_input_file, check_output_file, write_files
    from drmpc_verify.jsonio import dumps
    from drmpc_verify.monitors.core import monitor, report_path_for
    from drmpc_verify.scenario import Scenario
    from drmpc_verify.sim import load_result

    check_input_file(args.result, "RUN.npz", "simulation result")
    if args.output is not None:
        checked = check_output_file(args.output, "--output", suffixes=(".json",))
    else:
        checked = check_output_file(report_path_for(args.result), "RUN.npz (report next to it)")
    assert checked is not None  # stdout is not accepted here: a path or a PathError
    path = checked
    res = load_result(args.result)
    sc_dict = res.metadata.get("scenario")
    if not isinstance(sc_dict, dict):
        raise ScenarioError("result metadata", args.result, "a 'scenario' table")
    sc = Scenario.from_dict(sc_dict)
    rep = monitor(res, scenario=sc, q_reading=args.q_reading)
    write_files([(path, rep.to_json())])
    if args.format == "json":
        sys.stdout.write(dumps(rep.summary(), indent=2) + "\n")
    else:
        print(rep.summary_text())
    note(args, f"monitor report written to {path}")
    bad = rep.failed(kinds=("theorem", "proof", "claim", "repaired"))
    return 1 if (args.check and bad) else 0


COMMAND = Command(
    name="monitor",
    help="evaluate the online monitors on a saved closed-loop run",
    description="Evaluate every online monitor (candidate (31), Lemma 3-4, (49), Remark 2, "
    "observer bounds, stronger claims) on a run saved by `drmpc-verify simulate "
    "-o RUN.npz`, print the summary and write the report next to the run "
    "(RUN.npz.monitors.json) or to -o. Exit status: 0 done; 1 with --check when "
    "a monitor of the paper's claims failed; 2 bad input.",
    options=_options,
    run=run,
)
