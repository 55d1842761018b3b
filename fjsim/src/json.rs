//! The JSON form of the reports (`fj check`, `fj tune`, `fj simulate`,
//! `fj mismatch` with `--json`; every key, its type and unit are in
//! `docs/json.md`). Plain reports derive `serde::Serialize` where they are
//! declared; the ones here are written out because they also carry the
//! figures their text computes (a bound's growth, a verdict, the worst
//! time), through the same methods the text calls, so the two cannot
//! disagree.
//!
//! Keys are snake_case and stable; a key names its unit or docs/json.md
//! does. serde_json writes a number that is not finite (NaN, ±∞) as
//! `null`, so every document is valid JSON.

use fjcore::GAIN_NAMES;
use serde::ser::{Serialize, SerializeMap, SerializeStruct, Serializer};

use crate::Gains;
use crate::check::{Bound, Condition, DelayMargin, Linearisation, Report, SampledLinearisation};
use crate::drive::FrictionCost;
use crate::sweep::{SweepReport, SweepRun};

/// Gains as a JSON object: each gain's name ([`GAIN_NAMES`]) and its
/// values, one per joint.
#[derive(Clone, Copy, Debug)]
pub struct GainsJson<'a>(pub &'a Gains);

impl Serialize for GainsJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(GAIN_NAMES.len()))?;
        for (name, v) in GAIN_NAMES.iter().zip(self.0.as_ref::<[f64]>().to_array()) {
            m.serialize_entry(name, v)?;
        }
        m.end()
    }
}

impl Serialize for Bound {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Bound", 6)?;
        st.serialize_field("value", &self.value)?;
        st.serialize_field("sampled", &self.sampled)?;
        st.serialize_field("half", &self.half)?;
        st.serialize_field("at", &self.at)?;
        st.serialize_field("growth", &self.growth())?;
        st.serialize_field("refined", &self.refined())?;
        st.end()
    }
}

impl Serialize for Condition {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Condition", 6)?;
        st.serialize_field("gain", self.gain)?;
        st.serialize_field("actual", &self.actual)?;
        st.serialize_field("required", &self.required)?;
        st.serialize_field("slope", &self.slope)?;
        st.serialize_field("eta_max", &self.eta_max())?;
        st.serialize_field("holds", &self.holds())?;
        st.end()
    }
}

impl Serialize for Linearisation {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Linearisation", 7)?;
        st.serialize_field("states", &self.states)?;
        st.serialize_field("times", &self.times)?;
        // `worst()`, without its panic on no times.
        let worst = self
            .times
            .iter()
            .max_by(|a, b| a.max_re.total_cmp(&b.max_re));
        st.serialize_field("worst", &worst)?;
        st.serialize_field("max_residual", &self.max_residual())?;
        st.serialize_field("max_step_change", &self.max_step_change())?;
        st.serialize_field("unstable_times", &self.unstable_times())?;
        st.serialize_field("verdict", &self.verdict())?;
        st.end()
    }
}

impl Serialize for SampledLinearisation {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("SampledLinearisation", 6)?;
        st.serialize_field("rate_hz", &self.rate_hz)?;
        st.serialize_field("substeps", &self.substeps)?;
        st.serialize_field("times", &self.times)?;
        let worst = self
            .times
            .iter()
            .max_by(|a, b| a.radius.total_cmp(&b.radius));
        st.serialize_field("worst", &worst)?;
        st.serialize_field("unstable_times", &self.unstable_times())?;
        st.serialize_field("verdict", &self.verdict())?;
        st.end()
    }
}

/// One entry of a delay margin's scan.
#[derive(serde::Serialize)]
struct ScanPoint {
    delay_periods: f64,
    radius: f64,
}

impl Serialize for DelayMargin {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let scan: Vec<ScanPoint> = self
            .scan
            .iter()
            .map(|&(delay_periods, radius)| ScanPoint {
                delay_periods,
                radius,
            })
            .collect();
        let mut st = s.serialize_struct("DelayMargin", 6)?;
        st.serialize_field("rate_hz", &self.rate_hz)?;
        st.serialize_field("compensated_periods", &self.compensated)?;
        st.serialize_field("periods", &self.periods)?;
        st.serialize_field("seconds", &self.seconds())?;
        st.serialize_field("beyond_scan", &self.beyond_scan)?;
        st.serialize_field("scan", &scan)?;
        st.end()
    }
}

