"""Named entries looked up by name, like rockit's ``external/manager.py``: :class:`Registry`.

One registry per role: the controllers (:mod:`drmpc_verify.mpc.controllers`) and the solver
backends (:mod:`drmpc_verify.mpc.solvers.registry`).  A lookup of an unknown name raises an
:class:`~drmpc_verify.errors.OptionError` that names the option and lists the registered
names, so the CLI choices, the validation and the error message come from one place.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from drmpc_verify.errors import OptionError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one role by name, in registration order (or ``order``).

    Parameters
    ----------
    what : str
        What an entry is (``"controller"``), for the error on a second registration.
    option : str
        The option an unknown name is reported under (default of :meth:`get`).
    order : callable, optional
        Sort key of the entries for :meth:`items` and :meth:`names` (a stable sort of the
        registration order); default: registration order.
    """

    def __init__(self, what: str, option: str, order: Callable[[T], Any] | None = None) -> None:
        self.what = what
        self.option = option
        self._order = order
        self._entries: dict[str, T] = {}

    def add(self, name: str, entry: T, *, replace_same_type: bool = False) -> T:
        """Register ``entry`` under ``name`` (unique; ``replace_same_type``: a second entry of
        the same type replaces the first, e.g. a module imported twice)."""
        if not name:
            raise ValueError(f"a {self.what} needs a name")
        old = self._entries.get(name)
        if old is not None and not (replace_same_type and type(old) is type(entry)):
            raise ValueError(f"{self.what} {name!r} is already registered ({type(old).__name__})")
        self._entries[name] = entry
        return entry

    def remove(self, name: str) -> None:
        """Forget ``name`` if it is registered (tests and plug-ins that clean up)."""
        self._entries.pop(name, None)

    def items(self) -> list[tuple[str, T]]:
        """``(name, entry)`` pairs in the registry's order."""
        items = list(self._entries.items())
        if self._order is not None:
            key = self._order
            items.sort(key=lambda kv: key(kv[1]))
        return items

    def names(self) -> list[str]:
        """The registered names, in the registry's order."""
        return [name for name, _ in self.items()]

    def get(self, name: object, *, option: str | None = None) -> T:
        """The entry called ``name``; an :class:`OptionError` naming ``option`` (default the
        registry's) and listing :meth:`names` otherwise."""
        if not isinstance(name, str) or name not in self._entries:
            raise OptionError(option or self.option, name, self.names())
        return self._entries[name]
