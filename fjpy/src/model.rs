//! `fj.Model`: a model the module can control and simulate, either
//! compiled into `fjctrl` (`fj.Model("panda")`, what a name given to
//! `fj.Controller` or `fj.simulate` means) or loaded from a model file at
//! run time (`fj.Model.load(path)`), whose law and arm are evaluated from
//! the generator's graph ([`fjsim::interpreted`]) instead of compiled
//! code.
//!
//! Both kinds sit behind one [`Source`], so `fj.Controller` and
//! `fj.simulate` have one code path: a loaded model's controller is
//! [`fjsim::LawController`] behind the same [`ArmController`] interface,
//! stepped by `fjctrl`'s one sampled-data step with the interpreted law
//! plugged in; only the law's evaluation differs (slower: see
//! fjpy/README.md).

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;

use fjcore::{Gains, JointReference, ReferenceSample, Scenario};
use fjctrl::dynamic::{self, Arm, ArmController, Error};
use fjgen::generate::Pipeline;
use fjsim::{ControllerSettings, LawController, SimModel};

use crate::controller::unknown_model;
use crate::errors::ModelFileError;

/// A model loaded from its file: the simulator's model (plant and law by
/// graph evaluation) and what the file says that the simulator does not
/// keep.
pub struct Loaded {
    /// The model, evaluated from the graph.
    pub sim: SimModel,
    /// The file it was loaded from, as given.
    pub path: String,
    /// The file's `[limits]` position limits (lower, upper), if any.
    pub position_limits: Option<Vec<(f64, f64)>>,
}

/// A compiled-in arm or a loaded model: everything `fj.Controller` and
/// `fj.simulate` read of a model.
#[derive(Clone)]
pub enum Source {
    /// A model compiled into `fjctrl` (`fjctrl::dynamic`).
    Compiled(&'static dyn Arm),
    /// A model file evaluated from the generator's graph.
    Loaded(Arc<Loaded>),
}

impl Source {
    /// The compiled model `name`, or the `fj.InputError` listing them.
    pub fn compiled(name: &str) -> PyResult<Source> {
        dynamic::arm(name)
            .map(Source::Compiled)
            .ok_or_else(|| unknown_model(name))
    }

    /// A model name (str) or an `fj.Model`.
    pub fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<Source> {
        if let Ok(m) = obj.cast::<PyModel>() {
            return Ok(m.get().source.clone());
        }
        match obj.extract::<String>() {
            Ok(name) => Source::compiled(&name),
            Err(_) => Err(crate::errors::InputError::new_err(format!(
                "model: expected a model name (str) or an fj.Model, got {}",
                obj.get_type()
                    .name()
                    .map_or_else(|_| "an object".to_owned(), |n| n.to_string())
            ))),
        }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        match self {
            Source::Compiled(a) => a.name(),
            Source::Loaded(l) => &l.sim.name,
        }
    }

    /// N, the joints.
    pub fn joints(&self) -> usize {
        match self {
            Source::Compiled(a) => a.joints(),
            Source::Loaded(l) => l.sim.plant.n(),
        }
    }

    /// K, the joint stiffness diagonal.
    pub fn stiffness(&self) -> &[f64] {
        match self {
            Source::Compiled(a) => a.stiffness(),
            Source::Loaded(l) => l.sim.plant.stiffness(),
        }
    }

    /// J, the actuator inertia diagonal.
    pub fn actuator_inertia(&self) -> &[f64] {
        match self {
            Source::Compiled(a) => a.actuator_inertia(),
            Source::Loaded(l) => l.sim.plant.actuator_inertia(),
        }
    }

    /// B, the actuator damping diagonal.
    pub fn actuator_damping(&self) -> &[f64] {
        match self {
            Source::Compiled(a) => a.actuator_damping(),
            Source::Loaded(l) => l.sim.plant.actuator_damping(),
        }
    }

    /// The position limits (lower, upper), if the file gives them.
    pub fn position_limits(&self) -> Option<&[(f64, f64)]> {
        match self {
            Source::Compiled(a) => a.position_limits(),
            Source::Loaded(l) => l.position_limits.as_deref(),
        }
    }

    /// The file's `[limits] torque`, if any.
    pub fn torque_limits(&self) -> Option<&[f64]> {
        match self {
            Source::Compiled(a) => a.torque_limits(),
            Source::Loaded(l) => l.sim.torque_limits.as_deref(),
        }
    }

    /// The file's gains.
    pub fn default_gains(&self) -> Gains<&[f64]> {
        match self {
            Source::Compiled(a) => a.default_gains(),
            Source::Loaded(l) => l.sim.gains.as_ref(),
        }
    }

    /// The file's scenario.
    pub fn scenario(&self) -> Scenario<&[f64], &[JointReference]> {
        match self {
            Source::Compiled(a) => a.scenario(),
            Source::Loaded(l) => {
                let s = &l.sim.scenario;
                Scenario {
                    duration: s.duration,
                    q1: &s.q1,
                    dq1: &s.dq1,
                    x1: &s.x1,
                    x2: &s.x2,
                    reference: &s.reference,
                }
            }
        }
    }

    /// The scenario's reference at `t` into `out` (parts of N entries).
    pub fn reference(&self, t: f64, out: &mut ReferenceSample<&mut [f64]>) -> Result<(), Error> {
        match self {
            Source::Compiled(a) => a.reference(t, out),
            Source::Loaded(l) => {
                let r = l.sim.reference(t);
                let n = l.sim.plant.n();
                let parts = [
                    (&mut *out.q1d, &r.q1d),
                    (&mut *out.q1d_dot, &r.q1d_dot),
                    (&mut *out.q1d_ddot, &r.q1d_ddot),
                    (&mut *out.q1d_d3, &r.q1d_d3),
                    (&mut *out.q1d_d4, &r.q1d_d4),
                ];
                for (dst, src) in parts {
                    if dst.len() != n || src.len() != n {
                        return Err(Error::Length {
                            what: "reference",
                            found: dst.len(),
                            expected: n,
                        });
                    }
                    dst.copy_from_slice(src);
                }
                Ok(())
            }
        }
    }

