//! Closed-form checks of the bonded soft-bond law under normal loading: elastic response, the
//! three pull variants of issue 3 (ζ/γ = 0/1, 10/0, 20/0), softening energy, unload/reload.
//!
//! Tolerances. The law is exact per step; what limits agreement is (a) round-off accumulated
//! by incremental updates (≈ 1e-13 relative over 10⁴ steps, checked at 1e-10) and (b) the step
//! size for quantities decided at step ends (breakage opening: exact to one step `du`;
//! energies: to `O(du/u_break)`, stated per check).

mod softbond_support;

use approx::assert_relative_eq;
use contact_api::{ContactModel, Events};
use models::BondState;
use nalgebra::Vector3;
use softbond_support::*;

#[test]
fn elastic_bonded_response_all_six_components() {
    let mut r = Rig::bonded(0.0, 1.0);
    let du = Vector3::new(2e-7, 1e-7, -5e-8);
    let dth = Vector3::new(1e-5, -2e-5, 3e-5);
    let out = r.step(du, dth);
    assert!(out.active);
    assert_eq!(r.s.bond, BondState::Bonded);
    assert_relative_eq!(out.force.x, kn() * area() * du.x, max_relative = 1e-14);
    assert_relative_eq!(out.force.y, ks() * area() * du.y, max_relative = 1e-14);
    assert_relative_eq!(out.force.z, ks() * area() * du.z, max_relative = 1e-14);
    assert_relative_eq!(out.moment.x, ks() * polar() * dth.x, max_relative = 1e-14);
    assert_relative_eq!(out.moment.y, kn() * inertia() * dth.y, max_relative = 1e-14);
    assert_relative_eq!(out.moment.z, kn() * inertia() * dth.z, max_relative = 1e-14);
    // Reported stresses and strength.
    let sigma = out.force.x / area() + out.moment.y.hypot(out.moment.z) * R / inertia();
    let tau = out.force.y.hypot(out.force.z) / area() + out.moment.x.abs() * R / polar();
    assert_relative_eq!(r.prop("sb_sigma"), sigma, max_relative = 1e-14);
    assert_relative_eq!(r.prop("sb_tau"), tau, max_relative = 1e-14);
    assert_relative_eq!(r.prop("sb_shear"), COH, max_relative = 1e-14);
    assert_eq!(r.prop("sb_state"), 3.0);
    // Energy: stored exactly what was done.
    assert_relative_eq!(r.energies().strain, r.work, max_relative = 1e-12);
    // A bonded contact is active at any gap and carries tension.
    assert!(r.m.is_active(&r.s, &r.geometry().with_gap(1e-3)));
}

/// Result of one pull to breakage.
struct Pull {
    peak_force: f64,
    opening_at_peak: f64,
    opening_at_break: f64,
    last_softening: Vec<(f64, f64)>,
    /// (work, strain + dissipated, normal force) before the breakage step.
    before_break: (f64, f64, f64),
    rig: Rig,
}

fn pull(soft: f64, cut: f64, du: f64) -> Pull {
    let mut r = Rig::bonded(soft, cut);
    let (mut peak_force, mut opening_at_peak) = (f64::MIN, 0.0);
    let mut pts = Vec::new();
    for _ in 0..10_000_000 {
        let e = r.energies();
        let before_break = (r.work, e.strain + e.total_dissipated(), r.s.force.x);
        let out = r.open(du);
        if out.events.bond_broke() {
            assert!(out.events.contains(Events::BOND_BROKE_TENSION));
            return Pull {
                peak_force,
                opening_at_peak,
                opening_at_break: r.gap,
                last_softening: pts,
                before_break,
                rig: r,
            };
        }
        if out.force.x > peak_force {
            peak_force = out.force.x;
            opening_at_peak = r.gap;
        }
        if r.s.bond == BondState::Softening {
            pts.push((r.gap, out.force.x));
        }
    }
    panic!("no breakage");
}

