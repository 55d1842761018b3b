//! The JSON form of a [`TuneReport`] (`fj tune --json`, docs/json.md):
//! the figures of its text, from the methods the text calls
//! ([`Verification::constraints`], [`TuneReport::working`], …).

use serde::ser::{Serialize, SerializeStruct, Serializer};

use super::joints::{JointResult, JointStage};
use super::report::{closest_why, gains_block};
use super::{Candidate, Evaluation, RateResult, RunCheck, TimeScales, TuneReport, Verification};
use crate::json::GainsJson;
use crate::sweep::draw;

/// A `(value, t)` pair as `{"value", "t"}`.
#[derive(serde::Serialize)]
struct ValueAt {
    value: f64,
    t: f64,
}

fn value_at(p: Option<(f64, f64)>) -> Option<ValueAt> {
    p.map(|(value, t)| ValueAt { value, t })
}

/// A mismatch corner: its index and factors.
#[derive(serde::Serialize)]
struct Corner {
    corner: usize,
    factors: crate::Mismatch,
}

fn corner(c: usize, spread: f64) -> Corner {
    Corner {
        corner: c,
        factors: draw(c, spread, 0),
    }
}

/// A run at a corner.
#[derive(serde::Serialize)]
struct CornerRun<'a> {
    corner: usize,
    run: &'a RunCheck,
}

fn corner_runs(v: &[(usize, RunCheck)]) -> Vec<CornerRun<'_>> {
    v.iter()
        .map(|(corner, run)| CornerRun {
            corner: *corner,
            run,
        })
        .collect()
}

impl Serialize for RunCheck {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("RunCheck", 13)?;
        st.serialize_field("duration", &self.duration)?;
        st.serialize_field("error", &self.error)?;
        st.serialize_field("samples", &self.samples)?;
        st.serialize_field("saturated", &self.saturated)?;
        st.serialize_field("saturated_fraction", &self.saturated_fraction())?;
        st.serialize_field("max_u_joint", &self.max_u_joint)?;
        st.serialize_field("max_e1_joint", &self.max_e1_joint)?;
        st.serialize_field("late_e1_joint", &self.late_e1_joint)?;
        st.serialize_field("late_e1", &self.late_e1())?;
        st.serialize_field("half_e1_joint", &self.half_e1_joint)?;
        st.serialize_field("half_e1", &self.half_e1())?;
        st.serialize_field("holds", &self.holds())?;
        st.serialize_field("summary", &self.summary)?;
        st.end()
    }
}

impl Serialize for Evaluation {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct CornerRadius {
            radius: f64,
            corner: usize,
        }
        let mut st = s.serialize_struct("Evaluation", 10)?;
        st.serialize_field("feasible", &self.feasible())?;
        st.serialize_field("sigma", &self.sigma)?;
        st.serialize_field("euler", &self.euler)?;
        st.serialize_field("radius", &value_at(self.radius))?;
        st.serialize_field("max_re", &value_at(self.max_re))?;
        st.serialize_field(
            "corner",
            &self
                .corner
                .map(|(radius, corner)| CornerRadius { radius, corner }),
        )?;
        st.serialize_field("run", &self.run)?;
        st.serialize_field("corner_runs", &corner_runs(&self.corner_runs))?;
        st.serialize_field("error", &self.error)?;
        st.serialize_field("violation", &self.violation)?;
        st.serialize_field("failed_group", &self.failed_group)?;
        st.end()
    }
}

impl Serialize for Candidate {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Candidate", 4)?;
        st.serialize_field("gains", &GainsJson(&self.gains))?;
        st.serialize_field("theta", &self.theta)?;
        st.serialize_field("cost", &self.cost)?;
        st.serialize_field("evaluation", &self.evaluation)?;
        st.end()
    }
}

impl Serialize for JointResult {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("JointResult", 5)?;
        st.serialize_field("joint", &self.joint)?;
        st.serialize_field("link_mode_hz", &self.link_mode_hz)?;
        st.serialize_field("feasible", &self.feasible())?;
        st.serialize_field("evaluations", &self.evaluations)?;
        st.serialize_field("best", &self.best)?;
        st.end()
    }
}

