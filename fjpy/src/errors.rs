//! The module's exceptions, one class per cause, so that a caller can tell
//! a bad argument from a step the controller refused and from a run that
//! stopped:
//!
//! - `fj.InputError(ValueError)`: an argument that is not what the call
//!   needs (NaN, a wrong length or shape, an unknown model or gain name,
//!   dt ≤ 0, an unknown option); the message names the argument.
//! - `fj.ModelFileError(fj.InputError)`: a model file `fj.Model.load`
//!   could not read or that fails fj's checks; the message is the
//!   generator's, at file:line:col.
//! - `fj.StepRefused(ValueError)`: a `reset` or `step` that the
//!   controller refused with inputs of the right form: dt beyond
//!   `max_dt`, a law output that is not finite, a delayed step whose
//!   prediction failed (`fjctrl::StepError`); the state is unchanged.
//! - `fj.SimulationError(RuntimeError)`: `fj.simulate` stopped, the loop
//!   diverged or the integrator failed.
//!
//! The first three derive from `ValueError` as every check of the module
//! did before they existed, so `except ValueError` still catches them.

use pyo3::exceptions::{PyRuntimeError, PyValueError};

pyo3::create_exception!(
    fj,
    InputError,
    PyValueError,
    "An argument that is not what the call needs (NaN, a wrong length, an unknown name, dt <= 0); the message names it."
);

pyo3::create_exception!(
    fj,
    ModelFileError,
    InputError,
    "A model file that fj.Model.load could not read or that fails fj's checks (the message says where, as file:line:col)."
);

pyo3::create_exception!(
    fj,
    StepRefused,
    PyValueError,
    "A reset or step the controller refused (dt beyond max_dt, a law output that is not finite, a failed prediction); the state is unchanged."
);

pyo3::create_exception!(
    fj,
    SimulationError,
    PyRuntimeError,
    "A simulation that stopped: the loop diverged or the integrator failed."
);
