//! ns per linear contact update: one `step` on a compressed contact with a shear increment,
//! elastic and sliding, with and without dashpots.

use contact_api::{ContactGeometry, ContactModel, StepInput};
use criterion::{Criterion, criterion_group, criterion_main};
use models::{Linear, LinearState};
use nalgebra::Vector3;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let geometry = ContactGeometry::balls(1e-3, 1.2e-3).with_gap(-1e-6);
    let mut group = c.benchmark_group("linear_update");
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
        let mut state = LinearState::default();
        let mut sign = 1.0;
        group.bench_function(label, |b| {
            b.iter(|| {
                sign = -sign;
                let input = StepInput::new(
                    geometry,
                    Vector3::new(0.0, sign * 1e-7, 2e-8),
                    Vector3::zeros(),
                    1e-6,
                );
                black_box(model.step(&mut state, black_box(&input), &()))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
