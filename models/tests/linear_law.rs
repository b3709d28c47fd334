//! Closed-form checks of every branch of the linear law.
//!
//! Tolerances: the law is a handful of multiplications per step, so results are compared at
//! 1e-12 relative (a few ulps over the short histories used here).

use approx::assert_relative_eq;
use contact_api::{
    ContactError, ContactGeometry, ContactModel, Events, Method, PropertyValue, StepInput,
};
use models::{Linear, LinearState, NormalUpdate, common::DashpotMode};
use nalgebra::Vector3;

const DT: f64 = 1e-6;

fn step(
    m: &Linear,
    s: &mut LinearState,
    gap: f64,
    du: Vector3<f64>,
) -> contact_api::ContactResponse {
    let g = ContactGeometry::balls(1e-3, 2e-3).with_gap(gap);
    m.step(s, &StepInput::new(g, du, Vector3::zeros(), DT), &())
}

fn model(mode: NormalUpdate) -> Linear {
    Linear {
        kn: 1e6,
        ks: 4e5,
        fric: 0.5,
        mode,
        ..Default::default()
    }
}

#[test]
fn absolute_mode_force_is_stiffness_times_overlap() {
    let m = model(NormalUpdate::Absolute);
    let mut s = LinearState::default();
    let out = step(&m, &mut s, -3e-6, Vector3::new(-3e-6, 0.0, 0.0));
    assert_relative_eq!(out.force.x, -3.0, max_relative = 1e-12);
    assert!(out.active);
    assert!(out.events.contains(Events::ACTIVATED));
    // Holding: the absolute mode recomputes from the gap, independent of du.
    let out = step(&m, &mut s, -3e-6, Vector3::zeros());
    assert_relative_eq!(out.force.x, -3.0, max_relative = 1e-12);
}

#[test]
fn incremental_mode_accumulates_and_never_pulls() {
    let m = model(NormalUpdate::Incremental);
    let mut s = LinearState::default();
    let mut gap = 0.0;
    for _ in 0..10 {
        gap -= 1e-7;
        step(&m, &mut s, gap, Vector3::new(-1e-7, 0.0, 0.0));
    }
    assert_relative_eq!(s.force.x, -1.0, max_relative = 1e-12);
    // Open by more than the overlap while still geometrically touching (rgap shift): no tension.
    let out = step(&m, &mut s, gap, Vector3::new(2e-6, 0.0, 0.0));
    assert_eq!(out.force.x, 0.0);
}

#[test]
fn activation_correction_counts_only_the_in_contact_part_of_the_step() {
    // From gap +1 µm to overlap 2 µm in one step: only 2/3 of the increment is in contact.
    let m = model(NormalUpdate::Incremental);
    let mut s = LinearState::default();
    let out = step(&m, &mut s, -2e-6, Vector3::new(-3e-6, 3e-6, 0.0));
    assert_relative_eq!(out.force.x, -2.0, max_relative = 1e-12); // kn·(2/3)·3e-6
    assert_relative_eq!(out.force.y, 0.8, max_relative = 1e-12); // ks·(2/3)·3e-6
}

#[test]
fn coulomb_slip_caps_the_shear_force_and_dissipates_the_rest() {
    let m = model(NormalUpdate::Absolute);
    let mut s = LinearState::default();
    step(&m, &mut s, -2e-6, Vector3::new(-2e-6, 0.0, 0.0)); // Fn = -2 N, limit 1 N
    let mut events = Events::NONE;
    let n = 100;
    let dus = 1e-7; // 0.04 N per step: elastic up to 25 steps, then slip
    for _ in 0..n {
        let out = step(&m, &mut s, -2e-6, Vector3::new(0.0, dus * 0.6, dus * 0.8));
        events.insert(out.events);
        assert!(out.force.yz().norm() <= 1.0 * (1.0 + 1e-15));
    }
    assert!(s.slipping && events.contains(Events::SLIP_STARTED));
    assert_relative_eq!(s.force.y, 0.6, max_relative = 1e-12);
    assert_relative_eq!(s.force.z, 0.8, max_relative = 1e-12);
    // The spring is elastic for F/ks = 2.5 µm, then slides at 1 N for the rest of the travel.
    let work = 1.0 * (n as f64 * dus - 1.0 / 4e5);
    let e = m.energies(&s);
    assert_relative_eq!(e.slip, work, max_relative = 1e-9);
    assert_relative_eq!(e.strain, 2.0 * 2.0 / 2e6 + 1.0 / 8e5, max_relative = 1e-12);
}

