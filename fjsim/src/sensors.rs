//! The position sensors of a sampled-data run: encoder quantization and
//! seeded Gaussian noise on what the controller reads.

/// The position sensors of a sampled-data run: what the controller reads
/// instead of the exact q1 and x1 (only with [`Mode::Sampled`](super::Mode::Sampled)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sensors {
    /// Encoder resolution on both q1 and x1, counts per revolution: a
    /// reading is the nearest multiple of 2π / counts. `None`: exact.
    pub encoder_counts: Option<f64>,
    /// The motor encoder's resolution on x1 when it differs from the link's
    /// (it sits before the gearbox: counts per motor revolution times the
    /// gear ratio, per revolution of x1); `None`: `encoder_counts`.
    pub motor_encoder_counts: Option<f64>,
    /// Standard deviation of additive Gaussian noise on every position
    /// reading (after quantization), rad; 0: none.
    pub noise_std: f64,
    /// Seed of the noise (ChaCha8, so the same seed gives the same run on
    /// every platform).
    pub seed: u64,
}

impl Sensors {
    /// Encoder counts ≥ 1 and a finite noise deviation ≥ 0; else what is
    /// wrong, in words.
    ///
    /// # Errors
    /// The first value out of range.
    pub fn validate(&self) -> Result<(), String> {
        for c in [self.encoder_counts, self.motor_encoder_counts]
            .into_iter()
            .flatten()
        {
            if !(c.is_finite() && c >= 1.0) {
                return Err(format!("encoder counts per revolution = {c}: need ≥ 1"));
            }
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return Err(format!(
                "noise standard deviation = {}: need ≥ 0",
                self.noise_std
            ));
        }
        Ok(())
    }

    /// True when the controller reads exact positions.
    pub fn is_exact(&self) -> bool {
        self.encoder_counts.is_none()
            && self.motor_encoder_counts.is_none()
            && self.noise_std == 0.0
    }
}

/// [`Sensors`] with its noise generator.
pub(crate) struct SensorModel {
    step: Option<f64>,
    motor_step: Option<f64>,
    noise: Option<rand_distr::Normal<f64>>,
    rng: rand_chacha::ChaCha8Rng,
}

impl SensorModel {
    pub(crate) fn new(s: Sensors) -> Self {
        use rand::SeedableRng;
        SensorModel {
            step: s.encoder_counts.map(|c| std::f64::consts::TAU / c),
            motor_step: s
                .motor_encoder_counts
                .or(s.encoder_counts)
                .map(|c| std::f64::consts::TAU / c),
            // validate() has checked noise_std is finite and ≥ 0.
            noise: (s.noise_std > 0.0)
                .then(|| rand_distr::Normal::new(0.0, s.noise_std).ok())
                .flatten(),
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(s.seed),
        }
    }

    /// The link encoders' readings of the exact positions `y` into `out`.
    pub(crate) fn read(&mut self, y: &[f64], out: &mut [f64]) {
        self.read_with(self.step, y, out);
    }

    /// The motor encoders' readings of the exact x1 `y` into `out`.
    pub(crate) fn read_motor(&mut self, y: &[f64], out: &mut [f64]) {
        self.read_with(self.motor_step, y, out);
    }

    fn read_with(&mut self, step: Option<f64>, y: &[f64], out: &mut [f64]) {
        use rand_distr::Distribution;
        for (o, &v) in out.iter_mut().zip(y) {
            let q = match step {
                Some(d) => (v / d).round() * d,
                None => v,
            };
            *o = match &self.noise {
                Some(nd) => q + nd.sample(&mut self.rng),
                None => q,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{SensorModel, Sensors};

    #[test]
    fn encoder_readings_are_the_nearest_count() {
        let counts = 4096.0;
        let step = std::f64::consts::TAU / counts;
        let mut s = SensorModel::new(Sensors {
            encoder_counts: Some(counts),
            ..Sensors::default()
        });
        let y: Vec<f64> = (0..1000).map(|k| -3.0 + 0.00613 * k as f64).collect();
        let mut out = vec![0.0; y.len()];
        s.read(&y, &mut out);
        for (t, r) in y.iter().zip(&out) {
            assert!((t - r).abs() <= 0.5 * step + 1e-15, "{t} read as {r}");
            let k = r / step;
            assert!((k - k.round()).abs() < 1e-9, "{r} is not a whole count");
        }
    }

    #[test]
    fn noise_has_the_asked_spread() {
        let mut s = SensorModel::new(Sensors {
            noise_std: 1e-3,
            seed: 5,
            ..Sensors::default()
        });
        let y = vec![0.25; 20_000];
        let mut out = vec![0.0; y.len()];
        s.read(&y, &mut out);
        let mean = out.iter().sum::<f64>() / out.len() as f64;
        let var = out.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / out.len() as f64;
        assert!((mean - 0.25).abs() < 5e-5, "{mean}");
        assert!((var.sqrt() - 1e-3).abs() < 3e-5, "{}", var.sqrt());
    }
}
