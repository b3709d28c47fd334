//! `bondlab`: the command-line front of the bondlab contact-model SDK, with the built-in
//! models (the commands are documented in the library, [`bondlab::Cli`]).

use std::process::ExitCode;

fn main() -> ExitCode {
    bondlab::Cli::new().run()
}
