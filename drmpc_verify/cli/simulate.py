"""``drmpc-verify simulate``: run the closed loop of Algorithm 1 and summarise it.

Registered by :mod:`drmpc_verify.cli.main` through :data:`COMMAND`; :func:`run_simulate`
returns the exit status:

* 0: the run reached the requested duration (failed solves, if any, are in the
  summary: ``all_solves_succeeded``, ``failed_steps``);
* 1: the run stopped early (the OCP had no solution at ``t_0``, so there was no
  candidate (31) to fall back on); the summary and files are still written;
* 2: bad input (unknown controller or solver, a duration that is not a positive
  multiple of ``delta``, a broken scenario or disturbance, bad ``--varrho``/``--eps``,
  an unusable output path): one ``error:`` line on stderr, nothing written.

Every option and output path is checked before anything is simulated; the files
(``-o``, ``--plot``, the monitor report) are written together and atomically
(:func:`drmpc_verify.io.write_files`) after the run.  The JSON summary follows the
package's rule for non-finite numbers (:mod:`drmpc_verify.jsonio`), so a run that stops
at ``t_0`` still prints valid JSON.  CasADi is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from drmpc_verify.cli._common import Command, add_reading_flags, add_scenario_source
from drmpc_verify.errors import DrmpcError, ScenarioError

__all__ = ["COMMAND", "add_simulate_parser", "run_simulate"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``simulate``, in ``--help`` order."""
    add_scenario_source(
        p, preset_help="built-in preset: paper-dob14 or paper-dob19 (default: paper-dob14)"
    )
    p.add_argument(
        "--controller",
        default="drmpc",
        metavar="NAME",
        help="drmpc (Problem 1 + compensation (30), default), nominal (Problem 1, no "
        "compensation), robust (restricted constraints, in the spirit of [34]), "
        "minmax (scenario min-max, in the spirit of [35])",
    )
    p.add_argument(
        "--duration",
        metavar="S",
        help="simulated seconds, a multiple of delta (default: the scenario's simulation.duration)",
    )
    p.add_argument(
        "--solver",
        default="fast",
        metavar="NAME",
        help="fast (warm-started Newton, Riccati-factorised steps, IPOPT for cold solves and "
        "fallback; default), ipopt, fatrop, sqp, riccati (= fast), "
        "ssn (fast with sparse-QR steps, no Riccati)",
    )
    p.add_argument(
        "--varrho",
        metavar="X",
        help="design bound varrho on the DOB error (26) "
        "(default: the scenario's, else the certificate's witness)",
    )
    p.add_argument("--eps", metavar="X", help="terminal radius eps (28) (default: the scenario's)")
    add_reading_flags(p)
    p.add_argument("-o", "--output", metavar="FILE.npz", help="save the run (.npz + JSON metadata)")
    p.add_argument("--plot", metavar="FILE.png", help="save a figure of the run (PNG)")
    p.add_argument(
        "--format",
        default="text",
        metavar="{json,text}",
        help="summary on stdout as text (default) or JSON",
    )
    p.add_argument(
        "--settling-time",
        metavar="S",
        help="start of the 'after settling' window of the summary (default: a third "
        "of the duration)",
    )
    p.add_argument(
        "--monitor",
        action="store_true",
        help="also evaluate the online monitors (candidate (31), (34)-(36), (49), Remark 2, "
        "observer bounds); the summary then says which ever failed, first when and by how "
        "much, and with -o the report is written next to the run as FILE.npz.monitors.json",
    )


