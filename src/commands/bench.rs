//! `bondlab bench`: ns per contact-step of the stepping loop on the shared benchmark packings
//! (linear benchmark law, docs/performance.md §3), any packing in that CSV format, or any
//! saved state (`--checkpoint`, e.g. a bonded soft-bond brick), and bonded soft-bond S0 bricks
//! built on the spot (`--brick RES`, see `specimens::bench`), on each thread count given, with
//! the speed-up, steps/s and the process's peak memory so far, next to the other codes'
//! figures; the cost per step against the number of balls (`--tile N`: each packing repeated
//! N times along z, on the first thread count); and the wall time of a whole A10 genesis
//! (`--genesis`, on the largest thread count). Without inputs: bench-2000, bench-20000 (and it
//! tiled 5x, 100k balls), the A10 and resolution-20 bricks.
//!
//! Each input is timed on all the thread counts **interleaved** (`specimens::bench::bench_solver`):
//! one copy per count, each in its own pool, cycled in turn in `--rounds` rounds, so that the
//! drifting load of a shared machine hits every count alike. A line gives the median and the
//! best round (ns per active contact-step), steps/s of the median round and the speed-up as the
//! ratio of medians (and of bests) within that run. The tiled scaling rows and `--genesis` are
//! single runs on one thread count and say so.

use anyhow::{Result, bail};
use specimens::bench::{
    BenchResult, BrickBench, DEFAULT_ROUNDS, MAX_ROUNDS, Timing, bench_checkpoint_in,
    bench_packing, bench_solver, bonded_brick, peak_memory_bytes, tile_packing, time_genesis,
};
use specimens::genesis::BrickParams;
use specimens::packing::read_packing;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The default packings and their steps (README: 10,000 for 2k, 2,000 for 20k).
const DEFAULTS: [(&str, u64); 2] = [("bench-2000.csv", 10_000), ("bench-20000.csv", 2_000)];

/// ns per contact-step, single core, of other codes on the same packings (docs/performance.md §3;
/// 2k, 20k columns).
const REFERENCE: [(&str, f64, f64); 5] = [
    ("LAMMPS gran/hooke/history", 34.0, 41.0),
    ("LAMMPS pair granular", 49.0, 54.0),
    ("LIGGGHTS hooke/stiffness", 51.0, 56.0),
    ("YADE FrictMat", 180.0, 352.0),
    ("YADE CohFrictMat bonded", 266.0, 438.0),
];

/// `../shared/data/NAME` relative to the working directory (the repo root), else
/// `$BONDLAB_SHARED/data/NAME`.
fn default_packing(name: &str) -> PathBuf {
    let local = Path::new("..").join("shared").join("data").join(name);
    if !local.exists()
        && let Some(shared) = std::env::var_os("BONDLAB_SHARED")
    {
        return PathBuf::from(shared).join("data").join(name);
    }
    local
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
        "  reference, ns/contact-step on 1 core (docs/performance.md §3): {}",
        figs.join(", ")
    ))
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
fn print_interleaved(label: &str, runs: &[BenchResult]) {
    let Some(base) = runs.first() else { return };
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
    }
}

/// The line of a single run (one round, one thread count).
fn print_single(label: &str, r: &BenchResult) {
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
    /// Packings in the shared CSV format.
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
    let mut jobs: Vec<(PathBuf, u64, Option<usize>)> = packings
        .iter()
        .map(|p| (p.clone(), steps.unwrap_or(2_000), *tile))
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
            jobs.push((default_packing(name), steps.unwrap_or(n), copies));
        }
        brick_list = vec![10.0, 20.0];
    }
    let mut scaling = Vec::new();
    for (path, n, copies) in &jobs {
        if !path.exists() {
            bail!(
                "{}: no such packing file (run from the repository root, set BONDLAB_SHARED, or pass --packing FILE.csv)",
                path.display()
            );
        }
        let p = read_packing(path, 2000.0)?;
        let runs = bench_packing(&p, threads, timing(*n, rounds)?, true)?;
        print_interleaved(&path.display().to_string(), &runs);
        check_same(&path.display().to_string(), &runs)?;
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
                let Some(r) = bench_packing(&big, &threads[..1], single, true)?.pop() else {
                    bail!("{}: the tiled packing gave no timing", path.display());
                };
                print_single(&format!("{} tiled {c}x along z", path.display()), &r);
                scaling.push(ScalingRow {
                    result: r,
                    interleaved: false,
                });
            }
        }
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
        let label = format!("brick resolution {res} soft-bond S0{dt} (built in {built:.1} s)");
        print_interleaved(&label, &runs);
        check_same(&label, &runs)?;
    }
    for path in checkpoints {
        let runs = bench_checkpoint_in(
            path,
            threads,
            timing(steps.unwrap_or(1_000), rounds)?,
            *timestep_interval,
            models,
        )?;
        print_interleaved(&path.display().to_string(), &runs);
        check_same(&path.display().to_string(), &runs)?;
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
