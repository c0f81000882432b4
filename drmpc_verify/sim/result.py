"""Closed-loop results: :class:`SimulationResult`, its summary, and the saved file format.

File format (``schema = "drmpc-verify/simulation/1"``)
------------------------------------------------------
A NumPy ``.npz`` archive (``numpy.savez_compressed``, written atomically) with one
entry per array field of :class:`SimulationResult` (names as the attributes; string
arrays stored as unicode) and an entry ``metadata``: a 0-d unicode array holding a
JSON document with ``schema``, ``scenario`` (the full ``Scenario.to_dict()``),
``scenario_digest``, ``reading``, ``constants`` (``Problem1Constants.to_dict()``),
``controller``, ``solver``, ``ocp`` (transcription, problem data, build time),
``plant`` (integrator), ``signal`` (the disturbance actually simulated),
``duration``, ``steps_planned``, ``steps_done``, ``termination``, timings and the
package / CasADi versions.  :func:`load_result` reads it back (``allow_pickle`` is
never needed).

Array shapes (``K`` completed steps, ``N`` horizon steps; index ``k`` is ``t_k = k delta``):

========================  ==============  ================================================
name                      shape           meaning
========================  ==============  ================================================
t                         (K+1,)          sampling instants, plus the final time
xi_f, xi_r                (K+1, 3)        follower (3) and reference (1) states
p_rf                      (K+1, 2)        tracking error (4), body frame
theta_rf                  (K+1,)          heading error (5)
d, dhat, e_dv             (K+1,)          ``d_v``, ``dhat_v``, ``e_dv = d_v - dhat_v`` at ``t_k``
u_star                    (K, 2)          ``u~*(t_k|t_k)`` (first input of the plan)
u_applied                 (K, 2)          applied input ((30) for drmpc, else ``u_star``)
index_u_star              (K,)            ``|v|/a + |w|/b`` of ``u_star``
index_applied             (K,)            ``|v|/a + |w|/b`` of ``u_applied``
tightened_index_u_star    (K,)            index of the tightened set (26) of ``u_star``
V                         (K,)            ``V(t_k) = J*`` (NaN where the solve failed)
J_plan                    (K,)            cost (10) of the applied plan (= V, or the candidate's)
solver_status             (K,) str        solver's return status
method                    (K,) str        newton / ipopt-cold / ipopt-fallback / ... / candidate(31)
solver_success            (K,) bool
iterations                (K,)            solver iterations
solve_time                (K,)            solver wall time [s]
candidate_applied         (K,) bool       the solve failed and the candidate (31) was applied
int_abs_e_dv              (K,)            ``int_{t_k}^{t_{k+1}} |e_dv| dtau``
int_abs_residual_dv       (K,)            ``int_{t_k}^{t_{k+1}} |d_v(tau) - c_k| dtau`` with
                                          ``c_k = dhat_v(t_k)`` for drmpc (the held
                                          compensation (30)), else 0: the disturbance left
                                          in (3) (Simpson on the RK4 stage times)
max_abs_e_dv              (K,)            ``max |e_dv|`` over the interval's integrator points
p_fe                      (K, 2)          ``p_f(t_{k+1}) - p~*_f(t_{k+1}|t_k)``
pred_xi                   (K, N+1, 3)     whole predicted nominal trajectory of each plan
pred_u                    (K, N, 2)       whole input sequence of each plan
========================  ==============  ================================================

Runs with implementation effects (:mod:`drmpc_verify.implementation`) also carry
``implementation``: a dict of arrays stored as ``implementation.<name>`` entries
(:mod:`drmpc_verify.sim.effects` lists them); it is empty otherwise, and the file of a
run without effects is as before.  With effects, ``xi_f`` is the *true* pose, and
``u_applied[k]`` is the input computed from the measurement at ``t_k`` as it reaches the
plant (from ``t_k + tau``, after the wheels).
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from drmpc_verify.arrays import readonly as _ro
from drmpc_verify.errors import DrmpcError, ScenarioError

__all__ = ["SCHEMA", "SimulationResult", "SimulationSummary", "load_result"]

SCHEMA = "drmpc-verify/simulation/1"
#: Archive entries of :attr:`SimulationResult.implementation` are stored as ``implementation.<name>``.
IMPL_PREFIX = "implementation."
ACTIVE_TOL = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationSummary:
    """Headline numbers of a run (:meth:`SimulationResult.summary`); ``to_dict`` is JSON-safe.

    ``tightened_constraint_active_interval`` is ``[t_first, t_last + delta]`` over the
    steps where the controller's own input-set index of ``u*`` (the tightened set
    (26) for Problem 1, ``U`` for the baselines) is within ``1e-6`` of 1 (``None`` if
    never), with ``tightened_constraint_active_steps`` and whether those steps are
    contiguous.  ``solve_time_ms`` is over the warm solves (steps ``k >= 1``; the
    first, cold solve is ``first_solve_time_ms``).
    """

    controller: str
    solver: str
    duration: float
    steps: int
    termination: str
    all_solves_succeeded: bool
    failed_steps: list[int]
    failed_times: list[float]
    candidate_steps: int
    fallback_steps: int
    final_tracking_error: float
    settling_time: float
    max_tracking_error_after_settling: float
    max_estimation_error_after_settling: float
    max_applied_constraint_index: float
    max_u_star_constraint_index: float
    input_set: str
    tightened_constraint_active_interval: list[float] | None
    tightened_constraint_active_steps: int
    tightened_constraint_active_contiguous: bool
    solve_time_ms: dict[str, float]
    first_solve_time_ms: float
    iterations: dict[str, float]
    build_time_s: float
    loop_time_s: float
    wall_time_s: float
    #: the readings the run was made under (ambiguities B, C, D; the compensation is
    #: what the simulator applied)
    reading: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe: non-finite numbers follow :mod:`drmpc_verify.jsonio` (``"nan"``, ...)."""
        from drmpc_verify.jsonio import jsonable

        return {f.name: jsonable(getattr(self, f.name)) for f in fields(self)}

    def to_text(self) -> str:
        """The summary as aligned ``name value`` lines (values as JSON), one per field.

        Returns
        -------
        str
            No trailing newline.
        """
        d = self.to_dict()
        lines = [f"{k:42s} {json.dumps(v, allow_nan=False)}" for k, v in d.items()]
        return "\n".join(lines)


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationResult:
    """A closed-loop run; field meanings and shapes in the module docstring."""

    t: np.ndarray
    xi_f: np.ndarray
    xi_r: np.ndarray
    p_rf: np.ndarray
    theta_rf: np.ndarray
    d: np.ndarray
    dhat: np.ndarray
    e_dv: np.ndarray
    u_star: np.ndarray
    u_applied: np.ndarray
    index_u_star: np.ndarray
    index_applied: np.ndarray
    tightened_index_u_star: np.ndarray
    V: np.ndarray
    J_plan: np.ndarray
    solver_status: np.ndarray
    method: np.ndarray
    solver_success: np.ndarray
    iterations: np.ndarray
    solve_time: np.ndarray
    candidate_applied: np.ndarray
    int_abs_e_dv: np.ndarray
    int_abs_residual_dv: np.ndarray
    max_abs_e_dv: np.ndarray
    p_fe: np.ndarray
    pred_xi: np.ndarray
    pred_u: np.ndarray
    metadata: dict[str, Any]
    implementation: dict[str, np.ndarray] = field(default_factory=dict)

    ARRAY_FIELDS = (
        "t",
        "xi_f",
        "xi_r",
        "p_rf",
        "theta_rf",
        "d",
        "dhat",
        "e_dv",
        "u_star",
        "u_applied",
        "index_u_star",
        "index_applied",
        "tightened_index_u_star",
        "V",
        "J_plan",
        "solver_status",
        "method",
        "solver_success",
        "iterations",
        "solve_time",
        "candidate_applied",
        "int_abs_e_dv",
        "int_abs_residual_dv",
        "max_abs_e_dv",
        "p_fe",
        "pred_xi",
        "pred_u",
    )

    @property
    def steps(self) -> int:
        """Number of sampling steps ``k`` simulated (rows of ``u_star``; the time grid ``t`` has one
        more instant).
        """
        return int(self.u_star.shape[0])

    # aliases under the names other modules look for (monitors, campaign)
    @property
    def u_pred(self) -> np.ndarray:
        """Alias of :attr:`pred_u`."""
        return self.pred_u

    @property
    def success(self) -> np.ndarray:
        """Alias of :attr:`solver_success`."""
        return self.solver_success

    @property
    def int_abs_edv(self) -> np.ndarray:
        """Alias of :attr:`int_abs_e_dv`."""
        return self.int_abs_e_dv

    @property
    def max_abs_edv(self) -> np.ndarray:
        """Alias of :attr:`max_abs_e_dv`."""
        return self.max_abs_e_dv

    @property
    def varrho(self) -> float:
        """``varrho`` used by the run's Problem 1."""
        return float(self.metadata["constants"]["varrho"])

    @property
    def eps(self) -> float:
        """``eps`` used by the run's Problem 1."""
        return float(self.metadata["constants"]["eps"])

    @property
    def delta(self) -> float:
        """Sampling period ``delta`` (s) of the run (from its scenario metadata)."""
        return float(self.metadata["scenario"]["horizon"]["delta"])

    # ------------------------------------------------------------------ summary
    def summary(self, settling_time: float | None = None) -> SimulationSummary:
        """Headline numbers; ``settling_time`` defaults to a third of the duration (20 of 60 s)."""
        md = self.metadata
        duration = float(md["duration"])
        ts = duration / 3.0 if settling_time is None else float(settling_time)
        if not (math.isfinite(ts) and ts >= 0):
            raise ScenarioError("settling_time", settling_time, "a finite number >= 0")
        K = self.steps
        delta = self.delta
        tk = self.t[:K]
        nrm = np.linalg.norm(self.p_rf, axis=1)
        after = self.t >= ts - 1e-12
        after_k = tk >= ts - 1e-12
        ok = np.asarray(self.solver_success, dtype=bool)
        failed = [int(k) for k in np.flatnonzero(~ok)]
        if "failed_solve" in md:  # the solve that stopped the run (no plan to fall back on)
            failed.append(int(md["failed_solve"]["step"]))
        active = (
            np.abs(np.asarray(self._own_index()) - 1.0) <= ACTIVE_TOL if K else np.zeros(0, bool)
        )
        act_idx = np.flatnonzero(active)
        if act_idx.size:
            interval = [float(tk[act_idx[0]]), float(tk[act_idx[-1]] + delta)]
            contiguous = bool(act_idx[-1] - act_idx[0] + 1 == act_idx.size)
        else:
            interval, contiguous = None, True
        st = np.asarray(self.solve_time, dtype=float) * 1e3
        warm = st[1:] if K > 1 else st
        its = np.asarray(self.iterations, dtype=float)
        method = np.asarray(self.method).astype(str)

        def stats(a: np.ndarray) -> dict[str, float]:
            if a.size == 0:
                return {"median": math.nan, "p95": math.nan, "max": math.nan}
            return {
                "median": float(np.median(a)),
                "p95": float(np.percentile(a, 95)),
                "max": float(np.max(a)),
            }

        def mx(a: np.ndarray) -> float:
            # NaN entries: inputs of a delayed run that never reached the plant
            fin = a[np.isfinite(a)] if a.size else a
            return float(np.max(fin)) if fin.size else math.nan

        return SimulationSummary(
            controller=md["controller"],
            solver=md["solver"],
            reading=dict(md.get("reading", {})),
            duration=duration,
            steps=K,
            termination=md["termination"],
            all_solves_succeeded=bool(K > 0 and ok.all() and md["termination"] == "completed"),
            failed_steps=failed,
            failed_times=[float(k * delta) for k in failed],
            candidate_steps=int(np.sum(self.candidate_applied)),
            fallback_steps=int(np.sum(method == "ipopt-fallback")),
            final_tracking_error=float(nrm[-1]),
            settling_time=ts,
            max_tracking_error_after_settling=mx(nrm[after]),
            max_estimation_error_after_settling=mx(np.asarray(self.max_abs_e_dv)[after_k]),
            max_applied_constraint_index=mx(np.asarray(self.index_applied)),
            max_u_star_constraint_index=mx(np.asarray(self.index_u_star)),
            input_set=str(md["ocp"]["problem"].get("input_set", "")),
            tightened_constraint_active_interval=interval,
            tightened_constraint_active_steps=int(act_idx.size),
            tightened_constraint_active_contiguous=contiguous,
            solve_time_ms=stats(warm),
            first_solve_time_ms=float(st[0]) if K else math.nan,
            iterations=stats(its[1:] if K > 1 else its),
            build_time_s=float(md.get("build_time_s", math.nan)),
            loop_time_s=float(md.get("loop_time_s", math.nan)),
            wall_time_s=float(md.get("wall_time_s", math.nan)),
        )

    def _own_index(self) -> np.ndarray:
        """Index of the controller's own input set for ``u*`` (Problem 1's: the tightened (26))."""
        from drmpc_verify.mpc.controllers import controller

        if controller(self.metadata["controller"]).problem1:
            return np.asarray(self.tightened_index_u_star)
        return np.asarray(self.index_u_star)

    # ------------------------------------------------------------------ file
    def to_pandas(self) -> Any:
        """The run as a ``pandas.DataFrame``, one row per instant ``t_k`` (``K + 1`` rows).

        Columns: every array field except the whole plans ``pred_xi``, ``pred_u``; vectors
        are split into one column per component (``xi_f_x``, ``xi_f_y``, ``xi_f_theta``,
        ``p_rf_x``, ``p_rf_y``, ``u_star_v``, ``u_star_w``, ...).  Per-step fields (shape
        ``(K, ...)``, one value per sampling interval ``[t_k, t_{k+1})``) have no value on the
        last row (missing: NaN, or ``None`` for booleans).  The index is ``t`` [s];
        :attr:`metadata` is attached as ``DataFrame.attrs["metadata"]``.

        Needs pandas (the ``campaign`` extra); without it, raises
        :class:`~drmpc_verify.errors.MissingExtraError`.
        """
        from drmpc_verify._extras import require

        pd = require("pandas", "SimulationResult.to_pandas()")
        n = int(self.t.shape[0])
        names = {
            "xi_f": ("x", "y", "theta"),
            "xi_r": ("x", "y", "theta"),
            "p_rf": ("x", "y"),
            "p_fe": ("x", "y"),
            "u_star": ("v", "w"),
            "u_applied": ("v", "w"),
        }
        cols: dict[str, Any] = {}
        for f in self.ARRAY_FIELDS:
            if f in ("t", "pred_xi", "pred_u"):
                continue
            a = np.asarray(getattr(self, f))
            parts = [a] if a.ndim == 1 else [a[:, j] for j in range(a.shape[1])]
            labels = [f] if a.ndim == 1 else [f"{f}_{c}" for c in names.get(f, range(a.shape[1]))]
            for lab, col in zip(labels, parts, strict=True):
                if col.shape[0] < n:  # per-step field: pad the final instant
                    if col.dtype.kind in "fc":
                        col = np.concatenate([col, np.full(n - col.shape[0], np.nan)])
                    else:
                        col = np.concatenate([col.astype(object), [None] * (n - col.shape[0])])
                cols[lab] = col
        df = pd.DataFrame(cols, index=pd.Index(np.asarray(self.t, dtype=float), name="t"))
        df.attrs["metadata"] = dict(self.metadata)
        return df

    def to_bytes(self) -> bytes:
        """The result as a compressed ``.npz`` archive in memory (what :meth:`save` writes).

        Every array field, the implementation arrays (prefixed) and the metadata as one JSON
        string; object arrays are stored as strings (no pickle).

        Returns
        -------
        bytes
        """
        buf = io.BytesIO()
        arrays: dict[str, Any] = {}
        for name in self.ARRAY_FIELDS:
            a = np.asarray(getattr(self, name))
            if a.dtype == object:
                a = a.astype(str)
            arrays[name] = a
        for name, a in self.implementation.items():
            arrays[f"{IMPL_PREFIX}{name}"] = np.asarray(a)
        arrays["metadata"] = np.array(json.dumps(self.metadata, sort_keys=True))
        np.savez_compressed(buf, **arrays)
        return buf.getvalue()

    def save(self, path: str | Path) -> None:
        """Write the ``.npz`` file atomically (no half-written file ever appears)."""
        from drmpc_verify.io import atomic_write_bytes

        atomic_write_bytes(path, self.to_bytes())