def _validate(args: argparse.Namespace) -> dict[str, Any]:
    """Everything that can be checked before simulating; raises DrmpcError."""
    from drmpc_verify.cli._common import load_source, with_reading
    from drmpc_verify.io import check_output_file
    from drmpc_verify.mpc.controllers import controller
    from drmpc_verify.mpc.solvers.registry import get_solver
    from drmpc_verify.paper.disturbances import check_disturbance
    from drmpc_verify.validation import check_choice, check_duration, parse_number

    sc = with_reading(args, load_source(args, default="paper-dob14"))
    controller(args.controller, option="--controller")  # the registries list the choices
    get_solver(args.solver, field="--solver")
    check_choice("--format", args.format, ["json", "text"])
    duration = parse_number("--duration", args.duration, positive=True)
    dur, _ = check_duration(
        sc.simulation.duration if duration is None else duration,
        sc.horizon.delta,
        name="--duration" if duration is not None else "simulation.duration",
    )
    from drmpc_verify.sim.closed_loop import steps_for

    steps_for(sc, dur)  # and the resource guards (drmpc_verify.limits), before any work
    varrho = parse_number("--varrho", args.varrho, nonneg=True)
    if varrho is not None and not varrho < sc.robot.a:
        raise ScenarioError("--varrho", varrho, f"< robot.a = {sc.robot.a!r}", "(26)")
    eps = parse_number("--eps", args.eps, positive=True)
    settle = parse_number("--settling-time", args.settling_time, nonneg=True)
    out = check_output_file(args.output, "--output", suffixes=(".npz",))
    png = check_output_file(args.plot, "--plot", suffixes=(".png",))
    if png is not None:
        from drmpc_verify._extras import check

        check("simulate --plot", "matplotlib")
    mon = None
    if out is not None and getattr(args, "monitor", False):
        from drmpc_verify.monitors.core import report_path_for

        mon = check_output_file(report_path_for(out), "--output (monitor report)")
    check_disturbance(sc.disturbance)
    return {
        "scenario": sc,
        "duration": dur,
        "varrho": varrho,
        "eps": eps,
        "settle": settle,
        "output": out,
        "plot": png,
        "monitor_report": mon,
    }


def run_simulate(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify simulate``; returns the exit status (see the module docstring)."""
    from drmpc_verify.cli.main import report_error
    from drmpc_verify.jsonio import dumps
    from drmpc_verify.progress import Progress

    try:
        v = _validate(args)
        from drmpc_verify._extras import check_sim

        check_sim("drmpc-verify simulate")
        from drmpc_verify.sim import simulate

        bar = Progress("simulate", enabled=not args.quiet)
        res = simulate(
            v["scenario"],
            controller=args.controller,
            duration=v["duration"],
            solver=args.solver,
            varrho=v["varrho"],
            eps=v["eps"],
            progress=bar,
        )
        bar.close()
        summ = res.summary(settling_time=v["settle"])
        mon = None
        if getattr(args, "monitor", False):
            from drmpc_verify.monitors.core import monitor

            mon = monitor(res, scenario=v["scenario"])
        # render everything, then write everything together
        files: list[tuple[Any, bytes | str]] = []
        if v["plot"] is not None:
            from drmpc_verify.sim.plot import render_png

            files.append((v["plot"], render_png(res)))
        if v["output"] is not None:
            files.append((v["output"], res.to_bytes()))
        if mon is not None and v["monitor_report"] is not None:
            files.append((v["monitor_report"], mon.to_json()))
        if files:
            from drmpc_verify.io import write_files

            write_files(files)
    except DrmpcError as exc:
        return report_error(exc)
    d = summ.to_dict()
    if mon is not None:
        d["monitors"] = mon.summary()
    if args.format == "json":
        sys.stdout.write(dumps(d, indent=1) + "\n")
    else:
        sys.stdout.write(summ.to_text() + "\n")
        if mon is not None:
            sys.stdout.write(mon.summary_text() + "\n")
    return 0 if res.metadata["termination"] == "completed" else 1


COMMAND = Command(
    name="simulate",
    help="run the closed loop (Algorithm 1) and summarise it",
    description="Simulate the closed loop of Algorithm 1 for a scenario: the true follower (3) "
    "with the scenario's disturbance, the DOB (14) or (19), and Problem 1 solved "
    "at every sampling instant (or a baseline controller). Prints a summary; "
    "optionally saves every recorded signal (-o FILE.npz) and a figure "
    "(--plot FILE.png). Exit status: 0 run completed; 1 run stopped early "
    "(Problem 1 infeasible at t0); 2 bad input (nothing written).",
    options=_options,
    run=run_simulate,
    quiet="no progress bar",
)

#: ``add_simulate_parser(subparsers)``: the former way to add ``simulate`` to a parser.
add_simulate_parser = COMMAND.add_parser
