//! Eigenvalue helpers of the linearisations: balancing, the largest real
//! part and the spectral radius (nalgebra's real Schur form).

use nalgebra::{DMatrix, Schur};

use super::CheckError;

/// Diagonal similarity scaling by powers of 2 (Parlett–Reinsch balancing):
/// same eigenvalues, better conditioned for the QR iteration.
pub(crate) fn balance(a: &mut DMatrix<f64>) {
    let m = a.nrows();
    for _ in 0..100 {
        let mut done = true;
        for i in 0..m {
            let c: f64 = (0..m).filter(|&k| k != i).map(|k| a[(k, i)].abs()).sum();
            let r: f64 = (0..m).filter(|&k| k != i).map(|k| a[(i, k)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut f = 1.0;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / 2.0 {
                cc *= 2.0;
                rr /= 2.0;
                f *= 2.0;
            }
            while cc >= rr * 2.0 {
                cc /= 2.0;
                rr *= 2.0;
                f /= 2.0;
            }
            if (c + r) * 0.95 > cc + rr {
                done = false;
                for k in 0..m {
                    a[(i, k)] /= f;
                    a[(k, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Largest real part of the eigenvalues of `a` and the |imaginary part| there.
pub(crate) fn max_real_eigenvalue(mut a: DMatrix<f64>) -> Result<(f64, f64), CheckError> {
    if a.iter().any(|x| !x.is_finite()) {
        return Err(CheckError::JacobianNotFinite("closed loop"));
    }
    balance(&mut a);
    let schur = Schur::try_new(a, f64::EPSILON, 100_000).ok_or(CheckError::Eigenvalues)?;
    let ev = schur.complex_eigenvalues();
    ev.iter()
        .map(|z| (z.re, z.im.abs()))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .ok_or(CheckError::NoEigenvalues)
}

/// Largest modulus of the eigenvalues of `a`.
pub(crate) fn spectral_radius(mut a: DMatrix<f64>) -> Result<f64, CheckError> {
    if a.iter().any(|x| !x.is_finite()) {
        return Err(CheckError::JacobianNotFinite("sampled-data loop"));
    }
    balance(&mut a);
    let schur = Schur::try_new(a, f64::EPSILON, 100_000).ok_or(CheckError::Eigenvalues)?;
    Ok(schur
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max))
}
