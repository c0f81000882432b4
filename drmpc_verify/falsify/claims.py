"""The claims of the paper the falsifier searches, one :class:`~drmpc_verify.falsify.records.Claim`
each (Theorems 1-2, Lemmas 1, 3, 4, Remark 2, (34)-(49), and beliefs stronger than them), with
the Hypothesis strategies that draw their scenarios: :data:`CLAIMS`.

The claims' prose and search spaces are a table, ``claims.toml`` beside this module (one
``[[claim]]`` per claim, in registry order); the code a claim needs beyond its monitors (an
evaluator, a strategy of its own) is defined here and named there.
"""

from __future__ import annotations

import math
from typing import Any

from drmpc_verify.falsify.evaluators import (
    _eval_active_interval,
    _eval_certified_monitors,
    _eval_constant_converges,
    _eval_iss,
    _eval_offset_free,
    _eval_omega_f,
    _eval_omega_r,
    _eval_tracking_monotone,
    error_state_pose,
)
from drmpc_verify.falsify.records import Claim
from drmpc_verify.paper.observers import observer_type
from drmpc_verify.scenario import Scenario

__all__ = ["CLAIMS", "with_design_values"]


# --------------------------------------------------------------------------- strategies
def with_design_values(sc: Scenario) -> tuple[Scenario, str]:
    """The scenario with ``design.varrho`` and ``design.eps`` written out explicitly.

    Where the scenario leaves them free, the certificate's witness is used
    (:func:`drmpc_verify.paper.terminal.problem1_constants`).  When the certificate
    cannot analyse the disturbance in this build (a harmonic model needs
    ``drmpc_verify.rigorous.harmonic``), the witness of a *bounded twin* is used: the
    same design with ``disturbance = {model = "bounded", eta = max(eta, sum|A_i|),
    rate_bound = sum|A_i c_i|}``, whose bounds dominate the harmonic ones.
    Returns ``(scenario, note)``.

    Parameters
    ----------
    sc : Scenario
        The scenario (``design.varrho``, ``design.eps`` possibly free).
    """
    from drmpc_verify.certify.constants import problem1_constants
    from drmpc_verify.falsify.strategies import harmonic_certifiable

    if sc.varrho is not None and sc.eps is not None:
        return sc, ""
    probe = sc
    note = ""
    if sc.disturbance.model == "harmonic" and not harmonic_certifiable():
        S_ = sum(abs(h.amplitude) for h in sc.disturbance.terms)
        D_ = sum(abs(h.amplitude * h.frequency) for h in sc.disturbance.terms)
        probe = sc.replace(
            {
                "disturbance": {
                    "model": "bounded",
                    "eta": max(sc.disturbance.eta, S_),
                    "rate_bound": D_,
                }
            }
        )
        note = (
            "design values from the witness of a bounded twin (drmpc_verify.rigorous.harmonic, "
            "needed for harmonic disturbances, is not in this build)"
        )
    pc = problem1_constants(probe)
    return sc.replace({"design.varrho": pc.varrho, "design.eps": pc.eps}), note


def _certified(
    claim: Claim, base: Scenario | None, duration: float, *, feasible: bool = True, **kw: Any
) -> Any:
    from drmpc_verify.falsify import strategies as S
    from drmpc_verify.falsify.strategies import PAPER_HORIZON, SHORT_HORIZONS, harmonic_certifiable

    obs = claim.observers
    if not harmonic_certifiable():
        # an observer whose certificate needs Assumption 2 needs a harmonic disturbance
        obs = tuple(o for o in obs if not observer_type(o).applies("assumption2")) or obs
    opts: dict[str, Any] = dict(
        observers=obs,
        disturbance_models=claim.disturbance_models,
        horizon_choices=claim.horizons or (SHORT_HORIZONS + (PAPER_HORIZON,)),
        duration=duration,
    )
    opts.update(kw)
    base_sc = base if base is not None else None
    strat = S.certified_scenarios(base_sc, **opts)
    if feasible:
        strat = S.with_feasible_start(strat)
    return strat


def _around_base(claim: Claim, base: Scenario, duration: float) -> Any:
    """Around a given scenario: its design is kept; the initial state and d_v (in class) vary."""
    from hypothesis import strategies as st

    from drmpc_verify.falsify import strategies as S

    sc0 = base.replace({"simulation.duration": S._round_duration(duration, base.horizon.delta)})
    sc0, _ = with_design_values(sc0)

    @st.composite
    def gen(draw: Any) -> Scenario:
        sc = sc0
        if draw(st.booleans()):
            sc = draw(S.in_class_disturbance(sc, keep_certified=False))
        if draw(st.booleans()):
            pose = draw(S.follower_poses())
            sc = sc.replace({"follower.pose0": [float(x) for x in pose]})
            if claim.needs_ocp:
                from hypothesis import assume

                assume(S.feasible_at_t0(sc))
        return sc

    return gen()


