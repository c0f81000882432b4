"""Maps for the reports: the (varrho, eps) region of the model, the transient peak against
the observer's speed, the largest eta against a parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.design.model import (
    POLE_PATTERNS,
    _Pb,
)
from drmpc_verify.design.observer_search import (
    _place_candidate,
    _ref_speed,
)
from drmpc_verify.design.problem import (
    _build_pb,
)
from drmpc_verify.design.results import (
    _rd_key,
)
from drmpc_verify.design.solver import (
    _eta_floor,
    _param_limit,
    _Solver,
)
from drmpc_verify.errors import ScenarioError
from drmpc_verify.jsonio import jsonable
from drmpc_verify.scenario import Reading

if TYPE_CHECKING:
    from drmpc_verify.scenario import Scenario


# =========================================================================== maps
def _problem_for(
    scenario: Scenario, reading: Reading | None, *, free: bool = False
) -> tuple[_Pb, Any]:
    """The model of ``scenario`` at its own gains (``free``: everything but the weights free)."""
    from drmpc_verify.certify.conditions import analyse

    rd = reading if reading is not None else scenario.reading
    sc = scenario.with_reading(rd.tightening, rd.lambda_r, rd.compensation)
    base = analyse(sc, reading=rd)
    fx = frozenset({"weights"}) if free else frozenset({"weights", "k1", "k2", "observer"})
    pb = _build_pb(sc, rd, base, fixed=fx, bounds={}, observer_free=free)
    return pb, base


def model_margins(
    scenario: Scenario,
    *,
    reading: Reading | None = None,
    varrho: float | None = None,
    eps: float | None = None,
) -> dict[str, tuple[float, bool]]:
    """The search model's normalized margin and verdict of each condition it models.

    A float transcription of :func:`drmpc_verify.certify.conditions.analyse` at the scenario's
    gains and at ``varrho``/``eps`` (default: the scenario's; both must then be set).  Used
    to check the model against the certificate; the certificate remains the authority.

    Parameters
    ----------
    scenario : Scenario
        The design (gains ``k~1``, ``k~2``, observer, disturbance bound).
    reading : Reading, optional
        Readings (ambiguities B, C, D: tightening (26), ``lambda_r`` in ``r``, compensation) of the
        conditions; default the scenario's own.
    varrho : float, optional
        ``varrho`` (m/s); default ``scenario.varrho``.
    eps : float, optional
        Terminal-region radius ``eps`` of (28) (m); default ``scenario.eps``.

    Returns
    -------
    dict of str -> (float, bool)
        Condition id -> (normalized margin, holds).

    Raises
    ------
    ScenarioError
        If ``varrho`` or ``eps`` is neither given nor set in the scenario.
    """
    pb, _ = _problem_for(scenario, reading)
    v = varrho if varrho is not None else scenario.varrho
    e = eps if eps is not None else scenario.eps
    if v is None or e is None:
        raise ScenarioError("design.varrho/eps", (v, e), "both set (or passed as arguments)")
    prm = pb.params()
    return pb.evaluate(scenario.terminal.k1, scenario.terminal.k2, float(v), float(e), prm)


@dataclass(frozen=True, slots=True, kw_only=True)
class RegionMap:
    """The admissible region in the (varrho, eps) plane at fixed gains.

    ``margins[id]`` is the signed margin (in the condition's own units; its verdict side:
    ``>= 0`` holds) of each condition that depends on ``varrho`` or ``eps``, on the grid
    ``eps x varrho`` (shape ``(len(eps), len(varrho))``); ``admissible`` is where all of them
    and every design-independent condition hold.
    """

    varrho: np.ndarray
    eps: np.ndarray
    margins: dict[str, np.ndarray]
    admissible: np.ndarray
    point: tuple[float, float] | None
    reading: Reading
    fixed_ok: bool
    title: str

    def to_dict(self) -> dict[str, Any]:
        """The map as a JSON-safe dictionary (``design --region-map`` data).

        Returns
        -------
        dict
            The grids ``varrho`` and ``eps``, each condition's ``margins`` and the ``admissible``
            mask as nested lists, the design ``point``, the ``reading``, ``fixed_ok`` and ``title``.
        """
        return {
            "varrho": self.varrho.tolist(),
            "eps": self.eps.tolist(),
            "margins": {k: v.tolist() for k, v in self.margins.items()},
            "admissible": self.admissible.tolist(),
            "point": jsonable(self.point),
            "reading": self.reading.to_dict(),
            "fixed_ok": self.fixed_ok,
            "title": self.title,
        }


def _grid_margins(
    pb: _Pb, prm: Mapping[str, Any], k1: float, k2: float, V: np.ndarray, E: np.ndarray
) -> dict[str, np.ndarray]:
    """Verdict-side margins of the (varrho, eps)-dependent conditions on a grid (vectorised).

    The certificate's own formulas (:func:`drmpc_verify.certify.table.grid_margins`) in
    NumPy; ``lemma4`` is ``-inf`` where ``r / eps <= 0`` (no verdict: it cannot hold).
    """
    from drmpc_verify.certify.table import NUMPY_OPS, grid_margins

    fcx = pb.float_ctx(prm, math.hypot(k1, k2), min(k1, k2), ops=NUMPY_OPS)
    out = dict(grid_margins(fcx, pb.table_ids(grid=True), V, E))
    out["lemma4"] = np.where(np.isnan(out["lemma4"]), -np.inf, out["lemma4"])
    return out


def _region_window(
    pb: _Pb,
    prm: Mapping[str, Any],
    k1: float,
    k2: float,
    n: int,
    varrho_range: tuple[float, float] | None,
    eps_range: tuple[float, float] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``varrho`` and ``eps`` axes of :func:`region_map` (defaults: see its docstring)."""
    K = math.hypot(k1, k2)
    al0, al1 = pb.r_coeffs()
    if varrho_range is None:
        b = pb.bounds(np.array([0.0]), np.array([k1]), np.array([k2]), prm, None)
        lo, hi = float(b["vlo"][0]), float(min(b["vhi"][0], b["vcap"]))
        if not hi > lo:
            lo, hi = min(lo, hi), max(lo, hi)
        lo0, hi0 = max(0.0, lo - 0.4 * max(hi - lo, lo)), hi + 0.4 * max(hi - lo, 1e-3 * pb.a)
        varrho_range = (lo0, min(hi0, al0 / al1 * 0.999))
    v = np.linspace(varrho_range[0], varrho_range[1], n)
    if eps_range is None:
        rr_ = (al0 - al1 * v) / K
        beta = (pb.T - pb.delta) / pb.T
        w = 1 - beta
        eps_range = (float(np.min(rr_)) * (1 - 3 * w), float(np.max(rr_)) * (1 + w))
    e = np.linspace(max(eps_range[0], 1e-12), eps_range[1], n)
    return v, e


def _grid_free_verdicts(pb: _Pb, ev: Mapping[str, tuple[float, bool]]) -> tuple[bool, bool]:
    """``(static_ok, fixed_ok)``: the conditions that do not vary over the (varrho, eps) grid.

    ``static_ok``: Lemma 1, the DOB (14) gain bound (and, literal ``lambda_r``, Lemma 1's
    ``|vr|``); ``fixed_ok`` adds the design-independent conditions and Assumptions 1-2.
    """
    static_ok = all(
        ev[i][1]
        for i in ("lemma1.pq1", "lemma1.pq2", "lemma1.k1", "lemma1.k2", "lemma1.eq12")
        if i in ev
    )
    if "observer.dob14_error_bound" in ev:
        static_ok &= ev["observer.dob14_error_bound"][1]
    if pb.lam == "literal" and "lemma1.vr" in ev:
        static_ok &= ev["lemma1.vr"][1]
    fixed_ok = (
        static_ok
        and all(h for (_n, h) in pb.const.values())
        and all(ev[i][1] for i in pb.eta_ids() if i in ev)
    )
    return static_ok, fixed_ok


def region_map(
    scenario: Scenario,
    *,
    reading: Reading | None = None,
    n: int = 161,
    varrho_range: tuple[float, float] | None = None,
    eps_range: tuple[float, float] | None = None,
) -> RegionMap:
    """Data of the admissible (varrho, eps) region at the scenario's gains (any observer).

    The default window covers the varrho interval that the conditions allow (with 40 %
    context) and the band ``eps in [r (T-delta)/T, r)`` over it.

    Parameters
    ----------
    scenario : Scenario
        The design; its gains ``k~1``, ``k~2`` and observer are kept fixed.
    reading : Reading, optional
        Readings (ambiguities B, C, D: tightening (26), ``lambda_r`` in ``r``, compensation) of the
        conditions; default the scenario's own.
    n : int, optional
        Grid points along each axis (161 by default).
    varrho_range : (float, float), optional
        ``varrho`` window (m/s); default the admissible interval with 40 % context.
    eps_range : (float, float), optional
        ``eps`` window (m); default around the band ``[r (T - delta)/T, r)`` of Lemma 3 (2) and
        (28) over the ``varrho`` window.

    Returns
    -------
    RegionMap

    Notes
    -----
    Implements the sets of Lemma 3 (1)-(2), Lemma 4, (28), Theorem 1 and Remark 2 in the
    (varrho, eps) plane; the boundaries are the verdict boundaries of the certificate's
    conditions (float model, see :func:`model_margins`).
    """
    pb, base = _problem_for(scenario, reading)
    prm = pb.params()
    k1, k2 = scenario.terminal.k1, scenario.terminal.k2
    v, e = _region_window(pb, prm, k1, k2, n, varrho_range, eps_range)
    V, E = np.meshgrid(v, e)
    margins = _grid_margins(pb, prm, k1, k2, V, E)
    static_ok, fixed_ok = _grid_free_verdicts(
        pb, pb.evaluate(k1, k2, float(v[0]), float(e[-1]), prm)
    )
    adm = np.ones(V.shape, dtype=bool) & static_ok
    from drmpc_verify.certify.table import FORMULAS

    for cid, m in margins.items():
        adm &= (m > 0) if FORMULAS[cid][1] else (m >= 0)
    pt = (
        (float(scenario.varrho), float(scenario.eps))
        if scenario.varrho is not None and scenario.eps is not None
        else None
    )
    rd = Reading(tightening=pb.tight, lambda_r=pb.lam, compensation=pb.comp)
    return RegionMap(
        varrho=v,
        eps=e,
        margins=margins,
        admissible=adm,
        point=pt,
        reading=rd,
        fixed_ok=bool(fixed_ok),
        title=f"{scenario.name}: k1 = {k1:.4g}, k2 = {k2:.4g}, reading {_rd_key(rd)}",
    )


def _axes(ax: Any, figsize: tuple[float, float]) -> tuple[Any, Any]:
    """``(matplotlib, ax)``: the given axes, or those of a new figure (Agg backend)."""
    from drmpc_verify._extras import require

    matplotlib = require("matplotlib", "the design figures")
    if ax is None:
        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        _fig, ax = plt.subplots(figsize=figsize)
    return matplotlib, ax


def _hline(ax: Any, y: float, label: str, *, color: str = "k", linestyle: str = "--") -> None:
    """A labelled horizontal reference line (a declared bound, a lower limit)."""
    ax.axhline(y, color=color, linestyle=linestyle, linewidth=1, label=label)


def _finish(ax: Any, xlabel: str, ylabel: str, title: str) -> Any:
    """Axis labels, a small title and legend, a light grid; returns ``ax``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    return ax


def plot_region_map(rm: RegionMap, ax: Any = None) -> Any:
    """Plot a :class:`RegionMap`: admissible region shaded, each condition's boundary labelled.

    Parameters
    ----------
    rm : RegionMap
        The data, from :func:`region_map`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; default a new figure (Agg backend). Needs the ``report`` extra
        (matplotlib).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn into (``varrho`` in m/s on x, ``eps`` in m on y, the design as a star).
    """
    matplotlib, ax = _axes(ax, (7.5, 5.5))
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    V, E = np.meshgrid(rm.varrho, rm.eps)
    if rm.admissible.any():
        ax.contourf(V, E, rm.admissible.astype(float), levels=[0.5, 1.5], colors=["#b9e3b0"])
    lab = "admissible" + ("" if rm.fixed_ok else " (design-independent conditions fail)")
    handles: list[Any] = [Patch(color="#b9e3b0", label=lab)]
    cmap = matplotlib.colormaps["tab10"]
    for i, (cid, m) in enumerate(sorted(rm.margins.items())):
        m = np.where(np.isfinite(m), m, -1.0)
        if not (np.nanmin(m) < 0 < np.nanmax(m)):
            continue
        col = cmap(i % 10)
        cs = ax.contour(V, E, m, levels=[0.0], colors=[col], linewidths=1.4)
        try:
            ax.clabel(cs, fmt={0.0: cid}, fontsize=7, inline=True)
        except (ValueError, IndexError):
            pass
        handles.append(Line2D([], [], color=col, label=f"{cid} = 0"))
    if rm.point is not None:
        ax.plot(*rm.point, marker="*", color="k", markersize=12, linestyle="none")
        handles.append(
            Line2D([], [], marker="*", color="k", linestyle="none", label="design (varrho, eps)")
        )
    ax.set_xlabel("varrho: bound on the DOB estimation error [m/s]")
    ax.set_ylabel("eps: terminal-region radius [m]")
    ax.set_title(rm.title, fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="best")
    return ax


@dataclass(frozen=True, slots=True, kw_only=True)
class PeakMap:
    """Certified transient peak of DOB (19) against the pole-scaling factor, per pole pattern."""

    scales: np.ndarray
    patterns: dict[str, dict[str, np.ndarray]]  # name -> lower, upper, decay
    reference_speed: float
    scenario_scale: float | None
    title: str

    def to_dict(self) -> dict[str, Any]:
        """The peak map as a JSON-safe dictionary.

        Returns
        -------
        dict
            ``scales``, per pattern the ``lower``/``upper`` peak enclosures and ``decay`` rates
            (NaN where no gain was placed, under the package's JSON rule), ``reference_speed``,
            ``scenario_scale`` and ``title``.
        """
        return {
            "scales": self.scales.tolist(),
            "patterns": {
                k: {kk: jsonable(vv.tolist()) for kk, vv in v.items()}
                for k, v in self.patterns.items()
            },
            "reference_speed": self.reference_speed,
            "scenario_scale": self.scenario_scale,
            "title": self.title,
        }


def peak_map(
    scenario: Scenario,
    *,
    patterns: Sequence[str] | None = None,
    scales: Sequence[float] | None = None,
    rtol: float = 1e-6,
    progress: Callable[[str], None] | None = None,
) -> PeakMap:
    """Certified ``sup_t ||e^{(W-LC)t}||`` of placed DOB (19) gains against the pole scaling.

    Parameters
    ----------
    scenario : Scenario
        A DOB (19) scenario (its exosystem (18) and poles).
    patterns : sequence of str, optional
        Pole patterns of :data:`POLE_PATTERNS` (default all; ``"scenario"`` only when the
        scenario has poles).
    scales : sequence of float, optional
        Pole-scaling factors (default 25 factors from 1/8 to 8, geometric); scale 1 is the mean
        ``|pole|`` of the scenario's poles.
    rtol, progress : optional
        As in :func:`~drmpc_verify.design.observer_search.place_search`.

    Returns
    -------
    PeakMap

    Raises
    ------
    ScenarioError
        If the scenario's observer is DOB (14) (its error system (15) is scalar).

    Notes
    -----
    Implements the transient term of Theorem 1 (2) against observer speed; every value is
    a :func:`~drmpc_verify.rigorous.transient.transient_peak` enclosure.
    """
    if not scenario.observer.type.applies("theorem1.2"):
        raise ScenarioError(
            "observer.type",
            scenario.observer.kind,
            "dob19 (the DOB (14) error system is scalar; its peak is 1)",
            "(22)",
        )
    scales_a = np.asarray(list(scales) if scales is not None else np.geomspace(0.125, 8.0, 25))
    pats = (
        list(patterns)
        if patterns is not None
        else [p for p in POLE_PATTERNS if p != "scenario" or scenario.observer.poles]
    )
    out: dict[str, dict[str, np.ndarray]] = {}
    for pat in pats:
        lo, hi, dec = [], [], []
        for i, s in enumerate(scales_a):
            if progress:
                progress(f"peak map: {pat} {i + 1}/{len(scales_a)}")
            c = _place_candidate(scenario, pat, float(s), rtol)
            lo.append(c.peak_lower if c else math.nan)
            hi.append(c.peak_upper if c else math.nan)
            dec.append(c.decay_rate if c else math.nan)
        out[pat] = {"lower": np.array(lo), "upper": np.array(hi), "decay": np.array(dec)}
    return PeakMap(
        scales=scales_a,
        patterns=out,
        reference_speed=_ref_speed(scenario),
        scenario_scale=1.0 if scenario.observer.poles else None,
        title=f"{scenario.name}: certified transient peak of W - LC",
    )


def plot_peak_map(pm: PeakMap, ax: Any = None) -> Any:
    """Plot a :class:`PeakMap` (log-log), with the lower limit 1 attained by ``L = lambda C^T``.

    Parameters
    ----------
    pm : PeakMap
        The data, from :func:`peak_map`.
    ax : matplotlib.axes.Axes, optional
        As in :func:`plot_region_map`.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn into (scaling factor on x, ``sup_t ||e^{(W-LC)t}||`` of (32) on y).
    """
    _mpl, ax = _axes(ax, (7, 4.5))
    for pat, d in pm.patterns.items():
        ax.fill_between(pm.scales, d["lower"], d["upper"], alpha=0.3)
        ax.loglog(pm.scales, d["upper"], marker=".", label=f"{pat} poles (certified enclosure)")
    _hline(ax, 1.0, "lower limit 1 (attained by L = lambda C^T, dissipative)")
    if pm.scenario_scale is not None and "scenario" in pm.patterns:
        d = pm.patterns["scenario"]
        j = int(np.argmin(np.abs(np.log(pm.scales / pm.scenario_scale))))
        ax.plot(
            pm.scales[j],
            d["upper"][j],
            marker="*",
            color="k",
            markersize=11,
            linestyle="none",
            label="scenario's poles",
        )
    return _finish(
        ax,
        f"pole-scaling factor s [-] (mean |pole| = s x {pm.reference_speed:.3g} 1/s)",
        "sup_t ||exp((W - LC) t)||_2 [-]",
        pm.title,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class EtaMap:
    """Largest disturbance bound eta with a certified design, against observer speed."""

    speeds: np.ndarray
    speed_label: str
    series: dict[str, np.ndarray]  # name -> eta_max (nan: no eta)
    eta_declared: float
    disturbance_sup: float | None
    reading: Reading
    title: str

    def to_dict(self) -> dict[str, Any]:
        """The eta map as a JSON-safe dictionary.

        Returns
        -------
        dict
            ``speeds``, ``speed_label``, per series the largest ``eta`` (NaN: none, under the
            package's JSON rule), ``eta_declared``, ``disturbance_sup``, ``reading`` and ``title``.
        """
        return {
            "speeds": self.speeds.tolist(),
            "speed_label": self.speed_label,
            "series": {k: jsonable(v.tolist()) for k, v in self.series.items()},
            "eta_declared": self.eta_declared,
            "disturbance_sup": self.disturbance_sup,
            "reading": self.reading.to_dict(),
            "title": self.title,
        }


def _eta_sup(pb: _Pb) -> float:
    """The model's largest eta with a certified design (NaN: none), as ``max-eta`` finds it."""
    sup, _, _ = _param_limit(_Solver(pb), pb.params(), "eta", _eta_floor(pb), pb.a, rounds=2)
    return math.nan if sup is None else sup


def _eta_over_gains(
    pb: _Pb, speeds: np.ndarray, progress: Callable[[str], None] | None
) -> np.ndarray:
    """Theorem 1 (1): the largest eta per observer gain ``L1`` of (15)."""
    vals = []
    for i, L1 in enumerate(speeds):
        if progress:
            progress(f"eta map: L1 {i + 1}/{len(speeds)}")
        pb.L1 = float(L1)
        vals.append(_eta_sup(pb))
    return np.array(vals)


def _eta_over_peaks(
    pb: _Pb, pm: PeakMap, progress: Callable[[str], None] | None
) -> dict[str, np.ndarray]:
    """Theorem 1 (2): the largest eta per pole pattern and scale, at its certified peak (32)."""
    series: dict[str, np.ndarray] = {}
    for pat, d in pm.patterns.items():
        vals = []
        for i, pk in enumerate(d["upper"]):
            if progress:
                progress(f"eta map: {pat} {i + 1}/{len(pm.scales)}")
            if not math.isfinite(pk):
                vals.append(math.nan)
                continue
            pb.peak = float(pk)
            vals.append(_eta_sup(pb))
        series[f"{pat} poles"] = np.array(vals)
    return series


def eta_map(
    scenario: Scenario,
    *,
    reading: Reading | None = None,
    patterns: Sequence[str] | None = None,
    scales: Sequence[float] | None = None,
    L1s: Sequence[float] | None = None,
    peaks: PeakMap | None = None,
    progress: Callable[[str], None] | None = None,
) -> EtaMap:
    """Largest eta for which a certified design exists (gains, varrho, eps free) per observer speed.

    DOB (19): per pole pattern and pole-scaling factor, with the certified peak of that
    gain (``peaks`` may pass a :class:`PeakMap` to reuse).  DOB (14): per gain ``L1``
    (``sup|d_v'|/L1 <= eta`` then bounds eta from below).

    Parameters
    ----------
    scenario : Scenario
        The design to start from (robot, reference, weights, horizon, observer type).
    reading : Reading, optional
        Readings (ambiguities B, C, D: tightening (26), ``lambda_r`` in ``r``, compensation) of the
        conditions; default the scenario's own.
    patterns : sequence of str, optional
        DOB (19): pole patterns, as :func:`peak_map`.
    scales : sequence of float, optional
        DOB (19): pole-scaling factors, as :func:`peak_map`.
    L1s : sequence of float, optional
        DOB (14): observer gains ``L1`` of (16) (1/s); default the scenario's ``L1`` times 21
        factors from 1/32 to 8.
    peaks : PeakMap, optional
        DOB (19): a peak map of the same patterns and scales, to reuse.
    progress : callable, optional
        Called with a one-line text before each evaluation (the progress lines of ``design``).

    Returns
    -------
    EtaMap
        ``eta_max`` (m/s) per observer speed.

    Notes
    -----
    Implements the bisection on eta of ``max-eta`` (Theorem 1 with Lemmas 3-4, (15), (32)).
    """
    pb, _base = _problem_for(scenario, reading, free=True)
    rd = Reading(tightening=pb.tight, lambda_r=pb.lam, compensation=pb.comp)
    if scenario.observer.type.applies("theorem1.1"):  # the scalar gain L1 of (15)
        speeds = np.asarray(
            list(L1s)
            if L1s is not None
            else float(scenario.observer.L1 or math.nan) * np.geomspace(1 / 32, 8, 21)
        )
        series = {scenario.observer.type.title: _eta_over_gains(pb, speeds, progress)}
        label = "observer gain L1 [1/s] (error pole of (15) at -L1)"
    else:
        pm = (
            peaks
            if peaks is not None
            else peak_map(scenario, patterns=patterns, scales=scales, progress=progress)
        )
        speeds = pm.scales
        series = _eta_over_peaks(pb, pm, progress)
        label = f"pole-scaling factor s [-] (mean |pole| = s x {pm.reference_speed:.3g} 1/s)"
    return EtaMap(
        speeds=np.asarray(speeds, dtype=float),
        speed_label=label,
        series=series,
        eta_declared=float(scenario.disturbance.eta),
        disturbance_sup=pb.S,
        reading=rd,
        title=f"{scenario.name}: admissible eta, reading {_rd_key(rd)}",
    )


def plot_eta_map(em: EtaMap, ax: Any = None) -> Any:
    """Plot an :class:`EtaMap` with the declared eta and the true ``sup|d_v|``.

    Parameters
    ----------
    em : EtaMap
        The data, from :func:`eta_map`.
    ax : matplotlib.axes.Axes, optional
        As in :func:`plot_region_map`.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn into (observer speed on x, the largest ``eta`` of Assumption 1 in m/s on
        y).
    """
    _mpl, ax = _axes(ax, (7, 4.5))
    for name, vals in em.series.items():
        ax.semilogx(em.speeds, vals, marker=".", label=f"eta_max, {name}")
    _hline(ax, em.eta_declared, f"declared eta = {em.eta_declared:.4g} m/s")
    if em.disturbance_sup is not None:
        _hline(
            ax,
            em.disturbance_sup,
            f"true sup|d_v| = {em.disturbance_sup:.5g} m/s",
            color="r",
            linestyle=":",
        )
    return _finish(ax, em.speed_label, "largest eta with a certified design [m/s]", em.title)
