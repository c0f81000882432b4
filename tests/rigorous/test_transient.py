"""Certified transient peak sup_t ||e^{At}||_2 (Theorem 1 (2)): checked against SciPy and mpmath.

Every enclosure is checked independently: dense float sampling with SciPy's
``expm`` (must lie below ``upper``), a 50-digit mpmath evaluation at the reported
``t_peak`` (must lie in ``[lower, upper]``) and, for 2x2 matrices, the exact local
maximum of the closed-form singular value found with mpmath.
"""

from __future__ import annotations

import json
import math

import flint
import mpmath as mp
import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from drmpc_verify.errors import DrmpcError, ScenarioError
from drmpc_verify.rigorous.matrix import NotHurwitzError, expm_enclosure, norm2_enclosure
from drmpc_verify.rigorous.transient import TransientEnclosure, transient_peak
from tests.tolerances import MP_DPS, RTOL_FLOAT

#: requested width in the paper case (the brief: <= 1e-6, aim 1e-8)
WIDTH_PAPER = 1e-6


def _paper_A() -> np.ndarray:
    """W - L C of Sec. VI with L placed at [-1, -2, -1.5, -3] by Ackermann's formula.

    (The observer module places the gain with python-control; recomputing it here
    keeps this test independent of that module and of python-control's start-up time.)
    """
    W = np.zeros((4, 4))
    W[0, 1], W[1, 0], W[2, 3], W[3, 2] = 2.5, -2.5, 1.25, -1.25
    C = np.array([[1.0, 0.0, 0.0, 1.0]])
    At, Bt = W.T, C.T  # dual pair: L^T = acker(W^T, C^T, poles)
    ctrb = np.hstack([np.linalg.matrix_power(At, k) @ Bt for k in range(4)])
    phi = np.eye(4)
    for p in (-1.0, -2.0, -1.5, -3.0):
        phi = phi @ (At - p * np.eye(4))
    K = np.linalg.solve(ctrb.T, np.eye(4)[:, [3]]).T @ phi
    return W - K.T @ C


def _blas_thread_calls() -> list[tuple[object, object]]:
    """(get, set) functions of every OpenBLAS loaded in this process (NumPy's and SciPy's)."""
    import ctypes

    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower()}
    except OSError:
        return []
    names = [
        ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
        ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
        ("openblas_get_num_threads", "openblas_set_num_threads"),
    ]
    out = []
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for g, s in names:
            if hasattr(lib, g) and hasattr(lib, s):
                out.append((getattr(lib, g), getattr(lib, s)))
                break
    return out


@pytest.fixture(autouse=True, scope="module")
def _single_threaded_blas():
    """Thousands of 4x4 ``expm`` calls are ~1000x slower with threaded OpenBLAS on a busy
    machine (see NOTES.md, "pin BLAS threads"); pin to one thread here, restore afterwards."""
    calls = _blas_thread_calls()
    old = [get() for get, _ in calls]
    for _, set_ in calls:
        set_(1)
    yield
    for (_, set_), n in zip(calls, old, strict=True):
        set_(n)


