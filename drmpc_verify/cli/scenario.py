"""``drmpc-verify scenario``: write a preset as an editable scenario TOML file.

Exit status: 0 written; 2 on bad input (unknown preset, unusable output path; nothing
written).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from drmpc_verify.cli._common import Command, write_or_print

__all__ = ["COMMAND", "run", "parse_changes"]


def parse_changes(items: Sequence[str]) -> dict[str, object]:
    """``["a.b=1.5", ...]`` -> ``{"a.b": 1.5}`` (values as TOML; bare words as strings)."""
    import tomllib

    from drmpc_verify.errors import ScenarioError

    out: dict[str, object] = {}
    for item in items:
        field, sep, raw = item.partition("=")
        field = field.strip()
        if not sep or not field or not raw.strip():
            raise ScenarioError("--set", item, "FIELD=VALUE, e.g. disturbance.eta=0.0045")
        try:
            out[field] = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[field] = raw.strip()
        except RecursionError:
            raise ScenarioError("--set", item, "a VALUE nested less deeply") from None
    return out


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``scenario``, in ``--help`` order."""
    p.add_argument("--preset", metavar="NAME", required=True, help="paper-dob14 or paper-dob19")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        dest="changes",
        help="change a field before writing (repeatable), e.g. --set disturbance.eta=0.0045; "
        "VALUE is read as a TOML value (number, string, array); the result is re-validated",
    )
    p.add_argument("-o", "--output", metavar="FILE", help="write here (default: stdout)")


def run(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify scenario``; returns the exit status."""
    from drmpc_verify.io import check_output_file
    from drmpc_verify.scenario import preset

    out = check_output_file(args.output, "--output", stdout_ok=True)
    sc = preset(args.preset)
    if args.changes:
        sc = sc.replace(parse_changes(args.changes))
    text = sc.to_toml()
    write_or_print(out, text)
    return 0


COMMAND = Command(
    name="scenario",
    help="write a preset as the TOML that --scenario reads",
    description="Write a built-in preset as an editable scenario TOML file.",
    options=_options,
    run=run,
)
