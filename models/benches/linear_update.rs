//! ns per linear contact update.
//!
//! A solver updates many independent contacts per step, so the figure that matters is
//! throughput: one iteration steps a batch of 4096 contacts (each with its own state and its
//! own increment, as in an assembly), and criterion reports time per contact via
//! `Throughput::Elements`. Cases: elastic, sliding, sliding with dashpots.

use contact_api::{ContactGeometry, ContactModel, StepInput};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use models::{Linear, LinearState};
use nalgebra::Vector3;
use std::hint::black_box;

const BATCH: usize = 4096;

fn bench(c: &mut Criterion) {
    let geometry = ContactGeometry::balls(1e-3, 1.2e-3).with_gap(-1e-6);
    let inputs: Vec<StepInput> = (0..BATCH)
        .map(|i| {
            let phase = i as f64 * 0.37;
            StepInput::new(
                geometry,
                Vector3::new(0.0, phase.sin() * 1e-7, phase.cos() * 1e-7),
                Vector3::zeros(),
                1e-6,
            )
        })
        .collect();
    let mut group = c.benchmark_group("linear_update");
    group.throughput(Throughput::Elements(BATCH as u64));
    for (label, fric, dashpot) in [
        ("elastic", 1e3, 0.0),
        ("sliding", 0.1, 0.0),
        ("sliding_dashpot", 0.1, 0.2),
    ] {
        let mut model = Linear {
            kn: 1e5,
            ks: 4e4,
            fric,
            ..Default::default()
        };
        model.dashpot.nratio = dashpot;
        model.dashpot.sratio = dashpot;
        let mut states = vec![LinearState::default(); BATCH];
        group.bench_function(label, |b| {
            b.iter(|| {
                for (state, input) in states.iter_mut().zip(&inputs) {
                    black_box(model.step(state, black_box(input), &()));
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
