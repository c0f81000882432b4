"""One DRMPC design: robot, reference, disturbance, weights, horizon, observer.

A :class:`Scenario` is a frozen, validated value.  It is built from a plain
nested ``dict`` (the shape of the TOML file), so every entry point (TOML, the
CLI, Hypothesis strategies, the design API) goes through the same validation
in :func:`Scenario.from_dict`.  Errors are :class:`~drmpc_verify.errors.ScenarioError`
and name the field, its value, the relation expected and the paper reference.

Numbers are taken as the exact binary floating-point values they parse to;
the certificate's rigorous arithmetic starts from those values.

The two presets reproduce Sec. VI of the paper *as printed*; nothing in them is
corrected (that is the certificate's and the audit's job).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drmpc_verify.errors import ScenarioError
from drmpc_verify.implementation import EPUCK_IMPLEMENTATION, Implementation, parse_implementation
from drmpc_verify.paper.observers import Observer, observer_names, observer_type
from drmpc_verify.paper.terminal import LAMBDA_R_READINGS, TIGHTENINGS
from drmpc_verify.tables import choice as _choice
from drmpc_verify.tables import no_unknown as _no_unknown
from drmpc_verify.tables import number as _num
from drmpc_verify.tables import optional_number as _opt_num
from drmpc_verify.tables import pose as _pose
from drmpc_verify.tables import table as _table
from drmpc_verify.tables import vector as _vec
from drmpc_verify.validation import check_duration

__all__ = [
    "TIGHTENINGS",
    "LAMBDA_R_READINGS",
    "COMPENSATIONS",
    "DISTURBANCE_MODELS",
    "Reading",
    "Robot",
    "Reference",
    "Follower",
    "HarmonicTerm",
    "Disturbance",
    "Weights",
    "Terminal",
    "Horizon",
    "Observer",
    "Simulation",
    "Scenario",
    "PRESETS",
    "preset",
    "preset_names",
    "EXPERIMENT_PRESETS",
    "load_scenario",
]

#: Readings of ambiguity D, how the compensation (30) is applied inside a sample.
COMPENSATIONS = ("held", "continuous", "predictive")
DISTURBANCE_MODELS = ("harmonic", "bounded", "constant")
HARMONIC_FUNCTIONS = ("sin", "cos")


# --------------------------------------------------------------------------- records
@dataclass(frozen=True, slots=True, kw_only=True)
class Reading:
    """Which reading of the paper's ambiguous passages is in force.

    Attributes
    ----------
    tightening : {"shift", "symmetric"}
        Ambiguity B, the tightened input set (26).  ``"shift"`` is
        ``U ⊖ {[varrho, 0]}`` read literally (a translate of U);
        ``"symmetric"`` is ``(|v| + varrho)/a + |w|/b <= 1``, the set that
        Remark 2 needs.
    lambda_r : {"literal", "tightened"}
        Ambiguity C: ``lambda_r = sqrt(2) max|vr| / a`` as printed
        (``"literal"``) or with ``a - varrho`` in place of ``a``
        (``"tightened"``, Lemma 1 applied to the tightened set).
    compensation : {"held", "continuous", "predictive"}
        Ambiguity D, the compensation model: ``"held"`` (Algorithm 1, step 4:
        ``u*(t_k|t_k)`` and ``dhat_v(t_k)`` held over ``[t_k, t_{k+1})``; what the
        simulator runs by default), ``"continuous"`` (the proofs' assumption:
        ``dhat_v(t)`` applied continuously, ``u*`` held) or ``"predictive"`` (DOB (19)
        only: ``C e^{W (tau - t_k)} dhat(t_k)`` applied over the sample, ``u*`` held).
        The certificate adds the repaired conditions of
        ``docs/derivations/held-compensation.md`` under ``"held"``.
    """

    tightening: str = "shift"
    lambda_r: str = "literal"
    compensation: str = "held"

    def to_dict(self) -> dict[str, str]:
        """The reading as its ``[reading]`` table (field order)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, slots=True, kw_only=True)
class Robot:
    """Input-set limits of (2): ``|v|/a + |w|/b <= 1`` with ``b = a / rho``.

    ``printed_b`` is a value of ``b`` printed in a paper, carried only so that
    the certificate can compare it with ``a / rho`` (the toolkit always uses ``a / rho``).
    """

    a: float
    rho: float
    printed_b: float | None = None

    @property
    def b(self) -> float:
        """Angular-rate limit ``b = a / rho`` of the input set (2) (rad/s).

        Always computed from ``a`` and ``rho`` (4.869 at Sec. VI's values; the paper prints
        4.8598, kept as :attr:`printed_b` for the certificate's comparison)."""
        return self.a / self.rho


