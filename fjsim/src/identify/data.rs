//! A logged run as [`super::identify`] reads it: a CSV with a header line
//! naming `t` and, per joint i (0-based, as `fj simulate` writes them),
//! `q1_i` (link position, rad), `x1_i` (motor position on the link side,
//! rad) and `u_i` (the torque sent, N·m). Other columns are ignored, so
//! the CSV of `fj simulate --log measured` is a valid input. Every
//! problem names the line (1-based, as an editor shows it) and the column.

/// A logged run: one row per control sample, uniformly spaced.
#[derive(Clone, Debug, PartialEq)]
pub struct RunData {
    /// Number of joints.
    pub n: usize,
    /// Sample times, s (strictly increasing, uniform within 1 %).
    pub t: Vec<f64>,
    /// Link positions q1, `[sample][joint]`.
    pub q1: Vec<Vec<f64>>,
    /// Motor positions x1 (link side), `[sample][joint]`.
    pub x1: Vec<Vec<f64>>,
    /// Torques sent, `[sample][joint]`.
    pub u: Vec<Vec<f64>>,
    /// The file's 1-based line of each row (for messages).
    pub lines: Vec<usize>,
}

/// Why a logged run cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DataError {
    /// No header line.
    #[error("{file}: empty: need a header line naming t, q1_0.., x1_0.., u_0..")]
    Empty {
        /// The file.
        file: String,
    },
    /// Columns the header lacks.
    #[error("{file}:1: missing column{} {}: need t and, per joint i = 0..{n}, q1_i, x1_i, u_i", if missing.len() > 1 { "s" } else { "" }, missing.join(", "))]
    Missing {
        /// The file.
        file: String,
        /// Joints the model has.
        n: usize,
        /// The names missing.
        missing: Vec<String>,
    },
    /// A problem at one place.
    #[error("{file}:{line}: column {column}: {message}")]
    At {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// The column's name.
        column: String,
        /// What is wrong.
        message: String,
    },
    /// A row with another number of fields than the header.
    #[error("{file}:{line}: {found} fields, the header has {expected}")]
    Fields {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields of the header.
        expected: usize,
    },
    /// Too few rows.
    #[error("{file}: {rows} data rows: need at least {need}")]
    TooShort {
        /// The file.
        file: String,
        /// Rows read.
        rows: usize,
        /// Rows needed.
        need: usize,
    },
}

/// The fewest rows a run may have.
pub const MIN_ROWS: usize = 200;

/// Reads a logged run of an `n`-joint arm from `text` (`file` names it in
/// messages). Blank lines and lines starting with `#` are skipped.
///
/// # Errors
/// A missing header or column, a field that is not a finite number (NaN,
/// inf, text), a row of the wrong length, times not strictly increasing
/// or not uniformly spaced (within 1 % of the median step), fewer than
/// [`MIN_ROWS`] rows.
pub fn parse_csv(file: &str, text: &str, n: usize) -> Result<RunData, DataError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(DataError::Empty { file: file.into() });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| names.iter().position(|h| *h == name);
    let mut missing = Vec::new();
    let mut want = |name: String| -> usize {
        match col(&name) {
            Some(i) => i,
            None => {
                missing.push(name);
                0
            }
        }
    };
    let t_col = want("t".into());
    let q_cols: Vec<usize> = (0..n).map(|i| want(format!("q1_{i}"))).collect();
    let x_cols: Vec<usize> = (0..n).map(|i| want(format!("x1_{i}"))).collect();
    let u_cols: Vec<usize> = (0..n).map(|i| want(format!("u_{i}"))).collect();
    if !missing.is_empty() {
        return Err(DataError::Missing {
            file: file.into(),
            n,
            missing,
        });
    }
    let mut d = RunData {
        n,
        t: Vec::new(),
        q1: Vec::new(),
        x1: Vec::new(),
        u: Vec::new(),
        lines: Vec::new(),
    };
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(DataError::Fields {
                file: file.into(),
                line,
                found: fields.len(),
                expected: names.len(),
            });
        }
        let num = |c: usize| -> Result<f64, DataError> {
            let s = fields.get(c).copied().unwrap_or("");
            let at = |message: String| DataError::At {
                file: file.into(),
                line,
                column: names.get(c).copied().unwrap_or("?").to_owned(),
                message,
            };
            let v: f64 = s
                .parse()
                .map_err(|_| at(format!("`{s}` is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(at(format!("{v} is not a finite number")))
            }
        };
        let t = num(t_col)?;
        if let Some(&prev) = d.t.last()
            && t <= prev
        {
            return Err(DataError::At {
                file: file.into(),
                line,
                column: "t".into(),
                message: format!("time {t} s is not after the previous row's {prev} s"),
            });
        }
        let per = |cols: &[usize]| cols.iter().map(|&c| num(c)).collect::<Result<Vec<_>, _>>();
        d.q1.push(per(&q_cols)?);
        d.x1.push(per(&x_cols)?);
        d.u.push(per(&u_cols)?);
        d.t.push(t);
        d.lines.push(line);
    }
    if d.t.len() < MIN_ROWS {
        return Err(DataError::TooShort {
            file: file.into(),
            rows: d.t.len(),
            need: MIN_ROWS,
        });
    }
    let step = d.median_step();
    for k in 1..d.t.len() {
        let dt = d.t[k] - d.t[k - 1];
        if (dt - step).abs() > 0.01 * step {
            return Err(DataError::At {
                file: file.into(),
                line: d.lines[k],
                column: "t".into(),
                message: format!(
                    "a step of {dt} s after the previous row, the run's is {step} s: the rows \
                     must be one per control period (resample the log to a fixed rate)"
                ),
            });
        }
    }
    Ok(d)
}

