"""One design under each compensation reading (ambiguity D), side by side, for the reports.

Columns: *as printed* (the conditions the paper states, ``source == "paper"``, under the
continuous compensation its proofs assume), ``continuous`` (every condition the proofs need),
``held`` (Algorithm 1, step 4; adds the repaired conditions of
``docs/derivations/held-compensation.md``) and, for an observer with an exosystem (DOB (19)),
``predictive``.  Each cell is the verdict and the normalized margin of the certificate
computed under that reading; the sets of ``varrho`` and the ultimate radius of Theorem 2 under
held follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from drmpc_verify.certify.certificate import Certificate, certify
from drmpc_verify.scenario import Reading

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario

__all__ = ["CompensationComparison", "compare_compensations"]


@dataclass(frozen=True, slots=True, kw_only=True)
class CompensationComparison:
    """Certificates of one design under each compensation reading.

    Attributes
    ----------
    columns : tuple of str
        ``"as printed"``, ``"continuous"``, ``"held"`` and, where it applies, ``"predictive"``.
    certificates : dict of str -> Certificate
        Per compensation reading (``"as printed"`` reads the ``"continuous"`` certificate).
    """

    scenario_name: str
    reading: Reading
    columns: tuple[str, ...]
    certificates: dict[str, Certificate]

    def _cert(self, col: str) -> Certificate:
        return self.certificates["continuous" if col == "as printed" else col]

    def verdict(self, col: str) -> str:
        """Overall verdict of a column (as printed: the worst of the paper's own conditions)."""
        c = self._cert(col)
        if col != "as printed":
            return c.verdict
        from drmpc_verify.certify.records import worst_verdict

        return worst_verdict([x.verdict for x in c.conditions if x.source == "paper"])

    def rows(self) -> list[list[str]]:
        """One row per condition that depends on ``varrho``/``eps`` or is repaired:
        ``[id, source, cell per column]``; a cell is ``verdict (normalized margin)`` or ``—``."""
        ids: list[str] = []
        src: dict[str, str] = {}
        for col in self.columns:
            for x in self._cert(col).conditions:
                if x.depends_on and x.id not in src:
                    ids.append(x.id)
                    src[x.id] = x.source
        out = []
        for cid in ids:
            row = [cid, src[cid]]
            for col in self.columns:
                if col == "as printed" and src[cid] != "paper":
                    row.append("—")
                    continue
                try:
                    x = self._cert(col).condition(cid)
                except KeyError:
                    row.append("—")
                    continue
                row.append(f"{x.verdict} ({x.normalized_margin:.3g})")
            out.append(row)
        return out

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per column: verdict, the varrho set, and (held) the certified ultimate radii."""
        out: dict[str, dict[str, Any]] = {}
        for col in self.columns:
            an = self._cert(col).analysis
            q = an.quantities
            out[col] = {
                "verdict": self.verdict(col),
                "varrho_set": an.feasible_varrho_paper
                if col == "as printed"
                else an.feasible_varrho,
                "radius": q["theorem2_held_radius"].upper if "theorem2_held_radius" in q else None,
                "radius_limit": q["theorem2_held_radius_limit"].upper
                if "theorem2_held_radius_limit" in q
                else None,
            }
        return out


def compare_compensations(
    scenario: Scenario, *, tightening: str | None = None, lambda_r: str | None = None
) -> CompensationComparison:
    """Certify ``scenario`` under each compensation reading (the other readings as given).

    Notes
    -----
    Implements the side-by-side view of issue 10 (as printed / continuous / held /
    predictive) over Lemmas 3-4, Theorem 1, Remark 2 and the repaired conditions.
    """
    rd = scenario.reading
    tg = tightening or rd.tightening
    lm = lambda_r or rd.lambda_r
    comps = ["continuous", "held"]
    if "predictive" in scenario.observer.type.compensations:
        comps.append("predictive")
    certs = {
        c: certify(scenario, reading=Reading(tightening=tg, lambda_r=lm, compensation=c))
        for c in comps
    }
    return CompensationComparison(
        scenario_name=scenario.name,
        reading=Reading(tightening=tg, lambda_r=lm),
        columns=("as printed", *comps),
        certificates=certs,
    )
