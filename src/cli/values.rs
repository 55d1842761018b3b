//! The typed values of the command line's options and the `value_parser`s
//! that read them. A parser's error says what is wrong with the value;
//! clap adds which option and which value.

use std::fmt;

use clap::ValueEnum;
use fjcore::GAIN_NAMES;
use fjgen::model::chain::Convention;
use fjsim::Gains;
use fjsim::{Integrator, Mismatch, ObserverTorque, VelocitySource};

/// Why a value was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValueError {
    #[error(
        "expected NAME=VALUE, e.g. kd=10 (every joint), kd=2,2,1 (one per joint) or kd[2]=1 (one joint)"
    )]
    GainShape,
    #[error("expected a joint index from 0, e.g. kd[2]=1")]
    GainJoint,
    #[error("expected NAME=FACTOR, e.g. inertia=1.2")]
    MismatchShape,
    #[error("unknown gain `{0}` (gains: {gains})", gains = GAIN_NAMES.join(", "))]
    UnknownGain(String),
    #[error("gains must be finite and positive")]
    Gain,
    /// [`Mismatch::set`] refused: an unknown name or a bad factor.
    #[error(transparent)]
    Mismatch(#[from] fjsim::MismatchError),
    #[error("`{0}` is not a number")]
    NotANumber(String),
    #[error("not a number (e.g. 131072 or 2^17)")]
    Counts,
    #[error("need a finite count ≥ 1")]
    CountsRange,
    #[error("limits must be finite and > 0")]
    TorqueLimit,
    #[error("expected X,Y,Z in m")]
    Point,
    #[error("expected three numbers")]
    PointLength,
    #[error("must be a positive number of seconds")]
    Seconds,
    #[error("must be a positive number of Hz")]
    Hz,
    #[error("must be a positive decay rate, 1/s")]
    DecayRate,
    #[error("expected a rate > 0 in Hz or `none`")]
    RateOrNone,
    #[error("must be a standard deviation ≥ 0 (rad)")]
    StdDev,
    #[error("need 0 ≤ spread < 1 (factors in [1 − spread, 1 + spread])")]
    Spread,
    #[error("need a finite bound > 0 (rad)")]
    Bound,
    #[error("need a finite mass ≥ 0 (kg)")]
    Mass,
    #[error("need a finite number of control periods ≥ 0")]
    Periods,
    #[error(
        "expected NAME=VALUES, e.g. motor_coulomb=0.5 (every joint) or link_viscous=0.1,0.2 (one per joint)"
    )]
    FrictionShape,
}

fn number(s: &str) -> Result<f64, ValueError> {
    s.trim()
        .parse()
        .map_err(|_| ValueError::NotANumber(s.trim().to_owned()))
}

fn checked(s: &str, ok: impl Fn(f64) -> bool, e: ValueError) -> Result<f64, ValueError> {
    number(s).and_then(|v| if ok(v) { Ok(v) } else { Err(e) })
}

/// A time > 0, s.
pub fn seconds(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| v.is_finite() && v > 0.0, ValueError::Seconds)
}

/// A rate > 0, Hz.
pub fn hz(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| v.is_finite() && v > 0.0, ValueError::Hz)
}

/// A decay rate > 0, 1/s.
pub fn decay_rate(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| v.is_finite() && v > 0.0, ValueError::DecayRate)
}

/// A standard deviation ≥ 0, rad.
pub fn std_dev(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| v.is_finite() && v >= 0.0, ValueError::StdDev)
}

/// The mismatch sweep's half-width, 0 ≤ spread < 1.
pub fn spread(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| (0.0..1.0).contains(&v), ValueError::Spread)
}

/// A tracking bound > 0, rad.
pub fn bound(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| v.is_finite() && v > 0.0, ValueError::Bound)
}

/// A payload's mass ≥ 0, kg.
pub fn mass(s: &str) -> Result<f64, ValueError> {
    checked(s, |v| v.is_finite() && v >= 0.0, ValueError::Mass)
}

