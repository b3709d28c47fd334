//! The unbonded soft-bond law (never bonded, broken, unbonded by a method), the broken ≡
//! never-bonded property, dashpots, effective stiffness and the energy balance.
//!
//! Tolerances: single products are compared at 1e-14 relative, short incremental histories at
//! 1e-12; broken ≡ never-bonded is compared bit for bit.

mod softbond_support;

use approx::assert_relative_eq;
use contact_api::{
    ContactGeometry, ContactModel, Events, GapInterval, Method, PropertyValue, StepInput,
    dashpot_corrected,
};
use models::linear::NormalUpdate;
use models::{BondState, SoftBond, SoftBondState};
use nalgebra::Vector3;
use softbond_support::*;

#[test]
fn unbonded_is_compression_only_absolute_and_incremental() {
    let mut r = Rig::new(model(0.0, 1.0));
    // Open: inactive, nothing.
    let out = r.open(1e-7);
    assert!(!out.active && out.force == Vector3::zeros());
    // Close to an overlap of 1e-7 (absolute mode: from the gap).
    let out = r.open(-2e-7);
    assert!(out.active && out.events.contains(Events::ACTIVATED));
    assert_relative_eq!(out.force.x, -kn() * area() * 1e-7, max_relative = 1e-12);
    let out = r.open(0.0);
    assert_relative_eq!(out.force.x, -kn() * area() * 1e-7, max_relative = 1e-12);
    // Incremental mode: accumulates, and never pulls.
    let mut r = Rig::new(model(0.0, 1.0));
    r.m.mode = NormalUpdate::Incremental;
    r.open(-1e-7);
    r.open(-1e-7);
    assert_relative_eq!(r.s.force.x, -kn() * area() * 2e-7, max_relative = 1e-12);
    let out = r.open(3e-7);
    assert!(!out.active && out.force.x == 0.0);
    assert_eq!(r.prop("sb_state"), 0.0);
}

#[test]
fn activation_correction_scales_the_first_increment() {
    let mut r = Rig::new(model(0.0, 1.0));
    r.m.mode = NormalUpdate::Incremental;
    r.gap = 1e-7;
    // Closes by 4e-7, of which 3e-7 in contact: c = 3/4.
    let out = r.step(Vector3::new(-4e-7, 1e-8, 0.0), Vector3::new(0.0, 1e-6, 0.0));
    assert_relative_eq!(out.force.x, -kn() * area() * 3e-7, max_relative = 1e-12);
    assert_relative_eq!(out.force.y, ks() * area() * 0.75e-8, max_relative = 1e-12);
    assert_relative_eq!(
        out.moment.y,
        kn() * inertia() * 0.75e-6,
        max_relative = 1e-12
    );
}

#[test]
fn unbonded_friction_limits_shear_bending_twisting() {
    for (bmul, tmul) in [(1.0, 1.0), (0.5, 2.0)] {
        let mut r = Rig::new(model(0.0, 1.0));
        r.m.bmul = bmul;
        r.m.tmul = tmul;
        let overlap = 5e-7;
        r.open(-overlap);
        let fn_abs = kn() * area() * overlap;
        // Large shear, bending and twist increments: each part on its limit.
        let out = r.step(
            Vector3::new(0.0, 1e-5, -1e-5),
            Vector3::new(1e-1, 1e-1, 1e-1),
        );
        let fs = out.force.y.hypot(out.force.z);
        assert_relative_eq!(fs, FRIC * fn_abs, max_relative = 1e-12);
        assert_relative_eq!(
            out.moment.y.hypot(out.moment.z),
            bmul * fn_abs * R / 4.0,
            max_relative = 1e-12
        );
        assert_relative_eq!(
            out.moment.x,
            tmul * 2.0 / 3.0 * FRIC * fn_abs * R,
            max_relative = 1e-12
        );
        assert!(out.events.contains(Events::SLIP_STARTED));
        for p in ["sb_slip", "sb_slipb", "sb_slipt"] {
            assert_eq!(r.prop(p), 1.0, "{p}");
        }
        // Directions kept.
        assert_relative_eq!(out.force.y, -out.force.z, max_relative = 1e-12);
        // Small reverse increment: back inside the limits, elastic.
        let out = r.step(Vector3::new(0.0, -1e-9, 1e-9), Vector3::zeros());
        assert!(out.events.contains(Events::SLIP_STOPPED));
        assert_eq!(r.prop("sb_slip"), 0.0);
        let e = r.energies();
        assert!(e.slip > 0.0 && e.bending > 0.0 && e.twisting > 0.0);
    }
}

