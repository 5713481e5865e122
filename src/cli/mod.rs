//! The command line: flags (`args`), one module per subcommand, and what they share (standard
//! output that tolerates a closed pipe, report paths checked before the work and written
//! atomically). `main.rs` only parses and dispatches; everything that renders is the library's.

pub mod args;
mod bench;
mod compare;
mod merge;
mod render;
mod report;

use std::path::Path;
use std::time::Instant;

use lancer::{Error, film};

use args::Command;

/// Runs one subcommand.
pub fn run(command: Command) -> Result<(), Error> {
    match command {
        Command::Render(args) => render::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Bench(args) => bench::run(args),
    }
}

/// Writes `text` to standard output. A reader that has gone away (`lancer compare A B | head`)
/// ends the program quietly with success, as ripgrep does, instead of a panic.
pub(crate) fn print_out(text: &str) -> Result<(), Error> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(Error::output(
            Path::new("<standard output>"),
            format!("cannot write: {e}"),
        )),
    }
}

pub(crate) fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// A report (`--stats`, `--plot`) must have the extension `ext`, an existing directory, and
/// must not be one of `inputs` (or the image): a report never overwrites what it reports on.
pub(crate) fn check_report_path(path: &Path, ext: &str, inputs: &[&Path]) -> Result<(), Error> {
    if !path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
    {
        return Err(Error::output(
            path,
            format!("a report is written as .{ext}: give a path ending in .{ext}"),
        ));
    }
    refuse_overwrite(
        path,
        inputs,
        "a report never overwrites an input or the image",
    )?;
    // Not a directory, in a directory that exists and takes a new file: as for images.
    film::check_writable(path)
}

/// An error naming `path` when it is also one of `inputs` (after links): `rule` says why.
pub(crate) fn refuse_overwrite(path: &Path, inputs: &[&Path], rule: &str) -> Result<(), Error> {
    match inputs.iter().find(|i| same_file(path, i)) {
        Some(input) => Err(Error::output(
            path,
            format!("is also {}: {rule}", input.display()),
        )),
        None => Ok(()),
    }
}

/// Whether two paths name the same file (after links), or the same path if neither exists.
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Writes a report checked by [`check_report_path`] before the work began.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    film::write_atomically(path, |tmp| {
        std::fs::write(tmp, bytes).map_err(|e| Error::output(path, format!("cannot write: {e}")))
    })
}
