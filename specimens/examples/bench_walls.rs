//! ns per ball–facet contact-step: a monolayer of balls resting on a floor (no ball–ball
//! contacts), linear law, fixed step, 1 thread.
//!
//! `cargo run --release -p specimens --example bench_walls -- [SIDE [STEPS]]` (defaults 100
//! balls a side, 500 steps). Prints the wall time per active wall contact-step (best and
//! median of 10 chunks) and a checksum of the heights.
use models::Linear;
use nalgebra::Vector3;
use specimens::{Balls, Boundary, ContactTemplate, Domain, Solver, SolverParams, Timestep, Wall};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error + Send + Sync>>;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let side: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(100);
    let steps: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(500);
    let r = 1e-3;
    let pitch = 2.2 * r;
    let w = side as f64 * pitch;
    let mut balls = Balls::new();
    for i in 0..side {
        for j in 0..side {
            // At the resting overlap m·g/kn, so the contacts stay closed.
            let x = Vector3::new(
                (i as f64 + 0.5) * pitch,
                (j as f64 + 0.5) * pitch,
                r - 8.2e-10,
            );
            balls.add(x, r, 2000.0)?;
        }
    }
    let domain = Domain::new(
        Vector3::new(0.0, 0.0, -0.01),
        Vector3::new(w, w, 0.01),
        [Boundary::Periodic, Boundary::Periodic, Boundary::Stop],
    )?;
    let law = ContactTemplate::new(Linear {
        kn: 1e5,
        ks: 4e4,
        fric: 0.5,
        ..Default::default()
    });
    let params = SolverParams {
        timestep: Timestep::Fixed(1e-6),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        damping: 0.7,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    pool.install(|| -> Res<()> {
        let mut s = Solver::new(balls, domain, law.clone(), params)?;
        let c = Vector3::new(0.5 * w, 0.5 * w, 0.0);
        s.add_wall(
            Wall::rectangle("floor", c, Vector3::z(), [0.5 * w, 0.5 * w])?,
            law,
        )?;
        let chunks = 10u64.min(steps).max(1);
        let mut per = Vec::new();
        for _ in 0..chunks {
            let t = Instant::now();
            s.cycle(steps / chunks)?;
            let n = s.wall_contacts().active_count().max(1) as f64;
            per.push(t.elapsed().as_secs_f64() * 1e9 / (n * (steps / chunks) as f64));
        }
        per.sort_by(f64::total_cmp);
        let sum: f64 = s.balls().pos().iter().map(|x| x.z).sum();
        println!(
            "{} balls, {} active wall contacts, {} ball-ball: best {:.1}, median {:.1} ns per \
             wall contact-step (whole cycle); checksum {sum:.12e}",
            s.balls().len(),
            s.wall_contacts().active_count(),
            s.contacts().active_count(),
            per[0],
            per[per.len() / 2]
        );
        Ok(())
    })
}
