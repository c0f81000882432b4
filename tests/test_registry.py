"""drmpc_verify.registry: entries by name, one error that names the option and the choices."""

from __future__ import annotations

import pytest

from drmpc_verify.errors import OptionError
from drmpc_verify.registry import Registry


class A:
    pass


class B:
    pass


def test_registration_order_lookup_and_the_error_of_an_unknown_name():
    r: Registry[object] = Registry("thing", "--thing")
    a, b = A(), B()
    assert r.add("b", b) is b
    r.add("a", a)
    assert r.names() == ["b", "a"]
    assert r.items() == [("b", b), ("a", a)]
    assert r.get("a") is a
    for bad in ("c", None, 3, ["a"]):
        with pytest.raises(OptionError) as info:
            r.get(bad)
        assert (info.value.option, info.value.value, info.value.allowed) == (
            "--thing",
            bad,
            ["b", "a"],
        )
    with pytest.raises(OptionError, match=r"^other = 'c': expected one of \['b', 'a'\]$"):
        r.get("c", option="other")


def test_a_second_entry_is_refused_unless_it_replaces_one_of_its_type():
    r: Registry[object] = Registry("thing", "thing")
    first = r.add("x", A())
    with pytest.raises(ValueError, match=r"thing 'x' is already registered \(A\)"):
        r.add("x", B())
    with pytest.raises(ValueError, match=r"thing 'x' is already registered \(A\)"):
        r.add("x", A())
    second = r.add("x", A(), replace_same_type=True)
    assert r.get("x") is second is not first
    with pytest.raises(ValueError, match="already registered"):
        r.add("x", B(), replace_same_type=True)
    with pytest.raises(ValueError, match="a thing needs a name"):
        r.add("", A())
    r.remove("x")
    r.remove("x")  # absent: nothing to do
    assert r.names() == []


def test_order_sorts_stably_by_the_key():
    r: Registry[int] = Registry("number", "n", order=lambda v: v % 2)
    for name, v in [("three", 3), ("two", 2), ("one", 1), ("four", 4)]:
        r.add(name, v)
    assert r.names() == ["two", "four", "three", "one"]
