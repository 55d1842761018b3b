//! Linear least squares with standard errors: the columns scaled to unit
//! norm, then nalgebra's SVD (so a badly scaled design, e.g. K ≈ 1e4
//! beside J ≈ 0.5, loses no precision), one design solved for many
//! targets (the delay grid changes only the target).

use nalgebra::{DMatrix, DVector};

/// One fit: the parameters, their standard errors, the residual.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// The least-squares parameters, one per column.
    pub beta: Vec<f64>,
    /// Their standard errors, `sqrt(σ² (XᵀX)⁻¹_jj)` with σ² the residual
    /// variance (infinite for a direction the data does not see).
    pub std_error: Vec<f64>,
    /// The root-mean-square residual, in the target's unit.
    pub rms_residual: f64,
    /// The root-mean-square target (to say what fraction is explained).
    pub rms_target: f64,
}

/// A design matrix, factorised once.
pub struct Design {
    x: DMatrix<f64>,
    scale: Vec<f64>,
    svd: nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
    rank_tol: f64,
}

impl Design {
    /// The design with `columns` (each of the same length, rows ≥ columns);
    /// `None` when a column is all zero or the shapes do not fit.
    pub fn new(columns: &[Vec<f64>]) -> Option<Design> {
        let p = columns.len();
        let rows = columns.first()?.len();
        if rows <= p || columns.iter().any(|c| c.len() != rows) {
            return None;
        }
        let mut scale = Vec::with_capacity(p);
        let mut x = DMatrix::zeros(rows, p);
        for (j, c) in columns.iter().enumerate() {
            let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return None;
            }
            scale.push(norm);
            for (i, v) in c.iter().enumerate() {
                x[(i, j)] = v / norm;
            }
        }
        let svd = x.clone().svd(true, true);
        let smax = svd.singular_values.max();
        Some(Design {
            x,
            scale,
            svd,
            rank_tol: 1e-10 * smax,
        })
    }

    /// The ratio of the scaled design's largest and smallest singular
    /// values (1: orthogonal columns; large: columns the data cannot tell
    /// apart).
    pub fn condition(&self) -> f64 {
        let s = &self.svd.singular_values;
        s.max() / s.min()
    }

    /// The fit of `y` with the regressors' own noise taken out: with
    /// `noise` the covariance of one row's column noise (p × p, in the
    /// columns' units), the bias-compensated least squares `β = (XᵀX −
    /// rows · Σ)⁻¹ Xᵀ y` (the plain fit shrinks a coefficient whose
    /// column is noisy towards 0: errors in variables). Falls back to the
    /// plain fit when the compensated matrix is not positive definite.
    pub fn fit_compensated(&self, y: &[f64], noise: &DMatrix<f64>) -> Fit {
        let rows = self.x.nrows();
        let p = self.x.ncols();
        if noise.nrows() != p || noise.ncols() != p {
            return self.fit(y);
        }
        let mut a = self.x.transpose() * &self.x;
        for i in 0..p {
            for j in 0..p {
                a[(i, j)] -= rows as f64 * noise[(i, j)] / (self.scale[i] * self.scale[j]);
            }
        }
        let Some(chol) = a.clone().cholesky() else {
            return self.fit(y);
        };
        let yv = DVector::from_column_slice(y);
        let beta_s = chol.solve(&(self.x.transpose() * &yv));
        let r = &yv - &self.x * &beta_s;
        let rss = r.norm_squared();
        let sigma2 = rss / (rows - p) as f64;
        let inv = chol.inverse();
        Fit {
            beta: (0..p).map(|j| beta_s[j] / self.scale[j]).collect(),
            std_error: (0..p)
                .map(|j| (sigma2 * inv[(j, j)]).sqrt() / self.scale[j])
                .collect(),
            rms_residual: (rss / rows as f64).sqrt(),
            rms_target: (yv.norm_squared() / rows as f64).sqrt(),
        }
    }

    /// The mean square of column `j` (its unit squared).
    pub fn mean_square(&self, j: usize) -> f64 {
        self.scale
            .get(j)
            .map_or(0.0, |s| s * s / self.x.nrows() as f64)
    }

    /// The least-squares fit of `y` (one entry per row).
    pub fn fit(&self, y: &[f64]) -> Fit {
        let rows = self.x.nrows();
        let p = self.x.ncols();
        let yv = DVector::from_column_slice(y);
        let (Some(u), Some(vt)) = (&self.svd.u, &self.svd.v_t) else {
            return Fit {
                beta: vec![f64::NAN; p],
                std_error: vec![f64::INFINITY; p],
                rms_residual: f64::NAN,
                rms_target: f64::NAN,
            };
        };
        let s = &self.svd.singular_values;
        let uty = u.transpose() * &yv;
        let mut beta_s = DVector::zeros(p);
        for k in 0..p {
            if s[k] > self.rank_tol {
                beta_s += vt.row(k).transpose() * (uty[k] / s[k]);
            }
        }
        let r = &yv - &self.x * &beta_s;
        let rss = r.norm_squared();
        let sigma2 = rss / (rows - p) as f64;
        let std_error = (0..p)
            .map(|j| {
                let mut var = 0.0;
                for k in 0..p {
                    if s[k] > self.rank_tol {
                        var += (vt[(k, j)] / s[k]).powi(2);
                    } else if vt[(k, j)].abs() > 1e-8 {
                        return f64::INFINITY;
                    }
                }
                (sigma2 * var).sqrt() / self.scale[j]
            })
            .collect();
        Fit {
            beta: (0..p).map(|j| beta_s[j] / self.scale[j]).collect(),
            std_error,
            rms_residual: (rss / rows as f64).sqrt(),
            rms_target: (yv.norm_squared() / rows as f64).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_badly_scaled_line_and_flags_a_repeated_column() {
        let a: Vec<f64> = (0..50).map(|k| k as f64).collect();
        let b: Vec<f64> = (0..50).map(|k| 1e4 * ((k as f64) * 0.3).sin()).collect();
        let y: Vec<f64> = (0..50)
            .map(|k| 0.5 * a[k] + 2e-3 * b[k] + if k % 2 == 0 { 1e-3 } else { -1e-3 })
            .collect();
        let d = Design::new(&[a.clone(), b]).unwrap();
        let f = d.fit(&y);
        assert!((f.beta[0] - 0.5).abs() < 1e-4 && (f.beta[1] - 2e-3).abs() < 1e-7);
        assert!(f.std_error[0] > 0.0 && f.std_error[0] < 1e-4);
        let twice: Vec<f64> = a.iter().map(|v| 2.0 * v).collect();
        let d = Design::new(&[a, twice]).unwrap();
        assert!(d.condition() > 1e8);
        assert!(d.fit(&y).std_error[0].is_infinite());
    }
}
