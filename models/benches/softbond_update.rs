//! ns per soft-bond contact update, in the batch style of `linear_update`.
//!
//! One iteration steps 4096 independent contacts (each its own state and increment, as in an
//! assembly); criterion reports time per contact via `Throughput::Elements`. Cases: bonded
//! elastic (all six components loaded, strength checks every step, never failing) and
//! unbonded under compression (friction limits on shear, bending and twisting).

use contact_api::{ContactGeometry, ContactModel, GapInterval, Method, StepInput};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use models::{SoftBond, SoftBondState};
use nalgebra::Vector3;
use std::hint::black_box;

const BATCH: usize = 4096;

fn model() -> SoftBond {
    let mut m = SoftBond {
        ten: 20e6,
        coh: 100e6,
        fric: 0.5,
        soft: 10.0,
        ..Default::default()
    };
    let mut s = SoftBondState::default();
    m.apply_method(
        &mut s,
        &ContactGeometry::balls(1.25e-3, 1.25e-3),
        &Method::Deformability {
            emod: 50e9,
            kratio: 2.5,
        },
    )
    .expect("valid deformability");
    m
}

fn bench(c: &mut Criterion) {
    let geometry = ContactGeometry::balls(1.25e-3, 1.3e-3).with_gap(-1e-7);
    let inputs: Vec<StepInput> = (0..BATCH)
        .map(|i| {
            let phase = i as f64 * 0.37;
            StepInput::new(
                geometry,
                Vector3::new(0.0, phase.sin() * 1e-10, phase.cos() * 1e-10),
                Vector3::new(phase.cos() * 1e-8, phase.sin() * 1e-8, phase.cos() * 1e-8),
                1e-7,
            )
        })
        .collect();
    let mut group = c.benchmark_group("softbond_update");
    group.throughput(Throughput::Elements(BATCH as u64));

    // Bonded: stress-free bonds jiggled by zero-mean increments, far from their strengths.
    let mut bonded = model();
    let mut bonded_states = vec![SoftBondState::default(); BATCH];
    for s in &mut bonded_states {
        bonded
            .apply_method(
                s,
                &geometry,
                &Method::Bond {
                    gap: GapInterval::up_to(0.0),
                },
            )
            .expect("bond");
    }
    group.bench_function("bonded_elastic", |b| {
        b.iter(|| {
            for (state, input) in bonded_states.iter_mut().zip(&inputs) {
                black_box(bonded.step(state, black_box(input), &()));
            }
        })
    });

    // Unbonded under compression, with friction limits active on the moments.
    let unbonded = model();
    let mut states = vec![SoftBondState::default(); BATCH];
    group.bench_function("unbonded", |b| {
        b.iter(|| {
            for (state, input) in states.iter_mut().zip(&inputs) {
                black_box(unbonded.step(state, black_box(input), &()));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
