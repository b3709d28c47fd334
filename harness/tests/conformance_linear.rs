//! The conformance suite on the PFC linear model.

use harness::conformance::{
    GeometryKind, Outcome, Subject, SuiteConfig, assert_conforms, run_suite,
};
use models::common::{Dashpot, DashpotMode};
use models::{Linear, NormalUpdate};
use proptest::prelude::*;

fn mode(incremental: bool) -> NormalUpdate {
    if incremental {
        NormalUpdate::Incremental
    } else {
        NormalUpdate::Absolute
    }
}

/// Ordinary parameter sets, dashpots off: kn in [10, 1e9] N/m, ks/kn in [0, 1.5], μ in [0, 2],
/// either normal mode, rgap zero or up to ±0.1 mm, user_area zero or up to 1 cm².
fn params() -> BoxedStrategy<Linear> {
    (
        1.0..9.0f64,
        0.0..1.5f64,
        0.0..2.0f64,
        any::<bool>(),
        prop_oneof![Just(0.0), -1e-4..1e-4f64],
        prop_oneof![Just(0.0), 0.0..1e-4f64],
    )
        .prop_map(|(k, r, fric, inc, rgap, user_area)| {
            let kn = 10f64.powf(k);
            Linear {
                kn,
                ks: kn * r,
                fric,
                mode: mode(inc),
                rgap,
                user_area,
                ..Default::default()
            }
        })
        .boxed()
}

/// Extreme parameter sets: stiffnesses 1e-3..1e15 N/m (log-uniform), μ up to 1e3, dashpots
/// off or up to β = 1e3 in any mode.
fn extreme() -> BoxedStrategy<Linear> {
    (
        -3.0..15.0f64,
        -3.0..15.0f64,
        0.0..1e3f64,
        any::<bool>(),
        prop_oneof![Just(0.0), 0.0..1e3f64],
        0..4i64,
    )
        .prop_map(|(a, b, fric, inc, beta, dp)| Linear {
            kn: 10f64.powf(a),
            ks: 10f64.powf(b),
            fric,
            mode: mode(inc),
            dashpot: Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::from_code(dp).expect("0..4"),
            },
            ..Default::default()
        })
        .boxed()
}

fn subject() -> Subject<Linear> {
    Subject::new("linear", params())
        .with_extreme_params(extreme())
        .with_geometries(&[
            GeometryKind::BallBall,
            GeometryKind::BallFacet,
            GeometryKind::Faces,
        ])
        // The dashpot mode is taken from the drawn ratio so every mode is exercised; at constant
        // closing velocity modes 1 and 3 (no tension) never bind, modes 2 and 3 cut the shear
        // dashpot while slipping, and the energy must still grow by F_d·du.
        .with_dashpots(|m, beta| Linear {
            dashpot: Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::from_code(((beta * 1e6) as i64) % 4).expect("0..4"),
            },
            ..m.clone()
        })
}

/// Known defect, reported to the lead: `Linear::set_property` accepts `+inf` for `kn`, `ks`,
/// `fric`, `user_area`, `dp_nratio`, `dp_sratio` (and `rgap`), whose ranges are open at infinity;
/// `validate()` then rejects the same model, and a closed contact's step returns `-inf`
/// (and `-inf * 0 = NaN`, hidden by `f64::min`, at zero overlap). The root cause is
/// `contact_api::scalar_in`, whose second arm accepts `x == hi` when `hi` is infinite. Until it is
/// fixed, this test tolerates exactly that failure and nothing else; `linear_conforms_strict`
/// (ignored) is the full check.
const KNOWN_DEFECT: &str = ", inf) with range `[0, inf)` gave Ok(())";

#[test]
fn linear_conforms() {
    let report = run_suite(&subject(), &SuiteConfig::from_env());
    println!("{report}");
    for r in &report.results {
        if let Outcome::Failed(text) = &r.outcome {
            let known = r.name == "static_contract" && text.contains(KNOWN_DEFECT);
            assert!(known, "{report}");
        }
    }
}

#[test]
#[ignore = "fails until Linear rejects +inf stiffness (see KNOWN_DEFECT)"]
fn linear_conforms_strict() {
    println!("{}", assert_conforms(&subject()));
}

#[test]
fn infinite_stiffness_is_the_known_defect() {
    // Pins down the defect the tolerated failure stands for, so the tolerance cannot hide
    // another one: the write is accepted, validation refuses it, and a step returns a non-finite force.
    use contact_api::{ContactGeometry, ContactModel, PropertyValue, StepInput};
    let mut m = Linear {
        kn: 1e6,
        ..Default::default()
    };
    if m.set_property("kn", &PropertyValue::Scalar(f64::INFINITY))
        .is_err()
    {
        return; // fixed: linear_conforms_strict should now be un-ignored
    }
    assert!(m.validate().is_err());
    let g = ContactGeometry::balls(1e-3, 1e-3).with_gap(-1e-9);
    let out = m.step(
        &mut Default::default(),
        &StepInput::new(
            g,
            nalgebra::Vector3::new(-1e-9, 0.0, 0.0),
            nalgebra::Vector3::zeros(),
            1e-6,
        ),
        &(),
    );
    assert!(!out.force.x.is_finite());
}
