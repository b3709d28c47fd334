//! Properties, tables, methods, the unbonded law and robustness of the spring network.

mod sn_util;

use contact_api::{
    BondStatus, ContactError, ContactGeometry, ContactModel, GapInterval, Method, PropertyValue,
    StepInput,
};
use models::{PoissonInput, SpringNetwork, SpringNetworkState};
use nalgebra::Vector3;
use sn_util::*;

fn err_names(e: ContactError, name: &str) {
    let text = e.to_string();
    match e {
        ContactError::InvalidValue { name: n, .. } => assert_eq!(n, name, "{text}"),
        other => panic!("expected InvalidValue on {name}, got {other:?}"),
    }
    assert!(text.contains(name), "{text}");
}

#[test]
fn table_edge_cases_through_set_property_and_validate() {
    let mut m = SpringNetwork::default();
    // Empty table: no softening (brittle), reads back empty.
    m.set_property("sn_tentab", &PropertyValue::Table(vec![]))
        .unwrap();
    assert!(m.tension.is_none());
    m.validate().unwrap();
    // One row: (1,0) → (0.5, 1e-6), held beyond.
    m.set_property("sn_tentab", &PropertyValue::Table(vec![[0.5, 1e-6]]))
        .unwrap();
    assert!((m.tension.at(0.5e-6) - 0.75).abs() < 1e-15);
    assert_eq!(m.tension.at(1.0), 0.5);
    // Zero-length segments are vertical drops.
    m.set_property(
        "sn_tentab",
        &PropertyValue::Table(vec![[0.5, 0.0], [0.5, 1e-6], [0.2, 1e-6]]),
    )
    .unwrap();
    assert_eq!(m.tension.at(0.0), 0.5);
    assert!((m.tension.at(1.5e-6) - 0.2).abs() < 1e-15);
    m.validate().unwrap();
    let before = m.clone();
    // Rows out of order: clear error naming the property and the row; model unchanged.
    let e = m
        .set_property(
            "sn_tentab",
            &PropertyValue::Table(vec![[0.5, 2e-6], [0.4, 1e-6]]),
        )
        .unwrap_err();
    assert!(e.to_string().contains("row 2"), "{e}");
    err_names(e, "sn_tentab");
    // Multiplier above 1.
    let e = m
        .set_property("sn_cohtab", &PropertyValue::Table(vec![[1.5, 1e-6]]))
        .unwrap_err();
    assert!(e.to_string().contains("[0, 1]"), "{e}");
    err_names(e, "sn_cohtab");
    // NaN, negative distance, a scalar for a table.
    err_names(
        m.set_property("sn_tentab", &PropertyValue::Table(vec![[f64::NAN, 1.0]]))
            .unwrap_err(),
        "sn_tentab",
    );
    err_names(
        m.set_property("sn_tentab", &PropertyValue::Table(vec![[0.5, -1.0]]))
            .unwrap_err(),
        "sn_tentab",
    );
    err_names(
        m.set_property("sn_tentab", &s(1.0)).unwrap_err(),
        "sn_tentab",
    );
    // A critical distance inside the table.
    m.set_property("sn_tentab", &table()).unwrap();
    err_names(
        m.set_property("sn_tendc", &s(5e-6)).unwrap_err(),
        "sn_tendc",
    );
    m.set_property("sn_tendc", &s(1e-5)).unwrap();
    assert_eq!(
        m.property(
            &Default::default(),
            &ContactGeometry::faces(1.0, 1.0),
            "sn_tentab"
        )
        .unwrap(),
        table()
    );
    assert_eq!(m.tension.at(1e-5), 0.0);
    assert_eq!(before.tension.rows().len(), 3);
    // A table that reaches 0 before its end breaks there.
    m.set_property("sn_tentab", &PropertyValue::Table(vec![[0.0, 3e-6]]))
        .unwrap();
    assert_eq!(m.tension.at(3e-6), 0.0);
}