/// `fj check --rate`: a controller rate, or `none` to skip the
/// sampled-data linearisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckRate(pub Option<f64>);

/// `none` or a rate > 0 in Hz.
pub fn check_rate(s: &str) -> Result<CheckRate, ValueError> {
    if s.trim() == "none" {
        return Ok(CheckRate(None));
    }
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(CheckRate(Some(v))),
        _ => Err(ValueError::RateOrNone),
    }
}

/// Encoder resolution, counts per revolution: `131072`, `2^17` or a
/// product such as `2^17*100` (a motor encoder behind a 100:1 gear), ≥ 1.
pub fn encoder_counts(s: &str) -> Result<f64, ValueError> {
    let mut v = 1.0;
    for factor in s.split('*') {
        let t = factor.trim();
        v *= match t.split_once('^') {
            Some((b, e)) => number(b)?.powf(number(e)?),
            None => t.parse::<f64>().map_err(|_| ValueError::Counts)?,
        };
    }
    if !(v.is_finite() && v >= 1.0) {
        return Err(ValueError::CountsRange);
    }
    Ok(v)
}

/// `X,Y,Z` in m.
pub fn point(s: &str) -> Result<[f64; 3], ValueError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| ValueError::Point)?;
    v.try_into().map_err(|_| ValueError::PointLength)
}

/// `--gain NAME=VALUE`: one gain of [`GAIN_NAMES`], finite and > 0 —
/// `kd=2` on every joint, `kd=2,2,1` one value per joint, `kd[2]=1` on
/// one joint (from 0).
#[derive(Clone, Debug, PartialEq)]
pub struct GainSetting {
    /// Index into [`GAIN_NAMES`] (and [`Gains::to_array`]).
    index: usize,
    values: GainValues,
}

/// Which joints a [`GainSetting`] sets.
#[derive(Clone, Debug, PartialEq)]
enum GainValues {
    Every(f64),
    PerJoint(Vec<f64>),
    Joint(usize, f64),
}

/// Why a [`GainSetting`] does not fit the arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GainFitError {
    #[error("--gain {setting}: {len} values for an arm with {n} joints")]
    Length {
        setting: String,
        len: usize,
        n: usize,
    },
    #[error("--gain {setting}: the arm has joints 0 to {last}", last = n.saturating_sub(1))]
    Joint { setting: String, n: usize },
}

impl GainSetting {
    /// The gain's name.
    pub fn name(&self) -> &'static str {
        GAIN_NAMES[self.index]
    }

    /// `gains` (one value per joint) with this setting applied.
    ///
    /// # Errors
    /// A per-joint list of the wrong length, or a joint the arm does not have.
    pub fn apply(&self, gains: &mut Gains) -> Result<(), GainFitError> {
        let Some(target) = gains.get_mut(self.name()) else {
            return Ok(());
        };
        let n = target.len();
        match &self.values {
            GainValues::Every(v) => {
                target.fill(*v);
                Ok(())
            }
            GainValues::PerJoint(v) if v.len() == n => {
                target.copy_from_slice(v);
                Ok(())
            }
            GainValues::PerJoint(v) => Err(GainFitError::Length {
                setting: self.to_string(),
                len: v.len(),
                n,
            }),
            GainValues::Joint(i, v) => match target.get_mut(*i) {
                Some(t) => {
                    *t = *v;
                    Ok(())
                }
                None => Err(GainFitError::Joint {
                    setting: self.to_string(),
                    n,
                }),
            },
        }
    }

    /// `gains` with every setting applied, in order.
    ///
    /// # Errors
    /// The first setting that does not fit the arm.
    pub fn apply_all(settings: &[GainSetting], mut gains: Gains) -> Result<Gains, GainFitError> {
        for s in settings {
            s.apply(&mut gains)?;
        }
        Ok(gains)
    }
}

