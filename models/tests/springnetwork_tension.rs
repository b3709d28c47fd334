//! docs/protocols.md §2.1, step for step: three bonded contacts opened 1000 steps, closed 200,
//! reopened 2500 at 1e-4 m/s with dt = 1.5e-4 s (kn = 1e11 Pa/m, κ = 1, A = 0.25 m²,
//! σt = 1e6 Pa, cohesion 1e100).
//!
//! Closed form for every step, with δ the opening and δ_p = σt/kn = 1e-5 m the peak opening:
//! * intact (δ_max ≤ δ_p): `σ = kn·δ`;
//! * past the peak: `σ = m(e_max)·σt − kn·(δ_max − δ)` with `e_max = δ_max − δ_p`: on the
//!   envelope while loading, on the bond-stiffness line while closing and reopening, meeting
//!   the envelope where it left it;
//! * contact 1 (no softening): 0 once δ > δ_p; contacts 2 and 3: 0 once `m(e_max) = 0`
//!   (`e_max ≥ sn_tendc`).
//!
//! Tolerance: 1e-6 Pa absolute (1e-12·σt): the opening is a running sum of 3700 increments, so
//! round-off in δ is ~1e-20 m, ~1e-9 Pa in stress.

mod sn_util;

use contact_api::{BondStatus, ContactModel, Events};
use sn_util::*;

const TEN: f64 = 1e6;

fn contacts() -> Vec<(&'static str, Drive, Vec<[f64; 2]>, f64)> {
    let base = || vec![("sn_ten", s(TEN)), ("sn_coh", s(1e100))];
    let rows = vec![[0.64, 2e-6], [0.36, 4e-6], [0.16, 6e-6], [0.04, 8e-6]];
    let mut c2 = base();
    c2.push(("sn_tendc", s(1e-5)));
    let mut c3 = base();
    c3.push(("sn_tentab", table()));
    c3.push(("sn_tendc", s(1e-5)));
    vec![
        ("brittle", Drive::bonded(with(&base())), vec![], 0.0),
        ("linear", Drive::bonded(with(&c2)), vec![], 1e-5),
        ("table", Drive::bonded(with(&c3)), rows, 1e-5),
    ]
}

/// The motion of §2.1: opening increments per step.
fn schedule() -> Vec<f64> {
    let d = V * DT;
    let mut v = vec![d; 1000];
    v.extend(vec![-d; 200]);
    v.extend(vec![d; 2500]);
    v
}

fn expected(rows: &[[f64; 2]], tendc: f64, delta: f64, delta_max: f64) -> f64 {
    let dp = TEN / KN;
    if delta_max <= dp {
        return KN * delta;
    }
    if rows.is_empty() && tendc == 0.0 {
        return 0.0;
    }
    let m = curve(rows, tendc, delta_max - dp);
    if m <= 0.0 {
        return 0.0;
    }
    m * TEN - KN * (delta_max - delta)
}

#[test]
fn tension_deck_follows_the_closed_form_envelope_at_every_step() {
    for (label, mut d, rows, tendc) in contacts() {
        let (mut delta, mut delta_max) = (0.0f64, 0.0f64);
        let mut worst = 0.0f64;
        let mut broke_at = None;
        for (i, du) in schedule().into_iter().enumerate() {
            let r = d.open(du);
            delta += du;
            delta_max = delta_max.max(delta);
            let sigma = r.force.x / AREA;
            let want = expected(&rows, tendc, delta, delta_max);
            worst = worst.max((sigma - want).abs());
            assert!(
                (sigma - want).abs() <= 1e-6,
                "{label} step {i}: σ = {sigma}, closed form {want}"
            );
            assert!((d.scalar("sn_sigma") - sigma).abs() <= 1e-9);
            if r.events.contains(Events::BOND_BROKE_TENSION) {
                broke_at = Some(delta);
            }
        }
        let at = broke_at.unwrap_or_else(|| panic!("{label}: never broke"));
        let expected_break = TEN / KN + tendc;
        assert!(
            at >= expected_break && at < expected_break + V * DT,
            "{label}: broke at δ = {at}, expected the first step past {expected_break}"
        );
        assert_eq!(d.model.bond_status(&d.state), BondStatus::BrokenTension);
        assert_eq!(d.scalar("sn_state"), 3.0);
        // Broken and open: no force, no Poisson, inactive.
        assert_eq!(d.last.force, nalgebra::Vector3::zeros());
        assert!(!d.last.active);
        println!("{label}: max |σ − closed form| = {worst:e} Pa, broke at δ = {at:e} m");
    }
}

