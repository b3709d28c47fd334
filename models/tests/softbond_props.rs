//! Property table, range errors, read-only reports, serde restart, and extreme but valid
//! inputs (ζ = 1e6, γ = 0.999, σc = 1e100, radius ratio 1e-3..1e3): finite, no panic.

mod softbond_support;

use approx::assert_relative_eq;
use contact_api::{ContactError, ContactGeometry, ContactModel, PropertyValue, StepInput};
use models::{BondState, SoftBond, SoftBondState};
use nalgebra::Vector3;
use softbond_support::*;

fn set(m: &mut SoftBond, name: &str, v: f64) -> Result<(), ContactError> {
    m.set_property(name, &PropertyValue::Scalar(v))
}

#[test]
fn every_writable_property_round_trips() {
    let mut m = SoftBond::default();
    let g = ContactGeometry::balls(R, R);
    let s = SoftBondState::default();
    for (name, v) in [
        ("kn", 2e13),
        ("ks", 8e12),
        ("fric", 0.5),
        ("rgap", -1e-6),
        ("sb_mode", 1.0),
        ("sb_ten", 20e6),
        ("sb_coh", 100e6),
        ("sb_fa", 30.0),
        ("sb_soft", 10.0),
        ("sb_cut", 0.25),
        ("sb_rmul", 0.8),
        ("sb_bmul", 2.0),
        ("sb_tmul", 0.5),
        ("user_area", 1e-6),
        ("dp_nratio", 0.1),
        ("dp_sratio", 0.2),
        ("dp_mode", 3.0),
    ] {
        set(&mut m, name, v).unwrap();
        assert_eq!(
            m.property(&s, &g, name).unwrap(),
            PropertyValue::Scalar(v),
            "{name}"
        );
    }
    m.validate().unwrap();
    assert_relative_eq!(m.fa.tan(), 30f64.to_radians().tan(), max_relative = 1e-15);
    for spec in SoftBond::properties() {
        assert!(
            m.property(&s, &g, spec.name).is_ok(),
            "{} readable",
            spec.name
        );
    }
    assert_eq!(
        m.property(&s, &g, "sb_mcf").unwrap(),
        PropertyValue::Scalar(1.0)
    );
    assert_eq!(
        m.property(&s, &g, "kratio").unwrap(),
        PropertyValue::Scalar(2.5)
    );
    // user_area overrides the section.
    assert_relative_eq!(
        m.property(&s, &g, "sb_area").unwrap().as_scalar().unwrap(),
        1e-6,
        max_relative = 1e-15
    );
}

#[test]
fn range_errors_name_the_property_and_the_allowed_range() {
    let mut m = SoftBond::default();
    for (name, v, allowed) in [
        ("kn", -1.0, "[0, inf)"),
        ("kn", f64::INFINITY, "[0, inf)"),
        ("ks", f64::NAN, "[0, inf)"),
        ("fric", -0.1, "[0, inf)"),
        ("rgap", f64::INFINITY, "finite"),
        ("sb_mode", 2.0, "[0, 1]"),
        ("sb_ten", -1.0, "[0, inf)"),
        ("sb_coh", f64::NAN, "[0, inf)"),
        ("sb_fa", 90.0, "[0, 90)"),
        ("sb_fa", -1.0, "[0, 90)"),
        ("sb_soft", -1.0, "[0, inf)"),
        ("sb_cut", 1.5, "[0, 1]"),
        ("sb_rmul", 0.0, "(0, inf)"),
        ("sb_bmul", -1.0, "[0, inf)"),
        ("sb_tmul", -1.0, "[0, inf)"),
        ("user_area", -1.0, "[0, inf)"),
        ("dp_nratio", -1.0, "[0, inf)"),
        ("dp_mode", 4.0, "[0, 3]"),
    ] {
        let err = set(&mut m, name, v).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains(name) && text.contains(allowed),
            "{name}: {text}"
        );
        assert!(text.contains("softbond"));
    }
    assert_eq!(m, SoftBond::default(), "failed sets change nothing");
    let err = m
        .set_property("sb_ten", &PropertyValue::Vector([1.0, 2.0, 3.0]))
        .unwrap_err();
    assert!(matches!(err, ContactError::InvalidValue { .. }));
    for ro in [
        "sb_sigma", "sb_state", "sb_force", "emod", "sb_mcf", "sb_area",
    ] {
        assert!(
            matches!(set(&mut m, ro, 1.0), Err(ContactError::ReadOnly { .. })),
            "{ro}"
        );
    }
    let err = set(&mut m, "pb_ten", 1.0).unwrap_err();
    assert!(matches!(err, ContactError::UnknownProperty { .. }));
    assert!(err.to_string().contains("sb_ten"), "lists the known names");
    // validate catches fields set directly.
    let bad = SoftBond {
        cut: 2.0,
        ..Default::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("sb_cut"));
    let bad = SoftBond {
        rmul: -1.0,
        ..Default::default()
    };
    assert!(bad.validate().unwrap_err().to_string().contains("sb_rmul"));
    assert!(models::FrictionAngle::from_degrees(f64::NAN).is_err());
}

