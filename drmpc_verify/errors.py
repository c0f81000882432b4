"""Exception hierarchy of drmpc_verify.

Every error that a user can cause names the offending field, its value, the
relation that was expected, and the paper reference, in one line.  A failed
theorem condition is *not* an error: it is a verdict in a certificate.
"""

from __future__ import annotations

__all__ = ["DrmpcError", "ScenarioError", "OptionError", "ReportError"]


class DrmpcError(Exception):
    """Root of all errors raised by drmpc_verify."""


class ScenarioError(DrmpcError, ValueError):
    """A scenario field is missing, malformed or violates a relation.

    Parameters
    ----------
    field : str
        Dotted path of the field, e.g. ``"robot.a"``.
    value : object
        The offending value.
    expected : str
        The relation that was expected, e.g. ``"> 0"``.
    reference : str, optional
        Where in the paper the relation comes from, e.g. ``"(2)"``.
    """

    def __init__(self, field: str, value: object, expected: str, reference: str = "") -> None:
        self.field = field
        self.value = value
        self.expected = expected
        self.reference = reference
        ref = f" [{reference}]" if reference else ""
        super().__init__(f"{field} = {value!r}: expected {expected}{ref}")


class OptionError(DrmpcError, ValueError):
    """An option (reading, solver, controller, ...) has an unknown value."""

    def __init__(self, option: str, value: object, allowed: object) -> None:
        self.option = option
        self.value = value
        self.allowed = allowed
        super().__init__(f"{option} = {value!r}: expected one of {allowed}")


class ReportError(DrmpcError, RuntimeError):
    """A report notebook failed to execute (names the notebook and the cell)."""
