//! ns per contact-step of the linear benchmark law on a shared packing.
//! `cargo run --release -p specimens --example bench_linear -- PATH STEPS [THREADS]`
use models::Linear;
use specimens::{ContactTemplate, Solver, SolverParams, Timestep, packing::read_packing};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .map(String::as_str)
        .unwrap_or("../shared/data/bench-2000.csv");
    let steps: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let threads: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let mut p = read_packing(std::path::Path::new(path), 2000.0)?;
    if std::env::var_os("BONDLAB_NO_REORDER").is_none() {
        let order = p.balls.spatial_order(p.domain.lo());
        p.balls.permute(&order)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let model = Linear { kn: 1e5, ks: 4e4, fric: 0.5, ..Default::default() };
        let params = SolverParams { timestep: Timestep::Fixed(1e-6), ..Default::default() };
        let mut s = Solver::new(p.balls, p.domain, ContactTemplate::new(model), params)?;
        s.cycle(100)?;
        let r0 = s.rebuild_count();
        let t = Instant::now();
        s.cycle(steps)?;
        let wall = t.elapsed().as_secs_f64();
        let active = s.contacts().active_count();
        let pairs = s.contacts().len();
        println!(
            "{} balls, {} threads, {} steps: {:.3} s, {:.1} us/step, {:.1} ns per active contact-step ({} active), {:.1} ns per pair-step ({} pairs), {} rebuilds",
            s.balls().len(), threads, steps, wall, wall / steps as f64 * 1e6,
            wall / (steps as f64 * active as f64) * 1e9, active,
            wall / (steps as f64 * pairs as f64) * 1e9, pairs, s.rebuild_count() - r0
        );
        Ok(())
    })
}