#[test]
fn registry_knows_softbond() {
    use models::{ModelSet, ModelVisitor};
    struct Count;
    impl ModelVisitor for Count {
        type Output = usize;
        fn visit<M: ContactModel>(self) -> usize {
            M::properties().len()
        }
    }
    let models = models::builtin();
    assert!(models.contains("softbond"));
    let n = models.visit("softbond", Count).unwrap();
    assert!(n > 30);
}

#[test]
fn restart_mid_softening_continues_bit_identically() {
    let mut r = Rig::bonded(10.0, 0.0);
    let u = TEN / kn();
    for _ in 0..300 {
        r.open(u / 100.0);
    }
    assert_eq!(r.s.bond, BondState::Softening);
    let bytes = postcard::to_allocvec(&(&r.m, &r.s)).unwrap();
    let (m2, s2): (SoftBond, SoftBondState) = postcard::from_bytes(&bytes).unwrap();
    let mut r2 = Rig::new(m2);
    r2.s = s2;
    r2.gap = r.gap;
    assert_eq!(r2.m, r.m);
    assert_eq!(r2.s, r.s);
    for k in 0..2000 {
        let du = Vector3::new(u / 100.0 * ((k as f64) * 0.05).sin(), 1e-9, 0.0);
        let dth = Vector3::new(0.0, 1e-6, 0.0);
        assert_eq!(r.step(du, dth), r2.step(du, dth), "step {k}");
        assert_eq!(r.s, r2.s);
    }
}

#[test]
fn extremes_stay_finite_and_never_panic() {
    let ratios = [1e-3, 1e-1, 1.0, 1e1, 1e3];
    let mut seed = 7_u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for (soft, cut, ten) in [
        (1e6, 0.0, TEN),
        (10.0, 0.999, TEN),
        (0.0, 1.0, 1e100),
        (1e6, 0.999, 1e100),
        (1e-12, 0.0, TEN),
        (10.0, 0.0, 0.0),
    ] {
        for &ratio in &ratios {
            let mut m = model(soft, cut);
            m.ten = ten;
            m.dashpot.nratio = 0.5;
            let ends = contact_api::ContactEnds::BallBall {
                r1: R,
                r2: R * ratio,
            };
            let mut r = Rig::new(m);
            r.ends = ends;
            r.bond();
            let scale = TEN / kn() * ratio.min(1.0);
            for _ in 0..500 {
                let du = Vector3::new(rnd() * scale, rnd() * scale, rnd() * scale);
                let dth = Vector3::new(rnd(), rnd(), rnd()) * (scale / R);
                let input = StepInput {
                    inertial_mass: 1e-6,
                    ..StepInput::new(r.geometry(), du, dth, DT)
                };
                r.gap += du.x;
                let out = r.m.step(&mut r.s, &input, &());
                let e = r.m.energies(&r.s);
                assert!(
                    out.force
                        .iter()
                        .chain(out.moment.iter())
                        .all(|x| x.is_finite()),
                    "ζ {soft} γ {cut} σc {ten} ratio {ratio}: {out:?}"
                );
                assert!(e.named().iter().all(|(_, x)| x.is_finite()), "{e:?}");
                for p in ["sb_sigma", "sb_tau", "sb_shear", "emod"] {
                    assert!(r.prop(p).is_finite(), "{p}");
                }
                let k = r.m.effective_stiffness(&r.s, &r.geometry());
                assert!(k.normal.is_finite() && k.bend.is_finite());
            }
        }
    }
    // σc = 1e100: pulled far, never breaks, stays finite.
    let mut r = Rig::bonded(0.0, 1.0);
    r.m.ten = 1e100;
    r.m.coh = 1e100;
    let out = r.open(1.0);
    assert!(out.force.x.is_finite() && r.s.bond == BondState::Bonded);
}
