"""fj.Trajectory: a planner's waypoints as a reference continuous to its
fourth derivative. Samples against the waypoints and against closed
forms, continuity at every knot, the Panda tracking 20 waypoints through
fj.simulate(trajectory=...), and bad input raising ValueError."""

import math

import numpy as np
import pytest

import fj

# tests/waypoints.rs's planner: 19 gaps 0.5 to 0.9 s apart (13.05 s).
GAPS = [0.6, 0.8, 0.5, 0.9, 0.7, 0.55, 0.85, 0.6, 0.75, 0.5, 0.9, 0.65, 0.8, 0.55, 0.7, 0.6,
        0.85, 0.5, 0.75]


def planner_waypoints(ready):
    """20 waypoints around `ready`, ±0.3 rad per joint, at irregular times
    (the same numbers as tests/waypoints.rs): the first is `ready` itself."""
    times = np.concatenate([[0.0], np.cumsum(GAPS)])
    positions = np.empty((len(times), len(ready)))
    for k in range(len(times)):
        for j, r in enumerate(ready):
            phase = (k * (j + 2)) * 0.9 + j
            positions[k, j] = r + (0.0 if k == 0 else 0.3 * math.sin(phase))
    return times, positions


@pytest.fixture(scope="module")
def panda_waypoints():
    return planner_waypoints(fj.Controller("panda").scenario["q1"])


def test_the_samples_are_the_waypoints_at_the_knots(panda_waypoints):
    times, positions = panda_waypoints
    w = fj.Trajectory(times, positions)
    assert (w.joints, len(w), w.start, w.end) == (7, 20, 0.0, times[-1])
    assert repr(w).startswith("fj.Trajectory(joints=7, waypoints=20")
    np.testing.assert_array_equal(w.times, times)
    np.testing.assert_array_equal(w.positions, positions)
    for k, t in enumerate(times):
        r = w.sample(t)
        assert r.shape == (5, 7)
        np.testing.assert_array_equal(r[0], positions[k])
        np.testing.assert_array_equal(r[3:], 0.0)  # jerk and snap are zero at a knot
    for t in (times[0], times[-1]):  # at rest at both ends
        np.testing.assert_array_equal(w.sample(t)[1:], 0.0)
    # An inner knot's velocity and acceleration are the parabola's.
    h0, h1 = times[1] - times[0], times[2] - times[1]
    m0, m1 = (positions[1] - positions[0]) / h0, (positions[2] - positions[1]) / h1
    np.testing.assert_allclose(w.sample(times[1])[1], (h1 * m0 + h0 * m1) / (h0 + h1), rtol=1e-12)
    np.testing.assert_allclose(w.sample(times[1])[2], 2 * (m1 - m0) / (h0 + h1), rtol=1e-12)
    # Outside the waypoints: the ends held at rest.
    np.testing.assert_array_equal(w.sample(-1.0)[0], positions[0])
    np.testing.assert_array_equal(w.sample(times[-1] + 5.0)[0], positions[-1])
    np.testing.assert_array_equal(w.sample(times[-1] + 5.0)[1:], 0.0)


def test_sample_many_is_sample_at_each_time(panda_waypoints):
    w = fj.Trajectory(*panda_waypoints)
    ts = np.linspace(-0.5, w.end + 0.5, 301)
    many = w.sample_many(ts)
    assert many.shape == (301, 5, 7)
    np.testing.assert_array_equal(many, np.stack([w.sample(t) for t in ts]))
    assert w.sample_many([]).shape == (0, 5, 7)


def test_continuous_to_the_fourth_derivative_at_every_knot(panda_waypoints):
    """Across each knot every derivative's jump shrinks with the width
    looked at (±1e-6 s, then ±1e-7 s), as a continuous function's does; a
    real jump would not (tests/waypoints.rs's criterion)."""
    times, _ = panda_waypoints
    w = fj.Trajectory(*panda_waypoints)
    for t in times:
        wide = np.abs(w.sample(t + 1e-6) - w.sample(t - 1e-6))
        narrow = np.abs(w.sample(t + 1e-7) - w.sample(t - 1e-7))
        scale = 1.0 + np.abs(w.sample(t))
        assert np.all(narrow <= 0.2 * wide + 1e-9 * scale), f"a jump at t = {t}"


def test_the_rest_to_rest_segment_is_the_degree_9_polynomial():
    """Two waypoints, positions only: q0 + (q1 - q0) s(tau) with s the
    degree-9 polynomial whose derivatives 1..4 vanish at both ends."""
    w = fj.Trajectory([1.0, 3.0], [[0.0, 1.0], [2.0, -1.0]])
    tau = np.linspace(0.0, 1.0, 41)
    r = w.sample_many(1.0 + 2.0 * tau)
    s = tau**5 * (126 - 420 * tau + 540 * tau**2 - 315 * tau**3 + 70 * tau**4)
    ds = 630 * tau**4 * (1 - tau) ** 4 / 2.0
    np.testing.assert_allclose(r[:, 0, 0], 2.0 * s, atol=1e-13)
    np.testing.assert_allclose(r[:, 0, 1], 1.0 - 2.0 * s, atol=1e-13)
    np.testing.assert_allclose(r[:, 1, 0], 2.0 * ds, atol=1e-12)


