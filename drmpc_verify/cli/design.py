"""``drmpc-verify design``: choose gains, varrho and eps with the largest certified margin.

Exit status: 0 when a design certifies (``-o`` then holds a scenario TOML that
``drmpc-verify certify --check --scenario FILE`` accepts); 1 when no design certifies (the
explanation is printed, nothing is written); 2 on bad input (one-line ``error:``, nothing
written; ``-o`` is checked before the search).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from drmpc_verify.cli._common import (
    Command,
    add_reading_flags,
    add_scenario_source,
    load_source,
    note,
    reading_from_args,
)

__all__ = ["COMMAND", "run"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``design``, in ``--help`` order."""
    add_scenario_source(p)
    p.add_argument(
        "--objective",
        choices=["max-margin", "max-eta"],
        default="max-margin",
        help="max-margin (default): largest smallest normalized margin; max-eta: the "
        "largest eta for which a certified design exists",
    )
    p.add_argument(
        "--observer",
        choices=["place", "lmi", "both"],
        default="both",
        dest="observer_method",
        help="DOB (19) gain search: pole patterns x speeds ('place'), the LMI "
        "alpha-sweep ('lmi', imports cvxpy), or both (default)",
    )
    add_reading_flags(p)
    p.add_argument(
        "--fix",
        action="append",
        default=None,
        metavar="NAME",
        help="keep a decision variable at the scenario's value (repeatable): k1, k2, "
        "terminal, weights, observer, varrho, eps; default: weights",
    )
    p.add_argument(
        "--free-weights",
        action="store_true",
        help="let the design choose P and Q too (within /10 .. x10 of the scenario's)",
    )
    p.add_argument(
        "--min-decay",
        type=float,
        metavar="RATE",
        help="DOB (19): required decay rate -max Re eig(W - LC) [1/s]",
    )
    p.add_argument(
        "--format",
        choices=["json", "markdown"],
        help="report format on stdout (default: markdown on a terminal, else json)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="DESIGN.toml",
        help="write the certified design as a scenario TOML (atomically; only when "
        "the design certifies; '-' writes it on stdout after the report)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify design``; returns the exit status (see the module docstring)."""
    from drmpc_verify.design.search import design
    from drmpc_verify.io import STDIO, check_output_file, write_files
    from drmpc_verify.jsonio import dumps
    from drmpc_verify.progress import Progress
    from drmpc_verify.validation import check_number

    out = check_output_file(args.output, "--output", stdout_ok=True)
    if args.min_decay is not None:
        check_number("--min-decay", args.min_decay, nonneg=True)
    sc = load_source(args, default="paper-dob19")
    rd = reading_from_args(args, sc)
    fixed = list(args.fix) if args.fix else ["weights"]
    if args.free_weights:
        fixed = [f for f in fixed if f != "weights"]
    bar = Progress("design", enabled=not args.quiet)
    res = design(
        sc,
        objective=args.objective,
        observer_method=args.observer_method,
        fixed=fixed,
        reading=rd,
        min_decay=args.min_decay,
        progress=(lambda msg: bar.update(message=msg)) if bar.active else None,
    )
    bar.clear()
    fmt = args.format or ("markdown" if sys.stdout.isatty() else "json")
    if fmt == "json":
        text = dumps(res.to_dict(include_certificate=False), indent=2) + "\n"
    else:
        text = res.to_markdown()
    if res.success and out is not None:
        write_files([(out, res.scenario.to_toml())])
    sys.stdout.write(text)
    if res.success and args.output:
        if args.output == STDIO:
            sys.stdout.write(res.scenario.to_toml())
        else:
            note(
                args,
                f"design written to {args.output}: certificate verdict {res.certificate_verdict}",
            )
    elif not res.success:
        line = _no_design_line(res)
        if args.output:
            line += f"; nothing written to {args.output}"
        print(line, file=sys.stderr)
    return 0 if res.success else 1


COMMAND = Command(
    name="design",
    help="choose gains, varrho and eps that satisfy every certificate condition",
    description="Choose the terminal gains k1, k2 (Lemma 1), the observer gain (L1 of DOB "
    "(14), or L of DOB (19) by pole placement and/or an LMI, with the certified "
    "transient peak in the objective), varrho and eps, with the largest smallest "
    "normalized margin of the certificate (max-margin, ties broken "
    "lexicographically) or the largest disturbance bound eta (max-eta). The "
    "design is re-certified by the certificate code. When no design certifies, "
    "prints a computed explanation. Without --preset/--scenario: paper-dob19. "
    "Exit status: 0 a certified design; 1 none exists (nothing written); 2 bad "
    "input (nothing written).",
    options=_options,
    run=run,
)


def _no_design_line(res: Any) -> str:
    """One line for stderr (whatever the output format): why no design certifies, and the
    value to change (the verified repair, else the feasible range of the critical parameter)."""
    inf = res.infeasibility
    if inf is None:
        return f"no certified design (certificate verdict {res.certificate_verdict})"
    why = []
    for f in inf.fixed_failures:
        why.append(f"{f['id']} fails whatever the design ({f.get('needs') or f['verdict']})")
    for c in inf.conflicts[:2]:
        why.append(
            f"{' + '.join(c['conditions'])} cannot hold together "
            f"(best smallest margin {c['best_min_margin']:.3g})"
        )
    if not why and inf.mismatch:
        why.append("the certificate disagrees with the search on " + ", ".join(inf.mismatch))
    fix = ""
    if inf.repair:
        ch = ", ".join(f"{k} = {v}" for k, v in inf.repair["changes"].items())
        fix = (
            f"; with {ch} the design re-certifies (verdict "
            f"{inf.repair.get('certificate_verdict')}; `drmpc-verify scenario --set` writes it)"
        )
    else:
        texts = [c["text"] for c in inf.critical.values() if c.get("feasible")]
        if texts:
            fix = "; " + "; ".join(texts)
    rd = f"{inf.reading.tightening}/{inf.reading.lambda_r}"
    return (
        f"no certified design under reading {rd}: "
        + ("; ".join(why) or "no decision variables satisfy every condition")
        + fix
    )
