//! Conformance subjects of the built-in models: the parameter ranges each model is checked
//! over. `bondlab verify` and the test suite run the same subjects.

use super::{GeometryKind, Subject};
use contact_api::{ContactModel, PropertyValue};
use models::common::{Dashpot, DashpotMode};
use models::{FrictionAngle, Linear, NormalUpdate, SoftBond, SpringNetwork};
use nalgebra::Vector3;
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

/// Ordinary soft-bond parameter sets, dashpots off: kn in [1e8, 1e14] Pa/m, ks/kn in [0, 1.5],
/// μ in [0, 2], σc and c in [1e3, 1e9] Pa (so that bonds break and soften within the suite's
/// histories), φ in [0, 60)°, ζ zero or in [0, 50], γ in [0, 1], λ in [0.5, 1.5], λb and λt in
/// [0, 2], either normal mode, rgap zero or up to ±0.1 mm.
fn softbond_params() -> BoxedStrategy<SoftBond> {
    (
        (
            8.0..14.0f64,
            0.0..1.5f64,
            0.0..2.0f64,
            3.0..9.0f64,
            3.0..9.0f64,
        ),
        (
            0.0..60.0f64,
            prop_oneof![Just(0.0), 0.0..50.0f64],
            0.0..=1.0f64,
        ),
        (0.5..1.5f64, 0.0..2.0f64, 0.0..2.0f64),
        (any::<bool>(), prop_oneof![Just(0.0), -1e-4..1e-4f64]),
    )
        .prop_map(
            |((k, r, fric, ten, coh), (fa, soft, cut), (rmul, bmul, tmul), (inc, rgap))| {
                let kn = 10f64.powf(k);
                SoftBond {
                    kn,
                    ks: kn * r,
                    fric,
                    rgap,
                    mode: mode(inc),
                    ten: 10f64.powf(ten),
                    coh: 10f64.powf(coh),
                    fa: FrictionAngle::from_degrees(fa).expect("in range"),
                    soft,
                    cut,
                    rmul,
                    bmul,
                    tmul,
                    ..Default::default()
                }
            },
        )
        .boxed()
}

/// Extreme soft-bond parameter sets: stiffnesses 1e-3..1e18 Pa/m, strengths 0..1e100 Pa,
/// ζ up to 1e6, γ up to 0.999 or 1, λ 1e-3..1e3, dashpots off or up to β = 1e3 in any mode.
fn softbond_extreme() -> BoxedStrategy<SoftBond> {
    (
        (-3.0..18.0f64, -3.0..18.0f64, 0.0..1e3f64),
        (
            prop_oneof![Just(0.0), Just(1e100), 0.0..1e12f64],
            prop_oneof![Just(0.0), Just(1e100), 0.0..1e12f64],
        ),
        (
            prop_oneof![Just(0.0), Just(1e6), 0.0..100.0f64],
            prop_oneof![Just(0.0), Just(0.999), Just(1.0)],
        ),
        (
            -3.0..3.0f64,
            prop_oneof![Just(0.0), 0.0..1e3f64],
            0..4i64,
            any::<bool>(),
        ),
    )
        .prop_map(
            |((a, b, fric), (ten, coh), (soft, cut), (rm, beta, dp, inc))| SoftBond {
                kn: 10f64.powf(a),
                ks: 10f64.powf(b),
                fric,
                ten,
                coh,
                soft,
                cut,
                rmul: 10f64.powf(rm),
                mode: mode(inc),
                dashpot: Dashpot {
                    nratio: beta,
                    sratio: beta,
                    mode: DashpotMode::from_code(dp).expect("0..4"),
                },
                ..Default::default()
            },
        )
        .boxed()
}

/// The conformance subject of the built-in soft-bond model: bonds (with tension), an area and
/// moments, all three geometries, every dashpot mode.
pub fn softbond() -> Subject<SoftBond> {
    Subject::new("softbond", softbond_params())
        .with_extreme_params(softbond_extreme())
        .with_geometries(&[
            GeometryKind::BallBall,
            GeometryKind::BallFacet,
            GeometryKind::Faces,
        ])
        .bonding(true)
        .with_area()
        .with_moments()
        .with_dashpots(|m, beta| SoftBond {
            dashpot: Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::from_code(((beta * 1e6) as i64) % 4).expect("0..4"),
            },
            ..m.clone()
        })
}

/// The softening table of docs/protocols.md §2, rows `[multiplier, distance]`, scaled in distance.
fn sn_table(scale: f64) -> PropertyValue {
    PropertyValue::Table(vec![
        [0.64, 0.2 * scale],
        [0.36, 0.4 * scale],
        [0.16, 0.6 * scale],
        [0.04, 0.8 * scale],
    ])
}

