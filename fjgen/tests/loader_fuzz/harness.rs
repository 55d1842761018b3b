//! The harness: every case on its own thread, under a time limit, its
//! report checked; each generator's case count, time and peak memory.

use super::*;

/// The file name every case is loaded as.
pub(crate) const FILE: &str = "fuzz/model.toml";

/// Longest time one case may take.
pub(crate) const TIME_LIMIT: Duration = Duration::from_secs(10);

/// Highest peak RSS of the test process.
pub(crate) const MEMORY_LIMIT_MIB: u64 = 2048;

/// The input of one case.
pub(crate) enum Input {
    Text(String),
    Bytes(Vec<u8>),
    /// A model file's text and the URDF file it names.
    Urdf(String, Vec<u8>),
}

/// At most `limit` characters of `text`, with its length.
pub(crate) fn preview(text: &str, limit: usize) -> String {
    if text.len() <= limit {
        return format!("{text:?}");
    }
    let mut end = limit;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{:?}... ({} bytes in all)", &text[..end], text.len())
}

pub(crate) fn preview_input(input: &Input) -> String {
    match input {
        Input::Text(t) => preview(t, 600),
        Input::Bytes(b) => preview(&String::from_utf8_lossy(b), 600),
        Input::Urdf(t, u) => format!(
            "model {}\nURDF {}",
            preview(t, 300),
            preview(&String::from_utf8_lossy(u), 600)
        ),
    }
}

/// True if `rendered` names `file:<line>:<col>`.
pub(crate) fn names_location(rendered: &str, file: &str) -> bool {
    let digits = |s: &str| s.bytes().take_while(u8::is_ascii_digit).count();
    rendered.match_indices(file).any(|(at, _)| {
        let rest = &rendered[at + file.len()..];
        let Some(rest) = rest.strip_prefix(':') else {
            return false;
        };
        let line = digits(rest);
        line > 0 && rest[line..].starts_with(':') && digits(&rest[line + 1..]) > 0
    })
}

/// Where the URDF of an [`Input::Urdf`] case is written (one file per
/// thread, so parallel tests do not share it).
pub(crate) fn urdf_dir() -> std::path::PathBuf {
    let thread = format!("{:?}", std::thread::current().id());
    let tag: String = thread.chars().filter(char::is_ascii_digit).collect();
    let dir = std::env::temp_dir().join(format!("fj-loader-fuzz-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    dir
}

/// Runs the whole pipeline on one input, on its own thread; fails the
/// property on a panic, on a case slower than [`TIME_LIMIT`], or on a
/// report that does not start with `error` or names no `file:line:col`.
pub(crate) fn check(input: Input) -> Result<(), TestCaseError> {
    // The URDF is written here, the model file named in its folder.
    let (file, urdf_file) = match &input {
        Input::Urdf(_, bytes) => {
            let dir = urdf_dir();
            let urdf = dir.join("u.urdf");
            std::fs::write(&urdf, bytes).expect("write the URDF");
            (
                dir.join("model.toml").display().to_string(),
                Some(urdf.display().to_string()),
            )
        }
        _ => (FILE.to_owned(), None),
    };
    let shown = preview_input(&input);
    let (tx, rx) = mpsc::channel();
    let worker_file = file.clone();
    let worker = std::thread::Builder::new()
        .name("fuzz-case".to_owned())
        .spawn(move || {
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                let result = match &input {
                    Input::Text(t) => Pipeline::from_str(&worker_file, t),
                    Input::Bytes(b) => Pipeline::from_bytes(&worker_file, b.clone()),
                    Input::Urdf(t, _) => Pipeline::from_str(&worker_file, t),
                };
                match result {
                    // The law was built; touch it so nothing is optimised away.
                    Ok(p) => Ok(p.control_outputs().len()),
                    Err(e) => Err(e.to_string()),
                }
            }));
            // The receiver may have given up (time limit).
            let _ = tx.send(outcome.map_err(|_| ()));
            input
        })
        .expect("spawn a thread");
    let outcome = match rx.recv_timeout(TIME_LIMIT) {
        Ok(outcome) => outcome,
        Err(_) => {
            // The thread keeps running; the test fails anyway.
            return Err(TestCaseError::fail(format!(
                "the pipeline took more than {TIME_LIMIT:?} on:\n{shown}"
            )));
        }
    };
    let input = worker
        .join()
        .map_err(|_| TestCaseError::fail("worker died"))?;
    match outcome {
        Err(()) => Err(TestCaseError::fail(format!(
            "the pipeline panicked on:\n{}",
            preview_input(&input)
        ))),
        Ok(Ok(_)) => Ok(()),
        Ok(Err(rendered)) => {
            prop_assert!(
                rendered.starts_with("error"),
                "report does not start with `error`:\n{}\n--- for input:\n{}",
                preview(&rendered, 2000),
                preview_input(&input)
            );
            let located = names_location(&rendered, &file)
                || urdf_file.is_some_and(|u| names_location(&rendered, &u));
            prop_assert!(
                located,
                "report names no `file:line:col`:\n{}\n--- for input:\n{}",
                preview(&rendered, 2000),
                preview_input(&input)
            );
            if let Input::Bytes(bytes) = &input {
                check_utf8_report(bytes, &rendered)?;
            }
            Ok(())
        }
    }
}

