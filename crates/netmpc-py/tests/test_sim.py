"""simulate and compare: the CLI's results for the same seed, DataFrames with names."""
import json

import numpy as np
import pandas as pd
import pytest

import netmpc
from conftest import FIXTURE_DESIGN, TEXTBOOK, TIMING_SUMMARY

SCEN = TEXTBOOK / "within-bounds.toml"


# What ran (command, file hashes, machine, time written) is the CLI's record of itself;
# the results are compared without it.
PROVENANCE = {"provenance", "schema", "schema_version"}


def _strip(s):
    return {k: v for k, v in s.items() if k not in TIMING_SUMMARY | PROVENANCE}


def test_simulate_matches_the_cli(fixture_design, cli, tmp_path):
    r = netmpc.simulate(fixture_design, SCEN, seed=7)
    cli("simulate", FIXTURE_DESIGN, "--scenario", SCEN, "--seed", 7, "--out", tmp_path,
        "--no-plots")
    s = json.loads((tmp_path / "summary.json").read_text())
    assert _strip(r.summary) == _strip(s)
    t = pd.read_csv(tmp_path / "trace.csv")
    assert list(r.trace.columns) == list(t.columns)  # the fixture names no states
    pd.testing.assert_frame_equal(r.trace.drop(columns=["solve_ns"]),
                                  t.drop(columns=["solve_ns"]))
    assert r.summary["seed"] == 7 and len(r.trace) == r.summary["steps"]


def test_scenario_dict_equals_file(fixture_design):
    import tomllib
    d = tomllib.loads(SCEN.read_text())
    a = netmpc.simulate(fixture_design, SCEN, seed=3)
    b = netmpc.simulate(fixture_design, d, seed=3)
    assert _strip(a.summary) == _strip(b.summary)


def test_scenario_errors_name_the_field(fixture_design):
    import tomllib
    d = tomllib.loads(SCEN.read_text())
    d["duration"] = -1.0
    with pytest.raises(netmpc.ScenarioError) as e:
        netmpc.simulate(fixture_design, d)
    assert e.value.field == "duration" and e.value.file == "<scenario dict>"
    d = tomllib.loads(SCEN.read_text())
    d["plant"]["alfa"] = "worst"
    with pytest.raises(netmpc.ScenarioError) as e:
        netmpc.simulate(fixture_design, d)
    assert e.value.field == "plant.alfa" and e.value.kind == "Unknown"


def test_named_states_label_the_trace(antenna_design, tmp_path):
    d, _ = antenna_design
    m = netmpc.Model.from_vertices(
        phi=[np.array([[1.0, 0.1], [0.0, 0.99]]), np.array([[1.0, 0.1], [0.0, 0.0]])],
        g=np.array([[0.0], [0.0787]]), u_max=[2.0], x_max=[1.0, 1.0], sampling_time=0.1,
        network=dict(mati=10, tau_c_max=1, tau_max=4), design=dict(horizon=3),
        states=[("angle", "rad"), ("rate", "rad/s")], inputs=[("voltage", "V")])
    named = netmpc.design(m)
    assert named.state_names == ["angle", "rate"]
    path = tmp_path / "named.json"
    named.save(path)
    assert netmpc.load_design(path).units == {"angle": "rad", "rate": "rad/s",
                                              "voltage": "V"}
    scen = {"name": "short", "duration": 2.0, "seed": 1,
            "plant": {"kind": "polytopic", "alpha": "random_vertex",
                      "initial_state": [0.05, 0.0]}}
    r = netmpc.simulate(named, scen)
    assert {"t", "angle", "rate", "voltage"} <= set(r.trace.columns)
    assert "x0" not in r.trace.columns and r.trace.attrs["units"]["angle"] == "rad"


def test_compare_matches_the_cli(fixture_design, cli, tmp_path):
    r = netmpc.compare(fixture_design, SCEN, runs=2, seed=5)
    cli("compare", FIXTURE_DESIGN, "--scenario", SCEN, "--runs", 2, "--seed", 5, "--out",
        tmp_path, "--no-plots")
    c = json.loads((tmp_path / "comparison.json").read_text())
    for scheme in ("ncs_mpc", "ncs_mpc_predictive", "mpc_ndc"):
        for k in ("iae", "ise", "input_violations", "escapes", "bits_per_step"):
            assert r.comparison[scheme][k] == c[scheme][k], (scheme, k)
    assert len(r.runs) == 6 and set(r.runs["scheme"]) == {"ncs_mpc", "ncs_mpc_predictive",
                                                          "mpc_ndc"}
    cr = pd.read_csv(tmp_path / "compare_runs.csv")
    assert sorted(cr["seed"].unique()) == sorted(r.runs["seed"].unique())
    assert set(r.traces) == {"ncs_mpc", "ncs_mpc_predictive", "mpc_ndc"}
    assert {"t", "x0", "x1", "u0"} <= set(r.traces["mpc_ndc"].columns)


def test_window_countdown_on_the_robot_fixture():
    """compensation="window": the certified countdown on the robot's LK window sequence,
    every certified claim checked on the true window (docs/online.md)."""
    from conftest import ROOT as REPO
    d = netmpc.load_design(REPO / "crates/netmpc-sim/tests/fixtures/robot_lk.json")
    r = netmpc.simulate(d, REPO / "examples/robot/window.toml", compensation="window")
    s = r.summary
    assert s["scheme"] == "ncs-mpc-window" and s["compensation"] == "window"
    assert s["escapes"] == 0 and s["input_violations"] == 0
    assert s["window_claim_checks"] >= s["steps"] - 10
    with pytest.raises(ValueError, match="window"):
        netmpc.simulate(d, REPO / "examples/robot/window.toml", compensation="sideways")
