//! Runs the brick genesis of docs/protocols.md §1.1 and prints what it reached.
//! `cargo run --release -p specimens --example genesis_brick -- [RESOLUTION] [THREADS]`
use specimens::{BrickParams, brick_genesis};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().collect();
    let resolution: f64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let threads: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let p = BrickParams {
        resolution,
        ..Default::default()
    };
    let t = Instant::now();
    let (s, r) = pool.install(|| brick_genesis(&p))?;
    let wall = t.elapsed().as_secs_f64();
    println!(
        "resolution {resolution}, {threads} thread(s): {} balls, {} relaxation + {} servo cycles, {wall:.2} s wall",
        r.balls, r.relax_cycles, r.servo_cycles
    );
    println!(
        "iso: stress diag [{:.5e}, {:.5e}, {:.5e}] Pa, ratio {:.3e}, porosity {:.4}, coordination {:.3}, dt {:.3e} s, rebuilds {}",
        r.stress[(0, 0)],
        r.stress[(1, 1)],
        r.stress[(2, 2)],
        r.ratio,
        r.porosity,
        r.coordination,
        s.timestep(),
        s.rebuild_count()
    );
    Ok(())
}
