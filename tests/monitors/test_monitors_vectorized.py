"""The monitors, vectorised over the steps, against the step-by-step implementation.

``tests/data/monitor_runs/`` holds closed-loop runs and the monitor reports that the
step-by-step implementation (commit 5cbb87a) wrote for them
(``tests/data/make_monitor_reference.py``).  The current implementation must give the
same traces in the same order, the same verdicts, failure times and counts, and the same
sides, tolerances and margins to round-off.
"""

from __future__ import annotations

import gzip
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from drmpc_verify.monitors import core as M
from drmpc_verify.monitors.records import MonitorReport

pytest.importorskip("casadi")

DATA = Path(__file__).resolve().parents[1] / "data" / "monitor_runs"
# round-off of the batched evaluation against the per-step one (same operations; sums and
# the transient bound's eigen form differ in the last bits), in units of each array's scale
RTOL_ROUNDOFF = 1e-11

_spec = importlib.util.spec_from_file_location("_mkref", DATA.parent / "make_monitor_reference.py")
_mk = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_mk)


_COSTS = ("V", "V_exact", "quad_err", "dV", "J_candidate", "J_candidate_zoh_ocp", "zoh_gap")
_COSTS += ("rhs49", "rhs49_zoh")


#: the proof's steps with int |e_dv| (continuous compensation): kind "stronger" under held
_CONTINUOUS_STEPS = {
    "lemma3.eq34",
    "lemma3.eq35",
    "lemma3.eq35_printed",
    "value.eq45",
    "value.eq47",
    "value.eq49",
}


def _stored(name: str) -> MonitorReport:
    d = json.loads(gzip.decompress((DATA / f"{name}.monitors.json.gz").read_bytes()))
    return MonitorReport.from_dict(d)


def _close(got: np.ndarray, ref: np.ndarray, what: str, floor: float = 0.0) -> None:
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    assert got.shape == ref.shape, what
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref), err_msg=what)
    fin = np.isfinite(ref)
    np.testing.assert_array_equal(got[~fin & ~np.isnan(ref)], ref[~fin & ~np.isnan(ref)])
    if fin.any():
        scale = max(float(np.max(np.abs(ref[fin]))), floor)
        np.testing.assert_allclose(
            got[fin], ref[fin], rtol=0, atol=RTOL_ROUNDOFF * max(scale, 1e-300), err_msg=what
        )


@pytest.mark.parametrize("name", sorted(_mk.REPORTS))
def test_vectorised_monitors_match_the_stepwise_reports(name):
    from drmpc_verify.sim import load_result

    run_name = _mk.REPORTS[name][0]
    res = load_result(DATA / f"{run_name}.npz")
    sc = _mk.scenario_of(run_name)
    ref = _stored(name)
    got = M.monitor(res, scenario=sc, **_mk.monitor_kwargs(name, res))
    # differences of costs (Delta V, the quadrature error in tolerances) carry the round-off
    # of the costs themselves: their scale is the value function's
    v_scale = float(np.nanmax(np.abs(np.r_[ref.series["V"], ref.series["J_candidate"], 0.0])))
    # since the reference was written: the repaired monitors of the held compensation (kind
    # "repaired", issue 10) are added, and the steps of the paper's proof written for a
    # continuously applied dhat_v are kind "stronger" under the held compensation
    assert [n for n in got.names if n in ref.names] == ref.names
    extra = [n for n in got.names if n not in ref.names]
    assert all(got[n].kind == "repaired" for n in extra), extra
    assert [n for n in got.failed() if n in ref.names] == ref.failed()
    held = sc.reading.compensation == "held"
    for n in ref.names:
        g, r = got[n], ref[n]
        assert (g.verdict, g.n_evaluated, int(g.failed.sum())) == (
            r.verdict,
            r.n_evaluated,
            int(r.failed.sum()),
        ), n
        assert g.first_failure_time == r.first_failure_time, n
        kind = "stronger" if held and n in _CONTINUOUS_STEPS else r.kind
        assert (g.statement, g.reference, g.kind, g.strict, g.note) == (
            r.statement,
            r.reference,
            kind,
            r.strict,
            r.note,
        ), n
        np.testing.assert_array_equal(g.t, r.t, err_msg=n)
        floor = v_scale if n.startswith(("value.", "stronger.strict", "candidate.ocp_opt")) else 0
        for field in ("lhs", "rhs", "tol"):
            _close(getattr(g, field), getattr(r, field), f"{n}.{field}", floor)
        # margins: compared on the scale of the two sides they are the difference of
        scale = max(float(np.nanmax(np.abs(np.r_[r.lhs, r.rhs, 0.0]))), floor, 1e-300)
        fin = np.isfinite(r.margin)
        np.testing.assert_allclose(
            g.margin[fin], r.margin[fin], rtol=0, atol=RTOL_ROUNDOFF * scale, err_msg=n
        )
        if not math.isnan(r.worst_margin):
            assert g.worst_margin == pytest.approx(r.worst_margin, abs=RTOL_ROUNDOFF * scale)
    for k in ref.series:
        _close(got.series[k], ref.series[k], f"series {k}", v_scale if k in _COSTS else 0.0)
    # the digest hashes the scenario's full table, which has gained keys since the reports were
    # written (e.g. reading.compensation): everything else must be equal
    strip = {"scenario_digest"}
    assert {k: v for k, v in got.settings.items() if k not in strip} == {
        k: v for k, v in ref.settings.items() if k not in strip
    }


def test_run_stopped_at_t0_is_a_report_not_a_crash():
    """A run that stops at t0 (Problem 1 infeasible, no step done) gets a report whose only
    evaluated monitor, ``ocp.solved``, fails at t0 (the step-by-step version crashed)."""
    from drmpc_verify.sim import simulate

    sc = _mk.scenario_of("dob14").replace({"horizon.T": 0.5})
    res = simulate(sc, varrho=0.0083, duration=1.0)
    assert res.steps == 0
    rep = M.monitor(res, scenario=sc)
    assert rep.failed() == ["ocp.solved"]
    assert rep["ocp.solved"].first_failure_time == 0.0
    assert all(rep[n].verdict == "inconclusive" for n in rep.names if n != "ocp.solved")
    json.loads(rep.to_json())
