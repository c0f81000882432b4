"""Every public name has a docstring (after python-control's ``docstrings_test.py``).

Public means listed in the ``__all__`` of the package or of one of its subpackages (the names
that docs/api.rst renders).  Checks, with no exceptions:

- every public function and class has a docstring, and every package a module docstring;
- every public method and property defined in a public class has a docstring;
- every parameter of a public function is named in its docstring (as a whole word, as in a
  numpydoc ``Parameters`` entry ``name : type``).

The checker itself is tested on synthetic classes and functions (it must report an
undocumented method, property and parameter, and nothing on a documented one).

Constants (module-level data) are documented by a ``#:`` comment in their module and are not
checked here.
"""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Iterable
from typing import Any

PACKAGES = [
    "drmpc_verify",
    "drmpc_verify.scenario",
    "drmpc_verify.errors",
    "drmpc_verify.io",
    "drmpc_verify.validation",
    "drmpc_verify.jsonio",
    "drmpc_verify.progress",
    "drmpc_verify.paper",
    "drmpc_verify.rigorous",
    "drmpc_verify.certify",
    "drmpc_verify.design",
    "drmpc_verify.monitors",
    "drmpc_verify.falsify",
    "drmpc_verify.sim",
    "drmpc_verify.mpc",
    "drmpc_verify.report",
    "drmpc_verify.campaign",
    "drmpc_verify.cli",
]


def _public():
    """``(public name, object)`` of each public function and class, once each.

    The public name is the first package (in :data:`PACKAGES` order) that lists it, so it does
    not change when the code moves between the modules of a subpackage.
    """
    seen = set()
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and id(obj) not in seen:
                seen.add(id(obj))
                yield f"{pkg}.{name}", obj


def _has_doc(obj) -> bool:
    doc = obj.fget.__doc__ if isinstance(obj, property) and obj.fget else obj.__doc__
    return bool(doc and doc.strip())


def _named(name: str, doc: str) -> bool:
    """Whether ``name`` occurs in ``doc`` as a whole word (``t`` is not named by ``delta``)."""
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", doc) is not None


def _gaps(public: Iterable[tuple[str, Any]] | None = None) -> tuple[list[str], list[str]]:
    """(public functions/classes without a docstring, method and parameter gaps).

    ``public`` defaults to :func:`_public`; the self-tests pass synthetic objects.
    """
    hard, soft = [], []
    for where, obj in _public() if public is None else public:
        if not _has_doc(obj):
            hard.append(where)
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if (inspect.isfunction(member) or isinstance(member, property)) and not _has_doc(
                    member
                ):
                    soft.append(f"M {where}.{attr}")
        elif obj.__doc__:
            for p in inspect.signature(obj).parameters.values():
                if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.name in ("self", "cls"):
                    continue
                if not _named(p.name, obj.__doc__):
                    soft.append(f"P {where}({p.name})")
    return hard, soft


def test_every_package_has_a_docstring_and_lists_what_it_defines():
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        assert mod.__doc__ and mod.__doc__.strip(), f"{pkg} has no module docstring"
        for name in mod.__all__:
            assert hasattr(mod, name), f"{pkg}.__all__ lists {name!r}, which it does not define"


def test_every_public_function_and_class_has_a_docstring():
    hard, _ = _gaps()
    assert not hard, f"public names without a docstring: {', '.join(sorted(hard))}"


def test_every_public_method_and_parameter_is_documented():
    _, soft = _gaps()
    assert not soft, (
        f"{len(soft)} documentation gap(s) (M: public method/property without a docstring, "
        f"P: parameter not named in the docstring): " + "; ".join(sorted(soft))
    )


# --------------------------------------------------------------------------- the checker itself
class _Synthetic:
    """A class with one documented and several undocumented public members."""

    def documented(self):
        """Has a docstring."""

    def undocumented(self):
        pass

    @property
    def bare_property(self):
        return 1

    @staticmethod
    def bare_static(x):
        return x

    @classmethod
    def documented_class_method(cls):
        """Has a docstring."""

    def _private(self):  # private: not checked
        pass


def _partly_documented(alpha, t, beta=0.0, *args, **kwargs):
    """Scale ``alpha`` by ``beta``.

    Parameters
    ----------
    alpha : float
        The value (its name contains the letter of the undocumented parameter: a
        substring, not a naming).
    beta : float, optional
        The factor.
    """


def _fully_documented(x, y=1):
    """Add.

    Parameters
    ----------
    x, y : float
        The terms.
    """


def _undocumented(x):
    return x


def test_the_checker_reports_undocumented_members_and_parameters():
    hard, soft = _gaps(
        [
            ("syn.Synthetic", _Synthetic),
            ("syn.partly", _partly_documented),
            ("syn.fully", _fully_documented),
            ("syn.none", _undocumented),
        ]
    )
    assert hard == ["syn.none"]
    assert sorted(soft) == [
        "M syn.Synthetic.bare_property",
        "M syn.Synthetic.bare_static",
        "M syn.Synthetic.undocumented",
        "P syn.partly(t)",
    ]


def test_the_checker_passes_a_documented_class_and_function():
    hard, soft = _gaps([("syn.fully", _fully_documented), ("syn.doc", _Documented)])
    assert (hard, soft) == ([], [])


class _Documented:
    """Every public member documented."""

    def method(self, a):
        """Uses ``a``."""

    @property
    def prop(self):
        """A property."""


def test_the_check_sees_a_new_undocumented_public_name(monkeypatch):
    """Through ``__all__``: a new public function without a docstring, and one with an
    unnamed parameter, are reported by the real walk over the packages."""
    import drmpc_verify.io as io

    def undocumented(x):
        return x

    def half_documented(path, mode):
        """Open ``path``."""

    monkeypatch.setattr(io, "undocumented", undocumented, raising=False)
    monkeypatch.setattr(io, "half_documented", half_documented, raising=False)
    monkeypatch.setattr(io, "__all__", [*io.__all__, "undocumented", "half_documented"])
    hard, soft = _gaps()
    assert "drmpc_verify.io.undocumented" in hard
    mine = [g for g in soft if "drmpc_verify.io.half_documented" in g]
    assert mine == ["P drmpc_verify.io.half_documented(mode)"]