#[test]
fn separation_drops_all_force_and_books_shear_energy_as_breakage() {
    let m = model(NormalUpdate::Absolute);
    let mut s = LinearState::default();
    step(&m, &mut s, -2e-6, Vector3::new(-2e-6, 1e-6, 0.0));
    let fs = s.force.y;
    let out = step(&m, &mut s, 1e-6, Vector3::new(3e-6, 0.0, 0.0));
    assert_eq!(out.force, Vector3::zeros());
    assert!(!out.active);
    assert_relative_eq!(
        m.energies(&s).breakage,
        fs * fs / (2.0 * 4e5),
        max_relative = 1e-12
    );
}

#[test]
fn dashpot_modes() {
    let mut m = model(NormalUpdate::Absolute);
    m.dashpot.nratio = 0.2;
    m.dashpot.sratio = 0.1;
    let mass = 2e-3;
    let g = ContactGeometry::balls(1e-3, 1e-3).with_gap(-1e-6);
    let mut input = StepInput::new(g, Vector3::new(1e-6, 1e-5, 0.0), Vector3::zeros(), DT);
    input.inertial_mass = mass;
    let cn = 2.0 * 0.2 * (mass * 1e6f64).sqrt();
    let cs = 2.0 * 0.1 * (mass * 4e5f64).sqrt();
    let mut s = LinearState {
        active: true,
        ..Default::default()
    };
    let out = m.step(&mut s, &input, &());
    // Opening at 1 m/s: the dashpot pulls (tension) with cn·v, total may be tensile in mode 0.
    assert_relative_eq!(s.dashpot_force.x, cn * 1.0, max_relative = 1e-12);
    assert_relative_eq!(out.force.x, -1.0 + cn, max_relative = 1e-12);
    assert!(s.slipping); // 4 N trial > 0.5 N limit
    assert_relative_eq!(s.dashpot_force.y, cs * 10.0, max_relative = 1e-12);
    for (mode, tension_cut, slip_cut) in [
        (DashpotMode::NoTension, true, false),
        (DashpotMode::SlipCut, false, true),
        (DashpotMode::NoTensionSlipCut, true, true),
    ] {
        m.dashpot.mode = mode;
        let mut s = LinearState {
            active: true,
            ..Default::default()
        };
        let out = m.step(&mut s, &input, &());
        if tension_cut && cn > 1.0 {
            assert_eq!(out.force.x, 0.0, "{mode:?}");
        }
        assert_eq!(s.dashpot_force.y == 0.0, slip_cut, "{mode:?}");
    }
    let k = m.effective_stiffness(&s_default(), &g);
    let d = (1.0f64 + 0.04).sqrt() - 0.2;
    assert_relative_eq!(k.normal, 1e6 / (d * d), max_relative = 1e-12);
}

fn s_default() -> LinearState {
    LinearState::default()
}

