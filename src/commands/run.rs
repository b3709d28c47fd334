//! `bondlab run SCENE.toml`: runs a scene ([`specimens::scene`]) with a progress bar on
//! stderr (hidden when stderr is not a terminal or `CI` is set) and one line per saved state
//! on stdout; lab steps add one line per run as it finishes, a heartbeat line per run still
//! going every `--heartbeat` seconds (30 by default), the summary table and the consistency
//! checks (exit status 1 when one fails). Without the bar (output to a file or a pipe) each
//! phase also starts with a line of its own, so a log says what the silence before the next
//! line is. stdout is line-buffered, so each line reaches a file as it is printed.

use super::eta::{TrendEta, human};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use specimens::lab::{LabJob, LabSummary, LiveStatus, heartbeat_line};
use specimens::scene::ensemble::Link;
use specimens::scene::{self, Goal, Observer, RunOptions, StateReport};
use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

/// Whether to draw progress bars: stderr is a terminal and `CI` is not set.
pub fn show_progress() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("CI").is_none()
}

struct Bars {
    show: bool,
    bar: Option<ProgressBar>,
    started: std::time::Instant,
    /// The time-left estimate of a solve (set by [`Observer::goal`]).
    eta: Option<TrendEta>,
}

impl Bars {
    fn say(&self, line: &str) {
        match &self.bar {
            Some(b) => b.suspend(|| println!("{line}")),
            None => println!("{line}"),
        }
    }
}

impl Observer for Bars {
    fn phase(&mut self, label: &str, total: Option<u64>) {
        if !self.show {
            println!("{label}");
            return;
        }
        let bar = match total {
            Some(n) => ProgressBar::new(n).with_style(
                ProgressStyle::with_template(
                    "{prefix:>12} [{bar:24}] {pos}/{len} cycles, ETA {eta}, {msg}",
                )
                .expect("template")
                .progress_chars("=> "),
            ),
            // Solves stop on a condition: no cycle count to aim at; the message carries an
            // estimate from the trend towards the goal instead (`goal`, `progress`).
            None => ProgressBar::new_spinner().with_style(
                ProgressStyle::with_template(
                    "{prefix:>12} {spinner} {pos} cycles, {elapsed}, {msg}",
                )
                .expect("template"),
            ),
        };
        bar.set_prefix(label.to_string());
        self.bar = Some(bar);
        self.started = std::time::Instant::now();
        self.eta = None;
    }

    fn goal(&mut self, goal: &Goal) {
        self.eta = Some(TrendEta::new(*goal));
    }

    fn progress(&mut self, cycles: u64, ratio: f64, s: [f64; 3]) {
        if let Some(b) = &self.bar {
            b.set_position(cycles);
            let rate = cycles as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
            let stress = format!("stress [{:.3e} {:.3e} {:.3e}] Pa", s[0], s[1], s[2]);
            let msg = match self.eta.as_mut() {
                // A solve: the estimate, and how far each stop criterion is.
                Some(e) => {
                    let left = match e.update(cycles, ratio, s) {
                        Some(c) if rate > 0.0 => format!("ETA ~{} (trend)", human(c / rate)),
                        _ => "ETA - (no steady trend)".to_string(),
                    };
                    format!(
                        "{left}, {rate:.0} cycles/s, {stress}, {}",
                        e.describe(ratio, s)
                    )
                }
                None => format!("{rate:.0} cycles/s, ratio {ratio:.2e}, {stress}"),
            };
            b.set_message(msg);
        }
    }

    fn phase_done(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }

    fn state(&mut self, r: &StateReport) {
        self.say(&state_line(r));
    }

    fn lab(&mut self, r: &LabSummary) {
        self.say(&format!(
            "{:<12} {} balls, peak szz {:.4e} Pa at e_zz {:.3e}, E {:.4e} Pa, nu {:.3}, bonds broken {} tension / {} shear of {}, cycles {}, wall {:.2} s ({})",
            r.name,
            r.balls,
            r.peak_stress_pa,
            r.strain_at_peak,
            r.youngs_modulus_pa,
            r.poisson_ratio,
            r.bonds_broken_tension,
            r.bonds_broken_shear,
            r.bonds_total,
            r.cycles,
            r.wall_seconds,
            r.stop_reason
        ));
    }

    fn lab_running(&mut self, running: &[(&LabJob, LiveStatus)]) {
        for (job, st) in running {
            self.say(&heartbeat_line(job, st));
        }
    }

