//! The text of a [`TrajectoryCheck`]: a table per joint, a flagged line per
//! violation, and the verdict as the last line (`feasible`, or
//! `infeasible: …` with the slow-down factor or why none helps).

use std::fmt;

use super::{JointCheck, TrajectoryCheck, Verdict};

/// `x` with four significant digits (scientific beyond 1e5 or below 1e-3).
fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A time, s, to the millisecond (finer below 1 ms).
fn time(t: f64) -> String {
    crate::round_time(t)
}

impl TrajectoryCheck {
    /// Joint `j`'s name and its column of the trajectory file.
    fn label(&self, j: usize) -> String {
        let name = self.names.get(j).map_or("joint ?", String::as_str);
        format!("{name} (q_{j})")
    }
}

fn torque_flag(f: &mut fmt::Formatter<'_>, label: &str, jc: &JointCheck) -> fmt::Result {
    let (Some(limit), Some(ratio), Some((from, to))) =
        (jc.torque_limit, jc.torque_ratio, jc.torque_over)
    else {
        return Ok(());
    };
    writeln!(
        f,
        "  ! {label}: torque {} N·m at t = {} s, {:.0} % of its {} N·m limit (over from t = {} to {} s)",
        num(jc.torque.value),
        time(jc.torque.t),
        100.0 * ratio.value,
        num(limit),
        time(from),
        time(to)
    )
}

fn position_flag(f: &mut fmt::Formatter<'_>, label: &str, jc: &JointCheck) -> fmt::Result {
    let Some(v) = jc.position_violation else {
        return Ok(());
    };
    let side = if v.value < v.limit {
        "below its lower"
    } else {
        "above its upper"
    };
    writeln!(
        f,
        "  ! {label}: position {} rad at t = {} s, {side} limit {} rad (outside from t = {} to {} s)",
        num(v.value),
        time(v.t),
        num(v.limit),
        time(v.span.0),
        time(v.span.1)
    )
}

impl fmt::Display for TrajectoryCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} waypoints, t = {} to {} s; the motor torque u of the flexible-joint inverse \
             dynamics (eqs 1-2) at {} times (every 1/{} s and at each waypoint):",
            self.waypoints,
            time(self.span.0),
            time(self.span.1),
            self.samples,
            num(self.rate_hz)
        )?;
        let width = self
            .names
            .iter()
            .enumerate()
            .map(|(j, _)| self.label(j).chars().count())
            .max()
            .unwrap_or(5)
            .max(5);
        writeln!(
            f,
            "  {:<width$} {:>12} {:>9} {:>10} {:>9} {:>12} {:>13}   q min .. max rad",
            "joint",
            "peak |u| N·m",
            "at t s",
            "limit N·m",
            "of limit",
            "|dq| rad/s",
            "|ddq| rad/s²",
        )?;
        for (j, jc) in self.joints.iter().enumerate() {
            let (limit, share) = match (jc.torque_limit, jc.torque_ratio) {
                (Some(l), Some(r)) => (num(l), format!("{:.0} %", 100.0 * r.value)),
                _ => ("none".to_string(), "-".to_string()),
            };
            writeln!(
                f,
                "  {:<width$} {:>12} {:>9} {:>10} {:>9} {:>12} {:>13}   {} .. {}",
                self.label(j),
                num(jc.torque.value.abs()),
                time(jc.torque.t),
                limit,
                share,
                num(jc.velocity.value.abs()),
                num(jc.acceleration.value.abs()),
                num(jc.position_range.0.value),
                num(jc.position_range.1.value)
            )?;
        }
        for (j, jc) in self.joints.iter().enumerate() {
            let label = self.label(j);
            torque_flag(f, &label, jc)?;
            position_flag(f, &label, jc)?;
        }
        if self.joints.iter().all(|jc| jc.torque_limit.is_none()) {
            writeln!(
                f,
                "  the model gives no torque limits ([limits] torque): torques are not compared"
            )?;
        }
        if self.joints.iter().all(|jc| jc.position_limits.is_none()) {
            writeln!(
                f,
                "  the model gives no position limits ([limits] lower, upper): positions are not compared"
            )?;
        }
        match self.motion_ratio {
            Some(r) if r > 1.0 => writeln!(
                f,
                "  ! motion limits ([limits] velocity, acceleration, jerk): the path is {r:.3} times \
                 too fast for them (limit ratio {r:.3}; `fj simulate --retime` times it to them)"
            )?,
            Some(r) => writeln!(
                f,
                "  motion limits ([limits] velocity, acceleration, jerk): within them (limit ratio {r:.3})"
            )?,
            None => {}
        }
        match self.verdict {
            Verdict::Feasible => writeln!(f, "feasible"),
            Verdict::SlowDown { factor } => writeln!(
                f,
                "infeasible: slow it down by a factor c = {factor:.3} (times × {factor:.3} from the \
                 first waypoint; {} slower trajectories evaluated)",
                self.trials
            ),
            Verdict::PositionLimit { joint, violation } => writeln!(
                f,
                "infeasible: {} leaves its position limits ({} rad at t = {} s, limit {} rad); a \
                 slower run follows the same path, so slowing down cannot help: move the waypoints",
                self.label(joint),
                num(violation.value),
                time(violation.t),
                num(violation.limit)
            ),
            Verdict::Gravity {
                joint,
                t,
                torque,
                limit,
            } => writeln!(
                f,
                "infeasible: holding {} at rest where the path is at t = {} s takes {} N·m (gravity \
                 alone), over its {} N·m limit, so slowing down cannot help",
                self.label(joint),
                time(t),
                num(torque),
                num(limit)
            ),
            Verdict::MotionBeyondCap { cap, ratio } => writeln!(
                f,
                "infeasible: {ratio:.3} times too fast for its motion limits, beyond the search's \
                 cap of c = {}",
                num(cap)
            ),
            Verdict::BeyondCap {
                cap,
                joint,
                t,
                torque,
            } => writeln!(
                f,
                "infeasible: still over a torque limit {} times slower ({}: {} N·m at t = {} s of \
                 the slowed trajectory); the search stops at c = {}",
                num(cap),
                self.label(joint),
                num(torque),
                time(t),
                num(cap)
            ),
        }
    }
}
