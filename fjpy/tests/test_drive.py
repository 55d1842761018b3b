"""A real drive from Python: fj.simulate's delay=, measurement_delay=,
friction=, ideal_drive=, compensation= and friction_feedforward= (the
options of `fj simulate`), fj.Controller's set_drive, drive,
compensation and friction_feedforward, and their bad values."""

import math

import numpy as np
import pytest

import fj


def second_half(run):
    return run["summary"]["max_e1_second_half"]


@pytest.fixture(scope="module")
def panda_delayed():
    """The Panda at 1 kHz with a one-period actuation delay, its controller
    told nothing of it, and told of it and predicting over it."""
    return {
        mode: fj.simulate("panda", rate=1000, delay=1, compensation=mode)
        for mode in ("none", "predict")
    }


def test_a_delay_the_controller_is_not_told_of_makes_the_panda_oscillate(panda_delayed):
    # fj simulate panda --rate 1000 --delay 1 --compensation none: 4.2e-1 rad.
    assert second_half(panda_delayed["none"]) > 0.1


def test_predicting_over_the_delay_tracks(panda_delayed):
    # --compensation predict: 2.3e-6 rad.
    assert second_half(panda_delayed["predict"]) < 1e-5
    ideal = fj.simulate("panda", rate=1000)
    assert second_half(panda_delayed["predict"]) < 10 * second_half(ideal) + 1e-6


def test_friction_feedforward_cancels_the_motor_coulomb_friction():
    # Measured (second-half max |e1| over the joints' norm): 5.6e-4 rad
    # without the feed-forward, 4.7e-6 with.
    without = fj.simulate(
        "panda", rate=1000, friction={"motor_coulomb": 0.5}, friction_feedforward=False
    )
    with_ff = fj.simulate("panda", rate=1000, friction={"motor_coulomb": 0.5})
    a, b = second_half(without), second_half(with_ff)
    assert b < a / 10, (a, b)
    assert 1e-5 < a < 3e-3, a
    assert b < 2e-5, b


def test_the_drive_keywords_change_the_run():
    base = fj.simulate("two_link", rate=1000, duration=0.5)
    viscous = fj.simulate(
        "two_link",
        rate=1000,
        duration=0.5,
        friction={"link_viscous": [0.5, 0.2], "friction_velocity": 2e-3},
    )
    assert not np.array_equal(base["q1"], viscous["q1"])
    ideal = fj.simulate("two_link", rate=1000, duration=0.5, ideal_drive=True)
    np.testing.assert_array_equal(base["q1"], ideal["q1"])
    late = fj.simulate("two_link", rate=1000, duration=0.5, measurement_delay=0.5)
    assert np.all(np.isfinite(late["q1"])) and not np.array_equal(base["q1"], late["q1"])
    observer = fj.simulate("two_link", rate=1000, duration=0.5, compensation="observer")
    np.testing.assert_array_equal(base["q1"], observer["q1"])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"delay": -1.0}, r"delay = -1.*≥ 0"),
        ({"delay": math.nan}, "(?i)delay = nan"),
        ({"measurement_delay": math.inf}, "measurement_delay = inf"),
        ({"delay": 1.0}, "need a sampled-data run"),
        ({"rate": 1000, "delay": 5.0, "measurement_delay": 4.0}, "at most 8"),
        ({"rate": 1000, "friction": {"stiction": 1.0}}, "unknown name .stiction."),
        ({"rate": 1000, "friction": {"motor_coulomb": -0.5}}, r"motor_coulomb.*\[0\] = -0.5"),
        ({"rate": 1000, "friction": {"link_viscous": [0.1, 0.2, 0.3]}}, "link_viscous.*3 values"),
        ({"rate": 1000, "friction": {"link_coulomb": math.nan}}, "link_coulomb.*not finite"),
        ({"rate": 1000, "friction": {"friction_velocity": 0.0}}, "friction_velocity.*> 0"),
        ({"rate": 1000, "friction": 0.5}, "friction: expected a dict"),
        ({"rate": 1000, "compensation": "always"}, "compensation .always."),
    ],
)
def test_bad_drive_arguments_raise_value_error_naming_them(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fj.simulate("two_link", duration=0.1, **kwargs)


def test_a_controller_is_told_its_drive():
    c = fj.Controller("two_link")
    d = c.drive
    assert (d["delay"], d["measurement_delay"], d["friction_velocity"]) == (0.0, 0.0, 1e-3)
    np.testing.assert_array_equal(d["motor_coulomb"], [0.0, 0.0])
    assert c.compensation == "predict" and c.friction_feedforward is True

    c.set_drive(delay=1.5, measurement_delay=0.5, friction={"motor_coulomb": 0.3, "link_viscous": [0.1, 0.2]})
    d = c.drive
    assert (d["delay"], d["measurement_delay"]) == (1.5, 0.5)
    np.testing.assert_array_equal(d["motor_coulomb"], [0.3, 0.3])
    np.testing.assert_array_equal(d["link_coulomb"], [0.0, 0.0])
    np.testing.assert_array_equal(d["link_viscous"], [0.1, 0.2])
    c.compensation = "observer"
    c.friction_feedforward = False
    assert c.compensation == "observer" and c.friction_feedforward is False

    k = fj.Controller(
        "two_link", delay=1.0, friction={"motor_coulomb": 0.3}, compensation="observer",
        friction_feedforward=True,
    )
    assert k.drive["delay"] == 1.0 and k.compensation == "observer" and k.friction_feedforward

    # A delayed drive changes a step: the observers are fed the torque
    # acting, not the one computed.
    a, b = fj.Controller("two_link"), fj.Controller("two_link", delay=1.0)
    for ctrl in (a, b):
        ctrl.reset([0.5, 0.5], [0.5, 0.5])
        ctrl.step(1e-3, [0.5, 0.5], [0.5, 0.5])
    assert not np.array_equal(a.p2, b.p2)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"delay": -1.0}, r"delay = -1"),
        ({"measurement_delay": math.nan}, "(?i)measurement_delay = nan"),
        ({"delay": 8.0, "measurement_delay": 1.0}, "at most 8"),
        ({"friction": {"link_coulomb": -1.0}}, r"link_coulomb.*\[0\] = -1"),
        ({"friction": {"motor_coulomb": [1.0]}}, "motor_coulomb.*1 values"),
        ({"friction": {"nope": 1.0}}, "unknown name .nope."),
        ({"friction": {"friction_velocity": -1.0}}, "friction_velocity"),
    ],
)
def test_a_bad_drive_raises_value_error_and_changes_nothing(kwargs, message):
    c = fj.Controller("two_link")
    c.set_drive(delay=1.0)
    with pytest.raises(ValueError, match=message):
        c.set_drive(**kwargs)
    assert c.drive["delay"] == 1.0
    with pytest.raises(ValueError, match=message):
        fj.Controller("two_link", **kwargs)


def test_a_bad_compensation_raises_value_error():
    c = fj.Controller("two_link")
    with pytest.raises(ValueError, match="compensation .sometimes."):
        c.compensation = "sometimes"
    with pytest.raises(ValueError, match="set_drive"):
        c.compensation = "none"
    with pytest.raises(ValueError, match="compensation"):
        fj.Controller("two_link", compensation="sometimes")
    assert c.compensation == "predict"