impl RunData {
    /// The median time step, s (the control period).
    pub fn median_step(&self) -> f64 {
        let mut steps: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        steps.get(steps.len() / 2).copied().unwrap_or(f64::NAN)
    }

    /// A run from a simulated trajectory's columns (with
    /// [`crate::Log::Measured`] the readings and the torque sent).
    pub fn from_trajectory(tr: &crate::trajectory::Trajectory) -> RunData {
        RunData {
            n: tr.n,
            t: tr.t.clone(),
            q1: tr.q1.clone(),
            x1: tr.x1.clone(),
            u: tr.u.clone(),
            lines: (2..tr.t.len() + 2).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rows: usize, f: impl Fn(usize) -> String) -> String {
        let mut s = String::from("t,q1_0,x1_0,u_0,e1_0\n");
        for k in 0..rows {
            s.push_str(&f(k));
            s.push('\n');
        }
        s
    }

    #[test]
    fn a_good_run_reads_and_bad_ones_name_the_line_and_column() {
        let ok = run(300, |k| format!("{},{},0.1,2,9", k as f64 * 1e-3, k as f64));
        let d = parse_csv("r.csv", &ok, 1).unwrap();
        assert_eq!(d.t.len(), 300);
        assert_eq!(d.q1[5], vec![5.0]);
        assert!((d.median_step() - 1e-3).abs() < 1e-12);

        let nan = run(300, |k| {
            let x = if k == 7 {
                "NaN".into()
            } else {
                "0.1".to_string()
            };
            format!("{},0,{x},2,9", k as f64 * 1e-3)
        });
        let e = parse_csv("r.csv", &nan, 1).unwrap_err().to_string();
        assert_eq!(e, "r.csv:9: column x1_0: NaN is not a finite number");

        let back = run(300, |k| {
            let t = if k == 10 { 0.0 } else { k as f64 * 1e-3 };
            format!("{t},0,0,0,0")
        });
        let e = parse_csv("r.csv", &back, 1).unwrap_err().to_string();
        assert!(
            e.starts_with("r.csv:12: column t: time 0 s is not after"),
            "{e}"
        );

        let e = parse_csv("r.csv", "t,q1_0,u_0\n0,0,0\n", 2)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("r.csv:1: missing columns q1_1, x1_0, x1_1, u_1"),
            "{e}"
        );
        let e = parse_csv("r.csv", &run(10, |k| format!("{k},0,0,0,0")), 1)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "r.csv: 10 data rows: need at least 200");
        let e = parse_csv("r.csv", "t,q1_0,x1_0,u_0\n0,1,2\n", 1)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "r.csv:2: 3 fields, the header has 4");
    }
}
