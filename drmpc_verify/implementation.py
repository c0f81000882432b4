"""Implementation effects of a deployed DRMPC loop: the ``[implementation]`` table of a scenario.

The paper's theorems are about the continuous-time loop of Algorithm 1: the OCP starts
from the true pose (24), the compensated input (30) reaches the plant at ``t_k`` and is
held, and the DOB (14)/(19) runs in continuous time on the true pose.  The experiment of
Sec. VI-B runs on an E-puck, where none of this is exact: poses come from a motion-capture
system (noisy), the MPC runs on a PC and sends its input over Wi-Fi (delayed), the DOB runs
on the robot's microcontroller (sampled), and the wheels are stepper motors (saturated and
quantised per wheel).  This module describes those effects; :mod:`drmpc_verify.sim.effects`
simulates them.  Every effect is off by default, and a scenario with every effect off
simulates exactly as before (the same code path).

TOML shape (every key optional)::

    [implementation]
    seed = 0                         # seeds every random effect (numpy default_rng)

    [implementation.noise]           # pose measurement noise, per motion-capture frame
    std = [0.0005, 0.0005, 0.014]    # standard deviation of x [m], y [m], theta [rad]
    model = "white"                  # "white" | "band-limited"
    rate = 100.0                     # frames per second (a new noise sample per frame)
    cutoff = 5.0                     # [Hz], band-limited only: first-order Gauss-Markov

    [implementation.delay]
    tau = 0.02                       # [s]: the input computed at t_k is applied from t_k + tau

    [implementation.dob]
    discretization = "euler"         # "continuous" (the paper) | "euler" | "zoh"
    rate = 20.0                      # [Hz], the DOB's own sampling rate (not continuous)

    [implementation.wheels]
    limit = 0.1288                   # [m/s], saturation of each wheel speed v +- rho w
    step = 0.0001288                 # [m/s], quantisation step of the wheel speeds

Models (stated; :mod:`drmpc_verify.sim.effects` implements them):

* noise: frames at ``j / rate``; the measured pose at time ``t`` is
  ``xi(t) + n_j``, ``j = floor(t rate)`` (the latest frame's error).  White: ``n_j``
  i.i.d. normal with the given std.  Band-limited: ``n_{j+1} = a n_j + sqrt(1 - a^2) s w_j``,
  ``a = exp(-2 pi cutoff / rate)`` (stationary std ``s``, first-order roll-off at
  ``cutoff``).  The OCP (24) and the DOB both see the measured pose.
* delay: the command ``u*(t_k|t_k)`` reaches the robot at ``t_k + tau``; the robot then
  applies (30) with its *current* DOB estimate (the DOB runs on the robot) and holds it
  until the next command arrives.  Before the first command arrives the wheels stand still.
* dob: ``"euler"``: ``z_{j+1} = z_j + h f(z_j, y_j, u_j)``; ``"zoh"``: the exact solution of
  ``z' = f(z, y_j, u_j)`` with the measured pose ``y_j`` and the applied input ``u_j`` held
  over ``[s_j, s_{j+1})`` (``f`` is affine in ``z`` with the constant matrix ``-L1`` for
  (14) and ``W - L C`` for (19)); ``h = 1 / rate``, instants ``s_j = j h``.  The estimate
  ``dhat_v = z_j + q(y_j)`` computed at ``s_j`` is used until ``s_{j+1}``.
* wheels: wheel speeds ``v +- rho w`` saturated at ``+-limit`` and rounded to the nearest
  multiple of ``step`` (never beyond the limit); the robot moves with
  ``v = (v_R + v_L)/2``, ``w = (v_R - v_L)/(2 rho)``.  The DOB sees this input.

None of these values is in the paper: presets that use them say where each comes from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from drmpc_verify.errors import ScenarioError

__all__ = [
    "NOISE_MODELS",
    "DOB_DISCRETIZATIONS",
    "EFFECTS",
    "MAX_DELAY_SAMPLES",
    "PoseNoise",
    "Delay",
    "DobSampling",
    "Wheels",
    "Implementation",
    "parse_implementation",
    "EPUCK_IMPLEMENTATION",
]

NOISE_MODELS = ("white", "band-limited")
DOB_DISCRETIZATIONS = ("continuous", "euler", "zoh")
#: Names of the effects (``Implementation.effects``, ``drmpc-verify margins --effect``).
EFFECTS = ("noise", "delay", "dob-rate", "saturation", "quantization")
#: Largest delay accepted, in sampling periods ``delta``.
MAX_DELAY_SAMPLES = 20

_REF = "Sec. VI-B (implementation)"


@dataclass(frozen=True, slots=True, kw_only=True)
class PoseNoise:
    """Pose measurement noise: std of ``x``, ``y`` [m] and ``theta`` [rad] per frame."""

    std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    model: str = "white"
    rate: float = 100.0
    cutoff: float | None = None

    @property
    def active(self) -> bool:
        return any(s > 0 for s in self.std)


@dataclass(frozen=True, slots=True, kw_only=True)
class Delay:
    """Computation + communication delay ``tau`` [s] of the input."""

    tau: float = 0.0

    @property
    def active(self) -> bool:
        return self.tau > 0


@dataclass(frozen=True, slots=True, kw_only=True)
class DobSampling:
    """How the DOB is run: in continuous time (the paper) or sampled at ``rate`` [Hz]."""

    discretization: str = "continuous"
    rate: float | None = None

    @property
    def active(self) -> bool:
        return self.discretization != "continuous"

    @property
    def period(self) -> float | None:
        return None if self.rate is None else 1.0 / self.rate


@dataclass(frozen=True, slots=True, kw_only=True)
class Wheels:
    """Wheel-level actuation: saturation ``limit`` and quantisation ``step`` [m/s]."""

    limit: float | None = None
    step: float | None = None

    @property
    def active(self) -> bool:
        return self.limit is not None or (self.step is not None and self.step > 0)


@dataclass(frozen=True, slots=True, kw_only=True)
class Implementation:
    """Every implementation effect of a scenario (all off by default).

    Attributes
    ----------
    seed : int
        Seeds every random effect (the noise).
    noise, delay, dob, wheels
        The effects; see the module docstring for their models.
    """

    seed: int = 0
    noise: PoseNoise = field(default_factory=PoseNoise)
    delay: Delay = field(default_factory=Delay)
    dob: DobSampling = field(default_factory=DobSampling)
    wheels: Wheels = field(default_factory=Wheels)

    @property
    def effects(self) -> tuple[str, ...]:
        """The active effects, in :data:`EFFECTS` order."""
        on = {
            "noise": self.noise.active,
            "delay": self.delay.active,
            "dob-rate": self.dob.active,
            "saturation": self.wheels.limit is not None,
            "quantization": self.wheels.step is not None and self.wheels.step > 0,
        }
        return tuple(e for e in EFFECTS if on[e])

    @property
    def active(self) -> bool:
        """Whether any effect is on (otherwise the loop is exactly the paper's)."""
        return bool(self.effects)

    @property
    def is_default(self) -> bool:
        return self == Implementation()

    def to_dict(self) -> dict[str, Any]:
        """Nested TOML/JSON-safe dict (every field); ``parse_implementation`` reads it back."""
        n, w = self.noise, self.wheels
        noise: dict[str, Any] = {"std": list(n.std), "model": n.model, "rate": n.rate}
        if n.cutoff is not None:
            noise["cutoff"] = n.cutoff
        dob: dict[str, Any] = {"discretization": self.dob.discretization}
        if self.dob.rate is not None:
            dob["rate"] = self.dob.rate
        wheels: dict[str, Any] = {}
        if w.limit is not None:
            wheels["limit"] = w.limit
        if w.step is not None:
            wheels["step"] = w.step
        return {
            "seed": self.seed,
            "noise": noise,
            "delay": {"tau": self.delay.tau},
            "dob": dob,
            "wheels": wheels,
        }

    def describe(self) -> dict[str, Any]:
        """What a result records: the active effects and every parameter."""
        return {"effects": list(self.effects), **self.to_dict()}


# --------------------------------------------------------------------------- parsing
def _no_unknown(d: dict[str, Any], allowed: set[str], path: str) -> None:
    for k in d:
        if k not in allowed:
            raise ScenarioError(
                f"{path}.{k}", d[k], f"no such key (allowed here: {sorted(allowed)})"
            )


def _table(d: dict[str, Any], key: str, path: str) -> dict[str, Any]:
    if key not in d:
        return {}
    v = d[key]
    if not isinstance(v, dict):
        raise ScenarioError(f"{path}.{key}", v, "a table", _REF)
    return v


def _number(
    d: dict[str, Any],
    key: str,
    path: str,
    *,
    default: float | None,
    relation: str,
    ok: Any,
) -> float | None:
    full = f"{path}.{key}"
    if key not in d:
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ScenarioError(full, v, f"a finite number {relation}", _REF)
    v = float(v)
    if not ok(v):
        raise ScenarioError(full, v, relation, _REF)
    return v


def parse_implementation(t: Any, *, delta: float) -> Implementation:
    """Validate the ``[implementation]`` table (see the module docstring).

    Parameters
    ----------
    t : dict
        The table (``{}`` when absent).
    delta : float
        The sampling period (the delay is limited to :data:`MAX_DELAY_SAMPLES` periods).

    Raises
    ------
    ScenarioError
        Naming the field, its value and the relation expected.
    """
    path = "implementation"
    if not isinstance(t, dict):
        raise ScenarioError(path, t, "a table", _REF)
    _no_unknown(t, {"seed", "noise", "delay", "dob", "wheels"}, path)
    seed = t.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{path}.seed", seed, "a non-negative integer", _REF)
    return Implementation(
        seed=seed,
        noise=_parse_noise(_table(t, "noise", path), f"{path}.noise"),
        delay=_parse_delay(_table(t, "delay", path), f"{path}.delay", delta),
        dob=_parse_dob(_table(t, "dob", path), f"{path}.dob"),
        wheels=_parse_wheels(_table(t, "wheels", path), f"{path}.wheels"),
    )


def _parse_noise(n: dict[str, Any], p: str) -> PoseNoise:
    """The ``[implementation.noise]`` table (``p`` its path)."""
    _no_unknown(n, {"std", "model", "rate", "cutoff"}, p)
    std = n.get("std", [0.0, 0.0, 0.0])
    if not isinstance(std, (list, tuple)) or len(std) != 3:
        raise ScenarioError(
            f"{p}.std", std, "a list of 3 numbers >= 0 (x [m], y [m], theta [rad])", _REF
        )
    for i, s in enumerate(std):
        if (
            isinstance(s, bool)
            or not isinstance(s, (int, float))
            or not math.isfinite(float(s))
            or s < 0
        ):
            raise ScenarioError(f"{p}.std[{i}]", s, "a finite number >= 0", _REF)
    model = n.get("model", "white")
    if model not in NOISE_MODELS:
        raise ScenarioError(f"{p}.model", model, f"one of {list(NOISE_MODELS)}", _REF)
    rate = _number(n, "rate", p, default=100.0, relation="> 0 [frames/s]", ok=lambda v: v > 0)
    cutoff = _number(n, "cutoff", p, default=None, relation="> 0 [Hz]", ok=lambda v: v > 0)
    if model == "band-limited" and cutoff is None:
        raise ScenarioError(
            f"{p}.cutoff", "<missing>", "a cut-off frequency > 0 [Hz] (model 'band-limited')", _REF
        )
    if model == "white" and cutoff is not None:
        raise ScenarioError(f"{p}.cutoff", cutoff, "absent for model 'white'", _REF)
    return PoseNoise(
        std=(float(std[0]), float(std[1]), float(std[2])),
        model=model,
        rate=rate,  # type: ignore[arg-type]
        cutoff=cutoff,
    )


def _parse_delay(d: dict[str, Any], p: str, delta: float) -> Delay:
    """The ``[implementation.delay]`` table: ``tau`` within :data:`MAX_DELAY_SAMPLES` ``delta``."""
    _no_unknown(d, {"tau"}, p)
    tmax = MAX_DELAY_SAMPLES * delta
    tau = _number(
        d,
        "tau",
        p,
        default=0.0,
        relation=f">= 0 and <= {MAX_DELAY_SAMPLES} horizon.delta = {tmax!r} [s]",
        ok=lambda v: 0 <= v <= tmax * (1 + 1e-12),
    )
    return Delay(tau=tau)  # type: ignore[arg-type]


def _parse_dob(o: dict[str, Any], p: str) -> DobSampling:
    """The ``[implementation.dob]`` table: a rate exactly when the DOB is sampled."""
    _no_unknown(o, {"discretization", "rate"}, p)
    disc = o.get("discretization", "continuous")
    if disc not in DOB_DISCRETIZATIONS:
        raise ScenarioError(
            f"{p}.discretization", disc, f"one of {list(DOB_DISCRETIZATIONS)}", _REF
        )
    drate = _number(o, "rate", p, default=None, relation="> 0 [Hz]", ok=lambda v: v > 0)
    if disc != "continuous" and drate is None:
        raise ScenarioError(
            f"{p}.rate", "<missing>", f"a rate > 0 [Hz] (discretization {disc!r})", _REF
        )
    if disc == "continuous" and drate is not None:
        raise ScenarioError(f"{p}.rate", drate, "absent for discretization 'continuous'", _REF)
    return DobSampling(discretization=disc, rate=drate)


def _parse_wheels(w: dict[str, Any], p: str) -> Wheels:
    """The ``[implementation.wheels]`` table: ``step <= limit`` when both are given."""
    _no_unknown(w, {"limit", "step"}, p)
    limit = _number(w, "limit", p, default=None, relation="> 0 [m/s]", ok=lambda v: v > 0)
    step = _number(w, "step", p, default=None, relation=">= 0 [m/s]", ok=lambda v: v >= 0)
    if limit is not None and step is not None and step > limit:
        raise ScenarioError(f"{p}.step", step, f"<= implementation.wheels.limit = {limit!r}", _REF)
    return Wheels(limit=limit, step=step)


# --------------------------------------------------------------------------- E-puck values
#: Plausible values for the experiment of Sec. VI-B on the E-puck.  **The paper prints none
#: of them**: they are inputs chosen from public sources, not findings; each has its source.
EPUCK_IMPLEMENTATION: dict[str, Any] = {
    "seed": 0,
    # Marker-based motion capture (the paper: a Nokov system with eight cameras).  Merriaux
    # et al., "A Study of Vicon System Positioning Performance", Sensors 17(7):1591, 2017:
    # static variability < 0.025 mm, dynamic error < 2 mm.  0.2 mm per frame and axis sits
    # between the two for a moving robot; the heading of a rigid body from markers ~5 cm
    # apart then has a std of about sqrt(2) * 0.2 mm / 50 mm = 5.7e-3 rad.  100 frames/s is
    # a common capture rate (the paper gives none).
    "noise": {"std": [2.0e-4, 2.0e-4, 5.7e-3], "model": "white", "rate": 100.0},
    # MPC on a PC (MATLAB), input sent over Wi-Fi: 20 ms in all.  One-way Wi-Fi latency of a
    # microcontroller link is a few ms (ESP32 UDP round trips measured at a few ms,
    # hackaday.io project 161896, log 161047); the rest is the solve (this toolkit's
    # warm-started IPOPT needs ~6 ms median for Problem 1) and the robot's command loop.
    "delay": {"tau": 0.02},
    # The DOB on the robot's dsPIC, forward Euler at the motion-capture frame rate (the
    # simplest discretisation a microcontroller runs; the paper gives neither).
    "dob": {"discretization": "euler", "rate": 100.0},
    # E-puck mechanics (e-puck.org, "Mechanics of the e-puck"): steppers of 20 steps/rev
    # with a 50:1 gear (1000 steps per wheel revolution), wheel diameter ~41 mm, at most
    # ~1000 steps/s.  Wheel speed limit 1000 * pi * 0.041 / 1000 = 0.1288 m/s (the paper's
    # a = 0.13); speed commands in whole steps/s give a step of pi * 0.041 / 1000 =
    # 1.288e-4 m/s.  The distance between the wheels, ~53 mm, is the paper's 2 rho.
    "wheels": {"limit": 1000 * math.pi * 0.041 / 1000, "step": math.pi * 0.041 / 1000},
}
