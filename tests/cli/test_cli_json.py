"""One JSON rule (issue 12): every JSON the CLI prints is strict JSON (no bare NaN or
Infinity), with non-finite numbers as the strings "inf", "-inf", "nan" (drmpc_verify.jsonio);
``simulate --format json`` included when the run stops at t0 (issue 11)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drmpc_verify.cli.main import main
from drmpc_verify.jsonio import decode_float, dumps, jsonable
from drmpc_verify.scenario import preset


def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_simulate_json_is_valid_when_the_run_stops_at_t0(tmp_path, capsys):
    far = preset("paper-dob14").replace({"follower.pose0": [3.0, -3.0, -math.pi / 2]})
    f = tmp_path / "far.toml"
    f.write_text(far.to_toml())
    out = tmp_path / "run.npz"
    argv = ["simulate", "--scenario", str(f), "--controller", "nominal", "--duration", "1"]
    rc = main([*argv, "--format", "json", "-q", "-o", str(out)])
    assert rc == 1  # stopped early: still a summary and the files
    d = _strict(capsys.readouterr().out)
    assert d["steps"] == 0 and d["termination"].startswith("stopped at t = 0")
    assert d["solve_time_ms"]["median"] == "nan"  # no solve succeeded: undefined, said so
    assert out.exists()
    assert main([*argv, "-q"]) == 1  # the text summary too
    assert "nan" in capsys.readouterr().out


def test_the_encoder_rule():
    x = {
        "a": math.inf,
        "b": -math.inf,
        "c": math.nan,
        "d": np.float64(1.5),
        "e": np.array([1, 2]),
        "f": (1, 2.0),
        "g": 1 + 2j,
        "h": np.bool_(True),
        1: None,
    }
    j = jsonable(x)
    assert j == {
        "a": "inf",
        "b": "-inf",
        "c": "nan",
        "d": 1.5,
        "e": [1, 2],
        "f": [1, 2.0],
        "g": [1.0, 2.0],
        "h": True,
        "1": None,
    }
    assert _strict(dumps(x)) == j
    assert decode_float("inf") == math.inf and decode_float("-inf") == -math.inf
    assert math.isnan(decode_float("nan")) and decode_float("x") == "x"


@pytest.mark.parametrize("name", ["paper-dob14", "paper-dob19"])
def test_certificate_json_is_strict(name, capsys):
    assert main(["certify", "--preset", name, "--format", "json"]) == 0
    _strict(capsys.readouterr().out)
