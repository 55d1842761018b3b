//! Gives the shared library (the cdylib, `libfjc.so`) a SONAME on Linux,
//! so that a program linked against the installed `libfjc.so` records
//! `libfjc.so.<abi>` (what `cmake --install` puts beside it) and not the
//! path it was linked from. `<abi>` is the major version, or `0.<minor>`
//! while the major is 0 (where, as cargo reads versions, a minor bump may
//! break the ABI); `fjc/CMakeLists.txt` computes the same name.
//! Only the cdylib's link gets the flag: the staticlib, the rlib and the
//! rest of the workspace are built as without it.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os != "linux" {
        return;
    }
    let major = env!("CARGO_PKG_VERSION_MAJOR");
    let minor = env!("CARGO_PKG_VERSION_MINOR");
    let abi = if major == "0" {
        format!("0.{minor}")
    } else {
        major.to_string()
    };
    println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libfjc.so.{abi}");
}
