//! What the generator made of a model, as values that print themselves:
//! [`stats`] for `fj stats` (graph sizes, operation counts per emitted
//! function, emitted lines, times) and [`ChecksPassed`], the first lines of
//! `fj check`.

use std::fmt;
use std::path::Path;
use std::time::{Duration, Instant};

use fjgen::dynamics::CoriolisSource;
use fjgen::generate::{FormulationChoice, Options, Pipeline};
use fjgen::model::Formulation;
use fjgen::model::chain::{ChainSource, Convention};
use fjgen::sym::OpCounts;

/// Whether the explicit n×n partials of α1 and α2 were built and emitted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Partials {
    /// Built on the graph and emitted.
    Emitted,
    /// Built on the graph (the model file leaves the choice out), then left
    /// out of the module because they are large
    /// ([`fjgen::generate::AUTO_PARTIALS_MAX_OPS`]).
    BuiltNotEmitted,
    /// Not built (`[options] explicit_partials = false`).
    Off,
}

/// `fj stats MODEL`: the pipeline's sizes and times for one model file.
#[derive(Clone, Debug)]
pub struct Stats {
    /// The model's name.
    pub model: String,
    /// Its joint count.
    pub joints: usize,
    /// Where D and g come from: `None` for expressions written in the model
    /// file, else the chain's source and joint count.
    pub chain: Option<(ChainSource, usize)>,
    /// For a URDF, what fj did with it ([`fjgen::model::Model::urdf_report`]).
    pub urdf: Vec<String>,
    /// How α1's `D a + C v1 + g` is built.
    pub formulation: Formulation,
    /// Why that formulation.
    pub formulation_choice: FormulationChoice,
    /// Graph nodes once the law is built.
    pub law_nodes: usize,
    /// Graph nodes once everything for the module is built, the explicit
    /// partials included when they were built (emission works on copies
    /// and adds none).
    pub graph_nodes: usize,
    /// What happened to the explicit partials.
    pub partials: Partials,
    /// Nodes in the cone of the control path (u, ṗ1, ṗ2 and v).
    pub control_nodes: usize,
    /// The control path's operations as built on the graph.
    pub control_built: OpCounts,
    /// The same after the emission passes (shared sums, common pairs).
    pub control_emitted: OpCounts,
    /// Lines of the emitted module.
    pub emitted_lines: usize,
    /// Per emitted function: name, lets, operations.
    pub functions: Vec<(String, usize, OpCounts)>,
    /// Loading, checking and building the law.
    pub law_time: Duration,
    /// Emitting the module.
    pub emit_time: Duration,
}

/// Loads, checks and emits the model file at `path` with the default
/// options, measuring each stage.
pub fn stats(path: &Path) -> Result<Stats, fjgen::generate::Error> {
    let t0 = Instant::now();
    let mut p = Pipeline::from_file(path)?;
    let law_time = t0.elapsed();
    let control = p.control_outputs();
    let law_nodes = p.graph.len();
    let control_nodes = p.graph.cone(&control).len();
    let t1 = Instant::now();
    let g = p.emit(&Options::default())?;
    let emit_time = t1.elapsed();
    let (dag, shared) = p.emitted_control_path();
    let partials = if g.explicit_partials {
        Partials::Emitted
    } else if g.graph_nodes > law_nodes {
        Partials::BuiltNotEmitted
    } else {
        Partials::Off
    };
    Ok(Stats {
        model: p.model.name.clone(),
        joints: p.model.n,
        chain: p
            .model
            .chain
            .as_ref()
            .map(|c| (c.source.clone(), c.joints.len())),
        urdf: p.model.urdf_report(),
        formulation: p.arm.formulation,
        formulation_choice: p.formulation,
        law_nodes,
        graph_nodes: g.graph_nodes,
        partials,
        control_nodes,
        control_built: p.graph.op_counts(&control),
        control_emitted: dag.op_counts(&shared),
        emitted_lines: g.code.lines().count(),
        functions: g.functions,
        law_time,
        emit_time,
    })
}

