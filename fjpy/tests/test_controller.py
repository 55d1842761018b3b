"""reset / step against the Rust controller's numbers: the observer start
by hand, a closed loop stepped from Python against fj's simulator, and
fj.simulate against the summary `fj simulate` prints."""

import math

import numpy as np
import pytest

import fj


def test_reset_starts_the_observers_at_rest():
    # docs/control-law.md "Observer start": p1 = (lambda1 e1 - q1d') - l1 e1,
    # p2 = -l2 x1; two_link at t = 0: q1d = sin 0 = 0, q1d' = cos 0 = 1.
    c = fj.Controller("two_link")
    c.reset([0.5, 0.25], [0.5, 0.75])
    np.testing.assert_array_equal(c.p1, [9 * 0.5 - 1 - 120 * 0.5, 9 * 0.25 - 1 - 120 * 0.25])
    np.testing.assert_array_equal(c.p2, [-120 * 0.5, -120 * 0.75])
    assert c.t == 0.0


def test_the_clock_and_an_explicit_reference_give_the_same_step():
    a, b = fj.Controller("two_link"), fj.Controller("two_link")
    for c in (a, b):
        c.reset([0.5, 0.5], [0.5, 0.5], t=0.25)
    u = a.step(1e-3, [0.51, 0.49], [0.5, 0.52])
    assert isinstance(u, np.ndarray) and u.shape == (2,)
    assert a.t == 0.25 + 1e-3
    v = b.step(1e-3, [0.51, 0.49], [0.5, 0.52], reference=b.reference(0.25))
    np.testing.assert_array_equal(u, v)
    np.testing.assert_array_equal(a.p1, b.p1)
    r = a.reference(1.0)
    assert r.shape == (5, 2)
    np.testing.assert_allclose(r[:, 0], [math.sin(1), math.cos(1), -math.sin(1), -math.cos(1), math.sin(1)])


def test_gains_and_torque_limits_are_settable():
    c = fj.Controller("two_link", gains={"kd": 10.0, "l2": [100.0, 110.0]})
    np.testing.assert_array_equal(c.gains["kd"], [10.0, 10.0])
    np.testing.assert_array_equal(c.gain("l2"), [100.0, 110.0])
    np.testing.assert_array_equal(c.gains["k1"], [360.0, 360.0])
    c.set_gain("k1", [300.0, 200.0])
    c.gains = {"lambda1": 5.0}
    np.testing.assert_array_equal(c.gain("k1"), [300.0, 200.0])
    np.testing.assert_array_equal(c.gain("lambda1"), [5.0, 5.0])
    np.testing.assert_array_equal(c.default_gains["kd"], [15.0, 15.0])
    c.reset([0.5, 0.5], [0.5, 0.5])
    c.torque_limits = [1.0, 2.0]
    u = c.step(1e-3, [0.5, 0.5], [0.5, 0.5])
    np.testing.assert_array_equal(np.abs(u), [1.0, 2.0])  # the start asks ~1e5 N·m
    c.torque_limits = None
    assert c.torque_limits is None
    assert np.abs(c.step(1e-3, [0.5, 0.5], [0.5, 0.5])).max() > 10.0


def _two_link_rhs(state, u):
    """eqs 1-2 of two_link, the paper's D, C, g by hand."""
    a1, a2, a3, a4, a5 = 3.31, 0.116, 0.16, 2.274, 45.366
    K, J, B = np.array([10.0, 5.0]), np.array([0.5, 0.2]), np.array([4.0, 0.5])
    q, dq, x, dx = state[0:2], state[2:4], state[4:6], state[6:8]
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    D = np.array([[a1 + 2 * a3 * c2, a2 + a3 * c2], [a2 + a3 * c2, a2]])
    C = np.array([[-a3 * dq[1] * s2, -a3 * (dq[0] + dq[1]) * s2], [a3 * dq[0] * s2, 0.0]])
    g = np.array([a4 * math.cos(q[0] + q[1]) + a5 * math.cos(q[0]), a4 * math.cos(q[0] + q[1])])
    ddq = np.linalg.solve(D, K * (x - q) - C @ dq - g)
    ddx = (u - B * dx - K * (x - q)) / J
    return np.concatenate([dq, ddq, dx, ddx])


