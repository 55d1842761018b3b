//! What the end-to-end test files share: running the `fj` binary and a
//! fresh scratch folder per test. Each file under `tests/` is its own
//! crate and uses only some of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// Runs `fj` with `args`: (exit status 0, stdout, stderr).
pub fn fj(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_fj"))
        .args(args)
        .output()
        .expect("fj runs");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// An empty folder `group/name` under the target's test scratch space
/// (emptied first, so a run never sees the last one's files).
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(group)
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// The options of the logged run the identification tests fit, after
/// `simulate MODEL --trajectory excite.csv`: 1 kHz, a sample every period
/// in the log of the measured signals, 2^17-count encoders with 1e-5 rad of
/// noise, one period of delay and 0.5 N·m of motor Coulomb friction.
pub const MEASURED_RUN: &[&str] = &[
    "--rate",
    "1000",
    "--output-step",
    "0.001",
    "--encoder-counts",
    "2^17",
    "--noise",
    "1e-5",
    "--delay",
    "1",
    "--friction",
    "motor_coulomb=0.5",
    "--log",
    "measured",
];
