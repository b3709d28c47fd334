//! docs/protocols.md §2.2, step for step: six bonded contacts under σn = −1e6 Pa (applied, then held
//! by fixing the normal motion), slid 2000 steps, held 200, slid 2000 at 1e-4 m/s with
//! dt = 1.5e-4 s (kn = ks = 1e11 Pa/m, A = 0.25 m², φ = 15°, fric = tan 10°).
//!
//! Closed form: `S_peak = c + |σn|·tan 15°`, `S_res = c_res + |σn|·tan 10°`,
//! `S(s) = S_res + m(s)·(S_peak − S_res)`. From a reference point (u₀, τ₀, s₀) — the start, or
//! the end of the hold — the trial is `τ₀ + ks·(u − u₀)`; while it is below `S(s₀)` the response
//! is elastic, beyond it `τ` solves `τ = S(s₀ + (trial − τ)/ks)` (plastic slip = the part of the
//! motion not stored in the spring), computed here by bisection on an independent evaluation of
//! the table. Healing resets s₀ to 0 at the hold. Contact 1 breaks at the peak and carries
//! nothing afterwards.
//!
//! Tolerance: 1e-6 Pa (about 1e-11·S_peak): the bisection runs to 1e-9 Pa and the law's return
//! map is exact on each linear segment.

mod sn_util;

use contact_api::{BondStatus, ContactModel, Events, PropertyValue};
use sn_util::*;

const SN: f64 = -1e6;

struct Case {
    label: &'static str,
    drive: Drive,
    c: f64,
    cres: f64,
    rows: Vec<[f64; 2]>,
    dc: f64,
    heal: bool,
}

fn cases() -> Vec<Case> {
    let rows = vec![[0.64, 2e-6], [0.36, 4e-6], [0.16, 6e-6], [0.04, 8e-6]];
    let mut out = Vec::new();
    for i in 1..=6 {
        let mut p: Vec<(&str, PropertyValue)> = vec![
            ("sn_ten", s(1e100)),
            ("sn_fa", s(15.0)),
            ("fric", s(10f64.to_radians().tan())),
        ];
        if i >= 2 {
            p.push(("sn_cohdc", s(1e-5)));
        }
        if i >= 3 {
            p.push(("sn_heal", s(1.0)));
        }
        if i >= 4 {
            p.push(("sn_cohtab", table()));
        }
        let c = if i >= 5 { 1e5 } else { 0.0 };
        let cres = if i >= 6 { 5e4 } else { 0.0 };
        p.push(("sn_coh", s(c)));
        p.push(("sn_cohres", s(cres)));
        let mut drive = Drive::bonded(with(&p));
        // Apply the normal stress in one step, then hold the normal motion.
        drive.open(SN / KN);
        assert!((drive.last.force.x / AREA - SN).abs() < 1e-6);
        out.push(Case {
            label: [
                "1 brittle",
                "2 cohdc",
                "3 heal",
                "4 table",
                "5 +c",
                "6 +c_res",
            ][i - 1],
            drive,
            c,
            cres,
            rows: if i >= 4 { rows.clone() } else { vec![] },
            dc: if i >= 2 { 1e-5 } else { 0.0 },
            heal: i >= 3,
        });
    }
    out
}

fn peak(c: f64) -> f64 {
    c + SN.abs() * 15f64.to_radians().tan()
}

fn residual(cres: f64) -> f64 {
    cres + SN.abs() * 10f64.to_radians().tan()
}

/// Expected shear stress from the reference (u0, tau0, s0) at displacement u.
fn expected(k: &Case, u0: f64, tau0: f64, s0: f64, u: f64) -> (f64, f64) {
    let (sp, sr) = (peak(k.c), residual(k.cres));
    let strength = |s: f64| sr + curve(&k.rows, k.dc, s) * (sp - sr);
    let trial = tau0 + KN * (u - u0);
    if trial <= strength(s0) {
        return (trial, s0);
    }
    let (mut lo, mut hi) = (sr.min(sp) - 1.0, trial);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid - strength(s0 + (trial - mid) / KN) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let tau = 0.5 * (lo + hi);
    (tau, s0 + (trial - tau) / KN)
}

