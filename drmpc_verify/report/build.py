"""Executable notebook reports: ``notebooks/*.py`` (jupytext percent scripts) -> ``reports/*.html``.

Each report is a notebook kept as a jupytext *percent* script (reviewable in
diffs).  :func:`build_reports` reads it, injects a parameters cell (the
scenarios to report on, the simulated duration, the quick flag), executes it
headless with nbclient on the ``python3`` kernel, and exports a self-contained
HTML file (figures embedded as base64 PNG) with nbconvert.  An ``index.html``
links the reports, with one line of verdicts per report, and ``index.json``
holds the same summaries for scripts.

The build never allows errors: the first cell that raises stops it with a
:class:`~drmpc_verify.errors.ReportError` naming the notebook, the cell index
(0-based, in the notebook file, not counting the injected parameters cell)
and the exception.  Everything is built in a temporary folder next to the
output folder and moved into place only when every notebook has succeeded, so
a failed build leaves the previous reports untouched and no half-written file.

The pieces live beside this module: :mod:`.execute` (parameters cell, kernel profile,
headless execution, summaries read back), :mod:`.html` (self-contained HTML export with
typeset math, the index) and :mod:`.sec6` (the Sec. VI observations and claims the
reproduction and audit reports check); this module keeps the records, discovery, the build
and the helpers the notebooks import, and re-exports the rest.

Notebook side
-------------
The notebooks use the helpers at the bottom of this module:
:func:`emit_summary` (the line shown in the index, carried in a private MIME
output that the exporter strips), :func:`md` (Markdown from computed values),
:func:`md_table`, :func:`fmt`, :func:`layer_status` (whether a layer of the
toolkit that a report needs exists yet) and :func:`load_scenarios`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drmpc_verify.errors import OptionError, ReportError
from drmpc_verify.jsonio import jsonable

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

from drmpc_verify.report.execute import (
    SUMMARY_MIME,
    _count_figures,
    _execute,
    _extract_summary,
    _one_line,
)
from drmpc_verify.report.html import _export_html, _index_html, _merged_entries
from drmpc_verify.report.sec6 import (
    PAPER_ACTIVE_INTERVAL,
    sampled_rate_sup,
    sec6_claims,
    sec6_observations,
)

__all__ = [
    "NOTEBOOKS",
    "SUMMARY_MIME",
    "ReportResult",
    "ReportBuild",
    "build_reports",
    "default_notebooks_dir",
    "notebook_names",
    "emit_summary",
    "md",
    "md_table",
    "md_escape",
    "fmt",
    "layer_status",
    "load_scenarios",
    "cached_simulate",
    "sec6_observations",
    "sec6_claims",
    "minmax_duration",
    "sampled_rate_sup",
    "PAPER_ACTIVE_INTERVAL",
]

#: The reports, in build order: name -> (title, what it shows).
NOTEBOOKS: dict[str, tuple[str, str]] = {
    "certificate": (
        "Feasibility certificate",
        "conditions per preset and reading, admissible (varrho, eps) region, transient bound",
    ),
    "reproduction": (
        "Reproduction of Sec. VI",
        "Figs. 3-10 from the closed-loop simulator, against the paper's observations",
    ),
    "audit": ("Audit of the paper", "ledger of every checkable claim with evidence and verdict"),
    "design": (
        "Design trade-offs",
        "peak against observer speed, admissible eta, proposed designs",
    ),
    "properties": (
        "Properties and counterexamples",
        "what falsification found; counterexamples replayed",
    ),
}

#: Modules the builder and the notebooks need (installed by the ``report`` extra).
REPORT_MODULES = (
    "nbclient",
    "nbconvert",
    "nbformat",
    "jupytext",
    "ipykernel",
    "matplotlib",
    "cvxpy",
    "hypothesis",
    "casadi",
)

#: Simulated seconds per closed-loop run in quick mode.
QUICK_DURATION = 10.0


# --------------------------------------------------------------------------- records
@dataclass(frozen=True, slots=True, kw_only=True)
class ReportResult:
    """One built report.

    Attributes
    ----------
    name : str
        Notebook name (``certificate``, ``audit``, ...).
    html : Path
        Where the HTML was written (final location).
    summary : dict
        What the notebook emitted with :func:`emit_summary` (``line`` is the
        one-line verdict shown in the index; ``status`` is ``"complete"`` or
        ``"layer-missing"``).
    seconds : float
        Wall time to execute and export.
    cells, figures : int
        Number of executed code cells and of embedded PNG figures.
    """

    name: str
    title: str
    html: Path
    summary: dict[str, Any]
    seconds: float
    cells: int
    figures: int

    @property
    def line(self) -> str:
        """The notebook's one-line summary (its ``summary["line"]``), or a note that it emitted none."""
        return str(self.summary.get("line", "(the notebook emitted no summary)"))

    @property
    def status(self) -> str:
        """The notebook's status (``summary["status"]``): ``"complete"`` unless it says otherwise
        (e.g. ``"layer-missing"``).
        """
        return str(self.summary.get("status", "complete"))

    def to_dict(self) -> dict[str, Any]:
        """The report's entry as a JSON-safe dictionary (for the build's ``index.json``).

        Returns
        -------
        dict
            ``name``, ``title``, the HTML file's name, ``summary``, ``seconds`` (rounded to ms),
            ``cells`` and ``figures``.
        """
        return {
            "name": self.name,
            "title": self.title,
            "html": self.html.name,
            "summary": self.summary,
            "seconds": round(self.seconds, 3),
            "cells": self.cells,
            "figures": self.figures,
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class ReportBuild:
    """Result of :func:`build_reports`: the reports built, the index, the total time."""

    out_dir: Path
    index: Path
    reports: tuple[ReportResult, ...]
    seconds: float
    quick: bool
    source: str
    parameters: dict[str, Any] = field(default_factory=dict)

    def report(self, name: str) -> ReportResult:
        """The report built from the notebook ``name``.

        Parameters
        ----------
        name : str
            A notebook name (:func:`notebook_names`).

        Returns
        -------
        ReportResult

        Raises
        ------
        KeyError
            If no report of that name was built.
        """
        for r in self.reports:
            if r.name == name:
                return r
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The build as a JSON-safe dictionary.

        Returns
        -------
        dict
            ``source``, ``quick``, ``seconds``, ``parameters`` and each report's
            :meth:`ReportResult.to_dict`.
        """
        return {
            "source": self.source,
            "quick": self.quick,
            "seconds": round(self.seconds, 3),
            "parameters": self.parameters,
            "reports": [r.to_dict() for r in self.reports],
        }


# --------------------------------------------------------------------------- discovery
def default_notebooks_dir() -> Path:
    """The notebooks shipped with the package (``drmpc_verify/report/notebooks/``).

    They are package data, so ``drmpc-verify report`` works from an installed wheel; the
    source tree's top-level ``notebooks/`` is a link to this folder.
    """
    return Path(__file__).resolve().parent / "notebooks"


def notebook_names(notebooks_dir: str | Path | None = None) -> list[str]:
    """Names of the notebooks in build order: the known ones first, then any others found.

    Parameters
    ----------
    notebooks_dir : str or Path, optional
        Folder of jupytext percent-format notebooks (``*.py``; names starting with ``_`` or
        ``.`` are skipped); default :func:`default_notebooks_dir`.

    Returns
    -------
    list of str
        Notebook stems, those of ``NOTEBOOKS`` first in its order.
    """
    d = Path(notebooks_dir) if notebooks_dir is not None else default_notebooks_dir()
    found = sorted(p.stem for p in d.glob("*.py") if not p.name.startswith(("_", ".")))
    known = [n for n in NOTEBOOKS if n in found]
    return known + [n for n in found if n not in NOTEBOOKS]


# --------------------------------------------------------------------------- scenarios
def _check_report_duration(
    duration: float | None, quick: bool, scenarios: Sequence[Scenario] | None
) -> None:
    """The simulated duration of the build, under the rule of every command that simulates
    (:func:`drmpc_verify.validation.check_duration`): a multiple of each scenario's delta
    (the presets' too: the audit always runs them), checked before any notebook starts."""
    from drmpc_verify.scenario import preset, preset_names
    from drmpc_verify.validation import check_duration_all

    eff = duration if duration is not None else (QUICK_DURATION if quick else None)
    if eff is None:
        return
    deltas = [preset(n).horizon.delta for n in preset_names()]
    deltas += [sc.horizon.delta for sc in scenarios or ()]
    check_duration_all(eff, deltas, name="--duration" if duration is not None else "quick duration")


def _resolve_source(source: Any) -> tuple[str, list[Scenario] | None]:
    """``(label, scenarios)``; ``scenarios is None`` means every preset."""
    from drmpc_verify.scenario import Scenario, load_scenario, preset, preset_names

    if source is None:
        return "presets " + ", ".join(preset_names()), None
    if isinstance(source, Scenario):
        return f"scenario {source.name}", [source]
    if isinstance(source, Path) or (isinstance(source, str) and source.endswith(".toml")):
        sc = load_scenario(source)
        return f"scenario file {Path(source).name} ({sc.name})", [sc]
    if isinstance(source, str):
        return f"preset {source}", [preset(source)]
    if isinstance(source, Sequence):
        out = []
        for s in source:
            _, scs = _resolve_source(s)
            out.extend(scs or [])
        return "scenarios " + ", ".join(s.name for s in out), out
    raise OptionError(
        "scenario_or_preset",
        source,
        "a Scenario, a preset name, a .toml path, a list of them, or None",
    )


# --------------------------------------------------------------------------- build
def build_reports(
    scenario_or_preset: Any = None,
    notebooks: Sequence[str] | None = None,
    out_dir: str | Path = "reports",
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
    *,
    notebooks_dir: str | Path | None = None,
    duration: float | None = None,
    timeout: int | None = None,
) -> ReportBuild:
    """Execute report notebooks headless and export them as standalone HTML with an index.

    Parameters
    ----------
    scenario_or_preset : Scenario, str, Path, sequence of them, or None
        What to report on: a scenario, a preset name, a scenario TOML path, or
        ``None`` for every preset.  (The audit always audits the paper's own
        presets; it says so when given another scenario.)
    notebooks : sequence of str, optional
        Names of the notebooks to build (default: every notebook found).
    out_dir : str or Path
        Output folder (created); ``<name>.html``, ``index.html`` and
        ``index.json`` are written there atomically.
    quick : bool
        Short simulations (``QUICK_DURATION`` simulated seconds), coarse grids.
    progress : callable, optional
        Called with one line of text per step (the CLI prints them on stderr).
    notebooks_dir : str or Path, optional
        Folder of the ``*.py`` notebooks (default :func:`default_notebooks_dir`).
    duration : float, optional
        Simulated seconds per closed-loop run (default: quick ``QUICK_DURATION``,
        else each scenario's ``simulation.duration``).
    timeout : int, optional
        Per-cell timeout in seconds (default 300 quick, 1200 full).

    Returns
    -------
    ReportBuild

    Raises
    ------
    ReportError
        A notebook failed (names the notebook, the cell and the exception), or
        could not be read; nothing is written to ``out_dir`` then.
    OptionError, ScenarioError
        Unknown notebook name or bad scenario.
    """
    t_start = time.perf_counter()
    nb_dir, names, label, scenarios = _checked_inputs(
        scenario_or_preset, notebooks, notebooks_dir, duration, quick
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    timeout = int(timeout if timeout is not None else (300 if quick else 1200))
    # One transaction: everything is built in a temporary folder inside `out` and moved into
    # place only when every notebook has succeeded, so a failure leaves nothing behind.
    tmp = Path(tempfile.mkdtemp(prefix=".report-build-", dir=out))
    try:
        params = _parameters(tmp, scenarios, label, quick, duration)
        job = _Job(nb_dir=nb_dir, tmp=tmp, params=params, timeout=timeout, progress=progress)
        built = [job.build(f"[{k}/{len(names)}] {n}", n) for k, n in enumerate(names, start=1)]
        results = _install(built, out, tmp, label, quick)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    total = time.perf_counter() - t_start
    _say(progress, f"built {len(results)} report(s) in {total:.1f} s: {out / 'index.html'}")
    return ReportBuild(
        out_dir=out,
        index=out / "index.html",
        reports=tuple(results),
        seconds=total,
        quick=bool(quick),
        source=label,
        parameters={k: v for k, v in params.items() if k not in ("SCENARIO_FILES", "CACHE_DIR")},
    )


def _say(progress: Callable[[str], None] | None, msg: str) -> None:
    """One progress line (nothing without ``progress``)."""
    if progress is not None:
        progress(msg)


def _checked_inputs(
    source: Any,
    notebooks: Sequence[str] | None,
    notebooks_dir: str | Path | None,
    duration: float | None,
    quick: bool,
) -> tuple[Path, list[str], str, list[Scenario] | None]:
    """Everything :func:`build_reports` checks before a notebook starts: the ``report`` extra,
    the notebooks (:func:`_select_notebooks`), the source, the duration; returns
    ``(notebooks folder, names, source label, scenarios or None for every preset)``."""
    from drmpc_verify._extras import check

    # the builder and what the notebooks import (the `report` extra brings all of them)
    check("drmpc-verify report", *REPORT_MODULES, extra="report")
    nb_dir = Path(notebooks_dir) if notebooks_dir is not None else default_notebooks_dir()
    names = _select_notebooks(nb_dir, notebooks)
    label, scenarios = _resolve_source(source)
    _check_report_duration(duration, quick, scenarios)
    return nb_dir, names, label, scenarios


def _select_notebooks(nb_dir: Path, notebooks: Sequence[str] | None) -> list[str]:
    """The notebooks to build, in build order, without repeats (``None`` or empty: all).

    Raises
    ------
    ReportError
        ``nb_dir`` is not a folder, or holds no notebook.
    OptionError
        A name that is not a notebook of ``nb_dir``.
    """
    if not nb_dir.is_dir():
        raise ReportError(
            f"notebooks folder {str(nb_dir)!r} does not exist (build from a source "
            "the installed package lacks its notebooks: reinstall it, or pass notebooks_dir)"
        )
    available = notebook_names(nb_dir)
    if notebooks is None or len(notebooks) == 0:
        names = available
    else:
        names = []
        for n in notebooks:
            n = Path(n).stem if str(n).endswith(".py") else str(n)
            if n not in available:
                raise OptionError("notebook", n, available)
            if n not in names:
                names.append(n)
    if not names:
        raise ReportError(f"no notebooks found in {str(nb_dir)!r}")
    return names


def _parameters(
    tmp: Path,
    scenarios: Sequence[Scenario] | None,
    label: str,
    quick: bool,
    duration: float | None,
) -> dict[str, Any]:
    """The parameters cell of every notebook; writes the scenarios as TOML files and makes
    the work folder (``work/``, with the closed-loop runs' cache) in the build folder ``tmp``."""
    scen_dir = tmp / "scenarios"
    scen_dir.mkdir()
    scen_files: dict[str, str] = {}
    if scenarios is not None:
        for i, sc in enumerate(scenarios):
            f = scen_dir / f"{i:02d}-{sc.name}.toml"
            sc.write_toml(f)
            scen_files[sc.name] = str(f)
    cache = tmp / "work" / "cache"
    cache.mkdir(parents=True)
    return {
        "SCENARIO_FILES": scen_files,  # {} means every preset
        "SOURCE": label,
        "QUICK": bool(quick),
        "DURATION": None
        if duration is None and not quick
        else float(duration if duration is not None else QUICK_DURATION),
        "CACHE_DIR": str(cache),  # closed-loop runs shared by the notebooks of a build
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class _Job:
    """What the notebooks of one build share: their folder, the build folder, the parameters
    cell, the per-cell timeout and the progress callback."""

    nb_dir: Path
    tmp: Path
    params: dict[str, Any]
    timeout: int
    progress: Callable[[str], None] | None

    def build(self, step: str, name: str) -> ReportResult:
        """Execute notebook ``name`` and export it as ``<build folder>/<name>.html`` (``step``:
        the prefix of the progress lines); the result names that file until it is installed."""
        title = NOTEBOOKS.get(name, (name, ""))[0]
        path = self.nb_dir / f"{name}.py"
        _say(self.progress, f"{step}: executing {path}")
        t0 = time.perf_counter()
        nb, _ = _execute(name, path, self.params, self.tmp / "work", self.timeout, self.progress)
        summary = _extract_summary(nb)
        figs = _count_figures(nb)
        _say(self.progress, f"{step}: exporting HTML ({figs} figures)")
        html = self.tmp / f"{name}.html"
        html.write_text(_export_html(nb, f"{title} — drmpc_verify"), encoding="utf-8")
        dt = time.perf_counter() - t0
        _say(self.progress, f"{step}: done in {dt:.1f} s — {summary.get('line', '(no summary)')}")
        return ReportResult(
            name=name,
            title=title,
            html=html,
            summary=summary,
            seconds=dt,
            cells=sum(1 for c in nb.cells if c.cell_type == "code"),
            figures=figs,
        )


def _install(
    built: Sequence[ReportResult], out: Path, tmp: Path, label: str, quick: bool
) -> list[ReportResult]:
    """Everything succeeded: move the reports into ``out``, then the index (``index.json``,
    ``index.html``, merged with the entries of reports built before and not rebuilt now)."""
    results = []
    entries = []
    for r in built:
        dest = out / r.html.name
        os.replace(r.html, dest)
        results.append(dataclasses.replace(r, html=dest))
        entries.append({**results[-1].to_dict(), "source": label, "quick": bool(quick)})
    merged = _merged_entries(out, entries, list(NOTEBOOKS))
    index_json = (
        json.dumps(
            {"source": label, "quick": bool(quick), "reports": merged},
            indent=2,
            allow_nan=False,
        )
        + "\n"
    )
    (tmp / "index.json").write_text(index_json, encoding="utf-8")
    (tmp / "index.html").write_text(_index_html(merged, label, quick), encoding="utf-8")
    os.replace(tmp / "index.json", out / "index.json")
    os.replace(tmp / "index.html", out / "index.html")
    return results


# =========================================================================== notebook helpers
def emit_summary(line: str, *, status: str = "complete", **data: Any) -> None:
    """Emit the report's one-line verdict for the index (and show it in the notebook).

    ``status`` is ``"complete"`` or ``"layer-missing"``; ``data`` must be JSON-safe.
    """
    from IPython.display import Markdown, display

    payload = jsonable({"line": line, "status": status, **data})
    json.dumps(payload, allow_nan=False)  # fail here, not in the builder
    display({SUMMARY_MIME: payload}, raw=True)
    display(Markdown(f"**Summary:** {line}"))


def md(text: str):
    """``IPython.display.Markdown`` of a string built from computed values (display it).

    Parameters
    ----------
    text : str
        Markdown text (escape computed formulas with :func:`md_escape`).

    Returns
    -------
    IPython.display.Markdown
    """
    from IPython.display import Markdown

    return Markdown(text)


def fmt(x: Any, digits: int = 4) -> str:
    """Compact number formatting for report text: ``digits`` significant digits.

    Parameters
    ----------
    x : object
        A number (``None``, ``bool``, ``str`` and lists are handled too; anything else is
        ``str(x)``).
    digits : int, optional
        Significant digits (4 by default); outside ``[1e-3, 1e5)`` scientific notation with
        ``digits - 1`` decimals.

    Returns
    -------
    str
        ``"nan"``, the infinity signs for non-finite values, a dash for ``None``.
    """
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, str):
        return x
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(xf):
        return "nan"
    if math.isinf(xf):
        return "∞" if xf > 0 else "−∞"
    if xf == 0:
        return "0"
    ax = abs(xf)
    if 1e-3 <= ax < 1e5:
        return f"{xf:.{digits}g}"
    return f"{xf:.{max(digits - 1, 1)}e}"


def _md_escape_text(s: str) -> str:
    return s.replace("\\", "\\\\").replace("_", "\\_").replace("*", "\\*").replace("|", "\\|")


def _md_escape_outside_math(s: str) -> str:
    """:func:`_md_escape_text` outside ``$...$`` spans (TeX the HTML export typesets; the
    Markdown renderer keeps math verbatim, so escapes inside it would reach the TeX)."""
    pieces = _MATH_SPAN.split(s)
    return "".join(p if i % 2 else _md_escape_text(p) for i, p in enumerate(pieces))


#: A ``$...$`` span (the inline-math rule of :mod:`drmpc_verify.report.html`: no space inside
#: the delimiters, so ``US$ 5`` is text; ``<`` is allowed, the HTML has it as ``&lt;``).
_MATH_SPAN = re.compile(r"(?<![\\$\w])(\$(?!\s)[^$\n]+?(?<!\s)\$)(?![\w$])")


def md_escape(text: str) -> str:
    """Escape Markdown emphasis (``_``, ``*``) and ``|`` outside backtick code spans and
    ``$...$`` formulas.

    Formulas such as ``p_rf(t_{k+1})`` then render as written instead of in italics, and
    ``$\\sup_t \\Vert e^{At}\\Vert$`` reaches the typesetting intact.

    Parameters
    ----------
    text : str
        The text (anything else is converted with ``str``).

    Returns
    -------
    str
        With backslashes, ``_``, ``*`` and ``|`` escaped outside code spans and formulas, ``|``
        inside code spans, and an unbalanced backtick escaped.
    """
    parts = str(text).split("`")
    for i in range(0, len(parts), 2):  # even parts are outside code spans
        parts[i] = _md_escape_outside_math(parts[i])
    if len(parts) % 2 == 0:  # unbalanced backtick: escape it too
        return "\\`".join(parts)
    out = []
    for i, p in enumerate(parts):
        out.append(p if i % 2 == 0 else "`" + p.replace("|", "\\|") + "`")
    return "".join(out)


def md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table; cells are formatted with :func:`fmt` and escaped with :func:`md_escape`.

    ``<br>`` in a cell is kept (a line break inside the cell).

    Parameters
    ----------
    header : sequence of str
        Column titles (used as given).
    rows : sequence of sequence
        The rows; strings are kept, other values formatted with :func:`fmt`; newlines become
        spaces.

    Returns
    -------
    str
        The table, header and separator lines first.
    """

    def cell(v: Any) -> str:
        s = fmt(v) if not isinstance(v, str) else v
        return md_escape(s).replace("\n", " ")

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def layer_status(*modules: str) -> tuple[bool, list[str]]:
    """``(all present, missing)`` for layers named ``"pkg.module"`` or ``"pkg.module:attr"``.

    A layer counts as present only when the module imports and (with ``:attr``) defines the
    attribute: an empty folder (a namespace package) or a half-written module is missing.
    Each missing entry is returned with the reason, e.g. ``"drmpc_verify.sim:simulate (no
    attribute simulate)"``.
    """
    import importlib

    missing = []
    for m in modules:
        mod, _, attr = m.partition(":")
        try:
            obj = importlib.import_module(mod)
        except Exception as exc:  # not there, or not importable yet
            missing.append(f"{m} ({type(exc).__name__}: {_one_line(str(exc))[:80]})")
            continue
        if getattr(obj, "__file__", None) is None:
            missing.append(f"{m} (an empty package)")
        elif attr and not hasattr(obj, attr):
            missing.append(f"{m} (no attribute {attr})")
    return (not missing, missing)


def load_scenarios(files: Mapping[str, str] | None) -> dict[str, Scenario]:
    """The scenarios a report is about: the injected files, or every preset when none."""
    from drmpc_verify.scenario import load_scenario, preset, preset_names

    if files:
        return {name: load_scenario(p) for name, p in files.items()}
    return {name: preset(name) for name in preset_names()}


def cached_simulate(scenario: Scenario, cache_dir: str | Path | None = None, **kwargs: Any) -> Any:
    """:func:`drmpc_verify.sim.simulate` with results shared between the notebooks of one build.

    The key is the scenario's digest and the keyword arguments; results are saved in the
    simulator's own ``.npz`` format (:meth:`SimulationResult.save`, read back with
    :func:`~drmpc_verify.sim.load_result`) in ``cache_dir``, the build's private work folder
    (deleted with it).  Without a cache folder this is plain ``simulate``.
    """
    import hashlib

    from drmpc_verify.sim import load_result, simulate

    if cache_dir is None:
        return simulate(scenario, **kwargs)
    key = hashlib.sha256(
        json.dumps(
            {
                "scenario": scenario.digest(),
                "kwargs": {k: repr(v) for k, v in sorted(kwargs.items())},
            },
            sort_keys=True,
        ).encode()
    ).hexdigest()[:32]
    path = Path(cache_dir) / f"sim-{key}.npz"
    if path.exists():
        try:
            return load_result(path)
        except Exception:  # a corrupt cache entry: recompute
            pass
    res = simulate(scenario, **kwargs)
    try:
        res.save(path)
    except Exception:  # cannot be saved: no sharing, same result
        pass
    return res


def minmax_duration(duration: float, quick: bool) -> float:
    """Simulated seconds of the min-max baseline [35].

    It solves a min over inputs of a max over disturbance realisations at every step (about
    ten times slower than Problem 1), so the reports run it over at most 2.5 s (quick) or
    20 s (full).

    Parameters
    ----------
    duration : float
        The build's simulated duration (s).
    quick : bool
        Whether this is a quick build.

    Returns
    -------
    float
        ``min(duration, 2.5 if quick else 20.0)`` (s).
    """
    return min(float(duration), 2.5 if quick else 20.0)


#: The interval over which Sec. VI says the tightened constraint (26) is active (Figs. 4, 7).