def load_result(path: str | Path) -> SimulationResult:
    """Read a file written by :meth:`SimulationResult.save`.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file.

    Returns
    -------
    SimulationResult

    Raises
    ------
    DrmpcError
        If the file is not a simulation result of a known schema.
    """
    import zipfile

    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError("a single array, not an .npz archive")
        with z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise DrmpcError(f"{p}: not a readable .npz simulation result ({reason})") from None
    if "metadata" not in data:
        raise DrmpcError(f"{p}: no 'metadata' entry (not a drmpc-verify simulation result)")
    try:
        md = json.loads(str(data.pop("metadata")))
    except ValueError as exc:
        raise DrmpcError(f"{p}: metadata is not JSON ({exc})") from None
    if not isinstance(md, dict) or md.get("schema") != SCHEMA:
        md = md if isinstance(md, dict) else {}
        raise DrmpcError(f"{p}: schema {md.get('schema')!r}, expected {SCHEMA!r}")
    missing = [n for n in SimulationResult.ARRAY_FIELDS if n not in data]
    if missing:
        raise DrmpcError(f"{p}: missing arrays {missing}")
    kw: dict[str, Any] = {}
    for name in SimulationResult.ARRAY_FIELDS:
        a = data[name]
        try:
            if name in ("solver_status", "method"):
                kw[name] = _ro(a, dtype=str)
            elif name in ("solver_success", "candidate_applied"):
                kw[name] = _ro(a, dtype=bool)
            elif name == "iterations":
                kw[name] = _ro(a, dtype=int)
            else:
                kw[name] = _ro(a, dtype=float)
        except (TypeError, ValueError) as exc:
            raise DrmpcError(f"{p}: array {name!r} has the wrong type ({exc})") from None
    impl = {k[len(IMPL_PREFIX) :]: _ro(v) for k, v in data.items() if k.startswith(IMPL_PREFIX)}
    return SimulationResult(metadata=md, implementation=impl, **kw)
