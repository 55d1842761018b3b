"""Every bad input raises ValueError with a message that says what is
wrong; none is a panic (pyo3's PanicException derives from BaseException,
so pytest.raises(ValueError) would not catch one), and a refused call
leaves the controller as it was."""

import math

import numpy as np
import pytest

import fj

NAN, INF = math.nan, math.inf


@pytest.fixture
def ctrl():
    c = fj.Controller("two_link")
    c.reset([0.5, 0.5], [0.5, 0.5])
    return c


def test_unknown_model_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown model .nope..*two_link"):
        fj.Controller("nope")
    with pytest.raises(ValueError, match="unknown model"):
        fj.simulate("nope")


@pytest.mark.parametrize(
    "gains, message",
    [
        ({"kdd": 1.0}, "unknown gain .kdd."),
        ({"kd": -1.0}, r"gain kd\[0\] = -1.*> 0"),
        ({"kd": 0.0}, "> 0"),
        ({"kd": [1.0, 2.0, 3.0]}, "3 values; the model has 2 joints"),
        ({"kd": NAN}, "not finite"),
        ({"kd": "ten"}, "expected numbers"),
        ({"kd": [[1.0, 2.0]]}, "shape"),
        ({1: 2.0}, "gain name"),
        (5.0, "expected a dict"),
    ],
)
def test_bad_gains(gains, message):
    with pytest.raises(ValueError, match=message):
        fj.Controller("two_link", gains=gains)
    c = fj.Controller("two_link")
    with pytest.raises(ValueError, match=message):
        c.gains = gains
    np.testing.assert_array_equal(c.gains["kd"], [15.0, 15.0])
    with pytest.raises(ValueError, match=message):
        fj.simulate("two_link", duration=0.1, gains=gains)


@pytest.mark.parametrize(
    "q1, x1, message",
    [
        ([NAN, 0.5], [0.5, 0.5], r"(?i)q1\[0\] = nan is not finite"),
        ([0.5, 0.5], [0.5, INF], r"x1\[1\] = inf is not finite"),
        ([0.5], [0.5, 0.5], "q1 has 1 values; the model has 2 joints"),
        ([0.5, 0.5, 0.5], [0.5, 0.5], "3 values"),
        (0.5, [0.5, 0.5], "sequence"),
        ([[0.5, 0.5]], [0.5, 0.5], "shape"),
        (["a", "b"], [0.5, 0.5], "expected numbers"),
        (None, [0.5, 0.5], "not finite|expected numbers|sequence"),
    ],
)
def test_bad_measurements(ctrl, q1, x1, message):
    p1, p2, t = ctrl.p1, ctrl.p2, ctrl.t
    with pytest.raises(ValueError, match=message):
        ctrl.reset(q1, x1)
    with pytest.raises(ValueError, match=message):
        ctrl.step(1e-3, q1, x1)
    np.testing.assert_array_equal(ctrl.p1, p1)
    np.testing.assert_array_equal(ctrl.p2, p2)
    assert ctrl.t == t


@pytest.mark.parametrize(
    "dt, message",
    [
        (0.0, "not a finite positive number"),
        (-1e-3, "not a finite positive number"),
        (NAN, "not a finite positive number"),
        (INF, "not a finite positive number"),
        (0.01, r"longer than the observers allow.*max_dt = 7.8125e-3"),
    ],
)
def test_bad_time_steps(ctrl, dt, message):
    p1 = ctrl.p1
    with pytest.raises(ValueError, match=message):
        ctrl.step(dt, [0.5, 0.5], [0.5, 0.5])
    np.testing.assert_array_equal(ctrl.p1, p1)
    assert ctrl.t == 0.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"t": NAN}, "(?i)t = nan is not finite"),
        ({"reference": np.zeros((4, 2))}, r"shape \(5, 2\)"),
        ({"reference": np.full((5, 2), NAN)}, "reference q1d.*not finite"),
        ({"reference": "sin"}, "expected numbers|shape"),
    ],
)
def test_bad_references(ctrl, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ctrl.step(1e-3, [0.5, 0.5], [0.5, 0.5], **kwargs)
    with pytest.raises(ValueError, match=message):
        ctrl.reset([0.5, 0.5], [0.5, 0.5], **kwargs)


@pytest.mark.parametrize(
    "limits, message",
    [([-1.0, 2.0], "> 0"), ([NAN, 1.0], "not finite"), ([1.0, 2.0, 3.0], "3 values"), (0.0, "> 0")],
)
def test_bad_torque_limits(ctrl, limits, message):
    with pytest.raises(ValueError, match=message):
        ctrl.torque_limits = limits
    assert ctrl.torque_limits is None
    with pytest.raises(ValueError, match=message):
        fj.simulate("two_link", duration=0.1, torque_limits=limits)


def test_bad_gain_names_and_values(ctrl):
    with pytest.raises(ValueError, match="unknown gain .k3..*lambda1, kd, l1, k1, k2, l2"):
        ctrl.gain("k3")
    with pytest.raises(ValueError, match="> 0"):
        ctrl.set_gain("kd", 0.0)
    with pytest.raises(ValueError, match="2 joints"):
        ctrl.inertia([0.1])
    with pytest.raises(ValueError, match="not finite"):
        ctrl.gravity([NAN, 0.0])
    with pytest.raises(ValueError, match="not finite"):
        ctrl.reference(NAN)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"rate": 0.0}, "rate = 0"),
        ({"rate": -5.0}, "rate = -5"),
        ({"rate": NAN}, "(?i)rate = nan"),
        ({"duration": 0.0}, "duration = 0"),
        ({"duration": INF}, "duration = inf"),
        ({"output_step": -0.01}, "output_step"),
        ({"integrator": "euler"}, "integrator .euler."),
        ({"integrator": "rk4", "dt": 0.0}, "dt = 0"),
        ({"rtol": NAN}, "rtol"),
        ({"duration": 1e9, "rate": 10.0}, "cannot simulate"),
    ],
)
def test_bad_simulations(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fj.simulate("two_link", **kwargs)


def test_a_diverging_run_raises_simulation_error():
    # docs/testing.md: two_link at 300 Hz diverges (joint 1's torque passes 1e12 at t = 0.130 s).
    assert issubclass(fj.SimulationError, RuntimeError)
    with pytest.raises(fj.SimulationError, match="diverged at t ≈ 0.13"):
        fj.simulate("two_link", rate=300.0, duration=1.0)
