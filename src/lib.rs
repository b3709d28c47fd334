//! # bondlab — the command line of the bondlab contact-model SDK, as a library
//!
//! The `bondlab` binary is [`Cli::new`]`().run()`. A crate with its own contact model builds
//! the same command line with that model registered beside the built-in ones, and every
//! command then knows it by its [`ContactModel::NAME`]:
//!
//! ```no_run
//! # type Hertz = models::Linear; // stands in for a user's model in this example
//! use std::process::ExitCode;
//!
//! fn main() -> ExitCode {
//!     bondlab::Cli::new().model::<Hertz>().run()
//! }
//! ```
//!
//! * `models [NAME]` lists the registered models and their properties.
//! * `protocol NAME --model M [--set prop=value]... [--out DIR]` drives one model through a
//!   single-contact protocol and writes CSV, SVG and a summary; `protocol --file F.toml` runs
//!   a protocol written in TOML whose `model` key names any registered model.
//! * `verify [--out DIR] [--quick] [--jobs N]` runs every protocol with closed-form checks,
//!   the conformance suite of every registered model that has a subject
//!   ([`Registration::conformance`]), then the brick lab tests (genesis, bonding, tt, tt2,
//!   ucs, ucs2, triax; `--jobs` runs at a time) with their consistency checks, and prints the
//!   tables; exits non-zero when a check fails.
//! * `verify --extremes [--out DIR]` runs only the stability map
//!   (`specimens::extremes`): every model on a small specimen, one knob at a time over
//!   decades, each cell stable, stopped by the divergence guard or missed.
//! * `run SCENE.toml [--out DIR] [--threads N] [--resume]` runs a scene (genesis, bonding, …)
//!   with a progress bar, checkpoints, history.csv and VTK snapshots; `[genesis] model` may
//!   name any registered model.
//! * `bench [--packing FILE.csv]... [--checkpoint FILE.ckpt]... [--brick RES]... [--tile N]
//!   [--threads 1,2] [--steps N] [--rounds R] [--genesis] [--timestep-interval N]` times the
//!   stepping loop, the thread counts interleaved in R rounds (median and best ns per
//!   contact-step, speed-up as the ratio of medians, peak memory, cost per step vs balls, a
//!   whole genesis); a checkpoint may hold contacts of any registered model.
//!
//! Bad input prints one line naming the problem and exits with status 2; so does a
//! registration error (a taken model name), before any command runs.
//!
//! ## Dispatch
//! The registered models form a type-level list ([`models::registry::ModelSet`]). A command
//! that takes a model name calls [`ModelSet::visit`] with a visitor whose generic method runs
//! the whole operation for the matching type, so each model's protocols, scenes and benchmarks
//! are compiled for it, with no dynamic dispatch per contact or per step.

mod commands;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use contact_api::ContactModel;
use harness::conformance::{Subject, SuiteConfig, SuiteReport};
use models::registry::{Builtins, ModelSet, RegistryError, With};
use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

pub use models::registry;

/// How one model joins a [`Cli`]: its type, and optionally its conformance subject for
/// `verify`.
///
/// ```
/// use harness::conformance::Subject;
/// use proptest::prelude::*;
///
/// # type Hertz = models::Linear;
/// fn subject() -> Subject<Hertz> {
///     Subject::new("linear", (1e3..1e9f64).prop_map(|kn| Hertz { kn, ..Default::default() }).boxed())
/// }
/// let r = bondlab::Registration::<Hertz>::new().conformance(subject);
/// assert!(r.has_conformance());
/// ```
pub struct Registration<M: ContactModel> {
    conformance: Option<Box<dyn Fn() -> Subject<M>>>,
}

impl<M: ContactModel> Default for Registration<M> {
    fn default() -> Self {
        Registration { conformance: None }
    }
}

impl<M: ContactModel> Registration<M> {
    /// Model `M` alone: every command knows it; `verify` lists it as having no subject.
    pub fn new() -> Self {
        Self::default()
    }

