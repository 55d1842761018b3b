"""The Panda in MuJoCo (examples/python/mujoco_panda.py) under fj's
controller: its dynamics are fj's, it tracks, and it agrees with
fj.simulate.

The rate is 1 kHz, the rate a real Panda runs at, with its shipped
(`fj tune`) gains (`fj check panda --rate 1000`: spectral radius 0.9468).
"""

import sys

import numpy as np
import pytest

import fj
from conftest import REPO

mujoco = pytest.importorskip("mujoco")
sys.path.insert(0, str(REPO / "examples" / "python"))
import mujoco_panda as mp  # noqa: E402

RATE = 1000.0


@pytest.fixture(scope="module")
def runs():
    mj = mp.run_mujoco(RATE)
    ref = fj.simulate("panda", rate=RATE, duration=mj["t"][-1])
    return mj, ref


def test_the_mjcf_has_fjs_dynamics():
    """mj_fullM and qfrc_bias against fj's D, g, C q1' at 8 seeded
    configurations: the same rigid-body model, so rounding only (measured
    1.1e-15, 7.7e-16, 1.0e-14 relative)."""
    worst = mp.compare_dynamics(mp.FlexiblePanda(), fj.Controller("panda"), samples=8)
    assert worst["D"] < 1e-12
    assert worst["g"] < 1e-12
    assert worst["Cv"] < 1e-12
    assert worst["J"] < 1e-12  # the motor block is diag(J): the rotor body's e is in the armature
    assert worst["coupling"] == 0.0  # no rotor inertia in the link dynamics (Spong's model)


def test_fjs_controller_tracks_in_mujoco(runs):
    """fj.simulate at 1 kHz: second-half max |e1_i| 1.48e-6 … 1.60e-6 rad
    (joints 2 … 7). The threshold 1e-5 rad is 6x the worst joint: loose
    enough for another platform's rounding, tight enough that a loop that
    does not hold fails it (the Panda's untuned gains reach 6e-4 rad on
    joint 7 at 1 kHz within 3 s)."""
    mj, ref = runs
    assert mj["t"][-1] == pytest.approx(10.0)
    e_mj = mp.second_half_max(mj["t"], mj["e1"])
    e_fj = ref["summary"]["max_e1_second_half_joint"]
    assert np.all(e_fj < 2e-6)
    assert np.all(e_mj < 1e-5), e_mj


def test_mujoco_agrees_with_fj_simulate(runs):
    """Same scenario, same rate, same controller; MuJoCo RK4 at 1e-4 s
    against fj's Dormand-Prince (rtol 1e-8): max |q1_fj - q1_mujoco| over
    the 10 s, per joint, measured 7e-13 … 4.0e-10 rad at 1 kHz (joint 7,
    the stiffest spring mode). Limit 1e-6 rad."""
    mj, ref = runs
    assert mj["q1"].shape == ref["q1"].shape
    dq = np.abs(mj["q1"] - ref["q1"]).max(axis=0)
    print("max |q1_fj - q1_mujoco| per joint:", " ".join(f"{v:.2e}" for v in dq))
    assert np.all(dq < 1e-6), dq
    np.testing.assert_allclose(mj["u"], ref["u"], rtol=0, atol=1e-2)


def test_with_the_same_rk4_steps_mujoco_is_fj_to_rounding(runs):
    """fj.simulate with RK4 at MuJoCo's 1e-4 s (the 1 ms control period
    cut into the same 10 steps): the same ODE integrated the same way, so
    what differs is rounding (measured 1.05e-13 rad per joint at 1 kHz).
    Limit 1e-10 rad: the MJCF is fj's model, not an approximation of it."""
    mj, _ = runs
    ref = fj.simulate("panda", rate=RATE, duration=mj["t"][-1], integrator="rk4", dt=mp.TIMESTEP)
    dq = np.abs(mj["q1"] - ref["q1"]).max(axis=0)
    assert np.all(dq < 1e-10), dq
    np.testing.assert_allclose(mj["u"], ref["u"], rtol=0, atol=1e-6)
