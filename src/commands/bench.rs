//! `bondlab bench`: ns per contact-step of the stepping loop on the shared benchmark packings
//! (linear benchmark law, `../shared/data/README.md`), any packing in that CSV format, or any
//! saved state (`--checkpoint`, e.g. a bonded soft-bond brick), and bonded soft-bond S0 bricks
//! built on the spot (`--brick RES`, see `specimens::bench`), on each thread count given, with
//! the speed-up, steps/s and the process's peak memory so far, next to the other codes'
//! figures; the cost per step against the number of balls (`--tile N`: each packing repeated
//! N times along z, on the first thread count); and the wall time of a whole A10 genesis
//! (`--genesis`, on the largest thread count). Without inputs: bench-2000, bench-20000 (and it
//! tiled 5x, 100k balls), the A10 and resolution-20 bricks.

use anyhow::{Result, bail};
use specimens::bench::{
    BenchResult, BrickBench, bench_checkpoint, bench_packing, bench_solver, bonded_brick,
    peak_memory_bytes, tile_packing, time_genesis,
};
use specimens::genesis::BrickParams;
use specimens::packing::read_packing;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The default packings and their steps (README: 10,000 for 2k, 2,000 for 20k).
const DEFAULTS: [(&str, u64); 2] = [("bench-2000.csv", 10_000), ("bench-20000.csv", 2_000)];

/// ns per contact-step, single core, from `../shared/data/README.md` (2k, 20k columns).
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
        "  reference, ns/contact-step on 1 core (../shared/data/README.md): {}",
        figs.join(", ")
    ))
}

fn print_runs(label: &str, runs: &[BenchResult]) {
    let base = runs.first().map(|r| r.wall);
    for r in runs {
        let speedup = base.map_or(1.0, |b| b / r.wall);
        let mem = peak_memory_bytes().map_or("n/a".to_string(), |b| {
            format!("{:.1} MiB", b as f64 / (1024.0 * 1024.0))
        });
        println!(
            "{label}: {} balls, {} contacts, {} thread(s), {} steps: {:.1} ns/contact-step, {:.0} steps/s, speed-up {:.2}x, {:.3} s, {} rebuilds, peak memory {mem}, checksum {:016x}",
            r.balls,
            r.active,
            r.threads,
            r.steps,
            r.ns_per_contact_step(),
            r.steps_per_s(),
            speedup,
            r.wall,
            r.rebuilds,
            r.checksum
        );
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
    /// Packings in the shared CSV format.
    pub packings: Vec<PathBuf>,
    /// Saved states, timed as they are.
    pub checkpoints: Vec<PathBuf>,
    /// Thread counts (the first is the speed-up reference).
    pub threads: Vec<usize>,
    /// Timed steps per run (else per-input defaults).
    pub steps: Option<u64>,
    /// Resolutions of bonded soft-bond S0 bricks to build and time.
    pub bricks: Vec<f64>,
    /// Copies along z for the scaling rows of each packing.
    pub tile: Option<usize>,
    /// Also time a whole A10 genesis.
    pub genesis: bool,
}

/// Cost per step against the number of balls, on one thread count: the same law and density
/// of contacts, so a linear cost gives a constant ns per ball-step.
fn print_scaling(rows: &[BenchResult]) {
    for r in rows {
        let per_step = r.wall / r.steps as f64;
        println!(
            "  scaling, {} thread(s): {} balls, {} contacts: {:.3} ms/step, {:.1} ns per ball-step, {:.1} ns/contact-step",
            r.threads,
            r.balls,
            r.active,
            per_step * 1e3,
            per_step / r.balls.max(1) as f64 * 1e9,
            r.ns_per_contact_step()
        );
    }
}

/// Runs the benchmarks.
pub fn run(args: &BenchArgs) -> Result<ExitCode> {
    let BenchArgs {
        packings,
        checkpoints,
        threads,
        steps,
        bricks,
        tile,
        genesis,
    } = args;
    let steps = *steps;
    if threads.is_empty() || threads.contains(&0) {
        bail!("--threads: every count must be >= 1 (e.g. --threads 1,2)");
    }
    if steps == Some(0) {
        bail!("--steps: 0 (allowed: >= 1)");
    }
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
        let runs = threads
            .iter()
            .map(|&t| bench_packing(&p, *n, t, true))
            .collect::<specimens::Result<Vec<_>>>()?;
        print_runs(&path.display().to_string(), &runs);
        check_same(&path.display().to_string(), &runs)?;
        if let Some(l) = reference_line(p.balls.len()) {
            println!("{l}");
        }
        if let Some(c) = copies {
            scaling.push(runs[0]);
            if *c > 1 {
                let big = tile_packing(&p, *c, 2)?;
                let r = bench_packing(&big, steps.unwrap_or(200), threads[0], true)?;
                print_runs(&format!("{} tiled {c}x along z", path.display()), &[r]);
                scaling.push(r);
            }
        }
    }
    if !scaling.is_empty() {
        // Same thread count and law in every row; sorted by size.
        scaling.sort_by_key(|r| r.balls);
        print_scaling(&scaling);
    }
    for &res in &brick_list {
        let t = Instant::now();
        let s = bonded_brick(&BrickBench::with_resolution(res))?;
        let built = t.elapsed().as_secs_f64();
        let n = steps.unwrap_or(if res <= 10.0 { 1_000 } else { 200 });
        let runs = threads
            .iter()
            .map(|&t| bench_solver(&s, n, t))
            .collect::<specimens::Result<Vec<_>>>()?;
        let label = format!("brick resolution {res} soft-bond S0 (built in {built:.1} s)");
        print_runs(&label, &runs);
        check_same(&label, &runs)?;
    }
    for path in checkpoints {
        let runs = threads
            .iter()
            .map(|&t| bench_checkpoint(path, steps.unwrap_or(1_000), t))
            .collect::<specimens::Result<Vec<_>>>()?;
        print_runs(&path.display().to_string(), &runs);
        check_same(&path.display().to_string(), &runs)?;
    }
    if *genesis {
        let t = *threads.iter().max().unwrap_or(&1);
        let (wall, r, cycles) = time_genesis(&BrickParams::default(), t)?;
        println!(
            "genesis A10 (protocols.md 1.1), {t} thread(s): {wall:.1} s, {cycles} cycles ({} relaxation, {} servo), {} balls, {:.0} cycles/s",
            r.relax_cycles,
            r.servo_cycles,
            r.balls,
            cycles as f64 / wall.max(1e-12)
        );
    }
    Ok(ExitCode::SUCCESS)
}
