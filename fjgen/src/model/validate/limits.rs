//! `[limits]`: position limits (lower and upper together) and torque
//! limits, and where the file gives none, a URDF's.

use toml::Spanned;

use super::super::chain::Chain;
use super::super::diag::SecondaryLabel;
use super::super::file::{self, RawLimits, RawVector};
use super::super::{LimitSource, Limits, LimitsOrigin, MotionLimits};
use super::{Params, Scope, Validator};

impl Validator<'_> {
    /// Constant entries (numbers or expressions of parameters) with their
    /// values; n entries.
    pub(super) fn constant_vector(
        &mut self,
        raw: &RawVector,
        field: &str,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> Option<Vec<f64>> {
        let entries = self.vector_entries(raw, field, Scope::Constants, params, n_sym);
        let lookup = |name: &str| params.values.get(name).copied();
        let mut values = Vec::with_capacity(entries.len());
        for src in entries {
            let value = src.and_then(|src| {
                let value = self.eval_const(&src, &lookup)?;
                if value.is_finite() {
                    Some(value)
                } else {
                    self.err(
                        src.span.clone(),
                        format!("entry of `{field}` is not finite"),
                        format!("evaluates to {value}"),
                    );
                    None
                }
            });
            values.push(value);
        }
        let n = n?;
        self.vector_len(raw, values, n, field)
    }

    /// `[limits]`: position limits (lower and upper together, lower <
    /// upper), torque limits (finite, > 0) and motion limits (velocity,
    /// acceleration and jerk together, each finite, > 0).
    pub(super) fn limits(
        &mut self,
        table: &Spanned<file::RawLimits>,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> (Option<Limits>, Option<Vec<f64>>, Option<MotionLimits>) {
        let l = table.get_ref();
        let motion = [&l.velocity, &l.acceleration, &l.jerk];
        if l.lower.is_none()
            && l.upper.is_none()
            && l.torque.is_none()
            && motion.iter().all(|m| m.is_none())
        {
            self.err(
                table.span(),
                "`[limits]` gives no limits",
                "expected `lower` and `upper`, `torque`, or `velocity`, `acceleration` and `jerk`",
            );
            return (None, None, None);
        }
        let position = match (&l.lower, &l.upper) {
            (Some(lower_raw), Some(upper_raw)) => {
                let lower = self.constant_vector(lower_raw, "limits.lower", params, n_sym, n);
                let upper = self.constant_vector(upper_raw, "limits.upper", params, n_sym, n);
                match (lower, upper) {
                    (Some(lower), Some(upper)) => {
                        let mut ok = true;
                        for (i, (lo, hi)) in lower.iter().zip(&upper).enumerate() {
                            if lo >= hi {
                                ok = false;
                                self.err(
                                    lower_raw.get_ref()[i].span(),
                                    format!(
                                        "joint {}: lower limit {lo} is not below the upper limit {hi}",
                                        i + 1
                                    ),
                                    "expected lower < upper",
                                )
                                .secondary
                                .push(SecondaryLabel {
                                    span: upper_raw.get_ref()[i].span(),
                                    message: "upper limit".to_owned(),
                                });
                            }
                        }
                        ok.then_some(Limits { lower, upper })
                    }
                    _ => None,
                }
            }
            (Some(one), None) | (None, Some(one)) => {
                let (given, missing) = if l.lower.is_some() {
                    ("lower", "upper")
                } else {
                    ("upper", "lower")
                };
                self.err(
                    one.span(),
                    format!("`limits.{given}` is given without `limits.{missing}`"),
                    format!("add `{missing}` (position limits come in pairs)"),
                );
                None
            }
            (None, None) => None,
        };
        let torque = l.torque.as_ref().and_then(|raw| {
            self.positive_vector(
                raw,
                "torque",
                "N·m; the torque is clamped to ±limit",
                params,
                n_sym,
                n,
            )
        });
        let motion = self.motion_limits(l, params, n_sym, n);
        (position, torque, motion)
    }

    /// `[limits] velocity`, `acceleration` and `jerk`: all three or none.
    fn motion_limits(
        &mut self,
        l: &RawLimits,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> Option<MotionLimits> {
        let keys = [
            ("velocity", &l.velocity, "rad/s"),
            ("acceleration", &l.acceleration, "rad/s²"),
            ("jerk", &l.jerk, "rad/s³"),
        ];
        let given: Vec<&str> = keys
            .iter()
            .filter(|(_, raw, _)| raw.is_some())
            .map(|(key, _, _)| *key)
            .collect();
        if given.is_empty() {
            return None;
        }
        if given.len() < keys.len() {
            let missing: Vec<String> = keys
                .iter()
                .filter(|(_, raw, _)| raw.is_none())
                .map(|(key, _, _)| format!("`{key}`"))
                .collect();
            let (key, raw, _) = keys.iter().find(|(_, raw, _)| raw.is_some())?;
            self.err(
                raw.as_ref()?.span(),
                format!("`limits.{key}` is given without {}", missing.join(" and ")),
                "time scaling needs velocity, acceleration and jerk limits together",
            );
            return None;
        }
        let mut values = keys.iter().map(|(key, raw, unit)| {
            self.positive_vector(raw.as_ref()?, key, unit, params, n_sym, n)
        });
        let (velocity, acceleration, jerk) = (values.next()??, values.next()??, values.next()??);
        Some(MotionLimits {
            velocity,
            acceleration,
            jerk,
        })
    }

    /// `limits.KEY`: n constant entries, each > 0.
    fn positive_vector(
        &mut self,
        raw: &RawVector,
        key: &str,
        unit: &str,
        params: &Params,
        n_sym: usize,
        n: Option<usize>,
    ) -> Option<Vec<f64>> {
        let values = self.constant_vector(raw, &format!("limits.{key}"), params, n_sym, n)?;
        let mut ok = true;
        for (i, t) in values.iter().enumerate() {
            if *t <= 0.0 {
                ok = false;
                self.err(
                    raw.get_ref()[i].span(),
                    format!("joint {}: {key} limit {t} is not positive", i + 1),
                    format!("expected a limit > 0 ({unit})"),
                );
            }
        }
        ok.then_some(values)
    }

    /// The model's limits with the URDF's where the file gives none: the
    /// file's `[limits] lower`/`upper` and `torque` override the URDF's
    /// `<limit lower upper>` and `<limit effort>` key by key (a key the file
    /// gives but got wrong, already reported, is not replaced).
    pub(super) fn limits_with_urdf(
        chain: Option<&Chain>,
        raw: Option<&Spanned<RawLimits>>,
        limits: Option<Limits>,
        torque: Option<Vec<f64>>,
    ) -> (Option<Limits>, Option<Vec<f64>>, LimitsOrigin) {
        let raw = raw.map(Spanned::get_ref);
        let file_position = raw.is_some_and(|l| l.lower.is_some() || l.upper.is_some());
        let file_torque = raw.is_some_and(|l| l.torque.is_some());
        let urdf = chain.and_then(|c| c.urdf.as_ref());
        let mut origin = LimitsOrigin {
            position: if file_position {
                LimitSource::ModelFile
            } else {
                LimitSource::None
            },
            torque: if file_torque {
                LimitSource::ModelFile
            } else {
                LimitSource::None
            },
        };
        let mut limits = limits;
        let mut torque = torque;
        if let Some(u) = urdf {
            if !file_position && let Some((lower, upper)) = &u.position_limits {
                limits = Some(Limits {
                    lower: lower.clone(),
                    upper: upper.clone(),
                });
                origin.position = LimitSource::Urdf;
            }
            if !file_torque && let Some(t) = &u.torque_limits {
                torque = Some(t.clone());
                origin.torque = LimitSource::Urdf;
            }
        }
        (limits, torque, origin)
    }
}