def test_a_loop_stepped_from_python_is_fj_simulate():
    """fj.Controller at 1 kHz on a plant integrated here (RK4, 10 steps of
    1e-4 s per sample, as fj's RK4 cuts the interval) against
    fj.simulate with the same integrator: the same controller and plant,
    so the same numbers up to rounding (measured: q1 to 5.6e-16 rad; u,
    which multiplies state differences by gain products ~1e6, to 5e-9
    N·m)."""
    c = fj.Controller("two_link")
    s = c.scenario
    state = np.concatenate([s["q1"], s["dq1"], s["x1"], s["x2"]])
    c.reset(state[0:2], state[4:6])
    rate, h, duration = 1000.0, 1e-4, 1.0
    q1, u_rec = [state[0:2].copy()], []
    for k in range(int(duration * rate)):
        u = c.step(1.0 / rate, state[0:2], state[4:6])
        if k % 10 == 0:
            u_rec.append(u)
        for _ in range(10):
            k1 = _two_link_rhs(state, u)
            k2 = _two_link_rhs(state + 0.5 * h * k1, u)
            k3 = _two_link_rhs(state + 0.5 * h * k2, u)
            k4 = _two_link_rhs(state + h * k3, u)
            state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % 10 == 0:
            q1.append(state[0:2].copy())
    ref = fj.simulate("two_link", rate=rate, duration=duration, integrator="rk4", dt=h)
    assert ref["q1"].shape == (101, 2)
    np.testing.assert_allclose(np.array(q1), ref["q1"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(u_rec), ref["u"][:-1], rtol=1e-9, atol=1e-6)


def test_simulate_gives_the_cli_summary():
    """`cargo run --release -- simulate two_link --rate 1000` prints (5
    significant digits): max |e1| 7.0711e-1, second half 2.5031e-7, rms
    1.6420e-7, max |u| 5.2523e5, final |r1~| 3.0781e-8, |x2~| 2.5776e-4,
    decay rate 4.7883; per joint 2nd half 2.4671e-7, 4.6571e-8."""
    r = fj.simulate("two_link", rate=1000)
    s = r["summary"]
    for key, printed in {
        "max_e1": 7.0711e-1, "max_e1_second_half": 2.5031e-7, "rms_e1_second_half": 1.6420e-7,
        "max_u": 5.2523e5, "final_r1_tilde": 3.0781e-8, "final_x2_tilde": 2.5776e-4,
        "decay_rate": 4.7883,
    }.items():
        assert s[key] == pytest.approx(printed, rel=1e-4), key
    np.testing.assert_allclose(s["max_e1_second_half_joint"], [2.4671e-7, 4.6571e-8], rtol=1e-4)
    assert r["t"].shape == (1001,) and r["e1"].shape == (1001, 2)
    assert r["samples"] == 10001
    np.testing.assert_allclose(r["e1"], r["q1"] - r["q1d"], rtol=0, atol=0)


def test_continuous_time_converges_like_the_readme_says():
    s = fj.simulate("two_link")["summary"]
    assert s["max_e1_second_half"] < 1e-9  # README: 3.5e-11
    assert s["decay_rate"] == pytest.approx(4.80, abs=0.01)


def test_runs_are_deterministic():
    a = fj.simulate("one_link", rate=500, duration=2.0, gains={"kd": 10.0})
    b = fj.simulate("one_link", rate=500, duration=2.0, gains={"kd": 10.0})
    for key in ("q1", "x1", "u", "p1", "p2"):
        np.testing.assert_array_equal(a[key], b[key])


def test_limit_torque_false_removes_the_model_limits():
    limited = fj.simulate("panda", rate=2000, duration=0.05)
    free = fj.simulate("panda", rate=2000, duration=0.05, limit_torque=False)
    assert np.abs(limited["u"]).max(axis=0)[3] <= 87.0
    assert limited["saturated"] > 0 and free["saturated"] == 0
    assert np.abs(free["u"]).max() > 87.0
