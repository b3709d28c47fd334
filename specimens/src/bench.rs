//! Timing the stepping loop: ns per contact-step on a packing or any saved state, on a given
//! number of threads, and the process's peak memory. Used by `bondlab bench` and the
//! `bench_linear` example.

use crate::contact::ContactTemplate;
use crate::error::{Result, SpecimenError};
use crate::packing::Packing;
use crate::solver::{Solver, SolverParams, Timestep};
use contact_api::ContactModel;
use models::Linear;
use std::time::Instant;

/// The benchmark law of `../shared/data/README.md`: linear kn 1e5 N/m, ks 4e4 N/m, friction 0.5.
pub fn benchmark_law() -> Linear {
    Linear {
        kn: 1e5,
        ks: 4e4,
        fric: 0.5,
        ..Default::default()
    }
}

/// The benchmark timestep (s).
pub const BENCH_DT: f64 = 1e-6;

/// Warm-up cycles before timing.
pub const WARMUP: u64 = 100;

/// One timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchResult {
    /// Balls.
    pub balls: usize,
    /// Threads of the pool it ran in.
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Wall time of the timed steps (s).
    pub wall: f64,
    /// Active contacts at the end.
    pub active: usize,
    /// Contact pairs held (active or inside the skin).
    pub pairs: usize,
    /// Contact-list rebuilds during the timed steps.
    pub rebuilds: u64,
}

impl BenchResult {
    /// ns per active contact-step.
    pub fn ns_per_contact_step(&self) -> f64 {
        self.wall / (self.steps as f64 * self.active.max(1) as f64) * 1e9
    }
    /// ns per pair-step.
    pub fn ns_per_pair_step(&self) -> f64 {
        self.wall / (self.steps as f64 * self.pairs.max(1) as f64) * 1e9
    }
    /// Steps per second.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.wall.max(1e-12)
    }
}

/// Warms up `s` ([`WARMUP`] cycles) and times `steps` cycles in the current rayon pool.
pub fn time_solver<M: ContactModel>(s: &mut Solver<M>, steps: u64) -> Result<BenchResult> {
    s.cycle(WARMUP)?;
    let r0 = s.rebuild_count();
    let t = Instant::now();
    s.cycle(steps)?;
    let wall = t.elapsed().as_secs_f64();
    Ok(BenchResult {
        balls: s.balls().len(),
        threads: rayon::current_num_threads(),
        steps,
        wall,
        active: s.contacts().active_count(),
        pairs: s.contacts().len(),
        rebuilds: s.rebuild_count() - r0,
    })
}

/// Runs `f` in a pool of `threads` threads.
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SpecimenError::ThreadPool(e.to_string()))?
        .install(f)
}

/// The benchmark on a packing: balls renumbered in Morton order (unless `reorder` is false),
/// the [`benchmark_law`], fixed timestep [`BENCH_DT`], timed on `threads` threads.
pub fn bench_packing(
    p: &Packing,
    steps: u64,
    threads: usize,
    reorder: bool,
) -> Result<BenchResult> {
    let mut balls = p.balls.clone();
    if reorder {
        let order = balls.spatial_order(p.domain.lo());
        balls.permute(&order)?;
    }
    let domain = p.domain.clone();
    in_pool(threads, move || {
        let params = SolverParams {
            timestep: Timestep::Fixed(BENCH_DT),
            ..Default::default()
        };
        let mut s = Solver::new(balls, domain, ContactTemplate::new(benchmark_law()), params)?;
        time_solver(&mut s, steps)
    })
}

/// Peak resident memory of this process (`VmHWM` in `/proc/self/status`), in bytes; `None`
/// where that file does not exist.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Times `steps` cycles of a saved state (any model a scene writes) on `threads` threads.
pub fn bench_checkpoint(path: &std::path::Path, steps: u64, threads: usize) -> Result<BenchResult> {
    let state = crate::scene::load_state(path)?;
    in_pool(threads, move || match state {
        crate::scene::AnyState::Linear(mut s) => time_solver(s.as_mut(), steps),
        crate::scene::AnyState::SoftBond(mut s) => time_solver(s.as_mut(), steps),
    })
}