#[test]
fn table_without_critical_distance_holds_its_last_multiplier() {
    // σt·0.04 is held for ever: the bond never breaks in tension.
    let mut d = Drive::bonded(with(&[
        ("sn_ten", s(1e6)),
        ("sn_coh", s(1e100)),
        ("sn_tentab", table()),
    ]));
    for _ in 0..5000 {
        d.open(V * DT);
    }
    assert_eq!(d.model.bond_status(&d.state), BondStatus::Softening);
    assert!((d.last.force.x / AREA - 0.04e6).abs() < 1e-6);
}

#[test]
fn scalar_properties_check_their_ranges_and_read_back() {
    let mut m = SpringNetwork::default();
    let g = ContactGeometry::faces(0.25, 0.5);
    let st = SpringNetworkState::default();
    for (name, bad) in [
        ("kn", -1.0),
        ("sn_fa", 90.0),
        ("sn_dil", -1.0),
        ("sn_pois", 0.5),
        ("sn_heal", 2.0),
        ("sn_non_diag", 0.5),
        ("sn_rmul", 0.0),
        ("sn_porp", f64::NAN),
        ("dp_mode", 4.0),
        ("sn_dilzero", f64::INFINITY),
    ] {
        err_names(m.set_property(name, &s(bad)).unwrap_err(), name);
    }
    assert_eq!(m, SpringNetwork::default());
    // krot: scalar or [twist, bend, bend]; unequal bending is rejected.
    m.set_property("krot", &s(3.0)).unwrap();
    assert_eq!(m.krot, Vector3::new(3.0, 3.0, 3.0));
    m.set_property("krot", &PropertyValue::Vector([1.0, 2.0, 2.0]))
        .unwrap();
    err_names(
        m.set_property("krot", &PropertyValue::Vector([1.0, 2.0, 3.0]))
            .unwrap_err(),
        "krot",
    );
    m.set_property("sn_fa", &s(30.0)).unwrap();
    assert_eq!(m.property(&st, &g, "sn_fa").unwrap(), s(30.0));
    assert!((m.mu() - 30f64.to_radians().tan()).abs() < 1e-15);
    m.set_property("fric", &s(0.2)).unwrap();
    assert_eq!(m.mu(), 0.2);
    // Read-only and unknown names.
    assert!(matches!(
        m.set_property("sn_state", &s(1.0)),
        Err(ContactError::ReadOnly { .. })
    ));
    assert!(matches!(
        m.set_property("nope", &s(1.0)),
        Err(ContactError::UnknownProperty { .. })
    ));
    // Every name in the table reads.
    for spec in SpringNetwork::properties() {
        m.property(&st, &g, spec.name).unwrap();
    }
    assert_eq!(m.property(&st, &g, "sn_area").unwrap(), s(0.25));
    assert_eq!(m.area(&g), Some(0.25));
    assert!(
        SpringNetwork::default().non_diag,
        "docs/models/springnetwork.md §4: sn_non_diag = 1 by default"
    );
}

