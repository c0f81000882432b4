"""The level-set solver of the design search: bisection on the smallest normalized margin,
vectorised over a zoomed grid of ``(k1, k2)``; leximin; limits of a parameter (eta, ...).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify.design.model import (
    _NBIS,
    _gain_roots,
    _Pb,
)

if TYPE_CHECKING:
    pass


# =========================================================================== the solver
@dataclass(frozen=True, slots=True)
class _Sol:
    """A point of the model: ``t`` is the smallest normalized margin of the non-floored set."""

    t: float
    k1: float
    k2: float
    varrho: float
    eps: float
    P: tuple[float, float]
    Q: tuple[float, float]


class _Solver:
    """Level-set bisection over (varrho, eps), vectorised over a zoomed grid of (k1, k2)."""

    def __init__(self, pb: _Pb, n0: int = 18, nz: int = 7, rounds: int = 5) -> None:
        self.pb = pb
        self.n0, self.nz, self.rounds = n0, nz, rounds
        self.ranges: list[tuple[float, float] | None] = [
            None if pb.k_fixed[i] is not None else self._k_range(i) for i in range(2)
        ]

    def _k_range(self, i: int) -> tuple[float, float]:
        pb = self.pb
        if pb.k_bounds[i] is not None:
            return pb.k_bounds[i]  # type: ignore[return-value]
        pg, qg = pb.wgrid[i]  # type: ignore[index]
        lo, hi, disc = _gain_roots(pg, qg)
        okm = disc > 0
        if okm.any():
            return float(np.min(lo[okm])), float(np.max(hi[okm]))
        return 0.05, 20.0  # Lemma 1's interval is empty: search a broad range, all fail

    # ------------------------------------------------------------------ grids
    def _axis_values(
        self, i: int, n: int, center: float | None = None, width: float = 0.0
    ) -> np.ndarray:
        kf = self.pb.k_fixed[i]
        if kf is not None:
            return np.array([kf])
        lo, hi = self.ranges[i]  # type: ignore[misc]
        llo, lhi = math.log(lo), math.log(hi)
        if center is None:
            return np.exp(llo + (lhi - llo) * (np.arange(n) + 0.5) / n)
        lc = math.log(center)
        xs = np.linspace(max(llo, lc - width), min(lhi, lc + width), n)
        xs = xs[(xs > llo) & (xs < lhi)]
        return np.exp(xs) if xs.size else np.array([center])

    # ------------------------------------------------------------------ scores
    def level(
        self,
        k1: np.ndarray,
        k2: np.ndarray,
        prm: Mapping[str, Any],
        active: set[str] | None,
        include_eta_ids: bool = False,
        floors: Mapping[str, float] | None = None,
        nbis: int = _NBIS,
    ) -> np.ndarray:
        """Largest level ``t`` per gain pair (``-inf`` where even ``t = -1`` fails)."""
        axis = self.pb.axis_cache(k1, k2)
        lo = np.full(k1.shape, -1.0)
        hi = np.full(k1.shape, 1.0)
        ok0 = self.pb.bounds(lo, k1, k2, prm, active, include_eta_ids, floors, axis)["ok"]
        for _ in range(nbis):
            mid = 0.5 * (lo + hi)
            ok = self.pb.bounds(mid, k1, k2, prm, active, include_eta_ids, floors, axis)["ok"]
            lo = np.where(ok, mid, lo)
            hi = np.where(ok, hi, mid)
        return np.where(ok0, lo, -np.inf)

    def param_sup(
        self,
        k1: np.ndarray,
        k2: np.ndarray,
        prm: Mapping[str, Any],
        name: str,
        lo: float,
        hi: float,
        active: set[str] | None = None,
        include_eta_ids: bool = True,
        t: float = 0.0,
        nbis: int = 40,
    ) -> np.ndarray:
        """Largest value of parameter ``name`` in ``[lo, hi]`` (log scale) with level >= ``t``.

        The feasible set must be an interval starting at ``lo``; ``nan`` where ``lo`` fails.
        """
        axis = self.pb.axis_cache(k1, k2)

        def ok_at(val: np.ndarray) -> np.ndarray:
            p = dict(prm)
            p[name] = val
            return self.pb.bounds(t, k1, k2, p, active, include_eta_ids, None, axis)["ok"]

        L = np.full(k1.shape, math.log(lo))
        H = np.full(k1.shape, math.log(hi))
        ok_lo, ok_hi = ok_at(np.exp(L)), ok_at(np.exp(H))
        for _ in range(nbis):
            M = 0.5 * (L + H)
            ok = ok_at(np.exp(M))
            L = np.where(ok, M, L)
            H = np.where(ok, H, M)
        return np.where(ok_lo, np.where(ok_hi, hi, np.exp(L)), np.nan)

    # ------------------------------------------------------------------ zoom
    def zoom(
        self,
        score: Callable[[np.ndarray, np.ndarray], np.ndarray],
        starts: int = 3,
        rounds: int | None = None,
    ) -> tuple[float, float, float]:
        """Maximise ``score(k1, k2)`` (vectorised): a log grid, then zoomed grids near the best."""
        rounds = self.rounds if rounds is None else rounds
        g1, g2 = self._axis_values(0, self.n0), self._axis_values(1, self.n0)
        K1, K2 = np.meshgrid(g1, g2, indexing="ij")
        k1s, k2s = K1.ravel(), K2.ravel()
        s = np.nan_to_num(score(k1s, k2s), nan=-np.inf)
        order = np.argsort(-s, kind="stable")
        seeds: list[tuple[tuple[float, float], float]] = []
        for idx in order[: max(starts * 8, starts)]:
            cand = (float(k1s[idx]), float(k2s[idx]))
            if all(
                abs(math.log(cand[0] / c[0])) + abs(math.log(cand[1] / c[1])) > 1e-12
                for c, _ in seeds
            ):
                seeds.append((cand, float(s[idx])))
            if len(seeds) >= starts:
                break
        w0 = [1.5 * math.log(g[1] / g[0]) if g.size > 1 else 0.0 for g in (g1, g2)]
        cur = list(seeds)
        w1, w2 = w0
        for _ in range(rounds):
            # all seeds' zoomed grids in one vectorised evaluation
            parts1, parts2, owner = [], [], []
            for si, ((c1, c2), _s) in enumerate(cur):
                a1 = self._axis_values(0, self.nz, c1, w1) if w1 else np.array([c1])
                a2 = self._axis_values(1, self.nz, c2, w2) if w2 else np.array([c2])
                A1, A2 = np.meshgrid(a1, a2, indexing="ij")
                parts1.append(A1.ravel())
                parts2.append(A2.ravel())
                owner.append(np.full(A1.size, si))
            X1, X2, own = np.concatenate(parts1), np.concatenate(parts2), np.concatenate(owner)
            z = np.nan_to_num(score(X1, X2), nan=-np.inf)
            for si in range(len(cur)):
                idx = np.flatnonzero(own == si)
                j = idx[int(np.argmax(z[idx]))]
                if z[j] > cur[si][1]:
                    cur[si] = ((float(X1[j]), float(X2[j])), float(z[j]))
            w1, w2 = w1 * 2.5 / (self.nz - 1), w2 * 2.5 / (self.nz - 1)
        best = max(cur, key=lambda z_: z_[1])
        return best[0][0], best[0][1], best[1]

    # ------------------------------------------------------------------ top level
    def maximin(
        self,
        prm: Mapping[str, Any],
        active: set[str] | None = None,
        include_eta_ids: bool = False,
        floors: Mapping[str, float] | None = None,
        coarse: bool = False,
    ) -> _Sol:
        """The design with the largest smallest normalized margin of the non-floored set."""
        k1, k2, t = self.zoom(
            lambda a, b: self.level(
                a, b, prm, active, include_eta_ids, floors, nbis=30 if coarse else _NBIS
            ),
            starts=1 if coarse else 3,
            rounds=0 if coarse else None,
        )
        return self.point(k1, k2, t, prm, active, include_eta_ids, floors)

    def point(
        self,
        k1: float,
        k2: float,
        t: float,
        prm: Mapping[str, Any],
        active: set[str] | None,
        include_eta_ids: bool = False,
        floors: Mapping[str, float] | None = None,
    ) -> _Sol:
        pb = self.pb
        a1, a2 = np.array([k1]), np.array([k2])
        tt = t if math.isfinite(t) else -1.0
        P, Q = list(pb.P), list(pb.Q)
        axis = pb.axis_cache(a1, a2)
        fl = floors or {}
        for i in range(2):
            good = np.ones(axis[i]["k"].shape[1], dtype=bool)
            for cid, key in (
                (f"lemma1.pq{i + 1}", "pq"),
                (f"lemma1.k{i + 1}", "k"),
                ("lemma1.eq12", "eq12"),
            ):
                if active is None or cid in active:
                    good &= axis[i][key][0] >= (fl[cid] if cid in fl else tt)
            pg, qg = pb.wgrid[i]  # type: ignore[index]
            # minimal change: the given weights (distance 0) when they are good enough
            dist = np.hypot(np.log(pg / pb.P[i]), np.log(qg / pb.Q[i]))
            j = int(np.argmin(np.where(good, dist, np.inf))) if good.any() else int(np.argmin(dist))
            P[i], Q[i] = float(pg[j]), float(qg[j])
        b = pb.bounds(np.array([tt]), a1, a2, prm, active, include_eta_ids, floors, axis)
        _, v, e = pb.point_in(b)
        return _Sol(
            t=float(t),
            k1=k1,
            k2=k2,
            varrho=float(v[0]),
            eps=float(e[0]),
            P=(P[0], P[1]),
            Q=(Q[0], Q[1]),
        )

    def leximin(
        self,
        prm: Mapping[str, Any],
        ids: Sequence[str],
        max_stages: int = 4,
        include_eta_ids: bool = False,
        tol: float = 1e-9,
    ) -> tuple[_Sol, list[tuple[float, list[str]]]]:
        """Lexicographic maximin: maximise the smallest margin, then the next, ...

        Returns the final point and the stages ``[(level, blocking ids), ...]``: at stage ``s``
        the ``blocking`` conditions cannot rise above ``level`` without lowering an earlier one.
        """
        floors: dict[str, float] = {}
        remaining = list(ids)
        stages: list[tuple[float, list[str]]] = []
        sol = self.maximin(prm, None, include_eta_ids, floors)
        for _stage in range(max_stages):
            if not math.isfinite(sol.t):
                stages.append((sol.t, list(remaining)))
                break
            ev = self.pb.evaluate(sol.k1, sol.k2, sol.varrho, sol.eps, prm, sol.P, sol.Q)
            cand = [
                c
                for c in remaining
                if c in ev
                and math.isfinite(ev[c][0])
                and ev[c][0] <= sol.t + 1e-7 * max(1.0, abs(sol.t))
            ]
            blocking = []
            if len(cand) > 1 and sol.t > tol:
                for c in cand:
                    others = {o: sol.t for o in remaining if o != c}
                    s2 = self.maximin(prm, None, include_eta_ids, {**floors, **others}, coarse=True)
                    if not (s2.t > sol.t + 1e-6 * max(1.0, abs(sol.t))):
                        blocking.append(c)
            blocking = blocking or cand or list(remaining)
            stages.append((sol.t, blocking))
            for c in blocking:
                floors[c] = sol.t
            remaining = [c for c in remaining if c not in blocking]
            if not remaining or sol.t <= tol:
                break
            nxt = self.maximin(prm, None, include_eta_ids, floors)
            if not (nxt.t > sol.t):
                break
            # keep the earlier levels: nxt satisfies the floors by construction
            sol = nxt
        return sol, stages


def _eta_floor(pb: _Pb) -> float:
    """Smallest eta that the design-independent conditions allow (Assumptions 1-2, fixed L1)."""
    lo = 1e-12 * pb.a
    if pb.S is not None:
        lo = max(lo, pb.S)
    if pb.applies("assumption2") and pb.d0norm is not None and pb.Cnorm is not None:
        lo = max(lo, pb.Cnorm * pb.d0norm * (1 + 1e-15))
    if pb.applies("observer.dob14_error_bound") and pb.L1 is not None and pb.D:
        lo = max(lo, pb.D / pb.L1)
    return lo * (1 + 1e-12)


def _param_limit(
    solver: _Solver,
    prm: Mapping[str, Any],
    name: str,
    lo: float,
    hi: float,
    rounds: int = 3,
    nbis: int = 40,
) -> tuple[float | None, float, float]:
    """Sup of parameter ``name`` over ``[lo, hi]`` for which some design certifies (model)."""
    k1, k2, val = solver.zoom(
        lambda a, b: solver.param_sup(a, b, prm, name, lo, hi, nbis=nbis), starts=2, rounds=rounds
    )
    if not math.isfinite(val):
        return None, k1, k2
    return float(val), k1, k2