    /// Checks `s` has `expected` entries.
    fn check(what: &'static str, s: &[f64], expected: usize) -> Result<(), Error> {
        if s.len() == expected {
            Ok(())
        } else {
            Err(Error::Length {
                what,
                found: s.len(),
                expected,
            })
        }
    }

    /// D(q1), row-major N×N (eq 1).
    pub fn inertia(&self, q1: &[f64], out: &mut [f64]) -> Result<(), Error> {
        match self {
            Source::Compiled(a) => a.inertia(q1, out),
            Source::Loaded(l) => {
                let n = l.sim.plant.n();
                Self::check("q1", q1, n)?;
                Self::check("out", out, n * n)?;
                l.sim.plant.inertia(q1, out);
                Ok(())
            }
        }
    }

    /// C(q1, q̇1), row-major N×N, Christoffel form (eq 1).
    pub fn coriolis(&self, q1: &[f64], dq1: &[f64], out: &mut [f64]) -> Result<(), Error> {
        match self {
            Source::Compiled(a) => a.coriolis(q1, dq1, out),
            Source::Loaded(l) => {
                let n = l.sim.plant.n();
                Self::check("q1", q1, n)?;
                Self::check("dq1", dq1, n)?;
                Self::check("out", out, n * n)?;
                l.sim.plant.coriolis(q1, dq1, out);
                Ok(())
            }
        }
    }

    /// g(q1) (eq 1).
    pub fn gravity(&self, q1: &[f64], out: &mut [f64]) -> Result<(), Error> {
        match self {
            Source::Compiled(a) => a.gravity(q1, out),
            Source::Loaded(l) => {
                let n = l.sim.plant.n();
                Self::check("q1", q1, n)?;
                Self::check("out", out, n)?;
                l.sim.plant.gravity(q1, out);
                Ok(())
            }
        }
    }

    /// The model's controller with the file's gains, torque limits and
    /// drive, observers zero: the compiled `fjctrl::Controller`, or a
    /// [`LawController`] on the interpreted law.
    pub fn controller(&self) -> Result<Box<dyn ArmController>, Error> {
        match self {
            Source::Compiled(a) => a.controller(None),
            Source::Loaded(l) => {
                let settings = ControllerSettings {
                    torque_limits: l.sim.torque_limits.clone(),
                    drive: l.sim.drive.clone(),
                    ..ControllerSettings::new(l.sim.gains.clone())
                };
                Ok(Box::new(LawController::new(
                    Arc::clone(&l.sim.law),
                    &settings,
                )))
            }
        }
    }

    /// The simulator's model.
    pub fn sim_model(&self) -> Option<SimModel> {
        match self {
            Source::Compiled(a) => fjsim::compiled::model(a.name()),
            Source::Loaded(l) => Some(l.sim.clone()),
        }
    }
}

/// A model fj can control and simulate: `fj.Model(name)` for one compiled
/// into the module (a name from `fj.models()`), `fj.Model.load(path)` for
/// a model file that is not, its law and arm evaluated from fj's
/// expression graph (the same numbers as compiled code, slower). Pass it
/// to `fj.Controller` or `fj.simulate` wherever a model name goes.
#[pyclass(name = "Model", module = "fj", frozen)]
pub struct PyModel {
    pub(crate) source: Source,
}

#[pymethods]
impl PyModel {
    /// The compiled model `name` (one of `fj.models()`).
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        Ok(PyModel {
            source: Source::compiled(name)?,
        })
    }

    /// Loads, checks and builds the model file at `path` (any model file
    /// `fj check` accepts, e.g. a copy of models/panda.toml): its law and
    /// arm are evaluated from the generator's graph. Raises
    /// fj.ModelFileError (an fj.InputError, a ValueError) with the
    /// generator's message at file:line:col when the file cannot be read
    /// or fails a check.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let shown = path.display().to_string();
        let built = py.detach(|| {
            Pipeline::from_file(&path).map(|p| {
                let position_limits = p.model.limits.as_ref().map(|l| {
                    l.lower
                        .iter()
                        .copied()
                        .zip(l.upper.iter().copied())
                        .collect()
                });
                let sim = fjsim::interpreted::from_pipeline(&p);
                (sim, position_limits)
            })
        });
        let (sim, position_limits) = built.map_err(|e| ModelFileError::new_err(e.to_string()))?;
        Ok(PyModel {
            source: Source::Loaded(Arc::new(Loaded {
                sim,
                path: shown,
                position_limits,
            })),
        })
    }

    /// The model's name (the file's `name`).
    #[getter]
    fn name(&self) -> &str {
        self.source.name()
    }

    /// Number of joints.
    #[getter]
    fn n(&self) -> usize {
        self.source.joints()
    }

    /// True when the model was loaded from a file and is evaluated from
    /// the graph; False when it is compiled in.
    #[getter]
    fn interpreted(&self) -> bool {
        matches!(self.source, Source::Loaded(_))
    }

    /// The file a loaded model came from, or None for a compiled one.
    #[getter]
    fn path(&self) -> Option<&str> {
        match &self.source {
            Source::Compiled(_) => None,
            Source::Loaded(l) => Some(&l.path),
        }
    }

    fn __repr__(&self) -> String {
        match &self.source {
            Source::Compiled(a) => format!("fj.Model({:?})", a.name()),
            Source::Loaded(l) => format!("fj.Model.load({:?})", l.path),
        }
    }
}