    fn sweep_sample(&mut self, x: &specimens::scene::sweep::SweepSample) {
        self.say(&format!(
            "sweep resolution {} seed {}: {} balls, E {:.4e} Pa, tension peak {:.4e} Pa, compression peak {:.4e} Pa{}, genesis {} cycles {:.1} s, total {:.1} s",
            x.resolution,
            x.seed,
            x.balls,
            x.youngs_modulus_pa,
            x.tension_peak_pa,
            x.compression_peak_pa,
            if x.reached { "" } else { " (a test hit its cycle cap)" },
            x.genesis_cycles,
            x.genesis_seconds,
            x.total_seconds
        ));
    }
}

/// Fewest and most seconds `--heartbeat` accepts.
pub const HEARTBEAT_RANGE: (f64, f64) = (0.1, 3600.0);

/// `--heartbeat SECONDS` checked against [`HEARTBEAT_RANGE`]; `None` is 30 s.
pub fn heartbeat_interval(seconds: Option<f64>) -> Result<std::time::Duration> {
    let s = seconds.unwrap_or(30.0);
    let (lo, hi) = HEARTBEAT_RANGE;
    if !(lo..=hi).contains(&s) {
        anyhow::bail!("--heartbeat: {s} (allowed: {lo} to {hi} seconds)");
    }
    Ok(std::time::Duration::from_secs_f64(s))
}

/// The per-state report line.
pub fn state_line(r: &StateReport) -> String {
    let mut line = format!(
        "{:<12} {} balls, porosity {:.4}, coordination {:.3}, stress [{:.5e}, {:.5e}, {:.5e}] Pa",
        r.name, r.balls, r.porosity, r.coordination, r.stress[0], r.stress[1], r.stress[2]
    );
    match r.stress_ok {
        Some(true) => line.push_str(" (within tolerance of the target)"),
        Some(false) => line.push_str(" (NOT within tolerance of the target)"),
        None => {}
    }
    if let Some(b) = r.bonds {
        line.push_str(&format!(", bonds {b}"));
    }
    if r.resumed {
        line.push_str(&format!(", resumed from {}", r.path.display()));
        if r.no_history {
            line.push_str(" (version-2 checkpoint without a history: history.csv kept as it was)");
        }
    } else {
        line.push_str(&format!(
            ", cycles {}, wall {:.2} s -> {}",
            r.cycles,
            r.wall,
            r.path.display()
        ));
    }
    line
}