impl fmt::Display for Stats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "model {} ({} joints)", self.model, self.joints)?;
        match &self.chain {
            None => writeln!(f, "arm: D, g (and C) as written in the model file")?,
            Some((source, joints)) => {
                let source = match source {
                    ChainSource::Dh(Convention::Standard) => "standard DH".to_owned(),
                    ChainSource::Dh(Convention::Modified) => "modified DH".to_owned(),
                    ChainSource::Urdf { path } => format!("URDF {path}"),
                };
                writeln!(
                    f,
                    "arm: D, g from the kinematic chain ({source}, {joints} joints), C by Christoffel"
                )?;
            }
        }
        for line in &self.urdf {
            writeln!(f, "  {line}")?;
        }
        writeln!(
            f,
            "law: alpha1's D a + C v1 + g {} ({}: {})",
            match self.formulation {
                Formulation::Lagrangian => "from the D, C, g matrices",
                Formulation::Recursive => "by recursive Newton-Euler, both velocities in one pass",
            },
            self.formulation.as_str(),
            self.formulation_choice
        )?;
        match self.partials {
            Partials::Emitted => writeln!(
                f,
                "graph: {} nodes after the law, {} with the explicit partials (emitted)",
                self.law_nodes, self.graph_nodes
            )?,
            Partials::BuiltNotEmitted => writeln!(
                f,
                "graph: {} nodes after the law, {} with the explicit partials (built, not emitted: over {} operations)",
                self.law_nodes,
                self.graph_nodes,
                fjgen::generate::AUTO_PARTIALS_MAX_OPS
            )?,
            Partials::Off => writeln!(
                f,
                "graph: {} nodes after the law (explicit partials off)",
                self.law_nodes
            )?,
        }
        writeln!(
            f,
            "control path ({}): {} nodes",
            fjcore::OUTPUT_NAMES.join(", "),
            self.control_nodes
        )?;
        writeln!(f, "  as built:                    {}", self.control_built)?;
        writeln!(
            f,
            "  as emitted (shared sums, common pairs): {}",
            self.control_emitted
        )?;
        writeln!(f, "emitted: {} lines", self.emitted_lines)?;
        writeln!(
            f,
            "{:<20} {:>6} {:>8}  operations",
            "function", "lets", "ops"
        )?;
        for (name, lets, ops) in &self.functions {
            writeln!(f, "{name:<20} {lets:>6} {:>8}  {ops}", ops.total())?;
        }
        writeln!(
            f,
            "time: load+check+law {:.1} ms, emit {:.1} ms",
            self.law_time.as_secs_f64() * 1e3,
            self.emit_time.as_secs_f64() * 1e3
        )
    }
}

/// What `fj check` says before its gain analysis: every model check passed,
/// how C was obtained and, for a URDF, what fj did with it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChecksPassed {
    /// The model's name.
    pub model: String,
    /// Its joint count.
    pub joints: usize,
    /// Configurations at which D was found symmetric and positive definite.
    pub samples: usize,
    /// Where C came from.
    pub coriolis: CoriolisSource,
    /// For a URDF, the merges and limits ([`fjgen::model::Model::urdf_report`]).
    pub urdf: Vec<String>,
}

impl ChecksPassed {
    /// The checks a built pipeline has passed (building it ran them).
    pub fn of(p: &Pipeline) -> ChecksPassed {
        ChecksPassed {
            model: p.model.name.clone(),
            joints: p.model.n,
            samples: fjgen::dynamics::SAMPLES,
            coriolis: p.arm.coriolis_source,
            urdf: p.model.urdf_report(),
        }
    }
}

impl fmt::Display for ChecksPassed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {} joints, all checks passed (D symmetric and positive definite at {} sampled configurations, C {})",
            self.model,
            self.joints,
            self.samples,
            match self.coriolis {
                CoriolisSource::Given => "given and of Christoffel form",
                CoriolisSource::Christoffel => "derived by Christoffel symbols",
            }
        )?;
        for line in &self.urdf {
            writeln!(f, "{line}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.toml"))
    }

    #[test]
    fn stats_say_what_the_graph_holds() {
        let s = stats(&model("one_link")).unwrap();
        assert_eq!((s.model.as_str(), s.joints), ("one_link", 1));
        assert_eq!(s.partials, Partials::Emitted);
        assert!(s.graph_nodes > s.law_nodes);
        assert!(s.control_emitted.total() <= s.control_built.total());
        let text = s.to_string();
        assert!(
            text.contains(&format!(
                "graph: {} nodes after the law, {} with the explicit partials (emitted)",
                s.law_nodes, s.graph_nodes
            )),
            "{text}"
        );
        assert!(text.contains("arm: D, g (and C) as written in the model file"));
        for (name, _, _) in &s.functions {
            assert!(
                text.contains(&format!("\n{name} ")),
                "{name} missing:\n{text}"
            );
        }
        let off = Stats {
            partials: Partials::Off,
            graph_nodes: s.law_nodes,
            ..s
        };
        assert!(
            off.to_string()
                .contains("nodes after the law (explicit partials off)")
        );
    }

    #[test]
    fn checks_passed_names_the_coriolis_source() {
        let p = Pipeline::from_file(&model("two_link")).unwrap();
        let text = ChecksPassed::of(&p).to_string();
        assert!(
            text.starts_with("two_link: 2 joints, all checks passed (D symmetric and positive definite at 256 sampled configurations, C given and of Christoffel form)\n"),
            "{text}"
        );
    }
}
