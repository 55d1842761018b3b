//! Models that are not compiled in: the law and the arm evaluated from the
//! generator's own graph ([`fjgen::sym::Tape`]). Slower than compiled code,
//! but lets a user try a model file before adding it to `models/`.

use std::path::Path;
use std::sync::Arc;

use fjcore::LawInputs;
use fjgen::generate::{Error, Pipeline};
use fjgen::sym::{Id, Tape};

use super::{Gains, Inputs, Law, Output, Plant, SimModel};

/// Where each law input lives in the graph's symbol table: the law's own
/// input and gain symbols, and the link velocities C reads.
#[derive(Clone, Debug)]
struct Slots {
    inputs: LawInputs<Vec<usize>>,
    gains: fjcore::Gains<Vec<usize>>,
    /// symbol index of dq1_i (for C), per joint
    dq: Vec<usize>,
    symbols: usize,
}

impl Slots {
    fn new(p: &Pipeline) -> Slots {
        let g = &p.graph;
        let slot = |id: &Id| g.symbol_of(*id).expect("a law input is a symbol") as usize;
        Slots {
            inputs: p.law.inputs.clone().map(|v| v.iter().map(slot).collect()),
            gains: p.law.gains.clone().map(|v| v.iter().map(slot).collect()),
            dq: p.law.dq1.iter().map(slot).collect(),
            symbols: g.symbol_count(),
        }
    }

    fn values(&self, x: &Inputs, gains: &Gains) -> Vec<f64> {
        let mut v = vec![0.0; self.symbols];
        for ((_, slots), (_, values)) in self.inputs.fields().into_iter().zip(x.fields()) {
            for (i, &s) in slots.iter().enumerate() {
                v[s] = values.get(i).copied().unwrap_or(f64::NAN);
            }
        }
        let given = gains.as_ref::<[f64]>().to_array();
        for (slots, values) in self
            .gains
            .as_ref::<[usize]>()
            .to_array()
            .into_iter()
            .zip(given)
        {
            for (i, &s) in slots.iter().enumerate() {
                v[s] = values.get(i).copied().unwrap_or(f64::NAN);
            }
        }
        v
    }
}

struct GraphPlant {
    n: usize,
    inertia: Tape,
    coriolis: Tape,
    gravity: Tape,
    slots: Slots,
    stiffness: Vec<f64>,
    actuator_inertia: Vec<f64>,
    actuator_damping: Vec<f64>,
}

impl GraphPlant {
    fn eval(&self, tape: &Tape, q: &[f64], w: Option<&[f64]>, out: &mut [f64]) {
        let x = Inputs {
            q1: q.to_vec(),
            ..Inputs::default()
        };
        let mut v = self.slots.values(&x, &Gains::default());
        if let Some(w) = w {
            for (&s, &wi) in self.slots.dq.iter().zip(w) {
                v[s] = wi;
            }
        }
        out.copy_from_slice(&tape.eval(&v));
    }
}

impl Plant for GraphPlant {
    fn n(&self) -> usize {
        self.n
    }
    fn inertia(&self, q: &[f64], out: &mut [f64]) {
        self.eval(&self.inertia, q, None, out);
    }
    fn coriolis(&self, q: &[f64], w: &[f64], out: &mut [f64]) {
        self.eval(&self.coriolis, q, Some(w), out);
    }
    fn gravity(&self, q: &[f64], out: &mut [f64]) {
        self.eval(&self.gravity, q, None, out);
    }
    fn stiffness(&self) -> &[f64] {
        &self.stiffness
    }
    fn actuator_inertia(&self) -> &[f64] {
        &self.actuator_inertia
    }
    fn actuator_damping(&self) -> &[f64] {
        &self.actuator_damping
    }
}

struct GraphLaw {
    n: usize,
    /// The model's own plant (never a mismatched one): what the
    /// controller predicts with.
    plant: Arc<dyn Plant>,
    actuator_inertia: Vec<f64>,
    control: Tape,
    slots: Slots,
}

impl Law for GraphLaw {
    fn n(&self) -> usize {
        self.n
    }
    fn control(&self, x: &Inputs, gains: &Gains) -> Output {
        // The tape's outputs are `Pipeline::control_outputs`: n of each
        // output, in `fjcore::OUTPUT_NAMES` order.
        let v = self.control.eval(&self.slots.values(x, gains));
        let n = self.n;
        Output::from_array(std::array::from_fn(|k| {
            v.get(k * n..(k + 1) * n)
                .map_or_else(|| vec![f64::NAN; n], <[f64]>::to_vec)
        }))
    }
    fn actuator_inertia(&self) -> &[f64] {
        &self.actuator_inertia
    }
    fn model_plant(&self) -> Option<Arc<dyn Plant>> {
        Some(Arc::clone(&self.plant))
    }
}

/// Loads, checks and builds the law of a model file, for simulation by
/// graph evaluation.
pub fn from_file(path: &Path) -> Result<SimModel, Error> {
    let p = Pipeline::from_file(path)?;
    Ok(from_pipeline(&p))
}

/// The arm of a pipeline as a plant (D, C, g by graph evaluation; K, J, B):
/// e.g. a payload-carrying variant of a model
/// ([`fjgen::model::Model::with_payload`]) under the original controller.
pub fn plant_from_pipeline(p: &Pipeline) -> Arc<dyn Plant> {
    let n = p.law.n;
    let g = &p.graph;
    let flat = |m: &[Vec<Id>]| m.iter().flatten().copied().collect::<Vec<Id>>();
    Arc::new(GraphPlant {
        n,
        inertia: Tape::new(g, &flat(&p.law.arm.inertia)),
        coriolis: Tape::new(g, &flat(&p.law.arm.coriolis)),
        gravity: Tape::new(g, &p.law.arm.gravity),
        slots: Slots::new(p),
        stiffness: p.law.stiffness.clone(),
        actuator_inertia: p.law.actuator_inertia.clone(),
        actuator_damping: p.law.actuator_damping.clone(),
    })
}

/// A simulation model from an already built pipeline.
pub fn from_pipeline(p: &Pipeline) -> SimModel {
    let n = p.law.n;
    let g = &p.graph;
    let slots = Slots::new(p);
    let m = &p.model;
    let plant = plant_from_pipeline(p);
    let law = GraphLaw {
        n,
        plant: Arc::clone(&plant),
        actuator_inertia: p.law.actuator_inertia.clone(),
        control: Tape::new(g, &p.control_outputs()),
        slots,
    };
    SimModel {
        name: m.name.clone(),
        plant,
        law: Arc::new(law),
        gains: m.gains.clone(),
        scenario: m.scenario.clone(),
        torque_limits: m.torque_limits.clone(),
        drive: m.drive.clone(),
        waypoints: crate::waypoints::WaypointReference::of_scenario(
            n,
            m.waypoints.as_ref().map(|w| w.data.clone()),
        ),
        set_points: None,
        interpreted: true,
    }
}