/// `NAME=VALUE`, as `fj check` reads it back.
impl fmt::Display for GainSetting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.values {
            GainValues::Every(v) => write!(f, "{}={v}", self.name()),
            GainValues::PerJoint(v) => {
                let list: Vec<String> = v.iter().map(f64::to_string).collect();
                write!(f, "{}={}", self.name(), list.join(","))
            }
            GainValues::Joint(i, v) => write!(f, "{}[{i}]={v}", self.name()),
        }
    }
}

pub fn gain(s: &str) -> Result<GainSetting, ValueError> {
    let (name, value) = s.split_once('=').ok_or(ValueError::GainShape)?;
    let positive = |v: &str| -> Result<f64, ValueError> {
        let v = number(v)?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(ValueError::Gain)
        }
    };
    let name = name.trim();
    let (name, joint) = match name.split_once('[') {
        Some((base, rest)) => {
            let i = rest
                .strip_suffix(']')
                .and_then(|i| i.trim().parse::<usize>().ok())
                .ok_or(ValueError::GainJoint)?;
            (base.trim(), Some(i))
        }
        None => (name, None),
    };
    let index = GAIN_NAMES
        .iter()
        .position(|&g| g == name)
        .ok_or_else(|| ValueError::UnknownGain(name.to_owned()))?;
    let values = match joint {
        Some(i) => GainValues::Joint(i, positive(value)?),
        None if value.contains(',') => {
            GainValues::PerJoint(value.split(',').map(positive).collect::<Result<_, _>>()?)
        }
        None => GainValues::Every(positive(value)?),
    };
    Ok(GainSetting { index, values })
}

/// `--mismatch NAME=FACTOR`: one factor of [`Mismatch`], finite and > 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MismatchSetting {
    /// One of [`Mismatch::NAMES`].
    name: &'static str,
    factor: f64,
}

impl MismatchSetting {
    /// The factors of `settings`, in order, on the unscaled plant.
    pub fn combine(settings: &[MismatchSetting]) -> Result<Mismatch, ValueError> {
        let mut m = Mismatch::default();
        for s in settings {
            m.set(s.name, s.factor).map_err(ValueError::Mismatch)?;
        }
        Ok(m)
    }
}

pub fn mismatch(s: &str) -> Result<MismatchSetting, ValueError> {
    let (name, value) = s.split_once('=').ok_or(ValueError::MismatchShape)?;
    let factor = number(value)?;
    let name = name.trim();
    // The simulator's own check, so that the names and the rule live in one place.
    Mismatch::default()
        .set(name, factor)
        .map_err(ValueError::Mismatch)?;
    let name = Mismatch::NAMES
        .into_iter()
        .find(|&n| n == name)
        .ok_or_else(|| fjsim::MismatchError::Unknown(name.to_string()))?;
    Ok(MismatchSetting { name, factor })
}

/// `--torque-limit`: `none`, one value for every joint, or one per joint
/// (the count is checked once the model is known: [`TorqueLimits::per_joint`]).
#[derive(Clone, Debug, PartialEq)]
pub enum TorqueLimits {
    /// No limits, whatever the model file says.
    None,
    /// Limits, N·m, each finite and > 0.
    Values(Vec<f64>),
}

/// The values as given, comma-separated.
impl fmt::Display for TorqueLimits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TorqueLimits::None => write!(f, "none"),
            TorqueLimits::Values(v) => {
                let v: Vec<String> = v.iter().map(f64::to_string).collect();
                write!(f, "{}", v.join(","))
            }
        }
    }
}

/// The limits were not one per joint.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--torque-limit `{limits}`: {given} values for {joints} joints (give 1 or {joints})")]
pub struct TorqueLimitCount {
    limits: TorqueLimits,
    given: usize,
    joints: usize,
}

impl TorqueLimits {
    /// One limit per joint of an `n`-joint arm (`None`: unlimited).
    pub fn per_joint(&self, n: usize) -> Result<Option<Vec<f64>>, TorqueLimitCount> {
        match self {
            TorqueLimits::None => Ok(None),
            TorqueLimits::Values(v) if v.len() == 1 => Ok(Some(vec![v[0]; n])),
            TorqueLimits::Values(v) if v.len() == n => Ok(Some(v.clone())),
            TorqueLimits::Values(v) => Err(TorqueLimitCount {
                limits: self.clone(),
                given: v.len(),
                joints: n,
            }),
        }
    }
}

