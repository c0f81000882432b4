"""Certificate contract: schema fields, determinism (byte-identical JSON), Markdown content."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from drmpc_verify import Reading, preset
from drmpc_verify.certify.certificate import SCHEMA_VERSION, certify

REQUIRED_QUANTITIES = {
    "k1_interval",
    "k2_interval",
    "lambda_r",
    "r",
    "observer_gain",
    "observer_eigenvalues",
    "disturbance_sup",
    "disturbance_rate_sup",
}
REQUIRED_IDS = {
    "lemma1.pq1",
    "lemma1.k1",
    "lemma1.k2",
    "lemma1.vr",
    "lemma1.eq12",
    "observer.hurwitz",
    "assumption1",
    "eps_lt_r",
    "lemma3.1",
    "lemma3.2",
    "lemma4",
    "consistency.eq6",
    "consistency.eq15",
    "consistency.eq20",
}


@pytest.mark.parametrize("name", ["paper-dob14", "paper-dob19"])
def test_schema_fields(name):
    d = certify(preset(name)).to_dict()
    assert d["schema_version"] == SCHEMA_VERSION
    for key in (
        "scenario",
        "reading",
        "quantities",
        "conditions",
        "feasible_varrho",
        "witness_varrho",
        "conflicts",
        "verdict",
        "input_hash",
        "tool",
    ):
        assert key in d
    assert REQUIRED_QUANTITIES <= set(d["quantities"])
    ids = {c["id"] for c in d["conditions"]}
    assert REQUIRED_IDS <= ids
    if name == "paper-dob19":
        assert {"observer.detectable", "theorem1.2", "assumption2"} <= ids
        assert "transient_peak" in d["quantities"]
    else:
        assert {"theorem1.1", "observer.dob14_error_bound"} <= ids
    for c in d["conditions"]:
        assert c["verdict"] in ("holds", "fails", "inconclusive")
        assert set(c) >= {"id", "reference", "statement", "lhs", "rhs", "margin", "verdict"}
    counted = [c for c in d["conditions"] if c["method"] == "rigorous" or c["verdict"] == "fails"]
    worst = (
        "fails"
        if any(c["verdict"] == "fails" for c in counted)
        else "inconclusive"
        if any(c["verdict"] == "inconclusive" for c in counted)
        else "holds"
    )
    for c in d["conditions"]:
        assert c["method"] in ("rigorous", "float")
        if c["method"] == "float":  # no fake enclosure, never holds
            assert c["verdict"] != "holds"
            assert (c["margin_lower"], c["margin_upper"]) == ("-inf", "inf")
            assert c["float_tol"] > 0
    assert d["verdict"] == worst
    json.dumps(d, allow_nan=False)  # strict JSON


def test_deterministic_across_processes():
    code = (
        "import sys; from drmpc_verify import preset; from drmpc_verify.certify.certificate import "
        "certify; sys.stdout.write(certify(preset('paper-dob19')).to_json())"
    )
    outs = {
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout
        for _ in range(2)
    }
    assert len(outs) == 1
    assert certify(preset("paper-dob19")).to_json() in outs


def test_reading_is_recorded_and_changes_the_result():
    sc = preset("paper-dob14")
    a = certify(sc, reading=Reading(tightening="shift", lambda_r="literal")).to_dict()
    b = certify(sc, reading=Reading(tightening="symmetric", lambda_r="tightened")).to_dict()
    assert a["reading"] == {"tightening": "shift", "lambda_r": "literal", "compensation": "held"}
    assert b["reading"] == {
        "tightening": "symmetric",
        "lambda_r": "tightened",
        "compensation": "held",
    }
    c = certify(sc, reading=Reading(compensation="continuous")).to_dict()
    assert c["reading"]["compensation"] == "continuous"
    assert c["scenario"]["reading"]["compensation"] == "held"  # the scenario as given
    assert c["input_hash"] != a["input_hash"]
    assert a["input_hash"] != b["input_hash"]
    assert a["quantities"]["r"]["value"] != b["quantities"]["r"]["value"]


def test_markdown_has_every_condition():
    c = certify(preset("paper-dob19"))
    md = c.to_markdown()
    for cond in c.conditions:
        assert f"`{cond.id}`" in md
    assert "## Conditions" in md and "## Quantities" in md
