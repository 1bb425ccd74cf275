"""Interop: python-control StateSpace vertices and plain numpy (A, B) lists."""
import numpy as np
import pytest

import netmpc

PHI = [np.array([[1.0, 0.1], [0.0, 0.99]]), np.array([[1.0, 0.1], [0.0, 0.0]])]
G = np.array([[0.0], [0.0787]])
KW = dict(u_max=[2.0], x_max=[1.0, 1.0], network=dict(mati=10, tau_c_max=1, tau_max=4))


def test_numpy_ab_pairs():
    m = netmpc.Model.from_ab([(p, G) for p in PHI], sampling_time=0.1, **KW)
    for (phi, g), p in zip(m.vertices, PHI):
        np.testing.assert_array_equal(phi, p)
        np.testing.assert_array_equal(g, G)


def test_python_control_statespace():
    control = pytest.importorskip("control", reason="python-control is optional")
    systems = [control.ss(p, G, np.eye(2), np.zeros((2, 1)), 0.1) for p in PHI]
    m = netmpc.Model.from_statespace(systems, **KW)
    assert m.sampling_time == 0.1
    for (phi, g), p in zip(m.vertices, PHI):
        np.testing.assert_array_equal(phi, p)
        np.testing.assert_array_equal(g, G)
    # Continuous systems are discretised by ZOH; python-control's c2d is an independent
    # implementation of the same map.
    a = np.array([[0.0, 1.0], [-2.0, -0.5]])
    b = np.array([[0.0], [1.0]])
    cont = [control.ss(a, k * b, np.eye(2), np.zeros((2, 1))) for k in (0.8, 1.2)]
    mc = netmpc.Model.from_statespace(cont, sampling_time=0.05, u_max=[1.0],
                                      x_max=[1.0, 1.0], network=dict(mati=8, tau_c_max=1))
    for (phi, g), s in zip(mc.vertices, cont):
        d = control.c2d(s, 0.05, method="zoh")
        np.testing.assert_allclose(phi, d.A, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(g, d.B, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="mix sampling times"):
        netmpc.Model.from_statespace([systems[0], cont[0]], **KW)