#[test]
fn separation_releases_the_stored_energy_as_breakage() {
    let mut r = Rig::new(model(0.0, 1.0));
    r.open(-5e-7);
    r.step(Vector3::new(0.0, 1e-8, 0.0), Vector3::new(0.0, 1e-5, 0.0));
    let stored = r.energies().strain;
    assert!(stored > 0.0);
    let out = r.open(1e-6);
    assert!(!out.active && out.force == Vector3::zeros() && out.moment == Vector3::zeros());
    assert_relative_eq!(r.energies().breakage, stored, max_relative = 1e-12);
    assert_eq!(r.energies().strain, 0.0);
}

/// A bond broken in shear under compression, then driven on by an arbitrary history, gives
/// bit-identical outputs to a never-bonded contact started from the same stored force, moment,
/// flags and activity.
#[test]
fn broken_contact_is_bit_identical_to_a_never_bonded_one() {
    for (fa, sigma_n, break_by_tension) in
        [(30.0, -10e6, false), (0.0, 0.0, false), (0.0, -5e6, true)]
    {
        let mut r = Rig::bonded(10.0, 0.0);
        r.m.set_property("sb_fa", &PropertyValue::Scalar(fa))
            .unwrap();
        r.open(sigma_n / kn());
        let mut broke = false;
        for _ in 0..100_000 {
            let out = if break_by_tension {
                r.step(Vector3::zeros(), Vector3::new(0.0, 2e-5, 1e-5))
            } else {
                r.step(Vector3::new(0.0, 3e-9, 1e-9), Vector3::new(1e-6, 1e-6, 0.0))
            };
            if out.events.bond_broke() {
                broke = true;
                break;
            }
        }
        assert!(broke);
        let mut fresh = Rig::new(r.m.clone());
        assert_eq!(
            fresh.m.mode,
            NormalUpdate::Incremental,
            "bonding left sb_mode = 1"
        );
        fresh.gap = r.gap;
        fresh.s = SoftBondState {
            force: r.s.force,
            moment: r.s.moment,
            slip: r.s.slip,
            active: r.s.active,
            ..Default::default()
        };
        assert!(!r.s.bond.is_bonded() && fresh.s.bond == BondState::Unbonded);
        let mut seed = 12345_u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..2000 {
            let du = Vector3::new(rnd() * 1e-7 - 1e-9, rnd() * 1e-7, rnd() * 1e-7);
            let dth = Vector3::new(rnd() * 1e-4, rnd() * 1e-4, rnd() * 1e-4);
            let a = r.step(du, dth);
            let b = fresh.step(du, dth);
            assert_eq!(a, b, "step {k}");
            assert_eq!(r.s.force, fresh.s.force);
            assert_eq!(r.s.moment, fresh.s.moment);
            assert_eq!(r.s.slip, fresh.s.slip);
            assert_eq!(r.s.active, fresh.s.active);
            assert_eq!(r.energies().strain, fresh.energies().strain);
            assert_eq!(
                r.m.effective_stiffness(&r.s, &r.geometry()),
                fresh.m.effective_stiffness(&fresh.s, &fresh.geometry())
            );
        }
    }
}

#[test]
fn breakage_under_compression_keeps_force_and_applies_limits_same_step() {
    let mut r = Rig::bonded(0.0, 1.0);
    r.open(-10e6 / kn());
    // One big shear step past the strength: breaks and caps at μ|Fn| in the same step.
    let out = r.step(Vector3::new(0.0, 2.0 * COH / ks(), 0.0), Vector3::zeros());
    assert!(out.events.contains(Events::BOND_BROKE_SHEAR));
    assert!(out.events.contains(Events::SLIP_STARTED));
    assert_relative_eq!(out.force.x, -10e6 * area(), max_relative = 1e-12);
    assert_relative_eq!(out.force.y, FRIC * 10e6 * area(), max_relative = 1e-12);
    // The released shear energy is booked as breakage.
    let k = ks() * area();
    let ft = 2.0 * COH * area();
    let expected = (ft * ft - out.force.y * out.force.y) / (2.0 * k);
    assert_relative_eq!(r.energies().breakage, expected, max_relative = 1e-12);
}