#[test]
fn closing_and_reopening_lines_meet_the_envelope_where_they_left_it() {
    for (label, mut d, rows, tendc) in contacts().into_iter().skip(1) {
        let du = V * DT;
        for _ in 0..1000 {
            d.open(du);
        }
        let left = d.last.force.x / AREA;
        // The point where the envelope was left: e_max = 1.5e-5 − 1e-5 = 5e-6.
        let on_env = curve(&rows, tendc, 1000.0 * du - TEN / KN) * TEN;
        assert!(
            (left - on_env).abs() < 1e-6,
            "{label}: left at {left}, envelope {on_env}"
        );
        for i in 1..=200 {
            let r = d.open(-du);
            // Closing along the bond stiffness (slope kn), through compression if need be.
            let want = on_env - KN * du * i as f64;
            assert!(
                (r.force.x / AREA - want).abs() < 1e-6,
                "{label} closing {i}"
            );
        }
        for _ in 0..200 {
            d.open(du);
        }
        let back = d.last.force.x / AREA;
        assert!(
            (back - on_env).abs() < 1e-6,
            "{label}: reloaded to {back}, left the envelope at {on_env}"
        );
        // The next step softens along the envelope again (below the reloading line).
        let r = d.open(du);
        let next = curve(&rows, tendc, 1001.0 * du - TEN / KN) * TEN;
        assert!((r.force.x / AREA - next).abs() < 1e-6);
        assert!(r.force.x / AREA < back + KN * du);
        assert_eq!(d.scalar("sn_state"), 2.0);
        assert!((d.scalar("sn_elong") - (1001.0 * du - TEN / KN)).abs() < 1e-18);
    }
}

#[test]
fn the_table_passes_through_its_rows() {
    // Contact 3 on first loading: at e = 2, 4, 6, 8 µm past the peak σ = 0.64, 0.36, 0.16,
    // 0.04 × σt; between rows it is linear; at 10 µm it breaks.
    let (_, mut d, _, _) = contacts().remove(2);
    let du = V * DT;
    let mut delta = 0.0;
    let mut seen = Vec::new();
    for _ in 0..1400 {
        let r = d.open(du);
        delta += du;
        let e = delta - TEN / KN;
        for (row_e, row_m) in [(2e-6, 0.64), (4e-6, 0.36), (6e-6, 0.16), (8e-6, 0.04)] {
            if (e - row_e).abs() < 1e-12 {
                assert!((r.force.x / AREA - row_m * TEN).abs() < 1e-6);
                seen.push(row_e);
            }
        }
    }
    // The knots sit on step boundaries (δ = 800, 933.3…, …): at least the first one is hit exactly.
    assert!(seen.contains(&2e-6), "{seen:?}");
}

#[test]
fn fracture_energy_is_the_area_under_the_curve() {
    // Linear softening: work to full separation = A·σt·(δ_p + tendc)/2 = 2.5 J, all dissipated
    // (softening + the last step's release), and work = strain + dissipated at every step.
    let (_, mut d, _, _) = contacts().remove(1);
    let du = V * DT;
    for _ in 0..1400 {
        d.open(du);
        let scale = d.work.abs().max(1e-3);
        assert!(
            (d.work - d.energy()).abs() <= 1e-9 * scale,
            "{} vs {}",
            d.work,
            d.energy()
        );
    }
    let e = d.model.energies(&d.state);
    let gf = AREA * TEN * (TEN / KN + 1e-5) / 2.0;
    assert!(e.strain == 0.0);
    assert!(
        (e.total_dissipated() - gf).abs() < 1e-4 * gf,
        "{e:?} vs {gf}"
    );
    assert!(e.softening > 0.99 * AREA * TEN * 1e-5 / 2.0);
}
