//! A run's drive ([`fjcore::Drive`]) from the model file's `[drive]` and a
//! user's changes (the command line's `--delay`, `--friction`, Python's
//! keyword arguments), and what the controller is told of it.

use fjcore::{DEFAULT_FRICTION_VELOCITY, DRIVE_FRICTION_NAMES, Drive};
use fjctrl::drive::Compensation;

use super::SimConfig;
use super::error::SimError;

/// One change to a drive.
#[derive(Clone, Debug, PartialEq)]
pub enum DriveSetting {
    /// Actuation delay, control periods.
    Delay(f64),
    /// Measurement delay, control periods.
    MeasurementDelay(f64),
    /// A friction field ([`DRIVE_FRICTION_NAMES`]): one value for every
    /// joint or one per joint.
    Friction {
        /// `motor_coulomb`, `link_coulomb` or `link_viscous`.
        name: String,
        /// One value, or one per joint.
        values: Vec<f64>,
    },
    /// The regularisation velocity of the Coulomb terms, rad/s.
    FrictionVelocity(f64),
}

/// An ideal drive of n joints: no delay, no friction.
pub fn ideal(n: usize) -> Drive<Vec<f64>> {
    Drive {
        delay: 0.0,
        measurement_delay: 0.0,
        motor_coulomb: vec![0.0; n],
        link_coulomb: vec![0.0; n],
        link_viscous: vec![0.0; n],
        friction_velocity: DEFAULT_FRICTION_VELOCITY,
    }
}

/// `base` (ideal when `None`) with `settings` applied in order, checked;
/// `None` when no base and no setting.
///
/// # Errors
/// An unknown friction name, a wrong number of values, or a drive that
/// does not validate ([`SimError::BadConfig`]).
pub fn with_settings(
    base: Option<&Drive<Vec<f64>>>,
    n: usize,
    settings: &[DriveSetting],
) -> Result<Option<Drive<Vec<f64>>>, SimError> {
    if base.is_none() && settings.is_empty() {
        return Ok(None);
    }
    let mut d = base.cloned().unwrap_or_else(|| ideal(n));
    for s in settings {
        match s {
            DriveSetting::Delay(v) => d.delay = *v,
            DriveSetting::MeasurementDelay(v) => d.measurement_delay = *v,
            DriveSetting::FrictionVelocity(v) => d.friction_velocity = *v,
            DriveSetting::Friction { name, values } => {
                let field = match name.as_str() {
                    "motor_coulomb" => &mut d.motor_coulomb,
                    "link_coulomb" => &mut d.link_coulomb,
                    "link_viscous" => &mut d.link_viscous,
                    other => {
                        return Err(SimError::BadConfig(format!(
                            "unknown friction `{other}` (known: {}, friction_velocity)",
                            DRIVE_FRICTION_NAMES.join(", ")
                        )));
                    }
                };
                *field = match values.len() {
                    1 => vec![values[0]; n],
                    k if k == n => values.clone(),
                    k => {
                        return Err(SimError::BadConfig(format!(
                            "friction {name}: {k} values, need 1 or one per joint ({n})"
                        )));
                    }
                };
            }
        }
    }
    d.validate(n)
        .map_err(|e| SimError::BadConfig(e.to_string()))?;
    Ok(Some(d))
}

/// What the controller is told of its drive, and does about it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CompensationMode {
    /// It knows the drive: observers fed the acting torque, the law
    /// evaluated at the state predicted one loop delay ahead.
    #[default]
    Predict,
    /// It knows the drive: observers fed the acting torque, no prediction.
    Observer,
    /// It assumes an ideal drive (what a controller that knows nothing of
    /// its drive does).
    None,
}

/// Sets what `cfg`'s controller knows of its drive ([`SimConfig::drive`]
/// must be set first) and whether it adds the friction feed-forward.
pub fn set_compensation(cfg: &mut SimConfig, n: usize, mode: CompensationMode, feedforward: bool) {
    cfg.controller_drive = match mode {
        CompensationMode::None => Some(ideal(n)),
        CompensationMode::Predict | CompensationMode::Observer => None,
    };
    cfg.compensation = Compensation {
        predict: mode == CompensationMode::Predict,
        friction_feedforward: feedforward,
    };
}

/// What a drive's friction costs a gain set: the scenario simulated at a
/// rate with the drive as it is and with its friction taken out (delays
/// kept), the controller told the drive.
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionCost {
    /// Rate, Hz.
    pub rate_hz: f64,
    /// Second-half max |e1_i| per joint without friction, rad.
    pub without: Vec<f64>,
    /// The same with the drive's friction.
    pub with: Vec<f64>,
    /// Whether the controller added its friction feed-forward.
    pub feedforward: bool,
}

