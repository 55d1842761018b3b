//! The one conversion between the run-time layer's slices and the
//! generated code's `[f64; N]` arrays: every length checked, a wrong one an
//! [`Error::Length`] naming the argument.

use fjcore::{ControlOutput, Gains, LawInputs, ReferenceSample};

use super::Error;

/// `s` as `[f64; N]`, or the [`Error::Length`] naming `what`: the one
/// conversion from a run-time slice to the generated code's arrays.
pub(super) fn array<const N: usize>(what: &'static str, s: &[f64]) -> Result<[f64; N], Error> {
    s.try_into().map_err(|_| Error::Length {
        what,
        found: s.len(),
        expected: N,
    })
}

/// Copies `values` into `out`, or the [`Error::Length`] naming `what`.
pub(super) fn write(what: &'static str, out: &mut [f64], values: &[f64]) -> Result<(), Error> {
    if out.len() != values.len() {
        return Err(Error::Length {
            what,
            found: out.len(),
            expected: values.len(),
        });
    }
    out.copy_from_slice(values);
    Ok(())
}

/// The gains as arrays, each checked for length; not checked for sign.
pub(super) fn gains_array<const N: usize>(g: &Gains<&[f64]>) -> Result<Gains<[f64; N]>, Error> {
    Ok(Gains {
        lambda1: array("gains.lambda1", g.lambda1)?,
        kd: array("gains.kd", g.kd)?,
        l1: array("gains.l1", g.l1)?,
        k1: array("gains.k1", g.k1)?,
        k2: array("gains.k2", g.k2)?,
        l2: array("gains.l2", g.l2)?,
    })
}

/// The reference sample as arrays, each part checked for length.
pub(super) fn reference_array<const N: usize>(
    r: &ReferenceSample<&[f64]>,
) -> Result<ReferenceSample<[f64; N]>, Error> {
    Ok(ReferenceSample {
        q1d: array("reference.q1d", r.q1d)?,
        q1d_dot: array("reference.q1d_dot", r.q1d_dot)?,
        q1d_ddot: array("reference.q1d_ddot", r.q1d_ddot)?,
        q1d_d3: array("reference.q1d_d3", r.q1d_d3)?,
        q1d_d4: array("reference.q1d_d4", r.q1d_d4)?,
    })
}

/// The law's inputs as arrays, each checked for length.
pub(super) fn inputs_array<const N: usize>(
    x: &LawInputs<&[f64]>,
) -> Result<LawInputs<[f64; N]>, Error> {
    Ok(LawInputs {
        q1: array("q1", x.q1)?,
        x1: array("x1", x.x1)?,
        p1: array("p1", x.p1)?,
        p2: array("p2", x.p2)?,
        q1d: array("q1d", x.q1d)?,
        q1d_dot: array("q1d_dot", x.q1d_dot)?,
        q1d_ddot: array("q1d_ddot", x.q1d_ddot)?,
        q1d_d3: array("q1d_d3", x.q1d_d3)?,
        q1d_d4: array("q1d_d4", x.q1d_d4)?,
    })
}

/// Writes the law's outputs into `out`, each part checked for length.
pub(super) fn write_output<const N: usize>(
    out: &mut ControlOutput<&mut [f64]>,
    o: &ControlOutput<[f64; N]>,
) -> Result<(), Error> {
    write("out.u", out.u, &o.u)?;
    write("out.p1_dot", out.p1_dot, &o.p1_dot)?;
    write("out.p2_dot", out.p2_dot, &o.p2_dot)?;
    write("out.v", out.v, &o.v)
}

/// Checks every part of `out` has N entries before anything is computed,
/// so that a refused call leaves the controller unchanged.
pub(super) fn check_output<const N: usize>(out: &ControlOutput<&mut [f64]>) -> Result<(), Error> {
    for (what, v) in [
        ("out.u", &out.u),
        ("out.p1_dot", &out.p1_dot),
        ("out.p2_dot", &out.p2_dot),
        ("out.v", &out.v),
    ] {
        if v.len() != N {
            return Err(Error::Length {
                what,
                found: v.len(),
                expected: N,
            });
        }
    }
    Ok(())
}