#[test]
fn deformability_for_ball_ball_and_ball_facet() {
    let mut m = Linear::default();
    let mut s = LinearState::default();
    let g = ContactGeometry::balls(1e-3, 2e-3);
    m.apply_method(
        &mut s,
        &g,
        &Method::Deformability {
            emod: 1e8,
            kratio: 2.5,
        },
    )
    .unwrap();
    let kn = 1e8 * std::f64::consts::PI * 1e-6 / 3e-3;
    assert_relative_eq!(m.kn, kn, max_relative = 1e-14);
    assert_relative_eq!(m.ks, kn / 2.5, max_relative = 1e-14);
    assert_relative_eq!(
        m.property(&s, &g, "emod").unwrap().as_scalar().unwrap(),
        1e8,
        max_relative = 1e-12
    );
    let gf = ContactGeometry::ball_facet(1e-3);
    m.apply_method(
        &mut s,
        &gf,
        &Method::Deformability {
            emod: 1e8,
            kratio: 0.0,
        },
    )
    .unwrap();
    assert_relative_eq!(
        m.kn,
        1e8 * std::f64::consts::PI * 1e-6 / 1e-3,
        max_relative = 1e-14
    );
    assert_eq!(m.ks, 0.0);
    assert!(
        m.apply_method(
            &mut s,
            &g,
            &Method::Deformability {
                emod: -1.0,
                kratio: 1.0
            }
        )
        .is_err()
    );
    assert!(matches!(
        m.apply_method(
            &mut s,
            &g,
            &Method::Bond {
                gap: Default::default()
            }
        ),
        Err(ContactError::UnsupportedMethod { .. })
    ));
}

#[test]
fn property_table_errors_are_clear() {
    let mut m = Linear::default();
    assert!(
        m.set_property("kn", &PropertyValue::Scalar(-1.0))
            .unwrap_err()
            .to_string()
            .contains("kn")
    );
    assert!(
        m.set_property("fric", &PropertyValue::Scalar(f64::NAN))
            .is_err()
    );
    assert!(
        m.set_property("dp_mode", &PropertyValue::Scalar(4.0))
            .is_err()
    );
    assert!(matches!(
        m.set_property("emod", &PropertyValue::Scalar(1.0)),
        Err(ContactError::ReadOnly { .. })
    ));
    let e = m
        .set_property("kn_typo", &PropertyValue::Scalar(1.0))
        .unwrap_err();
    assert!(matches!(e, ContactError::UnknownProperty { .. }));
    assert!(e.to_string().contains("kn_typo") && e.to_string().contains("fric"));
    m.set_property("lin_mode", &PropertyValue::Scalar(1.0))
        .unwrap();
    assert_eq!(m.mode, NormalUpdate::Incremental);
    m.kn = f64::NAN;
    assert!(m.validate().is_err());
}

/// The state keeps three dissipation totals in memory, but its saved form is the layout of
/// earlier versions (the whole energy record): old checkpoints load and new ones are the same
/// bytes.
#[test]
fn state_saves_in_the_earlier_layout() {
    #[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
    struct Earlier {
        force: Vector3<f64>,
        dashpot_force: Vector3<f64>,
        slipping: bool,
        active: bool,
        dissipated: contact_api::Energies,
    }
    let s = LinearState {
        force: Vector3::new(-1.5, 0.25, -0.125),
        dashpot_force: Vector3::new(0.5, 0.0, 2.0),
        slipping: true,
        active: true,
        dissipated: models::LinearDissipation {
            slip: 1e-3,
            dashpot: 2e-4,
            breakage: 3e-5,
        },
    };
    let earlier = Earlier {
        force: s.force,
        dashpot_force: s.dashpot_force,
        slipping: true,
        active: true,
        dissipated: contact_api::Energies {
            slip: 1e-3,
            dashpot: 2e-4,
            breakage: 3e-5,
            ..Default::default()
        },
    };
    let bytes = postcard::to_stdvec(&s).unwrap();
    assert_eq!(bytes, postcard::to_stdvec(&earlier).unwrap());
    let back: LinearState = postcard::from_bytes(&bytes).unwrap();
    assert_eq!(back, s);
    // The energies the model reports are the same fields.
    let e = Linear::default().energies(&back);
    assert_eq!((e.slip, e.dashpot, e.breakage), (1e-3, 2e-4, 3e-5));
    assert_eq!(e.bending + e.twisting + e.softening, 0.0);
    assert!(std::mem::size_of::<LinearState>() <= 80);
}
