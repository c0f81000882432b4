"""Argument validation at every boundary: the CLI, the Python API and campaigns.

One small function per rule, each raising a one-line :class:`~drmpc_verify.errors.DrmpcError`
that names the field, its value, the relation expected and the paper reference (the way
``hypothesis/internal/validation.py`` keeps every argument check in one place).  The CLI
parses strings with :func:`parse_number`; library entry points check typed values with
:func:`check_number`, :func:`check_integer`, :func:`check_choice`; every simulated
duration, whatever the command, goes through :func:`check_duration`.

Every check takes the field or option first (``name``, named in the message), then the
value to check (``value``; ``text``, the option's text or ``None`` when it was not given,
for the parsers), and returns the value checked.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from drmpc_verify.errors import OptionError, ScenarioError

__all__ = [
    "DURATION_RTOL",
    "check_number",
    "check_integer",
    "check_choice",
    "check_duration",
    "check_duration_all",
    "parse_number",
    "parse_integer",
]

#: Relative tolerance of "an integer multiple of delta" (absorbs decimal round-off only).
DURATION_RTOL = 1e-9


def check_number(
    name: str,
    value: Any,
    *,
    positive: bool = False,
    nonneg: bool = False,
    finite: bool = True,
    below: float | None = None,
    below_name: str = "",
    ref: str = "",
) -> float:
    """A real number (not a bool), finite unless ``finite=False``; returned as ``float``.

    Parameters
    ----------
    name, value
        The field or option and the value (see the module docstring).
    positive, nonneg : bool
        Require ``> 0`` / ``>= 0``.
    finite : bool
        Refuse NaN and infinities (default).
    below : float, optional
        Require ``value < below``; ``below_name`` names the bound in the message.
    below_name : str
        Name of ``below`` (e.g. ``"robot.a"``).
    ref : str
        Paper reference of the relation (e.g. ``"(26)"``).

    Raises
    ------
    ScenarioError
        Not a number, not finite, not ``> 0`` / ``>= 0``, or not ``< below``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(name, value, "a number", ref)
    try:
        v = float(value)
    except OverflowError:
        raise ScenarioError(name, value, "a number of floating-point size", ref) from None
    if finite and not math.isfinite(v):
        raise ScenarioError(name, value, "a finite number", ref)
    if positive and not v > 0:
        raise ScenarioError(name, v, "> 0", ref)
    if nonneg and not v >= 0:
        raise ScenarioError(name, v, ">= 0", ref)
    if below is not None and not v < below:
        raise ScenarioError(name, v, f"< {below_name or 'bound'} = {below!r}", ref)
    return v


def check_integer(
    name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """An ``int`` (not a bool) within ``[minimum, maximum]``.

    Parameters
    ----------
    name, value
        The field or option and the value (see the module docstring).
    minimum, maximum : int, optional
        Inclusive bounds.

    Raises
    ------
    OptionError
        Not an integer, or out of bounds.
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise OptionError(name, value, "an integer")
    if minimum is not None and value < minimum:
        raise OptionError(name, value, f"an integer >= {minimum}")
    if maximum is not None and value > maximum:
        raise OptionError(name, value, f"an integer <= {maximum}")
    return value


def check_choice(name: str, value: Any, allowed: Iterable[str]) -> str:
    """One of ``allowed`` (a sequence, or a registry's keys).

    Parameters
    ----------
    name, value
        The field or option and the value (see the module docstring).
    allowed : iterable of str
        The accepted names (listed in the message).

    Raises
    ------
    OptionError
        ``value`` is not one of them.
    """
    names = list(allowed)
    if not isinstance(value, str) or value not in names:
        raise OptionError(name, value, names)
    return value


def check_duration(
    duration: Any, delta: float, *, name: str = "duration", ref: str = "Algorithm 1"
) -> tuple[float, int]:
    """A simulated duration: finite, ``> 0`` and an integer multiple of ``delta``.

    The one rule of every command that simulates (``simulate``, ``falsify``, ``report``,
    ``campaign``) and of scenario files: a duration is never rounded to the sampling grid.

    Parameters
    ----------
    duration : float
        Seconds.
    delta : float
        The sampling period ``horizon.delta`` of Algorithm 1.
    name : str
        The field or option, for the message.
    ref : str
        Paper reference (default ``"Algorithm 1"``).

    Returns
    -------
    (float, int)
        The duration and the number of steps ``K = duration / delta`` of Algorithm 1.

    Raises
    ------
    ScenarioError
        Not finite, not ``> 0``, or not a multiple of ``delta`` (to :data:`DURATION_RTOL`).
    """
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not math.isfinite(duration)
        or not duration > 0
    ):
        raise ScenarioError(name, duration, "a finite number > 0 [s]", ref)
    n = float(duration) / delta
    if not math.isfinite(n):
        raise ScenarioError(name, duration, f"a duration of finitely many steps of {delta!r}", ref)
    K = int(round(n))
    if K < 1 or abs(n - K) > DURATION_RTOL * max(1.0, n):
        raise ScenarioError(
            name,
            duration,
            f"an integer multiple of horizon.delta = {delta!r} (duration/delta = {n!r})",
            ref,
        )
    return float(duration), K


def check_duration_all(
    duration: Any, deltas: Sequence[float], *, name: str = "duration", ref: str = "Algorithm 1"
) -> float:
    """:func:`check_duration` against every ``delta`` a command may simulate with.

    Parameters
    ----------
    duration : float
        Seconds.
    deltas : sequence of float
        Every sampling period of the runs (e.g. of a falsification search's horizons).
    name, ref : str
        As for :func:`check_duration`.

    Returns
    -------
    float

    Raises
    ------
    ScenarioError
        Not a multiple of one of them (the list is named).
    """
    ds = sorted(set(deltas))
    for d in ds:
        try:
            check_duration(duration, d, name=name, ref=ref)
        except ScenarioError as exc:
            if len(ds) == 1:
                raise
            raise ScenarioError(
                name,
                duration,
                f"an integer multiple of every horizon.delta it runs with ({ds}; "
                f"duration/{d!r} = {float(duration) / d!r})",
                ref,
            ) from exc
    return float(duration)


def parse_number(
    name: str,
    text: str | None,
    *,
    positive: bool = False,
    nonneg: bool = False,
    ref: str = "",
) -> float | None:
    """A command-line number (``None`` when the option was not given); finite.

    Parameters
    ----------
    name, text
        The option and its text (see the module docstring).
    positive, nonneg : bool
        Require ``> 0`` / ``>= 0``.
    ref : str
        Paper reference of the relation.

    Raises
    ------
    ScenarioError
        Not a number, not finite, or out of range.
    """
    if text is None:
        return None
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ScenarioError(name, text, "a number", ref) from None
    if not math.isfinite(v):
        raise ScenarioError(name, text, "a finite number", ref)
    return check_number(name, v, positive=positive, nonneg=nonneg, ref=ref)


def parse_integer(name: str, text: str | None, *, minimum: int | None = None) -> int | None:
    """A command-line integer (``None`` when the option was not given).

    Parameters
    ----------
    name, text
        The option and its text (see the module docstring).
    minimum : int, optional
        Inclusive lower bound.

    Raises
    ------
    OptionError
        Not a base-10 integer, or below ``minimum``.
    """
    if text is None:
        return None
    try:
        v = int(text, 10)
    except (TypeError, ValueError):
        raise OptionError(name, text, "an integer") from None
    return check_integer(name, v, minimum=minimum)
