"""The observer registry: every observer type by name, like rockit's ``external/manager.py``.

``@register`` adds an :class:`~drmpc_verify.paper.observers.ObserverType` subclass (one
instance per type); :func:`observer_type` looks one up and, for an unknown name, raises an
:class:`~drmpc_verify.errors.OptionError` that lists what is available;
:func:`observer_names` is what the scenario validation and the CLI offer.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

from drmpc_verify.errors import OptionError

if TYPE_CHECKING:
    from drmpc_verify.paper.observers._base import ObserverType

__all__ = ["register", "observer_type", "observer_names", "observer_types"]

_T = TypeVar("_T", bound="type[ObserverType]")
_TYPES: dict[str, ObserverType] = {}


def observer_type(name: str, *, option: str = "observer.type") -> ObserverType:
    """The registered observer type called ``name``.

    Parameters
    ----------
    name : str
        A registered name (``"dob14"``, ``"dob19"``, ...).
    option : str, optional
        The option or field named in the error message (``"observer.type"`` by default).

    Returns
    -------
    ObserverType
        The registered instance.

    Raises
    ------
    OptionError
        ``name`` is not registered; the message names ``option`` and lists the names
        that are (in registration order).
    """
    try:
        return _TYPES[name]
    except (KeyError, TypeError):
        raise OptionError(option, name, observer_names()) from None


def observer_names() -> list[str]:
    """Names of the registered observer types, in registration order."""
    return list(_TYPES)


def observer_types() -> list[ObserverType]:
    """The registered observer types, in registration order."""
    return list(_TYPES.values())


def register(cls: _T) -> _T:
    """Class decorator: register one instance of ``cls`` under ``cls.name``.

    Methods that override the protocol without a docstring of their own get the
    protocol's (the registered type's API reads as the protocol's).

    Parameters
    ----------
    cls : type
        An :class:`ObserverType` subclass with a unique ``name``.

    Returns
    -------
    type
        ``cls`` itself (so it can be used as a decorator).

    Raises
    ------
    ValueError
        If a type of that name is already registered.
    """
    name = cls.name
    if name in _TYPES:
        raise ValueError(f"observer type {name!r} is registered twice")
    # an override documents itself by the protocol's docstring unless it has its own
    for attr, fn in vars(cls).items():
        if callable(fn) and not getattr(fn, "__doc__", None):
            for klass in cls.__mro__[1:]:
                doc = getattr(vars(klass).get(attr), "__doc__", None)
                if doc:
                    fn.__doc__ = doc
                    break
    _TYPES[name] = cls()
    return cls
