"""The monitor registry's Inequality rows: sides, applicability, the kind under another
reading of (30), the statement's q reading and run-dependent notes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from drmpc_verify.monitors.registry import Inequality, registered


def _ctx(compensation: str = "held") -> SimpleNamespace:
    calls: list[dict] = []

    def trace(name, **kw):
        calls.append({"name": name, **kw})
        return calls[-1]

    return SimpleNamespace(
        sc=SimpleNamespace(reading=SimpleNamespace(compensation=compensation)),
        q_reading="sqrt",
        q={"x": np.array([1.0, 2.0])},
        trace=trace,
        calls=calls,
    )


ROW = Inequality(
    "test.row",
    "(99)",
    "proof",
    "x <= 3",
    "next",
    lambda c: (c.q["x"], 3.0, 0.5),
    applies=("continuous",),
    names_q=True,
    note=lambda c: f"reading {c.sc.reading.compensation}",
)


def test_a_row_passes_its_sides_and_texts_to_the_trace():
    c = _ctx("continuous")
    tr = ROW(c)
    assert tr["name"] == "test.row" and tr["reference"] == "(99)" and tr["at"] == "next"
    np.testing.assert_array_equal(tr["lhs"], [1.0, 2.0])
    assert (tr["rhs"], tr["tol"], tr["strict"]) == (3.0, 0.5, False)
    assert tr["kind"] == "proof"
    assert tr["statement"] == "x <= 3 (q reading: sqrt)"
    assert tr["note"] == "reading continuous"


def test_under_a_reading_it_is_not_derived_for_its_kind_is_stronger():
    assert ROW(_ctx("held"))["kind"] == "stronger"
    every = Inequality("t.any", "(1)", "theorem", "s", "now", lambda c: (0.0, 1.0, 0.0))
    assert every(_ctx("held"))["kind"] == "theorem"  # no ``applies``: every reading


def test_sides_none_means_no_trace():
    c = _ctx()
    row = Inequality("t.none", "(1)", "proof", "s", "now", lambda c: None)
    assert row(c) is None and c.calls == []


def test_the_registered_monitors_are_unique_and_in_definition_order():
    names = [spec.name for spec in registered()]
    assert len(names) == len(set(names))
    assert names[0] == "ocp.solved"
    assert (
        names.index("lemma3.eq34") < names.index("lemma3.eq34_zoh") < names.index("held.mismatch")
    )
    assert {"observer.iss_15", "observer.bound_32", "candidate.ocp_optimality"} <= set(names)
