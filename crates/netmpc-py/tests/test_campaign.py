"""Campaigns: identical to `netmpc campaign` for the same seeds, locally and on Dask."""
import io
import json

import pandas as pd
import pytest

import netmpc
from conftest import FIXTURE_DESIGN, TEXTBOOK, TIMING_AGGREGATE, TIMING_RUN_COLUMNS

SCEN = TEXTBOOK / "within-bounds.toml"
RUNS, SEED = 24, 11


def _cli_campaign(cli, out, *extra):
    cli("campaign", FIXTURE_DESIGN, "--scenario", SCEN, "--runs", RUNS, "--seed", SEED,
        "--out", out, *extra)
    return (pd.read_csv(out / "runs.csv"), json.loads((out / "campaign.json").read_text()))


def _deterministic(df):
    return df.drop(columns=TIMING_RUN_COLUMNS).reset_index(drop=True)


def _agg(a):
    return {k: v for k, v in a.items() if k not in TIMING_AGGREGATE}


def _check_equal(res, runs, agg):
    runs = runs.copy()
    runs["failed"] = runs["failed"].astype(bool)
    pd.testing.assert_frame_equal(_deterministic(res.runs), _deterministic(runs))
    cli_agg = {k: agg[k] for k in _agg(res.aggregate)}
    assert _agg(res.aggregate) == cli_agg
    # The text of runs.csv is the CLI's, column for column, timings aside.
    ours = pd.read_csv(io.StringIO(res.runs_csv))
    assert list(ours.columns) == list(runs.columns)


@pytest.fixture(scope="module")
def cli_result(cli, tmp_path_factory):
    return _cli_campaign(cli, tmp_path_factory.mktemp("cli"))


def test_local_campaign_equals_cli(fixture_design, cli_result):
    ticks = []
    res = netmpc.campaign(fixture_design, SCEN, runs=RUNS, seed=SEED,
                          progress=lambda k, n: ticks.append((k, n)))
    _check_equal(res, *cli_result)
    assert len(ticks) == RUNS and ticks[-1][1] == RUNS
    assert sorted(k for k, _ in ticks) == list(range(1, RUNS + 1))
    assert list(res.runs["run"]) == list(range(RUNS))


def test_dask_campaign_equals_cli(fixture_design, cli_result):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=3, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        res = netmpc.campaign(fixture_design, SCEN, runs=RUNS, seed=SEED, client=client)
    assert res.manifest["merged_from"] == 3
    _check_equal(res, *cli_result)


def test_cli_shards_merge_to_the_same_result(fixture_design, cli, tmp_path, cli_result):
    dirs = []
    for i in range(2):
        d = tmp_path / f"s{i}"
        cli("campaign", FIXTURE_DESIGN, "--scenario", SCEN, "--runs", RUNS, "--seed", SEED,
            "--out", d, "--shard", f"{i}/2")
        dirs.append(d)
    cli("campaign", "--merge", *dirs, "--out", tmp_path / "merged")
    merged = pd.read_csv(tmp_path / "merged" / "runs.csv")
    res = netmpc.campaign(fixture_design, SCEN, runs=RUNS, seed=SEED, threads=1)
    _check_equal(res, merged, json.loads((tmp_path / "merged" / "campaign.json").read_text()))
