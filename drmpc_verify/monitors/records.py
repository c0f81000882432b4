"""Records of the monitors: :class:`MonitorTrace` (one monitor over a run) and
:class:`MonitorReport` (all of them), their JSON form and storage next to a result."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.arrays import readonly as _ro
from drmpc_verify.jsonio import decode_float, jsonable, jsonable_float

if TYPE_CHECKING:
    pass

__all__ = ["MonitorTrace", "MonitorReport", "load_report", "report_path_for"]


# --------------------------------------------------------------------------- records


def _unjf(x: Any) -> float:
    """Back from :func:`~drmpc_verify.jsonio.jsonable_float`: ``None`` (absent) is NaN; ``"inf"``/``"-inf"``/``"nan"`` floats."""
    return math.nan if x is None else float(decode_float(x))


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorTrace:
    """One monitor over a run: a margin per sampling instant.

    Attributes
    ----------
    name, reference, statement : str
        Identifier, paper reference and the inequality in words.
    kind : {"theorem", "proof", "claim", "repaired", "stronger"}
        ``theorem``: a conclusion the paper states; ``proof``: an intermediate
        inequality of a proof; ``claim``: a claim of the text (Remark 2);
        ``stronger``: a belief stronger than anything the paper proves.
    t : (n,) ndarray
        Times at which the monitor was evaluated (``NaN`` margins: not evaluated).
    margin : (n,) ndarray
        ``rhs - lhs`` of the inequality; holds where ``margin >= -tol``.
    tol : (n,) ndarray
        Tolerance per instant (numerical, see the module notes).
    lhs, rhs : (n,) ndarray
        The two sides (``margin = rhs - lhs``).
    strict : bool
        For strict claims, ``margin > tol`` is required (``margin <= tol`` fails).
    ever_failed : bool
    first_failure_time : float or None
    worst_margin : float
        Smallest margin (``NaN`` when never evaluated); ``worst_time`` its time.
    hypothesis : str
        Set when an implementation effect broke a hypothesis of the inequality at or before
        its first failure (:mod:`drmpc_verify.sim.hypotheses`); the verdict is then
        ``hypothesis-violated`` instead of ``fails``.
    """

    name: str
    reference: str
    statement: str
    kind: str
    t: np.ndarray
    margin: np.ndarray
    tol: np.ndarray
    lhs: np.ndarray
    rhs: np.ndarray
    strict: bool = False
    note: str = ""
    ever_failed: bool = False
    first_failure_time: float | None = None
    worst_margin: float = math.nan
    worst_time: float | None = None
    n_evaluated: int = 0
    hypothesis: str = ""

    @classmethod
    def build(
        cls,
        *,
        name: str,
        reference: str,
        statement: str,
        kind: str,
        t: Any,
        lhs: Any,
        rhs: Any,
        tol: Any = 0.0,
        strict: bool = False,
        note: str = "",
        hypothesis: str = "",
    ) -> MonitorTrace:
        """Build a trace from the two sides; margins, failures and the worst case are derived."""
        t = np.asarray(t, dtype=float).reshape(-1)
        lhs = np.broadcast_to(np.asarray(lhs, dtype=float), t.shape)
        rhs = np.broadcast_to(np.asarray(rhs, dtype=float), t.shape)
        tol = np.broadcast_to(np.asarray(tol, dtype=float), t.shape)
        margin = rhs - lhs
        ok = np.isfinite(margin)
        failed = ok & ((margin <= tol) if strict else (margin < -tol))
        ever = bool(failed.any())
        first = float(t[np.argmax(failed)]) if ever else None
        if ok.any():
            idx = np.where(ok)[0]
            j = idx[int(np.argmin(margin[idx]))]
            worst, wt = float(margin[j]), float(t[j])
        else:
            worst, wt = math.nan, None
        return cls(
            name=name,
            reference=reference,
            statement=statement,
            kind=kind,
            t=_ro(t),
            margin=_ro(margin),
            tol=_ro(tol),
            lhs=_ro(lhs),
            rhs=_ro(rhs),
            strict=strict,
            note=note,
            ever_failed=ever,
            first_failure_time=first,
            worst_margin=worst,
            worst_time=wt,
            n_evaluated=int(ok.sum()),
            hypothesis=hypothesis,
        )

    @property
    def failed(self) -> np.ndarray:
        """(n,) bool: where the monitor failed."""
        ok = np.isfinite(self.margin)
        if self.strict:
            return ok & (self.margin <= self.tol)
        return ok & (self.margin < -self.tol)

    @property
    def verdict(self) -> str:
        """``fails`` if it ever failed, ``holds`` if evaluated and never failed, else
        ``inconclusive``."""
        if self.ever_failed:
            # an implementation effect broke a hypothesis of the inequality before it failed
            # (drmpc_verify.sim.hypotheses): not a refutation of the paper
            return "hypothesis-violated" if self.hypothesis else "fails"
        return "holds" if self.n_evaluated else "inconclusive"

    def summary(self) -> dict[str, Any]:
        """The trace's verdict and worst case, without the series (JSON-safe).

        Returns
        -------
        dict
            ``verdict``, ``ever_failed``, ``first_failure_time``, ``worst_margin``, ``worst_time``,
            ``n_evaluated``, ``n_failed``, ``kind``, ``reference`` (and ``hypothesis`` when one was
            broken).
        """
        extra = {"hypothesis": self.hypothesis} if self.hypothesis else {}
        return {
            **extra,
            "verdict": self.verdict,
            "ever_failed": self.ever_failed,
            "first_failure_time": jsonable_float(self.first_failure_time),
            "worst_margin": jsonable_float(self.worst_margin),
            "worst_time": jsonable_float(self.worst_time),
            "n_evaluated": self.n_evaluated,
            "n_failed": int(self.failed.sum()),
            "kind": self.kind,
            "reference": self.reference,
        }

    def to_dict(self) -> dict[str, Any]:
        """The whole trace as a JSON-safe dictionary (inverse of :meth:`from_dict`).

        Returns
        -------
        dict
            The descriptive fields, the series ``t``, ``margin``, ``tol``, ``lhs``, ``rhs``
            (non-finite numbers under the package's one JSON rule) and :meth:`summary`.
        """
        return {
            "name": self.name,
            "reference": self.reference,
            "statement": self.statement,
            "kind": self.kind,
            "strict": self.strict,
            "note": self.note,
            "t": [jsonable_float(x) for x in self.t],
            "margin": [jsonable_float(x) for x in self.margin],
            "tol": [jsonable_float(x) for x in self.tol],
            "lhs": [jsonable_float(x) for x in self.lhs],
            "rhs": [jsonable_float(x) for x in self.rhs],
            **self.summary(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> MonitorTrace:
        """Rebuild a trace from :meth:`to_dict`'s output (margins and verdict recomputed).

        Parameters
        ----------
        d : mapping
            A dictionary as written by :meth:`to_dict`.

        Returns
        -------
        MonitorTrace
        """
        return cls.build(
            name=d["name"],
            reference=d["reference"],
            statement=d["statement"],
            kind=d["kind"],
            t=[_unjf(x) for x in d["t"]],
            lhs=[_unjf(x) for x in d["lhs"]],
            rhs=[_unjf(x) for x in d["rhs"]],
            tol=[_unjf(x) for x in d["tol"]],
            strict=bool(d.get("strict", False)),
            note=d.get("note", ""),
            hypothesis=d.get("hypothesis", ""),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorReport:
    """All monitors of one run.

    Attributes
    ----------
    traces : dict of str -> MonitorTrace
        In a fixed order (see the module docstring for the names).
    settings : dict
        Constants and readings used: ``varrho``, ``eps``, ``r``, ``q_reading``,
        ``q2``, tolerances, the scenario digest.
    series : dict of str -> (n,) ndarray
        Auxiliary per-step series (``t``, ``p_norm``, ``V``, ``V_exact``,
        ``quad_err``, ``I_e``, ``rhs49``, ...).
    """

    traces: dict[str, MonitorTrace]
    settings: dict[str, Any] = field(default_factory=dict)
    series: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> MonitorTrace:
        try:
            return self.traces[name]
        except KeyError:
            raise KeyError(f"no monitor {name!r}; available: {sorted(self.traces)}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.traces

    @property
    def names(self) -> list[str]:
        """Names of the monitors, in the report's fixed order."""
        return list(self.traces)

    def failed(self, kinds: Sequence[str] | None = None) -> list[str]:
        """Names of the monitors that ever failed (optionally only of the given kinds)."""
        return [
            n
            for n, tr in self.traces.items()
            if tr.ever_failed and (kinds is None or tr.kind in kinds)
        ]

    def summary(self) -> dict[str, Any]:
        """Which monitors ever failed, first when, and by how much (JSON-safe)."""
        failed = self.failed()
        return {
            "failed": failed,
            "first_failure": {n: jsonable_float(self.traces[n].first_failure_time) for n in failed},
            "worst_margin": {n: jsonable_float(self.traces[n].worst_margin) for n in self.traces},
            "monitors": {n: tr.summary() for n, tr in self.traces.items()},
        }

    def summary_text(self) -> str:
        """A short human-readable table of the summary."""
        lines = [f"{'monitor':<30} {'kind':<9} {'failed':<7} {'first t':>9} {'worst margin':>14}"]
        for n, tr in self.traces.items():
            ft = "-" if tr.first_failure_time is None else f"{tr.first_failure_time:.3f}"
            wm = "n/a" if math.isnan(tr.worst_margin) else f"{tr.worst_margin:.4g}"
            lines.append(
                f"{n:<30} {tr.kind:<9} {'YES' if tr.ever_failed else 'no':<7} {ft:>9} {wm:>14}"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The report as a JSON-safe dictionary (schema ``drmpc_verify.monitors/1``).

        Returns
        -------
        dict
            ``schema``, ``settings``, :meth:`summary`, every trace's :meth:`MonitorTrace.to_dict` and
            the auxiliary ``series`` as lists.
        """
        return {
            "schema": "drmpc_verify.monitors/1",
            "settings": jsonable(self.settings),
            "summary": self.summary(),
            "traces": {n: tr.to_dict() for n, tr in self.traces.items()},
            "series": {
                k: [jsonable_float(x) for x in np.asarray(v, dtype=float).reshape(-1)]
                for k, v in self.series.items()
            },
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text (indent 1, no NaN literals, final newline).

        Returns
        -------
        str
        """
        return json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n"

    def save(self, path: str | Path) -> Path:
        """Write :meth:`to_json` atomically; returns the path."""
        from drmpc_verify.io import atomic_write_text

        atomic_write_text(path, self.to_json())
        return Path(path)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> MonitorReport:
        """Rebuild a report from :meth:`to_dict`'s output (as read by :func:`load_report`).

        Parameters
        ----------
        d : mapping
            A dictionary as written by :meth:`to_dict`; ``settings`` and ``series`` are optional.

        Returns
        -------
        MonitorReport
        """
        traces = {n: MonitorTrace.from_dict(t) for n, t in d["traces"].items()}
        series = {k: _ro([_unjf(x) for x in v]) for k, v in d.get("series", {}).items()}
        return cls(traces=traces, settings=dict(d.get("settings", {})), series=series)


def report_path_for(result_path: str | Path) -> Path:
    """Where a report is stored next to a saved simulation result: ``<result>.monitors.json``.

    Parameters
    ----------
    result_path : str or Path
        Path of the saved :class:`drmpc_verify.sim.SimulationResult`.

    Returns
    -------
    Path
        ``result_path`` with ``.monitors.json`` appended to its name.
    """
    p = Path(result_path)
    return p.with_name(p.name + ".monitors.json")


def load_report(path: str | Path) -> MonitorReport:
    """Read a report written by :meth:`MonitorReport.save`.

    Parameters
    ----------
    path : str or Path
        The report's JSON file.

    Returns
    -------
    MonitorReport

    Raises
    ------
    ScenarioError
        If the file cannot be read or is not JSON.
    """
    from drmpc_verify.errors import ScenarioError

    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ScenarioError("monitor report", str(p), f"a readable JSON report ({exc})") from None
    return MonitorReport.from_dict(d)
