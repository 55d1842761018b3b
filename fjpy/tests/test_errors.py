"""The exception classes by cause: a bad argument is fj.InputError, a step
the controller refuses fj.StepRefused, a run that stops
fj.SimulationError; the first two are ValueErrors (as every check of the
module was before the classes existed), the last a RuntimeError. Each is
raised for its cause and not for the others'."""

import math

import numpy as np
import pytest

import fj


def test_the_classes_derive_as_documented():
    assert issubclass(fj.InputError, ValueError)
    assert issubclass(fj.StepRefused, ValueError)
    assert issubclass(fj.ModelFileError, fj.InputError)
    assert issubclass(fj.SimulationError, RuntimeError)
    assert not issubclass(fj.SimulationError, ValueError)
    assert not issubclass(fj.StepRefused, fj.InputError)
    assert not issubclass(fj.InputError, fj.StepRefused)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: fj.Controller("nope"), "unknown model"),
        (lambda: fj.simulate("nope"), "unknown model"),
        (lambda: fj.simulate("two_link", rate=0.0), "rate = 0"),
        (lambda: fj.Controller("two_link", gains={"k3": 1.0}), "unknown gain"),
        (lambda: fj.Trajectory([0.0], [[0.0]]), "at least 2 waypoints"),
    ],
)
def test_bad_arguments_are_input_errors(call, message):
    with pytest.raises(fj.InputError, match=message):
        call()


def test_bad_step_arguments_are_input_errors_and_change_nothing():
    c = fj.Controller("two_link")
    c.reset([0.5, 0.5], [0.5, 0.5])
    p1 = c.p1.copy()
    for args in ((1e-3, [math.nan, 0.5], [0.5, 0.5]), (1e-3, [0.5], [0.5, 0.5]), (0.0, [0.5, 0.5], [0.5, 0.5])):
        with pytest.raises(fj.InputError):
            c.step(*args)
    np.testing.assert_array_equal(c.p1, p1)


@pytest.mark.parametrize("loaded", [False, True])
def test_a_step_beyond_max_dt_is_refused(loaded, repo):
    model = fj.Model.load(repo / "models" / "two_link.toml") if loaded else "two_link"
    c = fj.Controller(model)
    c.reset([0.5, 0.5], [0.5, 0.5])
    p1, p2 = c.p1.copy(), c.p2.copy()
    with pytest.raises(fj.StepRefused, match="max_dt") as e:
        c.step(2 * c.max_dt, [0.5, 0.5], [0.5, 0.5])
    assert not isinstance(e.value, fj.InputError)
    np.testing.assert_array_equal(c.p1, p1)
    np.testing.assert_array_equal(c.p2, p2)
    c.step(0.5 * c.max_dt, [0.5, 0.5], [0.5, 0.5])


def test_a_non_finite_torque_is_a_refused_step():
    # A reference of 1e300 rad: every input is finite, the law's torque
    # (gains times errors times D) is not.
    c = fj.Controller("two_link")
    r = np.zeros((5, 2))
    r[0] = 1e300
    c.reset([0.5, 0.5], [0.5, 0.5], reference=r)
    with pytest.raises(fj.StepRefused, match="non-finite"):
        c.step(1e-3, [0.5, 0.5], [0.5, 0.5], reference=r)


def test_a_diverging_run_is_a_simulation_error_not_a_value_error():
    with pytest.raises(fj.SimulationError, match="diverged") as e:
        fj.simulate("two_link", rate=300.0, duration=1.0)
    assert not isinstance(e.value, ValueError)