    /// The conformance subject `verify` runs the suite on (the same one the model's own tests
    /// give to [`harness::conformance::assert_conforms`]).
    pub fn conformance(mut self, subject: impl Fn() -> Subject<M> + 'static) -> Self {
        self.conformance = Some(Box::new(subject));
        self
    }

    /// Whether a conformance subject was given.
    pub fn has_conformance(&self) -> bool {
        self.conformance.is_some()
    }
}

/// One registered model's conformance entry: the suite, monomorphised for it.
struct Conformance {
    model: &'static str,
    run: Option<Box<commands::verify::SuiteRun>>,
}

/// The bondlab command line over a set of models `S` (see the crate docs).
///
/// Build it with [`Cli::new`] (the built-in models) and [`Cli::model`] /
/// [`Cli::register`]; run it with [`Cli::run`]. A registration that fails (a taken or
/// unusable name) is kept and reported by `run` as an error before any command runs;
/// [`Cli::try_register`] and [`Cli::check`] give it as a value instead.
pub struct Cli<S: ModelSet = Builtins> {
    models: S,
    conformance: Vec<Conformance>,
    error: Option<RegistryError>,
}

impl Default for Cli<Builtins> {
    fn default() -> Self {
        Self::new()
    }
}

impl Cli<Builtins> {
    /// The command line with the built-in models (linear, softbond, springnetwork) and their
    /// conformance subjects.
    pub fn new() -> Self {
        use harness::conformance::builtin;
        let entry = |model, f: fn(&SuiteConfig) -> SuiteReport| Conformance {
            model,
            run: Some(Box::new(f)),
        };
        Cli {
            models: Builtins::default(),
            conformance: vec![
                entry("linear", |c| {
                    harness::conformance::run_suite(&builtin::linear(), c)
                }),
                entry("softbond", |c| {
                    harness::conformance::run_suite(&builtin::softbond(), c)
                }),
                entry("springnetwork", |c| {
                    harness::conformance::run_suite(&builtin::springnetwork(), c)
                }),
            ],
            error: None,
        }
    }
}

impl<S: ModelSet> Cli<S> {
    /// Registers model `M` without a conformance subject.
    pub fn model<M: ContactModel>(self) -> Cli<With<M, S>> {
        self.register(Registration::<M>::new())
    }

    /// Registers a model. A taken or unusable name is kept as this builder's error and
    /// reported by [`Cli::run`] (and [`Cli::check`]); the first error wins.
    pub fn register<M: ContactModel>(self, r: Registration<M>) -> Cli<With<M, S>> {
        let (models, check) = self.models.add::<M>();
        let mut conformance = self.conformance;
        conformance.push(Conformance {
            model: M::NAME,
            run: r.conformance.map(|subject| {
                Box::new(move |c: &SuiteConfig| harness::conformance::run_suite(&subject(), c))
                    as Box<commands::verify::SuiteRun>
            }),
        });
        Cli {
            models,
            conformance,
            error: self.error.or(check.err()),
        }
    }

    /// [`Cli::register`], failing at once on a taken or unusable name (or on an earlier
    /// registration's error).
    pub fn try_register<M: ContactModel>(
        self,
        r: Registration<M>,
    ) -> Result<Cli<With<M, S>>, RegistryError> {
        let cli = self.register(r);
        cli.check()?;
        Ok(cli)
    }

    /// The first registration error, if any.
    pub fn check(&self) -> Result<(), RegistryError> {
        self.error.clone().map_or(Ok(()), Err)
    }

    /// The registered models.
    pub fn models(&self) -> &S {
        &self.models
    }

    /// Parses the process's arguments and runs the command; see [`Cli::run_from`].
    pub fn run(self) -> ExitCode {
        self.run_from(std::env::args_os())
    }

