"""Campaign files: read, validate and expand (the format is in :mod:`drmpc_verify.campaign.spec`)."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from drmpc_verify.campaign.spec import (
    _DISTRIBUTIONS,
    _FIXED_AXES,
    _NAME_RE,
    CLOSED_LOOP_OPTIONS,
    DEFAULT_TASK,
    MONITOR_OPTIONS,
    Campaign,
    _Axis,
    _axis,
    _canon,
    _finite_numbers,
)
from drmpc_verify.errors import ScenarioError
from drmpc_verify.mpc import SOLVERS
from drmpc_verify.scenario import Scenario, load_scenario, preset, preset_names

__all__ = ["load_campaign_file", "parse_campaign"]


def load_campaign_file(path: str | Path) -> Campaign:
    """Read, validate and expand a campaign TOML file (``"-"``: standard input; a relative
    ``base`` is then relative to the working directory).

    Parameters
    ----------
    path : str or Path
        The campaign TOML file, or ``"-"`` for standard input.

    Returns
    -------
    Campaign
        Validated, with its tasks already expanded.

    Raises
    ------
    ScenarioError
        The file cannot be read, decoded or parsed, or a value is invalid.
    """
    from drmpc_verify.io import STDIO, read_toml

    data, text = read_toml(path if path == STDIO else str(path), "campaign file")
    base_dir = Path(".") if path == STDIO else Path(path).parent
    c = parse_campaign(data, base_dir=base_dir, source_text=text)
    c.tasks()  # expand now: every bad value is reported before anything runs
    return c


def parse_campaign(
    data: Mapping[str, Any], *, base_dir: str | Path = ".", source_text: str = ""
) -> Campaign:
    """Validate a campaign given as a dict (the TOML shape); tasks are expanded lazily.

    One step per table, in this order (the first bad value is the one reported):
    ``[campaign]`` (:func:`_parse_header`, the base scenario by :func:`_base_scenario`),
    ``[task_options]``, ``[set]``, ``[grid]``, ``[random]``, then the checks across them.

    Parameters
    ----------
    data : mapping
        The campaign's tables (``[campaign]``, ``[task_options]``, ``[set]``, ``[grid]``,
        ``[random]``), as read from TOML.
    base_dir : str or Path, optional
        Directory a relative ``campaign.base`` scenario path is resolved against (``"."`` by
        default).
    source_text : str, optional
        The TOML text the dict came from, kept to be written as ``campaign.toml`` in the output
        directory (nothing is written when empty).

    Returns
    -------
    Campaign

    Raises
    ------
    ScenarioError
        On the first invalid table or value, naming its field.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("<campaign>", data, "a table")
    for k in data:
        if k not in _TABLES:
            raise ScenarioError(k, data[k], f"no such table (allowed: {list(_TABLES)})")
    t = data.get("campaign")
    if not isinstance(t, Mapping):
        raise ScenarioError("campaign", t if t is not None else "<missing>", "a table")
    head = _parse_header(t, base_dir)
    base = head["base"]
    options = data.get("task_options", {})
    if not isinstance(options, Mapping):
        raise ScenarioError("task_options", options, "a table")
    if head["task"] == DEFAULT_TASK:
        _check_closed_loop_options(options)
    set_t = _table_of(data, "set", "a table of axis = value")
    fixed = [
        (axname, _axis(axname, base, f"set.{axname}").check(v, f"set.{axname}"))
        for axname, v in set_t.items()
    ]
    grid_t = _table_of(data, "grid", "a table of axis = [values]")
    grid = _parse_grid(grid_t, set_t, base)
    random_t = _table_of(data, "random", "a table of axis = {distribution = ...}")
    random = _parse_random(random_t, grid_t, set_t, base)
    _check_across_tables(t, set_t, grid_t, random_t, [n for n, _ in (*fixed, *grid, *random)])
    draws = _parse_draws(t.get("draws"), bool(random))
    try:
        _canon(dict(options))
    except (TypeError, ValueError):
        raise ScenarioError("task_options", dict(options), "JSON-safe values") from None
    return Campaign(
        **head,
        draws=draws,
        task_options=json.loads(_canon(dict(options))),
        grid=tuple(grid),
        random=tuple(random),
        fixed=tuple(fixed),
        source_text=source_text,
    )


#: The tables of a campaign file, and the keys of its ``[campaign]`` table.
_TABLES = ("campaign", "set", "grid", "random", "task_options")
_HEADER_KEYS = {
    "name",
    "description",
    "base",
    "duration",
    "controller",
    "seed",
    "draws",
    "solver",
    "task",
}


