//! Criterion bench of the linear benchmark law on the packing `bench-2000.csv` shipped in
//! `specimens/data/` (see its README): kn 1e5 N/m, ks 4e4 N/m, friction 0.5, dt 1e-6 s, no
//! damping. Throughput is reported per contact-step (active contacts at the start of the sample).
//! The packing is the copy compiled into the library, so the bench needs no file lookup.
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use models::Linear;
use specimens::{ContactTemplate, Solver, SolverParams, Timestep, packing::builtin_packing};

fn bench(c: &mut Criterion) {
    let p = builtin_packing("bench-2000.csv", 2000.0).expect("packing");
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
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let mut s = pool
            .install(|| {
                let mut s = Solver::new(
                    p.balls.clone(),
                    p.domain.clone(),
                    ContactTemplate::new(model.clone()),
                    params,
                )?;
                s.cycle(10)?;
                Ok::<_, specimens::SpecimenError>(s)
            })
            .expect("solver");
        let steps = 50u64;
        let mut g = c.benchmark_group(format!("linear-bench2000-{threads}thread"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(
            steps * s.contacts().active_count() as u64,
        ));
        g.bench_function("50 cycles", |b| {
            b.iter(|| pool.install(|| s.cycle(steps)).expect("cycle"))
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
