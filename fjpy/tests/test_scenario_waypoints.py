"""A model file whose scenario's reference is a planner's trajectory
(`[scenario] waypoints`): the shipped two_link_waypoints, whose CSV lies
beside it. fj.Controller's scenario reference is the waypoint reference
through that CSV, the same numbers as fj.Trajectory gives."""

from pathlib import Path

import numpy as np

import fj

CSV = Path(__file__).resolve().parents[2] / "models" / "two_link_waypoints.csv"


def test_the_scenario_reference_is_the_csvs_trajectory():
    rows = np.loadtxt(CSV, delimiter=",", comments="#", skiprows=3)
    assert rows.shape == (8, 3)
    w = fj.Trajectory(rows[:, 0], rows[:, 1:])
    c = fj.Controller("two_link_waypoints")
    moved = 0.0
    for t in np.linspace(0.0, 10.0, 201):
        got = c.reference(t)
        np.testing.assert_array_equal(got, w.sample(t), err_msg=f"t = {t}")
        moved = max(moved, float(np.abs(got[1]).max()))
    # Not the first waypoint held: the reference moves.
    assert moved > 0.5
