"""The :class:`~drmpc_verify.sim.result.SimulationResult` of a closed-loop run, assembled from
the loop's arrays: shared by the loop of Algorithm 1 (:mod:`.closed_loop`) and the loop with
implementation effects (:mod:`.effects`).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from drmpc_verify import __version__
from drmpc_verify.arrays import readonly as _ro
from drmpc_verify.paper import kinematics as model
from drmpc_verify.paper.terminal import tightened_index
from drmpc_verify.sim.result import SCHEMA, SimulationResult

if TYPE_CHECKING:
    from drmpc_verify.sim.steps import Loop, Run

__all__ = ["assemble"]


def assemble(
    loop: Loop,
    run: Run,
    *,
    plant_desc: dict[str, Any],
    compensation: str,
    implementation: dict[str, Any] | None = None,
    implementation_arrays: dict[str, np.ndarray] | None = None,
) -> SimulationResult:
    """The :class:`SimulationResult` of the steps the run did (``run.k_done``), with the
    timings of its set-up, its loop and the whole call."""
    t_end = time.perf_counter()
    timings = (run.build_time, t_end - run.t_loop0, t_end - loop.t_wall0)
    rec, Kd, termination = run.rec, run.k_done, run.termination
    sc, constants = loop.scenario, loop.constants
    a, rho = sc.robot.a, sc.robot.rho
    tt = rec["t"][: Kd + 1]
    xr = model.reference_pose(
        tt, np.array(sc.reference.pose0, dtype=float), sc.reference.vr, sc.reference.wr
    ).reshape(-1, 3)
    xf = rec["xi_f"][: Kd + 1]
    p, th = model.tracking_error(xf, xr, "body")
    dd = np.asarray(loop.sig.value(tt), dtype=float).reshape(-1)
    dh = rec["dhat"][: Kd + 1]
    ust, uap = rec["u_star"][:Kd], rec["u_app"][:Kd]
    meta = _metadata(loop, Kd, termination, plant_desc, compensation, timings)
    if implementation is not None:
        meta["implementation"] = implementation
    if Kd < loop.K and not rec["success"][Kd] and not rec["cand"][Kd]:
        meta["failed_solve"] = {
            "step": Kd,
            "t": float(rec["t"][Kd]),
            "status": str(rec["status"][Kd]),
            "iterations": int(rec["iters"][Kd]),
            "solve_time": float(rec["stime"][Kd]),
        }
    steps = {name: _ro(rec[key][:Kd]) for name, key in _PER_STEP.items()}
    steps.update(
        {name: _ro(rec[key][:Kd], dtype=dt) for name, (key, dt) in _PER_STEP_TYPED.items()}
    )
    return SimulationResult(
        t=_ro(tt),
        xi_f=_ro(xf),
        xi_r=_ro(xr),
        p_rf=_ro(p),
        theta_rf=_ro(th),
        d=_ro(dd),
        dhat=_ro(dh),
        e_dv=_ro(dd - dh),
        u_star=_ro(ust),
        u_applied=_ro(uap),
        index_u_star=_ro(model.constraint_index(ust, a, rho)),
        index_applied=_ro(model.constraint_index(uap, a, rho)),
        tightened_index_u_star=_ro(
            tightened_index(ust, a, rho, constants.varrho, constants.tightening)
        ),
        metadata=meta,
        implementation={k: _ro(v) for k, v in (implementation_arrays or {}).items()},
        **steps,
    )


#: fields of the result that are the first ``Kd`` rows of a record: field -> record
_PER_STEP = {
    "V": "V",
    "J_plan": "J_plan",
    "solve_time": "stime",
    "int_abs_e_dv": "int_e",
    "int_abs_residual_dv": "int_res",
    "max_abs_e_dv": "max_e",
    "p_fe": "p_fe",
    "pred_xi": "pred_xi",
    "pred_u": "pred_u",
}
#: the same for records held as objects or of another type: field -> (record, dtype)
_PER_STEP_TYPED: dict[str, tuple[str, Any]] = {
    "solver_status": ("status", str),
    "method": ("method", str),
    "solver_success": ("success", bool),
    "iterations": ("iters", int),
    "candidate_applied": ("cand", bool),
}


def _metadata(
    loop: Loop,
    Kd: int,
    termination: str,
    plant_desc: dict[str, Any],
    compensation: str,
    timings: tuple[float, float, float],
) -> dict[str, Any]:
    """The result's metadata: the scenario, what was run with what, how it ended, timings."""
    sc, sig = loop.scenario, loop.sig
    build_time, loop_time, wall_time = timings
    return {
        "schema": SCHEMA,
        "scenario": sc.to_dict(),
        "scenario_digest": sc.digest(),
        "reading": sc.reading.to_dict(),
        "constants": loop.constants.to_dict(),
        "controller": loop.controller,
        "solver": loop.solver,
        "ocp": loop.ocp.describe(),
        "plant": plant_desc,
        "signal": sig.to_dict() if hasattr(sig, "to_dict") else {"kind": type(sig).__name__},
        "compensation": compensation,
        "duration": loop.duration,
        "steps_planned": loop.K,
        "steps_done": Kd,
        "termination": termination,
        "build_time_s": build_time,
        "loop_time_s": loop_time,
        "wall_time_s": wall_time,
        "versions": {
            "drmpc_verify": __version__,
            "casadi": _casadi_version(),
            "numpy": np.__version__,
        },
    }


_COMP_TEXT = {
    "held": "(30): u = u* - [dhat_v(t_k), 0]",
    "continuous": "(30) with dhat_v applied continuously: u(t) = u*(t_k) - [dhat_v(t), 0]",
    "predictive": "(30) with the exosystem prediction: u(t) = u*(t_k) - "
    "[C e^{W (t - t_k)} dhat(t_k), 0]",
}


def _casadi_version() -> str:
    import casadi as ca

    return str(ca.__version__)