def _expm_norms(A: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """||expm(A t)||_2 for every t (SciPy, batched)."""
    E = sl.expm(A[None, :, :] * np.asarray(ts, dtype=float)[:, None, None])
    return np.linalg.norm(E, 2, axis=(1, 2))


def _sampled_max(A: np.ndarray, T: float, n: int = 3000) -> tuple[float, float]:
    """Float max of ||expm(A t)|| on a grid of [0, T] (uniform + geometric), refined locally."""
    ts = np.unique(np.concatenate([np.linspace(0.0, T, n), np.geomspace(1e-7 * T, T, n // 3)]))
    vals = _expm_norms(A, ts)
    i = int(np.argmax(vals))
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    best_t, best = float(ts[i]), float(vals[i])
    if hi > lo:
        r = minimize_scalar(
            lambda t: -np.linalg.norm(sl.expm(A * t), 2),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-13 * max(hi, 1e-300)},
        )
        if -r.fun > best:
            best_t, best = float(r.x), float(-r.fun)
    return best_t, best


def _mp_norm(A: np.ndarray, t: float) -> mp.mpf:
    with mp.workdps(MP_DPS):
        E = mp.expm(mp.matrix(A.tolist()) * mp.mpf(t))
        return max(mp.svd_r(E, compute_uv=False))


def _check_enclosure(A: np.ndarray, enc: TransientEnclosure) -> None:
    assert 1.0 <= enc.lower <= enc.upper
    assert enc.rel_width == pytest.approx((enc.upper - enc.lower) / enc.lower, rel=1e-6, abs=1e-17)
    # the certified lower bound is attained at t_peak: 50-digit check
    v = _mp_norm(A, enc.t_peak)
    assert mp.mpf(enc.lower) <= v <= mp.mpf(enc.upper)
    # dense float sampling never exceeds the certified upper bound
    T = max(enc.t_tail, 1e-9) * 1.5
    t_s, s_max = _sampled_max(A, T)
    assert s_max <= enc.upper * (1 + RTOL_FLOAT)
    # ... and the sampled maximum is found at the certified level
    assert enc.lower <= s_max * (1 + RTOL_FLOAT) or enc.lower <= float(v)


# --------------------------------------------------------------------------- paper case


@pytest.fixture(scope="module")
def paper() -> tuple[np.ndarray, TransientEnclosure]:
    A = _paper_A()
    return A, transient_peak(A)


def test_paper_gain_places_requested_poles() -> None:
    A = _paper_A()
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A).real), [-3, -2, -1.5, -1], rtol=1e-9)


def test_paper_case_width_and_soundness(paper) -> None:
    A, enc = paper
    assert enc.rel_width <= WIDTH_PAPER
    _check_enclosure(A, enc)
    assert enc.intervals > 0 and enc.t_tail > enc.t_peak > 0


def test_paper_case_mpmath_agrees_with_lower_to_the_width(paper) -> None:
    A, enc = paper
    v = _mp_norm(A, enc.t_peak)
    assert abs(v - mp.mpf(enc.lower)) <= enc.rel_width * enc.lower
    # the true peak (mpmath: root of d/dt sigma_max = u^T A e^{At} v near t_peak) is inside
    with mp.workdps(MP_DPS):
        Am = mp.matrix(A.tolist())

        def dsigma(t):
            E = mp.expm(Am * t)
            U, S, V = mp.svd_r(E)
            i = max(range(len(S)), key=lambda k: S[k])
            return (U[:, i].T * Am * E * V[i, :].T)[0]

        tp = mp.findroot(dsigma, mp.mpf(enc.t_peak), verify=False)
        assert abs(tp - enc.t_peak) < 1e-6
        vmax = _mp_norm(A, tp)
    assert mp.mpf(enc.lower) <= vmax <= mp.mpf(enc.upper)
    assert vmax - mp.mpf(enc.lower) <= enc.rel_width * enc.lower


@settings(max_examples=30, deadline=None)
@given(t=st.floats(min_value=0.0, max_value=12.0, allow_nan=False))
def test_paper_case_encloses_every_sampled_time(paper, t) -> None:
    A, enc = paper
    assert np.linalg.norm(sl.expm(A * t), 2) <= enc.upper * (1 + RTOL_FLOAT)


def test_printed_gain_case() -> None:
    W = np.zeros((4, 4))
    W[0, 1], W[1, 0], W[2, 3], W[3, 2] = 2.5, -2.5, 1.25, -1.25
    Lp = np.array([5.2, 6.5653, 3.3807, 2.3])  # printed in Sec. VI (an input here)
    A = W - np.outer(Lp, [1.0, 0.0, 0.0, 1.0])
    enc = transient_peak(A)
    assert enc.rel_width <= WIDTH_PAPER
    _check_enclosure(A, enc)


# --------------------------------------------------------------------------- non-normal


def _jordan_like() -> np.ndarray:
    # fast poles with strong coupling: the peak is reached within 0.05 s
    return np.diag([-50.0, -60.0, -70.0, -80.0]) + np.diag([400.0, 400.0, 400.0], 1)


NON_NORMAL = {
    "coupled_2x2": np.array([[-1.0, 1000.0], [0.0, -2.0]]),
    "stiff_2x2": np.array([[-100.0, 1e4], [0.0, -200.0]]),
    "jordan_like_4x4": _jordan_like(),
    "very_fast_2x2": np.array([[-1e4, 1e6], [0.0, -2e4]]),
}


@pytest.mark.parametrize("name", sorted(NON_NORMAL))
def test_strongly_non_normal(name: str) -> None:
    A = NON_NORMAL[name]
    enc = transient_peak(A)
    assert enc.rel_width <= WIDTH_PAPER
    _check_enclosure(A, enc)


def _mp_peak_2x2(A: np.ndarray, t0: float) -> mp.mpf:
    """Exact local maximum of ||e^{At}||_2 near t0 for an upper-triangular 2x2 A (mpmath)."""
    a, b, d = (mp.mpf(float(x)) for x in (A[0, 0], A[0, 1], A[1, 1]))

    def sig2(t):
        e1, e2 = mp.exp(a * t), mp.exp(d * t)
        off = b * (e1 - e2) / (a - d) if a != d else b * t * e1
        fro = e1**2 + e2**2 + off**2
        det = e1 * e2
        return (fro + mp.sqrt(fro**2 - 4 * det**2)) / 2

    with mp.workdps(MP_DPS):
        ts = mp.findroot(lambda t: mp.diff(sig2, t) / sig2(t), mp.mpf(t0), verify=False)
        assert abs(mp.diff(sig2, ts) / sig2(ts)) < mp.mpf(10) ** (-MP_DPS // 2)
        return mp.sqrt(sig2(ts))


@pytest.mark.parametrize("name", ["coupled_2x2", "stiff_2x2", "very_fast_2x2"])
def test_non_normal_2x2_against_exact_peak(name: str) -> None:
    A = NON_NORMAL[name]
    enc = transient_peak(A)
    peak = _mp_peak_2x2(A, enc.t_peak)
    assert mp.mpf(enc.lower) <= peak <= mp.mpf(enc.upper)


def test_jordan_like_peak_is_early_and_large() -> None:
    A = _jordan_like()
    enc = transient_peak(A)
    assert 0.0 < enc.t_peak < 0.05
    # the float sampler agrees with the certified value to the width
    _, s = _sampled_max(A, 0.2, n=2000)
    assert abs(s - enc.lower) <= 2 * enc.rel_width * enc.lower + 1e-12 * s


def test_peak_within_first_millisecond_is_found() -> None:
    A = NON_NORMAL["very_fast_2x2"]
    enc = transient_peak(A)
    assert enc.t_peak < 1e-3
    assert enc.lower > 20.0  # the transient is large: norm 1 at t = 0 is far from the peak


@st.composite
def triangular_hurwitz(draw) -> np.ndarray:
    n = draw(st.integers(min_value=2, max_value=3))
    diag = [-draw(st.floats(min_value=0.05, max_value=50.0)) for _ in range(n)]
    A = np.diag(diag)
    for i in range(n):
        for j in range(i + 1, n):
            A[i, j] = draw(st.floats(min_value=-1e3, max_value=1e3))
    return A


@settings(max_examples=30, deadline=None)
@given(A=triangular_hurwitz())
def test_random_triangular_hurwitz(A: np.ndarray) -> None:
    enc = transient_peak(A, rtol=1e-7)
    assert enc.lower <= enc.upper
    # the lower bound is attained at t_peak (float evaluation, tiny slack)
    assert enc.lower <= np.linalg.norm(sl.expm(A * enc.t_peak), 2) * (1 + RTOL_FLOAT)
    T = max(enc.t_tail, 1e-6)
    ts = np.concatenate([np.linspace(0.0, T, 160), np.geomspace(1e-6 * T, T, 80)])
    s = float(np.max(_expm_norms(A, ts)))
    assert s <= enc.upper * (1 + RTOL_FLOAT)
    assert enc.rel_width <= 1e-7 or "max_intervals" in enc.method


def test_budget_exhausted_is_honest() -> None:
    A = NON_NORMAL["coupled_2x2"]
    full = transient_peak(A)
    cut = transient_peak(A, max_intervals=20)
    assert "max_intervals" in cut.method
    assert cut.upper >= full.upper * (1 - RTOL_FLOAT)
    assert cut.lower <= full.upper
    _, s = _sampled_max(A, 3.0)
    assert s <= cut.upper * (1 + RTOL_FLOAT)


# --------------------------------------------------------------------------- fast path, errors


@pytest.mark.parametrize(
    "A",
    [
        -np.diag([1.0, 2.0, 3.0]),
        np.array([[-2.0, 0.5], [0.5, -1.0]]),
        np.array([[-1.0, 1.0], [-1.0, -1.0]]),  # not symmetric, A + A^T = -2 I
        np.array([[0.0, 1.0], [-1.0, -1.0]]),  # mu2(A) = 0 exactly
        np.array([[-3.0]]),
    ],
    ids=["diag", "sym", "rotation", "mu2_zero", "scalar"],
)
def test_log_norm_nonpositive_gives_one_at_zero(A: np.ndarray) -> None:
    enc = transient_peak(A)
    assert (enc.lower, enc.upper, enc.t_peak) == (1.0, 1.0, 0.0)
    _, s = _sampled_max(A, 10.0, n=500)
    assert s <= 1.0 + RTOL_FLOAT


@pytest.mark.parametrize(
    "A",
    [
        np.array([[0.0, 1.0], [-1.0, 0.0]]),  # eigenvalues +-i
        np.array([[-1.0, 0.0], [0.0, 0.0]]),  # eigenvalue 0
        np.array([[1.0, 5.0], [0.0, -2.0]]),  # eigenvalue +1
        np.zeros((3, 3)),
    ],
    ids=["center", "zero_eig", "unstable", "zero"],
)
def test_not_hurwitz_raises(A: np.ndarray) -> None:
    with pytest.raises(NotHurwitzError) as info:
        transient_peak(A)
    assert "\n" not in str(info.value) and "Hurwitz" in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, DrmpcError)


@pytest.mark.parametrize(
    "A",
    [
        np.array([[np.nan, 0.0], [0.0, -1.0]]),
        np.array([[-np.inf, 0.0], [0.0, -1.0]]),
        np.ones((2, 3)) * -1.0,
        np.array([[-1.0 + 1j]]),
        np.zeros((0, 0)),
    ],
    ids=["nan", "inf", "rectangular", "complex", "empty"],
)
def test_malformed_matrix_raises(A: np.ndarray) -> None:
    with pytest.raises(ValueError) as info:
        transient_peak(A)
    assert isinstance(info.value, NotHurwitzError)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "kw", [{"rtol": 0.0}, {"rtol": math.nan}, {"prec": 10}, {"max_intervals": 0}]
)
def test_bad_options_raise(kw) -> None:
    with pytest.raises(ScenarioError):
        transient_peak(-np.eye(2), **kw)


