"""fj.ReferenceFilter: streamed set-points as a reference continuous to its
fourth derivative within velocity, acceleration and jerk limits. No jump at
a set-point, the limits on a 0.1 ms grid, a step from rest against
fj.Trajectory's degree-9 segment, bad input raising ValueError and
changing nothing, and the Panda in MuJoCo tracking a 100 Hz stream."""

import math
import sys

import numpy as np
import pytest

import fj
from conftest import REPO

START = [0.1, -0.2, 0.3]
VELOCITY = [1.0, 0.8, 1.5]
ACCELERATION = [5.0, 4.0, 8.0]
JERK = [50.0, 40.0, 80.0]


def make(**kwargs):
    return fj.ReferenceFilter(START, VELOCITY, ACCELERATION, JERK, **kwargs)


def step_stream():
    """Set-points of 3 joints at irregular times (5 to 40 ms apart, one
    gap of 0.6 s): targets that hold, then step by up to 0.5 rad every
    0.3 s or so, with a small wiggle on every set-point."""
    rng = np.random.default_rng(7)
    t, times, targets = 0.0, [], []
    level = np.array(START)
    while t < 3.0:
        if len(times) % 12 == 0:
            level = level + rng.uniform(-0.5, 0.5, 3)
        times.append(t)
        targets.append(level + 0.01 * np.sin(40.0 * t + np.arange(3)))
        t += 0.6 if len(times) == 40 else rng.uniform(0.005, 0.04)
    return times, targets


def test_the_reference_does_not_jump_at_a_set_point():
    """The five values the law reads, just before a set-point (the old
    plan at its time) and just after (the new plan), agree to 1e-9 of each
    derivative's scale over the run (measured 3.6e-16): a re-plan starts
    from the state it replaces."""
    f = make()
    times, targets = step_stream()
    before, after = [], []
    for t, target in zip(times, targets):
        before.append(f.sample(t))
        f.set_point(t, target)
        after.append(f.sample(t))
    before, after = np.array(before), np.array(after)
    scale = np.maximum(1.0, np.abs(after).max(axis=0))  # per derivative and joint
    jump = (np.abs(after - before) / scale).max()
    print(f"largest jump at a set-point: {jump:.2e} of the derivative's scale")
    assert jump <= 1e-9
    # And a step, not a wiggle: the targets do move the reference.
    assert np.abs(after[:, 1]).max() > 0.5


def test_the_limits_hold_on_a_fine_grid():
    """Between set-points the reference sampled every 0.1 ms keeps every
    joint's |velocity|, |acceleration| and |jerk| within its limit (to the
    filter's 1e-9 rounding tolerance) while the plan is reported within
    the limits (measured: every plan, peak velocity ratio 1.0, acceleration
    0.9987, jerk 0.87), and ends at the last target at rest."""
    f = make()
    times, targets = step_stream()
    limits = np.array([VELOCITY, ACCELERATION, JERK])
    peak, within = np.zeros((3, 3)), []
    for k, (t, target) in enumerate(zip(times, targets)):
        f.set_point(t, target)
        within.append(f.within_limits)
        end = times[k + 1] if k + 1 < len(times) else f.arrival + 0.1
        grid = np.arange(t, end, 1e-4)
        r = f.sample_many(grid)
        if f.within_limits:
            assert f.peak_ratio <= 1.0 + 1e-9
            peak = np.maximum(peak, np.abs(r[:, 1:4, :]).max(axis=0) / limits)
    print(f"plans within the limits: {sum(within)} of {len(within)}; "
          f"peak ratios (velocity, acceleration, jerk): {peak.max(axis=1)}")
    assert all(within)  # measured: 111 of 111
    assert peak.max() <= 1.0 + 1e-9
    assert peak[0].max() > 0.9  # the velocity limit is reached: the steps are limited
    end = f.sample(f.arrival)
    np.testing.assert_array_equal(end[0], targets[-1])
    np.testing.assert_array_equal(end[1:], 0.0)
    np.testing.assert_array_equal(f.target, targets[-1])


def test_a_step_from_rest_is_the_trajectorys_rest_to_rest_segment():
    """A step from rest plans one degree-9 segment from rest to rest: the
    same curve fj.Trajectory puts between two waypoints, in the same (5, n)
    layout. Before the set-point the start is held."""
    f = make()
    assert (f.joints, f.within_limits, f.peak_ratio, f.arrival) == (3, True, 0.0, -math.inf)
    assert repr(f).startswith("fj.ReferenceFilter(joints=3")
    np.testing.assert_array_equal(f.sample(0.0), np.vstack([START, np.zeros((4, 3))]))
    target = [0.6, -0.5, 1.3]
    f.set_point(0.25, target)
    w = fj.Trajectory([0.25, f.arrival], [START, target])
    ts = np.linspace(0.0, f.arrival + 0.5, 401)
    r = f.sample_many(ts)
    assert r.shape == (401, 5, 3)
    np.testing.assert_array_equal(r, np.stack([f.sample(t) for t in ts]))
    scale = np.abs(r).max(axis=0) + 1e-300
    assert (np.abs(r - w.sample_many(ts)) / scale).max() < 1e-9
    # The duration is set by the joint that needs longest: joint 2's 1 rad.
    assert f.arrival - 0.25 >= 1.0 / VELOCITY[2]


