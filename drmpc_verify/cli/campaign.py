"""``drmpc-verify campaign FILE``: run a campaign of closed-loop runs, resumably, in parallel.

Exit status: 0 the campaign ran to the end (whatever the verdicts); with ``--check``, 1 when
a run raised or failed a monitor; 2 bad input (a one-line ``error:``, nothing written: the
file, every task, the output folder, and an output folder that holds a different campaign
unless ``--force``); 130 interrupted (rerun to resume).
"""

from __future__ import annotations

import argparse
import signal
import sys
from typing import Any

from drmpc_verify.cli._common import Command, executor_options, note

__all__ = ["COMMAND", "run"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``campaign``, in ``--help`` order."""
    p.add_argument("file", metavar="FILE", help="campaign TOML file ('-' reads standard input)")
    p.add_argument(
        "--executor",
        choices=["local", "dask"],
        default="local",
        help="local: a process pool on this machine (default); dask: dask.distributed "
        "(--scheduler, else a LocalCluster)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://host:8786 (with --executor dask; the "
        "workers need drmpc_verify installed)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes (default: the usable cores; not with --scheduler)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        help="results folder (default: ./campaign-<name>); an existing one of the same "
        "campaign is resumed",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="use an output folder that holds a different campaign (its records and "
        "outputs are replaced)",
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="also re-run the tasks recorded as failed (raised)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="validate and list the tasks (id and parameters) without running them",
    )
    p.add_argument(
        "--check", action="store_true", help="exit 1 when a run raised or failed a monitor"
    )


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify campaign``; returns the exit status (see the module docstring)."""
    from drmpc_verify.campaign.engine import load_campaign_file, run_campaign
    from drmpc_verify.errors import ScenarioError
    from drmpc_verify.io import check_output_dir
    from drmpc_verify.jsonio import dumps

    parallel = executor_options(args)
    from drmpc_verify._extras import check, check_sim

    check("drmpc-verify campaign", "pyarrow")
    check_sim("drmpc-verify campaign")
    if args.executor == "dask":
        check("drmpc-verify campaign --executor dask", "distributed")
    if args.workers is not None:
        if args.workers < 1:
            raise ScenarioError("--workers", args.workers, "a positive integer")
        if args.scheduler:
            raise ScenarioError(
                "--workers",
                args.workers,
                "absent with --scheduler (the scheduler's workers are used)",
            )
    campaign = load_campaign_file(args.file)  # every bad value is reported here, nothing written
    tasks = campaign.tasks()
    out = check_output_dir(
        args.output if args.output is not None else f"campaign-{campaign.name}", "--output"
    )
    if args.dry_run:
        for t in tasks:
            sys.stdout.write(f"{t.task_id}  {dumps(dict(t.params))}\n")
        note(args, f"campaign {campaign.name}: {len(tasks)} tasks (dry run, nothing written)")
        return 0

    # `kill PID` stops the campaign as Ctrl-C does: workers are stopped, records kept.
    def _term(signum: int, frame: Any) -> None:  # noqa: ARG001
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, _term)
    try:
        run_ = run_campaign(
            campaign,
            out,
            **parallel,
            retry_failed=args.retry_failed,
            progress=not args.quiet,
            force=args.force,
        )
    except KeyboardInterrupt:
        print(
            f"error: interrupted; the finished runs are in {out}/tasks; run the same command "
            "again to resume",
            file=sys.stderr,
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, old)
    s = run_.results.summary()
    note(
        args,
        f"campaign {campaign.name}: {run_.total} runs ({run_.reused} from before, {run_.ran} "
        f"run now in {run_.wall_s:.1f} s); {s['failed']} raised, "
        f"{s['verdicts']['fails']} fail a monitor; results in {out}/ "
        "(summary.md, results.parquet)",
    )
    if args.check:
        return 1 if (s["failed"] or s["verdicts"]["fails"]) else 0
    return 0


COMMAND = Command(
    name="campaign",
    help="run a campaign of closed-loop runs over grids / random draws",
    description="Expand a campaign file (a base scenario and the axes to vary: grids and "
    "seeded random draws over disturbances, initial poses, varrho/eps, readings, "
    "controllers) into closed-loop runs and execute them in parallel. Each run's "
    "record (summary, every monitor's verdict and worst margin, parameters, seed) "
    "is written to DIR/tasks/<id>.json as it finishes; running the same campaign "
    "on the same DIR again runs only the missing tasks. Outputs: "
    "results.parquet (+ results.csv when small), summary.json, summary.md, "
    "failures/<id>.toml (runs failing a monitor, replayable with `drmpc-verify "
    "simulate --scenario`). File format: see drmpc_verify.campaign and "
    "examples/campaign-*.toml. Exit status: 0 done; 1 with --check when a run "
    "raised or failed a monitor; 2 bad input (nothing written); 130 interrupted.",
    options=_options,
    run=run,
    quiet="no progress on stderr",
)
