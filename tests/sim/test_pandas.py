"""Results as pandas DataFrames: ``SimulationResult.to_pandas()`` and
``CampaignResults.to_pandas()``, checked column by column against the arrays / records they
come from; without pandas, the one-line install instruction."""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd  # the campaign extra, part of `test`
import pytest

from drmpc_verify.errors import MissingExtraError


@pytest.fixture(scope="module")
def run():
    from drmpc_verify.scenario import preset
    from drmpc_verify.sim import simulate

    return simulate(preset("paper-dob19"), duration=0.5)


def test_simulation_to_pandas_matches_the_arrays(run):
    df = run.to_pandas()
    K = run.steps
    assert len(df) == K + 1 == run.t.shape[0]
    np.testing.assert_array_equal(df.index.to_numpy(), run.t)
    np.testing.assert_array_equal(df["xi_f_theta"].to_numpy(), run.xi_f[:, 2])
    np.testing.assert_array_equal(df["p_rf_y"].to_numpy(), run.p_rf[:, 1])
    np.testing.assert_array_equal(df["e_dv"].to_numpy(), run.e_dv)
    # per-step fields: the K values, then nothing at the final instant
    np.testing.assert_array_equal(df["u_applied_w"].to_numpy()[:K], run.u_applied[:, 1])
    assert np.isnan(df["u_applied_w"].iloc[-1]) and np.isnan(df["V"].iloc[-1])
    assert list(df["method"].iloc[:K]) == [str(m) for m in run.method]
    assert pd.isna(df["method"].iloc[-1])
    assert "pred_xi" not in df and "pred_u" not in df
    assert df.attrs["metadata"]["schema"] == run.metadata["schema"]
    # every array field with one or two axes is there, once per component
    n_cols = sum(
        1 if np.ndim(getattr(run, f)) == 1 else np.shape(getattr(run, f))[1]
        for f in run.ARRAY_FIELDS
        if f not in ("t", "pred_xi", "pred_u")
    )
    assert df.shape[1] == n_cols


def test_to_pandas_without_pandas_names_the_extra(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(MissingExtraError, match=r'pip install "drmpc_verify\[campaign\]"'):
        run.to_pandas()


@pytest.mark.slow
def test_campaign_results_to_pandas(tmp_path):
    from drmpc_verify.campaign import load_campaign_file, run_campaign
    from tests.campaign.test_campaign import _stand_in_campaign

    c = load_campaign_file(_stand_in_campaign(tmp_path, draws=1))
    res = run_campaign(c, tmp_path / "out", executor="local", workers=1, progress=False).results
    df = res.to_pandas()
    assert len(df) == len(res.records)
    rows = res.rows()
    assert list(df.columns) == list(rows[0])
    assert list(df["task_id"]) == [r["task_id"] for r in rows]