def _parse_header(t: Mapping[str, Any], base_dir: str | Path) -> dict[str, Any]:
    """The ``[campaign]`` table but ``draws``: the :class:`Campaign` fields it sets."""
    for k in t:
        if k not in _HEADER_KEYS:
            raise ScenarioError(
                f"campaign.{k}", t[k], f"no such key (allowed here: {sorted(_HEADER_KEYS)})"
            )
    name = t.get("name", "<missing>")
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ScenarioError(
            "campaign.name", name, "a name of letters, digits, '_', '.', '-' (it names files)"
        )
    description = t.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("campaign.description", description, "a string")
    base_source, base = _base_scenario(t.get("base", "<missing>"), base_dir)
    duration = _check_fixed(
        "duration", t.get("duration", base.simulation.duration), "campaign.duration"
    )
    controller = _check_fixed("controller", t.get("controller", "drmpc"), "campaign.controller")
    seed = t.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError("campaign.seed", seed, "a non-negative integer")
    solver = t.get("solver")
    if solver is not None and solver not in SOLVERS:
        raise ScenarioError("campaign.solver", solver, f"one of {list(SOLVERS)}")
    task = t.get("task", DEFAULT_TASK)
    if not isinstance(task, str) or not re.match(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$", task):
        raise ScenarioError("campaign.task", task, "'module:function'")
    return {
        "name": name,
        "description": description,
        "base_source": base_source,
        "base": base,
        "duration": duration,
        "controller": controller,
        "seed": seed,
        "solver": solver,
        "task": task,
    }


def _base_scenario(base_source: Any, base_dir: str | Path) -> tuple[str, Scenario]:
    """``campaign.base``: a preset name, or a scenario file (relative to ``base_dir``);
    returns the source as recorded (a file's resolved path) and the scenario."""
    if not isinstance(base_source, str) or not base_source:
        raise ScenarioError(
            "campaign.base", base_source, f"a preset ({preset_names()}) or a scenario TOML path"
        )
    if base_source in preset_names():
        return base_source, preset(base_source)
    bp = Path(base_source)
    if not bp.is_absolute():
        bp = Path(base_dir) / bp
    if not bp.exists():
        raise ScenarioError(
            "campaign.base",
            base_source,
            f"a preset ({preset_names()}) or an existing scenario file",
        )
    try:
        base = load_scenario(bp)
    except ScenarioError as exc:
        raise ScenarioError("campaign.base", base_source, f"a valid scenario ({exc})") from None
    return str(bp), base


def _table_of(data: Mapping[str, Any], key: str, expected: str) -> Mapping[str, Any]:
    """Table ``key`` of the campaign file (empty when absent)."""
    v = data.get(key, {})
    if not isinstance(v, Mapping):
        raise ScenarioError(key, v, expected)
    return v


def _parse_grid(
    grid_t: Mapping[str, Any], set_t: Mapping[str, Any], base: Scenario
) -> list[tuple[str, tuple[Any, ...]]]:
    """The ``[grid]`` table: each axis a non-empty list of distinct valid values."""
    grid: list[tuple[str, tuple[Any, ...]]] = []
    for axname, values in grid_t.items():
        where = f"grid.{axname}"
        if axname in set_t:
            raise ScenarioError(where, values, f"an axis not also in [set] (set.{axname})")
        ax = _axis(axname, base, where)
        if not isinstance(values, list) or not values:
            raise ScenarioError(where, values, "a non-empty list of values")
        vals = tuple(ax.check(v, f"{where}[{i}]") for i, v in enumerate(values))
        for i, v in enumerate(vals):
            if v in vals[:i]:
                raise ScenarioError(f"{where}[{i}]", values[i], "a value not already in the list")
        grid.append((axname, vals))
    return grid


def _parse_random(
    random_t: Mapping[str, Any],
    grid_t: Mapping[str, Any],
    set_t: Mapping[str, Any],
    base: Scenario,
) -> list[tuple[str, dict[str, Any]]]:
    """The ``[random]`` table: each axis one distribution, on no axis of [grid] or [set]."""
    random: list[tuple[str, dict[str, Any]]] = []
    for axname, spec in random_t.items():
        where = f"random.{axname}"
        if axname in grid_t or axname in set_t:
            raise ScenarioError(where, spec, f"an axis not also in [grid] or [set] ({axname})")
        ax = _axis(axname, base, where)
        random.append((axname, _check_distribution(ax, spec, where)))
    return random


def _check_across_tables(
    t: Mapping[str, Any],
    set_t: Mapping[str, Any],
    grid_t: Mapping[str, Any],
    random_t: Mapping[str, Any],
    axes: list[str],
) -> None:
    """``campaign.duration``/``controller`` are not also axes; the extra term's axes come
    in pairs (amplitude and frequency)."""
    for key in ("duration", "controller"):
        if key in t and (key in grid_t or key in random_t or key in set_t):
            raise ScenarioError(
                f"campaign.{key}",
                t[key],
                f"absent when {key!r} is an axis ([set], [grid] or [random])",
            )
    extra = [n for n in axes if n.startswith("disturbance.extra.")]
    if extra and not {"disturbance.extra.amplitude", "disturbance.extra.frequency"} <= set(extra):
        need = {"disturbance.extra.amplitude", "disturbance.extra.frequency"}
        missing = sorted(need - set(extra))
        raise ScenarioError(
            missing[0],
            "<missing>",
            "an axis too (the extra term needs both amplitude and frequency)",
        )


def _parse_draws(draws: Any, random: bool) -> int:
    """``campaign.draws``: a positive integer exactly when there is a ``[random]`` table."""
    if random:
        if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
            raise ScenarioError(
                "campaign.draws",
                draws if draws is not None else "<missing>",
                "a positive integer (the number of random draws; [random] is given)",
            )
    elif draws is not None:
        raise ScenarioError("campaign.draws", draws, "absent without a [random] table")
    return draws or 0


def _check_closed_loop_options(o: Mapping[str, Any]) -> None:
    for k, v in o.items():
        w = f"task_options.{k}"
        if k not in CLOSED_LOOP_OPTIONS:
            raise ScenarioError(
                w,
                v,
                f"no such option of the closed-loop task (allowed: {list(CLOSED_LOOP_OPTIONS)})",
            )
        if k == "settling_time":
            _Axis(k, "float", "nonneg").check(v, w)
        elif k == "plant_substeps":
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ScenarioError(w, v, "an integer >= 1")
        else:
            if not isinstance(v, Mapping):
                raise ScenarioError(w, v, f"a table of monitor options ({list(MONITOR_OPTIONS)})")
            for mk, mv in v.items():
                mw = f"{w}.{mk}"
                if mk not in MONITOR_OPTIONS:
                    raise ScenarioError(
                        mw, mv, f"no such monitor option (allowed: {list(MONITOR_OPTIONS)})"
                    )
                if mk == "q_reading":
                    _Axis(mk, "choice", ("sqrt", "max")).check(mv, mw)
                elif mk == "substeps":
                    if isinstance(mv, bool) or not isinstance(mv, int) or mv < 1:
                        raise ScenarioError(mw, mv, "an integer >= 1")
                else:
                    _Axis(mk, "float", "nonneg").check(mv, mw)


def _check_fixed(name: str, value: Any, where: str) -> Any:
    kind, bound = _FIXED_AXES[name]
    return _Axis(name, kind, bound).check(value, where)


def _check_distribution(ax: _Axis, spec: Any, where: str) -> dict[str, Any]:
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise ScenarioError(
            where,
            spec,
            f"one distribution, e.g. {{uniform = [lo, hi]}} (one of {list(_DISTRIBUTIONS)})",
        )
    ((kind, arg),) = spec.items()
    w = f"{where}.{kind}"
    if kind not in _DISTRIBUTIONS:
        raise ScenarioError(where, kind, f"a distribution (one of {list(_DISTRIBUTIONS)})")
    if kind == "choice":
        if not isinstance(arg, list) or not arg:
            raise ScenarioError(w, arg, "a non-empty list of values")
        return {kind: [ax.check(v, f"{w}[{i}]") for i, v in enumerate(arg)]}
    allowed = {"uniform": ("float",), "loguniform": ("float",), "integers": ("int",)}[kind]
    if ax.kind not in allowed:
        fits = {
            "choice": "choice",
            "pose": "choice",
            "float": "uniform, loguniform or choice",
            "int": "integers or choice",
        }[ax.kind]
        raise ScenarioError(where, kind, f"a distribution for a {ax.kind} axis ({fits})")
    if not _finite_numbers(arg, 2):
        raise ScenarioError(w, arg, "[lo, hi], two finite numbers")
    lo, hi = arg
    if kind == "integers":
        if not all(isinstance(x, int) for x in arg):
            raise ScenarioError(w, arg, "[lo, hi], two integers")
        if lo > hi:
            raise ScenarioError(w, arg, "lo <= hi")
    elif not lo < hi:
        raise ScenarioError(w, arg, "lo < hi")
    if kind == "loguniform" and not lo > 0:
        raise ScenarioError(w, arg, "lo > 0 (log-uniform)")
    ax.check(lo, f"{w}[0]")
    ax.check(hi, f"{w}[1]")
    return {kind: [lo, hi] if kind == "integers" else [float(lo), float(hi)]}
