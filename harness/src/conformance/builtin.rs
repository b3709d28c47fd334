//! Conformance subjects of the built-in models: the parameter ranges each model is checked
//! over. `bondlab verify` and the test suite run the same subjects.

use super::{GeometryKind, Subject};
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

/// The conformance subject of the built-in linear model: ordinary and extreme parameter sets,
/// all three geometries, every dashpot mode.
pub fn linear() -> Subject<Linear> {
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

/// Runs the suite on every built-in model's subject (what `bondlab verify` reports).
pub fn run_all(config: &super::SuiteConfig) -> Vec<super::SuiteReport> {
    vec![super::run_suite(&linear(), config)]
}