#[test]
fn methods_bond_unbond_area_deformability() {
    let g = ContactGeometry::balls(R, 2.0 * R);
    let mut m = SoftBond {
        ten: TEN,
        coh: COH,
        ..Default::default()
    };
    let mut s = SoftBondState::default();
    m.apply_method(
        &mut s,
        &g,
        &Method::Deformability {
            emod: EMOD,
            kratio: KRATIO,
        },
    )
    .unwrap();
    assert_relative_eq!(m.kn, EMOD / (3.0 * R), max_relative = 1e-15);
    assert_relative_eq!(m.ks, m.kn / KRATIO, max_relative = 1e-15);
    let emod = m.property(&s, &g, "emod").unwrap().as_scalar().unwrap();
    assert_relative_eq!(emod, EMOD, max_relative = 1e-15);
    // Ball–facet: L = R_ball, section λ·R.
    let gf = ContactGeometry::ball_facet(R);
    let mut mf = SoftBond {
        rmul: 0.5,
        ..Default::default()
    };
    mf.apply_method(
        &mut s,
        &gf,
        &Method::Deformability {
            emod: EMOD,
            kratio: 0.0,
        },
    )
    .unwrap();
    assert_relative_eq!(mf.kn, EMOD / R, max_relative = 1e-15);
    assert_eq!(mf.ks, 0.0);
    assert_relative_eq!(
        mf.area(&gf).unwrap(),
        std::f64::consts::PI * (0.5 * R).powi(2),
        max_relative = 1e-15
    );
    // Section from min radius and λ.
    let sr = m
        .property(&s, &g, "sb_radius")
        .unwrap()
        .as_scalar()
        .unwrap();
    assert_eq!(sr, R);
    // Bond outside the interval: nothing; inside: bonded, sb_mode 1, stress-free.
    s.force = Vector3::new(-1.0, 0.5, 0.0);
    let g_open = g.with_gap(1e-6);
    m.apply_method(
        &mut s,
        &g_open,
        &Method::Bond {
            gap: GapInterval::up_to(0.0),
        },
    )
    .unwrap();
    assert_eq!(s.bond, BondState::Unbonded);
    m.apply_method(
        &mut s,
        &g_open,
        &Method::Bond {
            gap: GapInterval {
                low: 0.0,
                high: 2e-6,
            },
        },
    )
    .unwrap();
    assert_eq!(s.bond, BondState::Bonded);
    assert_eq!(s.force, Vector3::zeros());
    assert_eq!(m.mode, NormalUpdate::Incremental);
    assert!(m.is_active(&s, &g.with_gap(1.0)));
    // Bonding again changes nothing.
    let out = m.step(
        &mut s,
        &StepInput::new(
            g_open.with_gap(1.1e-6),
            Vector3::new(1e-7, 0.0, 0.0),
            Vector3::zeros(),
            DT,
        ),
        &(),
    );
    let before = s.clone();
    m.apply_method(
        &mut s,
        &g_open,
        &Method::Bond {
            gap: GapInterval {
                low: 0.0,
                high: 2e-6,
            },
        },
    )
    .unwrap();
    assert_eq!(s, before);
    assert!(out.force.x > 0.0);
    // Unbond: tension released at once, state 0, open contact inactive.
    m.apply_method(
        &mut s,
        &g_open.with_gap(1.1e-6),
        &Method::Unbond {
            gap: GapInterval {
                low: 0.0,
                high: 2e-6,
            },
        },
    )
    .unwrap();
    assert_eq!(s.bond, BondState::Unbonded);
    assert_eq!(s.force, Vector3::zeros());
    assert!(!m.is_active(&s, &g_open));
    // FreezeArea.
    m.apply_method(&mut s, &g, &Method::FreezeArea).unwrap();
    assert_relative_eq!(
        m.user_area,
        std::f64::consts::PI * R * R,
        max_relative = 1e-15
    );
    assert!(matches!(
        m.apply_method(
            &mut s,
            &g,
            &Method::ComputeStiffness {
                emod: 1.0,
                poisson: 0.2
            }
        ),
        Err(contact_api::ContactError::UnsupportedMethod { .. })
    ));
}

#[test]
fn effective_stiffness_in_both_states_with_dashpot_correction() {
    let mut r = Rig::new(model(0.0, 1.0));
    r.m.dashpot.nratio = 0.3;
    r.m.dashpot.sratio = 0.1;
    for bonded in [false, true] {
        if bonded {
            r.bond();
        }
        let k = r.m.effective_stiffness(&r.s, &r.geometry());
        assert_relative_eq!(
            k.normal,
            dashpot_corrected(kn() * area(), 0.3),
            max_relative = 1e-14
        );
        assert_relative_eq!(
            k.shear,
            dashpot_corrected(ks() * area(), 0.1),
            max_relative = 1e-14
        );
        assert_relative_eq!(k.twist, ks() * polar(), max_relative = 1e-14);
        assert_relative_eq!(k.bend, kn() * inertia(), max_relative = 1e-14);
        assert_relative_eq!(
            r.m.area(&r.geometry()).unwrap(),
            area(),
            max_relative = 1e-15
        );
    }
}