pub fn torque_limits(s: &str) -> Result<TorqueLimits, ValueError> {
    if s.trim() == "none" {
        return Ok(TorqueLimits::None);
    }
    let v: Vec<f64> = s.split(',').map(number).collect::<Result<_, _>>()?;
    if !v.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(ValueError::TorqueLimit);
    }
    Ok(TorqueLimits::Values(v))
}

/// `--integrator`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IntegratorKind {
    /// Adaptive Dormand–Prince 5(4), with --rtol and --atol.
    Dp,
    /// Fixed-step RK4, with --dt.
    Rk4,
}

impl IntegratorKind {
    /// The integrator with its tolerances or step.
    pub fn with(self, rtol: f64, atol: f64, dt: f64) -> Integrator {
        match self {
            IntegratorKind::Dp => Integrator::DormandPrince { rtol, atol },
            IntegratorKind::Rk4 => Integrator::Rk4 { dt },
        }
    }
}

/// `--observer-torque` ([`ObserverTorque`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ObserverTorqueArg {
    /// The applied torque, v left out (what fjctrl does).
    Applied,
    /// The applied torque with v kept (eq 24 as printed; diverges).
    AppliedKeepingV,
    /// The torque the law commanded.
    Commanded,
}

impl From<ObserverTorqueArg> for ObserverTorque {
    fn from(a: ObserverTorqueArg) -> Self {
        match a {
            ObserverTorqueArg::Applied => ObserverTorque::Applied,
            ObserverTorqueArg::AppliedKeepingV => ObserverTorque::AppliedKeepingV,
            ObserverTorqueArg::Commanded => ObserverTorque::Commanded,
        }
    }
}

/// `--velocity` ([`VelocitySource`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum VelocityArg {
    /// The paper's observers, from positions only.
    #[value(alias = "observer")]
    Observers,
    /// Backward differences of the sampled positions.
    #[value(alias = "finite-difference")]
    Fd,
}

impl From<VelocityArg> for VelocitySource {
    fn from(a: VelocityArg) -> Self {
        match a {
            VelocityArg::Observers => VelocitySource::Observers,
            VelocityArg::Fd => VelocitySource::FiniteDifference,
        }
    }
}

/// `fj new --dh`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DhArg {
    /// Standard (distal) DH.
    Standard,
    /// Modified (proximal, Craig) DH.
    Modified,
}

