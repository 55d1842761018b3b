//! `fj completions SHELL` and `fj man`: the shell completion scripts and
//! the man pages, generated from the clap grammar ([`super::args`]) by
//! clap_complete and clap_mangen, so they always match the options.

use std::path::Path;

use clap::CommandFactory;

use super::{Cli, Error};

/// Prints the completion script of `shell` on standard output.
pub fn completions(shell: clap_complete::Shell) {
    let mut cmd = Cli::command();
    let mut script = Vec::new();
    clap_complete::generate(shell, &mut cmd, "fj", &mut script);
    out!("{}", String::from_utf8_lossy(&script));
}

/// Prints the man page of `fj` (roff) on standard output, or with `out`
/// writes `fj.1` and one `fj-COMMAND.1` per command into that folder.
pub fn man(out: Option<&Path>) -> Result<(), Error> {
    let cmd = Cli::command();
    match out {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
            clap_mangen::generate_to(cmd, dir).map_err(Error::io("write", dir))?;
            eprintln!("wrote the man pages into {}", dir.display());
        }
        None => {
            let mut page = Vec::new();
            clap_mangen::Man::new(cmd)
                .render(&mut page)
                .map_err(Error::io("render", Path::new("fj.1")))?;
            out!("{}", String::from_utf8_lossy(&page));
        }
    }
    Ok(())
}
