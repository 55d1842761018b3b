"""The module's constants and dynamics against the model files and the
paper's formulas."""

import math

import numpy as np
import pytest

import fj
from conftest import model_file


def test_models_lists_every_model_file(repo):
    files = sorted(p.stem for p in (repo / "models").glob("*.toml"))
    assert sorted(fj.models()) == files
    for name in fj.models():
        assert fj.Controller(name).name == name


def test_two_link_constants_are_the_papers():
    c = fj.Controller("two_link")
    assert c.n == 2
    np.testing.assert_array_equal(c.stiffness, [10.0, 5.0])
    np.testing.assert_array_equal(c.actuator_inertia, [0.5, 0.2])
    np.testing.assert_array_equal(c.actuator_damping, [4.0, 0.5])
    g = c.gains
    assert list(g) == ["lambda1", "kd", "l1", "k1", "k2", "l2"]
    for name, v in {"lambda1": 9, "kd": 15, "l1": 120, "k1": 360, "k2": 180, "l2": 120}.items():
        assert isinstance(g[name], np.ndarray)
        np.testing.assert_array_equal(g[name], [v, v])
    lower, upper = c.position_limits
    np.testing.assert_array_equal(lower, [-math.pi] * 2)
    np.testing.assert_array_equal(upper, [math.pi] * 2)
    assert c.model_torque_limits is None and c.torque_limits is None
    s = c.scenario
    assert s["duration"] == 10.0
    np.testing.assert_array_equal(s["q1"], [0.5, 0.5])
    np.testing.assert_array_equal(s["dq1"], [1.0, 1.0])
    assert s["reference"][0] == {
        "kind": "sinusoid", "amplitude": 1.0, "omega": 1.0, "phase": 0.0, "offset": 0.0,
    }
    # 1 / max(l1, l2 + B/J) = 1 / (120 + 8)
    assert c.max_dt == 1.0 / 128.0


def test_panda_constants_are_its_model_files():
    spec = model_file("panda")
    c = fj.Controller("panda")
    assert c.n == 7
    np.testing.assert_array_equal(c.stiffness, spec["dynamics"]["stiffness"])
    np.testing.assert_array_equal(c.actuator_inertia, spec["dynamics"]["actuator_inertia"])
    np.testing.assert_array_equal(c.actuator_damping, spec["dynamics"]["actuator_damping"])
    np.testing.assert_array_equal(c.model_torque_limits, spec["limits"]["torque"])
    np.testing.assert_array_equal(c.torque_limits, spec["limits"]["torque"])
    lower, upper = c.position_limits
    np.testing.assert_array_equal(lower, spec["limits"]["lower"])
    np.testing.assert_array_equal(upper, spec["limits"]["upper"])
    np.testing.assert_array_equal(c.scenario["q1"], spec["scenario"]["q1"])


def test_two_link_dynamics_are_the_papers_formulas():
    a1, a2, a3, a4, a5 = 3.31, 0.116, 0.16, 2.274, 45.366
    c = fj.Controller("two_link")
    rng = np.random.default_rng(7)
    for _ in range(16):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        D = [[a1 + 2 * a3 * c2, a2 + a3 * c2], [a2 + a3 * c2, a2]]
        g = [a4 * math.cos(q[0] + q[1]) + a5 * math.cos(q[0]), a4 * math.cos(q[0] + q[1])]
        C = [[-a3 * dq[1] * s2, -a3 * (dq[0] + dq[1]) * s2], [a3 * dq[0] * s2, 0.0]]
        np.testing.assert_allclose(c.inertia(q), D, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(c.gravity(q), g, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(c.coriolis(q, dq), C, rtol=1e-14, atol=1e-14)


def test_panda_inertia_is_symmetric_positive_definite():
    c = fj.Controller("panda")
    lower, upper = c.position_limits
    rng = np.random.default_rng(3)
    for _ in range(8):
        D = c.inertia(rng.uniform(lower, upper))
        assert D.shape == (7, 7)
        np.testing.assert_allclose(D, D.T, rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(D).min() > 0
