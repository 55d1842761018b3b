//! The zero-phase filter every regression column goes through, and the
//! exact discrete derivatives it is applied after.
//!
//! Why this way: the encoder signals are quantised and noisy, so their
//! second difference over one period is mostly noise (1e-5 rad / T² is
//! 10 rad/s² at 1 kHz). A Savitzky–Golay smoother (a local quadratic
//! fit, a symmetric FIR, so no phase lag and no delay bias) removes it.
//! It is linear and time-invariant, so it commutes with differencing and
//! with the motor equation: filtering *every* column of the regression
//! with the same kernel leaves the equation exact, and only the noise is
//! lost. The derivatives are the plain central differences, whose
//! relation to the held torque is exact (see [`held_torque_weights`]).

/// The Gaussian smoothing weights of standard deviation `sigma` samples,
/// over ±⌈4σ⌉ samples (the ends at e⁻⁸ of the centre, so the kernel and
/// its differences are smooth: its second difference is small, and so is
/// the noise it lets through into ẍ), normalised to sum 1.
pub fn gaussian(sigma: f64) -> Vec<f64> {
    let m = (4.0 * sigma).ceil().max(1.0) as usize;
    let w: Vec<f64> = (0..=2 * m)
        .map(|i| {
            let j = i as f64 - m as f64;
            (-0.5 * (j / sigma).powi(2)).exp()
        })
        .collect();
    let sum: f64 = w.iter().sum();
    w.into_iter().map(|v| v / sum).collect()
}

/// The Savitzky–Golay smoothing weights of a quadratic (equivalently
/// cubic) fit over `2m + 1` samples:
/// `c_j = 3 (3m² + 3m − 1 − 5 j²) / ((2m − 1)(2m + 1)(2m + 3))`.
pub fn savitzky_golay(m: usize) -> Vec<f64> {
    let mf = m as f64;
    let den = (2.0 * mf - 1.0) * (2.0 * mf + 1.0) * (2.0 * mf + 3.0);
    (0..=2 * m)
        .map(|i| {
            let j = i as f64 - mf;
            3.0 * (3.0 * mf * mf + 3.0 * mf - 1.0 - 5.0 * j * j) / den
        })
        .collect()
}

/// `y` filtered by the symmetric kernel `c` (length 2m + 1): entry k for
/// m ≤ k < len − m, NaN at the ends where the window does not fit.
pub fn smooth(y: &[f64], c: &[f64]) -> Vec<f64> {
    let m = c.len() / 2;
    let mut out = vec![f64::NAN; y.len()];
    if y.len() < c.len() {
        return out;
    }
    for (k, o) in out.iter_mut().enumerate().skip(m).take(y.len() - 2 * m) {
        *o = c.iter().zip(&y[k - m..=k + m]).map(|(a, b)| a * b).sum();
    }
    out
}

/// Central first difference `(y_{k+1} − y_{k−1}) / 2T` (NaN at the ends).
pub fn first_difference(y: &[f64], period: f64) -> Vec<f64> {
    let mut out = vec![f64::NAN; y.len()];
    for k in 1..y.len().saturating_sub(1) {
        out[k] = (y[k + 1] - y[k - 1]) / (2.0 * period);
    }
    out
}

/// Central second difference `(y_{k+1} − 2 y_k + y_{k−1}) / T²` (NaN at
/// the ends): exactly the triangle-weighted mean of ÿ over
/// `[t_k − T, t_k + T]`.
pub fn second_difference(y: &[f64], period: f64) -> Vec<f64> {
    let mut out = vec![f64::NAN; y.len()];
    for k in 1..y.len().saturating_sub(1) {
        out[k] = (y[k + 1] - 2.0 * y[k] + y[k - 1]) / (period * period);
    }
    out
}

/// The standard deviation of the white noise on the readings `y`, from
/// their fourth difference (`Δ⁴` of white noise has variance 70 σ²; of
/// the arm's motion, sampled at 1 kHz, next to nothing).
pub fn reading_noise(y: &[f64]) -> f64 {
    let d4: Vec<f64> = y
        .windows(5)
        .map(|w| w[0] - 4.0 * w[1] + 6.0 * w[2] - 4.0 * w[3] + w[4])
        .collect();
    if d4.is_empty() {
        return 0.0;
    }
    (d4.iter().map(|v| v * v).sum::<f64>() / (70.0 * d4.len() as f64)).sqrt()
}

/// The full convolution of `a` and `b`.
pub fn convolve(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// The inner product of two kernels centred on the same sample (`a` and
/// `b` of odd lengths).
pub fn centred_dot(a: &[f64], b: &[f64]) -> f64 {
    let (la, lb) = (a.len() / 2, b.len() / 2);
    let m = la.min(lb);
    (0..=2 * m).map(|i| a[la - m + i] * b[lb - m + i]).sum()
}

/// The torque the second difference of x1 at t_k sees under a delay of
/// `delay` periods: with a zero-order hold the torque sent at t_j acts on
/// `[t_j + delay·T, t_{j+1} + delay·T)`, and the triangle-weighted mean
/// of that over `[t_k − T, t_k + T]` is `w0 u_{k−m} + w1 u_{k−m−1} + w2
/// u_{k−m−2}` with `m = ⌊delay⌋`, `f = delay − m` and the weights
/// returned (`(m, [w0, w1, w2])`; `w0 = (1 − f)²/2`, `w2 = f²/2`).
pub fn held_torque_weights(delay: f64) -> (usize, [f64; 3]) {
    let m = delay.floor().max(0.0);
    let f = delay - m;
    let w0 = 0.5 * (1.0 - f) * (1.0 - f);
    let w2 = 0.5 * f * f;
    (m as usize, [w0, 1.0 - w0 - w2, w2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smoother_keeps_quadratics_and_the_differences_are_exact_on_them() {
        let c = savitzky_golay(5);
        assert!((c.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let y: Vec<f64> = (0..40)
            .map(|k| {
                let t = k as f64 * 0.01;
                1.0 + 2.0 * t - 3.0 * t * t
            })
            .collect();
        let s = smooth(&y, &c);
        for k in 5..35 {
            assert!((s[k] - y[k]).abs() < 1e-12);
        }
        assert!(s[0].is_nan() && s[39].is_nan());
        let d2 = second_difference(&y, 0.01);
        assert!((d2[10] + 6.0).abs() < 1e-9);
        let d1 = first_difference(&y, 0.01);
        assert!((d1[10] - (2.0 - 6.0 * 0.1)).abs() < 1e-9);
        assert_eq!(held_torque_weights(1.0), (1, [0.5, 0.5, 0.0]));
        let (m, w) = held_torque_weights(2.5);
        assert_eq!(m, 2);
        assert!((w[0] - 0.125).abs() < 1e-15 && (w[2] - 0.125).abs() < 1e-15);
    }
}
