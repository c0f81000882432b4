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

from drmpc_verify.jsonio import jsonable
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
def _jsonf(x: Any) -> Any:
    """JSON-safe values under the package's one rule (:func:`drmpc_verify.jsonio.jsonable`)."""
    return jsonable(x)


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
        not involve ``varrho`` or ``eps``.
        """
        on = (lambda n: True) if active is None else (lambda n: n in active)
        t = np.asarray(t, dtype=float)
        fl = floors or {}

        def lev(cid: str) -> Any:
            f = fl.get(cid)
            return t if f is None else np.full(np.shape(t), f)

        def rr(cid: str) -> tuple[Any, Any, Any]:
            r_ = _phi(lev(cid))
            pos_ = r_ > 0
            return r_, pos_, np.where(pos_, r_, 1.0)

        a, vr = self.a, self.vr
        k1 = np.asarray(k1, dtype=float)
        k2 = np.asarray(k2, dtype=float)
        K = np.hypot(k1, k2)
        kmin = np.minimum(k1, k2)
        delta, T = prm["delta"], np.asarray(prm["T"], dtype=float)
        c = np.exp(-a * T) / delta
        beta = (T - delta) / T
        eta = np.asarray(prm["eta"], dtype=float)
        shape = np.broadcast(
            t,
            K,
            c,
            beta,
            eta,
            np.asarray(prm["e0"] if prm["e0"] is not None else 0.0),
            np.asarray(prm["peak"] if prm["peak"] is not None else 0.0),
        ).shape
        ok = np.ones(shape, dtype=bool)
        vlo = np.zeros(shape)
        vhi = np.full(shape, np.inf)
        # ---- Lemma 1 (gain intervals, eq12) per axis, any weight of the grid
        if axis is None:
            axis = self.axis_cache(
                np.broadcast_to(k1, shape).ravel(), np.broadcast_to(k2, shape).ravel()
            )
        for i in range(2):
            good = np.ones(axis[i]["k"].shape, dtype=bool)
            for cid, key in (
                (f"lemma1.pq{i + 1}", "pq"),
                (f"lemma1.k{i + 1}", "k"),
                ("lemma1.eq12", "eq12"),
            ):
                if on(cid):
                    good &= (
                        axis[i][key] >= np.reshape(lev(cid), (-1, 1))
                        if np.ndim(lev(cid))
                        else axis[i][key] >= lev(cid)
                    )
            ok &= np.reshape(good.any(axis=1), shape)
        # ---- eta-only conditions (assumptions) and constants, when asked for
        if include_eta_ids:
            if self.S is not None:
                ok &= _psi(eta / self.S) >= lev("assumption1")
            if self.applies("assumption2"):
                if self.d0norm is not None and self.Cnorm is not None:
                    ok &= _psi(eta / (self.Cnorm * self.d0norm)) >= lev("assumption2")
                else:
                    ok &= False  # Assumption 2 cannot be checked: inconclusive
            for cid, (nmv, holds) in self.const.items():
                ok &= bool(holds) & (nmv >= lev(cid) if math.isfinite(nmv) else True)
        # ---- L1 (fixed gain) of DOB (14)
        L1 = prm["L1"]
        if (
            self.applies("observer.dob14_error_bound")
            and self.D is not None
            and L1 is not None
            and on("observer.dob14_error_bound")
            and self.D > 0
        ):
            ok &= _psi(eta * L1 / self.D) >= lev("observer.dob14_error_bound")
        # ---- r(varrho) > 0 is needed for eps in (0, r)
        al0, al1 = self.r_coeffs()
        if not (al0 > 0 and al1 > 0):
            ok &= False
            al0 = al1 = 1.0
        vcap = al0 / al1
        # ---- lower bounds on varrho
        eta_u = self.eta_used(eta)
        if self.applies("theorem1.1") and on("theorem1.1"):
            vlo = np.maximum(vlo, rr("theorem1.1")[0] * eta_u)
        if self.applies("theorem1.2") and self.peak is not None and on("theorem1.2"):
            vlo = np.maximum(vlo, rr("theorem1.2")[0] * eta_u * prm["peak"])
        if self.has_edv() and on("observer.error_within_varrho"):
            vlo = np.maximum(vlo, rr("observer.error_within_varrho")[0] * self.edv(prm))
        if on("remark2"):
            rho, pos, _ = rr("remark2")
            if self.tight == "shift":
                # margin -varrho: 0 (holds) at varrho = 0 only, normalized -1 otherwise
                vhi = np.where(pos, np.minimum(vhi, 0.0), vhi)
                ok &= lev("remark2") <= 0
            elif self.has_dhat():
                ub = self.dhat(prm)
                # the certificate's (pessimistic) normalized margin is (varrho - ub)/max(ub, varrho)
                # with ub the upper bound of sup|dhat|; its verdict needs varrho >= ub.
                vlo = np.maximum(vlo, rho * ub)
        if on("lemma2.lipschitz"):
            rho, pos, rho_s = rr("lemma2.lipschitz")
            if self.tight == "symmetric":
                vlo = np.maximum(vlo, np.where(rho > 1, a * (1.0 - 1.0 / rho_s), 0.0))
            else:
                ok &= rho <= 1
                vhi = np.minimum(vhi, np.where(pos, a * (1.0 / rho_s - 1.0), np.inf))
        # ---- upper bounds on varrho
        if on("lemma1.vr") and vr > 0:
            if self.lam == "tightened":
                vhi = np.minimum(vhi, a - _SQRT2 * vr * rr("lemma1.vr")[0])
            else:
                ok &= _psi(a / (_SQRT2 * vr)) >= lev("lemma1.vr")
        if self.lam == "literal" and on("lemma1.eq11"):
            rho, pos, rho_s = rr("lemma1.eq11")
            if vr > 0:
                ok &= rho <= 1
                vhi = np.minimum(
                    vhi, np.where(pos, a * a * (1.0 / rho_s - 1.0) / (_SQRT2 * vr), np.inf)
                )
            else:
                ok &= lev("lemma1.eq11") <= 0
        # ---- u = eps / r
        ulo = np.zeros(shape)
        uhi = np.ones(shape)
        if on("lemma3.2"):
            ulo = np.maximum(ulo, rr("lemma3.2")[0] * beta)
        if on("lemma4"):
            _, pos, rho_s = rr("lemma4")
            ulo = np.maximum(ulo, np.where(pos, np.exp(-kmin * delta / rho_s), 0.0))
        if on("eps_lt_r"):
            _, pos, rho_s = rr("eps_lt_r")
            uhi = np.minimum(uhi, np.where(pos, 1.0 / rho_s, 1.0))
        vhi = np.minimum(vhi, vcap * (1.0 - 1e-15))
        l31 = on("lemma3.1")
        rho31 = rr("lemma3.1")[2]
        # repaired (held compensation): lhs varrho + h, h = delta sup|d_v'|/2
        hr = self.held_offset_rate()
        h = None if hr is None else hr * delta
        l31h = h is not None and on("lemma3.1_held")
        rho31h = rr("lemma3.1_held")[2]
        if h is not None and on("lemma3.2_held"):
            # N = 1 (T = delta): no tail, the condition is vacuous
            with np.errstate(divide="ignore", invalid="ignore"):
                c2 = np.where(T > delta, np.exp(-a * T) / np.maximum(T - delta, 1e-300), np.inf)
            rho32h = rr("lemma3.2_held")[2]
            with np.errstate(invalid="ignore"):
                cap32 = (c2 * al0 / K - rho32h * h) / (rho32h + c2 * al1 / K)
            vhi = np.minimum(vhi, np.where(np.isfinite(c2), cap32, np.inf))
        if self.e_fixed is None:
            ok &= ulo <= uhi
            gam = np.maximum(1.0 - ulo, 0.0)
            if l31:
                vhi = np.minimum(vhi, c * gam * al0 / (rho31 * K + c * gam * al1))
            if l31h:
                vhi = np.minimum(
                    vhi, (c * gam * al0 / K - rho31h * h) / (rho31h + c * gam * al1 / K)
                )
        else:
            e = self.e_fixed
            # u = e K / (al0 - al1 varrho) is increasing in varrho
            with np.errstate(divide="ignore"):
                vlo = np.maximum(
                    vlo, np.where(ulo > 0, (al0 - e * K / np.maximum(ulo, 1e-300)) / al1, 0.0)
                )
                vhi = np.minimum(vhi, (al0 - e * K / uhi) / al1)
            if l31:
                vhi = np.minimum(vhi, (c * al0 / K - c * e) / (rho31 + c * al1 / K))
            if l31h:
                vhi = np.minimum(vhi, (c * al0 / K - c * e - rho31h * h) / (rho31h + c * al1 / K))
        if self.v_fixed is not None:
            ok &= (vlo <= self.v_fixed) & (self.v_fixed <= vhi)
        else:
            ok &= vlo <= vhi
        return {
            "ok": ok,
            "vlo": vlo,
            "vhi": vhi,
            "ulo": ulo,
            "uhi": uhi,
            "c": c,
            "K": K,
            "al0": al0,
            "al1": al1,
            "vcap": vcap,
            "rho31": rho31,
            "l31": l31,
            "rho31h": rho31h,
            "l31h": l31h,
            "h": h,
        }

    def check(
        self,
        t: Any,
        k1: Any,
        k2: Any,
        prm: Mapping[str, Any],
        active: set[str] | None,
        include_eta_ids: bool = False,
        floors: Mapping[str, float] | None = None,
        axis: list[dict[str, np.ndarray]] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Is there ``(varrho, eps)`` with every active normalized margin ``>= t``?

        Returns ``(ok, varrho, eps)``, the point being the middle of the feasible interval
        (at the largest feasible level the interval is a point).
        """
        b = self.bounds(t, k1, k2, prm, active, include_eta_ids, floors, axis)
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
