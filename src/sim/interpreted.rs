//! Models that are not compiled in: the law and the arm evaluated from the
//! generator's own graph ([`fjgen::sym::Tape`]). Slower than compiled code,
//! but lets a user try a model file before adding it to `models/`.

use std::path::Path;

use fjctrl::Gains;
use fjctrl::reference::JointReference;
use fjgen::generate::{Error, Pipeline};
use fjgen::law::GAIN_NAMES;
use fjgen::model::Reference;
use fjgen::sym::{Graph, Id, Tape};

use super::{Inputs, Law, Output, Plant, Scenario, SimModel};

/// Where each law input lives in the graph's symbol table.
#[derive(Clone, Debug)]
struct Slots {
    /// (input vector index in [`Inputs`] order, joint, symbol index)
    vectors: Vec<(usize, usize, usize)>,
    /// (gain index in [`GAIN_NAMES`] order, symbol index)
    gains: Vec<(usize, usize)>,
    /// symbol index of dq1_i (for C), per joint
    dq: Vec<Option<usize>>,
    symbols: usize,
}

const VECTORS: [&str; 9] = [
    "q1", "x1", "p1", "p2", "q1d", "q1d_dot", "q1d_ddot", "q1d_d3", "q1d_d4",
];

impl Slots {
    fn new(g: &Graph, n: usize) -> Slots {
        let idx = |name: &str| {
            g.find_symbol(name)
                .and_then(|id| g.symbol_of(id))
                .map(|s| s as usize)
        };
        let mut vectors = Vec::new();
        for (v, name) in VECTORS.iter().enumerate() {
            for i in 0..n {
                if let Some(s) = idx(&format!("{name}_{i}")) {
                    vectors.push((v, i, s));
                }
            }
        }
        let gains = GAIN_NAMES
            .iter()
            .enumerate()
            .filter_map(|(k, name)| idx(name).map(|s| (k, s)))
            .collect();
        let dq = (0..n).map(|i| idx(&fjgen::dynamics::dq_name(i))).collect();
        Slots {
            vectors,
            gains,
            dq,
            symbols: g.symbol_count(),
        }
    }

    fn values(&self, x: &Inputs, gains: &Gains) -> Vec<f64> {
        let mut v = vec![0.0; self.symbols];
        let vecs = [
            &x.q1,
            &x.x1,
            &x.p1,
            &x.p2,
            &x.q1d,
            &x.q1d_dot,
            &x.q1d_ddot,
            &x.q1d_d3,
            &x.q1d_d4,
        ];
        for &(k, i, s) in &self.vectors {
            v[s] = vecs[k].get(i).copied().unwrap_or(f64::NAN);
        }
        let gv = [
            gains.lambda1,
            gains.kd,
            gains.l1,
            gains.k1,
            gains.k2,
            gains.l2,
        ];
        for &(k, s) in &self.gains {
            v[s] = gv[k];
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
        let mut v = self.slots.values(
            &x,
            &Gains {
                lambda1: 0.0,
                kd: 0.0,
                l1: 0.0,
                k1: 0.0,
                k2: 0.0,
                l2: 0.0,
            },
        );
        if let Some(w) = w {
            for (i, s) in self.slots.dq.iter().enumerate() {
                if let Some(s) = s {
                    v[*s] = w[i];
                }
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
    actuator_inertia: Vec<f64>,
    control: Tape,
    slots: Slots,
}

impl Law for GraphLaw {
    fn n(&self) -> usize {
        self.n
    }
    fn control(&self, x: &Inputs, gains: &Gains) -> Output {
        let v = self.control.eval(&self.slots.values(x, gains));
        let n = self.n;
        Output {
            u: v[..n].to_vec(),
            p1_dot: v[n..2 * n].to_vec(),
            p2_dot: v[2 * n..3 * n].to_vec(),
            v: v[3 * n..4 * n].to_vec(),
        }
    }
    fn actuator_inertia(&self) -> &[f64] {
        &self.actuator_inertia
    }
}

fn joint_reference(r: &Reference) -> JointReference {
    match *r {
        Reference::Constant { value } => JointReference::Constant { value },
        Reference::Sinusoid {
            amplitude,
            omega,
            phase,
            offset,
        } => JointReference::Sinusoid {
            amplitude,
            omega,
            phase,
            offset,
        },
        Reference::PointToPoint {
            from,
            to,
            start,
            duration,
        } => JointReference::PointToPoint {
            from,
            to,
            start,
            duration,
        },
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
pub fn plant_from_pipeline(p: &Pipeline) -> Box<dyn Plant> {
    let n = p.law.n;
    let g = &p.graph;
    let flat = |m: &[Vec<Id>]| m.iter().flatten().copied().collect::<Vec<Id>>();
    Box::new(GraphPlant {
        n,
        inertia: Tape::new(g, &flat(&p.law.arm.inertia)),
        coriolis: Tape::new(g, &flat(&p.law.arm.coriolis)),
        gravity: Tape::new(g, &p.law.arm.gravity),
        slots: Slots::new(g, n),
        stiffness: p.law.stiffness.clone(),
        actuator_inertia: p.law.actuator_inertia.clone(),
        actuator_damping: p.law.actuator_damping.clone(),
    })
}

/// A simulation model from an already built pipeline.
pub fn from_pipeline(p: &Pipeline) -> SimModel {
    let n = p.law.n;
    let g = &p.graph;
    let slots = Slots::new(g, n);
    let m = &p.model;
    let plant = plant_from_pipeline(p);
    let law = GraphLaw {
        n,
        actuator_inertia: p.law.actuator_inertia.clone(),
        control: Tape::new(g, &p.control_outputs()),
        slots,
    };
    let gl = &m.gains;
    SimModel {
        name: m.name.clone(),
        plant,
        law: Box::new(law),
        gains: Gains {
            lambda1: gl.lambda1,
            kd: gl.kd,
            l1: gl.l1,
            k1: gl.k1,
            k2: gl.k2,
            l2: gl.l2,
        },
        scenario: Scenario {
            duration: m.scenario.duration,
            q1: m.scenario.q1.clone(),
            dq1: m.scenario.dq1.clone(),
            x1: m.scenario.x1.clone(),
            x2: m.scenario.x2.clone(),
            reference: m.scenario.reference.iter().map(joint_reference).collect(),
        },
        torque_limits: m.torque_limits.clone(),
        interpreted: true,
    }
}