/// Runs the scene at `path` into `out` (default `out/<scene name>`); its genesis model and
/// checkpoints may be of any model of `models`. Built with the `mpi` feature and started by
/// `mpiexec.mpich -n N`, rank 0 runs the scene and spreads its independent work over the
/// ranks ([`specimens::scene::ensemble`]) while the others serve it, each with `threads`
/// threads; the files are those of the single-process run.
pub fn run(
    path: &Path,
    out: Option<&Path>,
    threads: Option<usize>,
    resume: bool,
    models: &impl models::ModelSet,
    heartbeat: Option<f64>,
) -> Result<ExitCode> {
    let threads = match threads {
        Some(0) => anyhow::bail!("--threads: 0 (allowed: >= 1)"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    #[cfg(not(feature = "mpi"))]
    if let Some(n) = launched_ranks().filter(|&n| n > 1) {
        // N copies would each run the whole scene into the same folder.
        anyhow::bail!(
            "started by an MPI launcher as one of {n} processes, but this bondlab is built \
             without MPI: build it with `--features mpi` (docs/ensembles.md), or run it alone"
        );
    }
    #[cfg(feature = "mpi")]
    {
        let mut mpi = super::ensemble::Mpi::start()?;
        if mpi.link().size() > 1 {
            return run_ranks(&mut mpi, path, out, threads, resume, models, heartbeat);
        }
    }
    run_here(path, out, threads, resume, models, heartbeat, None)
}

/// The process count an MPI launcher (MPICH's Hydra, Open MPI) says this process is one of.
#[cfg(not(feature = "mpi"))]
fn launched_ranks() -> Option<u32> {
    ["PMI_SIZE", "OMPI_COMM_WORLD_SIZE"]
        .iter()
        .find_map(|k| std::env::var(k).ok()?.parse().ok())
}

/// One rank of an ensemble: rank 0 runs the scene and then stops the others (or, when they
/// may be busy with work it gave up on, ends them all); the others serve it.
#[cfg(feature = "mpi")]
fn run_ranks(
    mpi: &mut super::ensemble::Mpi,
    path: &Path,
    out: Option<&Path>,
    threads: usize,
    resume: bool,
    models: &impl models::ModelSet,
    heartbeat: Option<f64>,
) -> Result<ExitCode> {
    use specimens::scene::ensemble;
    let rank = mpi.link().rank();
    if rank != 0 {
        let scratch =
            std::env::temp_dir().join(format!("bondlab-rank{rank}-{}", std::process::id()));
        let link = mpi.link();
        let served = specimens::bench::in_pool(threads, || ensemble::serve(link, &scratch));
        let _ = std::fs::remove_dir_all(&scratch);
        return match served {
            Ok(()) => Ok(ExitCode::SUCCESS),
            Err(e) => {
                // Rank 0 waits for this rank's units: only ending every rank frees it.
                eprintln!("error: rank {rank} on {}: {e}", mpi.link().host());
                mpi.abort(2)
            }
        };
    }
    let result = run_here(
        path,
        out,
        threads,
        resume,
        models,
        heartbeat,
        Some(mpi.link()),
    );
    if result.is_err() && ensemble::broken() {
        if let Err(e) = &result {
            eprintln!("error: {e}");
        }
        mpi.abort(2)
    }
    ensemble::stop_workers(mpi.link())?;
    result
}

/// Runs the scene at `path` into `out` (default `out/<scene name>`); its genesis model and
/// checkpoints may be of any model of `models`.
fn run_here(
    path: &Path,
    out: Option<&Path>,
    threads: usize,
    resume: bool,
    models: &impl models::ModelSet,
    heartbeat: Option<f64>,
    link: Option<&mut (dyn Link + '_)>,
) -> Result<ExitCode> {
    let heartbeat = heartbeat_interval(heartbeat)?;
    // A block scene (top-level `kind = "blocks"`) has its own format and runner.
    if let Ok(text) = std::fs::read_to_string(path)
        && specimens::blocks::scene::is_block_scene(&text)
    {
        return run_blocks(path, out);
    }
    let scene = scene::load(path)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new("out").join(&scene.name));
    let ranks = match link.as_deref() {
        Some(l) if l.size() > 1 => format!(" on each of {} ranks", l.size()),
        _ => String::new(),
    };
    println!(
        "scene {} ({}), {} step(s), {threads} thread(s){ranks}, output {}",
        scene.name,
        path.display(),
        scene.steps.len(),
        out.display()
    );
    let mut opts = RunOptions::new(&out);
    opts.resume = resume;
    opts.heartbeat = heartbeat;
    let mut bars = Bars {
        show: show_progress(),
        bar: None,
        started: std::time::Instant::now(),
        eta: None,
    };
    let result = specimens::bench::in_pool(threads, || {
        scene::run_scene_spread(&scene, &opts, &mut bars, models, link)
    });
    bars.phase_done();
    let run = result?;
    println!(
        "history {} ({} rows), VTK {} ({} files), total wall {:.2} s",
        out.join("history.csv").display(),
        run.history_rows,
        out.join("scene.pvd").display(),
        run.vtk_files,
        run.wall
    );
    if !run.lab.is_empty() {
        // The table and checks of the report, which covers the lab runs earlier scenes
        // left in the folder as well.
        let earlier = run.lab_report.len() - run.lab.len().min(run.lab_report.len());
        if earlier > 0 {
            println!(
                "\nlab report: {} run(s) of this scene, {earlier} earlier one(s) in {}",
                run.lab.len(),
                out.display()
            );
        }
        println!("\n{}", specimens::lab::report::text_table(&run.lab_report));
        for c in &run.lab_checks {
            let verdict = if c.passed { "pass" } else { "FAIL" };
            println!("{verdict}  {}: {}", c.name, c.detail);
        }
        println!("lab report {}", out.join("lab-report.md").display());
    }
    for (spec, rows) in &run.sweeps {
        println!("\n{}", specimens::scene::sweep::markdown(spec, rows));
        println!("sweep files {}", out.join(&spec.name).display());
    }
    for (spec, rows) in &run.safety_sweeps {
        println!("\n{}", specimens::scene::safety::markdown(spec, rows));
        println!("safety sweep files {}", out.join(&spec.name).display());
    }
    let lab_failed = run.lab_checks.iter().any(|c| !c.passed);
    Ok(
        if lab_failed || run.states.iter().any(|s| s.stress_ok == Some(false)) {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        },
    )
}

/// Runs the block scene at `path` into `out` (default `out/<scene name>`), printing its rows.
fn run_blocks(path: &Path, out: Option<&Path>) -> Result<ExitCode> {
    use specimens::blocks::scene as bscene;
    let scene = bscene::load(path)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new("out").join(&scene.name));
    println!(
        "block scene {} ({}), {} model(s), output {}",
        scene.name,
        path.display(),
        scene.models.len(),
        out.display()
    );
    let rows = bscene::run_block_scene(&scene, &out)?;
    print!("{}", specimens::blocks::scene_run::rows_table(&rows));
    Ok(if rows.iter().any(|r| r.pass == Some(false)) {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