impl Serialize for JointStage {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("JointStage", 3)?;
        st.serialize_field("evaluations", &self.evaluations())?;
        st.serialize_field("joints", &self.joints)?;
        st.serialize_field("assembled", &self.assembled.as_ref().map(GainsJson))?;
        st.end()
    }
}

impl Serialize for TimeScales {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct Fastest {
            joint: usize,
            hz: f64,
        }
        let n = self.n();
        let link: Vec<f64> = (0..n).map(|i| self.link_mode_hz(i)).collect();
        let motor: Vec<f64> = (0..n).map(|i| self.motor_mode_hz(i)).collect();
        let (joint, hz) = self.fastest_link_mode();
        let mut st = s.serialize_struct("TimeScales", 8)?;
        st.serialize_field("d_min", &self.d_min)?;
        st.serialize_field("d_start", &self.d_start)?;
        st.serialize_field("stiffness", &self.stiffness)?;
        st.serialize_field("actuator_inertia", &self.actuator_inertia)?;
        st.serialize_field("actuator_damping", &self.actuator_damping)?;
        st.serialize_field("link_mode_hz", &link)?;
        st.serialize_field("motor_mode_hz", &motor)?;
        st.serialize_field("fastest_link_mode", &Fastest { joint, hz })?;
        st.end()
    }
}

/// A [`Verification`] with the corner half-width its rows are worded with.
struct VerificationJson<'a> {
    v: &'a Verification,
    mismatch: f64,
}

impl Serialize for VerificationJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct CornerRadius {
            radius: f64,
            #[serde(flatten)]
            corner: Corner,
        }
        let v = self.v;
        let sigma = v.sigma();
        let mut st = s.serialize_struct("Verification", 14)?;
        st.serialize_field("rate_hz", &v.rate_hz)?;
        st.serialize_field("works", &v.works())?;
        st.serialize_field("constraints", &v.constraints(self.mismatch))?;
        st.serialize_field("sigma", &sigma)?;
        st.serialize_field("time_constant", &(1.0 / sigma.max(1e-12)))?;
        st.serialize_field("margin", &v.margin)?;
        st.serialize_field("euler", &v.euler)?;
        st.serialize_field("sampled", &v.sampled)?;
        st.serialize_field("continuous", &v.continuous)?;
        st.serialize_field(
            "corner",
            &v.corner.map(|(radius, c)| CornerRadius {
                radius,
                corner: corner(c, self.mismatch),
            }),
        )?;
        st.serialize_field("run", &v.run)?;
        st.serialize_field("corner_runs", &corner_runs(&v.corner_runs))?;
        st.serialize_field("failing_corner_runs", &v.failing_corner_runs())?;
        st.serialize_field("torque_cap", &v.torque_cap)?;
        st.end()
    }
}

/// The tracking stage's check on other noise seeds.
#[derive(serde::Serialize)]
struct Validation {
    seeds: u64,
    from_mean: f64,
    best_mean: f64,
}

/// The tracking stage of a rate.
struct TrackJson<'a> {
    t: &'a super::track::TrackStage,
}

impl Serialize for TrackJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let t = self.t;
        let mut st = s.serialize_struct("TrackStage", 12)?;
        st.serialize_field("evaluations", &t.evaluations)?;
        st.serialize_field("adopted", &t.adopted)?;
        st.serialize_field("from", &GainsJson(&t.from))?;
        st.serialize_field("from_sigma", &t.from_sigma)?;
        st.serialize_field("from_score", &super::track::score(&t.from_run))?;
        st.serialize_field("from_run", &t.from_run)?;
        st.serialize_field("best", &t.best.as_ref().map(|b| GainsJson(&b.gains)))?;
        st.serialize_field(
            "best_sigma",
            &t.verification.as_ref().map(Verification::sigma),
        )?;
        st.serialize_field(
            "best_works",
            &t.verification.as_ref().map(Verification::works),
        )?;
        st.serialize_field("best_score", &t.best_run.as_ref().map(super::track::score))?;
        st.serialize_field("best_run", &t.best_run)?;
        st.serialize_field(
            "validation",
            &t.validation.map(|(from_mean, best_mean)| Validation {
                seeds: super::track::VALIDATION_SEEDS,
                from_mean,
                best_mean,
            }),
        )?;
        st.end()
    }
}

