//! Closed-form checks of the soft-bond strength criteria: Mohr–Coulomb shear strength at three
//! normal stresses, bending failure from `σ = Fn/A + M·R/I`, the bending direction b̂ of the
//! softening elongation (derived from the sign convention, checked by quadrature over the
//! disk), and the cap of the bond stress when σ includes bending.
//!
//! Tolerances: failure is decided at step ends, so a failure load is bracketed by the last
//! intact step and the trial of the breaking step (width one stiffness·increment, here 1e-4
//! relative); everything else is compared at round-off (1e-12 relative unless stated).

mod softbond_support;

use approx::assert_relative_eq;
use contact_api::{ContactModel, Events, PropertyValue};
use models::BondState;
use nalgebra::Vector3;
use softbond_support::*;

fn with_fa(r: &mut Rig, fa: f64) {
    r.m.set_property("sb_fa", &PropertyValue::Scalar(fa))
        .unwrap();
}

#[test]
fn mohr_coulomb_shear_strength_at_three_normal_stresses() {
    for fa in [0.0_f64, 30.0] {
        let tan = f64::to_radians(fa).tan();
        for sigma_n in [-10e6, 0.0, 5e6] {
            let mut r = Rig::bonded(0.0, 1.0);
            with_fa(&mut r, fa);
            r.open(sigma_n / kn());
            assert!(rel(r.s.force.x / area(), sigma_n) < 1e-12 || sigma_n == 0.0);
            let tau_c = COH - sigma_n * tan;
            assert_relative_eq!(r.prop("sb_shear"), tau_c, max_relative = 1e-12);
            let dus = tau_c / ks() / 10_000.0;
            let mut last_tau = 0.0;
            let mut broke = false;
            for _ in 0..20_000 {
                let out = r.step(Vector3::new(0.0, dus, 0.0), Vector3::zeros());
                if out.events.contains(Events::BOND_BROKE_SHEAR) {
                    broke = true;
                    break;
                }
                last_tau = r.prop("sb_tau");
            }
            assert!(broke, "σn {sigma_n}: no shear failure");
            assert_eq!(r.prop("sb_state"), 2.0);
            // Bracket: last intact τ < τc ≤ last τ + ks·du.
            assert!(last_tau < tau_c && tau_c <= last_tau + ks() * dus * (1.0 + 1e-9));
            // Sliding after failure: |Fs| = μ|Fn| (0 unless compressed), slip flag set.
            let fn_ = r.s.force.x;
            if sigma_n < 0.0 {
                assert!(rel(fn_, sigma_n * area()) < 1e-12, "compression kept");
            } else {
                assert_eq!(fn_, 0.0, "tension dropped at breakage");
            }
            for _ in 0..10 {
                r.step(Vector3::new(0.0, dus, 0.0), Vector3::zeros());
                assert_relative_eq!(
                    r.s.force.y,
                    FRIC * (-r.s.force.x).max(0.0),
                    max_relative = 1e-12,
                    epsilon = 1e-300
                );
            }
            if sigma_n < 0.0 {
                assert_eq!(r.prop("sb_slip"), 1.0);
                assert!(r.energies().slip > 0.0);
            }
        }
    }
}

#[test]
fn shear_strength_argument_is_capped_at_the_tensile_strength() {
    let mut r = Rig::new(model(0.0, 1.0));
    with_fa(&mut r, 30.0);
    // An unbonded state can be given any force; use one with Fn/A = 2σc.
    r.s.force = Vector3::new(2.0 * TEN * area(), 0.0, 0.0);
    let tan = 30f64.to_radians().tan();
    assert_relative_eq!(r.prop("sb_shear"), COH - TEN * tan, max_relative = 1e-12);
}

