"""Models: from files, from numpy vertices and continuous forms; named signals; errors."""
import numpy as np
import pytest

import netmpc
from conftest import BAD_MODELS, ROOT, TEXTBOOK


def test_from_vertices_equals_the_model_file():
    f = netmpc.load_model(TEXTBOOK / "kothare_antenna.toml")
    phi = [np.array([[1.0, 0.1], [0.0, 0.99]]), np.array([[1.0, 0.1], [0.0, 0.0]])]
    g = np.array([[0.0], [0.0787]])  # one G shared by both vertices
    p = netmpc.Model.from_vertices(phi=phi, g=g, u_max=[2.0], x_max=[1.0, 1.0],
                                   sampling_time=0.1,
                                   network=dict(mati=10, tau_c_max=1, tau_max=4),
                                   design=dict(horizon=20))
    assert (p.n, p.m) == (f.n, f.m) == (2, 1)
    assert len(p.vertices) == len(f.vertices) == 2
    for (a1, b1), (a2, b2) in zip(p.vertices, f.vertices):
        np.testing.assert_array_equal(a1, a2)
        np.testing.assert_array_equal(b1, b2)
    assert p.network == f.network
    assert p.input_set == {"u_max": [2.0]}


def test_continuous_form_is_discretised_by_zoh():
    # Double integrator x1' = x2, x2' = k u: ZOH gives Phi = [[1, T], [0, 1]],
    # G = k [T^2/2, T] exactly (closed form).
    T = 0.1
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    ks = [0.8, 1.2]
    m = netmpc.Model.from_vertices(a=[a, a], b=[np.array([[0.0], [k]]) for k in ks],
                                   u_radius=1.0, x_max=[2.0, 1.0], sampling_time=T,
                                   network=dict(mati=8, tau_c_max=1))
    for (phi, g), k in zip(m.vertices, ks):
        np.testing.assert_allclose(phi, [[1.0, T], [0.0, 1.0]], atol=1e-14)
        np.testing.assert_allclose(g, [[k * T * T / 2], [k * T]], rtol=1e-12)
    assert m.input_set == {"u_radius": 1.0}


def test_robot_example_names_its_states():
    m = netmpc.load_model(ROOT / "examples" / "robot" / "robot.toml")
    assert m.state_names == ["e_x", "e_y", "e_v", "e_theta", "e_omega"]
    assert [s["unit"] for s in m.signals["states"]] == ["m", "m", "m/s", "rad", "rad/s"]
    assert m.input_names == ["T_L", "T_R"]


def test_unnamed_model_gets_the_trace_column_names():
    m = netmpc.load_model(TEXTBOOK / "kothare_antenna.toml")
    assert m.state_names == ["x0", "x1"]
    assert m.input_names == ["u0"]


def _antenna(**kw):
    base = dict(phi=[np.eye(2), np.eye(2)], g=[[[0.0], [0.1]], [[0.0], [0.1]]],
                u_max=[1.0], x_max=[1.0, 1.0], sampling_time=0.1,
                network=dict(mati=10, tau_c_max=1))
    base.update(kw)
    return netmpc.Model.from_vertices(**base)


def test_named_signals_in_python_and_their_errors():
    m = _antenna(states=[("pos", "m"), ("vel", "m/s")], inputs=["force"])
    assert m.state_names == ["pos", "vel"]
    assert m.signals["inputs"] == [{"name": "force"}]
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(states=["pos", "pos"])
    assert e.value.field == "state[1].name" and "unique" in e.value.reason
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(states=["pos"])
    assert e.value.field == "state" and e.value.kind == "Dimension"
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(inputs=["t"])
    assert e.value.field == "input[0].name" and "trace.csv" in e.value.reason


def test_python_model_errors_name_the_field():
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(phi=[np.eye(2), np.eye(3)])
    err = e.value
    assert err.file == "<python>"
    assert err.field == "vertex[1].phi"
    assert err.kind == "Dimension"
    assert "must be 2x2" in err.reason
    assert str(err).startswith("<python>: field `vertex[1].phi` has wrong dimensions")
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(phi=[np.eye(2), np.array([[1.0, np.nan], [0.0, 1.0]])])
    assert (e.value.field, e.value.kind) == ("vertex[1].phi[0][1]", "NonFinite")
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(network=dict(mati=4, tau_c_max=3))
    assert (e.value.field, e.value.kind) == ("network.tau_c_max", "NetworkCondition")
    with pytest.raises(netmpc.ModelError) as e:
        _antenna(u_max=None)
    assert e.value.kind == "InputSetConflict"
    assert isinstance(e.value, netmpc.NetmpcError) and isinstance(e.value, ValueError)


@pytest.mark.parametrize("name", ["bad_dimension.toml", "bad_network_24.toml",
                                  "bad_unknown_field.toml", "bad_non_finite.toml",
                                  "bad_syntax.toml"])
def test_file_errors_carry_the_cli_message(cli, tmp_path, name):
    path = BAD_MODELS / name
    with pytest.raises(netmpc.ModelError) as e:
        netmpc.load_model(path)
    err = e.value
    assert err.file == str(path)
    p = cli("design", path, "-o", tmp_path / "d.json", check=False)
    assert p.returncode != 0
    # The CLI prints the same message: file, field and reason.
    assert str(err) in p.stderr, (str(err), p.stderr)
    if err.field is not None:
        assert f"`{err.field}`" in p.stderr
    assert err.reason in p.stderr
