//! ns per spring-network contact update.
//!
//! Batch style as `linear_update`: one iteration steps 4096 independent bonded contacts, each
//! with its own state, increment and block-stress context, and criterion reports time per
//! contact via `Throughput::Elements`. Cases: bonded elastic without the Poisson correction
//! (assign-stiffness), with it (compute-stiffness, full tensor and normal-only), bonded sliding
//! on a weakening cohesion, and a broken contact on the unbonded frictional law.

use contact_api::{ContactGeometry, ContactModel, GapInterval, Method, StepInput};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use models::{PoissonInput, SpringNetwork, SpringNetworkState};
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;

const BATCH: usize = 4096;

/// A labelled batch: model, per-contact states, per-contact contexts.
type Case<'a> = (
    &'static str,
    (SpringNetwork, Vec<SpringNetworkState>),
    &'a [PoissonInput],
);

fn setup(
    method: Method,
    props: &[(&str, f64)],
    prestep: Option<Vector3<f64>>,
) -> (SpringNetwork, Vec<SpringNetworkState>) {
    let g = ContactGeometry::faces(0.25, 0.5);
    let mut model = SpringNetwork::default();
    for (n, v) in props {
        model
            .set_property(n, &contact_api::PropertyValue::Scalar(*v))
            .unwrap();
    }
    let mut state = SpringNetworkState::default();
    model.apply_method(&mut state, &g, &method).unwrap();
    model
        .apply_method(
            &mut state,
            &g,
            &Method::Bond {
                gap: GapInterval::default(),
            },
        )
        .unwrap();
    if let Some(du) = prestep {
        let input = StepInput::new(g.with_gap(du.x), du, Vector3::zeros(), 1e-4);
        model.step(&mut state, &input, &PoissonInput::default());
    }
    (model, vec![state; BATCH])
}

fn bench(c: &mut Criterion) {
    let geometry = ContactGeometry::faces(0.25, 0.5).with_gap(-1e-5);
    let inputs: Vec<StepInput> = (0..BATCH)
        .map(|i| {
            let p = i as f64 * 0.37;
            StepInput::new(
                geometry,
                Vector3::new(p.cos() * 1e-10, p.sin() * 1e-8, p.cos() * 1e-8),
                Vector3::new(p.sin(), p.cos(), -p.sin()) * 1e-9,
                1e-4,
            )
        })
        .collect();
    let contexts: Vec<PoissonInput> = (0..BATCH)
        .map(|i| {
            let p = i as f64 * 0.11;
            PoissonInput::local(Matrix3::from_fn(|r, c| {
                -1e6 * (1.0 + 0.1 * ((r + 3 * c) as f64 + p).sin())
            }))
        })
        .collect();
    let zero = vec![PoissonInput::default(); BATCH];
    let strong = [("sn_ten", 1e100), ("sn_coh", 1e100)];
    let assign = Method::AssignStiffness {
        kn: 1e11,
        kratio: 1.0,
    };
    let compute = Method::ComputeStiffness {
        emod: 80e9,
        poisson: 0.25,
    };
    let sliding = [
        ("sn_ten", 1e100),
        ("sn_fa", 15.0),
        ("sn_cohdc", 1e3),
        ("fric", 0.17),
    ];
    let cases: Vec<Case> = vec![
        ("bonded_no_poisson", setup(assign, &strong, None), &zero),
        (
            "bonded_poisson_full",
            setup(compute, &strong, None),
            &contexts,
        ),
        (
            "bonded_poisson_normal_only",
            {
                let (mut m, s) = setup(compute, &strong, None);
                m.non_diag = false;
                (m, s)
            },
            &contexts,
        ),
        (
            "bonded_sliding",
            setup(assign, &sliding, Some(Vector3::new(-1e-5, 1e-4, 0.0))),
            &zero,
        ),
        (
            "broken_frictional",
            setup(
                assign,
                &[("fric", 0.3)],
                Some(Vector3::new(-1e-5, 1.0, 0.0)),
            ),
            &zero,
        ),
    ];
    let mut group = c.benchmark_group("springnetwork_update");
    group.throughput(Throughput::Elements(BATCH as u64));
    for (label, (model, mut states), ctx) in cases {
        group.bench_function(label, |b| {
            b.iter(|| {
                for ((state, input), ctx) in states.iter_mut().zip(&inputs).zip(ctx) {
                    black_box(model.step(state, black_box(input), ctx));
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
