"""``drmpc-verify falsify``: search for a counterexample to one named claim.

Exit status: 0 when no counterexample was found (or with ``--list``), 1 when one was found
(written to ``-o DIR`` as ``<property>.toml`` + ``<property>.json``), 2 on bad input (a
one-line ``error:``, nothing written; the output folder is checked before the search, and a
``--duration`` must be a multiple of every ``delta`` the search simulates with, as for
``simulate``).  Progress goes to stderr when it is a terminal.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from drmpc_verify.cli._common import Command, add_scenario_source, has_source, load_source, note

__all__ = ["COMMAND", "run"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``falsify``, in ``--help`` order."""
    p.add_argument("--property", metavar="NAME", help="the claim to falsify (see --list)")
    p.add_argument("--list", action="store_true", help="list the claims and exit")
    add_scenario_source(p)
    p.add_argument(
        "--budget",
        type=int,
        default=20,
        metavar="N",
        help="examples to generate (Hypothesis max_examples; default 20)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="search seed (default 0)")
    p.add_argument(
        "--duration",
        type=float,
        metavar="SEC",
        help="simulated seconds per example, a multiple of delta (default: the claim's own)",
    )
    p.add_argument(
        "--shrink-budget",
        type=int,
        metavar="N",
        help="most evaluations spent shrinking (default 4 * budget + 20)",
    )
    p.add_argument(
        "--replay",
        action="store_true",
        help="evaluate the claim on the given --scenario/--preset only (no search)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        default="counterexamples",
        help="folder for the counterexample files (default ./counterexamples)",
    )
    p.add_argument("--json", action="store_true", help="print the JSON report on stdout")


def _list() -> int:
    from drmpc_verify.falsify.search import CLAIMS

    w = max(len(n) for n in CLAIMS)
    for c in CLAIMS.values():
        print(f"{c.name:<{w}}  {c.kind:<8}  {c.reference}: {c.statement}")
    return 0


def _replay(args: argparse.Namespace, claim: Any, base: Any, label: str | None) -> int:
    from drmpc_verify.falsify.search import evaluate_claim
    from drmpc_verify.jsonio import dumps

    out = evaluate_claim(claim.name, base)
    d = {
        "property": claim.name,
        "found": out.failed,
        "examples_tried": 1,
        "counterexample": base.to_dict() if out.failed else None,
        "margin": out.to_dict()["margin"],
        "monitor": out.monitor,
        "first_failure_time": out.to_dict()["first_failure_time"],
        "replay": label,
    }
    print(dumps(d, indent=2))
    return 1 if out.failed else 0


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify falsify``; returns the exit status (see the module docstring)."""
    from drmpc_verify.errors import OptionError, ScenarioError
    from drmpc_verify.falsify.search import (
        claim_names,
        falsify,
        get_claim,
        search_deltas,
        write_counterexample,
    )
    from drmpc_verify.io import check_output_dir
    from drmpc_verify.jsonio import dumps
    from drmpc_verify.progress import Progress
    from drmpc_verify.validation import check_duration_all

    if args.list:
        return _list()
    if not args.property:
        raise OptionError("--property", None, claim_names())
    claim = get_claim(args.property)
    if claim.kind != "analytic":  # the analytic claims need no closed loop
        from drmpc_verify._extras import check_sim

        check_sim(f"drmpc-verify falsify --property {claim.name}")
    if args.budget < 1:
        raise OptionError("--budget", args.budget, "an integer >= 1")
    if args.shrink_budget is not None and args.shrink_budget < 0:
        raise OptionError("--shrink-budget", args.shrink_budget, "an integer >= 0")
    base = label = None
    if has_source(args):
        base = load_source(args)
        label = args.preset if args.preset is not None else args.scenario
    if args.duration is not None:
        check_duration_all(args.duration, search_deltas(claim, base), name="--duration")
    if args.replay:
        if base is None:
            raise ScenarioError("--replay", None, "a --scenario or --preset to evaluate")
        return _replay(args, claim, base, label)
    outdir = check_output_dir(args.output, "--output")

    bar = Progress(claim.name, enabled=not args.quiet)

    def progress(info: dict) -> None:
        bm = info["best_margin"]
        bms = "n/a" if bm == float("inf") else f"{bm:.3g}"
        found = ", counterexample found (shrinking)" if info["found"] else ""
        bar.update(message=f"{info['tried']} examples, best margin {bms}{found}")

    res = falsify(
        claim.name,
        base=base,
        budget=args.budget,
        seed=args.seed,
        duration=args.duration,
        progress=progress,
        shrink_budget=args.shrink_budget,
        base_label=label,
    )
    bar.close()
    if res.found:
        toml_p, json_p = write_counterexample(res, outdir)
        note(
            args,
            f"counterexample to '{claim.name}' after {res.examples_tried} examples: margin "
            f"{res.margin:.6g} ({res.outcome.monitor if res.outcome else ''}); written to "
            f"{toml_p} and {json_p}",
        )
    else:
        note(
            args,
            f"no counterexample to '{claim.name}' in {res.examples_tried} examples "
            f"(seed {args.seed}){'; ' + res.note if res.note else ''}",
        )
    if args.json:
        sys.stdout.write(dumps(res.to_dict(), indent=2) + "\n")
    return 1 if res.found else 0


COMMAND = Command(
    name="falsify",
    help="search for a counterexample to a claim of the paper (Hypothesis)",
    description="Run a Hypothesis search (generation guided towards small margins, then "
    "shrinking to a minimal scenario) for a counterexample to one named claim: "
    "the theorems' conclusions, the steps of their proofs, and beliefs stronger "
    "than the theorems (list them with --list). Without --preset/--scenario the "
    "search runs over designs the certificate certifies, with feasible initial "
    "states; with one, around that scenario (its design kept; initial state and "
    "disturbance varied). A counterexample is written as a scenario TOML "
    "(replay: drmpc-verify simulate --scenario FILE, or falsify --replay) and a "
    "JSON report. Exit status: 0 none found; 1 found; 2 bad input.",
    options=_options,
    run=run,
)
