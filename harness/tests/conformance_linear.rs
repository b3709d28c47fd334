//! The conformance suite on the PFC linear model.

use harness::conformance::{assert_conforms, builtin};
use models::Linear;

#[test]
fn linear_conforms() {
    println!("{}", assert_conforms(&builtin::linear()));
}

#[test]
fn infinite_values_are_rejected() {
    // Regression: `scalar_in` used to accept `+inf` for ranges open at infinity, so `kn = inf`
    // was accepted, `validate()` then refused the model, and a closed contact's step returned
    // `-inf` (and `-inf * 0 = NaN`, hidden by `f64::min`, at zero overlap). The suite's
    // `static_contract` caught it; this pins the named cases.
    use contact_api::{ContactModel, PropertyValue};
    for name in [
        "kn",
        "ks",
        "fric",
        "user_area",
        "dp_nratio",
        "dp_sratio",
        "rgap",
    ] {
        let mut m = Linear {
            kn: 1e6,
            ..Default::default()
        };
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            let err = m
                .set_property(name, &PropertyValue::Scalar(bad))
                .expect_err(name);
            assert!(err.to_string().contains(name), "{err}");
        }
        assert_eq!(
            m,
            Linear {
                kn: 1e6,
                ..Default::default()
            }
        );
    }
}