#[test]
fn shear_deck_follows_the_closed_form_at_every_step() {
    let du = V * DT;
    for mut k in cases() {
        let mut u = 0.0;
        let (mut u0, mut tau0, mut s0) = (0.0, 0.0, 0.0);
        let mut worst = 0.0f64;
        let mut broke = false;
        let mut max1 = 0.0f64;
        let mut max2 = 0.0f64;
        let mut last_tau = 0.0;
        let mut last_s = 0.0;
        for phase in 0..3 {
            let (n, v) = [(2000, du), (200, 0.0), (2000, du)][phase];
            if phase == 1 {
                // Hold: the reference moves to the end of the first slide.
                (u0, tau0, s0) = (u, last_tau, last_s);
            }
            for i in 0..n {
                let r = k.drive.shear(v);
                u += v;
                let tau = r.force.y.hypot(r.force.z) / AREA;
                if r.events.contains(Events::BOND_BROKE_SHEAR) {
                    broke = true;
                }
                if phase == 1 && k.heal && i == 0 {
                    s0 = 0.0;
                }
                let want = if k.dc == 0.0 {
                    if broke {
                        0.0
                    } else {
                        expected(&k, 0.0, 0.0, 0.0, u).0
                    }
                } else {
                    let (t, sl) = expected(&k, u0, tau0, s0, u);
                    last_s = sl;
                    t
                };
                last_tau = want;
                worst = worst.max((tau - want).abs());
                assert!(
                    (tau - want).abs() <= 1e-6,
                    "{} phase {phase} step {i}: τ = {tau}, closed form {want}",
                    k.label
                );
                assert!((k.drive.scalar("sn_tau") - tau).abs() < 1e-9);
                if phase == 0 {
                    max1 = max1.max(tau);
                } else if phase == 2 {
                    max2 = max2.max(tau);
                }
                // Normal stress held (no dilation); zero after a break.
                let sn = r.force.x / AREA;
                assert!((sn - if broke { 0.0 } else { SN }).abs() < 1e-6, "{sn}");
            }
            if phase == 0 && k.dc > 0.0 {
                // End of the first slide: on the residual (slip 3e-5 − τ/ks > cohdc).
                assert!(
                    (last_tau - residual(k.cres)).abs() < 1e-6,
                    "{}: {last_tau} vs residual {}",
                    k.label,
                    residual(k.cres)
                );
            }
        }
        let sp = peak(k.c);
        // The peak: the first slide reaches S_peak to within one step's elastic increment.
        assert!(
            max1 <= sp * (1.0 + 1e-12) && max1 > sp - KN * du,
            "{}: {max1} vs {sp}",
            k.label
        );
        if k.dc == 0.0 {
            assert!(broke, "{}: no weakening must break at the peak", k.label);
            assert_eq!(
                k.drive.model.bond_status(&k.drive.state),
                BondStatus::BrokenShear
            );
            assert_eq!(max2, 0.0);
        } else if k.heal {
            // Healing: the second slide restarts at the peak.
            assert!(
                max2 > sp - KN * du && max2 <= sp * (1.0 + 1e-12),
                "{}: {max2}",
                k.label
            );
        } else {
            // No healing: the second slide stays on the residual.
            assert!(
                (max2 - residual(k.cres)).abs() < 1e-6,
                "{}: {max2}",
                k.label
            );
        }
        println!(
            "{}: peak {max1:.6e} (closed form {sp:.6e}), second slide max {max2:.6e}, residual {:.6e}, max |τ − closed form| = {worst:e} Pa",
            k.label,
            residual(k.cres)
        );
    }
}

#[test]
fn weakening_follows_the_cohesion_curve_over_cohdc() {
    // Contact 2: with linear weakening τ = (S_peak − b·u)/(1 − b/ks), b = (S_peak − S_res)/dc,
    // until the plastic slip reaches dc.
    let mut k = cases().remove(1);
    let (sp, sr) = (peak(0.0), residual(0.0));
    let b = (sp - sr) / 1e-5;
    let du = V * DT;
    let mut u = 0.0;
    for _ in 0..600 {
        let r = k.drive.shear(du);
        u += du;
        let tau = r.force.y / AREA;
        let plastic = u - tau / KN;
        if u > sp / KN && plastic < 1e-5 {
            let want = (sp - b * u) / (1.0 - b / KN);
            assert!((tau - want).abs() < 1e-6, "u = {u}: {tau} vs {want}");
            assert!((k.drive.scalar("sn_wslip") - plastic).abs() < 1e-15);
            assert_eq!(k.drive.scalar("sn_state"), 5.0);
        }
    }
}

#[test]
fn hold_heals_and_state_codes_follow() {
    let mut k = cases().remove(2);
    let du = V * DT;
    for _ in 0..2000 {
        k.drive.shear(du);
    }
    assert_eq!(
        k.drive.model.bond_status(&k.drive.state),
        BondStatus::Sliding
    );
    let tau = k.drive.last.force.y;
    k.drive.shear(0.0);
    assert_eq!(k.drive.scalar("sn_wslip"), 0.0);
    assert_eq!(
        k.drive.model.bond_status(&k.drive.state),
        BondStatus::Bonded
    );
    assert_eq!(k.drive.last.force.y, tau, "the hold keeps the stress");
    assert!((k.drive.scalar("sn_shear") - peak(0.0)).abs() < 1e-6);
}

#[test]
fn zero_shear_after_breakage_of_contact_1() {
    let mut k = cases().remove(0);
    let du = V * DT;
    let mut broke_at = None;
    for i in 0..4200 {
        let v = if (2000..2200).contains(&i) { 0.0 } else { du };
        let r = k.drive.shear(v);
        if r.events.contains(Events::BOND_BROKE_SHEAR) {
            broke_at = Some(i);
        }
        if broke_at.is_some() {
            assert_eq!(r.force, nalgebra::Vector3::zeros(), "step {i}");
            assert!(r.active, "the broken surface stays in contact (gap < 0)");
        }
    }
    // Peak 267949 Pa at 1500 Pa/step: broken on step 178 (0-based), the first past the peak.
    assert_eq!(broke_at, Some((peak(0.0) / (KN * du)).floor() as usize));
    assert_eq!(k.drive.state.pois_force, nalgebra::Vector3::zeros());
    assert_eq!(k.drive.scalar("sn_state"), 4.0);
}