#[test]
fn twisting_enters_the_shear_stress() {
    let mut r = Rig::bonded(0.0, 1.0);
    // Pure twist to failure: τ = Mt·R/J = c at Mt = c·J/R.
    let mt_fail = COH * polar() / R;
    let dth = mt_fail / (ks() * polar()) / 5000.0;
    let mut last = 0.0;
    for _ in 0..10_000 {
        let out = r.step(Vector3::zeros(), Vector3::new(dth, 0.0, 0.0));
        if out.events.bond_broke() {
            assert!(out.events.contains(Events::BOND_BROKE_SHEAR));
            assert!(last < mt_fail && mt_fail <= last + ks() * polar() * dth * (1.0 + 1e-9));
            // Unbonded at Fn = 0: no twisting resistance.
            assert_eq!(r.s.moment.x, 0.0);
            return;
        }
        last = r.s.moment.x;
    }
    panic!("no twist failure");
}

#[test]
fn bending_failure_moment_from_the_peripheral_stress() {
    for sigma_n in [-10e6, 0.0, 5e6] {
        let mut r = Rig::bonded(0.0, 1.0);
        r.open(sigma_n / kn());
        let m_fail = (TEN - sigma_n) * inertia() / R;
        let dth = m_fail / (kn() * inertia()) / 5000.0;
        let mut last = 0.0;
        let mut broke = false;
        for _ in 0..10_000 {
            // Bend about a diagonal axis: only |Mb| matters.
            let out = r.step(Vector3::zeros(), Vector3::new(0.0, dth * 0.6, -dth * 0.8));
            if out.events.bond_broke() {
                assert!(out.events.contains(Events::BOND_BROKE_TENSION));
                broke = true;
                break;
            }
            last = r.s.moment.y.hypot(r.s.moment.z);
        }
        assert!(broke);
        let dm = kn() * inertia() * dth;
        assert!(
            last < m_fail && m_fail <= last + dm * (1.0 + 1e-9),
            "σn {sigma_n}: last {last}, M_fail {m_fail}"
        );
        // After the break: bending limited to λb·|Fn|·R/4.
        let mb = r.s.moment.y.hypot(r.s.moment.z);
        let limit = (-r.s.force.x).max(0.0) * R / 4.0;
        assert!(mb <= limit * (1.0 + 1e-12));
        if sigma_n < 0.0 {
            assert_relative_eq!(mb, limit, max_relative = 1e-12);
            assert_eq!(r.prop("sb_slipb"), 1.0);
        }
    }
}

