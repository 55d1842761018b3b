//! `fj`: generate, check and inspect position-only backstepping controllers
//! for flexible-joint arms. Thin: clap reads the options into their types
//! ([`cli::args`]), one function per command calls the libraries
//! ([`cli::run`]), and any error is printed on standard error with exit
//! code 1 (clap's own usage errors exit with 2).

use std::process::ExitCode;

use clap::Parser;

/// `println!` that ends the program quietly when standard output is closed
/// (e.g. `fj stats two_link | head`), instead of panicking.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

/// `print!` with the same behaviour as [`outln!`].
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if write!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

mod cli;

fn main() -> ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