def test_precision_is_restored() -> None:
    old = flint.ctx.prec
    transient_peak(NON_NORMAL["coupled_2x2"], prec=200)
    assert flint.ctx.prec == old
    with pytest.raises(NotHurwitzError):
        transient_peak(np.eye(2), prec=200)
    assert flint.ctx.prec == old


def test_to_dict_is_json_safe(paper) -> None:
    _, enc = paper
    d = json.loads(json.dumps(enc.to_dict(), allow_nan=False))
    assert d["lower"] == enc.lower and d["upper"] == enc.upper and d["method"] == enc.method
    with pytest.raises(AttributeError):
        enc.lower = 0.0  # type: ignore[misc]


def test_ill_conditioned_lyapunov_certificate() -> None:
    # kappa(P) ~ 1e21: the float Lyapunov solution is not even positive definite;
    # the certificate falls back to a double-precision arb solve
    A = np.array(
        [
            [-5.84073013e-01, 8.27492473e01, 4.20709717e02, 2.10584064e01, 1.10238488e03],
            [0.0, -3.10212015e-01, -9.34627595e02, 6.65589184e02, -3.40987013e01],
            [0.0, 0.0, -4.88789931e01, 7.31513070e02, -2.18137976e02],
            [0.0, 0.0, 0.0, -4.08778337e-01, 7.00247860e02],
            [0.0, 0.0, 0.0, 0.0, -4.63334686e-01],
        ]
    )
    enc = transient_peak(A, rtol=1e-6)
    assert enc.rel_width <= 1e-6
    v = _mp_norm(A, enc.t_peak)
    assert mp.mpf(enc.lower) <= v <= mp.mpf(enc.upper)
    s = float(np.max(_expm_norms(A, np.linspace(0, enc.t_tail, 300))))
    assert s <= enc.upper * (1 + RTOL_FLOAT)


