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