def test_numbers_broadcast_to_every_joint():
    a = fj.ReferenceFilter(START, 1.0, 5.0, 50.0)
    b = fj.ReferenceFilter(np.array(START), [1.0] * 3, (5.0,) * 3, np.full(3, 50.0))
    for f in (a, b):
        f.set_point(0.0, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(a.sample(0.3), b.sample(0.3))


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        ((START, [1.0, 0.0, 1.0], ACCELERATION, JERK), {}, r"joint 1: the velocity limit is 0"),
        ((START, VELOCITY, -2.0, JERK), {}, r"joint 0: the acceleration limit is -2"),
        ((START, VELOCITY, ACCELERATION, [1.0, 1.0, math.inf]), {}, r"jerk\[2\] = inf is not finite"),
        ((START, math.nan, ACCELERATION, JERK), {}, r"velocity = NaN is not finite"),
        (([0.0, math.nan, 0.0], VELOCITY, ACCELERATION, JERK), {}, r"start\[1\] = NaN is not finite"),
        ((START, [1.0, 1.0], ACCELERATION, JERK), {}, r"velocity has 2 values; start has 3 joints"),
        (([], 1.0, 1.0, 1.0), {}, r"at least one joint"),
        (([[0.0, 1.0]], 1.0, 1.0, 1.0), {}, r"start: expected a 1-D sequence"),
        ((START, VELOCITY, ACCELERATION, JERK), {"min_duration": 0.0}, r"segment durations from 0 s"),
        ((START, VELOCITY, ACCELERATION, JERK), {"min_duration": 1.0, "max_duration": 0.5},
         r"min_duration <= max_duration"),
        ((START, VELOCITY, ACCELERATION, JERK), {"max_duration": math.inf}, r"segment durations"),
    ],
)
def test_a_bad_set_up_raises_value_error(args, kwargs, message):
    with pytest.raises(ValueError, match=message):
        fj.ReferenceFilter(*args, **kwargs)


def test_a_refused_set_point_raises_and_changes_nothing():
    f = make()
    f.set_point(0.5, [0.4, 0.0, -0.1])
    ts = np.linspace(0.4, 3.0, 101)
    before = f.sample_many(ts)
    refusals = [
        ((0.49, [0.0, 0.0, 0.0]), r"set_point\(t=0.49\): the set-point's time 0.49 s is before"),
        ((math.nan, [0.0, 0.0, 0.0]), r"time is not a finite number"),
        ((0.6, [0.0, math.nan, 0.0]), r"target\[1\] = NaN is not finite"),
        ((0.6, [0.0, 0.0]), r"target has 2 entries, expected 3"),
        ((0.6, [[0.0, 0.0, 0.0]]), r"target: expected a 1-D sequence"),
        ((0.6, [1.7e308, 0.0, 0.0]), r"joint 0: the segment to the target overflows"),
    ]
    for args, message in refusals:
        with pytest.raises(ValueError, match=message):
            f.set_point(*args)
    np.testing.assert_array_equal(f.sample_many(ts), before)
    np.testing.assert_array_equal(f.target, [0.4, 0.0, -0.1])
    with pytest.raises(ValueError, match=r"t = NaN is not finite"):
        f.sample(math.nan)
    with pytest.raises(ValueError, match=r"ts\[1\] = inf is not finite"):
        f.sample_many([0.0, math.inf])


def test_the_panda_in_mujoco_tracks_a_100_hz_stream():
    """fj.Controller("panda") at 1 kHz on the MuJoCo Panda
    (examples/python/mujoco_panda.py), its reference the filter's samples
    of a set-point stream at 100 Hz: every joint 0.2 rad around the
    scenario's start at 0.5 Hz, each set-point held for 10 ms (a
    staircase), for 3 s, then held. Max |e1_i| after the first 0.5 s
    measured 2.9e-5 … 3.9e-5 rad (joints 7 … 6), some 20 times the smooth
    scenario's 1.6e-6 (test_mujoco.py): a re-plan every 10 ms bends the
    reference's fourth derivative. The limit is 2e-4 rad."""
    mujoco = pytest.importorskip("mujoco")
    sys.path.insert(0, str(REPO / "examples" / "python"))
    import mujoco_panda as mp

    ctrl = fj.Controller("panda")
    sc = ctrl.scenario
    arm = mp.FlexiblePanda()
    arm.set_state(sc["q1"], sc["dq1"], sc["x1"], sc["x2"])
    d, n, rate = arm.data, len(sc["q1"]), 1000
    f = fj.ReferenceFilter(sc["q1"], 1.0, 5.0, 50.0)
    per_sample = round(1.0 / (rate * mp.TIMESTEP))
    worst = np.zeros(n)
    for k in range(4 * rate):
        t = k / rate
        if k % 10 == 0 and t <= 3.0:
            f.set_point(t, sc["q1"] + 0.2 * np.sin(math.pi * t + np.arange(n)))
        r = f.sample(t)
        q1, x1 = d.qpos[arm.qi].copy(), d.qpos[arm.xi].copy()
        if k == 0:
            ctrl.reset(q1, x1, reference=r)
        if t >= 0.5:
            worst = np.maximum(worst, np.abs(q1 - r[0]))
        d.qfrc_applied[arm.xv] = ctrl.step(1.0 / rate, q1, x1, reference=r)
        mujoco.mj_step(arm.model, d, nstep=per_sample)
    print("max |e1_i| after 0.5 s per joint:", " ".join(f"{e:.2e}" for e in worst))
    assert np.all(worst < 2e-4), worst
