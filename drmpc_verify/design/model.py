"""The float model of the certificate's conditions used by the design search (``_Pb``):
for fixed terminal gains each condition is a closed-form bound on ``varrho`` or on ``u = eps/r``
(module docstring of :mod:`drmpc_verify.design.search`), and ``evaluate`` gives every
modelled condition at one point.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.paper.observers import observer_type
from drmpc_verify.scenario import Reading

if TYPE_CHECKING:
    pass


OBJECTIVES = ("max-margin", "max-eta")
OBSERVER_METHODS = ("place", "lmi", "both")
#: Names accepted by ``fixed=``: decision variables kept at the scenario's values.
FIXABLE = ("k1", "k2", "terminal", "weights", "observer", "varrho", "eps")
#: Pole patterns of the ``"place"`` search (each normalised to mean pole modulus 1).
POLE_PATTERNS = ("scenario", "butterworth", "real")

_SQRT2 = math.sqrt(2.0)
_NBIS = 42  # bisection steps on the level t (2^-41: ~5e-13 on the normalized margins)
_LEVEL_TOL = 1e-9  # a model level below this is not counted as "certifies"


# =========================================================================== helpers


def _phi(t: Any) -> Any:
    """Ratio threshold ``rhs/lhs >= phi(t)`` equivalent to ``normalized margin >= t``."""
    t = np.asarray(t, dtype=float)
    return np.where(t >= 0, 1.0 / np.maximum(1.0 - t, 1e-300), 1.0 + t)


def _psi(x: Any) -> Any:
    """Normalized margin of a condition ``lhs <= rhs`` with ratio ``x = rhs/lhs > 0``."""
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(x >= 1, 1.0 - 1.0 / x, x - 1.0)


def _nm(lhs: Any, rhs: Any, margin: Any) -> Any:
    """The certificate's normalized margin ``margin / max(|lhs|, |rhs|)`` (``margin`` if both 0)."""
    lhs, rhs, margin = (np.asarray(z, dtype=float) for z in (lhs, rhs, margin))
    scale = np.maximum(np.abs(lhs), np.abs(rhs))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(scale > 0, margin / np.where(scale > 0, scale, 1.0), margin)


def _gain_roots(p: Any, q: Any) -> tuple[Any, Any, Any]:
    """Lemma 1's open interval ``(lo, hi)`` for ``k`` and the discriminant ``1 - 4pq``."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    disc = 1.0 - 4.0 * p * q
    sq = np.sqrt(np.maximum(disc, 0.0))
    return 2.0 * q / (1.0 + sq), (1.0 + sq) / (2.0 * p), disc


def _axis_terms(p: Any, q: Any, k: Any) -> dict[str, Any]:
    """Normalized margins of ``lemma1.pq``, ``lemma1.k`` and one axis' part of ``lemma1.eq12``."""
    p, q, k = np.broadcast_arrays(*(np.asarray(z, dtype=float) for z in (p, q, k)))
    pq = p * q
    lo, hi, disc = _gain_roots(p, q)
    dl, dh = k - lo, hi - k
    m = np.minimum(dl, dh)
    near = np.where(dl < dh, lo, hi)
    nm_in = m / np.maximum(k, near)
    val = -(p * k * k - k + q)
    nm_out = val / np.maximum(p * k * k + q, k)
    h = p * k * k - k + q
    return {
        "pq": (0.25 - pq) / np.maximum(pq, 0.25),
        "k": np.where(disc > 0, nm_in, nm_out),
        "eq12": np.where(h < 0, 1.0, np.where(h == 0, 0.0, -1.0)),
    }


def _progress_none(msg: str) -> None:  # pragma: no cover - trivial
    return None


class _Levels:
    """The level ``t`` of :meth:`_Pb.bounds`, per condition: active?, its level, its ratio."""

    __slots__ = ("t", "active", "floors")

    def __init__(self, t: Any, active: set[str] | None, floors: Mapping[str, float] | None):
        self.t = np.asarray(t, dtype=float)
        self.active = active
        self.floors = floors or {}

    def on(self, cid: str) -> bool:
        """Whether ``cid`` is among the active conditions (None: all)."""
        return True if self.active is None else cid in self.active

    def lev(self, cid: str) -> Any:
        """The level of ``cid``: ``t``, or its own floor."""
        f = self.floors.get(cid)
        return self.t if f is None else np.full(np.shape(self.t), f)

    def rr(self, cid: str) -> tuple[Any, Any, Any]:
        """``(phi(level), phi > 0, phi where positive else 1)`` of ``cid``."""
        r_ = _phi(self.lev(cid))
        pos_ = r_ > 0
        return r_, pos_, np.where(pos_, r_, 1.0)


