//! From a validated model file to an [`Arm`] on the graph.

use rustc_hash::FxHashMap as HashMap;

use super::{Arm, CoriolisSource, christoffel, dq_name, q_name};
use crate::model::expr::{BinOp, Expr, ExprKind};
use crate::model::{Model, ModelErrors, SrcExpr};
use crate::sym::{Graph, Id};

/// Name of the graph symbol of a physical parameter (kept apart from the
/// law's symbols: a parameter may be called `l1` or `kd`).
pub fn param_name(name: &str) -> String {
    format!("param.{name}")
}

struct Lowerer<'g> {
    g: &'g mut Graph,
    names: HashMap<String, Id>,
}

impl Lowerer<'_> {
    fn lower(&mut self, e: &Expr) -> Result<Id, String> {
        Ok(match &e.kind {
            ExprKind::Num(v) => self.g.num(*v),
            ExprKind::Ident(n) if n == "pi" => self.g.num(std::f64::consts::PI),
            ExprKind::Ident(n) => *self
                .names
                .get(n)
                .ok_or_else(|| format!("unknown symbol `{n}`"))?,
            ExprKind::Neg(a) => {
                let a = self.lower(a)?;
                self.g.neg(a)
            }
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (self.lower(a)?, self.lower(b)?);
                match op {
                    BinOp::Add => self.g.add(a, b),
                    BinOp::Sub => self.g.sub(a, b),
                    BinOp::Mul => self.g.mul(a, b),
                    BinOp::Div => self.g.div(a, b),
                    BinOp::Pow => self.g.pow(a, b),
                }
            }
            ExprKind::Call { func, arg, .. } => {
                let a = self.lower(arg)?;
                self.g.func(*func, a)
            }
        })
    }
}

/// Builds the arm of a model on `g`: D, g and C (given, or derived by
/// Christoffel symbols), with the physical parameters as symbols.
/// Does not run the physical checks; see [`super::check_arm`].
pub fn lower_model(g: &mut Graph, model: &Model) -> Result<Arm, ModelErrors> {
    let n = model.n;
    let q: Vec<Id> = (0..n).map(|i| g.symbol(&q_name(i))).collect();
    let dq: Vec<Id> = (0..n).map(|i| g.symbol(&dq_name(i))).collect();
    let mut names: HashMap<String, Id> = HashMap::default();
    let mut params = Vec::new();
    for (name, v) in &model.parameters {
        let s = g.symbol(&param_name(name));
        names.insert(name.to_string(), s);
        params.push((name.to_string(), s, *v));
    }
    for i in 0..n {
        names.insert(format!("q{}", i + 1), q[i]);
        names.insert(format!("dq{}", i + 1), dq[i]);
    }
    let mut lw = Lowerer { g, names };
    let mut errors = Vec::new();
    let mut one = |lw: &mut Lowerer, s: &SrcExpr| -> Id {
        match lw.lower(&s.expr) {
            Ok(id) => id,
            Err(msg) => {
                // The model layer resolves every name; reaching this is a bug
                // there, reported rather than panicking.
                errors.push(model.error(s.span.clone(), msg, "here"));
                lw.g.num(f64::NAN)
            }
        }
    };
    let (inertia, gravity) = match &model.chain {
        Some(chain) => super::lagrangian::chain_dynamics(lw.g, chain, &q),
        None => (
            model
                .inertia
                .iter()
                .map(|row| row.iter().map(|s| one(&mut lw, s)).collect())
                .collect(),
            model.gravity.iter().map(|s| one(&mut lw, s)).collect(),
        ),
    };
    let given_c: Option<Vec<Vec<Id>>> = model.coriolis.as_ref().map(|c| {
        c.iter()
            .map(|row| row.iter().map(|s| one(&mut lw, s)).collect())
            .collect()
    });
    if !errors.is_empty() {
        return Err(ModelErrors::new(errors));
    }
    let g = lw.g;
    let (coriolis, coriolis_source) = match given_c {
        Some(c) => (c, CoriolisSource::Given),
        None => (
            christoffel(g, &inertia, &q, &dq),
            CoriolisSource::Christoffel,
        ),
    };
    let values = |v: &[crate::model::ConstExpr]| v.iter().map(|c| c.value).collect::<Vec<f64>>();
    Ok(Arm {
        name: model.name.clone(),
        n,
        q,
        dq,
        inertia,
        coriolis,
        coriolis_source,
        gravity,
        stiffness: values(&model.stiffness),
        actuator_inertia: values(&model.actuator_inertia),
        actuator_damping: values(&model.actuator_damping),
        params,
        chain: model.chain.clone(),
        // A chain whose file does not say is built both ways by the
        // pipeline, which keeps the smaller; Lagrangian until then.
        formulation: model
            .options
            .formulation
            .unwrap_or(crate::model::Formulation::Lagrangian),
        limits: model.limits.as_ref().map(|l| {
            l.lower
                .iter()
                .copied()
                .zip(l.upper.iter().copied())
                .collect()
        }),
    })
}
