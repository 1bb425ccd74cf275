"""Designs: made in Python, verified, saved and re-checked by the CLI; loaded; refused."""
import json
import pickle

import numpy as np
import pytest

import netmpc
from conftest import FIXTURE_DESIGN


def test_design_in_python_then_cli_verify(antenna_design, cli, tmp_path):
    d, events = antenna_design
    # Progress reached the callback: stages and the sequence steps of both families.
    kinds = {e["kind"] for e in events}
    assert {"stage", "step"} <= kinds
    steps = [e for e in events if e["kind"] == "step"]
    assert {e["family"] for e in steps} == {"dd", "iod"}
    assert d.tau_max == 4 and (d.mati, d.tau_c_max) == (10, 1)
    rep = d.verify()
    assert rep["verified"], rep
    assert rep["violated"] == 0 and rep["certified"] > 0
    path = tmp_path / "antenna.json"
    d.save(path)
    p = cli("verify", path)
    assert "VERIFIED" in p.stdout
    # The CLI's JSON report agrees with the Python one on the counts.
    j = json.loads(cli("verify", path, "--json").stdout)
    assert j["verified"] and j["certified"] == rep["certified"]
    assert j["content_hash"] == rep["content_hash"]


def test_sets_and_gains_are_numpy(antenna_design):
    d, _ = antenna_design
    for fam in ("dd", "iod"):
        sets, gains = d.sets(fam), d.gains(fam)
        assert len(sets) == len(gains) == d.family(fam)["sets"] == 21
        for p, k in zip(sets, gains):
            assert p.shape == (2, 2) and k.shape == (1, 2)
            np.testing.assert_allclose(p, p.T, atol=1e-12 * abs(p).max())
            assert np.linalg.eigvalsh(p).min() > 0
        # Nested: T_{i-1} inside T_i, so P_{i-1} - P_i is positive semidefinite.
        for a, b in zip(sets, sets[1:]):
            assert np.linalg.eigvalsh(a - b).min() >= -1e-9 * abs(a).max()


def test_load_design_round_trip(antenna_design, tmp_path):
    d, _ = antenna_design
    path = tmp_path / "d.json"
    d.save(path)
    e = netmpc.load_design(path)
    assert e.load_record["verified"] and e.load_record["hash_check"] == "ok"
    assert e.content_hash == d.content_hash
    for fam in ("dd", "iod"):
        for a, b in zip(d.sets(fam), e.sets(fam)):
            np.testing.assert_array_equal(a, b)
    f = pickle.loads(pickle.dumps(e))
    assert f.content_hash == e.content_hash


def test_altered_design_is_refused(tmp_path):
    v = json.loads(FIXTURE_DESIGN.read_text())
    v["dd"]["sets"][3][0][0] *= 1.5
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(v))
    with pytest.raises(netmpc.DesignFileError) as e:
        netmpc.load_design(path)
    assert e.value.file == str(path)
    assert "content_hash" in str(e.value)
    assert netmpc.load_design(path, unverified=True).load_record["verified"] is False


def test_infeasible_design_raises_design_error():
    # An unstable plant whose input cannot act: no terminal law exists.
    m = netmpc.Model.from_vertices(phi=[np.array([[1.5, 0.0], [0.0, 1.2]])],
                                   g=[np.array([[0.0], [0.0]])], u_max=[1.0],
                                   x_max=[1.0, 1.0], sampling_time=0.1,
                                   network=dict(mati=4, tau_c_max=1),
                                   design=dict(horizon=2))
    with pytest.raises(netmpc.DesignError) as e:
        netmpc.design(m)
    assert e.value.file == "<python>" and e.value.reason
