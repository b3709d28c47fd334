//! The conformance suite on the soft-bond model, plus its own properties: a broken bond behaves
//! exactly like a never-bonded contact, the bond stress never exceeds the envelope, softening
//! never increases the strength, and a restart mid-softening continues bit-identically.

use contact_api::{ContactGeometry, ContactModel, GapInterval, Method, StepInput};
use harness::conformance::{assert_conforms, builtin};
use models::{BondState, NormalUpdate, SoftBond, SoftBondState};
use nalgebra::Vector3;
use proptest::prelude::*;

#[test]
fn softbond_conforms() {
    println!("{}", assert_conforms(&builtin::softbond()));
}

const R: f64 = 1.25e-3;

/// The brick's soft-bond with drawn softening parameters.
fn model(soft: f64, cut: f64, fa: f64) -> SoftBond {
    let mut m = SoftBond {
        ten: 20e6,
        coh: 100e6,
        fric: 0.5,
        soft,
        cut,
        fa: models::FrictionAngle::from_degrees(fa).unwrap(),
        ..Default::default()
    };
    let mut s = SoftBondState::default();
    m.apply_method(
        &mut s,
        &ContactGeometry::balls(R, R),
        &Method::Deformability {
            emod: 50e9,
            kratio: 2.5,
        },
    )
    .unwrap();
    m
}

fn bonded(m: &mut SoftBond) -> SoftBondState {
    let mut s = SoftBondState::default();
    m.apply_method(
        &mut s,
        &ContactGeometry::balls(R, R),
        &Method::Bond {
            gap: GapInterval::up_to(0.0),
        },
    )
    .unwrap();
    s
}

/// A step of motion in units of the peak opening σc/kn = 1e-6 m (rotations in units of
/// 1e-6/R), biased toward opening so that bonds soften and break.
fn motion() -> impl Strategy<Value = (Vector3<f64>, Vector3<f64>)> {
    (
        prop::array::uniform3(-1.0..1.0f64),
        prop::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(|(u, t)| {
            let s = 1e-6;
            (
                Vector3::new((u[0] + 0.4) * 0.5 * s, u[1] * 0.3 * s, u[2] * 0.3 * s),
                Vector3::new(t[0] * 0.3 * s / R, t[1] * 0.5 * s / R, t[2] * 0.5 * s / R),
            )
        })
}

fn params() -> impl Strategy<Value = (f64, f64, f64)> {
    (
        prop_oneof![Just(0.0), 1.0..30.0f64],
        prop_oneof![Just(0.0), 0.0..1.0f64],
        0.0..45.0f64,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Bond stress never exceeds the envelope (σ ≤ σ_env(e_max), a few ulp), and the strength
    /// σ_env(e_max) never increases while the bond lives.
    #[test]
    fn bond_stress_within_a_non_increasing_envelope(
        (soft, cut, fa) in params(),
        steps in prop::collection::vec(motion(), 1..200),
    ) {
        let mut m = model(soft, cut, fa);
        let mut s = bonded(&mut m);
        let mut g = ContactGeometry::balls(R, R);
        let mut strength = m.ten;
        for (du, dth) in steps {
            g.gap += du.x;
            m.step(&mut s, &StepInput::new(g, du, dth, 1e-7), &());
            if !s.bond.is_bonded() {
                break;
            }
            let sigma = m.property(&s, &g, "sb_sigma").unwrap().as_scalar().unwrap();
            let env = if s.bond == BondState::Softening { m.envelope(s.soft_elongation_max) } else { m.ten };
            prop_assert!(sigma <= env * (1.0 + 1e-12) + 1e-300, "sigma {} > envelope {}", sigma, env);
            prop_assert!(env <= strength, "strength grew: {} > {}", env, strength);
            strength = env;
        }
    }

    /// After breakage (tension or shear), the contact gives bit-identical outputs to a
    /// never-bonded contact with the same parameters and stored force, moment, flags, activity.
    #[test]
    fn broken_behaves_exactly_like_never_bonded(
        (soft, cut, fa) in params(),
        load in prop::collection::vec(motion(), 1..300),
        after in prop::collection::vec(motion(), 1..100),
    ) {
        let mut m = model(soft, cut, fa);
        let mut s = bonded(&mut m);
        let mut g = ContactGeometry::balls(R, R);
        let mut broke = false;
        for (du, dth) in load {
            g.gap += du.x;
            m.step(&mut s, &StepInput::new(g, du, dth, 1e-7), &());
            if !s.bond.is_bonded() {
                broke = true;
                break;
            }
        }
        prop_assume!(broke);
        prop_assert_eq!(m.mode, NormalUpdate::Incremental);
        let mut fresh = SoftBondState {
            force: s.force,
            moment: s.moment,
            slip: s.slip,
            active: s.active,
            ..Default::default()
        };
        let mut gf = g;
        for (du, dth) in after {
            // Bias toward closing so the unbonded law is exercised in contact.
            let du = du - Vector3::new(0.6e-6, 0.0, 0.0);
            g.gap += du.x;
            gf.gap += du.x;
            let a = m.step(&mut s, &StepInput::new(g, du, dth, 1e-7), &());
            let b = m.step(&mut fresh, &StepInput::new(gf, du, dth, 1e-7), &());
            prop_assert_eq!(a, b);
            prop_assert_eq!(s.force, fresh.force);
            prop_assert_eq!(s.moment, fresh.moment);
            prop_assert_eq!(s.slip, fresh.slip);
            prop_assert_eq!(m.energies(&s).strain.to_bits(), m.energies(&fresh).strain.to_bits());
        }
    }

    /// Save (postcard) mid-softening, restore, continue: bit-identical to the uninterrupted run.
    #[test]
    fn restart_mid_softening_is_bit_identical(
        soft in 2.0..30.0f64,
        cut in 0.0..0.5f64,
        after in prop::collection::vec(motion(), 1..100),
    ) {
        let mut m = model(soft, cut, 0.0);
        m.coh = 1e12;
        let mut s = bonded(&mut m);
        let mut g = ContactGeometry::balls(R, R);
        // Into softening by pure opening.
        while s.bond != BondState::Softening {
            let du = Vector3::new(0.3e-6, 0.0, 0.0);
            g.gap += du.x;
            m.step(&mut s, &StepInput::new(g, du, Vector3::zeros(), 1e-7), &());
        }
        let bytes = postcard::to_allocvec(&(&m, &s, &g)).unwrap();
        let (m2, mut s2, mut g2): (SoftBond, SoftBondState, ContactGeometry) =
            postcard::from_bytes(&bytes).unwrap();
        prop_assert_eq!(&m2, &m);
        for (du, dth) in after {
            g.gap += du.x;
            g2.gap += du.x;
            let a = m.step(&mut s, &StepInput::new(g, du, dth, 1e-7), &());
            let b = m2.step(&mut s2, &StepInput::new(g2, du, dth, 1e-7), &());
            prop_assert_eq!(a, b);
        }
        prop_assert_eq!(postcard::to_allocvec(&s).unwrap(), postcard::to_allocvec(&s2).unwrap());
    }
}
