//! The text of a [`Report`]: what `fj check` prints after the model
//! checks.

use std::fmt;

use super::linearise::Verdict;
use super::{Bound, Certificate, Report};

fn g4(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if !x.is_finite() {
        format!("{x}")
    } else if x.abs() >= 1e5 || x.abs() < 1e-3 {
        format!("{x:.4e}")
    } else {
        format!("{:.5}", x)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b = &self.bounds;
        let o = &self.options;
        writeln!(f, "\ngains: {}", gains_line(&self.gains))?;
        writeln!(
            f,
            "\nbounds (paper P1, P2, A1, A2, after (26) and (29)) over {}:",
            if b.limits_from_model {
                "the model's joint limits"
            } else {
                "[-pi, pi] per joint (the model has no [limits])"
            }
        )?;
        writeln!(
            f,
            "  sampled with {} seeded random points (seed {}) per bound, best {} refined by coordinate ascent.",
            o.samples, o.seed, o.refine
        )?;
        writeln!(
            f,
            "  Sampled maxima are LOWER estimates of the true suprema: the certificate below is optimistic."
        )?;
        writeln!(
            f,
            "  {:<8} {:>12} {:>12} {:>12}  what",
            "bound", "value", "N/2 -> N", "refined"
        )?;
        let row = |f: &mut fmt::Formatter<'_>, name: &str, x: &Bound, what: &str| {
            writeln!(
                f,
                "  {:<8} {:>12} {:>11.2}% {:>11.2}%  {what}",
                name,
                g4(x.value),
                100.0 * x.growth(),
                100.0 * x.refined()
            )
        };
        row(f, "D_M", &b.d_max, "max ||D(q1)||_2")?;
        row(f, "D_m", &b.d_min_inv, "max ||D(q1)^-1||_2 = 1/min eig D")?;
        row(f, "C_M", &b.c_max, "max ||C(q1, x)||_2 over unit x")?;
        row(
            f,
            "beta1",
            &b.beta1,
            "max ||d alpha1/d q1||_2 (q1 in box, t in scenario, ||r1_hat|| <= V_M)",
        )?;
        row(
            f,
            "mu1",
            &b.mu1,
            "max ||d alpha2/d q1||_2 (same domain; x1, p1, reference fixed)",
        )?;
        writeln!(f, "  {:<8} {:>12}  exact (box corners)", "P_M", g4(b.p_max))?;
        writeln!(
            f,
            "  d0..d4   {}  (grid of {} points over the scenario)",
            b.d.iter().map(|x| g4(*x)).collect::<Vec<_>>().join(", "),
            b.d_grid
        )?;
        writeln!(
            f,
            "  lambda_max^K = {}, lambda_max^(J^-1 B) = {}",
            g4(b.lambda_k),
            g4(b.lambda_jb)
        )?;
        writeln!(f, "\nthe paper's sufficient conditions (end of section 3):")?;
        match &self.certificate {
            Some(c) => write_certificate(f, c)?,
            None => writeln!(
                f,
                "  not evaluated: the paper states them for scalar gains, and these gains differ between joints (the linearised checks below hold for any gains)"
            )?,
        }
        let l = &self.linearisation;
        let w = l.worst();
        writeln!(
            f,
            "\nlinearised closed loop ({} states: plant q1, dq1, x1, x2 and observers p1, p2) along the reference at {} times:",
            l.states,
            l.times.len()
        )?;
        writeln!(
            f,
            "  {:>8} {:>14} {:>12} {:>12} {:>12}",
            "t", "max Re(eig)", "|Im| there", "residual", "h vs h/10"
        )?;
        for ft in &l.times {
            writeln!(
                f,
                "  {:>8.3} {:>14.6e} {:>12} {:>12.2e} {:>12.2e}",
                ft.t,
                ft.max_re,
                g4(ft.im_at_max),
                ft.residual,
                ft.step_change
            )?;
        }
        writeln!(
            f,
            "  operating point residual ||f(t, s*) - ds*/dt|| / max(||ds*/dt||, 1) <= {:.2e}; Jacobian step change (relative, max Re) <= {:.2e}",
            l.max_residual(),
            l.max_step_change()
        )?;
        match l.verdict() {
            Verdict::Unstable if l.unstable_times() == l.times.len() => writeln!(
                f,
                "  verdict: locally unstable along the reference (max Re lambda = {:.4e} > 0 at t = {}; > 0 at every sampled time): these gains cannot work",
                w.max_re,
                g4(w.t)
            )?,
            Verdict::Unstable => writeln!(
                f,
                "  verdict: locally unstable along the reference (max Re lambda = {:.4e} > 0 at t = {}; > 0 at {} of {} sampled times): errors grow while it is positive and decay while it is negative; unless the decay wins every period these gains cannot work, and even then small errors burst (planar3 with kd = 7, measured: 1e-13 -> 1e-7 rad in 3 s): do not rely on them",
                w.max_re,
                g4(w.t),
                l.unstable_times(),
                l.times.len()
            )?,
            Verdict::Stable => writeln!(
                f,
                "  verdict: locally stable at all sampled times (max Re lambda = {:.4e} at t = {}; frozen-time linearisation; sufficient neither for local nor global stability of the time-varying loop, but a positive value is a reliable warning)",
                w.max_re,
                g4(w.t)
            )?,
            Verdict::Undecided => writeln!(
                f,
                "  verdict: undecided (max Re lambda = {:.4e} at t = {} is within the finite-difference error of 0)",
                w.max_re,
                g4(w.t)
            )?,
        }
        if let Some(sl) = &self.sampled {
            writeln!(
                f,
                "\nsampled-data loop at {} Hz (law on exact samples, u held, observers by forward Euler: Controller::step), one period linearised along the reference at {} times (plant by RK4, {} steps per period):",
                g4(sl.rate_hz),
                sl.times.len(),
                sl.substeps
            )?;
            writeln!(
                f,
                "  {:>8} {:>16} {:>12}",
                "t", "spectral radius", "h vs h/10"
            )?;
            for ft in &sl.times {
                writeln!(
                    f,
                    "  {:>8.3} {:>16.9} {:>12.2e}",
                    ft.t, ft.radius, ft.step_change_abs
                )?;
            }
            let w = sl.worst();
            match sl.verdict() {
                Verdict::Unstable => writeln!(
                    f,
                    "  verdict: locally unstable at {} Hz (spectral radius {:.6} > 1 at t = {}; > 1 at {} of {} sampled times): sample faster, or move the gains as below",
                    g4(sl.rate_hz),
                    w.radius,
                    g4(w.t),
                    sl.unstable_times(),
                    sl.times.len()
                )?,
                Verdict::Stable => writeln!(
                    f,
                    "  verdict: locally stable at {} Hz at all sampled times (largest spectral radius {:.6} at t = {}; frozen-time, like the continuous one)",
                    g4(sl.rate_hz),
                    w.radius,
                    g4(w.t)
                )?,
                Verdict::Undecided => writeln!(
                    f,
                    "  verdict: undecided at {} Hz (spectral radius {:.6} at t = {} is within the finite-difference error of 1)",
                    g4(sl.rate_hz),
                    w.radius,
                    g4(w.t)
                )?,
            }
        }
        for m in &self.delay_margins {
            write_delay_margin(f, m)?;
        }
        if let Some(sens) = &self.sensitivities {
            write_sensitivities(f, sens, &self.gains)?;
            let rate = self
                .options
                .rate_hz
                .map_or(String::new(), |r| format!(" --rate {}", g4(r)));
            writeln!(
                f,
                "  or let fj tune move every gain per joint: `fj tune {}{rate}` finds gains stable with margin, at the corners of ±20 % mismatch and within the torque limits, or says why none are (add --write to keep them in the model file)",
                self.model
            )?;
        }
        Ok(())
    }
}

