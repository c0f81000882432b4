"""Feasibility certificates: every offline condition of one design, as JSON and Markdown.

The JSON is a public contract (``schema_version`` below); scripts parse it.
It is deterministic: the same scenario, reading and overrides give
byte-identical output (no timestamps, no machine-dependent fields).

Schema (version 1.1)
--------------------
``schema_version``, ``tool`` (name, version), ``input_hash`` (SHA-256 of the
canonical JSON of scenario, reading and overrides), ``scenario`` (full echo),
``reading`` (``tightening``, ``lambda_r``, ``compensation``), ``varrho`` / ``eps`` (value and
source), ``quantities`` (name -> ``{value, lower, upper, reference, note}``),
``conditions`` (list of ``{id, reference, statement, relation, lhs, rhs,
margin, margin_lower, margin_upper, normalized_margin, strict, verdict,
source, depends_on, note, in_objective, method, float_tol}``), ``checks`` (informational
findings about printed numbers; not part of the verdict), ``feasible_varrho``,
``feasible_varrho_paper``, ``varrho_sets``, ``witness_varrho``, ``conflicts``,
``feasible_eps``, ``counts`` and ``verdict`` (the worst verdict of the conditions that
enter it, see below).
Non-finite numbers are written as the strings ``"inf"``, ``"-inf"``, ``"nan"``.

Version 1.1 (issue #11) adds ``method`` and ``float_tol`` to every condition and check.
``method = "rigorous"``: ``[margin_lower, margin_upper]`` encloses the exact margin,
computed in ball arithmetic from the scenario's floats taken as exact (conversions such
as cos -> sin phases, ``W - L C`` and the observer gain included); ``float_tol`` is null.
``method = "float"``: a floating-point check (the AD consistency residuals
``consistency.*``, ``observer.printed_gain_poles``) with tolerance ``float_tol``; it
carries no enclosure (``margin_lower = "-inf"``, ``margin_upper = "inf"``; ``margin`` is
the float value) and can only be ``fails`` (float margin below ``-float_tol``) or
``inconclusive``: only rigorous margins yield ``holds``.  A float check enters
``verdict`` only when it fails.  ``lemma1.eq12`` and ``observer.detectable`` became
rigorous in 1.1.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

from drmpc_verify.certify.conditions import Analysis, analyse
from drmpc_verify.jsonio import jsonable_float
from drmpc_verify.scenario import Reading, Scenario

__all__ = ["SCHEMA_VERSION", "Certificate", "certify"]

SCHEMA_VERSION = "1.1"


def _input_hash(sc: Scenario, reading: Reading, varrho: float | None, eps: float | None) -> str:
    blob = json.dumps(
        {"scenario": sc.to_dict(), "reading": reading.to_dict(), "varrho": varrho, "eps": eps},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True, slots=True, kw_only=True)
class Certificate:
    """A certificate: the :class:`~drmpc_verify.certify.conditions.Analysis` of one design plus provenance."""

    analysis: Analysis
    input_hash: str

    @property
    def verdict(self) -> str:
        """The overall verdict, ``holds`` / ``fails`` / ``inconclusive`` (the analysis's).

        ``holds`` only when every condition's ball-arithmetic margin enclosure is on the right side
        of zero; a float check can make it ``fails``, never ``holds``.
        """
        return self.analysis.verdict

    @property
    def conditions(self):
        """Every condition of the analysis (tuple of :class:`ConditionCheck`), static ones first."""
        return self.analysis.conditions

    def condition(self, cid: str):
        """The :class:`ConditionCheck` with id ``cid`` (e.g. ``"lemma3.1"``, as in the table).

        ``cid`` as in :meth:`Analysis.condition`; a ``KeyError`` if no condition has that id.
        """
        return self.analysis.condition(cid)

    def to_dict(self) -> dict[str, Any]:
        """The certificate as a JSON-safe dictionary (schema :data:`SCHEMA_VERSION`).

        Returns
        -------
        dict
            Tool and version, ``input_hash``, the scenario and reading, ``varrho`` and ``eps`` with
            their sources, the quantities, conditions and checks, the feasible sets, the binding
            conditions, the verdict counts and the verdict.  Non-finite numbers are the strings
            ``"inf"``, ``"-inf"``, ``"nan"``.
        """
        from drmpc_verify import __version__

        an = self.analysis
        counts = {
            v: sum(1 for c in an.conditions if c.verdict == v)
            for v in ("holds", "fails", "inconclusive")
        }
        return {
            "schema_version": SCHEMA_VERSION,
            "tool": {"name": "drmpc_verify", "version": __version__},
            "input_hash": self.input_hash,
            "scenario": an.scenario.to_dict(),
            "reading": an.reading.to_dict(),
            "varrho": {"value": an.varrho, "source": an.varrho_source},
            "eps": {"value": an.eps, "source": an.eps_source},
            "quantities": {k: v.to_dict() for k, v in an.quantities.items()},
            "conditions": [c.to_dict() for c in an.conditions],
            "checks": [c.to_dict() for c in an.checks],
            "feasible_varrho": an.feasible_varrho,
            "feasible_varrho_paper": an.feasible_varrho_paper,
            "varrho_sets": an.varrho_sets,
            "witness_varrho": an.witness_varrho,
            "conflicts": an.conflicts,
            "feasible_eps": an.feasible_eps,
            "min_normalized_margin": jsonable_float(an.min_normalized_margin),
            "binding_conditions": an.binding_conditions(),
            "counts": counts,
            "verdict": an.verdict,
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as JSON text (indent 2, no NaN literals, final newline).

        Returns
        -------
        str
            What ``certify --format json`` writes.
        """
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    def to_markdown(self) -> str:
        """The certificate as a Markdown page (:func:`render_markdown` of :meth:`to_dict`).

        Returns
        -------
        str
            Same content as the JSON: verdict, readings, the table of conditions, the feasible sets.
        """
        return render_markdown(self.to_dict())


def certify(
    scenario: Scenario,
    *,
    reading: Reading | None = None,
    varrho: float | None = None,
    eps: float | None = None,
) -> Certificate:
    """Certify one design: evaluate every offline condition (see :func:`~drmpc_verify.certify.conditions.analyse`).

    Parameters
    ----------
    scenario : Scenario
        The design (robot, reference, weights, terminal gains, horizon, observer, disturbance).
    reading : Reading, optional
        Readings of ambiguities B-D (tightening (26), ``lambda_r`` in ``r``, compensation);
        default ``scenario.reading``.
    varrho : float, optional
        Design bound ``varrho`` on the DOB estimation error (m/s), in ``[0, a)``; default the
        scenario's, else the witness (see :func:`analyse`).
    eps : float, optional
        Terminal-region radius ``eps`` of (28) (m), ``> 0``; default the scenario's, else the
        witness.

    Returns
    -------
    Certificate
        The analysis and the hash of its inputs.

    Raises
    ------
    ScenarioError, OptionError
        On an invalid reading, ``varrho`` or ``eps``.

    Examples
    --------
    >>> from drmpc_verify import preset
    >>> cert = certify(preset("paper-dob14"))
    >>> cert.verdict in ("holds", "fails", "inconclusive")
    True
    """
    rd = reading or scenario.reading
    an = analyse(scenario, reading=rd, varrho=varrho, eps=eps)
    return Certificate(analysis=an, input_hash=_input_hash(scenario, rd, varrho, eps))


# --------------------------------------------------------------------------- markdown
def _fmt(x: Any) -> str:
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, (int, float)):
        if x == 0:
            return "0"
        ax = abs(x)
        if 1e-3 <= ax < 1e4:
            return f"{x:.6g}"
        return f"{x:.4e}"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    return str(x)


