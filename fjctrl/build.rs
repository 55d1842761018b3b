//! Generates one controller module per model file in `../models` (or in
//! the folder named by the `FJ_MODELS_DIR` environment variable).

fn main() {
    println!("cargo:rerun-if-env-changed=FJ_MODELS_DIR");
    let dir = std::env::var("FJ_MODELS_DIR").unwrap_or_else(|_| {
        let manifest = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
        format!("{manifest}/../models")
    });
    if let Err(e) = fjgen::build::compile_models(&dir) {
        // The model error itself (file:line:col and the source line), not a backtrace.
        eprintln!("{e}");
        std::process::exit(1);
    }
}