#[test]
fn pull_variants_peak_breakage_and_envelope() {
    let u_peak = TEN / kn(); // 1e-6 m
    let f_peak = TEN * area();
    let du = u_peak / 1000.0;
    for (soft, cut) in [(0.0, 1.0), (10.0, 0.0), (20.0, 0.0), (10.0, 0.3)] {
        let p = pull(soft, cut, du);
        let u_break = u_peak * (1.0 + soft * (1.0 - cut));
        // Peak force σc·A at opening σc/kn: the 1000th step lands on the peak (round-off).
        assert!(
            rel(p.peak_force, f_peak) < 1e-10,
            "peak {} vs {}",
            p.peak_force,
            f_peak
        );
        assert!(rel(p.opening_at_peak, u_peak) < 1e-10);
        // Breakage is decided at step ends: exact to one step.
        assert!(
            p.opening_at_break >= u_break * (1.0 - 1e-10)
                && p.opening_at_break <= u_break + du * (1.0 + 1e-6),
            "zeta {soft} gamma {cut}: break at {} vs {}",
            p.opening_at_break,
            u_break
        );
        // Every softening point lies on the envelope σ_env(u − u_peak).
        for &(u, f) in &p.last_softening {
            let env = (TEN - kn() / soft * (u - u_peak)) * area();
            assert!(
                (f - env).abs() < 1e-9 * f_peak,
                "off the envelope at {u}: {f} vs {env}"
            );
        }
        // After breakage: tensile force gone, sb_state 1, contact open.
        assert_eq!(p.rig.s.force, Vector3::zeros());
        assert_eq!(p.rig.prop("sb_state"), 1.0);
        assert!(!p.rig.s.active);
        // Energies: softening = (1 − γ²)(1 + ζ)·Aσc²/2kn (zero if brittle), breakage the rest;
        // the sum is the work done. Step-size limited: O(du/u_break).
        let e0 = area() * TEN * TEN / (2.0 * kn());
        let e = p.rig.energies();
        let soft_expected = if soft == 0.0 || cut >= 1.0 {
            0.0
        } else {
            (1.0 - cut * cut) * (1.0 + soft) * e0
        };
        let brk_expected = if soft_expected == 0.0 {
            e0
        } else {
            cut * cut * e0
        };
        let tol = 3.0 * du / u_peak * e0;
        assert!(
            (e.softening - soft_expected).abs() < tol,
            "softening {} vs {}",
            e.softening,
            soft_expected
        );
        assert!(
            (e.breakage - brk_expected).abs() < tol,
            "breakage {} vs {}",
            e.breakage,
            brk_expected
        );
        // Balance: trapezoidal up to the breakage step; on it the force path is elastic to the
        // trial force F0 + kn·A·du, then drops, so the contact books ½(2·F0 + kn·A·du)·du.
        let (w0, e_before, f0) = p.before_break;
        assert_relative_eq!(e_before, w0, max_relative = 1e-9);
        let booked = e.strain + e.total_dissipated() - e_before;
        let trial_work = 0.5 * (2.0 * f0 + kn() * area() * du) * du;
        // (difference of two totals: round-off relative to the total, not to the step)
        assert!(
            (booked - trial_work).abs() < 1e-12 * e_before,
            "break step booked {booked} vs {trial_work}"
        );
    }
}

#[test]
fn unload_reload_follows_the_bond_stiffness_and_meets_the_envelope_where_it_left() {
    let (soft, cut) = (10.0, 0.0);
    let u_peak = TEN / kn();
    let du = u_peak / 100.0;
    let mut r = Rig::bonded(soft, cut);
    // Into softening, to u1 = 4 u_peak.
    for _ in 0..400 {
        r.open(du);
    }
    assert_eq!(r.s.bond, BondState::Softening);
    let f1 = r.s.force.x;
    let env1 = (TEN - kn() / soft * (r.gap - u_peak)) * area();
    assert!(rel(f1, env1) < 1e-10);
    let e_max = r.s.soft_elongation_max;
    let soft_energy = r.energies().softening;
    // Close by 6 u_peak: elastic with slope kn·A into compression.
    for _ in 0..600 {
        let f0 = r.s.force.x;
        let out = r.open(-du);
        assert!(rel(out.force.x - f0, -kn() * area() * du) < 1e-9);
    }
    assert!(r.s.force.x < 0.0, "closed into compression");
    assert_eq!(r.s.bond, BondState::Softening);
    assert_eq!(
        r.s.soft_elongation_max, e_max,
        "unloading does not move the envelope point"
    );
    assert_eq!(
        r.energies().softening,
        soft_energy,
        "no dissipation while unloading"
    );
    // Reopen: elastic until u1, where it meets the envelope at f1, then along the envelope.
    for _ in 0..600 {
        r.open(du);
    }
    assert!(rel(r.gap, 4.0 * u_peak) < 1e-9);
    assert!((r.s.force.x - f1).abs() < 1e-9 * TEN * area());
    for _ in 0..100 {
        r.open(du);
        let env = (TEN - kn() / soft * (r.gap - u_peak)) * area();
        assert!((r.s.force.x - env).abs() < 1e-9 * TEN * area());
    }
    // Softening never raised the strength: the envelope point only moved on.
    assert!(r.s.soft_elongation_max > e_max);
}

#[test]
fn brittle_when_gamma_is_one_even_with_zeta() {
    let p = pull(10.0, 1.0, TEN / kn() / 100.0);
    let u_peak = TEN / kn();
    assert!(p.opening_at_break <= u_peak * 1.0101);
    assert!(p.last_softening.is_empty());
}

#[test]
fn softening_entry_event_and_state_code() {
    let mut r = Rig::bonded(10.0, 0.0);
    let u_peak = TEN / kn();
    let out = r.open(u_peak * 1.5);
    assert!(out.events.contains(Events::SOFTENING_STARTED));
    assert_eq!(r.prop("sb_state"), 4.0);
    // Overshoot e = 0.5 u_peak past the peak, capped onto the envelope.
    assert_relative_eq!(r.s.soft_elongation, 0.5 * u_peak, max_relative = 1e-12);
    let env = TEN - kn() / 10.0 * 0.5 * u_peak;
    assert_relative_eq!(r.prop("sb_sigma"), env, max_relative = 1e-12);
    assert_relative_eq!(r.prop("sb_elong"), 0.5 * u_peak, max_relative = 1e-12);
}
