"""The first cell of every report (report.notebook_support.start_notebook): the figure style, the
scenarios, and the note plus ``layer-missing`` summary when a layer the report needs is absent."""

from __future__ import annotations

import importlib
import warnings

import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("IPython")

import matplotlib  # noqa: E402

from drmpc_verify.report import notebook_support as ns  # noqa: E402
from drmpc_verify.report.build import NOTEBOOKS, SUMMARY_MIME  # noqa: E402
from drmpc_verify.scenario import preset_names  # noqa: E402

pytestmark = pytest.mark.notebooks


@pytest.fixture
def shown(monkeypatch):
    """What the notebook would display, in order (``IPython.display.display`` replaced)."""
    import IPython.display

    out = []
    monkeypatch.setattr(IPython.display, "display", lambda obj, **kw: out.append(obj))
    return out


def test_every_report_has_a_requirement_and_its_layers_exist():
    assert set(ns.REQUIREMENTS) == set(NOTEBOOKS)
    for name, req in ns.REQUIREMENTS.items():
        for need in req.needs:  # resolved here directly, not through layer_status
            mod, _, attr = need.partition(":")
            assert hasattr(importlib.import_module(mod), attr), (name, need)
        assert bool(req.needs) == bool(req.layer and req.short and req.consequence), name


def test_present_layers_show_nothing_and_the_style_is_set(shown):
    with matplotlib.rc_context({"figure.dpi": 37, "axes.grid": False}):
        start = ns.start_notebook("reproduction")
        assert matplotlib.rcParams["figure.dpi"] == 100
        assert matplotlib.rcParams["axes.grid"] is True
    assert start.layer_ok and start.missing == []
    assert list(start.scenarios) == preset_names()
    assert shown == []


def test_a_missing_layer_shows_the_note_and_a_layer_missing_summary(shown, monkeypatch):
    req = ns.Requirement(
        needs=("drmpc_verify.no_such_layer:run",),
        layer="test layer",
        short="test-layer",
        consequence="nothing to show.",
    )
    monkeypatch.setitem(ns.REQUIREMENTS, "probe", req)
    with matplotlib.rc_context():
        scenarios, ok, missing = ns.start_notebook("probe", {})
    assert not ok and len(missing) == 1 and "ModuleNotFoundError" in missing[0]
    assert list(scenarios) == preset_names()
    note, summary, line = shown
    assert note.data == (
        f"**The test layer ({missing[0]}) is not in this build of the toolkit**: nothing to show."
    )
    payload = summary[SUMMARY_MIME]
    assert payload["status"] == "layer-missing"
    assert payload["line"] == f"not built: test-layer missing ({missing[0]})"
    assert payload["missing"] == missing
    assert line.data.startswith("**Summary:** not built: test-layer missing")


@pytest.mark.parametrize(
    ("name", "quiet"), [("audit", True), ("certificate", True), ("design", False)]
)
def test_runtime_warnings_are_silenced_only_where_the_report_asks(name, quiet, shown):
    with warnings.catch_warnings(record=True) as rec, matplotlib.rc_context():
        warnings.simplefilter("always")
        ns.start_notebook(name)
        warnings.warn("overflow in a grid", RuntimeWarning, stacklevel=1)
    assert len(rec) == (0 if quiet else 1)
