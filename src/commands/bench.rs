//! `bondlab bench`: ns per contact-step of the stepping loop on the benchmark packings shipped
//! in `specimens/data/` (linear benchmark law, `specimens/data/README.md`; compiled into the
//! binary, so no argument, working directory or environment variable is needed), any packing in
//! that CSV format, or any saved state (`--checkpoint`, e.g. a bonded soft-bond brick), and
//! bonded soft-bond S0 bricks built on the spot (`--brick RES`, see `specimens::bench`), on each
//! thread count given, with the speed-up, steps/s and the process's peak memory so far, next to
//! the other codes' figures; the cost per step against the number of balls (`--tile N`: each
//! packing repeated N times along z, on the first thread count); and the wall time of a whole
//! A10 genesis (`--genesis`, on the largest thread count). Without inputs: bench-2000,
//! bench-20000 (and it tiled 5x, 100k balls), the A10 and resolution-20 bricks.
//!
//! Each input is timed on all the thread counts **interleaved** (`specimens::bench::bench_solver`):
//! one copy per count, each in its own pool, cycled in turn in `--rounds` rounds, so that the
//! drifting load of a shared machine hits every count alike. A line gives the median and the
//! best round (ns per active contact-step), steps/s of the median round and the speed-up as the
//! ratio of medians (and of bests) within that run. The tiled scaling rows and `--genesis` are
//! single runs on one thread count and say so.
//!
//! `--json FILE` and `--markdown FILE` write the timing lines as rows ([`Row`]), rewritten
//! atomically after each input so that an interrupted run keeps what it measured. The scaling
//! summary lines restate rows already written and the genesis line has no per-contact figure;
//! neither is a row.

use anyhow::{Context, Result, bail};
use serde::Serialize;
use specimens::bench::{
    BenchResult, BrickBench, DEFAULT_ROUNDS, MAX_ROUNDS, Timing, bench_checkpoint_in,
    bench_packing, bench_packing_owned, bench_solver, bonded_brick, peak_memory_bytes,
    tile_packing, time_genesis,
};
use specimens::genesis::BrickParams;
use specimens::packing::{Packing, builtin_packing, read_packing};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// The default packings and their steps (`specimens/data/README.md`: 10,000 for 2k, 2,000 for
/// 20k).
const DEFAULTS: [(&str, u64); 2] = [("bench-2000.csv", 10_000), ("bench-20000.csv", 2_000)];

/// ns per contact-step, single core, from `specimens/data/README.md` (2k, 20k columns).
const REFERENCE: [(&str, f64, f64); 5] = [
    ("LAMMPS gran/hooke/history", 34.0, 41.0),
    ("LAMMPS pair granular", 49.0, 54.0),
    ("LIGGGHTS hooke/stiffness", 51.0, 56.0),
    ("YADE FrictMat", 180.0, 352.0),
    ("YADE CohFrictMat bonded", 266.0, 438.0),
];

/// Where a packing comes from: one compiled into the binary (`specimens/data/`), or a file.
enum Source {
    Builtin(&'static str),
    File(PathBuf),
}

impl Source {
    /// The name the lines and rows give it.
    fn label(&self) -> String {
        match self {
            Source::Builtin(name) => format!("specimens/data/{name}"),
            Source::File(p) => p.display().to_string(),
        }
    }

    fn read(&self) -> Result<Packing> {
        match self {
            Source::Builtin(name) => Ok(builtin_packing(name, 2000.0)?),
            Source::File(path) => {
                if !path.exists() {
                    bail!(
                        "{}: no such packing file (give a packing CSV, or no input for the built-in bench-2000 and bench-20000)",
                        path.display()
                    );
                }
                Ok(read_packing(path, 2000.0)?)
            }
        }
    }
}

fn reference_line(balls: usize) -> Option<String> {
    let col = match balls {
        2000 => 0,
        20000 => 1,
        _ => return None,
    };
    let figs: Vec<String> = REFERENCE
        .iter()
        .map(|(code, a, b)| format!("{code} {}", if col == 0 { a } else { b }))
        .collect();
    Some(format!(
        "  reference, ns/contact-step on 1 core (specimens/data/README.md): {}",
        figs.join(", ")
    ))
}

/// What a row times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A packing CSV, interleaved on every thread count.
    Packing,
    /// A bonded soft-bond S0 brick built on the spot.
    Brick,
    /// A saved state.
    Checkpoint,
    /// A packing tiled along z, a single run on the first thread count.
    Tile,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Packing => "packing",
            Kind::Brick => "brick",
            Kind::Checkpoint => "checkpoint",
            Kind::Tile => "tile",
        }
    }
}