def _omega_f_strategy(base: Scenario | None, duration: float) -> Any:
    """Certified designs and an initial error on (just inside) the boundary of Omega_f."""
    from hypothesis import strategies as st

    from drmpc_verify.certify.constants import problem1_constants
    from drmpc_verify.falsify import strategies as S

    designs = (
        st.just(base)
        if base is not None
        else S.certified_scenarios(observers=("dob14",), disturbance_models=("constant",))
    )

    @st.composite
    def gen(draw: Any) -> Scenario:
        sc = draw(designs)
        pc = problem1_constants(sc)
        level = (sc.robot.a - pc.varrho) * (1 - pc.lambda_r)
        # point on the diamond k1|x| + k2|y| = scale * level
        f = draw(
            st.sampled_from((0.0, 1.0, 0.5, 0.25, 0.75))
            | st.integers(0, 100).map(lambda i: i / 100.0)
        )
        sx = draw(st.sampled_from((1.0, -1.0)))
        sy = draw(st.sampled_from((1.0, -1.0)))
        scale = draw(st.sampled_from((0.99, 0.9, 0.5)))
        th = draw(
            st.sampled_from((0.0, math.pi / 2, -math.pi / 2, 1.0, -1.0, math.pi, 2.0, -2.0))
            | st.integers(-314, 314).map(lambda i: i / 100.0)
        )
        x = sx * (1 - f) * scale * level / sc.terminal.k1
        y = sy * f * scale * level / sc.terminal.k2
        pose = error_state_pose(sc, (x, y), th)
        return sc.replace(
            {
                "follower.pose0": pose,
                "simulation.duration": S._round_duration(duration, sc.horizon.delta),
            }
        )

    return gen()


def _active_interval_strategy(base: Scenario | None, duration: float) -> Any:
    """The paper's presets under each reading (the claim is about Sec. VI's runs).

    ``varrho`` is not printed: the certificate's witness is written into the
    scenario (:func:`with_design_values`), so that the counterexample replays as is.
    """
    from hypothesis import strategies as st

    from drmpc_verify.falsify import strategies as S
    from drmpc_verify.scenario import preset

    bases = [base] if base is not None else [preset("paper-dob14"), preset("paper-dob19")]

    @st.composite
    def gen(draw: Any) -> Scenario:
        sc = draw(st.sampled_from(bases))
        tight = draw(st.sampled_from(("symmetric", "shift")))
        lam = draw(st.sampled_from(("tightened", "literal")))
        sc = sc.replace(
            {
                "reading.tightening": tight,
                "reading.lambda_r": lam,
                "simulation.duration": S._round_duration(duration, sc.horizon.delta),
            }
        )
        return with_design_values(sc)[0]

    return gen()


def _continuous_certified_strategy(base: Scenario | None, duration: float) -> Any:
    """Designs certified under the continuous reading (the paper's conditions only), then run
    with the held compensation of Algorithm 1."""
    from drmpc_verify.falsify import strategies as S

    if base is not None:
        inner = _around_base(CLAIMS["certified-implies-monitors-continuous"], base, duration)
    else:
        inner = S.with_feasible_start(
            S.certified_scenarios(None, duration=duration, compensation="continuous")
        )
    return inner.map(lambda sc: sc.with_reading(compensation="held"))


def _shift_reading_strategy(base: Scenario | None, duration: float) -> Any:
    """Certified designs (symmetric reading), then simulated with the printed shift tightening."""
    from drmpc_verify.falsify import strategies as S

    inner = S.with_feasible_start(
        S.certified_scenarios(base, observers=("dob14",), duration=duration)
    )
    return inner.map(lambda sc: sc.replace({"reading.tightening": "shift"})).filter(
        S.feasible_at_t0
    )


# --------------------------------------------------------------------------- registry
#: The evaluators and strategies that claims.toml names (``evaluator = "iss"``, ...).
_EVALUATORS: dict[str, Any] = {
    "active_interval": _eval_active_interval,
    "certified_monitors": _eval_certified_monitors,
    "constant_converges": _eval_constant_converges,
    "iss": _eval_iss,
    "offset_free": _eval_offset_free,
    "omega_f": _eval_omega_f,
    "omega_r": _eval_omega_r,
    "tracking_monotone": _eval_tracking_monotone,
}
_STRATEGIES: dict[str, Any] = {
    "active_interval": _active_interval_strategy,
    "continuous_certified": _continuous_certified_strategy,
    "omega_f": _omega_f_strategy,
    "shift_reading": _shift_reading_strategy,
}


def _load_claims() -> dict[str, Claim]:
    """The claims of ``claims.toml`` (package data: one ``[[claim]]`` table per claim, its
    prose and search space), in file order, with their evaluators and strategies."""
    import tomllib
    from importlib.resources import files

    text = files("drmpc_verify.falsify").joinpath("claims.toml").read_text(encoding="utf-8")
    out: dict[str, Claim] = {}
    for row in tomllib.loads(text)["claim"]:
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in row.items()}
        if "evaluator" in kw:
            kw["evaluator"] = _EVALUATORS[kw["evaluator"]]
        if "strategy" in kw:
            kw["strategy"] = _STRATEGIES[kw["strategy"]]
        out[row["name"]] = Claim(**kw)
    return out


CLAIMS: dict[str, Claim] = _load_claims()
