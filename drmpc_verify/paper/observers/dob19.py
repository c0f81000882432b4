"""DOB (19) of Sec. IV-B: an observer of the state ``d`` of the exosystem (18).

``W = blockdiag([[0, c_i], [-c_i, 0]])``, ``d_v = C d``; gain ``L`` (21) placed at the
requested poles (Algorithm 1, step 1) or given.  Error dynamics (22):
``e_d' = (W - L C) e_d``, asymptotically stable when ``(C, W)`` is detectable
(Proposition 2); Theorem 1 (2) then asks ``eta <= varrho / sup_t ||e^{(W - L C) t}||``.
The gain is placed by Ackermann's formula in exact rational arithmetic (the scenario's floats
are rationals) and rounded to floats for the simulator (python-control on request); the
certificate forms ``W - L C`` exactly from the exact gain (:meth:`Dob19.error_matrix_exact`)
and encloses its eigenvalues and transient peak rigorously.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify import tables as v
from drmpc_verify.errors import OptionError, ScenarioError
from drmpc_verify.paper.kinematics import B1, B2
from drmpc_verify.paper.observers._base import (
    Observer,
    ObserverDesign,
    ObserverType,
    sorted_poles,
)
from drmpc_verify.paper.observers.registry import register

if TYPE_CHECKING:
    from drmpc_verify.scenario import Disturbance

__all__ = [
    "Dob19",
    "exosystem_W",
    "pbh_margin",
    "place_gain",
    "place_gain_exact",
    "q2",
    "ell2",
    "dob19_rhs",
    "exosystem_state",
    "dob19_transient_bound",
]


@register
class Dob19(ObserverType):
    """DOB (19)-(22): ``z2' = (W - l2 B2 C) z2 + W q2 - l2 (B2 C q2 + B1 u)``, ``dhat = z2 + q2``."""

    name = "dob19"
    title = "DOB (19)"
    equation = "(19)"
    keys = frozenset({"frequencies", "C", "poles", "L", "printed_L"})
    conditions = ("observer.detectable", "assumption2", "theorem1.2")
    compensations = ("held", "continuous", "predictive")
    gain_key = "L"
    initial_error = "||e_d(t0)|| = ||d(t0)||"

    def parse(self, t: dict[str, Any], path: str) -> Observer:
        freqs = v.vector(t, "frequencies", path, positive=True, ref="(18)")
        m = len(freqs)
        if m == 0:
            raise ScenarioError(f"{path}.frequencies", [], "at least one frequency", "(18)")
        C = v.vector(t, "C", path, n=2 * m, ref="(18)")
        _check_observable(freqs, C, path)
        L = v.optional_vector(t, "L", path, n=2 * m, ref="(22)")
        printed = v.optional_vector(t, "printed_L", path, n=2 * m, ref="Sec. VI")
        poles = _parse_poles(t, path, m)
        if L is None and not poles:
            raise ScenarioError(
                f"{path}.poles",
                "<missing>",
                "poles to place (or an explicit gain L)",
                "Algorithm 1, step 1",
            )
        return Observer(kind=self.name, frequencies=freqs, C=C, poles=poles, L=L, printed_L=printed)

    def to_table(self, obs: Observer) -> dict[str, Any]:
        out: dict[str, Any] = {
            "type": self.name,
            "frequencies": list(obs.frequencies),
            "C": list(obs.C),
        }
        if obs.poles:
            out["poles"] = [v.pole_out(z) for z in obs.poles]
        if obs.L is not None:
            out["L"] = list(obs.L)
        if obs.printed_L is not None:
            out["printed_L"] = list(obs.printed_L)
        return out

    def example_table(self) -> dict[str, Any]:
        return {"type": self.name, "frequencies": [2.5], "C": [1.0, 0.0], "poles": [-1.0, -2.0]}

    def disturbance_in_class(self, obs: Observer, dist: Disturbance) -> bool | None:
        # (18) generates exactly the sums of sinusoids at the exosystem's frequencies
        if dist.model != "harmonic":
            return None
        fr = obs.frequencies
        return all(
            t.amplitude == 0.0 or any(abs(t.frequency - c) <= 1e-12 * c for c in fr)
            for t in dist.terms
        )

    def design(self, obs: Observer) -> ObserverDesign:
        W = exosystem_W(obs.frequencies)
        C = np.asarray(obs.C, dtype=float)
        if obs.L is not None:
            L = np.asarray(obs.L, dtype=float)
            Lq = tuple(Fraction(float(x)) for x in L)
            src = "scenario"
        else:
            Lq = place_gain_exact(W, C, obs.poles)
            try:
                L = np.array([float(x) for x in Lq])
            except OverflowError:
                L = np.array([math.inf])
            if not np.all(np.isfinite(L)):
                raise ScenarioError(
                    "observer.frequencies",
                    list(obs.frequencies),
                    "frequencies and poles whose placed gain L fits in floats (|L_i| < 1.8e308; "
                    "the simulator needs it)",
                    "Algorithm 1, step 1",
                )
            src = "placement"
        with np.errstate(all="ignore"):  # extreme frequencies: a float guess only
            try:
                achieved = np.linalg.eigvals(W - np.outer(L, C))
            except np.linalg.LinAlgError:
                achieved = np.full(W.shape[0], complex(math.nan, math.nan))
        for arr in (W, C, L):
            arr.setflags(write=False)
        return ObserverDesign(
            kind=self.name,
            L1=None,
            W=W,
            C=C,
            L=L,
            gain_source=src,
            requested_poles=sorted_poles(obs.poles),
            achieved_poles=sorted_poles(achieved),
            L_exact=Lq,
        )

    def error_matrix(self, design: ObserverDesign) -> np.ndarray:
        W, L, C = _matrices(design)
        return W - np.outer(L, C)

    def error_matrix_exact(self, design: ObserverDesign) -> list[list[Fraction]]:
        """``W - L C`` exactly: ``L`` the exact gain (``design.L_exact``, else the float ``L``)."""
        W, L, C = _matrices(design)
        Lq = design.L_exact if design.L_exact is not None else tuple(Fraction(float(x)) for x in L)
        Cq = [Fraction(float(c)) for c in C]
        n = W.shape[0]
        return [[Fraction(float(W[i, j])) - Lq[i] * Cq[j] for j in range(n)] for i in range(n)]

    def state_size(self, design: ObserverDesign) -> int:
        return int(np.asarray(design.L).size)

    def initial_state(self, design: ObserverDesign, sigma0: float) -> np.ndarray:
        return -np.asarray(design.L, dtype=float) * sigma0

    def rhs(self, design: ObserverDesign, z: Any, sig: Any, grad: Any, b2: Any, b1u: Any) -> Any:
        L, W, C = np.asarray(design.L), np.asarray(design.W), np.asarray(design.C)
        q = L * sig
        ell = np.outer(L, grad)
        return (W - np.outer(ell @ b2, C)) @ z + W @ q - ell @ (b2 * float(C @ q) + b1u)

    def estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        L, C = np.asarray(design.L), np.asarray(design.C)
        return float(C @ (z + L * sig))

    def casadi_rhs(
        self, design: ObserverDesign, z: Any, sig: Any, grad: Any, b2: Any, b1u: Any
    ) -> Any:
        import casadi as ca

        L = ca.DM(np.asarray(design.L))
        W = ca.DM(np.asarray(design.W))
        C = ca.DM(np.asarray(design.C)).T
        q = L * sig
        ell = ca.mtimes(L, grad)
        return (
            ca.mtimes(W - ca.mtimes(ca.mtimes(ell, b2), C), z)
            + ca.mtimes(W, q)
            - ca.mtimes(ell, b2 * ca.mtimes(C, q) + b1u)
        )

    def casadi_estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        import casadi as ca

        L = ca.DM(np.asarray(design.L))
        C = ca.DM(np.asarray(design.C)).T
        return ca.mtimes(C, z + L * sig)

    def casadi_state_estimate(self, design: ObserverDesign, z: Any, sig: Any) -> Any:
        """``dhat = z2 + q2(xi)`` (19), (21): the estimate of the exosystem state (18)."""
        import casadi as ca

        return z + ca.DM(np.asarray(design.L)) * sig

    def error_bound(self, design: ObserverDesign, t: Any, e0: float, rate_sup: float) -> Any:
        return dob19_transient_bound(t, self.error_matrix(design), np.asarray(design.C), e0)

    def certificate_error_bounds(
        self,
        sc: Any,
        design: ObserverDesign,
        quantities: dict[str, Any],
        data: Mapping[str, Any],
    ) -> dict[str, Any]:
        """Proposition 2: the transient peak of ``W - L C`` (22), (32) and Assumption 2."""
        from drmpc_verify.certify.context import proposition2_error_bounds

        return proposition2_error_bounds(sc, design, data["S"], quantities)

    def stability_checks(self, cx: Any) -> list[Any]:
        """Proposition 2: ``W - L C`` Hurwitz (eigenvalue enclosure), ``(C, W)`` detectable."""
        from drmpc_verify.certify.static import proposition2_exosystem

        return proposition2_exosystem(cx)