def _intervals(xs: list[list[float]]) -> str:
    if not xs:
        return "∅ (empty)"
    return " ∪ ".join(f"[{a:.6g}, {b:.6g}]" for a, b in xs)


#: Verdict words of the Markdown tables: words, not emoji (which render as empty boxes without an
#: emoji font); ``fails`` in bold and ``inconclusive`` in italics so that they stand out.
_MARK = {"holds": "holds", "fails": "**fails**", "inconclusive": "*inconclusive*"}


def render_markdown(d: dict[str, Any]) -> str:
    """Markdown rendering of a certificate dict (same content as the JSON): the header, the
    conditions with their notes, the sets of ``varrho`` and ``eps``, the quantities and the
    checks of printed numbers, one helper per section."""
    lines = _md_header(d)
    for section in (_md_conditions, _md_sets, _md_quantities, _md_checks):
        lines += section(d)
    return "\n".join(lines) + "\n"


def _md_header(d: dict[str, Any]) -> list[str]:
    """Title, verdict, reading, observer and the legend of the conditions table."""
    sc = d["scenario"]
    return [
        f"# Feasibility certificate: `{sc['name']}`",
        "",
        f"**Verdict: {d['verdict']}** — {d['counts']['holds']} hold, "
        f"{d['counts']['fails']} fail, {d['counts']['inconclusive']} inconclusive.",
        "",
        f"- Reading: tightening = `{d['reading']['tightening']}` (ambiguity B), "
        f"lambda_r = `{d['reading']['lambda_r']}` (ambiguity C), "
        f"compensation = `{d['reading'].get('compensation', 'held')}` (ambiguity D)",
        f"- Observer: `{sc['observer']['type']}`; varrho = {_fmt(d['varrho']['value'])} "
        f"({d['varrho']['source']}); eps = {_fmt(d['eps']['value'])} ({d['eps']['source']})",
        f"- Tool {d['tool']['name']} {d['tool']['version']}, schema {d['schema_version']}, "
        f"input hash `{d['input_hash'][:16]}…`",
        "",
        "Margins are guaranteed enclosures (ball arithmetic); `holds` means the whole enclosure "
        "is on the right side of zero. *source* `proof` marks obligations the paper's proofs use "
        "without stating them; `repaired` the conditions that replace a proof step for the "
        "held compensation of Algorithm 1 (docs/derivations/held-compensation.md). Conditions marked *(float)* are floating-point checks with a "
        "tolerance: no enclosure, never `holds`, counted in the verdict only when they fail.",
        "",
        "## Conditions",
        "",
        "| id | reference | statement | lhs | rhs | margin [lower, upper] | normalized | source | verdict |",
        "|---|---|---|---|---|---|---|---|---|",
    ]