/// A [`RateResult`] in its report (for the words of its cause).
struct RateJson<'a> {
    r: &'a TuneReport,
    at: &'a RateResult,
}

impl Serialize for RateJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let at = self.at;
        let works = at.works();
        let mut st = s.serialize_struct("RateResult", 11)?;
        st.serialize_field("rate_hz", &at.rate_hz)?;
        st.serialize_field("works", &works)?;
        st.serialize_field("evaluations", &at.evaluations)?;
        st.serialize_field("stopped_by_time", &at.stopped_by_time)?;
        st.serialize_field("cause", &if works { None } else { closest_why(self.r, at) })?;
        st.serialize_field("best", &at.best)?;
        st.serialize_field(
            "verification",
            &at.verification.as_ref().map(|v| VerificationJson {
                v,
                mismatch: self.r.options.mismatch,
            }),
        )?;
        st.serialize_field("joints", &at.joints)?;
        st.serialize_field("joints_error", &at.joints_error)?;
        st.serialize_field("restarted_from_hz", &at.restarted_from_hz)?;
        st.serialize_field("track", &at.track.as_ref().map(|t| TrackJson { t }))?;
        st.end()
    }
}

impl Serialize for TuneReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(serde::Serialize)]
        struct Options<'a> {
            rate_hz: f64,
            torque_limits: &'a Option<Vec<f64>>,
            mismatch: f64,
            seed: u64,
            evaluations: usize,
            budget: Option<f64>,
            times: usize,
            margin: f64,
            run_duration: f64,
            fallback: bool,
            drive: Option<String>,
            predict: bool,
            friction_feedforward: bool,
            track_evaluations: Option<usize>,
            track_sensors: Option<String>,
        }
        let o = &self.options;
        let options = Options {
            rate_hz: o.rate_hz,
            torque_limits: &o.torque_limits,
            mismatch: o.mismatch,
            seed: o.seed,
            evaluations: o.evaluations,
            budget: o.budget.map(|d| d.as_secs_f64()),
            times: o.times,
            margin: o.margin,
            run_duration: o.run_duration,
            fallback: o.fallback,
            drive: o.drive.as_ref().map(crate::drive::describe),
            predict: o.compensation.predict,
            friction_feedforward: o.compensation.friction_feedforward,
            track_evaluations: o.track.map(|t| t.evaluations),
            track_sensors: o.track.map(|t| super::report::describe_sensors(&t.sensors)),
        };
        let working = self.working();
        let gains = working.and_then(|w| w.best.as_ref()).map(|b| &b.gains);
        let fallbacks: Vec<RateJson<'_>> = self
            .fallbacks
            .iter()
            .map(|at| RateJson { r: self, at })
            .collect();
        let mut st = s.serialize_struct("TuneReport", 15)?;
        st.serialize_field("model", &self.model)?;
        st.serialize_field("options", &options)?;
        st.serialize_field("working_rate_hz", &working.map(|w| w.rate_hz))?;
        st.serialize_field("gains", &gains.map(GainsJson))?;
        st.serialize_field("gains_toml", &gains.map(gains_block))?;
        st.serialize_field("evaluations", &self.evaluations())?;
        st.serialize_field("cut_by_budget", &self.cut_by_budget())?;
        st.serialize_field("seconds", &self.seconds)?;
        st.serialize_field("threads", &rayon::current_num_threads())?;
        st.serialize_field("scales", &self.scales)?;
        st.serialize_field("start", &GainsJson(&self.start))?;
        st.serialize_field("guess", &GainsJson(&self.guess))?;
        st.serialize_field("torque_cap", &self.torque_cap)?;
        st.serialize_field(
            "requested",
            &RateJson {
                r: self,
                at: &self.requested,
            },
        )?;
        st.serialize_field("fallbacks", &fallbacks)?;
        st.end()
    }
}