impl FrictionCost {
    /// The largest of [`FrictionCost::without`], rad.
    pub fn without_max(&self) -> f64 {
        self.without.iter().copied().fold(0.0, f64::max)
    }
    /// The largest of [`FrictionCost::with`], rad.
    pub fn with_max(&self) -> f64 {
        self.with.iter().copied().fold(0.0, f64::max)
    }
}

impl std::fmt::Display for FrictionCost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "friction, simulated at {} Hz over the scenario (controller told the drive, feed-forward {}):",
            self.rate_hz,
            if self.feedforward { "on" } else { "off" }
        )?;
        writeln!(f, "  {:>8} {:>14} {:>14}", "joint", "without", "with")?;
        for (i, (a, b)) in self.without.iter().zip(&self.with).enumerate() {
            writeln!(f, "  {:>8} {a:>14.4e} {b:>14.4e}", i + 1)?;
        }
        write!(
            f,
            "  second-half max |e1_i|: {:.4e} rad without friction, {:.4e} rad with",
            self.without_max(),
            self.with_max()
        )
    }
}

/// The [`FrictionCost`] of `drive` for `gains` at `rate_hz`.
///
/// # Errors
/// A run that cannot be simulated or diverges.
pub fn friction_cost(
    model: &super::SimModel,
    gains: &super::Gains,
    drive: &Drive<Vec<f64>>,
    rate_hz: f64,
    compensation: Compensation,
) -> Result<FrictionCost, SimError> {
    let n = model.plant.n();
    let run = |d: Drive<Vec<f64>>| -> Result<Vec<f64>, SimError> {
        let mut cfg = SimConfig::new(model);
        cfg.mode = super::Mode::Sampled { rate_hz };
        cfg.gains = gains.clone();
        cfg.drive = Some(d);
        cfg.controller_drive = None;
        cfg.compensation = compensation;
        let tr = super::simulate(model, &mut cfg)?;
        Ok(super::Summary::of(&tr).max_e1_second_half_joint)
    };
    let frictionless = Drive {
        motor_coulomb: vec![0.0; n],
        link_coulomb: vec![0.0; n],
        link_viscous: vec![0.0; n],
        ..drive.clone()
    };
    Ok(FrictionCost {
        rate_hz,
        without: run(frictionless)?,
        with: run(drive.clone())?,
        feedforward: compensation.friction_feedforward,
    })
}

/// One line on a drive: its delays and friction.
pub fn describe(d: &Drive<Vec<f64>>) -> String {
    let mut parts = vec![format!(
        "delay {} + measurement delay {} periods",
        d.delay, d.measurement_delay
    )];
    for (name, v) in d.friction_fields() {
        if v.iter().any(|x| *x != 0.0) {
            let unit = if name == "link_viscous" {
                "N·m·s/rad"
            } else {
                "N·m"
            };
            parts.push(format!("{name} {v:?} {unit}"));
        }
    }
    if !d.is_frictionless() {
        parts.push(format!(
            "Coulomb regularised over {} rad/s",
            d.friction_velocity
        ));
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_apply_in_order_and_bad_ones_say_what() {
        assert_eq!(with_settings(None, 2, &[]), Ok(None));
        let d = with_settings(
            None,
            2,
            &[
                DriveSetting::Delay(1.5),
                DriveSetting::Friction {
                    name: "motor_coulomb".into(),
                    values: vec![0.5],
                },
                DriveSetting::Friction {
                    name: "link_viscous".into(),
                    values: vec![0.1, 0.2],
                },
            ],
        )
        .unwrap()
        .unwrap();
        assert_eq!(d.delay, 1.5);
        assert_eq!(d.motor_coulomb, vec![0.5, 0.5]);
        assert_eq!(d.link_viscous, vec![0.1, 0.2]);
        let e = with_settings(
            Some(&d),
            2,
            &[DriveSetting::Friction {
                name: "stiction".into(),
                values: vec![1.0],
            }],
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown friction `stiction`"), "{e}");
        let e = with_settings(Some(&d), 2, &[DriveSetting::Delay(-1.0)]).unwrap_err();
        assert!(e.to_string().contains("delay is -1"), "{e}");
        let e = with_settings(
            None,
            3,
            &[DriveSetting::Friction {
                name: "link_coulomb".into(),
                values: vec![1.0, 2.0],
            }],
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("2 values, need 1 or one per joint (3)"),
            "{e}"
        );
    }
}