class _Box:
    """The feasible box of :meth:`_Pb.bounds`: ``ok`` and ``varrho``, ``u = eps/r`` in [lo, hi]."""

    __slots__ = ("ok", "vlo", "vhi", "ulo", "uhi")

    def __init__(self, shape: tuple[int, ...]):
        self.ok = np.ones(shape, dtype=bool)
        self.vlo = np.zeros(shape)
        self.vhi = np.full(shape, np.inf)
        self.ulo = np.zeros(shape)
        self.uhi = np.ones(shape)


# =========================================================================== the model
@dataclass(slots=True)
class _Pb:
    """Float transcription of the certificate's conditions for one scenario and reading."""

    kind: str
    tight: str
    lam: str
    a: float
    vr: float
    T: float
    delta: float
    eta: float
    model: str
    S: float | None  # sup |d_v| (upper bound) or None (bounded model)
    D: float | None  # sup |d_v'| (upper bound)
    e0: float | None  # dob14: |e_dv(t0)| bound; dob19: ||e_d(t0)|| = ||d(t0)||
    d0norm: float | None  # dob19: ||d(t0)|| (Assumption 2)
    Cnorm: float | None
    P: tuple[float, float]
    Q: tuple[float, float]
    weights_free: bool
    # per axis: (p grid, q grid) flattened, if free
    wgrid: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None
    k_fixed: tuple[float | None, float | None]
    k_bounds: tuple[tuple[float, float] | None, tuple[float, float] | None]
    L1: float | None  # dob14 gain (None: free, treated as +inf)
    peak: float | None  # dob19 certified peak (upper bound)
    v_fixed: float | None
    e_fixed: float | None
    const: dict[str, tuple[float, bool]] = field(default_factory=dict)  # id -> (nm, holds)
    comp: str = "held"  # ambiguity D: "held" adds the repaired conditions

    def applies(self, cid: str) -> bool:
        """Whether the observer's condition ``cid`` applies (:meth:`ObserverType.applies`)."""
        return observer_type(self.kind).applies(cid)

    @property
    def iss(self) -> bool:
        """Theorem 1 (1)'s model: the error is ISS in ``d_v'`` with the scalar gain ``L1`` (15).

        Otherwise Theorem 1 (2)'s: the error decays from ``e_d(t0)`` with the peak (32).
        """
        return self.applies("theorem1.1")

    # ------------------------------------------------------------------ ids
    def design_ids(self) -> list[str]:
        """Ids of the certificate conditions that depend on a decision variable (or on eta)."""
        ids = ["lemma1.pq1", "lemma1.pq2", "lemma1.k1", "lemma1.k2", "lemma1.eq12"]
        if self.applies("observer.dob14_error_bound") and self.D is not None:
            ids.append("observer.dob14_error_bound")
        return ids + self.table_ids()

    def eta_ids(self) -> list[str]:
        """Conditions that do not depend on the design but on eta (evaluated by formula)."""
        out = ["assumption1"]
        if self.applies("assumption2"):
            out.append("assumption2")
        return out

    def held_offset_rate(self) -> float | None:
        """``sup|d_v'| / 2`` when the repaired conditions apply (held compensation), else None.

        The repaired Lemma 3 reads ``varrho + delta sup|d_v'|/2 <= ...``
        (:mod:`drmpc_verify.certify.table`, ``lemma3.1_held``, ``lemma3.2_held``).
        """
        if self.comp != "held" or self.D is None:
            return None
        return 0.5 * self.D

    def table_ids(self, *, grid: bool = False) -> list[str]:
        """The ids of :data:`drmpc_verify.certify.table.FORMULAS` this model evaluates.

        ``grid``: only those that depend on ``varrho``/``eps`` (for the maps).
        """
        ids = []
        if not (grid and self.lam == "literal"):
            ids.append("lemma1.vr")
        if self.lam == "literal":
            ids.append("lemma1.eq11")
        ids += ["lemma2.lipschitz", "eps_lt_r", "lemma3.1", "lemma3.2", "lemma4"]
        if self.held_offset_rate() is not None:
            ids += ["lemma3.1_held", "lemma3.2_held"]
        if self.applies("theorem1.1"):
            ids.append("theorem1.1")
        elif self.applies("theorem1.2") and self.peak is not None:
            ids.append("theorem1.2")
        if self.has_edv():
            ids.append("observer.error_within_varrho")
        if self.tight == "shift" or self.has_dhat():
            ids.append("remark2")
        return ids

    def float_ctx(self, prm: Mapping[str, Any], K: float, kmin: float, ops: Any = None) -> Any:
        """The float context of the certificate's formulas (:class:`FloatCtx`) at ``prm``."""
        from drmpc_verify.certify.table import FLOAT_OPS, FloatCtx

        return FloatCtx(
            reading=Reading(tightening=self.tight, lambda_r=self.lam, compensation=self.comp),
            a=self.a,
            vr=self.vr,
            T=float(prm["T"]),
            delta=float(prm["delta"]),
            K=K,
            kmin=kmin,
            eta_used=float(self.eta_used(prm["eta"])),
            peak=None if prm["peak"] is None else float(prm["peak"]),
            edv_sup=float(self.edv(prm)) if self.has_edv() else None,
            dhat_sup=float(self.dhat(prm)) if self.has_dhat() else None,
            D=self.D,
            ops=FLOAT_OPS if ops is None else ops,
        )

    def has_edv(self) -> bool:
        """Whether the bound on ``|e_dv|`` is known (Theorem 1 (1): ``sup|d_v'|``; (2): ``e0``, the peak)."""
        if self.iss:
            return self.D is not None
        return self.e0 is not None and self.Cnorm is not None and self.peak is not None

    def has_dhat(self) -> bool:
        """Whether the bound on ``|dhat_v|`` (Remark 2) is known."""
        if self.iss:
            return True
        return self.S is not None and self.has_edv()

    # ------------------------------------------------------------------ parameters
    def params(self, **over: Any) -> dict[str, Any]:
        prm = {
            "eta": self.eta,
            "e0": self.e0,
            "delta": self.delta,
            "T": self.T,
            "peak": self.peak,
            "L1": self.L1,
        }
        prm.update(over)
        return prm

    def eta_used(self, eta: Any) -> Any:
        return eta if self.S is None else np.maximum(eta, self.S)

    def edv(self, prm: Mapping[str, Any]) -> Any:
        """Bound on ``|e_dv|``: ``max(e0, sup|d_v'|/L1)`` (15) or ``||C|| peak e0`` (22), (32)."""
        if self.iss:
            L1 = prm["L1"]
            e0 = prm["e0"] if self.model != "bounded" else prm["eta"]
            if L1 is None or self.D is None:
                return e0
            return np.maximum(e0, self.D / L1)
        return self.Cnorm * prm["peak"] * prm["e0"]

    def dhat(self, prm: Mapping[str, Any]) -> Any:
        """Bound on ``|dhat_v|``: ``sup|d_v|`` (a low-pass of ``d_v``) or ``sup|d_v| + edv``."""
        if self.iss:
            return self.S if self.S is not None else prm["eta"]
        return self.S + self.edv(prm)

    def r_coeffs(self) -> tuple[float, float]:
        """``r(varrho) = (alpha0 - alpha1 varrho) / ||k||`` (affine under both readings)."""
        if self.lam == "literal":
            lam = _SQRT2 * self.vr / self.a
            return self.a * (1.0 - lam), 1.0 - lam
        return self.a - _SQRT2 * self.vr, 1.0

    # ------------------------------------------------------------------ axis margins
    def axis_cache(self, k1: np.ndarray, k2: np.ndarray) -> list[dict[str, np.ndarray]]:
        """Lemma 1 margins per axis on the weight grid: arrays (len(k), n_weights)."""
        out = []
        for i, k in enumerate((k1, k2)):
            pg, qg = self.wgrid[i]  # type: ignore[index]
            out.append(_axis_terms(pg[None, :], qg[None, :], np.asarray(k, dtype=float)[:, None]))
        return out

    # ------------------------------------------------------------------ the level check
    def bounds(
        self,
        t: Any,
        k1: Any,
        k2: Any,
        prm: Mapping[str, Any],
        active: set[str] | None,
        include_eta_ids: bool = False,
        floors: Mapping[str, float] | None = None,
        axis: list[dict[str, np.ndarray]] | None = None,
    ) -> dict[str, Any]:
        """Bounds on ``varrho`` and on ``u = eps/r`` under which every active margin is ``>= t``.

        ``floors`` gives some conditions their own level ``max(t, floor)``.  All arguments
        broadcast over candidate gains ``(k1, k2)``; ``ok`` collects the conditions that do
        not involve ``varrho`` or ``eps``.  The steps, in order: Lemma 1 per axis, the
        eta-only conditions, the DOB (14) gain, then the lower and upper bounds on
        ``varrho`` (Theorem 1, observer error, Remark 2, Lemma 2, Lemma 1's ``|vr|``,
        (11)), on ``u`` (Lemmas 3 (2), 4, ``eps < r``) and Lemma 3 (1) (+ repaired).
        """
        lv = _Levels(t, active, floors)
        k1 = np.asarray(k1, dtype=float)
        k2 = np.asarray(k2, dtype=float)
        K = np.hypot(k1, k2)
        delta, T = prm["delta"], np.asarray(prm["T"], dtype=float)
        c = np.exp(-self.a * T) / delta
        beta = (T - delta) / T
        eta = np.asarray(prm["eta"], dtype=float)
        shape = np.broadcast(
            lv.t,
            K,
            c,
            beta,
            eta,
            np.asarray(prm["e0"] if prm["e0"] is not None else 0.0),
            np.asarray(prm["peak"] if prm["peak"] is not None else 0.0),
        ).shape
        bx = _Box(shape)
        if axis is None:
            axis = self.axis_cache(
                np.broadcast_to(k1, shape).ravel(), np.broadcast_to(k2, shape).ravel()
            )
        self._lemma1_gains(bx, lv, axis, shape)
        if include_eta_ids:
            self._eta_only(bx, lv, eta)
        self._dob14_gain(bx, lv, eta, prm["L1"])
        # r(varrho) > 0 is needed for eps in (0, r)
        al0, al1 = self.r_coeffs()
        if not (al0 > 0 and al1 > 0):
            bx.ok &= False
            al0 = al1 = 1.0
        vcap = al0 / al1
        self._varrho_lower(bx, lv, eta, prm)
        self._varrho_upper(bx, lv)
        self._u_bounds(bx, lv, beta, np.minimum(k1, k2), delta)
        bx.vhi = np.minimum(bx.vhi, vcap * (1.0 - 1e-15))
        out = self._lemma3_1(bx, lv, c, K, T, delta, al0, al1)
        if self.v_fixed is not None:
            bx.ok &= (bx.vlo <= self.v_fixed) & (self.v_fixed <= bx.vhi)
        else:
            bx.ok &= bx.vlo <= bx.vhi
        return {
            "ok": bx.ok,
            "vlo": bx.vlo,
            "vhi": bx.vhi,
            "ulo": bx.ulo,
            "uhi": bx.uhi,
            "c": c,
            "K": K,
            "al0": al0,
            "al1": al1,
            "vcap": vcap,
            **out,
        }

    def _lemma1_gains(
        self, bx: _Box, lv: _Levels, axis: list[dict[str, np.ndarray]], shape: tuple[int, ...]
    ) -> None:
        """Lemma 1 (gain intervals, (12)) per axis: some weight of the grid satisfies them."""
        for i in range(2):
            good = np.ones(axis[i]["k"].shape, dtype=bool)
            for cid, key in (
                (f"lemma1.pq{i + 1}", "pq"),
                (f"lemma1.k{i + 1}", "k"),
                ("lemma1.eq12", "eq12"),
            ):
                if lv.on(cid):
                    good &= (
                        axis[i][key] >= np.reshape(lv.lev(cid), (-1, 1))
                        if np.ndim(lv.lev(cid))
                        else axis[i][key] >= lv.lev(cid)
                    )
            bx.ok &= np.reshape(good.any(axis=1), shape)

    def _eta_only(self, bx: _Box, lv: _Levels, eta: Any) -> None:
        """Assumptions 1-2 (eta against ``sup|d_v|``, ``||C|| ||d||``) and the constants."""
        if self.S is not None:
            bx.ok &= _psi(eta / self.S) >= lv.lev("assumption1")
        if self.applies("assumption2"):
            if self.d0norm is not None and self.Cnorm is not None:
                bx.ok &= _psi(eta / (self.Cnorm * self.d0norm)) >= lv.lev("assumption2")
            else:
                bx.ok &= False  # Assumption 2 cannot be checked: inconclusive
        for cid, (nmv, holds) in self.const.items():
            bx.ok &= bool(holds) & (nmv >= lv.lev(cid) if math.isfinite(nmv) else True)

    def _dob14_gain(self, bx: _Box, lv: _Levels, eta: Any, L1: float | None) -> None:
        """The fixed gain ``L1`` of DOB (14): ``sup|d_v'| / L1 <= eta`` (15)."""
        if (
            self.applies("observer.dob14_error_bound")
            and self.D is not None
            and L1 is not None
            and lv.on("observer.dob14_error_bound")
            and self.D > 0
        ):
            bx.ok &= _psi(eta * L1 / self.D) >= lv.lev("observer.dob14_error_bound")

    def _varrho_lower(self, bx: _Box, lv: _Levels, eta: Any, prm: Mapping[str, Any]) -> None:
        """Lower bounds on ``varrho``: Theorem 1 (1)/(2), the observer error, Remark 2, Lemma 2."""
        a = self.a
        eta_u = self.eta_used(eta)
        if self.applies("theorem1.1") and lv.on("theorem1.1"):
            bx.vlo = np.maximum(bx.vlo, lv.rr("theorem1.1")[0] * eta_u)
        if self.applies("theorem1.2") and self.peak is not None and lv.on("theorem1.2"):
            bx.vlo = np.maximum(bx.vlo, lv.rr("theorem1.2")[0] * eta_u * prm["peak"])
        if self.has_edv() and lv.on("observer.error_within_varrho"):
            bx.vlo = np.maximum(bx.vlo, lv.rr("observer.error_within_varrho")[0] * self.edv(prm))
        if lv.on("remark2"):
            rho, pos, _ = lv.rr("remark2")
            if self.tight == "shift":
                # margin -varrho: 0 (holds) at varrho = 0 only, normalized -1 otherwise
                bx.vhi = np.where(pos, np.minimum(bx.vhi, 0.0), bx.vhi)
                bx.ok &= lv.lev("remark2") <= 0
            elif self.has_dhat():
                ub = self.dhat(prm)
                # the certificate's (pessimistic) normalized margin is (varrho - ub)/max(ub, varrho)
                # with ub the upper bound of sup|dhat|; its verdict needs varrho >= ub.
                bx.vlo = np.maximum(bx.vlo, rho * ub)
        if lv.on("lemma2.lipschitz"):
            rho, pos, rho_s = lv.rr("lemma2.lipschitz")
            if self.tight == "symmetric":
                bx.vlo = np.maximum(bx.vlo, np.where(rho > 1, a * (1.0 - 1.0 / rho_s), 0.0))
            else:
                bx.ok &= rho <= 1
                bx.vhi = np.minimum(bx.vhi, np.where(pos, a * (1.0 / rho_s - 1.0), np.inf))

    def _varrho_upper(self, bx: _Box, lv: _Levels) -> None:
        """Upper bounds on ``varrho``: Lemma 1's ``|vr|`` condition and (11)."""
        a, vr = self.a, self.vr
        if lv.on("lemma1.vr") and vr > 0:
            if self.lam == "tightened":
                bx.vhi = np.minimum(bx.vhi, a - _SQRT2 * vr * lv.rr("lemma1.vr")[0])
            else:
                bx.ok &= _psi(a / (_SQRT2 * vr)) >= lv.lev("lemma1.vr")
        if self.lam == "literal" and lv.on("lemma1.eq11"):
            rho, pos, rho_s = lv.rr("lemma1.eq11")
            if vr > 0:
                bx.ok &= rho <= 1
                bx.vhi = np.minimum(
                    bx.vhi, np.where(pos, a * a * (1.0 / rho_s - 1.0) / (_SQRT2 * vr), np.inf)
                )
            else:
                bx.ok &= lv.lev("lemma1.eq11") <= 0

    def _u_bounds(self, bx: _Box, lv: _Levels, beta: Any, kmin: Any, delta: float) -> None:
        """Bounds on ``u = eps / r``: Lemma 3 (2), Lemma 4 (below), ``eps < r`` (above)."""
        if lv.on("lemma3.2"):
            bx.ulo = np.maximum(bx.ulo, lv.rr("lemma3.2")[0] * beta)
        if lv.on("lemma4"):
            _, pos, rho_s = lv.rr("lemma4")
            bx.ulo = np.maximum(bx.ulo, np.where(pos, np.exp(-kmin * delta / rho_s), 0.0))
        if lv.on("eps_lt_r"):
            _, pos, rho_s = lv.rr("eps_lt_r")
            bx.uhi = np.minimum(bx.uhi, np.where(pos, 1.0 / rho_s, 1.0))

    def _lemma3_1(
        self,
        bx: _Box,
        lv: _Levels,
        c: Any,
        K: Any,
        T: Any,
        delta: float,
        al0: float,
        al1: float,
    ) -> dict[str, Any]:
        """Lemma 3 (1) (and the repaired (1)-(2) of held compensation): ``varrho`` against ``u``.

        Returns the terms :meth:`check` needs to place ``eps`` (``rho31``, ``l31``, ...).
        """
        a = self.a
        l31 = lv.on("lemma3.1")
        rho31 = lv.rr("lemma3.1")[2]
        # repaired (held compensation): lhs varrho + h, h = delta sup|d_v'|/2
        hr = self.held_offset_rate()
        h = None if hr is None else hr * delta
        l31h = h is not None and lv.on("lemma3.1_held")
        rho31h = lv.rr("lemma3.1_held")[2]
        if h is not None and lv.on("lemma3.2_held"):
            # N = 1 (T = delta): no tail, the condition is vacuous
            with np.errstate(divide="ignore", invalid="ignore"):
                c2 = np.where(T > delta, np.exp(-a * T) / np.maximum(T - delta, 1e-300), np.inf)
            rho32h = lv.rr("lemma3.2_held")[2]
            with np.errstate(invalid="ignore"):
                cap32 = (c2 * al0 / K - rho32h * h) / (rho32h + c2 * al1 / K)
            bx.vhi = np.minimum(bx.vhi, np.where(np.isfinite(c2), cap32, np.inf))
        ulo, uhi = bx.ulo, bx.uhi
        if self.e_fixed is None:
            bx.ok &= ulo <= uhi
            gam = np.maximum(1.0 - ulo, 0.0)
            if l31:
                bx.vhi = np.minimum(bx.vhi, c * gam * al0 / (rho31 * K + c * gam * al1))
            if l31h:
                bx.vhi = np.minimum(
                    bx.vhi, (c * gam * al0 / K - rho31h * h) / (rho31h + c * gam * al1 / K)
                )
        else:
            e = self.e_fixed
            # u = e K / (al0 - al1 varrho) is increasing in varrho
            with np.errstate(divide="ignore"):
                bx.vlo = np.maximum(
                    bx.vlo, np.where(ulo > 0, (al0 - e * K / np.maximum(ulo, 1e-300)) / al1, 0.0)
                )
                bx.vhi = np.minimum(bx.vhi, (al0 - e * K / uhi) / al1)
            if l31:
                bx.vhi = np.minimum(bx.vhi, (c * al0 / K - c * e) / (rho31 + c * al1 / K))
            if l31h:
                bx.vhi = np.minimum(
                    bx.vhi, (c * al0 / K - c * e - rho31h * h) / (rho31h + c * al1 / K)
                )
        return {"rho31": rho31, "l31": l31, "rho31h": rho31h, "l31h": l31h, "h": h}

    def point_in(self, b: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A point ``(varrho, eps)`` of the box ``b`` of :meth:`bounds` (where ``b["ok"]``).

        Returns ``(ok, varrho, eps)``, the point being the middle of the feasible interval
        (at the largest feasible level the interval is a point).  ``ok`` alone (is there
        ``(varrho, eps)`` with every active normalized margin ``>= t``?) is ``b["ok"]``.
        """
        vlo, vhi = b["vlo"], b["vhi"]
        if self.v_fixed is not None:
            v = np.full(np.shape(vlo), self.v_fixed)
        else:
            v = np.where(np.isfinite(vhi), 0.5 * (vlo + vhi), vlo)
            v = np.clip(v, 0.0, b["vcap"])
        r = (b["al0"] - b["al1"] * v) / b["K"]
        if self.e_fixed is not None:
            eps = np.full(np.shape(v), self.e_fixed)
        else:
            ulo, u_top = b["ulo"], b["uhi"]
            if b["l31"]:
                with np.errstate(divide="ignore", invalid="ignore"):
                    u_top = np.minimum(
                        u_top, 1.0 - b["rho31"] * v / (b["c"] * np.maximum(r, 1e-300))
                    )
            if b["l31h"]:
                with np.errstate(divide="ignore", invalid="ignore"):
                    u_top = np.minimum(
                        u_top,
                        1.0 - b["rho31h"] * (v + b["h"]) / (b["c"] * np.maximum(r, 1e-300)),
                    )
            u = np.where(ulo <= u_top, 0.5 * (ulo + u_top), ulo)
            u = np.where(u > 0, u, 0.5 * b["uhi"])
            eps = u * r
        return b["ok"], v, eps

    # ------------------------------------------------------------------ direct evaluation
    def evaluate(
        self,
        k1: float,
        k2: float,
        v: float,
        e: float,
        prm: Mapping[str, Any],
        P: Sequence[float] | None = None,
        Q: Sequence[float] | None = None,
    ) -> dict[str, tuple[float, bool]]:
        """Every modelled condition at one point: id -> (normalized margin, verdict holds)."""
        P = tuple(P) if P is not None else self.P
        Q = tuple(Q) if Q is not None else self.Q
        eta = float(prm["eta"])
        K = math.hypot(k1, k2)
        kmin = min(k1, k2)
        out: dict[str, tuple[float, bool]] = {}

        def put(cid: str, lhs: float, rhs: float, margin: float, strict: bool) -> None:
            nmv = float(_nm(lhs, rhs, margin))
            out[cid] = (nmv, (margin > 0) if strict else (margin >= 0))

        h = []
        for i, k in enumerate((k1, k2)):
            p, q = P[i], Q[i]
            put(f"lemma1.pq{i + 1}", p * q, 0.25, 0.25 - p * q, True)
            lo, hi, disc = (float(z) for z in _gain_roots(p, q))
            if disc > 0:
                m = min(k - lo, hi - k)
                near = lo if (k - lo) < (hi - k) else hi
                put(f"lemma1.k{i + 1}", k, near, m, True)
            else:
                put(f"lemma1.k{i + 1}", p * k * k + q, k, -(p * k * k - k + q), True)
            h.append(p * k * k - k + q)
        lam12 = 2.0 * max(h)
        out["lemma1.eq12"] = (-1.0 if lam12 > 0 else (1.0 if lam12 < 0 else 0.0), lam12 < 0)
        if self.applies("observer.dob14_error_bound") and self.D is not None:
            L1 = prm["L1"]
            lhs = 0.0 if L1 is None else self.D / L1
            put("observer.dob14_error_bound", lhs, eta, eta - lhs, False)
        # the varrho/eps conditions: the certificate's own formulas, in floats
        from drmpc_verify.certify.table import float_margins

        fcx = self.float_ctx(prm, K, kmin)
        out.update(float_margins(fcx, self.table_ids(), v, e))
        if self.S is not None:
            put("assumption1", self.S, eta, eta - self.S, False)
        if self.applies("assumption2"):
            if self.d0norm is not None and self.Cnorm is not None:
                put(
                    "assumption2",
                    self.d0norm,
                    eta / self.Cnorm,
                    eta / self.Cnorm - self.d0norm,
                    False,
                )
            else:
                out["assumption2"] = (math.nan, False)
        return out
