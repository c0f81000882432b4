"""Shared entries of numpydoc docstrings, written once and filled in at import.

After SciPy's ``scipy._lib.doccer``: a docstring line that is only ``%(name)s`` is replaced
by the entry :data:`PARAMS` ``[name]``, indented like the placeholder, so that a parameter that
many functions take (the array module ``xp``, the wheel offset ``rho``, the pose ``xi``) is
described in one place.  :func:`fill_doc` does it for one function; the text Sphinx, ``help()``
and the docstring tests see is the filled one.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TypeVar

__all__ = ["PARAMS", "docformat", "fill_doc"]

F = TypeVar("F", bound=Callable[..., object])

#: numpydoc ``Parameters`` entries shared by several functions (name line, then description)
PARAMS: dict[str, str] = {
    "xp": "xp : module, optional\n"
    "    Array module: NumPy when ``None`` (the default) or ``casadi`` (then the arguments may be\n"
    "    SX/MX symbols and the result is a CasADi column).",
    "rho": "rho : float\n"
    "    Half the wheel base, the offset of the head point (m); 0.0267 m in Sec. VI.",
    "theta": "theta : float or casadi.SX\n    Heading ``theta_f`` of the follower (rad).",
    "xi": "xi : (3,) array_like or casadi.SX\n"
    "    Follower pose ``xi_f = [x_f, y_f, theta_f]`` (m, m, rad).",
    "u": "u : (2,) array_like or casadi.SX\n    Input ``u_f = [v_f, omega_f]`` (m/s, rad/s).",
    "dv": "dv : float or casadi.SX\n"
    "    Disturbance ``d_v`` on the forward speed (m/s), Assumption 1.",
    "t": "t : float or array_like\n    Time(s) (s).",
    "vr": "vr : float or casadi.SX\n    Reference forward speed ``v_r`` (m/s); 0.015 in Sec. VI.",
    "p_rf_nominal": "p_rf : (2,) array_like or casadi.SX\n"
    "    Nominal position error ``p~_rf = [x, y]`` (m).",
    "theta_rf_nominal": "theta_rf : float or casadi.SX\n"
    "    Nominal heading error ``theta~_rf`` (rad).",
    "u_seq": "u_seq : (n, 2) array_like\n"
    "    Inputs held over consecutive intervals of length ``delta``.",
    "sc_cost": "sc : Scenario\n"
    "    The scenario: horizon ``T``, ``delta``, ``N``, ``rho``, the weights ``P``, ``Q`` of (10)\n"
    "    and the reference (1).",
    "xi_start": "xi_start : (3,) array_like\n    Nominal follower state ``xi~_f(t_start)``.",
    "t_start": "t_start : float\n    Time of ``xi_start`` (s).",
    "delta": "delta : float\n    Sampling period (s).",
    "I_e": "I_e : float or array_like\n    ``int_{t_k}^{t_{k+1}} |e_dv|`` per step (m).",
    "a": "a : float\n    Forward-speed limit ``a`` of (2) (m/s).",
    "T": "T : float\n    Prediction horizon (s).",
    "r": "r : float\n    State-constraint radius ``r`` of (27)-(28) (m).",
}

_PLACEHOLDER = re.compile(r"^(?P<indent>[ \t]*)%\((?P<name>\w+)\)s[ \t]*$", re.M)


def docformat(doc: str, entries: dict[str, str]) -> str:
    """``doc`` with each line that is only ``%(name)s`` replaced by ``entries[name]``.

    Parameters
    ----------
    doc : str
        A docstring.
    entries : dict of str to str
        Entry texts by name; their continuation lines are indented like the placeholder.

    Returns
    -------
    str
        The filled docstring; a name missing from ``entries`` raises ``KeyError``.
    """

    def sub(m: re.Match[str]) -> str:
        ind = m.group("indent")
        return "\n".join(ind + ln if ln else ln for ln in entries[m.group("name")].splitlines())

    return _PLACEHOLDER.sub(sub, doc)


def fill_doc(f: F) -> F:
    """Decorator: fill the ``%(name)s`` lines of ``f.__doc__`` from :data:`PARAMS`.

    Parameters
    ----------
    f : callable
        A function or method whose docstring holds placeholders.

    Returns
    -------
    callable
        ``f`` itself, its ``__doc__`` filled.
    """
    if f.__doc__:
        f.__doc__ = docformat(f.__doc__, PARAMS)
    return f