/// The sign convention fixed by contact-api: end 2 turning by θ relative to end 1 opens the
/// periphery point r by (θ × r)·n. Integrating σ(r) = kn·opening(r) over the disk must give the
/// moment on end 1 the model returns (+kn·I·θ), the most stressed point must be R·(n × b̂) with
/// b̂ = Mb/|Mb|, and an increment Δθ must open that point by R·Δθ·b̂.
#[test]
fn bending_direction_derivation_by_quadrature() {
    let n = Vector3::x();
    let theta = Vector3::new(0.0, 3e-4, -1.2e-4); // (twist, about t1, about t2); in-plane
    let dtheta = Vector3::new(0.0, -0.7e-5, 2.1e-5);
    let opening = |th: &Vector3<f64>, r: &Vector3<f64>| th.cross(r).dot(&n);
    // Moment on end 1 from the stress field (tension pulls end 1 along +n at each point).
    let (nr, na) = (400, 720);
    let mut moment = Vector3::zeros();
    for i in 0..nr {
        let rho = (i as f64 + 0.5) / nr as f64 * R;
        for j in 0..na {
            let a = (j as f64 + 0.5) / na as f64 * std::f64::consts::TAU;
            let r = Vector3::new(0.0, rho * a.cos(), rho * a.sin());
            let da = rho * (R / nr as f64) * (std::f64::consts::TAU / na as f64);
            let sigma = kn() * opening(&theta, &r);
            moment += r.cross(&(n * sigma)) * da;
        }
    }
    let mut rig = Rig::bonded(0.0, 1.0);
    let out = rig.step(Vector3::zeros(), theta);
    assert_relative_eq!(
        moment,
        out.moment,
        max_relative = 1e-5,
        epsilon = 1e-9 * out.moment.norm()
    );
    // The most opened periphery point.
    let mb = Vector3::new(0.0, out.moment.y, out.moment.z);
    let b_hat = mb / mb.norm();
    let r_star = n.cross(&b_hat) * R;
    let mut best = (f64::MIN, Vector3::zeros());
    for j in 0..36_000 {
        let a = j as f64 / 36_000.0 * std::f64::consts::TAU;
        let r = Vector3::new(0.0, R * a.cos(), R * a.sin());
        let o = opening(&theta, &r);
        if o > best.0 {
            best = (o, r);
        }
    }
    assert!(
        (best.1 - r_star).norm() < 2e-4 * R,
        "critical point {:?} vs {:?}",
        best.1,
        r_star
    );
    // Its stress is |Mb|·R/I and an increment opens it by R·Δθ·b̂.
    assert_relative_eq!(
        kn() * opening(&theta, &r_star),
        mb.norm() * R / inertia(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        opening(&dtheta, &r_star),
        R * dtheta.dot(&b_hat),
        max_relative = 1e-12
    );
}

/// In softening, a bending increment along the moment opens the critical point (e grows by
/// R·Δθ), against it closes it, and across it does nothing to first order.
#[test]
fn softening_elongation_includes_bending_along_b_hat() {
    let m_peak = TEN * inertia() / R;
    let th_peak = m_peak / (kn() * inertia());
    let mut r = Rig::bonded(10.0, 0.0);
    // Enter softening by bending about t2 (moment along t2), overshoot 10 %.
    r.step(Vector3::zeros(), Vector3::new(0.0, 0.0, 1.1 * th_peak));
    assert_eq!(r.s.bond, BondState::Softening);
    let e0 = r.s.soft_elongation;
    assert_relative_eq!(e0, 0.1 * th_peak * R, max_relative = 1e-12);
    let d = 1e-3 * th_peak;
    r.step(Vector3::zeros(), Vector3::new(0.0, 0.0, d));
    assert_relative_eq!(r.s.soft_elongation - e0, R * d, max_relative = 1e-9);
    let e1 = r.s.soft_elongation;
    r.step(Vector3::zeros(), Vector3::new(0.0, 0.0, -2.0 * d));
    assert_relative_eq!(r.s.soft_elongation - e1, -2.0 * R * d, max_relative = 1e-9);
    let e2 = r.s.soft_elongation;
    r.step(Vector3::zeros(), Vector3::new(0.0, d, 0.0));
    // Second order: R·d·(kn·I·d/|Mb|) with |Mb| ≈ kn·I·θ_peak, i.e. ≈ 1e-3·R·d here.
    assert!(
        (r.s.soft_elongation - e2).abs() < 2e-3 * R * d,
        "across b̂: second order only"
    );
    // Opening adds Δun.
    let e3 = r.s.soft_elongation;
    r.step(Vector3::new(1e-9, 0.0, 0.0), Vector3::zeros());
    assert_relative_eq!(r.s.soft_elongation - e3, 1e-9, max_relative = 1e-9);
    // With the opposite bending sign the same holds (b̂ flips with the moment).
    let mut r = Rig::bonded(10.0, 0.0);
    r.step(Vector3::zeros(), Vector3::new(0.0, -1.1 * th_peak, 0.0));
    let e0 = r.s.soft_elongation;
    r.step(Vector3::zeros(), Vector3::new(0.0, -d, 0.0));
    assert_relative_eq!(r.s.soft_elongation - e0, R * d, max_relative = 1e-9);
}

/// Mixed opening and bending along the moment: the reported σ follows σ_env(e_max) exactly,
/// i.e. the kinematic elongation and the stress agree.
#[test]
fn mixed_softening_stress_equals_the_envelope() {
    let mut r = Rig::bonded(10.0, 0.0);
    let u = TEN / kn();
    for _ in 0..8000 {
        r.step(
            Vector3::new(0.3 * u / 500.0, 0.0, 0.0),
            Vector3::new(0.0, 0.7 * u / R / 500.0 * 0.6, 0.7 * u / R / 500.0 * 0.8),
        );
        if r.s.bond == BondState::Softening {
            let env = TEN - kn() / 10.0 * r.s.soft_elongation_max;
            assert!((r.prop("sb_sigma") - env).abs() < 1e-9 * TEN);
        }
        if !r.s.bond.is_bonded() {
            break;
        }
    }
    assert_eq!(r.s.bond, BondState::BrokenTension);
}

#[test]
fn cap_scales_tension_and_bending_together_or_bending_only_under_compression() {
    let m_peak = TEN * inertia() / R;
    let th_peak = m_peak / (kn() * inertia());
    let u_peak = TEN / kn();
    // Tension + bending: Fn and Mb scaled by the same factor.
    let mut r = Rig::bonded(10.0, 0.0);
    let (du, dth) = (
        Vector3::new(0.8 * u_peak, 0.0, 0.0),
        Vector3::new(0.0, 0.4 * th_peak, 0.0),
    );
    r.step(du, dth);
    let (f_trial, m_trial) = (kn() * area() * du.x, kn() * inertia() * dth.y);
    assert_eq!(r.s.bond, BondState::Softening);
    let cap = TEN - kn() / 10.0 * r.s.soft_elongation_max;
    assert_relative_eq!(r.prop("sb_sigma"), cap, max_relative = 1e-12);
    assert_relative_eq!(
        r.s.force.x / r.s.moment.y,
        f_trial / m_trial,
        max_relative = 1e-12
    );
    assert_relative_eq!(r.s.soft_elongation, 0.2 * u_peak, max_relative = 1e-9);
    // Compression + bending: the compression is kept, bending alone is reduced.
    let mut r = Rig::bonded(10.0, 0.0);
    let (du, dth) = (
        Vector3::new(-0.5 * u_peak, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 1.7 * th_peak),
    );
    r.step(du, dth);
    assert_eq!(r.s.bond, BondState::Softening);
    assert_relative_eq!(r.s.force.x, kn() * area() * du.x, max_relative = 1e-14);
    let cap = TEN - kn() / 10.0 * r.s.soft_elongation_max;
    assert_relative_eq!(r.prop("sb_sigma"), cap, max_relative = 1e-12);
    assert!(r.s.moment.z > 0.0 && r.s.moment.z < kn() * inertia() * dth.z);
}

/// Random loading in and out of softening: σ never exceeds σ_env(e_max), and e_max (hence the
/// strength) never decreases, until the bond breaks.
#[test]
fn bond_stress_never_exceeds_the_envelope_and_strength_never_grows() {
    let u = TEN / kn();
    let th = u / R;
    let mut seed = 0x9e3779b97f4a7c15_u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for case in 0..200 {
        let mut r = Rig::bonded(5.0 + 20.0 * (case as f64 / 200.0), 0.1);
        r.m.set_property("sb_coh", &PropertyValue::Scalar(1e12))
            .unwrap();
        let mut strength = TEN;
        for _ in 0..400 {
            let du = Vector3::new((rnd() + 0.3) * 0.1 * u, rnd() * 0.05 * u, rnd() * 0.05 * u);
            let dth = Vector3::new(
                rnd() * 0.05 * th,
                (rnd() + 0.2) * 0.1 * th,
                rnd() * 0.1 * th,
            );
            r.step(du, dth);
            if !r.s.bond.is_bonded() {
                break;
            }
            let sigma = r.prop("sb_sigma");
            let env = if r.s.bond == BondState::Softening {
                TEN - kn() / r.m.soft * r.s.soft_elongation_max
            } else {
                TEN
            };
            assert!(
                sigma <= env * (1.0 + 1e-12),
                "σ {sigma} above envelope {env}"
            );
            assert!(env <= strength, "strength grew: {env} > {strength}");
            strength = env;
            assert!(
                r.s.force
                    .iter()
                    .chain(r.s.moment.iter())
                    .all(|x| x.is_finite())
            );
        }
    }
}
