//! `bondlab`: the command-line front of the bondlab contact-model SDK.
//!
//! * `bondlab models [NAME]` lists the built-in models and their properties.
//! * `bondlab protocol NAME --model M [--set prop=value]... [--out DIR]` drives one model
//!   through a single-contact protocol and writes CSV, SVG and a summary.
//! * `bondlab verify [--out DIR] [--quick] [--jobs N]` runs every protocol with closed-form
//!   checks, then the brick lab tests (genesis, bonding, tt, tt2, ucs, ucs2, triax; `--jobs`
//!   runs at a time) with their consistency checks, and prints the tables; exits non-zero when
//!   a check fails.
//! * `bondlab run SCENE.toml [--out DIR] [--threads N] [--resume]` runs a scene (genesis,
//!   bonding, …) with a progress bar, checkpoints, history.csv and VTK snapshots.
//! * `bondlab bench [--packing FILE.csv]... [--checkpoint FILE.ckpt]... [--brick RES]...
//!   [--tile N] [--threads 1,2] [--steps N] [--rounds R] [--genesis]
//!   [--timestep-interval N]` times the stepping loop,
//!   the thread counts interleaved in R rounds (median and best ns per contact-step, speed-up
//!   as the ratio of medians, peak memory, cost per step vs balls, a whole genesis).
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
        /// Small specimens for the assembly decks: the brick lab set on a resolution-6 brick
        /// (S0: tt, tt2, ucs, ucs2; S10: tt2, ucs2) and small rigid-block specimens.
        #[arg(long)]
        quick: bool,
        /// Brick lab runs at a time, >= 1 [default: the number of cores].
        #[arg(long)]
        jobs: Option<usize>,
        /// Seconds between progress lines for lab runs still going (0.1 to 3600) [default: 30].
        #[arg(long, value_name = "S")]
        heartbeat: Option<f64>,
        /// Draw the brick lab figures compression positive (default: tension positive).
        #[arg(long)]
        compression_positive: bool,
    },
    /// Run a scene (specimen genesis, bonding, ...) written in TOML (see specimens/scenes/).
    Run {
        /// The scene file.
        scene: PathBuf,
        /// Output directory for checkpoints, history.csv and VTK files [default: out/ and the scene's name].
        #[arg(long, short)]
        out: Option<PathBuf>,
        /// Worker threads [default: all cores]; results do not depend on it.
        #[arg(long, short = 'j')]
        threads: Option<usize>,
        /// Reuse the genesis and bonded checkpoints already in the output directory; history.csv
        /// is rebuilt from the rows the reused states carry (no rows repeated after a crash).
        #[arg(long)]
        resume: bool,
        /// Seconds between progress lines for lab runs still going (0.1 to 3600) [default: 30].
        #[arg(long, value_name = "S")]
        heartbeat: Option<f64>,
    },
    /// Time the stepping loop: ns per contact-step on 1, 2, ... threads, speed-up, peak memory.
    Bench {
        /// A packing in the benchmark CSV format (repeatable) [default: bench-2000.csv and
        /// bench-20000.csv of specimens/data/, built into the binary].
        #[arg(long, value_name = "FILE.csv")]
        packing: Vec<PathBuf>,
        /// A saved state to time as it is, e.g. a bonded brick from `bondlab run` (repeatable).
        #[arg(long, value_name = "FILE.ckpt")]
        checkpoint: Vec<PathBuf>,
        /// Thread counts, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Timed steps per run [default: 10000 for 2k balls, 2000 for 20k, 2000 for other
        /// packings, 1000 for checkpoints and the A10 brick, 200 for larger bricks and the
        /// scaling rows].
        #[arg(long)]
        steps: Option<u64>,
        /// Rounds the timed steps of each input are split into, cycling the thread counts in
        /// turn (1 to 100, at most --steps; 1 = each count's whole run back to back) [default:
        /// 5].
        #[arg(long, value_name = "R")]
        rounds: Option<u64>,
        /// A bonded soft-bond S0 brick of this resolution to build and time (repeatable)
        /// [default: 10 and 20 when nothing else is given].
        #[arg(long, value_name = "RES")]
        brick: Vec<f64>,
        /// Also time each packing repeated this many times along z (cost per step vs balls)
        /// [default: 5 for bench-20000 when nothing else is given].
        #[arg(long, value_name = "N")]
        tile: Option<usize>,
        /// Also time a whole A10 genesis (protocols.md §1.1; minutes).
        #[arg(long)]
        genesis: bool,
        /// Recompute the automatic timestep of the bricks and checkpoints every N cycles while
        /// timed (N >= 1; the packings have a fixed timestep) [default: the state's own, 1 for
        /// the bricks].
        #[arg(long, value_name = "N")]
        timestep_interval: Option<u32>,
        /// Also write every timing row as JSON to this file ({"rows": [...]}).
        #[arg(long, value_name = "FILE")]
        json: Option<PathBuf>,
        /// Also write every timing row as a Markdown table to this file.
        #[arg(long, value_name = "FILE")]
        markdown: Option<PathBuf>,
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
        Command::Verify {
            out,
            quick,
            jobs,
            heartbeat,
            compression_positive,
        } => commands::verify::run(
            &out,
            &commands::verify::VerifyOptions {
                quick,
                jobs,
                heartbeat,
                compression_positive,
            },
        ),
        Command::Run {
            scene,
            out,
            threads,
            resume,
            heartbeat,
        } => commands::run::run(&scene, out.as_deref(), threads, resume, heartbeat),
        Command::Bench {
            packing,
            checkpoint,
            threads,
            steps,
            rounds,
            brick,
            tile,
            genesis,
            timestep_interval,
            json,
            markdown,
        } => commands::bench::run(&commands::bench::BenchArgs {
            packings: packing,
            checkpoints: checkpoint,
            threads,
            steps,
            rounds,
            bricks: brick,
            tile,
            genesis,
            timestep_interval,
            json,
            markdown,
        }),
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