impl From<DhArg> for Convention {
    fn from(a: DhArg) -> Self {
        match a {
            DhArg::Standard => Convention::Standard,
            DhArg::Modified => Convention::Modified,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_are_named_positive_and_applied() {
        let g = gain(" kd = 15").unwrap();
        assert_eq!(g.name(), "kd");
        assert_eq!(g.to_string(), "kd=15");
        let mut gains = fjcore::Gains::from_array([1.0; 6]).map(|v| vec![v; 3]);
        g.apply(&mut gains).unwrap();
        assert_eq!(gains.kd, [15.0; 3]);
        assert_eq!(gains.l1, [1.0; 3]);
        let per_joint = gain("kd=2, 1,0.5").unwrap();
        assert_eq!(per_joint.to_string(), "kd=2,1,0.5");
        per_joint.apply(&mut gains).unwrap();
        assert_eq!(gains.kd, [2.0, 1.0, 0.5]);
        let one = gain("k1[2]=7").unwrap();
        assert_eq!(one.to_string(), "k1[2]=7");
        one.apply(&mut gains).unwrap();
        assert_eq!(gains.k1, [1.0, 1.0, 7.0]);
        assert_eq!(
            gain("kd=1,2")
                .unwrap()
                .apply(&mut gains)
                .unwrap_err()
                .to_string(),
            "--gain kd=1,2: 2 values for an arm with 3 joints"
        );
        assert_eq!(
            gain("kd[3]=1")
                .unwrap()
                .apply(&mut gains)
                .unwrap_err()
                .to_string(),
            "--gain kd[3]=1: the arm has joints 0 to 2"
        );
        assert_eq!(
            gains.kd,
            [2.0, 1.0, 0.5],
            "a refused setting changes nothing"
        );
        assert_eq!(gain("kd[x]=1"), Err(ValueError::GainJoint));
        assert_eq!(gain("kd[1=1"), Err(ValueError::GainJoint));
        assert_eq!(gain("kd=1,-1"), Err(ValueError::Gain));
        assert_eq!(gain("kd=1,,2"), Err(ValueError::NotANumber(String::new())));
        assert_eq!(gain("kd"), Err(ValueError::GainShape));
        assert_eq!(gain("kd=x"), Err(ValueError::NotANumber("x".into())));
        assert_eq!(gain("kd=-1"), Err(ValueError::Gain));
        assert_eq!(gain("kd=inf"), Err(ValueError::Gain));
        let e = gain("kdd=1").unwrap_err().to_string();
        assert!(
            e.contains("unknown gain `kdd`") && e.contains("lambda1, kd"),
            "{e}"
        );
    }

    #[test]
    fn mismatch_uses_the_simulators_names_and_rule() {
        let m = MismatchSetting::combine(&[mismatch("inertia=1.2").unwrap()]).unwrap();
        assert_eq!(m.inertia, 1.2);
        assert!(mismatch("inertia").is_err());
        assert!(
            mismatch("mass=1.1")
                .unwrap_err()
                .to_string()
                .contains("unknown mismatch `mass`")
        );
        assert!(mismatch("inertia=-1").is_err());
    }

    #[test]
    fn numbers_with_rules() {
        assert_eq!(encoder_counts("2^17"), Ok(131072.0));
        assert_eq!(encoder_counts(" 4096 "), Ok(4096.0));
        assert_eq!(encoder_counts("2^17*100"), Ok(13_107_200.0));
        assert_eq!(encoder_counts("0"), Err(ValueError::CountsRange));
        assert_eq!(
            encoder_counts("2^x"),
            Err(ValueError::NotANumber("x".into()))
        );
        assert_eq!(encoder_counts("abc"), Err(ValueError::Counts));
        assert_eq!(point("0, 0,0.107"), Ok([0.0, 0.0, 0.107]));
        assert_eq!(point("1,2"), Err(ValueError::PointLength));
        assert_eq!(point("1,2,a"), Err(ValueError::Point));
        assert_eq!(check_rate("none"), Ok(CheckRate(None)));
        assert_eq!(check_rate("300"), Ok(CheckRate(Some(300.0))));
        assert_eq!(check_rate("0"), Err(ValueError::RateOrNone));
        assert_eq!(check_rate("abc"), Err(ValueError::RateOrNone));
        assert_eq!(seconds("0"), Err(ValueError::Seconds));
        assert_eq!(hz("nan"), Err(ValueError::Hz));
        assert_eq!(std_dev("0"), Ok(0.0));
        assert_eq!(spread("1.5"), Err(ValueError::Spread));
        assert_eq!(spread("0"), Ok(0.0));
    }

    #[test]
    fn torque_limits_one_or_per_joint() {
        assert_eq!(torque_limits("none"), Ok(TorqueLimits::None));
        let one = torque_limits("80").unwrap();
        assert_eq!(one.per_joint(2), Ok(Some(vec![80.0, 80.0])));
        let two = torque_limits("80, 20").unwrap();
        assert_eq!(two.per_joint(2), Ok(Some(vec![80.0, 20.0])));
        let e = torque_limits("1,2,3").unwrap().per_joint(2).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--torque-limit `1,2,3`: 3 values for 2 joints (give 1 or 2)"
        );
        assert_eq!(torque_limits("-5"), Err(ValueError::TorqueLimit));
        assert_eq!(torque_limits("a"), Err(ValueError::NotANumber("a".into())));
    }
}