/// Invalid UTF-8 must be reported at the first invalid byte.
pub(crate) fn check_utf8_report(bytes: &[u8], rendered: &str) -> Result<(), TestCaseError> {
    let Err(e) = std::str::from_utf8(bytes) else {
        return Ok(());
    };
    let before = String::from_utf8_lossy(&bytes[..e.valid_up_to()]);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    let at = format!("{FILE}:{line}:{col}");
    prop_assert!(
        rendered.starts_with("error: the model file is not valid UTF-8") && rendered.contains(&at),
        "invalid UTF-8 not reported at {at}:\n{}",
        preview(rendered, 2000)
    );
    Ok(())
}

pub(crate) fn no_panic(text: &str) -> Result<(), TestCaseError> {
    check(Input::Text(text.to_owned()))
}

/// Peak resident set size of this process, in MiB (`VmHWM`).
pub(crate) fn peak_rss_mib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kib| kib / 1024)
}

/// `FJ_FUZZ_SCALE` (default 1).
pub(crate) fn scale() -> f64 {
    std::env::var("FJ_FUZZ_SCALE")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|k| k.is_finite() && *k > 0.0)
        .unwrap_or(1.0)
}

pub(crate) fn config(cases: u32) -> ProptestConfig {
    let seed = std::env::var("FJ_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .unwrap_or(0);
    ProptestConfig {
        cases,
        // Failures are reported with the input; no regression files in CI.
        failure_persistence: None,
        // Fixed seed: the same cases on every run (tests stay deterministic).
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0002 + u64::from(cases) + seed),
        // Inputs can be megabytes: keep shrinking short.
        max_shrink_iters: 256,
        max_shrink_time: 30_000,
        ..ProptestConfig::default()
    }
}

/// Runs `default_cases` × [`scale`] cases of `strategy` through `test`,
/// prints the count, time and peak RSS, and fails on the first failing case
/// (after shrinking) or if the peak RSS exceeds [`MEMORY_LIMIT_MIB`].
pub(crate) fn fuzz<S: Strategy>(
    name: &str,
    default_cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) {
    let cases = ((f64::from(default_cases) * scale()).round() as u32).max(1);
    let mut runner = TestRunner::new(config(cases));
    let start = Instant::now();
    let result = runner.run(&strategy, test);
    let peak = peak_rss_mib();
    eprintln!(
        "loader_fuzz {name}: {cases} cases in {:.1} s, peak RSS {peak} MiB",
        start.elapsed().as_secs_f64()
    );
    match result {
        Ok(()) => {}
        // The reason holds a preview of the input (the value may be huge).
        Err(TestError::Fail(reason, _)) => panic!("{name}: {reason}"),
        Err(TestError::Abort(reason)) => panic!("{name}: aborted: {reason}"),
    }
    assert!(
        peak < MEMORY_LIMIT_MIB,
        "{name}: peak RSS {peak} MiB, over {MEMORY_LIMIT_MIB} MiB"
    );
}
