"""``drmpc-verify certify``: every offline condition of the paper, as a certificate.

Exit status: 0 certificate produced; 1 with ``--check`` when a condition fails or is
inconclusive; 2 on bad input, output paths included (checked before any work; nothing
written), so that a script can tell a refused input from a failing condition.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from drmpc_verify.cli._common import (
    Command,
    add_reading_flags,
    add_scenario_source,
    has_source,
    load_source,
    note,
    reading_from_args,
    write_or_print,
)

__all__ = ["COMMAND", "run"]


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``certify``, in ``--help`` order."""
    add_scenario_source(p)
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 unless every condition holds (for scripts and CI gates)",
    )
    add_reading_flags(p)
    p.add_argument("--varrho", type=float, metavar="X", help="override design.varrho")
    p.add_argument("--eps", type=float, metavar="X", help="override design.eps")
    p.add_argument(
        "--format",
        choices=["json", "markdown"],
        help="output format (default: markdown on a terminal without -o; json "
        "otherwise, or markdown when -o ends in .md)",
    )
    p.add_argument("-o", "--output", metavar="FILE", help="write the certificate here (atomically)")


def _table(certs: dict[str, Any]) -> str:
    out = [
        f"{'preset':<12} {'reading':<17} {'verdict':<13} {'holds':>5} {'fails':>5} "
        f"{'incon':>5}  varrho        not holding"
    ]
    for name, c in certs.items():
        d = c.to_dict()
        rd = f"{d['reading']['tightening']}/{d['reading']['lambda_r']}"
        cnt = d["counts"]
        bad = [x["id"] for x in d["conditions"] if x["verdict"] != "holds"]
        out.append(
            f"{name:<12} {rd:<17} {d['verdict']:<13} {cnt['holds']:>5} {cnt['fails']:>5} "
            f"{cnt['inconclusive']:>5}  {d['witness_varrho']:<12.6g}  {', '.join(bad) or '-'}"
        )
    out.append(
        "(details: drmpc-verify certify --preset NAME; the readings: "
        "--reading-tightening, --reading-lambda-r)"
    )
    return "\n".join(out) + "\n"


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify certify``; returns the exit status (see the module docstring)."""
    from drmpc_verify.certify.certificate import certify
    from drmpc_verify.io import check_output_file
    from drmpc_verify.jsonio import dumps
    from drmpc_verify.scenario import preset, preset_names

    out = check_output_file(args.output, "--output", stdout_ok=True)
    if not has_source(args):
        certs = {}
        for name in preset_names():
            sc = preset(name)
            certs[name] = certify(
                sc, reading=reading_from_args(args, sc), varrho=args.varrho, eps=args.eps
            )
        if args.format == "json":
            text = dumps({k: v.to_dict() for k, v in certs.items()}, indent=2) + "\n"
        elif args.format == "markdown":
            text = "\n".join(c.to_markdown() for c in certs.values())
        else:
            text = _table(certs)
        write_or_print(out, text)
        if args.check:
            return 0 if all(c.verdict == "holds" for c in certs.values()) else 1
        return 0

    sc = load_source(args)
    cert = certify(sc, reading=reading_from_args(args, sc), varrho=args.varrho, eps=args.eps)
    fmt = args.format
    if fmt is None:
        if out is not None:
            fmt = "markdown" if Path(out).suffix.lower() in (".md", ".markdown") else "json"
        else:
            fmt = "markdown" if sys.stdout.isatty() else "json"
    text = cert.to_json() if fmt == "json" else cert.to_markdown()
    write_or_print(out, text)
    if out is not None:
        note(args, f"certificate ({fmt}) written to {args.output}: verdict {cert.verdict}")
    if args.check:
        return 0 if cert.verdict == "holds" else 1
    return 0


COMMAND = Command(
    name="certify",
    help="certify a design against every offline condition of the paper",
    description="Compute every offline condition of the paper (Lemma 1, observers, transient "
    "bound, Assumptions 1-2, Lemmas 3-4, Theorem 1, Remark 2, the consistency of "
    "the equations) with guaranteed bounds, and emit a certificate. Without "
    "--preset/--scenario, certifies both presets and prints a short table. "
    "Exit status: 0 certificate produced; 1 with --check when any condition "
    "fails or is inconclusive; 2 on bad input (nothing written).",
    options=_options,
    run=run,
)
