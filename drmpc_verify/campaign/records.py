"""Records of a campaign directory read back: the results table, the per-monitor summary,
the outputs (results.parquet/.csv, summary.json/.md, failures/ and errors/ replays)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drmpc_verify.campaign.spec import (
    CSV_MAX_ROWS,
    DEFAULT_TASK,
    MANIFEST_SCHEMA,
    RECORD_SCHEMA,
    SUMMARY_SCHEMA,
    _canon,
    _task_scenario,
)
from drmpc_verify.errors import ScenarioError
from drmpc_verify.scenario import Scenario

__all__ = [
    "CampaignResults",
    "comparable",
    "flat_row",
    "load_campaign",
    "summarize",
    "summary_markdown",
]


def _read_record(path: Path) -> dict[str, Any] | None:
    """The record at ``path``, or None when it is missing or not a valid record."""
    return _record_state(path)[1]


def _record_state(path: Path) -> tuple[str, dict[str, Any] | None, str]:
    """``("missing" | "ok" | "corrupt", record or None, why corrupt)`` of one task record.

    A record is corrupt when its file exists but is empty or truncated, not JSON, of
    another schema or of another task; a resumed campaign re-runs it and says so.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return "missing", None, ""
    except (OSError, UnicodeDecodeError) as exc:
        return "corrupt", None, f"unreadable ({exc})"
    try:
        rec = json.loads(text)
    except ValueError:
        return "corrupt", None, "empty" if not text.strip() else "truncated or not JSON"
    if not isinstance(rec, dict) or rec.get("schema") != RECORD_SCHEMA:
        return "corrupt", None, f"not a {RECORD_SCHEMA} record"
    if rec.get("task_id") != path.stem or rec.get("status") not in ("ok", "failed"):
        return "corrupt", None, "the record of another task, or without a status"
    return "ok", rec, ""


def comparable(record: Mapping[str, Any]) -> dict[str, Any]:
    """A record without its wall-clock part (``timing``): what two executors must agree on."""
    return {k: v for k, v in record.items() if k != "timing"}


def _cell(v: Any) -> Any:
    """A table cell: lists and dicts as JSON text; ``"inf"``/``"nan"`` back to floats."""
    from drmpc_verify.jsonio import decode_float

    return _canon(v) if isinstance(v, (list, dict)) else decode_float(v)


def flat_row(rec: Mapping[str, Any]) -> dict[str, Any]:
    """One table row: ``task_id, status, verdict, seed, param.*, derived.*, summary.*,
    monitor.<name>.verdict / .worst_margin, error, timing.*`` (lists and dicts as JSON text).

    Parameters
    ----------
    rec : mapping
        One task record (``tasks/<id>.json``, as read back).

    Returns
    -------
    dict
        Column name -> cell value (``None``, number, string).
    """
    row: dict[str, Any] = {
        "task_id": rec["task_id"],
        "status": rec["status"],
        "verdict": rec.get("verdict"),
        "seed": rec["seed"],
    }
    for k, v in rec["params"].items():
        row[f"param.{k}"] = _cell(v)
    for k, v in (rec.get("derived") or {}).items():
        row[f"derived.{k}"] = _cell(v)
    for k, v in (rec.get("summary") or {}).items():
        row[f"summary.{k}"] = _cell(v)
    for name, m in (rec.get("monitors") or {}).items():
        row[f"monitor.{name}.verdict"] = m.get("verdict")
        row[f"monitor.{name}.worst_margin"] = _cell(m.get("worst_margin"))
    err = rec.get("error")
    row["error"] = f"{err['type']}: {err['message']}" if err else None
    for k, v in (rec.get("timing") or {}).items():
        row[f"timing.{k}"] = _cell(v)
    return row


