//! `bondlab`: the command-line front of the bondlab contact-model SDK.
//!
//! * `bondlab models [NAME]` lists the built-in models and their properties.
//! * `bondlab protocol NAME --model M [--set prop=value]... [--out DIR]` drives one model
//!   through a single-contact protocol and writes CSV, SVG and a summary.
//! * `bondlab verify [--out DIR]` runs every protocol with closed-form checks and prints the
//!   table; exits non-zero when a check fails.
//!
//! Bad input prints one line naming the problem and exits with status 2.

mod commands;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "bondlab",
    version,
    about = "Contact-model SDK for the discrete element method"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in contact models and their properties (units, defaults, ranges).
    Models {
        /// Show only this model.
        name: Option<String>,
    },
    /// Drive a model through a named single-contact protocol.
    Protocol {
        /// Protocol name (`bondlab protocol --list` shows them).
        #[arg(required_unless_present_any = ["list", "file"], conflicts_with = "file")]
        name: Option<String>,
        /// Run a protocol written in TOML instead (see `harness/protocols/`); its name is the
        /// file stem and its model the file's `model` key.
        #[arg(long, value_name = "FILE.toml")]
        file: Option<PathBuf>,
        /// Contact model to drive (default: `springnetwork` for the `sn-*` decks, else
        /// `linear`).
        #[arg(long, short, conflicts_with = "file")]
        model: Option<String>,
        /// Override a model property, e.g. `--set kn=2e6` or `--set sn_tentab=[[0.5,1e-6]]`.
        #[arg(long = "set", value_name = "PROP=VALUE", conflicts_with = "file")]
        sets: Vec<String>,
        /// Output directory for CSV, SVG and summary.
        #[arg(long, short, default_value = "out")]
        out: PathBuf,
        /// List the protocols and exit.
        #[arg(long)]
        list: bool,
    },
    /// Run every protocol's closed-form checks and print the table.
    Verify {
        /// Output directory for the CSV, plots and report.
        #[arg(long, short, default_value = "out")]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Models { name } => commands::models::run(name.as_deref()),
        Command::Protocol {
            name,
            file,
            model,
            sets,
            out,
            list,
        } => {
            if list {
                commands::protocol::list()
            } else if let Some(file) = file {
                commands::protocol::run_file(&file, &out)
            } else {
                let name = name.as_deref().unwrap_or_default();
                let model = model
                    .as_deref()
                    .unwrap_or_else(|| harness::protocol::default_model(name));
                commands::protocol::run(name, model, &sets, &out)
            }
        }
        Command::Verify { out } => commands::verify::run(&out),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // Our errors already embed their causes in their message.
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