/// A spring-network parameter set from drawn numbers; every property goes through
/// `set_property` as a scene would, so the tables are the validated ones.
#[allow(clippy::too_many_arguments)]
fn springnetwork_from(
    kn: f64,
    ks_ratio: f64,
    rot: bool,
    fric: f64,
    strengths: (f64, f64, f64, f64),
    softening: (u8, f64, u8, f64),
    heal: bool,
    incremental: bool,
    rgap: f64,
    dil: f64,
) -> SpringNetwork {
    let (ten, coh, fa, cohres) = strengths;
    let (tension_law, tendc, shear_law, cohdc) = softening;
    let ks = kn * ks_ratio;
    let mut m = SpringNetwork {
        kn,
        ks,
        krot: if rot {
            Vector3::new(ks, kn, kn)
        } else {
            Vector3::zeros()
        },
        fric,
        ten,
        coh,
        cohres,
        heal,
        rgap,
        mode: mode(incremental),
        ..Default::default()
    };
    let set = |m: &mut SpringNetwork, n: &str, v: PropertyValue| {
        m.set_property(n, &v).expect("drawn values are in range")
    };
    set(&mut m, "sn_fa", PropertyValue::Scalar(fa));
    set(&mut m, "sn_dil", PropertyValue::Scalar(dil));
    // Tension: 0 brittle, 1 sn_tendc, 2 table + sn_tendc, 3 table held (no end).
    if tension_law == 2 || tension_law == 3 {
        set(&mut m, "sn_tentab", sn_table(tendc));
    }
    if tension_law == 1 || tension_law == 2 {
        set(&mut m, "sn_tendc", PropertyValue::Scalar(tendc));
    }
    // Shear: 0 brittle, 1 sn_cohdc, 2 table + sn_cohdc, 3 residual cohesion only.
    if shear_law == 2 {
        set(&mut m, "sn_cohtab", sn_table(cohdc));
    }
    if shear_law == 1 || shear_law == 2 {
        set(&mut m, "sn_cohdc", PropertyValue::Scalar(cohdc));
    }
    if shear_law != 3 && tension_law == 0 {
        m.cohres = 0.0;
    }
    m
}

/// Ordinary spring-network parameter sets, dashpots off: kn in [1e3, 1e12] Pa/m, ks/kn in
/// [0.2, 1.5], rotational springs off or (ks, kn, kn), μ in [0, 2], strengths 1e2..1e7 Pa,
/// φ in [0, 60)°, every tension law (brittle, sn_tendc, table + sn_tendc, held table) and
/// shear law (brittle, sn_cohdc, table + sn_cohdc, residual only) over 1e-9..1e-4 m, healing
/// on or off, either unbonded normal mode, rgap zero or up to ±0.1 mm, no dilation, no
/// Poisson (the suite's context is zero stress).
fn springnetwork_params() -> BoxedStrategy<SpringNetwork> {
    (
        (3.0..12.0f64, 0.2..1.5f64, any::<bool>(), 0.0..2.0f64),
        (2.0..7.0f64, 2.0..7.0f64, 0.0..60.0f64, 0.0..1.0f64),
        (0..4u8, -9.0..-4.0f64, 0..4u8, -9.0..-4.0f64),
        (any::<bool>(), any::<bool>()),
        prop_oneof![Just(0.0), -1e-4..1e-4f64],
    )
        .prop_map(
            |((k, r, rot, fric), (t, c, fa, cr), (tl, td, sl, cd), (heal, inc), rgap)| {
                let (ten, coh) = (10f64.powf(t), 10f64.powf(c));
                springnetwork_from(
                    10f64.powf(k),
                    r,
                    rot,
                    fric,
                    (ten, coh, fa, cr * coh),
                    (tl, 10f64.powf(td), sl, 10f64.powf(cd)),
                    heal,
                    inc,
                    rgap,
                    0.0,
                )
            },
        )
        .boxed()
}

/// Extreme spring-network parameter sets: stiffnesses 1e-3..1e15 Pa/m, strengths 1e-3..1e12 Pa,
/// φ up to 89°, distances 1e-12..1, dilation up to 80°, dashpots off or up to β = 1e3.
fn springnetwork_extreme() -> BoxedStrategy<SpringNetwork> {
    (
        (-3.0..15.0f64, 0.01..100.0f64, any::<bool>(), 0.0..1e3f64),
        (-3.0..12.0f64, -3.0..12.0f64, 0.0..89.0f64, 0.0..1.0f64),
        (0..4u8, -12.0..0.0f64, 0..4u8, -12.0..0.0f64),
        (any::<bool>(), any::<bool>(), 0.0..80.0f64),
        prop_oneof![Just(0.0), 0.0..1e3f64],
        0..4i64,
    )
        .prop_map(
            |((k, r, rot, fric), (t, c, fa, cr), (tl, td, sl, cd), (heal, inc, dil), beta, dp)| {
                let (ten, coh) = (10f64.powf(t), 10f64.powf(c));
                let mut m = springnetwork_from(
                    10f64.powf(k),
                    r,
                    rot,
                    fric,
                    (ten, coh, fa, cr * coh),
                    (tl, 10f64.powf(td), sl, 10f64.powf(cd)),
                    heal,
                    inc,
                    0.0,
                    dil,
                );
                m.dashpot = Dashpot {
                    nratio: beta,
                    sratio: beta,
                    mode: DashpotMode::from_code(dp).expect("0..4"),
                };
                m
            },
        )
        .boxed()
}

/// The conformance subject of the spring network: bonds (with tension), reports an area,
/// carries moments; unbonded friction `fric`, or `tan φ` when `fric = 0`.
pub fn springnetwork() -> Subject<SpringNetwork> {
    Subject::new("springnetwork", springnetwork_params())
        .with_extreme_params(springnetwork_extreme())
        .with_geometries(&[
            GeometryKind::BallBall,
            GeometryKind::BallFacet,
            GeometryKind::Faces,
        ])
        .bonding(true)
        .with_area()
        .with_moments()
        .with_friction(|m: &SpringNetwork| m.mu())
        .with_dashpots(|m, beta| {
            let mut m = m.clone();
            m.dashpot = Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::from_code(((beta * 1e6) as i64) % 4).expect("0..4"),
            };
            m
        })
}

/// Runs the suite on every built-in model's subject (what `bondlab verify` reports).
pub fn run_all(config: &super::SuiteConfig) -> Vec<super::SuiteReport> {
    vec![
        super::run_suite(&linear(), config),
        super::run_suite(&softbond(), config),
        super::run_suite(&springnetwork(), config),
    ]
}