def _md_conditions(d: dict[str, Any]) -> list[str]:
    """The rows of the conditions table and the notes under it."""
    lines: list[str] = []
    for c in d["conditions"]:
        stmt = c["statement"].replace("|", "\\|")
        lines.append(
            f"| `{c['id']}` | {c['reference']} | {stmt} | {_fmt(c['lhs'])} | {_fmt(c['rhs'])} | "
            + (
                f"{_fmt(c['margin'])} (float, tol {_fmt(c['float_tol'])}) | "
                if c.get("method") == "float"
                else f"{_fmt(c['margin'])} [{_fmt(c['margin_lower'])}, {_fmt(c['margin_upper'])}] | "
            )
            + f"{_fmt(c['normalized_margin'])} | {c['source']} | {_MARK[c['verdict']]} |"
        )
    notes = [c for c in d["conditions"] if c.get("note")]
    if notes:
        lines += ["", "Notes:", ""]
        for c in notes:
            lines.append(f"- `{c['id']}`: {c['note']}")
    return lines


def _md_sets(d: dict[str, Any]) -> list[str]:
    """The feasible sets of ``varrho`` and ``eps``, each condition's own set, the conflicts."""
    lines: list[str] = []
    lines += [
        "",
        "## The sets of varrho and eps",
        "",
        f"- varrho where every varrho-dependent condition holds: "
        f"{_intervals(d['feasible_varrho'])}",
        f"- the same for the conditions the paper states: {_intervals(d['feasible_varrho_paper'])}",
        f"- witness varrho (largest smallest normalized margin): {_fmt(d['witness_varrho'])}",
        f"- eps where every eps-dependent condition holds at this varrho: "
        f"{_intervals(d['feasible_eps'])}",
        "",
        "| condition | its own varrho set |",
        "|---|---|",
    ]
    for k, v in d["varrho_sets"].items():
        lines.append(f"| `{k}` | {_intervals(v)} |")
    if d["conflicts"]:
        lines += ["", "Conflicts (conditions whose varrho sets are disjoint):", ""]
        for cf in d["conflicts"]:
            gap = cf.get("gap")
            lines.append(
                f"- {' vs '.join('`' + x + '`' for x in cf['conditions'])}"
                + (f": gap {_fmt(gap)}" if gap is not None else "")
                + (f" ({cf['note']})" if cf.get("note") else "")
            )
    return lines


def _md_quantities(d: dict[str, Any]) -> list[str]:
    """The quantities table (value, enclosure, reference)."""
    lines: list[str] = []
    lines += [
        "",
        "## Quantities",
        "",
        "| name | value | enclosure | reference | note |",
        "|---|---|---|---|---|",
    ]
    for k, q in d["quantities"].items():
        enc = (
            "—"
            if q["lower"] is None and q["upper"] is None
            else f"[{_fmt(q['lower'])}, {_fmt(q['upper'])}]"
        )
        lines.append(
            f"| `{k}` | {_fmt(q['value'])} | {enc} | {q['reference']} | "
            f"{q['note'].replace('|', '/')} |"
        )
    return lines


def _md_checks(d: dict[str, Any]) -> list[str]:
    """The informational checks of printed numbers (not in the verdict)."""
    lines: list[str] = []
    if d["checks"]:
        lines += [
            "",
            "## Checks of printed numbers (informational, not in the verdict)",
            "",
            "| id | statement | lhs | rhs | margin | verdict | note |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in d["checks"]:
            lines.append(
                f"| `{c['id']}` | {c['statement']} | {_fmt(c['lhs'])} | {_fmt(c['rhs'])} | "
                f"{_fmt(c['margin'])} | {_MARK[c['verdict']]} | {c['note']} |"
            )
    return lines
