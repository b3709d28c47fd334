//! Splits the per-contact cost: the law alone vs the whole cycle (diagnostic).
use contact_api::{ContactEnds, ContactGeometry, ContactModel, StepInput};
use models::{Linear, LinearState};
use nalgebra::Vector3;
use std::time::Instant;

fn main() {
    let n = 8000;
    let m = Linear {
        kn: 1e5,
        ks: 4e4,
        fric: 0.5,
        ..Default::default()
    };
    let mut states = vec![LinearState::default(); n];
    let geo = |k: usize| ContactGeometry {
        gap: -1e-6 * (1.0 + (k % 7) as f64 * 0.1),
        ends: ContactEnds::BallBall {
            r1: 1e-3,
            r2: 1.2e-3,
        },
    };
    let reps = 2000;
    let t = Instant::now();
    let mut acc = 0.0;
    for r in 0..reps {
        for (k, s) in states.iter_mut().enumerate() {
            let du = Vector3::new(-1e-9, 1e-9 * ((k + r) % 3) as f64, -1e-9);
            let inp = StepInput {
                geometry: geo(k),
                du,
                dtheta: Vector3::zeros(),
                inertial_mass: 1e-5,
                dt: 1e-6,
                elastic_only: false,
                energies: true,
            };
            let out = m.step(s, &inp, &());
            acc += out.force.x;
        }
    }
    let e = t.elapsed().as_secs_f64();
    println!(
        "Linear::step alone: {:.1} ns per call ({acc:.3e})",
        e / (reps * n) as f64 * 1e9
    );
    let mut f = contact_api::ContactFrame::from_normal(Vector3::new(1.0, 0.2, 0.1));
    let t = Instant::now();
    for r in 0..(reps * n) {
        let nn = Vector3::new(1.0, 0.2 + 1e-9 * (r % 5) as f64, 0.1).normalize();
        specimens::contact::frame::transport(&mut f, &nn, 1e-7);
    }
    let e = t.elapsed().as_secs_f64();
    println!(
        "transport (+normalize): {:.1} ns per call ({:?})",
        e / (reps * n) as f64 * 1e9,
        f.t1.x
    );
}