# --------------------------------------------------------------------------- helpers


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_norm2_enclosure_contains_mpmath(data) -> None:
    m = data.draw(st.integers(1, 5))
    n = data.draw(st.integers(1, 5))
    vals = data.draw(st.lists(st.floats(-1e3, 1e3), min_size=m * n, max_size=m * n))
    M = np.array(vals).reshape(m, n)
    lo, hi = norm2_enclosure(M)
    with mp.workdps(MP_DPS):
        s = max(mp.svd_r(mp.matrix(M.tolist()), compute_uv=False)) if np.any(M) else mp.mpf(0)
    assert mp.mpf(lo) <= s <= mp.mpf(hi)
    assert hi - lo <= 1e-12 * max(hi, 1e-300) or hi == 0.0


def test_norm2_enclosure_of_ball_matrix() -> None:
    E = expm_enclosure(NON_NORMAL["coupled_2x2"], math.log(2.0))
    lo, hi = norm2_enclosure(E)
    v = _mp_norm(NON_NORMAL["coupled_2x2"], math.log(2.0))
    assert mp.mpf(lo) <= v <= mp.mpf(hi)


def test_expm_enclosure_contains_mpmath() -> None:
    A = _paper_A()
    t = 1.3
    E = expm_enclosure(A, t)
    with mp.workdps(MP_DPS):
        Em = mp.expm(mp.matrix(A.tolist()) * mp.mpf(t))
        for i in range(4):
            for j in range(4):
                x = E[i, j]
                assert abs(mp.mpf(x.mid().str(40, radius=False)) - Em[i, j]) <= mp.mpf(
                    x.rad().str(5, radius=False)
                ) * (1 + mp.mpf("1e-6")) + mp.mpf("1e-40")