def _per_monitor(ok: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per monitor over the completed records: runs, holds / fails / inconclusive, the fraction
    held and the worst run (a failing verdict first, then the smallest worst margin)."""
    from drmpc_verify.jsonio import decode_float

    mons: dict[str, dict[str, Any]] = {}
    for r in ok:
        for mname, m in r["monitors"].items():
            s = mons.setdefault(
                mname, {"runs": 0, "holds": 0, "fails": 0, "inconclusive": 0, "worst": None}
            )
            s["runs"] += 1
            v = m.get("verdict")
            s[v if v in ("holds", "fails") else "inconclusive"] += 1
            margin = m.get("worst_margin")
            fm = decode_float(margin)
            key = (v != "fails", math.inf if fm is None or fm != fm else fm)
            w = s["worst"]
            if w is None or key < w["_key"]:
                s["worst"] = {
                    "_key": key,
                    "task_id": r["task_id"],
                    "verdict": v,
                    "worst_margin": margin,
                    "params": r["params"],
                    "seed": r["seed"],
                }
    for s in mons.values():
        s["held_fraction"] = s["holds"] / s["runs"] if s["runs"] else None
        if s["worst"] is not None:
            s["worst"].pop("_key")
    return mons


def summarize(
    records: Sequence[Mapping[str, Any]], total: int | None = None, name: str = ""
) -> dict[str, Any]:
    """Per monitor: runs, holds / fails / inconclusive, the fraction held and the worst case.

    Margins are compared after :func:`drmpc_verify.jsonio.decode_float` (``"-inf"`` is the
    worst, a missing or ``"nan"`` margin comes last).

    The fraction is over the runs that completed (``status == "ok"``); tasks that raised are
    counted apart (``failed``).  The worst case is the run with the smallest worst margin (a
    failing verdict first), with its parameters.

    Parameters
    ----------
    records : sequence of mapping
        The task records present.
    total : int, optional
        Number of tasks of the campaign (default ``len(records)``: a complete campaign).
    name : str, optional
        The campaign's name, written into the summary.

    Returns
    -------
    dict
        The summary (``schema`` :data:`SUMMARY_SCHEMA`): counts, verdicts, per-monitor figures,
        failing and failed tasks with their replay files.
    """
    total = len(records) if total is None else total
    ok = [r for r in records if r["status"] == "ok"]
    mons = _per_monitor(ok)
    failing = [r for r in ok if r.get("verdict") == "fails"]
    return {
        "schema": SUMMARY_SCHEMA,
        "campaign": name,
        "total": total,
        "done": len(records),
        "missing": total - len(records),
        "complete": len(records) == total,
        "ok": len(ok),
        "failed": len(records) - len(ok),
        "verdicts": {
            v: sum(r.get("verdict") == v for r in ok) for v in ("holds", "fails", "inconclusive")
        },
        "monitors": {k: mons[k] for k in sorted(mons)},
        "failing_tasks": [
            {
                "task_id": r["task_id"],
                "params": r["params"],
                "monitors": sorted(
                    k for k, m in r["monitors"].items() if m.get("verdict") == "fails"
                ),
                "replay": f"failures/{r['task_id']}.toml",
            }
            for r in failing
        ],
        "failed_tasks": [
            {
                "task_id": r["task_id"],
                "params": r["params"],
                "error": f"{r['error']['type']}: {r['error']['message']}",
                "replay": f"errors/{r['task_id']}.toml",
            }
            for r in records
            if r["status"] != "ok"
        ],
    }


def _fmt(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def summary_markdown(summary: Mapping[str, Any]) -> str:
    """A short Markdown page of :func:`summarize`.

    Parameters
    ----------
    summary : mapping
        The output of :func:`summarize` (or :meth:`CampaignResults.summary`).

    Returns
    -------
    str
        The page: the counts, one table row per monitor (held fraction, worst margin and its
        task) and the failing tasks with their replay command.
    """
    s = summary
    missing = (
        "" if s["complete"] else (f", {s['missing']} missing: run the campaign again to resume")
    )
    out = [
        f"# Campaign {s['campaign']}",
        "",
        f"{s['done']} of {s['total']} runs done ({s['ok']} completed, {s['failed']} raised"
        f"{missing}); {s['verdicts']['holds']} hold every monitor, "
        f"{s['verdicts']['fails']} fail one.",
        "",
    ]
    if s["monitors"]:
        out += [
            "| monitor | held | runs | fails | inconclusive | worst margin | worst task "
            "| its parameters |",
            "|---|---:|---:|---:|---:|---:|---|---|",
        ]
        for name, m in s["monitors"].items():
            w = m["worst"] or {}
            params = ", ".join(f"{k}={_fmt(v)}" for k, v in (w.get("params") or {}).items())
            frac = "-" if m["held_fraction"] is None else f"{100 * m['held_fraction']:.1f}%"
            out.append(
                f"| {name} | {frac} | {m['runs']} | {m['fails']} | {m['inconclusive']} | "
                f"{_fmt(w.get('worst_margin'))} ({w.get('verdict', '-')}) | "
                f"`{w.get('task_id', '-')}` | {params} |"
            )
        out.append("")
    if s["failing_tasks"]:
        out += [
            f"Runs failing a monitor ({len(s['failing_tasks'])}; replay with "
            "`drmpc-verify simulate --scenario DIR/failures/<task>.toml`):",
            "",
        ]
        out += [f"- `{t['task_id']}`: {', '.join(t['monitors'])}" for t in s["failing_tasks"][:20]]
        if len(s["failing_tasks"]) > 20:
            out.append(f"- ... and {len(s['failing_tasks']) - 20} more (summary.json)")
        out.append("")
    if s["failed_tasks"]:
        out += [f"Runs that raised ({len(s['failed_tasks'])}):", ""]
        out += [f"- `{t['task_id']}`: {t['error'][:200]}" for t in s["failed_tasks"][:20]]
        out.append("")
    return "\n".join(out)


def _arrow_table(rows: Sequence[Mapping[str, Any]]) -> Any:
    from drmpc_verify._extras import require

    pa = require("pyarrow", "the campaign results table")

    cols: dict[str, list[Any]] = {}
    for r in rows:
        for k in r:
            cols.setdefault(k, [])
    arrays = {}
    for k in cols:
        vals = [r.get(k) for r in rows]
        try:
            arrays[k] = pa.array(vals)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: keep them readable
            arrays[k] = pa.array(
                [None if v is None else _canon(v) if not isinstance(v, str) else v for v in vals],
                type=pa.string(),
            )
        if pa.types.is_null(arrays[k].type):
            arrays[k] = arrays[k].cast(pa.string())
    return pa.table(arrays)


@dataclass(frozen=True, slots=True, kw_only=True)
class CampaignResults:
    """A campaign directory read back (:func:`load_campaign`).

    Attributes
    ----------
    records : tuple of dict
        The records present, in task order (JSON dicts, see the module docstring).
    missing : tuple of str
        Ids of the campaign's tasks without a record (an interrupted campaign).
    manifest : dict
        ``campaign.json``: the normalised campaign, the base scenario and every task.
    """

    directory: Path
    manifest: dict[str, Any]
    records: tuple[dict[str, Any], ...]
    missing: tuple[str, ...]

    @property
    def name(self) -> str:
        """The campaign's name (from ``campaign.json``)."""
        return self.manifest["campaign"]["name"]

    @property
    def complete(self) -> bool:
        """Whether every task of the campaign has a record (nothing :attr:`missing`)."""
        return not self.missing

    def rows(self) -> list[dict[str, Any]]:
        """The results table as a list of flat dicts (:func:`flat_row`), one per record."""
        return [flat_row(r) for r in self.records]

    def table(self) -> Any:
        """The results table as a ``pyarrow.Table``."""
        return _arrow_table(self.rows())

    def to_pandas(self) -> Any:
        """The results table as a ``pandas.DataFrame``, one row per record (the columns of
        ``results.parquet``).  Needs pandas (the ``campaign`` extra)."""
        from drmpc_verify._extras import require

        require("pandas", "CampaignResults.to_pandas()")
        return self.table().to_pandas()

    def summary(self) -> dict[str, Any]:
        """:func:`summarize` of the records, over all the campaign's tasks.

        Returns
        -------
        dict
        """
        return summarize(self.records, total=len(self.manifest["tasks"]), name=self.name)

    def record(self, task_id: str) -> dict[str, Any]:
        """The record of one task.

        Parameters
        ----------
        task_id : str
            The task's id.

        Returns
        -------
        dict
            The record as stored in ``tasks/<task_id>.json``.

        Raises
        ------
        KeyError
            If the task has no record.
        """
        for r in self.records:
            if r["task_id"] == task_id:
                return r
        raise KeyError(task_id)

    def scenario(self, task_id: str) -> Scenario:
        """The task's scenario (simulation.duration = the task's duration), rebuilt."""
        for t in self.manifest["tasks"]:
            if t["task_id"] == task_id:
                return _task_scenario(
                    self.manifest["base_scenario"], t["params"], t["seed"], task_id, self.name
                )
        raise KeyError(task_id)


def load_campaign(directory: str | Path) -> CampaignResults:
    """Read a campaign directory (complete or interrupted) written by :func:`run_campaign`.

    For notebooks::

        res = load_campaign("campaign-dob19-frequency")
        res.rows()       # list of flat dicts, one per run
        res.table()      # the same as a pyarrow.Table
        res.to_pandas()  # the same as a pandas.DataFrame (the campaign extra)
        res.summary()    # per monitor: fraction held, worst case and its parameters
        res.scenario(res.records[0]["task_id"])   # a run's Scenario, to replay it
    """
    d = Path(directory)
    try:
        manifest = json.loads((d / "campaign.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ScenarioError(
            "campaign directory", str(d), f"a directory written by `drmpc-verify campaign` ({exc})"
        ) from None
    if not isinstance(manifest, dict) or manifest.get("schema") != MANIFEST_SCHEMA:
        raise ScenarioError("campaign directory", str(d), f"a {MANIFEST_SCHEMA} manifest")
    records, missing = [], []
    for t in manifest["tasks"]:
        rec = _read_record(d / "tasks" / f"{t['task_id']}.json")
        if rec is None:
            missing.append(t["task_id"])
        else:
            records.append(rec)
    return CampaignResults(
        directory=d, manifest=manifest, records=tuple(records), missing=tuple(missing)
    )


def _replay_toml(res: CampaignResults, rec: Mapping[str, Any], why: str) -> str:
    sc = res.scenario(rec["task_id"])
    p = rec["params"]
    camp = res.manifest["campaign"]
    extra = ""
    if camp.get("solver"):
        extra += f" --solver {camp['solver']}"
    if camp.get("task") == DEFAULT_TASK and "settling_time" in camp.get("task_options", {}):
        extra += f" --settling-time {camp['task_options']['settling_time']!r}"
    head = [
        f"# drmpc-verify campaign {res.name!r}, task {rec['task_id']}: {why}",
        f"# parameters: {_canon(p)}; seed {rec['seed']}",
        f"# replay: drmpc-verify simulate --scenario <this file> "
        f"--controller {p['controller']} --duration {p['duration']!r}{extra}",
    ]
    return "\n".join(head) + "\n" + sc.to_toml()


def write_outputs(res: CampaignResults) -> None:
    """results.parquet (+ .csv when small), summary.json / .md, failures/ and errors/ replays."""
    from drmpc_verify._extras import require

    pacsv = require("pyarrow.csv", "the campaign results table")
    pq = require("pyarrow.parquet", "the campaign results table")

    from drmpc_verify.io import atomic_write_bytes, atomic_write_text

    d = res.directory
    table = res.table()
    import io as _io

    buf = _io.BytesIO()
    pq.write_table(table, buf)
    atomic_write_bytes(d / "results.parquet", buf.getvalue())
    if table.num_rows <= CSV_MAX_ROWS:
        buf = _io.BytesIO()
        pacsv.write_csv(table, buf)
        atomic_write_bytes(d / "results.csv", buf.getvalue())
    else:
        (d / "results.csv").unlink(missing_ok=True)
    summary = res.summary()
    atomic_write_text(d / "summary.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")
    atomic_write_text(d / "summary.md", summary_markdown(summary))
    for sub, recs, why in (
        (
            "failures",
            [r for r in res.records if r.get("verdict") == "fails"],
            lambda r: (
                "fails monitor(s) "
                + ", ".join(
                    sorted(k for k, m in r["monitors"].items() if m.get("verdict") == "fails")
                )
            ),
        ),
        (
            "errors",
            [r for r in res.records if r["status"] != "ok"],
            lambda r: f"raised {r['error']['type']}: {r['error']['message'][:200]}",
        ),
    ):
        folder = d / sub
        keep = {f"{r['task_id']}.toml" for r in recs}
        if folder.exists():
            for f in folder.glob("*.toml"):
                if f.name not in keep:
                    f.unlink()
        for r in recs:
            atomic_write_text(
                folder / f"{r['task_id']}.toml", _replay_toml(res, r, why(r).replace("\n", " "))
            )
