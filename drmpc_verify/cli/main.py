"""Command line: ``drmpc-verify {certify, scenario, simulate, falsify, monitor, design, report,
campaign, margins}``, one module per command in :mod:`drmpc_verify.cli`.

Exit status: 0 when the job was done; 2 on bad input or a missing optional dependency (a
one-line ``error:`` message on stderr, and no output file created or overwritten), usage
errors included; 1 a verdict the command reports as failure (``certify --check``,
``falsify``, ``design``, ``report``);
130 when interrupted; 3 for an internal error (a bug: one line, and the traceback with
``DRMPC_VERIFY_TRACEBACK=1``).  Heavy modules are imported inside the commands that need
them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from drmpc_verify.cli._common import (
    add_reading_flags,
    add_scenario_source,
    load_source,
    reading_from_args,
)
from drmpc_verify.errors import DrmpcError

__all__ = [
    "main",
    "build_parser",
    "COMMANDS",
    "add_scenario_source",
    "add_reading_args",
    "load_source",
    "reading_from_args",
]

#: The reading flags of every command that takes readings (:data:`READING_FLAGS
#: <drmpc_verify.cli._common.READING_FLAGS>`); the name other modules used.
add_reading_args = add_reading_flags

#: The commands, in ``--help`` order: each module ``drmpc_verify.cli.<name>`` declares its
#: :class:`~drmpc_verify.cli._common.Command` as ``COMMAND``.
COMMANDS = (
    "certify",
    "scenario",
    "simulate",
    "falsify",
    "monitor",
    "design",
    "report",
    "campaign",
    "margins",
)

#: Exit status of an internal error (a bug, not bad input).
EXIT_INTERNAL = 3
TRACEBACK_ENV = "DRMPC_VERIFY_TRACEBACK"


class UsageError(DrmpcError, ValueError):
    """A command line argparse refused (unknown option, bad choice, missing argument)."""


class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors raised as one-line :class:`UsageError` (not usage + exit)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def build_parser() -> argparse.ArgumentParser:
    """The ``drmpc-verify`` argument parser with every subcommand (the CLI reference of the
    documentation is generated from it)."""
    from drmpc_verify import __version__

    p = _Parser(
        prog="drmpc-verify",
        description="Verify disturbance-rejection MPC (DRMPC) designs for wheeled robots: "
        "certificates, closed-loop simulation with online monitors, property-based "
        "falsification, gain design and reports.",
    )
    p.add_argument("--version", action="version", version=f"drmpc-verify {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"drmpc_verify.cli.{name}").COMMAND.add_parser(sub)
    return p


def error_line(exc: BaseException) -> str:
    """The one ``error:`` line of an exception (newlines inside it folded)."""
    text = " ".join(str(exc).split("\n")).strip() or type(exc).__name__
    return f"error: {text}"


def report_error(exc: BaseException) -> int:
    """Print the one-line message of a refused input and return exit status 2."""
    print(error_line(exc), file=sys.stderr)
    return 2


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """Warnings as one stderr line (``warning: ...``), not Python's two-line format."""
    text = str(message)
    print(text if text.startswith("warning:") else f"warning: {text}", file=sys.stderr)


def _missing_extra(exc: BaseException, args: argparse.Namespace) -> DrmpcError | None:
    """The one-line install instruction for a ``ModuleNotFoundError`` of a module an extra
    brings (:data:`drmpc_verify._extras.EXTRAS`), else ``None``."""
    from drmpc_verify._extras import EXTRAS
    from drmpc_verify.errors import MissingExtraError

    top = (getattr(exc, "name", None) or "").split(".")[0]
    if not isinstance(exc, ModuleNotFoundError) or top not in EXTRAS:
        return None
    return MissingExtraError(f"drmpc-verify {args.command}", top, EXTRAS[top])


def _run(args: argparse.Namespace) -> int:
    import warnings

    warnings.showwarning = _show_warning
    try:
        return int(args.func(args))
    except DrmpcError as exc:
        return report_error(exc)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except (MemoryError, OverflowError, RecursionError) as exc:
        # an input too large for this machine that no check refused before: still bad input
        print(
            f"error: the input is too large to process ({type(exc).__name__}: "
            f"{error_line(exc)[7:]})",
            file=sys.stderr,
        )
        return 2
    except BrokenPipeError:
        # stdout closed early (`| head`): not an error of ours; silence the flush at exit
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), sys.stdout.fileno())
        return 1
    except Exception as exc:  # noqa: BLE001 - a bug: one line, traceback on request
        missing = _missing_extra(exc, args)
        if missing is not None:  # an extra's module imported where no check asked first
            return report_error(missing)
        if os.environ.get(TRACEBACK_ENV):
            raise
        print(
            f"error: internal error, please report it: {type(exc).__name__}: "
            f"{error_line(exc)[7:]} (set {TRACEBACK_ENV}=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``drmpc-verify`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        return report_error(exc)
    except SystemExit as exc:  # --help, --version
        code: Any = exc.code
        return code if isinstance(code, int) else 0
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    return _run(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