def test_a_quadratic_given_with_its_derivatives_is_reproduced():
    t = np.array([0.0, 0.4, 1.1, 1.5, 2.6])
    q = np.stack([0.3 - 0.4 * t + 0.7 * t**2, 0.0 * t], axis=1)
    v = np.stack([-0.4 + 1.4 * t, 0.0 * t], axis=1)
    a = np.stack([1.4 + 0.0 * t, 0.0 * t], axis=1)
    w = fj.Trajectory(t, q, velocities=v, accelerations=a)
    ts = np.linspace(0.0, 2.6, 97, endpoint=False)  # from 2.6 on it holds the end at rest
    r = w.sample_many(ts)
    np.testing.assert_allclose(r[:, 0, 0], 0.3 - 0.4 * ts + 0.7 * ts**2, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r[:, 1, 0], -0.4 + 1.4 * ts, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(r[:, 2, 0], 1.4, rtol=1e-9)
    np.testing.assert_allclose(r[:, 3:, 0], 0.0, atol=1e-8)
    np.testing.assert_array_equal(r[:, :, 1], 0.0)


def test_the_trajectory_keeps_its_own_copy():
    t, q = np.array([0.0, 1.0, 2.0]), np.array([[0.0], [1.0], [0.5]])
    w = fj.Trajectory(t, q)
    before = w.sample_many(np.linspace(0, 2, 11))
    t[:], q[:] = np.nan, np.nan
    np.testing.assert_array_equal(w.sample_many(np.linspace(0, 2, 11)), before)


def test_the_panda_tracks_20_waypoints_through_simulate(panda_waypoints):
    """tests/waypoints.rs's run from Python: at 1 kHz under Franka's torque
    limits every joint's second-half max |e1_i| stays below 1e-4 rad
    (measured 4.1e-5 … 6.4e-5 rad, docs/testing.md), no torque over a
    limit, and the simulator's q1d is the trajectory's own sample."""
    times, positions = panda_waypoints
    w = fj.Trajectory(times, positions)
    out = fj.simulate("panda", rate=1000, trajectory=w)
    assert out["t"][-1] == pytest.approx(times[-1] + 1.0)  # 1 s held past the last
    np.testing.assert_array_equal(out["q1"][0], positions[0])  # starts on the first
    s = out["summary"]
    print("second-half max |e1_i| per joint:", s["max_e1_second_half_joint"])
    assert np.all(s["max_e1_second_half_joint"] < 1e-4)
    limits = fj.Controller("panda").model_torque_limits
    assert np.all(s["max_u_joint"] <= limits * (1 + 1e-12))
    samples = w.sample_many(out["t"])
    np.testing.assert_array_equal(out["q1d"], samples[:, 0, :])
    np.testing.assert_array_equal(out["q1d_dot"], samples[:, 1, :])
    # A controller stepped from Python takes a sample as its reference.
    c = fj.Controller("panda")
    c.reset(positions[0], positions[0], reference=w.sample(0.0))
    u = c.step(1e-3, positions[0], positions[0], reference=w.sample(0.0))
    assert u.shape == (7,) and np.all(np.isfinite(u))


def test_simulate_refuses_a_trajectory_of_another_joint_count(panda_waypoints):
    w = fj.Trajectory(*panda_waypoints)
    with pytest.raises(ValueError, match='7 joints, the model "two_link" has 2'):
        fj.simulate("two_link", trajectory=w)
    with pytest.raises(ValueError, match="expected an fj.Trajectory, got list"):
        fj.simulate("two_link", trajectory=[[0.0, 0.0]])


T3 = [0.0, 0.5, 1.2]
Q3 = [[0.0, 0.1], [0.2, 0.3], [0.4, 0.5]]


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        (([0.0, 0.5, 0.4], Q3), {}, r"waypoint 2: its time is not after waypoint 1's"),
        (([0.0, 0.5, 0.5], Q3), {}, r"waypoint 2: its time is not after"),
        (([0.0, math.nan, 1.2], Q3), {}, r"times\[1\] = NaN is not finite"),
        ((T3, [[0.0, 0.1], [0.2, math.inf], [0.4, 0.5]]), {}, r"positions\[1, 1\] = inf is not finite"),
        ((T3, Q3), {"velocities": [[0, 0], [0, 0], [math.nan, 0]]}, r"velocities\[2, 0\] = NaN is not finite"),
        ((T3, Q3), {"accelerations": [[0, 0], [0, 0], [0, -math.inf]]}, r"accelerations\[2, 1\]"),
        (([0.0], [[0.0, 0.1]]), {}, r"at least 2 waypoints, found 1"),
        (([], []), {}, r"at least 2 waypoints, found 0"),
        ((T3, [0.0, 0.2, 0.4]), {}, r"positions: expected shape \(3, N\).*got \[3\]"),
        ((T3, Q3[:2]), {}, r"positions: expected shape \(3, N\).*got \[2, 2\]"),
        ((T3, Q3), {"velocities": [[0.0], [0.0], [0.0]]}, r"velocities: expected shape \(3, 2\)"),
        (([[0.0, 0.5, 1.2]], Q3), {}, r"times: expected a 1-D sequence"),
        ((["a", "b", "c"], Q3), {}, r"times: expected numbers"),
        ((T3, [[0.0, 0.1], [0.2], [0.4, 0.5]]), {}, r"positions: expected numbers"),
    ],
)
def test_bad_waypoints_raise_value_error(args, kwargs, message):
    with pytest.raises(ValueError, match=message):
        fj.Trajectory(*args, **kwargs)


def test_bad_sample_times_raise_value_error():
    w = fj.Trajectory(T3, Q3)
    with pytest.raises(ValueError, match=r"t = NaN is not finite"):
        w.sample(math.nan)
    with pytest.raises(ValueError, match=r"ts\[1\] = inf is not finite"):
        w.sample_many([0.0, math.inf])
    with pytest.raises(ValueError, match=r"ts: expected a 1-D sequence"):
        w.sample_many(0.5)
