//! `bondlab bench`: ns per contact-step of the stepping loop on the shared benchmark packings
//! (linear benchmark law, `../shared/data/README.md`), any packing in that CSV format, or any
//! saved state (`--checkpoint`, e.g. a bonded soft-bond brick), on each thread count given,
//! with the speed-up, steps/s and peak memory, next to the other codes' figures.

use anyhow::{Result, bail};
use specimens::bench::{BenchResult, bench_checkpoint, bench_packing, peak_memory_bytes};
use specimens::packing::read_packing;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
            "{label}: {} balls, {} contacts, {} thread(s), {} steps: {:.1} ns/contact-step, {:.0} steps/s, speed-up {:.2}x, {:.3} s, {} rebuilds, peak memory {mem}",
            r.balls,
            r.active,
            r.threads,
            r.steps,
            r.ns_per_contact_step(),
            r.steps_per_s(),
            speedup,
            r.wall,
            r.rebuilds
        );
    }
}

/// Runs the benchmarks.
pub fn run(
    packings: &[PathBuf],
    checkpoints: &[PathBuf],
    threads: &[usize],
    steps: Option<u64>,
) -> Result<ExitCode> {
    if threads.is_empty() || threads.contains(&0) {
        bail!("--threads: every count must be >= 1 (e.g. --threads 1,2)");
    }
    if steps == Some(0) {
        bail!("--steps: 0 (allowed: >= 1)");
    }
    let mut jobs: Vec<(PathBuf, u64)> = packings
        .iter()
        .map(|p| (p.clone(), steps.unwrap_or(2_000)))
        .collect();
    if packings.is_empty() && checkpoints.is_empty() {
        for (name, n) in DEFAULTS {
            jobs.push((default_packing(name), steps.unwrap_or(n)));
        }
    }
    for (path, n) in &jobs {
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
        if let Some(l) = reference_line(p.balls.len()) {
            println!("{l}");
        }
    }
    for path in checkpoints {
        let runs = threads
            .iter()
            .map(|&t| bench_checkpoint(path, steps.unwrap_or(1_000), t))
            .collect::<specimens::Result<Vec<_>>>()?;
        print_runs(&path.display().to_string(), &runs);
    }
    Ok(ExitCode::SUCCESS)
}
