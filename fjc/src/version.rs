//! The library's version, from one place: the workspace's `version` (`[workspace.package]` of the top-level
//! `Cargo.toml`, which `fjc/Cargo.toml` inherits).
//!
//! [`fj_version`] gives it as text and [`fj_version_major`],
//! [`fj_version_minor`], [`fj_version_patch`] as numbers, so a C or C++
//! program can check at run time that the library it loaded is the one
//! its header describes (`FJ_VERSION_MAJOR` …, compile time). The header's
//! constants are literals (cbindgen writes only literals); the assertions
//! below fail the build when they differ from Cargo.toml, so a version bump
//! is one edit there and one here, never a silent drift. The CMake package
//! (`fjc/CMakeLists.txt`) reads the same line of the top-level Cargo.toml for
//! `fjConfigVersion.cmake`, `fj.pc` and the shared library's SONAME.

use core::ffi::{CStr, c_char};

/// The major version of the header (the workspace's version).
pub const FJ_VERSION_MAJOR: u32 = 0;
/// The minor version of the header.
pub const FJ_VERSION_MINOR: u32 = 1;
/// The patch version of the header.
pub const FJ_VERSION_PATCH: u32 = 0;

/// A decimal number written in `text`, at compile time (cargo's
/// `CARGO_PKG_VERSION_*` are decimal strings; anything else fails the build).
const fn decimal(text: &str) -> u32 {
    let bytes = text.as_bytes();
    assert!(!bytes.is_empty(), "empty version component");
    let mut value = 0u32;
    let mut i = 0;
    while i < bytes.len() {
        let digit = bytes[i];
        assert!(digit.is_ascii_digit(), "version component is not decimal");
        value = value * 10 + (digit - b'0') as u32;
        i += 1;
    }
    value
}

const _: () = assert!(
    decimal(env!("CARGO_PKG_VERSION_MAJOR")) == FJ_VERSION_MAJOR
        && decimal(env!("CARGO_PKG_VERSION_MINOR")) == FJ_VERSION_MINOR
        && decimal(env!("CARGO_PKG_VERSION_PATCH")) == FJ_VERSION_PATCH,
    "FJ_VERSION_* in fjc/src/version.rs differ from the workspace's version (Cargo.toml): update them"
);

/// The version as NUL-terminated text, made at compile time.
const VERSION: &CStr =
    match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
        Ok(text) => text,
        Err(_) => panic!("the crate version holds a NUL byte"),
    };

/// The library's version, "MAJOR.MINOR.PATCH" (the workspace's, with a
/// pre-release suffix if it has one). A static string: never NULL, never
/// freed.
#[unsafe(no_mangle)]
pub extern "C" fn fj_version() -> *const c_char {
    VERSION.as_ptr()
}

/// The library's major version (compare with the header's `FJ_VERSION_MAJOR`).
#[unsafe(no_mangle)]
pub extern "C" fn fj_version_major() -> u32 {
    FJ_VERSION_MAJOR
}

/// The library's minor version (compare with `FJ_VERSION_MINOR`).
#[unsafe(no_mangle)]
pub extern "C" fn fj_version_minor() -> u32 {
    FJ_VERSION_MINOR
}

/// The library's patch version (compare with `FJ_VERSION_PATCH`).
#[unsafe(no_mangle)]
pub extern "C" fn fj_version_patch() -> u32 {
    FJ_VERSION_PATCH
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_text_is_the_numbers() {
        // SAFETY: fj_version returns a static NUL-terminated string.
        let text = unsafe { CStr::from_ptr(fj_version()) };
        let expected = format!(
            "{}.{}.{}",
            fj_version_major(),
            fj_version_minor(),
            fj_version_patch()
        );
        let text = text.to_str().unwrap_or_default();
        assert!(
            text.starts_with(&expected),
            "{text} is not {expected}[-pre]"
        );
        assert_eq!(text, env!("CARGO_PKG_VERSION"));
    }

    #[test]
    fn decimal_reads_numbers() {
        assert_eq!(decimal("0"), 0);
        assert_eq!(decimal("17"), 17);
        assert_eq!(decimal("2026"), 2026);
    }
}
