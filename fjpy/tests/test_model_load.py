"""fj.Model.load: a model file that is not compiled in, its law and arm
evaluated from fj's expression graph, behind the same Controller and
simulate as a compiled model. The reference is the compiled Panda itself:
its file copied under another name and loaded must step to the same
torques (to 1e-12 of the torque's size) at 100 seeded random states."""

import numpy as np
import pytest

import fj
from conftest import REPO


def copy_of(tmp_path, model, new_name):
    """models/<model>.toml written to tmp_path/<new_name>.toml with its
    `name` changed, so that nothing compiled in carries it."""
    text = (REPO / "models" / f"{model}.toml").read_text()
    assert text.count(f'name = "{model}"') == 1
    path = tmp_path / f"{new_name}.toml"
    path.write_text(text.replace(f'name = "{model}"', f'name = "{new_name}"'))
    return path


def test_a_loaded_model_is_not_a_compiled_one(tmp_path):
    m = fj.Model.load(copy_of(tmp_path, "panda", "my_arm"))
    assert (m.name, m.n, m.interpreted) == ("my_arm", 7, True)
    assert m.path is not None and m.path.endswith("my_arm.toml")
    assert "my_arm" not in fj.models()
    assert not fj.Model("panda").interpreted and fj.Model("panda").path is None
    c = fj.Controller(m)
    assert c.name == "my_arm" and c.n == 7


def test_a_loaded_panda_has_the_compiled_panda_constants(tmp_path):
    a = fj.Controller("panda")
    b = fj.Controller(fj.Model.load(copy_of(tmp_path, "panda", "my_arm")))
    for what in ("stiffness", "actuator_inertia", "actuator_damping", "model_torque_limits", "torque_limits", "max_dt"):
        np.testing.assert_array_equal(getattr(a, what), getattr(b, what), err_msg=what)
    for x, y in zip(a.position_limits, b.position_limits):
        np.testing.assert_array_equal(x, y)
    for name, v in a.default_gains.items():
        np.testing.assert_array_equal(v, b.default_gains[name])
    sa, sb = a.scenario, b.scenario
    assert sa["duration"] == sb["duration"] and sa["reference"] == sb["reference"]
    for key in ("q1", "dq1", "x1", "x2"):
        np.testing.assert_array_equal(sa[key], sb[key])
    for t in (0.0, 0.3, 1.7):
        np.testing.assert_array_equal(a.reference(t), b.reference(t))


def test_a_loaded_panda_steps_as_the_compiled_panda_at_100_random_states(tmp_path):
    a = fj.Controller("panda")
    b = fj.Controller(fj.Model.load(copy_of(tmp_path, "panda", "my_arm")))
    # Unclamped, so the law's own torques are compared, not the limits.
    a.torque_limits = None
    b.torque_limits = None
    lower, upper = a.position_limits
    rng = np.random.default_rng(26)
    worst_u, worst_dynamics = 0.0, 0.0
    for _ in range(100):
        t = rng.uniform(0.0, a.scenario["duration"])
        q1 = rng.uniform(lower, upper)
        x1 = q1 + rng.normal(0.0, 0.02, 7)
        for c in (a, b):
            c.reset(q1, x1, t=t)
        np.testing.assert_array_equal(a.p1, b.p1)
        # Three samples: the observers move off their start, so the law
        # sees link-velocity estimates that are not the start's.
        for _k in range(3):
            q1 = q1 + rng.normal(0.0, 1e-3, 7)
            x1 = x1 + rng.normal(0.0, 1e-3, 7)
            ua, ub = a.step(1e-3, q1, x1), b.step(1e-3, q1, x1)
            scale = max(1.0, float(np.abs(ua).max()))
            worst_u = max(worst_u, float(np.abs(ua - ub).max()) / scale)
        dq1 = rng.normal(0.0, 1.0, 7)
        for f, args in (("inertia", (q1,)), ("coriolis", (q1, dq1)), ("gravity", (q1,))):
            da, db = getattr(a, f)(*args), getattr(b, f)(*args)
            scale = max(1.0, float(np.abs(da).max()))
            worst_dynamics = max(worst_dynamics, float(np.abs(da - db).max()) / scale)
    assert worst_u <= 1e-12, worst_u
    assert worst_dynamics <= 1e-12, worst_dynamics


def test_a_loaded_model_simulates_as_the_compiled_one(tmp_path):
    m = fj.Model.load(copy_of(tmp_path, "two_link", "my_two_link"))
    a = fj.simulate("two_link", rate=1000.0, duration=0.5)
    b = fj.simulate(m, rate=1000.0, duration=0.5)
    assert (a["model"], b["model"]) == ("two_link", "my_two_link")
    assert a["samples"] == b["samples"] == 501  # t = 0 … 0.5 s at 1 kHz
    for key in ("q1", "x1", "u", "p1", "p2"):
        scale = max(1.0, float(np.abs(a[key]).max()))
        assert float(np.abs(a[key] - b[key]).max()) <= 1e-12 * scale, key


def test_a_bad_model_file_is_a_model_file_error(tmp_path):
    assert issubclass(fj.ModelFileError, fj.InputError)
    assert issubclass(fj.ModelFileError, ValueError)
    with pytest.raises(fj.ModelFileError, match="cannot read model file"):
        fj.Model.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(copy_of(tmp_path, "two_link", "bad").read_text().replace("kd = 15.0", "kd = -1.0", 1))
    with pytest.raises(fj.ModelFileError, match="bad.toml"):
        fj.Model.load(bad)
    with pytest.raises(fj.InputError, match="expected a model name"):
        fj.Controller(3.0)  # type: ignore[arg-type]
