//! What [`super::identify`] says about its estimates: the notes on what
//! the data could not separate, and the printed table.

use std::fmt;

use super::{Estimate, Identification, JointIdentification};

/// A parameter the data determines to worse than this relative standard
/// error is reported as not separated.
pub const LOOSE: f64 = 0.1;

/// A deflection column whose filtered noise is more than this fraction of
/// its mean square leaves K unresolved.
pub const DEFLECTION_NOISE: f64 = 0.05;

impl JointIdentification {
    /// Whether the data determines K, J and B (in that order): a positive
    /// value with a relative standard error at most [`super::LOOSE`], and for K a
    /// deflection above the noise ([`super::DEFLECTION_NOISE`]). `fj identify
    /// --write` keeps the model file's value of one that is not.
    pub fn resolved(&self) -> [bool; 3] {
        [
            self.written_stiffness().is_some(),
            determined(self.actuator_inertia),
            determined(self.actuator_damping),
        ]
    }

    /// The K `fj identify --write` writes, and whether it is the link
    /// equation's: the motor equation's where the data determines it
    /// (needing neither D nor g); where only the deflection's noise leaves
    /// it unresolved, the link equation's if that is determined (it needs
    /// the model's D, C, g, but takes the deflection as its target, so the
    /// noise costs it precision, not bias); else none (the file's value is
    /// kept).
    pub fn written_stiffness(&self) -> Option<(Estimate, bool)> {
        if determined(self.stiffness) && self.deflection_noise <= DEFLECTION_NOISE {
            Some((self.stiffness, false))
        } else if determined(self.stiffness_link) {
            Some((self.stiffness_link, true))
        } else {
            None
        }
    }
}

/// A positive value with a relative standard error at most [`LOOSE`].
fn determined(e: Estimate) -> bool {
    e.value > 0.0 && e.relative_error() <= LOOSE
}

/// The notes on one joint's estimates: parameters the data cannot
/// separate, saturated rows, the two K that disagree.
pub(super) fn notes(j: &JointIdentification, saturated: usize, samples: usize) -> Vec<String> {
    let mut notes = Vec::new();
    for (name, e) in [
        ("K", j.stiffness),
        ("J", j.actuator_inertia),
        ("B", j.actuator_damping),
    ] {
        if e.value.is_nan() || e.value <= 0.0 || e.relative_error() > LOOSE {
            notes.push(format!(
                "{name} = {} ± {}: the data cannot separate it (too little motion at the \
                 frequencies that show it, or its column is nearly another's)",
                sig(e.value),
                sig(e.std_error)
            ));
        }
    }
    if j.deflection_noise > DEFLECTION_NOISE {
        let then = match j.written_stiffness() {
            Some((k, true)) => format!(
                "; the link equation's K = {} ± {} is written instead (it relies on the \
                 model's D, C and g)",
                sig(k.value),
                sig(k.std_error)
            ),
            _ => String::new(),
        };
        notes.push(format!(
            "K: the spring's deflection x1 − q1 is small next to the readings' noise (noise {:.0} % \
             of its mean square after filtering): the motor equation's K is corrected for it, but \
             cannot be trusted to better than that (excite the joint harder, or finer \
             encoders){then}",
            100.0 * j.deflection_noise
        ));
    }
    for (name, e) in [
        ("motor Coulomb friction", j.motor_coulomb),
        ("link Coulomb friction", j.link_coulomb),
        ("link viscous friction", j.link_viscous),
    ] {
        if e.value.abs() < 2.0 * e.std_error {
            notes.push(format!(
                "{name} {} ± {}: not distinguishable from 0",
                sig(e.value),
                sig(e.std_error)
            ));
        }
    }
    if saturated * 200 > samples {
        notes.push(format!(
            "u at its torque limit at {saturated} of {samples} samples: if the drive clipped, \
             the torque sent is not the torque applied there and the estimates are biased"
        ));
    }
    let (a, b) = (j.stiffness, j.stiffness_link);
    let spread = (a.std_error.powi(2) + b.std_error.powi(2)).sqrt();
    if (a.value - b.value).abs() > 3.0 * spread && (a.value - b.value).abs() > 0.03 * a.value {
        notes.push(format!(
            "the link equation's K = {} differs from the motor equation's by {:.1} %: the \
             model's D or g is off (the motor equation needs neither)",
            sig(b.value),
            100.0 * (b.value - a.value) / a.value
        ));
    }
    notes
}

/// Four significant digits.
pub(crate) fn sig(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10().floor();
    if (-3.0..5.0).contains(&e) {
        let decimals = (3.0 - e).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

fn pm(e: Estimate) -> String {
    format!("{} ± {}", sig(e.value), sig(e.std_error))
}

impl fmt::Display for Identification {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} samples at {} Hz; zero-phase Gaussian smoothing, σ = {} samples ({} ms), {} regression rows per joint",
            self.samples,
            sig(self.rate_hz),
            sig(self.sigma),
            sig(1e3 * self.sigma / self.rate_hz),
            self.rows
        )?;
        writeln!(
            f,
            "actuation delay: {} control periods ({} ms), the best fit over 0..{} periods in steps of {}",
            sig(self.delay),
            sig(1e3 * self.delay / self.rate_hz),
            sig(self.delay_curve.last().map_or(0.0, |d| d.0)),
            sig(self.delay_curve.get(1).map_or(0.0, |d| d.0))
        )?;
        for (i, j) in self.joints.iter().enumerate() {
            writeln!(f, "\njoint {} (index {i}):", i + 1)?;
            let (a, b) = (j.stiffness, j.stiffness_link);
            writeln!(
                f,
                "  K  = {} N·m/rad (motor equation); link equation {} ({:+.2} %)",
                pm(a),
                pm(b),
                100.0 * (b.value - a.value) / a.value
            )?;
            writeln!(f, "  J  = {} kg·m²", pm(j.actuator_inertia))?;
            writeln!(f, "  B  = {} N·m·s/rad", pm(j.actuator_damping))?;
            writeln!(f, "  motor Coulomb friction {} N·m", pm(j.motor_coulomb))?;
            writeln!(
                f,
                "  link friction: Coulomb {} N·m, viscous {} N·m·s/rad",
                pm(j.link_coulomb),
                pm(j.link_viscous)
            )?;
            writeln!(
                f,
                "  residual: motor {} of {} N·m RMS, link {} of {} N·m RMS; this joint alone fits a delay of {} periods",
                sig(j.motor_residual.0),
                sig(j.motor_residual.1),
                sig(j.link_residual.0),
                sig(j.link_residual.1),
                sig(j.delay)
            )?;
            for n in &j.notes {
                writeln!(f, "  note: {n}")?;
            }
        }
        Ok(())
    }
}