    /// Parses `args` (the first is the program name) and runs the command: exit status 0 on
    /// success, 1 when a check failed, 2 on bad input or a registration error (one line on
    /// stderr); `--help` and `--version` print and exit 0, argument errors exit 2 with clap's
    /// message.
    pub fn run_from<I, T>(self, args: I) -> ExitCode
    where
        I: IntoIterator<Item = T>,
        T: Into<OsString> + Clone,
    {
        if let Err(e) = self.check() {
            eprintln!("error: model registry: {e}");
            return ExitCode::from(2);
        }
        let args = match Args::command()
            .try_get_matches_from(args)
            .and_then(|m| Args::from_arg_matches(&m))
        {
            Ok(a) => a,
            Err(e) => {
                let _ = e.print();
                return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
            }
        };
        match self.execute(args.command) {
            Ok(code) => code,
            Err(e) => {
                // Our errors already embed their causes in their message.
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        }
    }

    fn execute(&self, command: Command) -> anyhow::Result<ExitCode> {
        let models = &self.models;
        match command {
            Command::Models { name } => commands::models::run(name.as_deref(), models),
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
                    commands::protocol::run_file(&file, &out, models)
                } else {
                    let name = name.as_deref().unwrap_or_default();
                    let model = model
                        .as_deref()
                        .unwrap_or_else(|| harness::protocol::default_model(name));
                    commands::protocol::run(name, model, &sets, &out, models)
                }
            }
            Command::Verify {
                out,
                quick,
                jobs,
                heartbeat,
                compression_positive,
                extremes,
            } => {
                if extremes {
                    return commands::verify_extremes::run(&out);
                }
                let suites: Vec<_> = self
                    .conformance
                    .iter()
                    .map(|c| (c.model, c.run.as_deref()))
                    .collect();
                let opts = commands::verify::VerifyOptions {
                    quick,
                    jobs,
                    heartbeat,
                    compression_positive,
                };
                commands::verify::run(&out, &opts, &suites)
            }
            Command::Run {
                scene,
                out,
                threads,
                resume,
                heartbeat,
            } => commands::run::run(&scene, out.as_deref(), threads, resume, models, heartbeat),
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
            } => commands::bench::run(
                &commands::bench::BenchArgs {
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
                },
                models,
            ),
        }
    }
}

#[derive(Parser)]
#[command(
    name = "bondlab",
    version,
    about = "Contact-model SDK for the discrete element method"
)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the registered contact models and their properties (units, defaults, ranges).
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
        /// Run only the stability map instead: each model on a small specimen, one knob at a
        /// time (timestep, stiffness, size ratio, strain rate, damping, length unit) swept over
        /// decades; writes OUT/extremes/extremes.{json,md,svg,png}.
        #[arg(long, conflicts_with_all = ["quick", "jobs", "heartbeat", "compression_positive"])]
        extremes: bool,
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
        /// A saved state to time as it is, e.g. a bonded brick from `bondlab run` (repeatable;
        /// its contacts may be of any registered model).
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
        /// Also time a whole A10 genesis (docs/protocols.md §1.1; minutes).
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_taken_name_is_an_error_value_and_stops_run() {
        let e = Cli::new()
            .try_register(Registration::<models::Linear>::new())
            .err()
            .expect("linear is taken");
        assert!(e.to_string().contains("`linear` is taken"), "{e}");
        // The builder keeps the error; `run` refuses with status 2 before parsing.
        let cli = Cli::new().model::<models::SoftBond>();
        assert!(cli.check().is_err());
        assert_eq!(cli.run_from(["bondlab", "models"]), ExitCode::from(2));
    }

    #[test]
    fn the_builtin_cli_registers_three_models_with_subjects() {
        let cli = Cli::new();
        assert_eq!(
            cli.models().names(),
            ["linear", "softbond", "springnetwork"]
        );
        assert!(cli.conformance.iter().all(|c| c.run.is_some()));
        assert!(cli.check().is_ok());
    }
}