/// One timing line of `bondlab bench`, as `--json` and `--markdown` write it.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The input as the line names it.
    pub input: String,
    /// What was timed.
    pub kind: Kind,
    /// Balls.
    pub balls: usize,
    /// Active contacts at the end of the timed steps.
    pub active_contacts: usize,
    /// Threads of the pool it ran in.
    pub threads: usize,
    /// Median round, ns per active contact-step (a single run's mean for `tile`).
    pub median_ns_per_contact_step: f64,
    /// Best round, ns per active contact-step (a single run's mean for `tile`).
    pub best_ns_per_contact_step: f64,
    /// Ratio of medians, the first thread count's over this one's; `null` for a single run.
    pub speed_up: Option<f64>,
    /// Peak resident memory of the process when the line was printed, bytes; `null` where the
    /// system does not say.
    pub peak_memory_bytes: Option<u64>,
    /// The state checksum after the timed steps, 16 hex digits (equal on every thread count).
    pub checksum: String,
}

/// The rows so far and where to write them.
struct Sink {
    rows: Vec<Row>,
    json: Option<PathBuf>,
    markdown: Option<PathBuf>,
}

impl Sink {
    /// Appends `rows` and rewrites the files, so that an interrupted run keeps what it measured.
    fn push(&mut self, rows: Vec<Row>) -> Result<()> {
        self.rows.extend(rows);
        if let Some(p) = &self.json {
            #[derive(Serialize)]
            struct Doc<'a> {
                rows: &'a [Row],
            }
            let mut text = serde_json::to_string_pretty(&Doc { rows: &self.rows })?;
            text.push('\n');
            harness::report::write_atomic(p, text.as_bytes())
                .with_context(|| format!("--json {}", p.display()))?;
        }
        if let Some(p) = &self.markdown {
            harness::report::write_atomic(p, markdown(&self.rows).as_bytes())
                .with_context(|| format!("--markdown {}", p.display()))?;
        }
        Ok(())
    }
}

/// The rows as a Markdown table (ns per active contact-step; peak memory in MiB).
fn markdown(rows: &[Row]) -> String {
    let mut t = String::from(
        "| input | kind | balls | active contacts | threads | median ns/contact-step | best ns/contact-step | speed-up | peak memory (MiB) | checksum |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for r in rows {
        let speed = r.speed_up.map_or("–".to_string(), |s| format!("{s:.2}x"));
        let mem = r.peak_memory_bytes.map_or("–".to_string(), |b| {
            format!("{:.1}", b as f64 / 1048576.0)
        });
        t.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {speed} | {mem} | `{}` |\n",
            r.input.replace('|', "\\|"),
            r.kind.name(),
            r.balls,
            r.active_contacts,
            r.threads,
            r.median_ns_per_contact_step,
            r.best_ns_per_contact_step,
            r.checksum
        ));
    }
    t
}

fn peak_memory() -> String {
    peak_memory_bytes().map_or("n/a".to_string(), |b| {
        format!("{:.1} MiB", b as f64 / (1024.0 * 1024.0))
    })
}

