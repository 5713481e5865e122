//! The `lancer` command line, ripgrep-style: parse the flags, dispatch to the subcommand
//! (`cli`), map an error to exit code 1 (clap's usage errors exit with 2). All rendering is
//! the library's.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    lancer::release_freed_memory();
    // SIGINT or SIGTERM: remove the temporary file being written, exit 130 (interrupted).
    let _ = ctrlc::set_handler(|| {
        lancer::film::cleanup::remove_all();
        std::process::exit(130);
    });
    let cli = cli::args::Cli::parse();
    match cli::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(lancer::Error::Strict(warning)) => {
            eprintln!("lancer: error: {warning} (an error because of --strict)");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("lancer: error: {e}");
            ExitCode::from(1)
        }
    }
}
