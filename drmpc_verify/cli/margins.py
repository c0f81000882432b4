"""``drmpc-verify margins``: how large an implementation effect the guarantees survive.

Registered by :mod:`drmpc_verify.cli.main` through :data:`COMMAND`.  Exit status:
0 the search ran (whatever the bracket); 2 bad input (one ``error:`` line, nothing
written).  See :mod:`drmpc_verify.margins` for the search and the sizes.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from drmpc_verify.cli._common import (
    Command,
    add_reading_flags,
    add_scenario_source,
    executor_options,
    load_source,
    with_reading,
    write_or_print,
)
from drmpc_verify.errors import ScenarioError

__all__ = ["COMMAND", "run_margins"]

_EFFECTS = ("noise", "delay", "quantization", "dob-rate")


def _options(p: argparse.ArgumentParser) -> None:
    """The options of ``margins``, in ``--help`` order."""
    add_scenario_source(p, preset_help="built-in preset (default: paper-dob19)")
    p.add_argument("--effect", required=True, choices=_EFFECTS, help="the effect to size")
    p.add_argument("--seeds", type=int, default=4, metavar="K", help="runs per size (default 4)")
    p.add_argument(
        "--steps", type=int, default=8, metavar="N", help="search steps after the base run (8)"
    )
    p.add_argument("--proofs", action="store_true", help="also require proof/repaired monitors")
    p.add_argument(
        "--ignore",
        action="append",
        default=[],
        metavar="PREFIX",
        help="monitors whose name starts with PREFIX are not required (repeatable), e.g. "
        "observer. (the deterministic observer bounds break with any pose noise)",
    )
    p.add_argument(
        "--duration", type=float, metavar="S", help="simulated seconds per run (default 20)"
    )
    p.add_argument("--hi", type=float, metavar="X", help="first upper size tried")
    p.add_argument("--max", type=float, dest="max_size", metavar="X", help="largest size tried")
    p.add_argument("--executor", choices=("local", "dask", "inline"), default="local")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler (with --executor dask)")
    p.add_argument("--solver", default="fast", metavar="NAME", help="OCP solver (default fast)")
    add_reading_flags(
        p,
        aliases={
            "tightening": ["--tightening"],
            "lambda_r": ["--lambda-r"],
            "compensation": ["--compensation"],
        },
    )
    p.add_argument(
        "--failing",
        metavar="FILE",
        help="where to save the failing run's scenario (default: <scenario>-<effect>-failing.toml)",
    )
    p.add_argument(
        "--effect2", choices=_EFFECTS, help="second effect: evaluate a grid instead of bisecting"
    )
    p.add_argument("--grid", type=int, default=4, metavar="N", help="grid points per effect (4)")
    p.add_argument("--hi2", type=float, metavar="X", help="largest size of --effect2 on the grid")
    p.add_argument("--plot", metavar="FILE.png", help="the region figure (with --effect2)")
    p.add_argument("--format", choices=("json", "markdown"), default="markdown")
    p.add_argument("-o", "--output", metavar="FILE", help="write the report here (default stdout)")


def _positive(name: str, v: Any, *, integer: bool = False) -> None:
    if v is None:
        return
    ok = isinstance(v, int) if integer else isinstance(v, (int, float)) and math.isfinite(v)
    if not ok or v <= 0:
        raise ScenarioError(name, v, "an integer >= 1" if integer else "a finite number > 0")


def run_margins(args: argparse.Namespace) -> int:
    """Run ``drmpc-verify margins``; returns the exit status."""
    from drmpc_verify.progress import Progress

    sc, out, search = _validate(args)
    # a log of the search steps: one rewritten line on a terminal, every line otherwise
    bar = Progress("margins:", enabled=not args.quiet, plain_every=0, bar=False)
    search["progress"] = lambda msg: bar.update(message=msg)
    text = _region(args, sc, search) if args.effect2 else _bracket(args, sc, search)
    bar.close()
    write_or_print(out, text)
    return 0


def _validate(args: argparse.Namespace) -> tuple[Any, Path | None, dict[str, Any]]:
    """``(scenario, output path or None for stdout, the search options every effect takes)``,
    everything checked before anything runs; raises DrmpcError."""
    from drmpc_verify.io import check_output_file
    from drmpc_verify.sim import steps_for

    sc = with_reading(args, load_source(args, default="paper-dob19"))
    for name, v, integer in (
        ("--seeds", args.seeds, True),
        ("--steps", args.steps, True),
        ("--workers", args.workers, True),
        ("--grid", args.grid, True),
        ("--duration", args.duration, False),
        ("--hi", args.hi, False),
        ("--hi2", args.hi2, False),
        ("--max", args.max_size, False),
    ):
        _positive(name, v, integer=integer)
    if args.plot and not args.effect2:
        raise ScenarioError("--plot", args.plot, "only with --effect2 (the two-effect region)")
    check_output_file(args.plot, "--plot", suffixes=(".png",))
    out = check_output_file(args.output, "--output", stdout_ok=True)
    if not args.effect2:
        check_output_file(_failing_path(args, sc), "--failing", suffixes=(".toml",))
    search = executor_options(args)
    from drmpc_verify._extras import check_sim

    check_sim("drmpc-verify margins")
    duration = args.duration if args.duration is not None else 20.0
    steps_for(sc, duration)  # validated before anything runs
    search.update(
        seeds=args.seeds,
        proofs=args.proofs,
        duration=duration,
        solver=args.solver,
        ignore=args.ignore,
    )
    return sc, out, search


def _region(args: argparse.Namespace, sc: Any, search: dict[str, Any]) -> str:
    """``--effect2``: the grid of two effects (:func:`drmpc_verify.margins.sweep2`), the
    figure written to ``--plot``; returns the report."""
    import numpy as np

    from drmpc_verify import margins as M
    from drmpc_verify.jsonio import dumps

    def grid(effect: str, hi: float | None) -> list[float]:
        top = hi or (M._DEFAULT_HI[effect] or sc.horizon.delta) * 4
        return [float(x) for x in np.linspace(0.0, top, args.grid)]

    r2 = M.sweep2(
        sc,
        args.effect,
        args.effect2,
        grid(args.effect, args.hi),
        grid(args.effect2, args.hi2),
        **search,
    )
    if args.plot:
        r2.plot(args.plot)
    if args.format == "markdown":
        return _region_markdown(r2)
    d = r2.to_dict()
    d["plot"] = args.plot
    return dumps(d, indent=1) + "\n"


def _region_markdown(r2: Any) -> str:
    """The two-effect grid as a Markdown table: ``holds`` or the failing monitors per cell."""
    rows = [
        f"| {a:.4g} | "
        + " | ".join(
            "holds" if h else "fails: " + ", ".join(f) for h, f in zip(hr, fr, strict=True)
        )
        + " |"
        for a, hr, fr in zip(r2.sizes1, r2.holds, r2.failed, strict=True)
    ]
    return (
        f"# {r2.scenario}: {r2.effects[0]} x {r2.effects[1]}\n\n"
        f"| {r2.effects[0]} \\ {r2.effects[1]} | "
        + " | ".join(f"{b:.4g}" for b in r2.sizes2)
        + " |\n|"
        + "---|" * (len(r2.sizes2) + 1)
        + "\n"
        + "\n".join(rows)
        + "\n"
    )


def _bracket(args: argparse.Namespace, sc: Any, search: dict[str, Any]) -> str:
    """One effect: the bisection (:func:`drmpc_verify.margins.margins`), the failing run's
    scenario written to ``--failing``; returns the report."""
    import dataclasses

    from drmpc_verify import margins as M
    from drmpc_verify.io import atomic_write_text
    from drmpc_verify.jsonio import dumps
    from drmpc_verify.scenario import Scenario

    r = M.margins(sc, args.effect, steps=args.steps, hi=args.hi, max_size=args.max_size, **search)
    if r.failing_scenario is not None:
        path = Path(_failing_path(args, sc))
        atomic_write_text(path, Scenario.from_dict(r.failing_scenario).to_toml())
        r = dataclasses.replace(r, failing_scenario_file=str(path))
    if args.format == "json":
        return dumps(r.to_dict(), indent=1) + "\n"
    return M.margins_markdown(r)


def _failing_path(args: argparse.Namespace, sc: Any) -> str:
    """``--failing``, else ``<scenario>-<effect>-failing.toml`` (an empty value is refused)."""
    if args.failing is not None:
        return str(args.failing)
    return f"{sc.name}-{args.effect}-failing.toml"


COMMAND = Command(
    name="margins",
    help="largest implementation effect (noise, delay, quantization, DOB rate) the "
    "guarantees survive",
    description="For a design, find by bisection over closed-loop runs the largest size of "
    "one implementation effect for which every monitor of kind theorem (with --proofs "
    "also proof/repaired) holds in all of --seeds runs (and every run completes). "
    "Reports the bracketing sizes, the binding monitor and saves the failing run as a "
    "scenario that `simulate --scenario FILE --monitor` replays. With --effect2, "
    "evaluates a grid of two effects instead and draws the region (--plot). "
    "Exit status: 0 done; 2 bad input (nothing written).",
    options=_options,
    run=run_margins,
    quiet="no progress on stderr",
)
