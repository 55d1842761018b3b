//! `[drive]`: the real drive's delays and friction ([`fjcore::Drive`]),
//! every key optional; per-joint friction as one entry for every joint or
//! one per joint.

use toml::Spanned;

use super::super::file::{RawDrive, RawEntry, RawJointValues};
use super::{HelpMut, Params, Validator};

/// How an error names each per-joint field, and its unit.
fn friction_words(field: &str) -> (&'static str, &'static str) {
    match field {
        "motor_coulomb" => ("motor Coulomb friction", "N·m"),
        "link_coulomb" => ("link Coulomb friction", "N·m"),
        _ => ("link viscous friction", "N·m·s/rad"),
    }
}

fn found(x: f64, number: bool) -> String {
    if number {
        format!("found {x}")
    } else {
        format!("evaluates to {x}")
    }
}

impl Validator<'_> {
    /// `[drive]`: delays finite and ≥ 0 (control periods), friction finite
    /// and ≥ 0 with one value per joint, `friction_velocity` finite and
    /// positive; what the file leaves out is 0 (`friction_velocity`:
    /// [`fjcore::DEFAULT_FRICTION_VELOCITY`]). `None` if a value is bad
    /// (reported) or the joint count is.
    pub(super) fn drive(
        &mut self,
        table: &Spanned<RawDrive>,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> Option<fjcore::Drive<Vec<f64>>> {
        let d = table.get_ref();
        let mut ok = true;
        let mut scalar = |this: &mut Self,
                          raw: Option<&Spanned<RawEntry>>,
                          key: &str,
                          default: f64,
                          positive: bool,
                          help: &str| {
            let Some(raw) = raw else {
                return default;
            };
            let what = format!("`drive.{key}`");
            let Some((x, number)) = this.const_value(raw, &what, &format!("drive.{key}"), params)
            else {
                ok = false;
                return default;
            };
            let bad = if positive { x <= 0.0 } else { x < 0.0 };
            if bad {
                ok = false;
                let need = if positive {
                    "must be positive"
                } else {
                    "must not be negative"
                };
                this.err(raw.span(), format!("{what} {need}"), found(x, number))
                    .with_help_mut(help.to_owned());
            }
            x
        };
        let delay = scalar(
            self,
            d.delay.as_ref(),
            "delay",
            0.0,
            false,
            "control periods from computing u to the drive applying it (≥ 0), e.g. `delay = 1.0`",
        );
        let measurement_delay = scalar(
            self,
            d.measurement_delay.as_ref(),
            "measurement_delay",
            0.0,
            false,
            "control periods the readings lag (≥ 0), e.g. `measurement_delay = 0.0`",
        );
        let friction_velocity = scalar(
            self,
            d.friction_velocity.as_ref(),
            "friction_velocity",
            fjcore::DEFAULT_FRICTION_VELOCITY,
            true,
            "the velocity (rad/s, > 0) below which Coulomb friction is regularised, e.g. `friction_velocity = 1e-3`",
        );
        let [motor_coulomb, link_coulomb, link_viscous] =
            d.friction_fields().map(|(field, raw)| match raw {
                None => n.map(|n| vec![0.0; n]),
                Some(raw) => self.friction(raw, field, params, n_sym, n),
            });
        let drive = fjcore::Drive {
            delay,
            measurement_delay,
            motor_coulomb: motor_coulomb?,
            link_coulomb: link_coulomb?,
            link_viscous: link_viscous?,
            friction_velocity,
        };
        if !ok {
            return None;
        }
        // Every value is checked above; this keeps the two checks one.
        if let Err(e) = drive.validate(n?) {
            self.err(table.span(), e.to_string(), "in this table");
            return None;
        }
        Some(drive)
    }

    /// One per-joint friction field: finite values ≥ 0, n of them.
    fn friction(
        &mut self,
        raw: &Spanned<RawJointValues>,
        field: &str,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> Option<Vec<f64>> {
        let key = format!("drive.{field}");
        let (words, unit) = friction_words(field);
        match raw.get_ref() {
            RawJointValues::One(entry) => {
                let entry = Spanned::new(raw.span(), entry.clone());
                let (x, number) = self.const_value(&entry, &format!("`{key}`"), &key, params)?;
                if x < 0.0 {
                    self.err(
                        raw.span(),
                        format!("{words} {x} is negative"),
                        format!(
                            "expected a friction ≥ 0 ({unit}, every joint); {}",
                            found(x, number)
                        ),
                    );
                    return None;
                }
                Some(vec![x; n?])
            }
            RawJointValues::PerJoint(entries) => {
                let vector = Spanned::new(raw.span(), entries.clone());
                let values = self.constant_vector(&vector, &key, params, n_sym, n)?;
                let mut ok = true;
                for (i, x) in values.iter().enumerate() {
                    if *x < 0.0 {
                        ok = false;
                        self.err(
                            entries[i].span(),
                            format!("joint {}: {words} {x} is negative", i + 1),
                            format!("expected a friction ≥ 0 ({unit})"),
                        );
                    }
                }
                ok.then_some(values)
            }
        }
    }
}
