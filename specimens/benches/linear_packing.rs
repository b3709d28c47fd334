//! Criterion bench of the linear benchmark law on the shared packing `bench-2000.csv`
//! (`shared/data/README.md`): kn 1e5 N/m, ks 4e4 N/m, friction 0.5, dt 1e-6 s, no damping.
//! Throughput is reported per contact-step (active contacts at the start of the sample).
//! The packing is looked up in `$BONDLAB_SHARED/data`, `<repo>/../shared/data`, then
//! `/work/shared/data`; the bench is skipped when it is not found.
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use models::Linear;
use specimens::{ContactTemplate, Solver, SolverParams, Timestep, packing::read_packing};
use std::path::PathBuf;

fn find(name: &str) -> Option<PathBuf> {
    let mut c = Vec::new();
    if let Ok(d) = std::env::var("BONDLAB_SHARED") {
        c.push(PathBuf::from(d).join("data").join(name));
    }
    c.push(
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/data")
            .join(name),
    );
    c.push(PathBuf::from("/work/shared/data").join(name));
    c.into_iter().find(|p| p.exists())
}

fn bench(c: &mut Criterion) {
    let Some(path) = find("bench-2000.csv") else {
        eprintln!("bench-2000.csv not found; skipping");
        return;
    };
    let p = read_packing(&path, 2000.0).expect("packing");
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