def _matrices(design: ObserverDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if design.W is None or design.L is None or design.C is None:
        raise ValueError("a DOB (19) design needs W, L and C")  # design() always sets them
    return design.W, design.L, design.C


def _check_observable(freqs: tuple[float, ...], C: tuple[float, ...], path: str) -> None:
    """Reject ``(C, W)`` that is not detectable (Proposition 2), field by field."""
    # Detectability of (C, W) (Proposition 2).  W has all its eigenvalues on
    # the imaginary axis, so detectable == observable: PBH at +-i c_i needs the
    # frequencies pairwise distinct and each block's pair of C entries nonzero.
    for i in range(len(freqs)):
        for j in range(i):
            if freqs[i] == freqs[j]:
                raise ScenarioError(
                    f"{path}.frequencies",
                    list(freqs),
                    "pairwise distinct frequencies ((C, W) is unobservable "
                    "with a scalar output otherwise)",
                    "Proposition 2, (18)",
                )
        if C[2 * i] == 0.0 and C[2 * i + 1] == 0.0:
            raise ScenarioError(
                f"{path}.C",
                list(C),
                f"a nonzero pair C[{2 * i}], C[{2 * i + 1}] for frequency "
                f"{freqs[i]!r} ((C, W) is unobservable otherwise)",
                "Proposition 2, (18)",
            )


def _parse_poles(t: dict[str, Any], path: str, m: int) -> tuple[complex, ...]:
    """The ``poles`` to place (Algorithm 1, step 1): 2m distinct, stable, in conjugate pairs."""
    poles: tuple[complex, ...] = ()
    if "poles" in t:
        raw = t["poles"]
        if not isinstance(raw, list):
            raise ScenarioError(f"{path}.poles", raw, "a list of poles", "Algorithm 1")
        poles = tuple(v.pole(x, f"{path}.poles[{i}]") for i, x in enumerate(raw))
        if len(poles) != 2 * m:
            raise ScenarioError(
                f"{path}.poles", raw, f"exactly {2 * m} poles (2m, m = {m})", "Algorithm 1"
            )
        for i, z in enumerate(poles):
            if not z.real < 0:
                raise ScenarioError(
                    f"{path}.poles[{i}]",
                    raw[i],
                    "real part < 0 (open left half-plane)",
                    "Algorithm 1, step 1",
                )
            for j in range(i):
                if abs(z - poles[j]) <= 1e-9 * max(1.0, abs(z)):
                    raise ScenarioError(
                        f"{path}.poles[{i}]",
                        raw[i],
                        f"distinct poles (equals poles[{j}]; single-output "
                        "placement needs distinct poles)",
                        "Algorithm 1, step 1",
                    )
        for i, z in enumerate(poles):
            if z.imag != 0.0 and not any(
                abs(w - z.conjugate()) <= 1e-12 * max(1.0, abs(z)) for w in poles
            ):
                raise ScenarioError(
                    f"{path}.poles[{i}]", raw[i], "complex poles in conjugate pairs", "Algorithm 1"
                )
    return poles


def exosystem_W(frequencies: Sequence[float]) -> np.ndarray:
    """``W = blockdiag(W_i)``, ``W_i = [[0, c_i], [-c_i, 0]]`` of (18).

    Parameters
    ----------
    frequencies : sequence of float
        Frequencies ``c_i`` of the exosystem's harmonic blocks (rad/s); ``(2.5, 1.25)`` in Sec. VI.

    Returns
    -------
    (2m, 2m) ndarray
        ``W``, ``m = len(frequencies)``.

    Notes
    -----
    Implements ``W`` of (18).
    """
    m = len(frequencies)
    W = np.zeros((2 * m, 2 * m))
    for i, c in enumerate(frequencies):
        W[2 * i, 2 * i + 1] = c
        W[2 * i + 1, 2 * i] = -c
    return W


def pbh_margin(W: np.ndarray, C: np.ndarray) -> float:
    """Smallest singular value of the PBH matrices ``[lambda I - W; C]`` over the eigenvalues of W.

    Positive iff ``(C, W)`` is observable; since every eigenvalue of W is on the
    imaginary axis, observable == detectable here (Proposition 2).

    Parameters
    ----------
    W : (2m, 2m) ndarray
        Exosystem matrix of (18).
    C : (2m,) ndarray
        Output row of (18).

    Returns
    -------
    float
        ``min_lambda sigma_min([lambda I - W; C])`` (``> 0``: observable).
    """
    n = W.shape[0]
    out = math.inf
    for lam in np.linalg.eigvals(W):
        M = np.vstack([lam * np.eye(n) - W, np.atleast_2d(C).astype(complex)])
        out = min(out, float(np.linalg.svd(M, compute_uv=False)[-1]))
    return out


def place_gain(
    W: np.ndarray, C: np.ndarray, poles: Sequence[complex], *, method: str = "ackermann"
) -> np.ndarray:
    """Observer gain ``L`` (2m,) with ``eig(W - L C) = poles``.

    For a single output the placing gain is unique, so Ackermann's formula
    ``L = p(W) O^{-1} e_n`` (``O`` the observability matrix, ``p`` the desired
    characteristic polynomial) and python-control's ``place`` on the dual
    system give the same ``L``; ``method="control"`` uses the latter (its
    import costs about a second, which the fast ``certify`` path avoids).
    The tests check that both agree.

    Parameters
    ----------
    W, C : ndarray
        The exosystem (18), as in :func:`pbh_margin`.
    poles : sequence of complex
        Wanted eigenvalues of ``W - L C`` (``2m`` of them, complex ones in conjugate pairs);
        ``[-1, -2, -1.5, -3]`` in Sec. VI.
    method : {"ackermann", "control"}, optional
        Ackermann's formula (default) or python-control's ``place``.

    Returns
    -------
    (2m,) ndarray
        The gain ``L`` (the paper prints ``[5.2000, 6.5653, 3.3807, 2.3000]``).

    Raises
    ------
    OptionError
        On an unknown ``method``.
    ScenarioError
        If the poles cannot be placed (e.g. ``(C, W)`` not observable).

    Notes
    -----
    Implements step 1 of Algorithm 1 and (22): ``e_d' = (W - L C) e_d``.
    """
    Cm = np.atleast_2d(np.asarray(C, dtype=float))
    plist = [complex(p) for p in poles]
    if method == "control":
        import control

        try:
            K = control.place(W.T, Cm.T, plist)
        except Exception as exc:  # python-control raises ValueError/ControlArgument
            raise ScenarioError(
                "observer.poles",
                plist,
                f"poles that placement accepts ({exc})",
                "Algorithm 1, step 1",
            ) from None
        return np.asarray(K, dtype=float).reshape(-1)
    if method != "ackermann":
        raise OptionError("placement method", method, ["ackermann", "control"])
    return np.array([float(x) for x in place_gain_exact(W, C, plist)])


def _poly_exact(poles: Sequence[complex]) -> list[Fraction]:
    """Real parts of the coefficients of ``prod (s - p_i)``, exactly (highest power first)."""
    coeffs: list[tuple[Fraction, Fraction]] = [(Fraction(1), Fraction(0))]
    for p in poles:
        pr, pi = Fraction(p.real), Fraction(p.imag)
        new = coeffs + [(Fraction(0), Fraction(0))]
        for k, (cr, ci) in enumerate(coeffs):  # new[k+1] -= p * coeffs[k]
            nr, ni = new[k + 1]
            new[k + 1] = (nr - (pr * cr - pi * ci), ni - (pr * ci + pi * cr))
        coeffs = new
    return [cr for cr, _ in coeffs]


def _solve_exact(M: list[list[Fraction]], b: list[Fraction]) -> list[Fraction] | None:
    """Solve ``M x = b`` by Gaussian elimination over the rationals (None if singular)."""
    n = len(M)
    A = [row[:] + [b[i]] for i, row in enumerate(M)]
    for j in range(n):
        piv = next((i for i in range(j, n) if A[i][j] != 0), None)
        if piv is None:
            return None
        A[j], A[piv] = A[piv], A[j]
        for i in range(n):
            if i != j and A[i][j] != 0:
                f = A[i][j] / A[j][j]
                A[i] = [x - f * y for x, y in zip(A[i], A[j], strict=True)]
    return [A[i][n] / A[i][i] for i in range(n)]


def place_gain_exact(W: Any, C: Any, poles: Sequence[complex]) -> tuple[Fraction, ...]:
    """Exact observer gain ``L`` with ``charpoly(W - L C) = Re prod (s - p_i)``.

    Parameters
    ----------
    W : (n, n) array_like
        Float matrix, taken as exact (the exosystem (18)).
    C : (n,) array_like
        Output row, taken as exact.
    poles : sequence of complex
        Requested poles (conjugate pairs); the polynomial's real part is placed, which
        is exactly ``prod (s - p_i)`` for exact conjugate pairs.

    Returns
    -------
    tuple of Fraction
        Ackermann's ``L = p(W) O^{-1} e_n`` in rational arithmetic.

    Raises
    ------
    ScenarioError
        If the number of poles is not ``n`` or ``(C, W)`` is (exactly) unobservable.

    Notes
    -----
    Implements step 1 of Algorithm 1 for (22).  Exact arithmetic matters at extreme
    frequencies: with ``c = 1e50`` the float formula declared an observable pair
    unobservable (float rank of ``O``), and rounding ``W - L C`` can move its eigenvalues
    across the imaginary axis.
    """
    Wf = np.asarray(W, dtype=float)
    n = Wf.shape[0]
    plist = [complex(p) for p in poles]
    if len(plist) != n:
        raise ScenarioError("observer.poles", plist, f"exactly {n} poles", "Algorithm 1, step 1")
    Wq = [[Fraction(float(x)) for x in row] for row in Wf]
    Cq = [Fraction(float(x)) for x in np.asarray(C, dtype=float).reshape(-1)]

    def vecmat(vv: list[Fraction]) -> list[Fraction]:
        return [sum((vv[i] * Wq[i][j] for i in range(n)), Fraction(0)) for j in range(n)]

    def matmul(X: list[list[Fraction]], Y: list[list[Fraction]]) -> list[list[Fraction]]:
        return [
            [sum((X[i][k] * Y[k][j] for k in range(n)), Fraction(0)) for j in range(n)]
            for i in range(n)
        ]

    rows = [Cq]
    for _ in range(n - 1):
        rows.append(vecmat(rows[-1]))
    x = _solve_exact(rows, [Fraction(0)] * (n - 1) + [Fraction(1)])
    if x is None:
        raise ScenarioError(
            "observer.C", [float(c) for c in Cq], "(C, W) observable", "Proposition 2"
        )
    pW = [[Fraction(0)] * n for _ in range(n)]
    for c in _poly_exact(plist):
        pW = matmul(pW, Wq)
        for i in range(n):
            pW[i][i] += c
    return tuple(sum((pW[i][k] * x[k] for k in range(n)), Fraction(0)) for i in range(n))


def q2(xi, L: np.ndarray, xp: Any = None):
    """(21): ``q2 = L (x cos th + y sin th)``.

    Parameters
    ----------
    xi : (3,) array_like or casadi.SX
        Follower pose ``xi_f = [x, y, theta]`` (m, m, rad).
    L : (2m,) ndarray
        Observer gain ``L = L2`` of (21)-(22), placed so that ``W - L C`` is Hurwitz.
    xp : module, optional
        Array module: NumPy when ``None`` (the default) or ``casadi`` (then the arguments may be
        SX/MX symbols and the result is a CasADi column).

    Returns
    -------
    (2m,) ndarray or casadi.SX
        ``q2(xi)``.

    Notes
    -----
    Implements ``q2`` of (21); ``d^ = z2 + q2`` in (19).
    """
    xp = np if xp is None else xp
    return L * (xi[0] * xp.cos(xi[2]) + xi[1] * xp.sin(xi[2]))


def ell2(xi, L: np.ndarray) -> np.ndarray:
    """``l2 = dq2/dxi`` (2m, 3), below (21).

    Parameters
    ----------
    xi : (3,) array_like
        Follower pose ``xi_f = [x, y, theta]`` (m, m, rad).
    L : (2m,) ndarray
        Observer gain ``L`` of (21).

    Returns
    -------
    (2m, 3) ndarray
        ``L [cos th, sin th, y cos th - x sin th]`` (outer product).

    Notes
    -----
    Implements ``l2 = dq2/dxi`` of (19), with ``q2`` of (21).
    """
    c, s = math.cos(xi[2]), math.sin(xi[2])
    return np.outer(L, np.array([c, s, xi[1] * c - xi[0] * s]))


def dob19_rhs(
    z2: np.ndarray, xi, u, W: np.ndarray, L: np.ndarray, C: np.ndarray, rho: float
) -> np.ndarray:
    """(19): ``z2' = (W - l2 B2 C) z2 + W q2 - l2 (B2 C q2 + B1 u)``; ``dhat = z2 + q2``.

    Parameters
    ----------
    z2 : (2m,) ndarray
        Observer state ``z2``.
    xi : (3,) array_like
        Follower pose ``xi_f = [x, y, theta]`` (m, m, rad).
    u : (2,) array_like
        Applied input ``u_f = [v_f, omega_f]`` (m/s, rad/s).
    W : (2m, 2m) ndarray
        Exosystem matrix of (18) (:func:`exosystem_W`).
    L : (2m,) ndarray
        Observer gain of (21).
    C : (2m,) ndarray
        Output row of (18), ``d_v = C d``.
    rho : float
        Half the wheel base, the offset of the head point (m); 0.0267 m in Sec. VI.

    Returns
    -------
    (2m,) ndarray
        ``z2'``.

    Notes
    -----
    Implements (19) with ``q2``, ``l2`` of (21).
    """
    th = xi[2]
    l2 = ell2(xi, L)
    qq = q2(xi, L)
    b2 = B2(th)
    return (
        (W - np.outer(l2 @ b2, C)) @ z2
        + W @ qq
        - l2 @ (b2 * float(C @ qq) + B1(th, rho) @ np.asarray(u))
    )


def exosystem_state(
    dist: Disturbance, frequencies: Sequence[float], C: Sequence[float], t0: float = 0.0
) -> np.ndarray | None:
    """State ``d(t0)`` of (18) that generates a harmonic disturbance, or ``None`` if out of class.

    With ``W_i = [[0, c], [-c, 0]]`` the block solution is
    ``(R sin(c t + psi), R cos(c t + psi))``; ``C_i = (ca, cb)`` outputs
    ``R |C_i| sin(c t + psi + atan2(cb, ca))``.  Terms of equal frequency are
    merged; a nonzero term at a frequency that W does not contain (or a
    constant term) makes the disturbance out of the observer's class.

    Parameters
    ----------
    dist : Disturbance
        The scenario's disturbance; only ``model = "harmonic"`` can be in class.
    frequencies : sequence of float
        Frequencies ``c_i`` of the exosystem (18) (rad/s), compared exactly with the terms'.
    C : sequence of float
        Output row of (18), length ``2 m``.
    t0 : float, optional
        Initial time (s), 0 by default.

    Returns
    -------
    (2m,) ndarray or None
        ``d(t0)`` with ``C d(t) = d_v(t)`` for all ``t``, or ``None``.

    Notes
    -----
    Solves (18) for the initial state; ``||d(t0)||`` enters Assumption 2.
    """
    if dist.model != "harmonic":
        return None
    freqs = list(frequencies)
    # Merge terms by frequency into phasors A e^{i phi} (sin convention).
    phasor: dict[float, complex] = {}
    for term in dist.terms:
        A, c, phi = term.as_sine()
        phasor[c] = phasor.get(c, 0j) + A * complex(math.cos(phi), math.sin(phi))
    d0 = np.zeros(2 * len(freqs))
    for c, ph in phasor.items():
        if abs(ph) == 0.0:
            continue
        if c not in freqs:
            return None
        i = freqs.index(c)
        ca, cb = float(C[2 * i]), float(C[2 * i + 1])
        g = math.hypot(ca, cb)
        R = abs(ph) / g
        psi = math.atan2(ph.imag, ph.real) - math.atan2(cb, ca)
        arg = c * t0 + psi
        d0[2 * i] = R * math.sin(arg)
        d0[2 * i + 1] = R * math.cos(arg)
    return d0


def dob19_transient_bound(t: Any, A: np.ndarray, C: np.ndarray, ed0_norm: float) -> np.ndarray:
    """``||C e^{A t}|| ||e_d(t0)||``, the exact transient bound on ``|e_dv(t)|`` for DOB (19).

    Parameters
    ----------
    t : array_like
        Times since ``t0`` (s).
    A : (n, n) array_like
        ``W - L C`` of (22).
    C : (n,) array_like
        The output row of (18).
    ed0_norm : float
        ``||e_d(t0)||``.

    Notes
    -----
    From (22): ``e_dv(t) = C e^{(W-LC)(t-t0)} e_d(t0)``; (32) and Theorem 1 (2) bound this
    further by ``||C|| sup_t ||e^{At}|| ||e_d(t0)||``.  The row vector ``C e^{At}`` is
    ``(C V) diag(e^{lambda t}) V^{-1}`` when ``A = V diag(lambda) V^{-1}`` has distinct
    eigenvalues and a well-conditioned ``V``; that form is used for many ``t`` after it agrees
    with ``scipy.linalg.expm`` at four of them, the first and the last included (to ``1e-12 ||C||``, far below the
    monitors' tolerances), else ``expm`` is evaluated at every ``t``.
    """
    from scipy.linalg import expm

    t = np.atleast_1d(np.asarray(t, dtype=float))
    A = np.asarray(A, dtype=float)
    C = np.asarray(C, dtype=float).reshape(1, -1)
    flat = t.reshape(-1)

    def direct(ts: np.ndarray) -> np.ndarray:
        return np.array([float(np.linalg.norm(C @ expm(A * ti))) for ti in ts])

    if flat.size > 32:
        lam, V = np.linalg.eig(A)
        gaps = np.abs(lam[:, None] - lam[None, :]) + np.eye(lam.size)
        if np.all(np.isfinite(lam)) and gaps.min() > 1e-6 and np.linalg.cond(V) < 1e8:
            rows = ((C @ V) * np.exp(np.outer(flat, lam))) @ np.linalg.inv(V)
            vals = np.linalg.norm(rows.real, axis=1)
            pick = np.unique(np.linspace(0, flat.size - 1, 4).round().astype(int))
            scale = max(float(np.linalg.norm(C)), 1e-300)
            if np.all(np.abs(vals[pick] - direct(flat[pick])) <= 1e-12 * scale):
                return (vals * ed0_norm).reshape(t.shape)
    return (direct(flat) * ed0_norm).reshape(t.shape)