@dataclass(frozen=True, slots=True, kw_only=True)
class Reference:
    """Reference unicycle (1) with constant inputs ``vr``, ``wr``."""

    vr: float
    wr: float
    pose0: tuple[float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class Follower:
    """Initial pose of the follower's head point (3)."""

    pose0: tuple[float, float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class HarmonicTerm:
    """One term ``amplitude * fn(frequency * t + phase)``, ``fn`` in {sin, cos}, as in (33)."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    function: str = "sin"

    def as_sine(self) -> tuple[float, float, float]:
        """Return ``(A, c, phi)`` with the term equal to ``A sin(c t + phi)``."""
        phi = self.phase + (math.pi / 2 if self.function == "cos" else 0.0)
        return (self.amplitude, self.frequency, phi)


@dataclass(frozen=True, slots=True, kw_only=True)
class Disturbance:
    """Disturbance ``d_v`` on the linear velocity and its declared bound ``eta`` (Assumption 1).

    Attributes
    ----------
    model : {"harmonic", "bounded", "constant"}
        ``harmonic``: a sum of :class:`HarmonicTerm` (as (33)); the true
        ``sup|d_v|`` and ``sup|d_v'|`` are computable.  ``bounded``: only
        ``eta`` (bound on ``|d_v|``) and ``rate_bound`` (bound on ``|d_v'|``)
        are known; simulations draw a seeded, slowly varying random signal
        inside both bounds.  ``constant``: ``d_v = value``.
    eta : float
        Declared bound of Assumption 1.
    """

    model: str
    eta: float
    terms: tuple[HarmonicTerm, ...] = ()
    rate_bound: float | None = None
    value: float | None = None
    seed: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Weights:
    """``P = diag(P)`` (input weight) and ``Q = diag(Q)`` (state weight) of (10)."""

    P: tuple[float, float]
    Q: tuple[float, float]


@dataclass(frozen=True, slots=True, kw_only=True)
class Terminal:
    """Gains of the terminal controller (13)."""

    k1: float
    k2: float

    @property
    def k_min(self) -> float:
        """``k = min(k1, k2)`` of Lemma 4."""
        return min(self.k1, self.k2)

    @property
    def k_norm(self) -> float:
        """``sqrt(k1^2 + k2^2)`` of ``r`` in Problem 1."""
        return math.hypot(self.k1, self.k2)


@dataclass(frozen=True, slots=True, kw_only=True)
class Horizon:
    """Prediction horizon ``T`` and sampling period ``delta``, ``N = T / delta``."""

    T: float
    delta: float

    @property
    def N(self) -> int:
        """Number of steps ``N = T / delta`` of Problem 1 (rounded to the nearest integer); 80 in
        Sec. VI.
        """
        return int(round(self.T / self.delta))


@dataclass(frozen=True, slots=True, kw_only=True)
class Simulation:
    """Defaults for closed-loop runs of this scenario."""

    duration: float = 60.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    """One complete DRMPC design.  Build with :meth:`from_dict`, :func:`preset` or :func:`load_scenario`."""

    name: str
    description: str
    robot: Robot
    reference: Reference
    follower: Follower
    disturbance: Disturbance
    weights: Weights
    terminal: Terminal
    horizon: Horizon
    observer: Observer
    varrho: float | None = None
    eps: float | None = None
    reading: Reading = field(default_factory=Reading)
    simulation: Simulation = field(default_factory=Simulation)
    implementation: Implementation = field(default_factory=Implementation)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Validate a nested dict (the TOML shape) and build a scenario.

        Raises
        ------
        ScenarioError
            On the first field that is missing, unknown, malformed or out of range.
        """
        if not isinstance(data, dict):
            raise ScenarioError("<scenario>", data, "a table")
        _no_unknown(
            data,
            {
                "name",
                "description",
                "robot",
                "reference",
                "follower",
                "disturbance",
                "weights",
                "terminal",
                "horizon",
                "observer",
                "design",
                "reading",
                "simulation",
                "implementation",
            },
            "",
        )
        name = data.get("name", "scenario")
        if not isinstance(name, str) or not name:
            raise ScenarioError("name", name, "a non-empty string")
        description = data.get("description", "")
        if not isinstance(description, str):
            raise ScenarioError("description", description, "a string")

        robot = _parse_robot(_table(data, "robot"))
        reference = _parse_reference(_table(data, "reference"))
        t = _table(data, "follower")
        _no_unknown(t, {"pose0"}, "follower")
        follower = Follower(pose0=_pose(t, "pose0", "follower", "(3)"))
        disturbance = _parse_disturbance(_table(data, "disturbance"))
        weights, terminal = _parse_weights_terminal(data)
        horizon = _parse_horizon(_table(data, "horizon"))
        delta = horizon.delta
        observer = _parse_observer(_table(data, "observer"))
        varrho, eps = _parse_design(_table(data, "design", optional=True), robot.a)
        reading = _parse_reading(_table(data, "reading", optional=True))
        check_compensation(reading.compensation, observer.kind)
        t = _table(data, "simulation", optional=True)
        _no_unknown(t, {"duration"}, "simulation")
        duration = _num(t, "duration", "simulation", positive=True, default=60.0)
        check_duration(duration, delta, name="simulation.duration")
        simulation = Simulation(duration=duration)
        implementation = parse_implementation(data.get("implementation", {}), delta=delta)

        return cls(
            name=name,
            description=description,
            robot=robot,
            reference=reference,
            follower=follower,
            disturbance=disturbance,
            weights=weights,
            terminal=terminal,
            horizon=horizon,
            observer=observer,
            varrho=varrho,
            eps=eps,
            reading=reading,
            simulation=simulation,
            implementation=implementation,
        )

    # ----------------------------------------------------------------- output
    def to_dict(self) -> dict[str, Any]:
        """Nested, JSON- and TOML-safe dict; ``Scenario.from_dict(s.to_dict()) == s``."""
        d = self.disturbance
        dist: dict[str, Any] = {"model": d.model, "eta": d.eta}
        if d.model == "harmonic":
            dist["terms"] = [
                {
                    "amplitude": h.amplitude,
                    "frequency": h.frequency,
                    "phase": h.phase,
                    "function": h.function,
                }
                for h in d.terms
            ]
        if d.rate_bound is not None:
            dist["rate_bound"] = d.rate_bound
        if d.model == "constant":
            dist["value"] = d.value
        if d.model == "bounded":
            dist["seed"] = d.seed
        o = self.observer
        obs = o.type.to_table(o)
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "robot": {
                "a": self.robot.a,
                "rho": self.robot.rho,
                **({"printed_b": self.robot.printed_b} if self.robot.printed_b is not None else {}),
            },
            "reference": {
                "vr": self.reference.vr,
                "wr": self.reference.wr,
                "pose0": list(self.reference.pose0),
            },
            "follower": {"pose0": list(self.follower.pose0)},
            "disturbance": dist,
            "weights": {"P": list(self.weights.P), "Q": list(self.weights.Q)},
            "terminal": {"k1": self.terminal.k1, "k2": self.terminal.k2},
            "horizon": {"T": self.horizon.T, "delta": self.horizon.delta},
            "observer": obs,
        }
        design = {}
        if self.varrho is not None:
            design["varrho"] = self.varrho
        if self.eps is not None:
            design["eps"] = self.eps
        if design:
            out["design"] = design
        out["reading"] = self.reading.to_dict()
        out["simulation"] = {"duration": self.simulation.duration}
        if not self.implementation.is_default:  # absent when off: digests of older scenarios stay
            out["implementation"] = self.implementation.to_dict()
        return out

    def to_toml(self) -> str:
        """TOML text that :func:`load_scenario` reads back to an equal scenario."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def write_toml(self, path: str | Path) -> None:
        """Write :meth:`to_toml` atomically (a temporary file renamed into place)."""
        from drmpc_verify.io import atomic_write_text

        atomic_write_text(path, self.to_toml())

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict` (the certificate's input hash)."""
        blob = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()

    def replace(self, changes: dict[str, Any]) -> Scenario:
        """Return a re-validated copy with dotted fields changed.

        ``changes`` maps dotted paths to new values, e.g.
        ``{"terminal.k1": 1.3, "design.varrho": 0.008}``; a value of ``None``
        removes an optional field.
        """
        d = copy.deepcopy(self.to_dict())
        for path, value in changes.items():
            parts = path.split(".")
            if not all(parts):
                raise ScenarioError(path, value, "a dotted field name such as robot.a")
            node = d
            for p in parts[:-1]:
                node = node.setdefault(p, {})
                if not isinstance(node, dict):
                    raise ScenarioError(path, value, f"a field of a table ({p!r} is not one)")
            if value is None:
                node.pop(parts[-1], None)
            else:
                node[parts[-1]] = list(value) if isinstance(value, tuple) else value
        return Scenario.from_dict(d)

    def with_reading(
        self,
        tightening: str | None = None,
        lambda_r: str | None = None,
        compensation: str | None = None,
    ) -> Scenario:
        """A copy with the given readings (``None`` keeps the scenario's)."""
        ch: dict[str, Any] = {}
        if tightening is not None:
            ch["reading.tightening"] = tightening
        if lambda_r is not None:
            ch["reading.lambda_r"] = lambda_r
        if compensation is not None:
            ch["reading.compensation"] = compensation
        return self.replace(ch) if ch else self


def check_compensation(compensation: str, observer_kind: str) -> None:
    """Raise unless ``compensation`` is a known reading that the observer supports.

    ``"predictive"`` extrapolates the estimate with the exosystem (18): only observer types
    that list it in their ``compensations`` (DOB (19)) support it.
    """
    if compensation not in COMPENSATIONS:
        raise ScenarioError(
            "reading.compensation", compensation, f"one of {list(COMPENSATIONS)}", "(30)"
        )
    if compensation not in observer_type(observer_kind).compensations:
        raise ScenarioError(
            "reading.compensation",
            compensation,
            f"'held' or 'continuous' for {observer_type(observer_kind).title} ('predictive' "
            "extrapolates with an exosystem (18), as DOB (19) has)",
            "(18), (30)",
        )


def _parse_robot(t: dict[str, Any]) -> Robot:
    _no_unknown(t, {"a", "rho", "printed_b"}, "robot")
    a = _num(t, "a", "robot", positive=True, ref="(2)")
    rho = _num(t, "rho", "robot", positive=True, ref="(2), (3)")
    printed_b = _opt_num(t, "printed_b", "robot", positive=True, ref="Sec. VI")
    return Robot(a=a, rho=rho, printed_b=printed_b)


def _parse_reference(t: dict[str, Any]) -> Reference:
    _no_unknown(t, {"vr", "wr", "pose0"}, "reference")
    return Reference(
        vr=_num(t, "vr", "reference", ref="(1)"),
        wr=_num(t, "wr", "reference", ref="(1)"),
        pose0=_pose(t, "pose0", "reference", "(1)"),
    )


def _parse_weights_terminal(data: dict[str, Any]) -> tuple[Weights, Terminal]:
    t = _table(data, "weights")
    _no_unknown(t, {"P", "Q"}, "weights")
    P = _vec(t, "P", "weights", n=2, positive=True, ref="(10)")
    Q = _vec(t, "Q", "weights", n=2, positive=True, ref="(10)")
    weights = Weights(P=P, Q=Q)  # type: ignore[arg-type]
    t = _table(data, "terminal")
    _no_unknown(t, {"k1", "k2"}, "terminal")
    terminal = Terminal(
        k1=_num(t, "k1", "terminal", positive=True, ref="(13)"),
        k2=_num(t, "k2", "terminal", positive=True, ref="(13)"),
    )
    return weights, terminal


def _parse_horizon(t: dict[str, Any]) -> Horizon:
    from drmpc_verify.limits import check_steps

    _no_unknown(t, {"T", "delta"}, "horizon")
    T = _num(t, "T", "horizon", positive=True, ref="Problem 1")
    delta = _num(t, "delta", "horizon", positive=True, ref="Problem 1")
    # finite, at most MAX_STEPS, integer (T/delta = 1e308/1e-320 overflowed in round())
    check_steps(T, delta, "horizon.T", "(29), T = N delta")
    return Horizon(T=T, delta=delta)


def _parse_design(t: dict[str, Any], a: float) -> tuple[float | None, float | None]:
    _no_unknown(t, {"varrho", "eps"}, "design")
    varrho = _opt_num(t, "varrho", "design", nonneg=True, ref="(26), Lemma 3")
    eps = _opt_num(t, "eps", "design", positive=True, ref="(28)")
    if varrho is not None and not varrho < a:
        raise ScenarioError(
            "design.varrho",
            varrho,
            f"< robot.a = {a!r} (so that a - varrho > 0)",
            "r in Problem 1",
        )
    return varrho, eps


def _parse_reading(t: dict[str, Any]) -> Reading:
    _no_unknown(t, {"tightening", "lambda_r", "compensation"}, "reading")
    return Reading(
        tightening=_choice(t, "tightening", "reading", TIGHTENINGS, "shift", "(26), ambiguity B"),
        lambda_r=_choice(
            t, "lambda_r", "reading", LAMBDA_R_READINGS, "literal", "r in Problem 1, ambiguity C"
        ),
        compensation=_choice(
            t,
            "compensation",
            "reading",
            COMPENSATIONS,
            "held",
            "(30), Algorithm 1 step 4, ambiguity D",
        ),
    )


def _parse_disturbance(t: dict[str, Any]) -> Disturbance:
    path = "disturbance"
    _no_unknown(t, {"model", "eta", "terms", "rate_bound", "value", "seed"}, path)
    model = _choice(t, "model", path, DISTURBANCE_MODELS, ref="Assumption 1")
    eta = _num(t, "eta", path, positive=True, ref="Assumption 1")
    rate = _opt_num(t, "rate_bound", path, nonneg=True, ref="Proposition 1, (15)")
    terms: list[HarmonicTerm] = []
    value = None
    seed = 0
    if model == "harmonic":
        raw = t.get("terms")
        if not isinstance(raw, list) or not raw:
            raise ScenarioError(
                f"{path}.terms",
                raw if raw is not None else "<missing>",
                "a non-empty list of harmonic terms",
                "(33)",
            )
        for i, term in enumerate(raw):
            p = f"{path}.terms[{i}]"
            if not isinstance(term, dict):
                raise ScenarioError(p, term, "a table with amplitude, frequency, phase, function")
            _no_unknown(term, {"amplitude", "frequency", "phase", "function"}, p)
            terms.append(
                HarmonicTerm(
                    amplitude=_num(term, "amplitude", p, nonneg=True, ref="(33)"),
                    frequency=_num(term, "frequency", p, nonneg=True, ref="(33)"),
                    phase=_num(term, "phase", p, default=0.0, ref="(33)"),
                    function=_choice(term, "function", p, HARMONIC_FUNCTIONS, "sin", "(33)"),
                )
            )
        if "value" in t:
            raise ScenarioError(f"{path}.value", t["value"], "absent for model 'harmonic'")
    elif model == "constant":
        value = _num(t, "value", path, ref="Assumption 1")
        if "terms" in t:
            raise ScenarioError(f"{path}.terms", t["terms"], "absent for model 'constant'")
    else:  # bounded
        if rate is None:
            raise ScenarioError(
                f"{path}.rate_bound",
                "<missing>",
                "a bound >= 0 on |d_v'| (required for model 'bounded')",
                "Proposition 1, (15)",
            )
        s = t.get("seed", 0)
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise ScenarioError(f"{path}.seed", s, "a non-negative integer")
        seed = s
        if "terms" in t or "value" in t:
            raise ScenarioError(
                path,
                sorted(k for k in ("terms", "value") if k in t),
                "no 'terms' or 'value' for model 'bounded'",
            )
    return Disturbance(
        model=model,
        eta=eta,
        terms=tuple(terms),
        rate_bound=rate,
        value=value,
        seed=seed,
    )


def _parse_observer(t: dict[str, Any]) -> Observer:
    """The ``[observer]`` table, read by the registered observer type it names."""
    path = "observer"
    types = [observer_type(n) for n in observer_names()]
    allowed = {"type"}.union(*(ot.keys for ot in types))
    _no_unknown(t, allowed, path)
    refs = ", ".join(ot.equation for ot in types)
    ot = observer_type(_choice(t, "type", path, tuple(observer_names()), ref=refs))
    extra = sorted(set(t) - {"type"} - ot.keys)
    if extra:
        raise ScenarioError(
            f"{path}.{extra[0]}",
            t[extra[0]],
            f"absent for observer type {ot.name!r}",
            ot.equation,
        )
    return ot.parse(t, path)


# --------------------------------------------------------------------------- presets
_PAPER_COMMON: dict[str, Any] = {
    # b = a / rho is derived; the paper prints b = 4.8598, carried only for comparison.
    "robot": {"a": 0.13, "rho": 0.0267, "printed_b": 4.8598},
    "reference": {"vr": 0.015, "wr": 0.04, "pose0": [0.0, 0.0, math.pi / 3]},
    "follower": {"pose0": [0.2, -0.2, -math.pi / 2]},
    "disturbance": {
        "model": "harmonic",
        "eta": 0.0042,
        "terms": [
            {"amplitude": 0.0024, "frequency": 2.5, "phase": 1.0, "function": "sin"},
            {"amplitude": 0.0019, "frequency": 1.25, "phase": 0.0, "function": "cos"},
        ],
    },
    "weights": {"P": [0.4, 0.4], "Q": [0.2, 0.2]},
    "terminal": {"k1": 1.2, "k2": 1.2},
    "horizon": {"T": 4.0, "delta": 0.05},
    "simulation": {"duration": 60.0},
}

PRESETS: dict[str, dict[str, Any]] = {
    "paper-dob14": {
        "name": "paper-dob14",
        "description": "Sec. VI of the paper as printed, DOB (14) with L1 = 15, eps = 0.0593 "
        "(varrho is not printed: left free).",
        **copy.deepcopy(_PAPER_COMMON),
        "observer": {"type": "dob14", "L1": 15.0},
        "design": {"eps": 0.0593},
    },
    "paper-dob19": {
        "name": "paper-dob19",
        "description": "Sec. VI of the paper as printed, DOB (19) with frequencies 2.5, 1.25, "
        "C = [1, 0, 0, 1], poles [-1, -2, -1.5, -3], eps = 0.0584; the printed "
        "gain L is carried for comparison (varrho is not printed: left free).",
        **copy.deepcopy(_PAPER_COMMON),
        "observer": {
            "type": "dob19",
            "frequencies": [2.5, 1.25],
            "C": [1.0, 0.0, 0.0, 1.0],
            "poles": [-1.0, -2.0, -1.5, -3.0],
            "printed_L": [5.2, 6.5653, 3.3807, 2.3],
        },
        "design": {"eps": 0.0584},
    },
}


def _experiment(base: str) -> dict[str, Any]:
    d = copy.deepcopy(PRESETS[base])
    d["name"] = base.replace("paper-", "paper-experiment-")
    d["description"] = (
        f"Sec. VI-B, the E-puck experiment: the task, weights and DOB of `{base}` with the "
        "disturbance (33) added artificially, and plausible E-puck implementation values "
        "(motion-capture pose noise, Wi-Fi delay, DOB on the robot's microcontroller, stepper "
        "wheels). The paper prints none of these values: they are inputs, each with its "
        "source in drmpc_verify.implementation.EPUCK_IMPLEMENTATION, not findings."
    )
    d["implementation"] = copy.deepcopy(EPUCK_IMPLEMENTATION)
    return d


#: Sec. VI-B: the paper presets on the E-puck (implementation effects on).
EXPERIMENT_PRESETS: dict[str, dict[str, Any]] = {
    "paper-experiment-dob14": _experiment("paper-dob14"),
    "paper-experiment-dob19": _experiment("paper-dob19"),
}


def preset_names(*, experiments: bool = False) -> list[str]:
    """Names of the paper presets, sorted (``paper-dob14``, ``paper-dob19``: Sec. VI-A as
    printed); with ``experiments``, also the Sec. VI-B presets (:data:`EXPERIMENT_PRESETS`)."""
    return sorted(PRESETS) + (sorted(EXPERIMENT_PRESETS) if experiments else [])


def preset(name: str) -> Scenario:
    """Return a built-in preset: ``paper-dob14``, ``paper-dob19``, ``paper-experiment-dob14``
    or ``paper-experiment-dob19``.

    Parameters
    ----------
    name : str
        The preset's name (:func:`preset_names` with ``experiments=True`` lists them).

    Returns
    -------
    Scenario
        A fresh, validated scenario (its tables are copied).

    Raises
    ------
    ScenarioError
        If ``name`` is not a preset.
    """
    table = PRESETS.get(name) or EXPERIMENT_PRESETS.get(name)
    if table is None:
        raise ScenarioError("preset", name, f"one of {preset_names(experiments=True)}")
    return Scenario.from_dict(copy.deepcopy(table))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file.

    Parameters
    ----------
    path : str or Path
        The file; ``"-"`` reads standard input.

    Returns
    -------
    Scenario
        Built by :meth:`Scenario.from_dict` from the file's tables.

    Raises
    ------
    ScenarioError
        The file cannot be read, is not UTF-8 or not TOML (a :class:`~drmpc_verify.errors.PathError`),
        or a field is invalid.
    """
    from drmpc_verify.io import read_toml

    data, _ = read_toml(path if path == "-" else str(path), "scenario file")
    return Scenario.from_dict(data)