#[test]
fn dashpots_use_section_stiffness_and_keep_bond_tension() {
    let mass = 1e-5;
    let mut r = Rig::bonded(0.0, 1.0);
    r.m.dashpot.nratio = 0.2;
    r.m.dashpot.mode = models::common::DashpotMode::NoTension;
    let du = Vector3::new(1e-8, 2e-8, 0.0);
    let input = StepInput {
        inertial_mass: mass,
        ..StepInput::new(r.geometry().with_gap(1e-8), du, Vector3::zeros(), DT)
    };
    let out = r.m.step(&mut r.s, &input, &());
    let cn = 2.0 * 0.2 * (mass * kn() * area()).sqrt();
    assert_relative_eq!(
        out.force.x - r.s.force.x,
        cn * du.x / DT,
        max_relative = 1e-12
    );
    assert!(
        out.force.x > r.s.force.x,
        "no-tension mode ignored while bonded"
    );
    assert_relative_eq!(
        r.energies().dashpot,
        cn * du.x / DT * du.x,
        max_relative = 1e-12
    );
    // Unbonded, no-tension: the dashpot cannot pull.
    let r = Rig::new(model(0.0, 1.0));
    let mut m = r.m.clone();
    m.dashpot.nratio = 5.0;
    m.dashpot.mode = models::common::DashpotMode::NoTension;
    let mut s = SoftBondState::default();
    let g = r.geometry().with_gap(-1e-7);
    m.step(
        &mut s,
        &StepInput {
            inertial_mass: mass,
            ..StepInput::new(g, Vector3::new(-1e-7, 0.0, 0.0), Vector3::zeros(), DT)
        },
        &(),
    );
    let out = m.step(
        &mut s,
        &StepInput {
            inertial_mass: mass,
            ..StepInput::new(
                g.with_gap(-0.5e-7),
                Vector3::new(0.5e-7, 0.0, 0.0),
                Vector3::zeros(),
                DT,
            )
        },
        &(),
    );
    assert!(out.force.x <= 0.0);
}

/// Trapezoidal work of spring forces and moments equals strain + dissipated, over a bonded
/// history into softening (no breakage step) and an unbonded one that stays closed.
#[test]
fn energy_balance_bonded_softening_and_unbonded() {
    let u = TEN / kn();
    let mut r = Rig::bonded(10.0, 0.0);
    r.m.coh = 1e12;
    for k in 0..3000 {
        let ph = k as f64 * 0.01;
        let du = Vector3::new(u * 0.01 * (ph.sin() + 0.4), u * 0.01 * ph.cos(), 0.0);
        let dth = Vector3::new(
            1e-3 * u / R * ph.cos(),
            u / R * 0.005 * (ph * 1.3).sin(),
            u / R * 0.004,
        );
        let out = r.step(du, dth);
        if out.events.bond_broke() {
            break;
        }
        let e = r.energies();
        assert!(
            (e.strain + e.total_dissipated() - r.work).abs() < 1e-9 * r.work.abs().max(e.strain),
            "step {k}: work {} vs {}",
            r.work,
            e.strain + e.total_dissipated()
        );
    }
    assert!(r.energies().softening > 0.0);
    let mut r = Rig::new(model(0.0, 1.0));
    r.m.mode = NormalUpdate::Incremental;
    r.open(-1e-6);
    r.work = 0.0;
    let e0 = r.energies().strain;
    for k in 0..2000 {
        let ph = k as f64 * 0.02;
        r.step(
            Vector3::new(-1e-10 * ph.sin().abs(), 1e-7 * ph.cos(), 1e-7 * ph.sin()),
            Vector3::new(1e-4, 1e-4 * ph.sin(), 1e-4 * ph.cos()),
        );
        let e = r.energies();
        assert!(
            (e.strain - e0 + e.total_dissipated() - r.work).abs()
                < 1e-9 * (e.total_dissipated() + e.strain)
        );
    }
    let e = r.energies();
    assert!(e.slip > 0.0 && e.bending > 0.0 && e.twisting > 0.0);
}

#[test]
fn elastic_only_suspends_failure_and_limits() {
    let m = model(0.0, 1.0);
    let mut s = SoftBondState::default();
    let mut m2 = m.clone();
    let g = ContactGeometry::balls(R, R);
    m2.apply_method(
        &mut s,
        &g,
        &Method::Bond {
            gap: GapInterval::up_to(0.0),
        },
    )
    .unwrap();
    let mut input = StepInput::new(
        g.with_gap(1e-5),
        Vector3::new(1e-5, 0.0, 0.0),
        Vector3::zeros(),
        DT,
    );
    input.elastic_only = true;
    let out = m2.step(&mut s, &input, &());
    assert_eq!(s.bond, BondState::Bonded);
    assert_relative_eq!(out.force.x, kn() * area() * 1e-5, max_relative = 1e-14);
}