/// One delay margin: what the controller compensates, the largest delay
/// that keeps the loop stable, in periods and seconds.
fn write_delay_margin(f: &mut fmt::Formatter<'_>, m: &super::DelayMargin) -> fmt::Result {
    let who = if m.compensated > 0.0 {
        format!(
            "controller told a loop delay of {} periods (observers fed the acting torque, law at the predicted state)",
            g4(m.compensated)
        )
    } else {
        "controller told nothing of its drive".to_string()
    };
    writeln!(
        f,
        "
delay margin at {} Hz, {who}: the sampled loop with the plant's loop delay (actuation plus measurement, held torques in the state) linearised at the same times:",
        g4(m.rate_hz)
    )?;
    let scan: Vec<String> = m
        .scan
        .iter()
        .map(|(d, r)| format!("{}: {:.6}", g4(*d), r))
        .collect();
    writeln!(
        f,
        "  largest spectral radius by delay (periods): {}",
        scan.join(", ")
    )?;
    match (m.periods, m.seconds()) {
        (Some(p), Some(s)) if m.beyond_scan => writeln!(
            f,
            "  delay margin: at least {} periods ({:.4e} s): still stable at the end of the scan",
            g4(p),
            s
        ),
        (Some(p), Some(s)) => writeln!(
            f,
            "  delay margin: {} periods ({:.4e} s): stable up to it, unstable beyond (to 0.01 periods)",
            g4(p),
            s
        ),
        _ => writeln!(
            f,
            "  delay margin: none: unstable already at a loop delay of {} periods",
            g4(m.compensated)
        ),
    }
}

