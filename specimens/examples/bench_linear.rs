//! ns per contact-step of the linear benchmark law on the benchmark packings, 1 and 2 threads.
//!
//! `cargo run --release -p specimens --example bench_linear -- [STEPS_2K [STEPS_20K [PATH_DIR]]]`
//!
//! Without `PATH_DIR` it times the copies of `bench-2000.csv` and `bench-20000.csv` compiled
//! into the library from `specimens/data/`; with it, the files of that name in `PATH_DIR`.
//!
//! For each packing (bench-2000, bench-20000) it builds one solver per thread count (1 and 2
//! rayon threads) and cycles them **interleaved** in chunks, so that load from other processes
//! on a shared machine hits both alike. Per chunk it records the wall time; it prints the
//! median and the best chunk (ns per active contact-step and per pair-step), the speed-up
//! (ratio of medians, measured in the same run) and a checksum of the final positions, which
//! must be equal for 1 and 2 threads (results do not depend on the thread count).
//! `BONDLAB_BENCH_THREADS=1,2,4` picks the thread counts (the first is the reference).
//! Set `BONDLAB_NO_REORDER` to keep the file's ball order instead of the spatial order.
use models::Linear;
use specimens::{
    ContactTemplate, PhaseTimes, Solver, SolverParams, Timestep,
    packing::{Packing, builtin_packing, read_packing},
};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn build(p: &Packing) -> Res<Solver<Linear>> {
    let mut p = p.clone();
    if std::env::var_os("BONDLAB_NO_REORDER").is_none() {
        let order = p.balls.spatial_order(p.domain.lo());
        p.balls.permute(&order)?;
    }
    let model = Linear {
        kn: 1e5,
        ks: 4e4,
        fric: 0.5,
        ..Default::default()
    };
    let params = SolverParams {
        timestep: Timestep::Fixed(1e-6),
        ..Default::default()
    };
    Ok(Solver::new(
        p.balls,
        p.domain,
        ContactTemplate::new(model),
        params,
    )?)
}

/// FNV-1a over the bits of every position and velocity component.
fn checksum(s: &Solver<Linear>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for v in s.balls().pos().iter().chain(s.balls().vel()) {
        for k in 0..3 {
            h = (h ^ v[k].to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn run(p: &Packing, steps: u64) -> Res<()> {
    // `BONDLAB_BENCH_THREADS=1` (e.g. under callgrind) runs one pool only.
    let threads: Vec<usize> = match std::env::var("BONDLAB_BENCH_THREADS") {
        Ok(v) => v
            .split(',')
            .map(|t| t.trim().parse())
            .collect::<std::result::Result<_, _>>()?,
        Err(_) => vec![1, 2],
    };
    let pools: Vec<_> = threads
        .iter()
        .map(|&t| rayon::ThreadPoolBuilder::new().num_threads(t).build())
        .collect::<std::result::Result<_, _>>()?;
    let mut solvers = Vec::new();
    for pool in &pools {
        let mut s = pool.install(|| build(p))?;
        pool.install(|| s.cycle(100))?;
        solvers.push(s);
    }
    let chunks = 10u64.min(steps).max(1);
    let per_chunk = steps / chunks;
    let mut times = vec![Vec::new(); threads.len()];
    let mut active = vec![0usize; threads.len()];
    let r0: Vec<u64> = solvers.iter().map(|s| s.rebuild_count()).collect();
    for _ in 0..chunks {
        for (k, (pool, s)) in pools.iter().zip(solvers.iter_mut()).enumerate() {
            let t = Instant::now();
            pool.install(|| s.cycle(per_chunk))?;
            times[k].push(t.elapsed().as_secs_f64() / per_chunk as f64);
            active[k] += s.contacts().active_count();
        }
    }
    let mut med = Vec::new();
    for (k, s) in solvers.iter().enumerate() {
        let act = active[k] as f64 / chunks as f64;
        let pairs = s.contacts().len() as f64;
        let best = times[k].iter().copied().fold(f64::INFINITY, f64::min);
        let m = median(&mut times[k]);
        med.push(m);
        println!(
            "{} balls, {} thread(s), {} steps: median {:.1} ns per active contact-step \
             (best {:.1}), {:.1} ns per pair-step; {:.0} active, {} pairs, {} rebuilds, \
             checksum {:016x}",
            s.balls().len(),
            threads[k],
            per_chunk * chunks,
            m / act * 1e9,
            best / act * 1e9,
            m / pairs * 1e9,
            act,
            pairs,
            s.rebuild_count() - r0[k],
            checksum(s)
        );
    }
    for k in 1..threads.len() {
        println!(
            "  {}-thread speed-up {:.2}x (median chunk times, same run)",
            threads[k],
            med[0] / med[k]
        );
    }
    // Per-part breakdown (wall time of each part of the cycle, same steps for both pools).
    for (k, (pool, s)) in pools.iter().zip(solvers.iter_mut()).enumerate() {
        let mut t = PhaseTimes::default();
        let n = per_chunk.max(1) * 2;
        pool.install(|| s.cycle_profiled(n, &mut t))?;
        let per = |x: f64| x / (n as f64 * s.contacts().active_count() as f64) * 1e9;
        println!(
            "  parts, {} thread(s), ns per active contact-step: forces {:.1}, gather {:.1}, \
             integrate {:.1}, boundaries+check {:.1}, rebuild {:.1}; total {:.1}",
            threads[k],
            per(t.forces),
            per(t.gather),
            per(t.integrate),
            per(t.boundaries),
            per(t.rebuild),
            per(t.total())
        );
    }
    if solvers.iter().any(|s| checksum(s) != checksum(&solvers[0])) {
        return Err("results differ between 1 and 2 threads".into());
    }
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let steps_2k: u64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let steps_20k: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(200);
    let dir = args.get(3).map(std::path::Path::new);
    for (file, steps) in [("bench-2000.csv", steps_2k), ("bench-20000.csv", steps_20k)] {
        if steps > 0 {
            let p = match dir {
                Some(d) => read_packing(&d.join(file), 2000.0)?,
                None => builtin_packing(file, 2000.0)?,
            };
            run(&p, steps)?;
        }
    }
    Ok(())
}
