//! The text of `fj tune`: the `[gains]` block, the value of every
//! constraint, the simulated run with the gains found, and, when nothing
//! works, the cause.

use std::fmt::{self, Write as _};

use fjcore::GAIN_NAMES;

use super::evaluate::{Evaluation, MAX_EULER_FACTOR, MAX_SATURATED, RunCheck, TRACKING_BOUND};
use super::{Candidate, RateResult, TimeScales, TuneReport, Verification};
use crate::Gains;
use crate::sweep::draw;

/// One gain as TOML: a number when every joint has the same value, else an
/// array.
pub fn toml_value(values: &[f64]) -> String {
    let num = |v: f64| {
        let s = format!("{v}");
        if s.contains(['.', 'e', 'E']) || s.contains("inf") || s.contains("NaN") {
            s
        } else {
            format!("{s}.0")
        }
    };
    match values.split_first() {
        Some((first, rest)) if rest.iter().all(|v| v == first) => num(*first),
        _ => format!(
            "[{}]",
            values
                .iter()
                .map(|v| num(*v))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The `[gains]` table of `gains`, one line per gain.
pub fn gains_block(gains: &Gains) -> String {
    let mut s = String::from("[gains]\n");
    for name in GAIN_NAMES {
        if let Some(v) = gains.get(name) {
            let _ = writeln!(s, "{name} = {}", toml_value(v));
        }
    }
    s
}

fn yes(ok: bool) -> &'static str {
    if ok { "yes" } else { "NO" }
}

fn factors(corner: usize, spread: f64) -> String {
    let m = draw(corner, spread, 0);
    format!(
        "D,C ×{:.2}, g ×{:.2}, K ×{:.2}, J ×{:.2}, B ×{:.2}",
        m.inertia, m.gravity, m.stiffness, m.actuator_inertia, m.actuator_damping
    )
}

fn write_run(f: &mut fmt::Formatter<'_>, run: &RunCheck, limits: Option<&[f64]>) -> fmt::Result {
    if let Some(e) = &run.error {
        return writeln!(f, "  the run stopped: {e}");
    }
    writeln!(
        f,
        "  {:<10} {:>14} {:>16} {:>12} {:>10}",
        "joint", "max |e1_i|", "last ¼ max |e1_i|", "max |u_i|", "limit"
    )?;
    for i in 0..run.max_e1_joint.len() {
        let limit = limits.map_or("none".to_string(), |l| format!("{:.4e}", l[i]));
        writeln!(
            f,
            "  {:<10} {:>14.4e} {:>16.4e} {:>12.4e} {:>10}",
            format!("joint {}", i + 1),
            run.max_e1_joint[i],
            run.late_e1_joint[i],
            run.max_u_joint[i],
            limit
        )?;
    }
    writeln!(f, "  {:<10} {:>14} {:>16} {:>12}", "", "rad", "rad", "N·m")?;
    writeln!(
        f,
        "  torque clipped at {} of {} samples ({:.2} %)",
        run.saturated,
        run.samples,
        100.0 * run.saturated_fraction()
    )
}

/// What the controller reads, in words.
pub fn describe_sensors(s: &crate::Sensors) -> String {
    if s.is_exact() {
        return "exact positions".to_string();
    }
    let mut parts = Vec::new();
    match (s.encoder_counts, s.motor_encoder_counts) {
        (Some(l), Some(m)) => parts.push(format!("{l} counts per rev on q1, {m} on x1")),
        (Some(l), None) => parts.push(format!("{l} counts per rev on q1 and x1")),
        (None, Some(m)) => parts.push(format!("exact q1, {m} counts per rev on x1")),
        (None, None) => {}
    }
    if s.noise_std > 0.0 {
        parts.push(format!("noise {:e} rad (seed {})", s.noise_std, s.seed));
    }
    parts.join(", ")
}

/// The tracking stage at `at`, when it ran.
fn write_track(f: &mut fmt::Formatter<'_>, at: &RateResult, r: &TuneReport) -> fmt::Result {
    let (Some(stage), Some(t)) = (&at.track, &r.options.track) else {
        return Ok(());
    };
    writeln!(
        f,
        "tracking stage (--track {}): {} gain sets; the scenario's second-half max |e1_i| at {} Hz \
         under the drive, the controller reading {}:",
        t.evaluations,
        stage.evaluations,
        at.rate_hz,
        describe_sensors(&t.sensors)
    )?;
    let line = |run: &RunCheck| match &run.error {
        Some(e) => format!("the run stopped: {e}"),
        None => format!("{:.4e} rad", super::track::score(run)),
    };
    writeln!(
        f,
        "  the decay search's gains: {} (σ = {:.3} 1/s)",
        line(&stage.from_run),
        stage.from_sigma
    )?;
    let floor = super::track::SIGMA_FRACTION * stage.from_sigma;
    match (&stage.best, &stage.best_run) {
        (Some(b), Some(run)) => {
            let kept = "kept the decay search's";
            let validated = stage.validation.map_or(String::new(), |(a, b)| {
                format!(
                    "; mean over {} other noise seeds {a:.4e} → {b:.4e} rad",
                    super::track::VALIDATION_SEEDS
                )
            });
            let (sigma, verdict) = match &stage.verification {
                Some(v) if stage.adopted => {
                    (v.sigma(), format!("verified in full{validated}: adopted"))
                }
                Some(v) if v.works() && v.sigma() >= floor && stage.validation.is_some() => (
                    v.sigma(),
                    format!(
                        "verified in full{validated}: not better there, kept the decay search's"
                    ),
                ),
                Some(v) if !v.works() => (v.sigma(), format!("its full check fails: {kept}")),
                Some(v) if v.sigma() < floor => (
                    v.sigma(),
                    format!("checked in full it keeps less than {floor:.3} 1/s: {kept}"),
                ),
                Some(v) => (v.sigma(), format!("no better once rounded: {kept}")),
                None => (
                    b.evaluation.sigma,
                    format!("its full check could not be evaluated: {kept}"),
                ),
            };
            writeln!(
                f,
                "  the stage's best:         {} (σ = {sigma:.3} 1/s), {verdict}",
                line(run)
            )?;
        }
        _ => writeln!(f, "  the stage found no better gain set")?,
    }
    writeln!(f)
}

/// Gains that work at `rate_hz`: the comment line saying how they were
/// made, the `[gains]` block, and their verification.
fn write_found(
    f: &mut fmt::Formatter<'_>,
    r: &TuneReport,
    rate_hz: f64,
    v: &Verification,
    best: &Candidate,
) -> fmt::Result {
    writeln!(
        f,
        "# fj tune --rate {} --mismatch {} --seed {}: sampled radius {:.6}, σ = {:.3} 1/s",
        rate_hz,
        r.options.mismatch,
        r.options.seed,
        v.sampled.worst().radius,
        v.sigma()
    )?;
    write!(f, "{}", gains_block(&best.gains))?;
    writeln!(f)?;
    write_verification(f, v, r)
}

fn write_verification(f: &mut fmt::Formatter<'_>, v: &Verification, r: &TuneReport) -> fmt::Result {
    writeln!(
        f,
        "constraints at {} Hz (checked again with the rounded gains):",
        v.rate_hz
    )?;
    writeln!(
        f,
        "  {:<58} {:>12} {:>12} {:>4}",
        "constraint", "value", "limit", "met"
    )?;
    for c in v.constraints(r.options.mismatch) {
        let limit = format!(
            "{} {}",
            if c.strict { "<" } else { "≤" },
            c.limit_format.show(c.limit)
        );
        writeln!(
            f,
            "  {:<58} {:>12} {limit:>12} {:>4}",
            c.what,
            c.value_format.show(c.value),
            yes(c.met)
        )?;
        if c.key == "corner_radius"
            && let Some((_, corner)) = v.corner
        {
            writeln!(
                f,
                "      (worst corner: {})",
                factors(corner, r.options.mismatch)
            )?;
        }
    }
    writeln!(
        f,
        "  guaranteed decay rate σ = min(−rate · ln ρ, −max Re λ): {:.4} 1/s (time constant {:.3} s)",
        v.sigma(),
        1.0 / v.sigma().max(1e-12)
    )?;
    writeln!(f)?;
    writeln!(
        f,
        "the scenario simulated at {} Hz with these gains ({:.1} s, torque limited):",
        v.rate_hz, v.run.duration
    )?;
    write_run(f, &v.run, r.options.torque_limits.as_deref())
}

/// The first constraint group a gain set fails, in words.
fn failed_group(e: &Evaluation, rate_hz: f64, margin: f64, spread: f64) -> String {
    if let Some(err) = &e.error {
        return format!("the analysis failed: {err}");
    }
    if e.euler > MAX_EULER_FACTOR {
        return format!(
            "the observers' forward-Euler factor is {:.3} > {MAX_EULER_FACTOR}",
            e.euler
        );
    }
    if let Some((rho, t)) = e.radius {
        let need = (-margin / rate_hz).exp();
        if rho > need {
            return format!(
                "the sampled loop is not stable with margin: radius {rho:.6} at t = {t:.2} s (need ≤ {need:.6})"
            );
        }
    }
    if let Some((re, t)) = e.max_re
        && re > -margin
    {
        return format!(
            "the continuous loop's slowest mode is {re:.4} 1/s at t = {t:.2} s (need ≤ {})",
            -margin
        );
    }
    if let Some((rho, _)) = e.corner
        && e.run.is_none()
    {
        return format!("a mismatch corner is not stable: radius {rho:.6}");
    }
    if let Some(run) = &e.run {
        if let Some(err) = &run.error {
            return format!("the simulated scenario stopped: {err}");
        }
        if run.saturated_fraction() > MAX_SATURATED {
            return format!(
                "the torque limits clip at {:.1} % of the samples (allowed {:.0} %)",
                100.0 * run.saturated_fraction(),
                100.0 * MAX_SATURATED
            );
        }
        if run.late_e1() >= TRACKING_BOUND {
            return format!(
                "the simulated scenario does not track: last-quarter max |e1_i| = {:.3e} rad",
                run.late_e1()
            );
        }
    }
    if let Some((c, run)) = e.corner_runs.iter().find(|(_, r)| !r.holds()) {
        return format!(
            "the scenario does not hold at a mismatch corner ({}): {}",
            factors(*c, spread),
            run.error.clone().unwrap_or_else(|| format!(
                "last-quarter max |e1_i| = {:.3e} rad, torque clipped at {:.1} % of the samples",
                run.late_e1(),
                100.0 * run.saturated_fraction()
            ))
        );
    }
    if e.failed_group == Some(3) {
        return "the simulated scenario asks more peak torque than the starting gains (no torque limits given)".into();
    }
    "the search found it feasible; its full check is not".into()
}

/// The joint-by-joint stage of `at`, if it ran: what each joint alone gave,
/// and where the gains the rate reports came from.
fn write_joints(
    f: &mut fmt::Formatter<'_>,
    at: &RateResult,
    margin: f64,
    spread: f64,
) -> fmt::Result {
    if let Some(e) = &at.joints_error {
        writeln!(f, "joint by joint at {} Hz: could not run: {e}", at.rate_hz)?;
    }
    if let Some(hz) = at.restarted_from_hz {
        writeln!(
            f,
            "found at {} Hz by searching again from the gains that work at {hz} Hz",
            at.rate_hz
        )?;
    }
    let Some(stage) = &at.joints else {
        return Ok(());
    };
    writeln!(
        f,
        "joint by joint at {} Hz (the search around the pattern found nothing that works): \
         each joint alone as a one-joint arm (lightest D_ii, its K, J, B, no gravity), \
         {} seeded samples and Nelder–Mead:",
        at.rate_hz,
        stage.evaluations()
    )?;
    for j in &stage.joints {
        let head = format!(
            "  joint {} (link mode {:.1} Hz):",
            j.joint + 1,
            j.link_mode_hz
        );
        match &j.best {
            Some(b) if b.evaluation.feasible() => {
                let g: Vec<String> = GAIN_NAMES
                    .iter()
                    .filter_map(|n| Some(format!("{n} {}", b.gains.get(n)?.first()?)))
                    .collect();
                writeln!(
                    f,
                    "{head} σ = {:.3} 1/s with {}",
                    b.evaluation.sigma,
                    g.join(", ")
                )?;
            }
            Some(b) => writeln!(
                f,
                "{head} none alone; closest: {}",
                failed_group(&b.evaluation, at.rate_hz, margin, spread)
            )?,
            None => writeln!(f, "{head} nothing evaluated")?,
        }
    }
    if stage.assembled.is_some() {
        writeln!(
            f,
            "  the whole arm was searched again from these gains together"
        )?;
    }
    Ok(())
}

/// Why the best gain set at `at` does not work, in words (`None` when
/// nothing was evaluated).
pub(crate) fn closest_why(r: &TuneReport, at: &RateResult) -> Option<String> {
    let b = at.best.as_ref()?;
    Some(if b.evaluation.feasible() && at.verification.is_none() {
        "the search found it feasible; its full check could not be evaluated".to_string()
    } else {
        failed_group(
            &b.evaluation,
            at.rate_hz,
            r.options.margin,
            r.options.mismatch,
        )
    })
}

fn write_cause(f: &mut fmt::Formatter<'_>, r: &TuneReport, at: &RateResult) -> fmt::Result {
    let s: &TimeScales = &r.scales;
    let (j, hz) = s.fastest_link_mode();
    if let Some(why) = closest_why(r, at) {
        writeln!(f, "  closest gain set: {why}")?;
    }
    writeln!(
        f,
        "  the arm's fastest link-side mode is joint {}'s, √(K/D_ii) = {:.1} Hz (K = {:.4e} N·m/rad, \
         lightest D_ii = {:.4e} kg·m²): {:.1} controller samples per period of it at {} Hz",
        j + 1,
        hz,
        s.stiffness[j],
        s.d_min[j],
        at.rate_hz / hz,
        at.rate_hz
    )?;
    writeln!(
        f,
        "  per joint, link-side √(K/D_ii) and motor-side √(K/J) modes, Hz:"
    )?;
    for i in 0..s.n() {
        writeln!(
            f,
            "    joint {}: {:8.1} {:8.1}",
            i + 1,
            s.link_mode_hz(i),
            s.motor_mode_hz(i)
        )?;
    }
    Ok(())
}

impl TuneReport {
    /// Gain sets evaluated at every rate tried.
    pub fn evaluations(&self) -> usize {
        std::iter::once(&self.requested)
            .chain(&self.fallbacks)
            .map(|r| r.evaluations)
            .sum()
    }
    /// The wall-clock budget cut the search at some rate (the result is
    /// then not reproducible).
    pub fn cut_by_budget(&self) -> bool {
        std::iter::once(&self.requested)
            .chain(&self.fallbacks)
            .any(|r| r.stopped_by_time)
    }
}

impl fmt::Display for TuneReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = &self.options;
        writeln!(
            f,
            "fj tune {} at {} Hz: margin {} 1/s, ±{:.0} % mismatch corners, torque limits {}, seed {}",
            self.model,
            o.rate_hz,
            o.margin,
            100.0 * o.mismatch,
            o.torque_limits
                .as_ref()
                .map_or("none".to_string(), |l| format!("{l:?} N·m")),
            o.seed
        )?;
        if let Some(d) = &o.drive {
            writeln!(
                f,
                "designed for the drive: {} (the controller told it{})",
                crate::drive::describe(d),
                if o.compensation.predict {
                    ", predicting over the delay"
                } else {
                    ", not predicting"
                }
            )?;
        }
        let evaluations = self.evaluations();
        let cut = self.cut_by_budget();
        writeln!(
            f,
            "{evaluations} gain sets evaluated in {:.1} s on {} threads{}",
            self.seconds,
            rayon::current_num_threads(),
            if cut {
                " (cut by --budget: not reproducible; give more time or fewer --evaluations)"
            } else {
                ""
            }
        )?;
        writeln!(f)?;
        if let (true, Some(v), Some(b)) = (
            self.requested.works(),
            &self.requested.verification,
            &self.requested.best,
        ) {
            write_joints(f, &self.requested, o.margin, o.mismatch)?;
            write_track(f, &self.requested, self)?;
            return write_found(f, self, o.rate_hz, v, b);
        }
        writeln!(
            f,
            "no gains found that meet every constraint at {} Hz.",
            o.rate_hz
        )?;
        writeln!(f, "cause:")?;
        write_cause(f, self, &self.requested)?;
        write_joints(f, &self.requested, o.margin, o.mismatch)?;
        if let Some(v) = &self.requested.verification {
            writeln!(f)?;
            writeln!(f, "the search's best gain set, checked in full:")?;
            if let Some(b) = &self.requested.best {
                write!(f, "{}", gains_block(&b.gains))?;
            }
            write_verification(f, v, self)?;
        }
        writeln!(f)?;
        let working = self.fallbacks.iter().find(|r| r.works());
        match working.and_then(|w| Some((w, w.verification.as_ref()?, w.best.as_ref()?))) {
            Some((w, v, b)) => {
                let tried: Vec<String> = self
                    .fallbacks
                    .iter()
                    .map(|r| format!("{} Hz", r.rate_hz))
                    .collect();
                writeln!(
                    f,
                    "faster rates tried: {}; the lowest that works is {} Hz, with:",
                    tried.join(", "),
                    w.rate_hz
                )?;
                write_joints(f, w, o.margin, o.mismatch)?;
                write_track(f, w, self)?;
                write_found(f, self, w.rate_hz, v, b)
            }
            None if self.fallbacks.is_empty() => writeln!(f, "(faster rates not tried)"),
            None => {
                let last = self.fallbacks.last().map_or(o.rate_hz, |r| r.rate_hz);
                writeln!(
                    f,
                    "no gains found up to {last} Hz either; at {last} Hz the closest gain set:"
                )?;
                if let Some(r) = self.fallbacks.last() {
                    write_cause(f, self, r)?;
                    write_joints(f, r, o.margin, o.mismatch)?;
                }
                Ok(())
            }
        }
    }
}