/// Which way to move the gains: the table and the advice it gives.
fn write_sensitivities(
    f: &mut fmt::Formatter<'_>,
    s: &super::Sensitivities,
    gains: &crate::Gains,
) -> fmt::Result {
    writeln!(
        f,
        "
which way to move the gains (each scaled on every joint; change per unit ln g, i.e. per factor e; negative: raising it helps):"
    )?;
    let sampled = s.t_sampled.is_some();
    match s.t_sampled {
        Some(ts) => writeln!(
            f,
            "  {:<8} {:>22} {:>22}",
            "gain",
            format!("d maxRe/d ln g (t={})", g4(s.t)),
            format!("d radius/d ln g (t={})", g4(ts))
        )?,
        None => writeln!(
            f,
            "  {:<8} {:>22}",
            "gain",
            format!("d maxRe/d ln g (t={})", g4(s.t))
        )?,
    }
    for g in &s.gains {
        match g.radius {
            Some(r) => writeln!(f, "  {:<8} {:>22} {:>22}", g.gain, g4(g.max_re), g4(r))?,
            None => writeln!(f, "  {:<8} {:>22}", g.gain, g4(g.max_re))?,
        }
    }
    let moves: Vec<String> = s
        .moves(gains, sampled)
        .iter()
        .map(|m| {
            format!(
                "{} {} (e.g. --gain {}={})",
                if m.raise { "raise" } else { "lower" },
                m.gain,
                m.gain,
                g4(m.suggested)
            )
        })
        .collect();
    if moves.is_empty() {
        writeln!(f, "  no gain moves the worst mode measurably from here")
    } else {
        writeln!(
            f,
            "  way forward ({}, largest effect first): {}; re-run fj check with the new gains (the effect is local: check, then step again)",
            if sampled {
                "for the sampled loop"
            } else {
                "for the continuous loop"
            },
            moves.join(", ")
        )
    }
}

/// The paper's conditions, one row per gain.
fn write_certificate(f: &mut fmt::Formatter<'_>, c: &Certificate) -> fmt::Result {
    let l1 = c
        .conditions
        .iter()
        .find(|k| k.gain == "l1")
        .map_or(f64::NAN, |k| k.actual);
    writeln!(
        f,
        "  start: ||e1(0)|| = {}, ||r1(0)|| = {}; V_M = d1 + ||r1(0)|| + lambda1 ||e1(0)|| = {} (smallest V_M with the start in D_R, (30): {})",
        g4(c.e1_0),
        g4(c.r1_0),
        g4(c.v_m),
        if c.start_in_region { "holds" } else { "fails" }
    )?;
    writeln!(
        f,
        "  gamma = {} (the printed kappa2 has -1/2 where V1's derivation has -gamma/2); sigma = gamma - C_M V_M / 2 = {} ({})",
        g4(c.gamma),
        g4(c.sigma),
        if c.sigma > 0.0 { "> 0" } else { "<= 0: fails" }
    )?;
    writeln!(
        f,
        "  {:<8} {:>12} {:>12} {:>12}  {:>12}",
        "gain", "actual", "need (eta=0)", "per unit eta", "largest eta"
    )?;
    for k in &c.conditions {
        writeln!(
            f,
            "  {:<8} {:>12} {:>12} {:>12}  {:>12}{}",
            k.gain,
            g4(k.actual),
            g4(k.required),
            g4(k.slope),
            g4(k.eta_max()),
            if k.holds() { "" } else { "  FAILS" }
        )?;
    }
    writeln!(
        f,
        "  simple comparison: l1 = {} {} kd*D_m = {}",
        g4(l1),
        if l1 >= c.kd_dm { ">=" } else { "<" },
        g4(c.kd_dm)
    )?;
    match c.eta {
        Some(eta) => writeln!(
            f,
            "  certified: eta = {} (exponential rate of (30)'s V3 bound, from sampled bounds; indicative: the paper's (14) drops a D^-1 K z1 term)",
            g4(eta)
        )?,
        None => {
            let failing: Vec<&str> = c.failing().iter().map(|k| k.gain).collect();
            let mut why = Vec::new();
            if c.sigma <= 0.0 {
                why.push("sigma <= 0".to_string());
            }
            if !failing.is_empty() {
                why.push(format!("failing: {}", failing.join(", ")));
            }
            writeln!(
                f,
                "  the paper's sufficient conditions do not certify these gains ({})",
                why.join("; ")
            )?
        }
    }
    Ok(())
}

/// `lambda1 = 2, kd = …` for gains equal on every joint, else each gain's
/// per-joint values (`kd = [2, 2, 1]`).
pub(crate) fn gains_line(g: &crate::Gains) -> String {
    let g = g.as_ref::<[f64]>();
    fjcore::GAIN_NAMES
        .iter()
        .zip(g.to_array())
        .map(|(name, v)| match v.first() {
            Some(first) if v.iter().all(|x| x == first) => format!("{name} = {}", g4(*first)),
            _ => format!(
                "{name} = [{}]",
                v.iter().map(|x| g4(*x)).collect::<Vec<_>>().join(", ")
            ),
        })
        .collect::<Vec<_>>()
        .join(", ")
}
