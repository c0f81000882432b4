"""`drmpc-verify simulate --monitor`: the summary says which monitors failed; the report travels
next to the saved run."""

from __future__ import annotations

import json

import pytest

from drmpc_verify.cli.main import main
from drmpc_verify.monitors.core import load_report, report_path_for


@pytest.mark.slow
def test_simulate_monitor_flag(tmp_path, capsys):
    out = tmp_path / "run.npz"
    rc = main(
        [
            "simulate",
            "--preset",
            "paper-dob14",
            "--duration",
            "1",
            "--monitor",
            "-q",
            "--format",
            "json",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    mon = d["monitors"]
    # under the printed (shift) tightening the applied input leaves U at t0 (Remark 2)
    assert "remark2.applied_in_U" in mon["failed"]
    assert mon["first_failure"]["remark2.applied_in_U"] == 0.0
    rep = load_report(report_path_for(out))
    assert sorted(rep.failed()) == sorted(mon["failed"])
