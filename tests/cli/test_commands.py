"""The command registry of the CLI: one Command per module, in ``--help`` order, each adding
``-q`` last and running its own function; the helpers the commands share."""

from __future__ import annotations

import argparse
import importlib

import pytest

from drmpc_verify.cli._common import Command, executor_options, write_or_print
from drmpc_verify.cli.main import COMMANDS, build_parser
from drmpc_verify.errors import ScenarioError


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(action.choices)


def test_every_command_module_declares_its_command_in_help_order():
    subs = _subparsers(build_parser())
    assert list(subs) == list(COMMANDS)
    for name, sub in subs.items():
        cmd = importlib.import_module(f"drmpc_verify.cli.{name}").COMMAND
        assert isinstance(cmd, Command) and cmd.name == name
        assert sub.description == cmd.description
        assert sub.get_default("func") is cmd.run
        last = sub._actions[-1]
        assert last.option_strings == ["-q", "--quiet"] and last.help == cmd.quiet


def test_a_command_adds_its_options_between_help_and_quiet():
    seen = []

    def options(p):
        seen.append(p)
        p.add_argument("--x", type=int, default=1)

    cmd = Command(name="probe", help="h", description="d", options=options, run=lambda a: 7)
    top = argparse.ArgumentParser(prog="t")
    p = cmd.add_parser(top.add_subparsers(dest="command"))
    assert seen == [p]
    args = top.parse_args(["probe", "--x", "3", "-q"])
    assert (args.x, args.quiet, args.func(args)) == (3, True, 7)
    assert [a.dest for a in p._actions] == ["help", "x", "quiet"]


def test_executor_options_refuse_a_scheduler_without_dask():
    ns = argparse.Namespace(executor="local", workers=2, scheduler="tcp://h:1")
    with pytest.raises(ScenarioError, match="--scheduler"):
        executor_options(ns)
    ns.executor = "dask"
    assert executor_options(ns) == {"executor": "dask", "workers": 2, "scheduler": "tcp://h:1"}
    ns.scheduler = None
    ns.executor = "local"
    assert executor_options(ns)["scheduler"] is None


def test_write_or_print(tmp_path, capsys):
    write_or_print(None, "on stdout\n")
    assert capsys.readouterr().out == "on stdout\n"
    target = tmp_path / "sub" / "out.txt"
    write_or_print(target, "in a file\n")
    assert capsys.readouterr().out == ""
    assert target.read_text(encoding="utf-8") == "in a file\n"
