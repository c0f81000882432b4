"""Results of the design search: :class:`DesignResult` and :class:`Infeasibility`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from drmpc_verify.design.observer_search import (
    ObserverCandidate,
)
from drmpc_verify.jsonio import jsonable
from drmpc_verify.scenario import Reading

if TYPE_CHECKING:
    from drmpc_verify.certify.certificate import Certificate
    from drmpc_verify.scenario import Scenario


# =========================================================================== results
def _rd_key(rd: Reading) -> str:
    return f"{rd.tightening}/{rd.lambda_r}"


def _round_up(x: float, sig: int = 4) -> float:
    """``x`` rounded up to ``sig`` significant digits (a readable value that is >= x)."""
    if not (x > 0 and math.isfinite(x)):
        return x
    e = math.floor(math.log10(x)) - sig + 1
    m = 10.0**e
    y = math.ceil(x / m * (1 - 1e-15)) * m
    y = float(f"{y:.{sig + 2}g}")
    while y < x:
        y = float(f"{y + m:.{sig + 2}g}")
    return y


@dataclass(frozen=True, slots=True, kw_only=True)
class Infeasibility:
    """Why no design certifies, computed on the certificate's conditions (never guessed).

    Attributes
    ----------
    reading : Reading
    summary : str
        One paragraph built from the fields below.
    fixed_failures : tuple of dict
        Conditions that fail whatever the decision variables (``id``, ``verdict``, ``lhs``,
        ``rhs``, ``margin``, ``needs``).
    conflicts : tuple of dict
        Sets of design-dependent conditions that no choice of the decision variables
        satisfies together: ``conditions``, ``best_min_margin`` (the largest smallest
        normalized margin of the set, < 0), ``needs`` (each member's own requirement on
        ``varrho`` over all gains, ``[lo, hi]``), ``gap`` (in ``varrho``, m/s, when the
        requirements are disjoint intervals), ``kind`` (``single``, ``pair``,
        ``irreducible``).
    critical : dict
        For ``eta``, the initial observer error ``e0``, ``delta`` (at fixed ``T``) and ``T``
        (at fixed ``delta``): the current value, the set of values for which a design
        certifies (``feasible``, by bisection on the certificate's conditions) and text.
    readings : dict
        For each of the four readings: the best smallest design-dependent margin and whether
        a design certifies with every condition (``certifies``).
    repair : dict or None
        A verified repair when only design-independent conditions fail: the change (e.g. of
        ``disturbance.eta``), the re-certified verdict and margin of the resulting design,
        and that design's scenario.
    mismatch : tuple of str
        Conditions the certificate finds failing although the search's model says they
        hold, or that the model treats as design-independent but that held for the scenario
        as given (e.g. an equation-consistency check with an absolute tolerance that a much
        larger observer gain exceeds).  Reported rather than hidden.
    """

    reading: Reading
    summary: str
    fixed_failures: tuple[dict[str, Any], ...] = ()
    conflicts: tuple[dict[str, Any], ...] = ()
    critical: dict[str, dict[str, Any]] = field(default_factory=dict)
    readings: dict[str, dict[str, Any]] = field(default_factory=dict)
    repair: dict[str, Any] | None = None
    mismatch: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The explanation as a JSON-safe dictionary (``design --json`` when no design certifies).

        Returns
        -------
        dict
            ``reading``, ``summary``, ``fixed_failures``, ``conflicts``, ``critical``, ``readings``,
            the ``repair`` (its scenario as :meth:`Scenario.to_dict`) and ``mismatch``.
        """
        rep = None
        if self.repair is not None:
            rep = {
                k: (v.to_dict() if k == "scenario" else jsonable(v)) for k, v in self.repair.items()
            }
        return {
            "reading": self.reading.to_dict(),
            "summary": self.summary,
            "fixed_failures": jsonable(list(self.fixed_failures)),
            "conflicts": jsonable(list(self.conflicts)),
            "critical": jsonable(self.critical),
            "readings": jsonable(self.readings),
            "repair": rep,
            "mismatch": list(self.mismatch),
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class DesignResult:
    """Result of :func:`design`.

    Attributes
    ----------
    objective, observer_method : str
    reading : Reading
        The reading the design was made (and certified) under; recorded in ``scenario``.
    fixed : tuple of str
        Decision variables kept at the scenario's values.
    requested : dict
        The options and the scenario's own values of the decision variables.
    design : dict
        The chosen values (``k1``, ``k2``, ``P``, ``Q``, ``L1`` or ``L``, ``poles``,
        ``varrho``, ``eps``, and ``eta`` for ``max-eta``) and which of them changed.
    scenario : Scenario
        The chosen design, with ``design.varrho``, ``design.eps``, ``[reading]`` and, for
        DOB (19), ``observer.L`` set explicitly.
    certificate : Certificate
        :func:`~drmpc_verify.certify.certificate.certify` of ``scenario`` (re-certified).
    certificate_verdict : str
        ``certificate.verdict``; ``success`` is ``certificate_verdict == "holds"``.
    min_normalized_margin : float
        ``certificate.analysis.min_normalized_margin`` (over every condition).
    binding_conditions : tuple of str
        ``certificate.analysis.binding_conditions()``.
    design_margin : float
        The search's smallest normalized margin over the conditions that depend on the
        decision variables (the first stage of ``margin_profile``).
    margin_profile : tuple of dict
        Leximin stages: ``level`` and the ``binding`` conditions that cannot rise above it
        without lowering an earlier stage.  The first stage is the max-margin optimum.
    eta_max : float or None
        ``max-eta``: the supremum of the disturbance bound for which a certified design
        exists (``scenario`` uses ``eta_design``, just below it); for ``max-margin`` the same
        supremum when it was computed for the explanation, else None.
    transient_peak : dict or None
        DOB (19): the certified enclosure of ``sup_t ||e^{(W-LC)t}||`` of the chosen gain.
    observer_candidates : tuple of ObserverCandidate
        DOB (19) gains considered (peak against speed: the trade-off data).
    infeasibility : Infeasibility or None
        Set when ``success`` is False.
    """

    objective: str
    observer_method: str
    reading: Reading
    fixed: tuple[str, ...]
    requested: dict[str, Any]
    design: dict[str, Any]
    scenario: Scenario
    certificate: Certificate
    certificate_verdict: str
    success: bool
    min_normalized_margin: float
    binding_conditions: tuple[str, ...]
    design_margin: float
    margin_profile: tuple[dict[str, Any], ...]
    eta_max: float | None
    eta_design: float | None
    transient_peak: dict[str, Any] | None
    observer_candidates: tuple[ObserverCandidate, ...]
    infeasibility: Infeasibility | None
    tradeoffs: dict[str, Any]
    notes: tuple[str, ...] = ()

    def to_dict(self, *, include_certificate: bool = True) -> dict[str, Any]:
        """JSON-safe dict (``allow_nan=False`` compatible)."""
        d = {
            "objective": self.objective,
            "observer_method": self.observer_method,
            "reading": self.reading.to_dict(),
            "fixed": list(self.fixed),
            "success": self.success,
            "certificate_verdict": self.certificate_verdict,
            "min_normalized_margin": jsonable(self.min_normalized_margin),
            "binding_conditions": list(self.binding_conditions),
            "design_margin": jsonable(self.design_margin),
            "margin_profile": jsonable(list(self.margin_profile)),
            "design": jsonable(self.design),
            "requested": jsonable(self.requested),
            "eta_max": jsonable(self.eta_max),
            "eta_design": jsonable(self.eta_design),
            "transient_peak": jsonable(self.transient_peak),
            "observer_candidates": [c.to_dict() for c in self.observer_candidates],
            "infeasibility": None if self.infeasibility is None else self.infeasibility.to_dict(),
            "tradeoffs": jsonable(self.tradeoffs),
            "notes": list(self.notes),
            "scenario": self.scenario.to_dict(),
        }
        if include_certificate:
            d["certificate"] = self.certificate.to_dict()
        return d

    def to_markdown(self) -> str:
        """Short human-readable report."""
        d = self.design
        ok = "certified" if self.success else "no certified design"
        lines = [
            f"# Design: `{self.scenario.name}`",
            "",
            f"**{ok}** — objective `{self.objective}`, reading "
            f"`{_rd_key(self.reading)}`, observer method `{self.observer_method}`; "
            f"certificate verdict `{self.certificate_verdict}`.",
            "",
            f"- smallest normalized margin (certificate): {_fmtf(self.min_normalized_margin)}"
            f" — binding: {', '.join(f'`{b}`' for b in self.binding_conditions) or '—'}",
            f"- smallest normalized margin of the design-dependent conditions: "
            f"{_fmtf(self.design_margin)}",
        ]
        for i, st in enumerate(self.margin_profile, 1):
            lines.append(
                f"  - stage {i}: {_fmtf(st['level'])} — "
                f"{', '.join(f'`{b}`' for b in st['binding'])}"
            )
        if self.eta_max is not None:
            lines.append(
                f"- eta_max (largest eta with a certified design): "
                f"{_fmtf(self.eta_max)} m/s"
                + (
                    f"; design uses eta = {_fmtf(self.eta_design)}"
                    if self.eta_design is not None
                    else ""
                )
            )
        if self.transient_peak is not None:
            tp = self.transient_peak
            lines.append(
                f"- transient peak sup||e^(W-LC)t||: [{_fmtf(tp['lower'])}, "
                f"{_fmtf(tp['upper'])}] (certified)"
            )
        lines += ["", "| variable | chosen | scenario |", "|---|---|---|"]
        req = self.requested.get("values", {})
        for k, v in d.items():
            if k in ("changed",):
                continue
            lines.append(f"| `{k}` | {_fmtv(v)} | {_fmtv(req.get(k))} |")
        if self.infeasibility is not None:
            lines += ["", "## Why no design certifies", "", self.infeasibility.summary]
        if self.notes:
            lines += ["", "Notes:", ""] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"


def _fmtf(x: Any) -> str:
    if x is None:
        return "—"
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    return f"{x:.6g}"


def _fmtv(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmtv(x) for x in v) + "]"
    if isinstance(v, complex):
        return f"{v.real:.6g}{v.imag:+.6g}j"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
