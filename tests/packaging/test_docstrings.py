"""Every public name has a docstring (after python-control's ``docstrings_test.py``).

Public means listed in the ``__all__`` of the package or of one of its subpackages (the names
that docs/api.rst renders).  Three checks:

- every public function and class has a docstring, and every package a module docstring
  (no exceptions);
- every public method and property defined in a public class has a docstring, and every
  parameter of a public function is named in its docstring (numpydoc ``Parameters``).  The
  gaps that existed when this test was written are listed in ``docstring_gaps.txt``; a *new*
  gap fails the test.  Documenting a listed one needs no change here (delete its line when
  convenient).

Constants (module-level data) are documented by a ``#:`` comment in their module and are not
checked here.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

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

KNOWN_GAPS = {
    ln.strip()
    for ln in (Path(__file__).with_name("docstring_gaps.txt")).read_text().splitlines()
    if ln.strip() and not ln.startswith("#")
}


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


def _gaps() -> tuple[list[str], list[str]]:
    """(public functions/classes without a docstring, method and parameter gaps)."""
    hard, soft = [], []
    for where, obj in _public():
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
                if p.name not in obj.__doc__:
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


def test_no_new_undocumented_method_or_parameter():
    _, soft = _gaps()
    new = sorted(set(soft) - KNOWN_GAPS)
    assert not new, (
        f"{len(new)} new documentation gap(s) (M: public method/property without a docstring, "
        f"P: parameter not named in the docstring): " + "; ".join(new)
    )


def test_the_check_sees_an_undocumented_function(monkeypatch):
    """The checker itself: a public function without a docstring is reported."""
    import drmpc_verify.io as io

    def undocumented(x):
        return x

    monkeypatch.setattr(io, "undocumented", undocumented, raising=False)
    monkeypatch.setattr(io, "__all__", [*io.__all__, "undocumented"])
    hard, _ = _gaps()
    assert any(h.endswith("undocumented") for h in hard)