#[test]
fn stiffness_methods() {
    let g = ContactGeometry::faces(0.25, 0.5);
    let mut m = SpringNetwork::default();
    let mut st = SpringNetworkState::default();
    m.apply_method(
        &mut st,
        &g,
        &Method::ComputeStiffness {
            emod: 80e9,
            poisson: 0.25,
        },
    )
    .unwrap();
    assert_eq!((m.kn, m.ks), (160e9, 160e9));
    assert_eq!(m.krot, Vector3::new(160e9, 160e9, 160e9));
    assert_eq!(m.pois, 0.25);
    assert_eq!(m.mode, models::NormalUpdate::Incremental);
    assert_eq!(m.property(&st, &g, "emod").unwrap(), s(80e9));
    assert_eq!(m.property(&st, &g, "kratio").unwrap(), s(1.0));
    // Effective stiffness includes the rotational springs: kn·A, ks·A, krot·J, krot·I.
    let k = m.effective_stiffness(&st, &g);
    let i = 0.25f64 * 0.25 / (4.0 * std::f64::consts::PI);
    assert!((k.normal - 160e9 * 0.25).abs() < 1.0);
    assert!((k.bend - 160e9 * i).abs() < 1e-3 * 160e9 * i * 1e-9);
    assert!((k.twist - 2.0 * 160e9 * i).abs() < 1e-3 * 160e9 * i * 1e-9);
    m.apply_method(
        &mut st,
        &g,
        &Method::AssignStiffness {
            kn: 1e11,
            kratio: 2.0,
        },
    )
    .unwrap();
    assert_eq!((m.kn, m.ks, m.pois), (1e11, 5e10, 0.0));
    assert_eq!(m.krot, Vector3::zeros());
    assert_eq!(m.effective_stiffness(&st, &g).bend, 0.0);
    // Invalid arguments fail and change nothing.
    let before = m.clone();
    for bad in [
        Method::ComputeStiffness {
            emod: f64::NAN,
            poisson: 0.2,
        },
        Method::ComputeStiffness {
            emod: 1e9,
            poisson: 0.5,
        },
        Method::AssignStiffness {
            kn: -1.0,
            kratio: 1.0,
        },
        Method::AssignStiffness {
            kn: 1.0,
            kratio: 0.0,
        },
        Method::Deformability {
            emod: 1e9,
            kratio: 1.0,
        },
    ] {
        assert!(m.apply_method(&mut st, &g, &bad).is_err(), "{bad:?}");
        assert_eq!(m, before);
    }
    // Bond outside its gap interval: nothing happens.
    let g_open = g.with_gap(1e-3);
    m.apply_method(
        &mut st,
        &g_open,
        &Method::Bond {
            gap: GapInterval::default(),
        },
    )
    .unwrap();
    assert_eq!(m.bond_status(&st), BondStatus::Unbonded);
    m.apply_method(
        &mut st,
        &g,
        &Method::Bond {
            gap: GapInterval::default(),
        },
    )
    .unwrap();
    assert_eq!(m.bond_status(&st), BondStatus::Bonded);
    // Freeze the area.
    m.apply_method(&mut st, &g, &Method::FreezeArea).unwrap();
    assert_eq!(m.user_area, 0.25);
}

#[test]
fn broken_contact_behaves_as_a_fresh_unbonded_contact() {
    // Break contact 1 of the shear deck under compression, then drive it and a never-bonded
    // contact in the same state (zero force at the same gap) with the same random motion.
    let mut d = Drive::bonded(with(&[
        ("sn_ten", s(1e100)),
        ("sn_fa", s(15.0)),
        ("fric", s(0.3)),
        ("krot", s(1e11)),
    ]));
    d.open(-1e-5);
    while d.model.bond_status(&d.state).is_bonded() {
        d.shear(V * DT);
    }
    assert_eq!(d.last.force, Vector3::zeros());
    let mut fresh = Drive::unbonded(d.model.clone());
    fresh.geometry = d.geometry;
    fresh.state.active = true;
    fresh.state.area = AREA;
    let mut rng = Rng(99);
    for i in 0..2000 {
        let du = Vector3::new(rng.sym() * 1e-8 - 2e-9, rng.sym() * 1e-8, rng.sym() * 1e-8);
        let dth = Vector3::new(rng.sym(), rng.sym(), rng.sym()) * 1e-8;
        let a = d.step(du, dth);
        let b = fresh.step(du, dth);
        assert_eq!(
            (a.force, a.moment, a.active),
            (b.force, b.moment, b.active),
            "step {i}"
        );
    }
    assert!(d.last.force.x < 0.0, "the test did load the new surface");
}

#[test]
fn unbonded_law_is_compression_only_and_coulomb_limited() {
    let mut d = Drive::unbonded(with(&[
        ("kn", s(1e10)),
        ("ks", s(1e10)),
        ("fric", s(0.5)),
        ("sn_mode", s(1.0)),
    ]));
    let r = d.open(-1e-6);
    assert!(r.active);
    assert!((r.force.x + 1e10 * AREA * 1e-6).abs() < 1e-6);
    for _ in 0..100 {
        let r = d.shear(1e-7);
        assert!(r.force.y <= 0.5 * -r.force.x * (1.0 + 1e-12));
    }
    assert_eq!(d.scalar("sn_slip"), 1.0);
    let r = d.open(2e-6);
    assert_eq!(r.force, Vector3::zeros());
    assert!(!r.active);
    assert!((d.work - d.energy()).abs() < 1e-9 * d.work.abs().max(1e-9));
}

