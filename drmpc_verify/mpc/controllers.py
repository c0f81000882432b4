"""The controllers of the closed loop, by name: DRMPC (Problem 1 + (30)) and the baselines.

One :class:`Controller` record per controller says what the OCP and the simulator need
to know about it: whether it solves Problem 1 (23)-(28) (tightened input set (26), state
constraint (27), terminal set (28)) or a baseline of Sec. VI, whether its OCP is a
stage chain (so the Newton and SQP backends apply), and whether the applied input is
compensated by the DOB estimate (30).  :func:`controller` looks one up by name and, for
an unknown name, raises an :class:`~drmpc_verify.errors.OptionError` listing what is
available; :func:`controller_names` and :func:`controllers_help` are what the CLI and
campaigns offer.  Adding a controller is one :func:`register` call (plus its OCP).
"""

from __future__ import annotations

from dataclasses import dataclass

from drmpc_verify.registry import Registry

__all__ = ["Controller", "register", "controller", "controller_names", "controllers_help"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Controller:
    """One closed-loop controller.

    Attributes
    ----------
    name : str
        The name the CLI, campaigns and :func:`drmpc_verify.sim.simulate` take.
    help : str
        What it is, in a few words (the CLI's ``--controller`` help).
    reference : str
        Where the paper defines it.
    problem1 : bool
        Solves Problem 1 (tightened set (26), (27), (28)); else a baseline on ``U``.
    chain : bool
        Its OCP is a stage chain (single shooting over one input sequence).
    compensates : bool
        Applies (30): ``u = u* - [dhat_v(t_k), 0]``; else ``u = u*``.
    """

    name: str
    help: str
    reference: str
    problem1: bool
    chain: bool
    compensates: bool


_CONTROLLERS: Registry[Controller] = Registry("controller", "controller")


def register(c: Controller) -> Controller:
    """Add ``c`` to the registry (names are unique)."""
    return _CONTROLLERS.add(c.name, c)


def controller(name: str, *, option: str = "controller") -> Controller:
    """The registered controller ``name``; :class:`~drmpc_verify.errors.OptionError` naming
    ``option`` and listing :func:`controller_names` otherwise."""
    return _CONTROLLERS.get(name, option=option)


def controller_names() -> list[str]:
    """Names of the registered controllers, the default (``"drmpc"``) first."""
    return _CONTROLLERS.names()


def controllers_help(default: str = "drmpc") -> str:
    """``"drmpc (..., default), nominal (...), ..."``: the CLI's ``--controller`` help."""
    return ", ".join(
        f"{c.name} ({c.help}{', default' if c.name == default else ''})"
        for _, c in _CONTROLLERS.items()
    )


# name, help (the CLI's), reference, problem1, chain, compensates
_BUILTIN = (
    ("drmpc", "Problem 1 + compensation (30)", "Problem 1, (30), Algorithm 1", True, True, True),
    ("nominal", "Problem 1, no compensation", "Problem 1", True, True, False),
    (
        "robust",
        "restricted constraints, in the spirit of [34]",
        "Sec. VI, [34]",
        False,
        True,
        False,
    ),
    ("minmax", "scenario min-max, in the spirit of [35]", "Sec. VI, [35]", False, False, False),
)
for _name, _help, _ref, _p1, _chain, _comp in _BUILTIN:
    register(
        Controller(
            name=_name, help=_help, reference=_ref, problem1=_p1, chain=_chain, compensates=_comp
        )
    )
