"""What every command shares: its spec, the scenario source, the reading flags, ``-q``, output.

Each command module ``drmpc_verify.cli.<name>`` declares one :class:`Command` (its
``--help`` texts, the function adding its options, the function running it);
:func:`drmpc_verify.cli.main.build_parser` adds them in order.  The reading flags are built
from one table, :data:`READING_FLAGS`: adding a reading of the paper's ambiguous passages to
every command that takes readings is one line there (and the field in
:class:`drmpc_verify.scenario.Reading`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drmpc_verify.errors import ScenarioError
from drmpc_verify.scenario import COMPENSATIONS, LAMBDA_R_READINGS, TIGHTENINGS

__all__ = [
    "Command",
    "READING_FLAGS",
    "add_scenario_source",
    "add_reading_flags",
    "add_quiet",
    "load_source",
    "has_source",
    "reading_from_args",
    "with_reading",
    "executor_options",
    "note",
    "emit",
    "write_or_print",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class Command:
    """One ``drmpc-verify`` subcommand.

    Attributes
    ----------
    name : str
        The subcommand (``certify``, ``simulate``, ...).
    help : str
        Its line in ``drmpc-verify --help``.
    description : str
        The paragraph of ``drmpc-verify NAME --help`` (argparse folds the white space).
    options : callable
        ``options(parser)`` adds the command's own options, in ``--help`` order.
    run : callable
        ``run(args) -> int``: runs the command on the parsed arguments, returns the exit status.
    quiet : str
        The help of ``-q/--quiet``, which every command takes, listed last.
    """

    name: str
    help: str
    description: str
    options: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]
    quiet: str = "no progress or notes on stderr"

    def add_parser(self, sub: Any) -> argparse.ArgumentParser:
        """Add this command to an argparse ``subparsers`` object; returns its parser."""
        p = sub.add_parser(self.name, help=self.help, description=self.description)
        self.options(p)
        add_quiet(p, self.quiet)
        p.set_defaults(func=self.run)
        return p


#: ``(Reading field, flag, choices, help)``, one line per reading.
READING_FLAGS: tuple[tuple[str, str, Sequence[str], str], ...] = (
    (
        "tightening",
        "--reading-tightening",
        TIGHTENINGS,
        "ambiguity B, the tightened input set (26): 'shift' as printed (U minus a point), "
        "'symmetric' ((|v|+varrho)/a + |w|/b <= 1); default: the scenario's [reading], else "
        "shift",
    ),
    (
        "lambda_r",
        "--reading-lambda-r",
        LAMBDA_R_READINGS,
        "ambiguity C, lambda_r inside r: 'literal' (a as printed) or 'tightened' "
        "(a - varrho); default: the scenario's [reading], else literal",
    ),
    (
        "compensation",
        "--reading-compensation",
        COMPENSATIONS,
        "ambiguity D, the compensation (30) inside a sample: 'held' (Algorithm 1 step 4: "
        "dhat_v(t_k) held; the certificate adds the repaired conditions), 'continuous' "
        "(dhat_v(t) applied continuously, as the proofs assume) or 'predictive' (DOB (19): "
        "C e^{W(t-t_k)} dhat(t_k)); default: the scenario's [reading], else held",
    ),
)


def add_scenario_source(
    p: argparse.ArgumentParser, *, required: bool = False, preset_help: str | None = None
) -> None:
    """``--preset NAME | --scenario FILE`` (``-`` reads the scenario from standard input)."""
    g = p.add_mutually_exclusive_group(required=required)
    g.add_argument(
        "--preset",
        metavar="NAME",
        help=preset_help or "built-in preset: paper-dob14 or paper-dob19",
    )
    g.add_argument(
        "--scenario",
        metavar="FILE",
        help="scenario TOML file (see `drmpc-verify scenario`; '-' reads standard input)",
    )


def add_reading_flags(
    p: argparse.ArgumentParser, aliases: dict[str, Sequence[str]] | None = None
) -> None:
    """One ``--reading-*`` flag per entry of :data:`READING_FLAGS`.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    aliases : dict, optional
        Older spellings a command keeps, by reading field (``{"tightening": ["--tightening"]}``).
    """
    for field, flag, choices, help_ in READING_FLAGS:
        names = [flag, *(aliases or {}).get(field, ())]
        p.add_argument(*names, choices=list(choices), dest=f"reading_{field}", help=help_)


def add_quiet(p: argparse.ArgumentParser, help_: str = "no progress or notes on stderr") -> None:
    """``-q/--quiet`` with the help ``help_``."""
    p.add_argument("-q", "--quiet", action="store_true", help=help_)


def has_source(args: argparse.Namespace) -> bool:
    """Whether ``--preset`` or ``--scenario`` was given (an empty value counts: it is refused)."""
    return getattr(args, "preset", None) is not None or getattr(args, "scenario", None) is not None


def load_source(args: argparse.Namespace, default: str | None = None) -> Any:
    """The scenario of ``--preset``/``--scenario`` (or the ``default`` preset).

    Raises
    ------
    DrmpcError
        Unknown preset; a scenario file that cannot be read, decoded, parsed or validated.
    """
    from drmpc_verify.scenario import load_scenario, preset

    if getattr(args, "scenario", None) is not None:
        return load_scenario(args.scenario)
    name = getattr(args, "preset", None)
    name = default if name is None else name
    if name is None:
        raise ScenarioError("--preset/--scenario", None, "one of them")
    return preset(name)


def reading_from_args(args: argparse.Namespace, sc: Any) -> Any:
    """The :class:`~drmpc_verify.scenario.Reading` in force: the flags, else the scenario's.

    Raises
    ------
    ScenarioError
        If the compensation is not supported by the scenario's observer.
    """
    from drmpc_verify.scenario import Reading, check_compensation

    rd = Reading(
        **{
            field: getattr(args, f"reading_{field}", None) or getattr(sc.reading, field)
            for field, *_ in READING_FLAGS
        }
    )
    check_compensation(rd.compensation, sc.observer.kind)
    return rd


def with_reading(args: argparse.Namespace, sc: Any) -> Any:
    """``sc`` with the reading flags applied (unchanged when none is given)."""
    rd = reading_from_args(args, sc)
    return sc.with_reading(**{field: getattr(rd, field) for field, *_ in READING_FLAGS})


def executor_options(args: argparse.Namespace) -> dict[str, Any]:
    """``executor``, ``workers``, ``scheduler`` of the commands that run in parallel
    (``campaign``, ``margins``), as keyword arguments of their search.

    Raises
    ------
    ScenarioError
        ``--scheduler`` without ``--executor dask``.
    """
    if args.scheduler and args.executor != "dask":
        raise ScenarioError("--scheduler", args.scheduler, "only with --executor dask")
    return {"executor": args.executor, "workers": args.workers, "scheduler": args.scheduler}


def note(args: argparse.Namespace, message: str) -> None:
    """An informational line on stderr (suppressed by ``-q``)."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr)


def emit(text: str, files: Sequence[tuple[Path, bytes | str]] = ()) -> None:
    """Write ``files`` atomically together (:func:`drmpc_verify.io.write_files`), then
    ``text`` on standard output."""
    if files:
        from drmpc_verify.io import write_files

        write_files(files)
    if text:
        sys.stdout.write(text)


def write_or_print(out: Path | None, text: str) -> None:
    """``text`` written atomically to ``out``, or on standard output when ``out`` is ``None``
    (no ``-o``, or ``-o -``)."""
    emit("" if out else text, [(out, text)] if out else [])