#[test]
fn dilation_raises_the_compression_until_dilzero() {
    let psi = 10.0f64;
    let mut d = Drive::unbonded(with(&[
        ("kn", s(1e10)),
        ("ks", s(1e10)),
        ("fric", s(0.5)),
        ("sn_mode", s(1.0)),
        ("sn_dil", s(psi)),
        ("sn_dilzero", s(2e-6)),
    ]));
    d.open(-1e-6);
    let fn0 = d.last.force.x;
    for _ in 0..100 {
        d.shear(1e-7);
    }
    // All 2e-6 of dilating slip happened: Fn = fn0 − kn·A·tan ψ·2e-6 once the limit is passed.
    let plastic = d.state.slip_total;
    assert!(plastic > 2e-6);
    let want = fn0 - 1e10 * AREA * psi.to_radians().tan() * 2e-6;
    assert!(
        (d.last.force.x - want).abs() < 1e-9 * want.abs(),
        "{} vs {want}",
        d.last.force.x
    );
}

#[test]
fn pore_pressure_enters_the_failure_checks() {
    // σt = 1e6 with P_p = 4e5: the bond breaks at σ = 6e5.
    let mut d = Drive::bonded(with(&[
        ("sn_ten", s(1e6)),
        ("sn_coh", s(1e100)),
        ("sn_porp", s(4e5)),
    ]));
    let mut peak = 0.0f64;
    while d.model.bond_status(&d.state).is_bonded() {
        peak = peak.max(d.open(V * DT).force.x / AREA);
    }
    assert!(peak <= 6e5 && peak > 6e5 - KN * V * DT, "{peak}");
}

#[test]
fn energy_balance_through_softening_sliding_and_breakage() {
    // Opening into softening, shearing into slip weakening, closing, bending and twisting,
    // then breaking and sliding as a frictional surface: work = strain + dissipated.
    let mut m = with(&[
        ("sn_ten", s(1e6)),
        ("sn_tendc", s(1e-5)),
        ("sn_coh", s(5e5)),
        ("sn_fa", s(20.0)),
        ("sn_cohdc", s(1e-5)),
        ("sn_cohres", s(1e5)),
        ("fric", s(0.4)),
    ]);
    m.krot = Vector3::new(1e11, 1e11, 1e11);
    let mut d = Drive::bonded(m);
    d.model.krot = Vector3::new(1e11, 1e11, 1e11);
    let mut rng = Rng(3);
    for i in 0..6000 {
        let drift = match i {
            0..2000 => -1e-9,
            2000..4000 => 2e-8,
            _ => -2e-8,
        };
        let du = Vector3::new(
            drift + rng.sym() * 5e-9,
            rng.sym() * 1e-8 + 2e-9,
            rng.sym() * 1e-8,
        );
        let dth = Vector3::new(rng.sym(), rng.sym(), rng.sym()) * 1e-8;
        d.step(du, dth);
        let scale = d.work.abs().max(1e-3);
        assert!(
            (d.work - d.energy()).abs() <= 1e-9 * scale,
            "step {i}: {} vs {}",
            d.work,
            d.energy()
        );
        let e = d.model.energies(&d.state);
        for (n, v) in e.named() {
            assert!(v >= -1e-9 * scale, "{n} = {v}");
        }
    }
    assert!(!d.model.bond_status(&d.state).is_bonded());
    let e = d.model.energies(&d.state);
    assert!(
        e.softening > 0.0 && e.breakage > 0.0 && e.slip > 0.0,
        "{e:?}"
    );
    assert!(d.last.force.x < 0.0);
}