# --------------------------------------------------------------------------- the lemmas
# The end-to-end tests above cannot see an upper bound that is too small by less than
# the distance between ``lower`` and the true peak; the lemmas the proof rests on are
# therefore checked one by one, on intervals anywhere in time (convex pieces included).


def _solver(A: np.ndarray):
    from drmpc_verify.rigorous.matrix import _precision
    from drmpc_verify.rigorous.transient import _Solver

    return _Solver(A, 1e-8, 10**6, 106), _precision(106)


@settings(max_examples=30, deadline=None)
@given(
    name=st.sampled_from(["paper", "coupled_2x2", "jordan_like_4x4"]),
    a_frac=st.floats(0.0, 1.0),
    h_frac=st.floats(1e-4, 1.0),
    tight=st.booleans(),
)
def test_interval_bound_lemma(name: str, a_frac: float, h_frac: float, tight: bool) -> None:
    """U(a, h) >= max_{s in [0, h]} ||e^{A(a+s)}||^2, sampled densely (item 3 of the proof)."""
    from flint import arb

    A = _paper_A() if name == "paper" else NON_NORMAL[name]
    scale = {"paper": 4.0, "coupled_2x2": 3.0, "jordan_like_4x4": 0.15}[name]
    a = a_frac * scale
    h = h_frac * scale / 4
    solver, prec = _solver(A)
    with prec:
        assert not solver.setup()
        pt, _ = solver._new_point(arb(a))
        iv = solver._bound(pt, h, math.inf, tight=tight)
    s = _expm_norms(A, a + np.linspace(0.0, h, 400)) ** 2
    assert float(np.max(s)) <= iv.U * (1 + RTOL_FLOAT)


@settings(max_examples=20, deadline=None)
@given(name=st.sampled_from(["paper", "coupled_2x2", "stiff_2x2"]), t_frac=st.floats(0.0, 1.0))
def test_lyapunov_tail_lemma(name: str, t_frac: float) -> None:
    """lambda_max(E^T P E)/lambda_min(P) >= ||e^{At}||^2 for all later t (item 1)."""
    from flint import arb

    A = _paper_A() if name == "paper" else NON_NORMAL[name]
    T = {"paper": 4.0, "coupled_2x2": 3.0, "stiff_2x2": 0.03}[name]
    t = t_frac * T
    solver, prec = _solver(A)
    with prec:
        solver.setup()
        E, _ = solver._expm_arb(arb(t))
        tail = solver._tail_sq(E, None)
    s = _expm_norms(A, t + np.linspace(0.0, 3 * T, 600)) ** 2
    assert float(np.max(s)) <= tail * (1 + RTOL_FLOAT)


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_certified_eigenvalue_bounds(data) -> None:
    """_lmax_upper / _lmin_lower against 50-digit eigenvalues of random symmetric matrices."""
    from flint import arb_mat

    from drmpc_verify.rigorous.matrix import _lmax_upper, _lmin_lower, _precision

    n = data.draw(st.integers(1, 6))
    vals = data.draw(st.lists(st.floats(-1e3, 1e3), min_size=n * n, max_size=n * n))
    M = np.array(vals).reshape(n, n)
    M = M + M.T
    if data.draw(st.booleans()):  # a cluster at the top (as S(0) = I has)
        M = np.round(M) * 0 + np.diag(np.ones(n)) * 7.0
    with _precision(106):
        Ma = arb_mat(M.tolist())
        hi, lo = _lmax_upper(Ma), _lmin_lower(Ma)
    with mp.workdps(MP_DPS):
        Mm = mp.matrix(M.tolist())
        ev = mp.eigsy(Mm, eigvals_only=True)
        top, bot = max(ev), min(ev)
        # the reference's own error: eigsy is backward stable at MP_DPS digits, so its
        # eigenvalues are within ~||M|| 10^-MP_DPS of the exact ones (an exact 0 can come out
        # as -1e-302 for entries ~1e-251); far below any loss of the certified bounds
        slack = mp.mnorm(Mm, "f") * mp.mpf(10) ** (5 - MP_DPS)
    assert top - slack <= mp.mpf(hi) and mp.mpf(lo) <= bot + slack
    assert hi - float(top) <= 1e-9 * max(1.0, abs(float(top)))