impl Serialize for Report {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // The way forward is ranked by the sampled loop when there is one,
        // as the text does.
        let moves = self
            .sensitivities
            .as_ref()
            .map(|x| x.moves(&self.gains, x.t_sampled.is_some()));
        let mut st = s.serialize_struct("Report", 11)?;
        st.serialize_field("model", &self.model)?;
        st.serialize_field("joints", &self.n)?;
        st.serialize_field("gains", &GainsJson(&self.gains))?;
        st.serialize_field("options", &self.options)?;
        st.serialize_field("bounds", &self.bounds)?;
        st.serialize_field("certificate", &self.certificate)?;
        st.serialize_field("linearisation", &self.linearisation)?;
        st.serialize_field("sampled", &self.sampled)?;
        st.serialize_field("delay_margins", &self.delay_margins)?;
        st.serialize_field("sensitivities", &self.sensitivities)?;
        st.serialize_field("way_forward", &moves)?;
        st.end()
    }
}

impl Serialize for FrictionCost {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("FrictionCost", 6)?;
        st.serialize_field("rate_hz", &self.rate_hz)?;
        st.serialize_field("feedforward", &self.feedforward)?;
        st.serialize_field("without", &self.without)?;
        st.serialize_field("with", &self.with)?;
        st.serialize_field("without_max", &self.without_max())?;
        st.serialize_field("with_max", &self.with_max())?;
        st.end()
    }
}

impl Serialize for SweepRun {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("SweepRun", 4)?;
        st.serialize_field("index", &self.index)?;
        st.serialize_field("mismatch", &self.mismatch)?;
        match &self.outcome {
            Ok(summary) => {
                st.serialize_field("summary", summary)?;
                st.serialize_field("error", &None::<String>)?;
            }
            Err(e) => {
                st.serialize_field("summary", &None::<crate::Summary>)?;
                st.serialize_field("error", &e.to_string())?;
            }
        }
        st.end()
    }
}

impl Serialize for SweepReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let c = &self.config;
        let mut st = s.serialize_struct("SweepReport", 10)?;
        st.serialize_field("model", &self.model)?;
        st.serialize_field("corners", &crate::sweep::CORNERS)?;
        st.serialize_field("random_runs", &c.random_runs)?;
        st.serialize_field("spread", &c.spread)?;
        st.serialize_field("seed", &c.seed)?;
        st.serialize_field("mode", &c.mode)?;
        st.serialize_field("duration", &c.duration)?;
        st.serialize_field("tracking_bound", &c.tracking_bound)?;
        st.serialize_field("stats", &self.stats())?;
        st.serialize_field("runs", &self.runs)?;
        st.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_numbers_are_null() {
        let b = Bound {
            value: f64::NAN,
            sampled: f64::INFINITY,
            half: 1.0,
            at: vec![f64::NEG_INFINITY],
        };
        let v: serde_json::Value =
            serde_json::from_str(&serde_json::to_string(&b).expect("serialises")).expect("parses");
        assert_eq!(v["value"], serde_json::Value::Null);
        assert_eq!(v["sampled"], serde_json::Value::Null);
        assert_eq!(v["at"][0], serde_json::Value::Null);
        assert_eq!(v["half"], 1.0);
    }

    #[test]
    fn gains_are_an_object_by_name() {
        let g = Gains {
            lambda1: vec![1.0, 2.0],
            kd: vec![3.0; 2],
            l1: vec![4.0; 2],
            k1: vec![5.0; 2],
            k2: vec![6.0; 2],
            l2: vec![7.0; 2],
        };
        let v = serde_json::to_value(GainsJson(&g)).expect("serialises");
        assert_eq!(v["lambda1"], serde_json::json!([1.0, 2.0]));
        assert_eq!(v["l2"], serde_json::json!([7.0, 7.0]));
        assert_eq!(v.as_object().map(|o| o.len()), Some(6));
    }
}