#[test]
fn extreme_inputs_stay_finite() {
    let mut rng = Rng(11);
    for case in 0..300 {
        let dec = |r: &mut Rng, lo: f64, hi: f64| 10f64.powf(lo + (hi - lo) * r.next());
        let mut m = with(&[
            ("sn_ten", s(dec(&mut rng, -3.0, 12.0))),
            ("sn_coh", s(dec(&mut rng, -3.0, 12.0))),
            ("sn_fa", s(89.9 * rng.next())),
            ("sn_cohres", s(dec(&mut rng, -3.0, 10.0))),
            (
                "sn_cohdc",
                s(if case % 2 == 0 {
                    dec(&mut rng, -9.0, 0.0)
                } else {
                    0.0
                }),
            ),
            (
                "sn_tendc",
                s(if case % 3 == 0 {
                    dec(&mut rng, -9.0, 0.0)
                } else {
                    0.0
                }),
            ),
            ("sn_heal", s((case % 2) as f64)),
            ("sn_dil", s(80.0 * rng.next())),
            ("dp_nratio", s(rng.next())),
            ("dp_sratio", s(rng.next())),
        ]);
        let h = dec(&mut rng, -6.0, 3.0);
        let a = dec(&mut rng, -12.0, 6.0);
        let g = ContactGeometry::faces(a, h);
        let mut st = SpringNetworkState::default();
        m.apply_method(
            &mut st,
            &g,
            &Method::ComputeStiffness {
                emod: dec(&mut rng, 3.0, 12.0),
                poisson: 0.49 * rng.next(),
            },
        )
        .unwrap();
        m.apply_method(
            &mut st,
            &g,
            &Method::Bond {
                gap: GapInterval::default(),
            },
        )
        .unwrap();
        m.validate().unwrap();
        let ctx = PoissonInput::local(nalgebra::Matrix3::from_fn(|i, j| {
            ((i + 2 * j) as f64 - 2.0) * dec(&mut rng, 0.0, 9.0)
        }));
        let mut geometry = g;
        let scale = dec(&mut rng, -12.0, -1.0) * h;
        for _ in 0..200 {
            let du = Vector3::new(rng.sym(), rng.sym(), rng.sym()) * scale;
            let dth = Vector3::new(rng.sym(), rng.sym(), rng.sym()) * scale / h;
            geometry.gap += du.x;
            let mut input = StepInput::new(geometry, du, dth, dec(&mut rng, -9.0, 0.0));
            input.inertial_mass = dec(&mut rng, -6.0, 6.0);
            let r = m.step(&mut st, &input, &ctx);
            assert!(
                r.force.iter().chain(r.moment.iter()).all(|x| x.is_finite()),
                "case {case}: {r:?}"
            );
            let e = m.energies(&st);
            assert!(
                e.named().iter().all(|(_, v)| v.is_finite()),
                "case {case}: {e:?}"
            );
        }
    }
}

#[test]
fn bonded_sliding_dilates_and_events_are_raised_once() {
    // A sliding bond under held normal motion: each plastic slip Δs adds kn·A·tan ψ·Δs of
    // compression.
    let psi = 5.0f64;
    let mut d = Drive::bonded(with(&[
        ("sn_ten", s(1e100)),
        ("sn_fa", s(15.0)),
        ("fric", s(0.2)),
        ("sn_cohdc", s(1e-5)),
        ("sn_dil", s(psi)),
    ]));
    d.open(-1e-5);
    let fn0 = d.last.force.x;
    let mut started = 0;
    for _ in 0..400 {
        let r = d.shear(V * DT);
        if r.events.contains(contact_api::Events::SOFTENING_STARTED) {
            started += 1;
        }
    }
    assert_eq!(started, 1);
    let plastic = d.state.slip_total;
    assert!(plastic > 0.0 && (plastic - d.scalar("sn_wslip")).abs() < 1e-18);
    let want = fn0 - KN * AREA * psi.to_radians().tan() * plastic;
    assert!(
        (d.last.force.x - want).abs() < 1e-9 * want.abs(),
        "{} vs {want}",
        d.last.force.x
    );
    assert!((d.work - d.energy()).abs() < 1e-9 * d.work.abs());

    // Tension: softening starts once and the bond breaks once.
    let mut d = Drive::bonded(with(&[
        ("sn_ten", s(1e6)),
        ("sn_coh", s(1e100)),
        ("sn_tendc", s(1e-5)),
    ]));
    let (mut soft, mut broke) = (0, 0);
    for _ in 0..2000 {
        let r = d.open(V * DT);
        soft += r.events.contains(contact_api::Events::SOFTENING_STARTED) as u32;
        broke += r.events.contains(contact_api::Events::BOND_BROKE_TENSION) as u32;
    }
    assert_eq!((soft, broke), (1, 1));
}