fn plural(n: u64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// One line per thread count of an interleaved timing: the median and best round in ns per
/// active contact-step, steps/s of the median round, and the speed-up over the first count as
/// the ratio of medians (and of bests) of this same run.
fn print_interleaved(label: &str, kind: Kind, runs: &[BenchResult]) -> Vec<Row> {
    let Some(base) = runs.first() else {
        return Vec::new();
    };
    let mut rows = Vec::new();
    for r in runs {
        println!(
            "{label}: {} balls, {} contacts, {} thread(s), {} steps in {}: median {:.1} ns/contact-step (best {:.1}), {:.0} steps/s, speed-up {:.2}x (best {:.2}x), {:.3} s timed, {} rebuilds, peak memory {}, checksum {:016x}",
            r.balls,
            r.active,
            r.threads,
            r.steps,
            plural(r.rounds.len() as u64, "round", "rounds"),
            r.median_ns_per_contact_step(),
            r.best_ns_per_contact_step(),
            r.steps_per_s(),
            r.speed_up(base),
            r.best_speed_up(base),
            r.wall,
            r.rebuilds,
            peak_memory(),
            r.checksum
        );
        rows.push(Row {
            input: label.to_string(),
            kind,
            balls: r.balls,
            active_contacts: r.active,
            threads: r.threads,
            median_ns_per_contact_step: r.median_ns_per_contact_step(),
            best_ns_per_contact_step: r.best_ns_per_contact_step(),
            speed_up: Some(r.speed_up(base)),
            peak_memory_bytes: peak_memory_bytes(),
            checksum: format!("{:016x}", r.checksum),
        });
    }
    rows
}

/// The line of a single run (one round, one thread count).
fn print_single(label: &str, r: &BenchResult) -> Row {
    println!(
        "{label}: {} balls, {} contacts, {} thread(s), {} steps, single run: {:.1} ns/contact-step, {:.0} steps/s, {:.3} s, {} rebuilds, peak memory {}, checksum {:016x}",
        r.balls,
        r.active,
        r.threads,
        r.steps,
        r.mean_ns_per_contact_step(),
        r.steps as f64 / r.wall.max(1e-12),
        r.wall,
        r.rebuilds,
        peak_memory(),
        r.checksum
    );
    let ns = r.mean_ns_per_contact_step();
    Row {
        input: label.to_string(),
        kind: Kind::Tile,
        balls: r.balls,
        active_contacts: r.active,
        threads: r.threads,
        median_ns_per_contact_step: ns,
        best_ns_per_contact_step: ns,
        speed_up: None,
        peak_memory_bytes: peak_memory_bytes(),
        checksum: format!("{:016x}", r.checksum),
    }
}

/// The runs of one input on several thread counts must end in the same state.
fn check_same(label: &str, runs: &[BenchResult]) -> Result<()> {
    if let Some(r) = runs.iter().find(|r| r.checksum != runs[0].checksum) {
        bail!(
            "{label}: the state after {} thread(s) differs from the one after {} (checksums {:016x} vs {:016x}): results must not depend on the thread count",
            r.threads,
            runs[0].threads,
            r.checksum,
            runs[0].checksum
        );
    }
    Ok(())
}

/// What `bondlab bench` was asked to time.
pub struct BenchArgs {
    /// Packings in the benchmark CSV format (`specimens/data/README.md`).
    pub packings: Vec<PathBuf>,
    /// Saved states, timed as they are.
    pub checkpoints: Vec<PathBuf>,
    /// Thread counts (the first is the speed-up reference).
    pub threads: Vec<usize>,
    /// Timed steps per thread count (else per-input defaults).
    pub steps: Option<u64>,
    /// Interleaved rounds the timed steps are split into (else [`DEFAULT_ROUNDS`], at most the
    /// steps).
    pub rounds: Option<u64>,
    /// Resolutions of bonded soft-bond S0 bricks to build and time.
    pub bricks: Vec<f64>,
    /// Copies along z for the scaling rows of each packing.
    pub tile: Option<usize>,
    /// Also time a whole A10 genesis.
    pub genesis: bool,
    /// Recompute interval (cycles) of the automatic timestep of the bricks and checkpoints
    /// while timed; `None`: the state's own (1 for the bricks).
    pub timestep_interval: Option<u32>,
    /// Write the rows as JSON here (`{"rows": [...]}`, see [`Row`]).
    pub json: Option<PathBuf>,
    /// Write the rows as a Markdown table here.
    pub markdown: Option<PathBuf>,
}

/// A scaling row: a timing and where it comes from.
struct ScalingRow {
    result: BenchResult,
    /// The interleaved timing of the first thread count (else a single run of a tiled packing).
    interleaved: bool,
}

/// Cost per step against the number of balls, on one thread count: the same law and density
/// of contacts, so a linear cost gives a constant ns per ball-step. Every figure is the mean
/// over all the timed steps of the row (total wall time over steps), as one run of those steps
/// would give.
fn print_scaling(rows: &[ScalingRow]) {
    for ScalingRow {
        result: r,
        interleaved,
    } in rows
    {
        let per_step = r.wall / r.steps as f64;
        let source = if *interleaved {
            format!(
                "mean of all {} steps of the first count's {}",
                r.steps,
                plural(r.rounds.len() as u64, "round", "rounds")
            )
        } else {
            "single run".to_string()
        };
        println!(
            "  scaling, {} thread(s): {} balls, {} contacts: {:.3} ms/step, {:.1} ns per ball-step, {:.1} ns/contact-step ({source})",
            r.threads,
            r.balls,
            r.active,
            per_step * 1e3,
            per_step / r.balls.max(1) as f64 * 1e9,
            r.mean_ns_per_contact_step()
        );
    }
}

/// Checks `--rounds` against its range and, when both are given, against `--steps` (each round
/// needs a step).
fn check_rounds(rounds: Option<u64>, steps: Option<u64>) -> Result<()> {
    let Some(r) = rounds else { return Ok(()) };
    if !(1..=MAX_ROUNDS).contains(&r) {
        bail!("--rounds: {r} (allowed: 1 to {MAX_ROUNDS})");
    }
    if let Some(s) = steps
        && r > s
    {
        bail!(
            "--rounds: {r} is more than --steps {s} (allowed: 1 to {}: each round needs a step)",
            MAX_ROUNDS.min(s)
        );
    }
    Ok(())
}

/// The timing of `steps` steps: `--rounds` as given (checked by [`check_rounds`]), else
/// [`DEFAULT_ROUNDS`] or fewer when there are fewer steps.
fn timing(steps: u64, rounds: Option<u64>) -> Result<Timing> {
    Ok(Timing::new(
        steps,
        rounds.unwrap_or(DEFAULT_ROUNDS.min(steps)),
    )?)
}

/// Runs the benchmarks; a checkpoint may hold contacts of any model of `models`.
pub fn run(args: &BenchArgs, models: &impl models::ModelSet) -> Result<ExitCode> {
    let BenchArgs {
        packings,
        checkpoints,
        threads,
        steps,
        rounds,
        bricks,
        tile,
        genesis,
        timestep_interval,
        json,
        markdown,
    } = args;
    let (steps, rounds) = (*steps, *rounds);
    if threads.is_empty() || threads.contains(&0) {
        bail!("--threads: every count must be >= 1 (e.g. --threads 1,2)");
    }
    if steps == Some(0) {
        bail!("--steps: 0 (allowed: >= 1)");
    }
    check_rounds(rounds, steps)?;
    if let Some(t) = tile
        && !(1..=1000).contains(t)
    {
        bail!("--tile: {t} (allowed: 1 to 1000)");
    }
    for &r in bricks {
        if !(1.0..=100.0).contains(&r) {
            bail!("--brick: {r} (allowed: 1 to 100)");
        }
    }
    if let (Some(j), Some(m)) = (json, markdown)
        && j == m
    {
        bail!(
            "--json and --markdown: both are {} (give two files)",
            j.display()
        );
    }
    let mut sink = Sink {
        rows: Vec::new(),
        json: json.clone(),
        markdown: markdown.clone(),
    };
    let defaults = packings.is_empty() && checkpoints.is_empty() && bricks.is_empty();
    if let Some(n) = *timestep_interval {
        if n == 0 {
            bail!("--timestep-interval: 0 (allowed: 1 to {})", u32::MAX);
        }
        if !defaults && bricks.is_empty() && checkpoints.is_empty() {
            bail!(
                "--timestep-interval: {n} given, but only packings are timed, and they run at a fixed timestep (add --brick RES or --checkpoint FILE)"
            );
        }
    }
    // (path, steps, copies along z for the scaling rows)
    let mut jobs: Vec<(Source, u64, Option<usize>)> = packings
        .iter()
        .map(|p| (Source::File(p.clone()), steps.unwrap_or(2_000), *tile))
        .collect();
    let mut brick_list = bricks.clone();
    if defaults {
        for (name, n) in DEFAULTS {
            // Scaling rows: 2k and 20k as they are, and 20k tiled 5x (100k balls).
            let copies = if name == "bench-20000.csv" {
                Some(tile.unwrap_or(5))
            } else {
                Some(tile.unwrap_or(1))
            };
            jobs.push((Source::Builtin(name), steps.unwrap_or(n), copies));
        }
        brick_list = vec![10.0, 20.0];
    }
    let mut scaling = Vec::new();
    for (source, n, copies) in &jobs {
        let p = source.read()?;
        let label = source.label();
        let runs = bench_packing(&p, threads, timing(*n, rounds)?, true)?;
        let mut rows = print_interleaved(&label, Kind::Packing, &runs);
        check_same(&label, &runs)?;
        if let Some(l) = reference_line(p.balls.len()) {
            println!("{l}");
        }
        if let Some(c) = copies {
            if let Some(first) = runs.first() {
                scaling.push(ScalingRow {
                    result: first.clone(),
                    interleaved: true,
                });
            }
            if *c > 1 {
                // Single runs: one thread count, so nothing to interleave with.
                let big = tile_packing(&p, *c, 2)?;
                let single = Timing::single(steps.unwrap_or(200))?;
                let Some(r) = bench_packing_owned(big, &threads[..1], single, true)?.pop() else {
                    bail!("{label}: the tiled packing gave no timing");
                };
                rows.push(print_single(&format!("{label} tiled {c}x along z"), &r));
                scaling.push(ScalingRow {
                    result: r,
                    interleaved: false,
                });
            }
        }
        sink.push(rows)?;
    }
    if !scaling.is_empty() {
        // Same thread count and law in every row; sorted by size.
        scaling.sort_by_key(|r| r.result.balls);
        print_scaling(&scaling);
    }
    for &res in &brick_list {
        let t = Instant::now();
        let every = timestep_interval.unwrap_or(1);
        let s = bonded_brick(&BrickBench {
            timestep_interval: every,
            ..BrickBench::with_resolution(res)
        })?;
        let built = t.elapsed().as_secs_f64();
        let n = steps.unwrap_or(if res <= 10.0 { 1_000 } else { 200 });
        let runs = bench_solver(&s, threads, timing(n, rounds)?)?;
        let dt = if every > 1 {
            format!(", timestep every {every} cycles")
        } else {
            String::new()
        };
        let input = format!("brick resolution {res} soft-bond S0{dt}");
        let label = format!("{input} (built in {built:.1} s)");
        // The row names the input without the build time, so rows of two runs compare.
        let rows = print_interleaved(&label, Kind::Brick, &runs)
            .into_iter()
            .map(|r| Row {
                input: input.clone(),
                ..r
            })
            .collect();
        check_same(&label, &runs)?;
        sink.push(rows)?;
    }
    for path in checkpoints {
        let runs = bench_checkpoint_in(
            path,
            threads,
            timing(steps.unwrap_or(1_000), rounds)?,
            *timestep_interval,
            models,
        )?;
        let label = path.display().to_string();
        let rows = print_interleaved(&label, Kind::Checkpoint, &runs);
        check_same(&label, &runs)?;
        sink.push(rows)?;
    }
    if *genesis {
        let t = *threads.iter().max().unwrap_or(&1);
        let (wall, r, cycles) = time_genesis(&BrickParams::default(), t)?;
        println!(
            "genesis A10 (docs/protocols.md §1.1), {t} thread(s), single run: {wall:.1} s, {cycles} cycles ({} relaxation, {} servo), {} balls, {:.0} cycles/s",
            r.relax_cycles,
            r.servo_cycles,
            r.balls,
            cycles as f64 / wall.max(1e-12)
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_are_checked_against_their_range_and_the_steps() {
        assert!(check_rounds(None, None).is_ok());
        assert!(check_rounds(Some(1), None).is_ok());
        assert!(check_rounds(Some(MAX_ROUNDS), None).is_ok());
        assert!(check_rounds(Some(5), Some(5)).is_ok());
        for r in [0, MAX_ROUNDS + 1] {
            let e = check_rounds(Some(r), None).unwrap_err().to_string();
            assert_eq!(e, format!("--rounds: {r} (allowed: 1 to 100)"));
        }
        let e = check_rounds(Some(8), Some(3)).unwrap_err().to_string();
        assert!(
            e.starts_with("--rounds: 8") && e.contains("--steps 3") && e.contains("1 to 3"),
            "{e}"
        );
        // Without --rounds, fewer steps than the default rounds give one round per step.
        assert_eq!(timing(3, None).unwrap().rounds(), 3);
        assert_eq!(timing(1000, None).unwrap().rounds(), DEFAULT_ROUNDS);
        assert_eq!(timing(1000, Some(7)).unwrap().round_steps().len(), 7);
    }

    fn result(threads: usize, checksum: u64) -> BenchResult {
        BenchResult {
            balls: 1,
            threads,
            steps: 1,
            wall: 1.0,
            active: 1,
            pairs: 1,
            rebuilds: 0,
            checksum,
            rounds: Vec::new(),
        }
    }

    #[test]
    fn thread_counts_that_disagree_fail() {
        assert!(check_same("p", &[result(1, 7), result(2, 7)]).is_ok());
        let e = check_same("p", &[result(1, 7), result(2, 8)])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("2 thread(s) differs from the one after 1"),
            "{e}"
        );
    }
}
