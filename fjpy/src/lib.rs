//! fjpy — the Python module `fj`: fj's generated controllers and its
//! simulator from Python (PyO3, built into a wheel by maturin; see
//! `fjpy/pyproject.toml`).
//!
//! - `fj.models()`: the names of the models compiled into `fjctrl` (one per
//!   `models/*.toml`; a model file added there is in the next build).
//! - `fj.Model(name)`, `fj.Model.load(path)`: a compiled model, or a model
//!   file that is not compiled in, its law and arm evaluated from the
//!   generator's graph ([`fjsim::interpreted`]); either goes wherever a
//!   model name does.
//! - `fj.Controller(model, gains=None)`: the model's own
//!   [`fjctrl::Controller`] — `reset(q1, x1, t=0.0)`, `step(dt, q1, x1)`
//!   returning the torque as a numpy array — with the gains and torque
//!   limits as numpy arrays, the model's constants (K, J, B, limits,
//!   scenario) and its dynamics D(q1), C(q1, q̇1), g(q1).
//!   `set_drive(delay, measurement_delay, friction)` tells it a real
//!   drive's delays and friction, `compensation` and
//!   `friction_feedforward` what it does about them.
//! - `fj.simulate(model, rate=None, duration=None, …)`: the model's
//!   scenario by `fjsim`, returned as numpy arrays; `delay=`,
//!   `friction=`, `compensation=` put a real drive in the loop as `fj
//!   simulate --delay --friction --compensation` do; `trajectory=` tracks
//!   an `fj.Trajectory` instead of the scenario, as `--trajectory` does.
//! - `fj.Trajectory(times, positions, velocities=None,
//!   accelerations=None)`: a planner's waypoints as a reference continuous
//!   to q1d⁽⁴⁾ ([`fjctrl::waypoints`]); `sample(t)` gives the (5, n) array
//!   `reference=` takes, `sample_many(ts)` a (len(ts), 5, n) stack.
//! - `fj.ReferenceFilter(start, velocity, acceleration, jerk,
//!   min_duration=0.05, max_duration=60.0)`: streamed set-points
//!   (`set_point(t, target)`, irregular, with steps) as a reference
//!   continuous to q1d⁽⁴⁾ within per-joint velocity, acceleration and jerk
//!   limits ([`fjctrl::reference_filter`]); `sample(t)` gives the same
//!   (5, n) array, `within_limits` and `peak_ratio` how the plan's check
//!   went.
//!
//! Every bad input (NaN, a wrong length, dt ≤ 0, an unknown model or gain)
//! raises `fj.InputError` (a `ValueError`) with a message naming the
//! argument, a step the controller refuses `fj.StepRefused` (a
//! `ValueError`), a run that stops `fj.SimulationError` (`errors`);
//! nothing here panics on input, and the simulator runs under
//! `catch_unwind`.

use pyo3::prelude::*;

mod controller;
mod convert;
mod drive;
mod errors;
mod model;
mod reference_filter;
mod simulate;
mod trajectory;

/// The names of the models compiled into fj, e.g. `["one_link", "panda",
/// "planar3", "two_link"]`.
#[pyfunction]
fn models() -> Vec<&'static str> {
    fjctrl::dynamic::names().to_vec()
}

/// The module `fj`.
#[pymodule]
#[pyo3(name = "fj")]
fn fj_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<trajectory::PyTrajectory>()?;
    m.add_class::<reference_filter::PyReferenceFilter>()?;
    m.add("InputError", m.py().get_type::<errors::InputError>())?;
    m.add(
        "ModelFileError",
        m.py().get_type::<errors::ModelFileError>(),
    )?;
    m.add("StepRefused", m.py().get_type::<errors::StepRefused>())?;
    m.add(
        "SimulationError",
        m.py().get_type::<errors::SimulationError>(),
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
