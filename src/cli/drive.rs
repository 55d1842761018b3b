//! The drive options shared by `fj simulate`, `fj mismatch`, `fj check`
//! and `fj tune`: a real drive's delays and friction on top of the model
//! file's `[drive]`, and what the controller does about them.

use clap::ValueEnum;
use fjsim::drive::{CompensationMode, DriveSetting, set_compensation, with_settings};
use fjsim::{SimConfig, SimModel};

use super::Error;
use super::values::ValueError;

#[derive(clap::Args, Clone, Debug, Default)]
pub struct DriveArgs {
    /// Actuation delay in control periods (whole plus a fraction, e.g. `1` or `1.5`): the
    /// torque computed at t_k acts from t_k + delay·T. Replaces the model file's `[drive] delay`.
    #[arg(long, value_name = "PERIODS", value_parser = periods)]
    pub delay: Option<f64>,
    /// Measurement delay in control periods: the positions read at t_k are those of
    /// t_k − delay·T.
    #[arg(long, value_name = "PERIODS", value_parser = periods)]
    pub measurement_delay: Option<f64>,
    /// Friction on the drive, e.g. `--friction motor_coulomb=0.5` (N·m, every joint) or
    /// `link_viscous=0.1,0.2` (one per joint); also `link_coulomb` and `friction_velocity`
    /// (rad/s, the Coulomb terms' regularisation). Repeatable; replaces the model file's.
    #[arg(long = "friction", value_name = "NAME=VALUES", value_parser = friction)]
    pub friction: Vec<DriveSetting>,
    /// Ignore the model file's `[drive]` (an ideal drive, before the options above).
    #[arg(long)]
    pub ideal_drive: bool,
    /// What the controller does about its drive: `predict` (it knows the drive: observers
    /// fed the torque acting, the law evaluated one delay ahead), `observer` (the same
    /// without prediction) or `none` (it assumes an ideal drive).
    #[arg(long, value_enum, default_value_t = CompensationArg::Predict)]
    pub compensation: CompensationArg,
    /// The controller does not add the drive's motor Coulomb friction at its
    /// motor-velocity estimate to u (it does by default).
    #[arg(long)]
    pub no_friction_feedforward: bool,
}

/// `--compensation` ([`CompensationMode`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum CompensationArg {
    /// Observers fed the acting torque, the law at the predicted state.
    #[default]
    Predict,
    /// Observers fed the acting torque.
    Observer,
    /// The controller assumes an ideal drive.
    None,
}

impl From<CompensationArg> for CompensationMode {
    fn from(c: CompensationArg) -> Self {
        match c {
            CompensationArg::Predict => CompensationMode::Predict,
            CompensationArg::Observer => CompensationMode::Observer,
            CompensationArg::None => CompensationMode::None,
        }
    }
}

impl DriveArgs {
    /// The settings in order: delays, then friction.
    fn settings(&self) -> Vec<DriveSetting> {
        let mut s = Vec::new();
        if let Some(d) = self.delay {
            s.push(DriveSetting::Delay(d));
        }
        if let Some(d) = self.measurement_delay {
            s.push(DriveSetting::MeasurementDelay(d));
        }
        s.extend(self.friction.iter().cloned());
        s
    }

    /// The model file's drive changed by the options.
    pub fn drive(&self, model: &SimModel) -> Result<Option<fjcore::Drive<Vec<f64>>>, Error> {
        let base = if self.ideal_drive {
            None
        } else {
            model.drive.as_ref()
        };
        with_settings(base, model.plant.n(), &self.settings()).map_err(Error::Sim)
    }

    /// What the controller does about its drive, when it is told it.
    pub fn compensation(&self) -> fjctrl::drive::Compensation {
        fjctrl::drive::Compensation {
            predict: self.compensation == CompensationArg::Predict,
            friction_feedforward: !self.no_friction_feedforward,
        }
    }

    /// Sets `cfg`'s drive (the model file's, changed by the options) and
    /// what its controller does about it. With `plant` (`fj simulate
    /// --plant`) the arm's drive is that model file's and the controller is
    /// told its own model file's, each changed by the options.
    pub fn apply(
        &self,
        model: &SimModel,
        plant: Option<&SimModel>,
        cfg: &mut SimConfig,
    ) -> Result<(), Error> {
        let n = model.plant.n();
        let file = |m: &SimModel| -> Result<_, Error> {
            let base = if self.ideal_drive {
                None
            } else {
                m.drive.as_ref()
            };
            with_settings(base, n, &self.settings()).map_err(Error::Sim)
        };
        cfg.drive = file(plant.unwrap_or(model))?;
        let mode = self.compensation.into();
        set_compensation(cfg, n, mode, !self.no_friction_feedforward);
        if plant.is_some() && mode != CompensationMode::None {
            cfg.controller_drive = Some(file(model)?.unwrap_or_else(|| fjsim::drive::ideal(n)));
        }
        Ok(())
    }
}

/// `--delay`: a finite number of periods ≥ 0.
pub fn periods(s: &str) -> Result<f64, ValueError> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| ValueError::NotANumber(s.trim().to_owned()))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(ValueError::Periods)
    }
}

/// `--friction NAME=VALUES`.
fn friction(s: &str) -> Result<DriveSetting, ValueError> {
    let (name, values) = s.split_once('=').ok_or(ValueError::FrictionShape)?;
    let values: Vec<f64> = values
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .map_err(|_| ValueError::NotANumber(v.trim().to_owned()))
        })
        .collect::<Result<_, _>>()?;
    let name = name.trim();
    if name == "friction_velocity" {
        return match values[..] {
            [v] => Ok(DriveSetting::FrictionVelocity(v)),
            _ => Err(ValueError::FrictionShape),
        };
    }
    Ok(DriveSetting::Friction {
        name: name.to_owned(),
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_and_periods_parse_or_say_what() {
        assert_eq!(
            friction("motor_coulomb=0.5"),
            Ok(DriveSetting::Friction {
                name: "motor_coulomb".into(),
                values: vec![0.5]
            })
        );
        assert_eq!(
            friction("friction_velocity=1e-3"),
            Ok(DriveSetting::FrictionVelocity(1e-3))
        );
        assert_eq!(friction("0.5"), Err(ValueError::FrictionShape));
        assert_eq!(
            friction("link_viscous=0.1,x"),
            Err(ValueError::NotANumber("x".into()))
        );
        assert_eq!(periods("1.5"), Ok(1.5));
        assert_eq!(periods("-1"), Err(ValueError::Periods));
    }
}
