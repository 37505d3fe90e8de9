//! The `frictionlab` command line: parses arguments, runs the command
//! (`cli`), and maps errors to exit codes: 0 on success, 2 for any error
//! (the message on stderr), 141 when stdout is closed under us (`| head`),
//! as a shell reports a pipe's reader going away.

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if cli::is_broken_pipe(&e) => ExitCode::from(141),
        Err(e) => {
            eprintln!("frictionlab: error: {}", cli::describe(&e));
            ExitCode::from(2)
        }
    }
}
