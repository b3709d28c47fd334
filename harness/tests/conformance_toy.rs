//! The conformance suite on a small reference model (a compression-only spring with Coulomb slip
//! and dashpots), and on deliberately broken copies of it: every property must pass on the
//! correct model and fail on the copy that breaks it, so no property is a check that cannot fail.

use contact_api::*;
use harness::conformance::{Outcome, Subject, SuiteConfig, assert_conforms, run_suite};
use nalgebra::Vector3;
use proptest::prelude::*;
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

/// Planted defects, one per property.
mod bug {
    pub const NONE: u8 = 0;
    pub const OPEN_RESIDUAL: u8 = 1;
    pub const TENSION: u8 = 2;
    pub const FRICTION: u8 = 3;
    pub const ANISOTROPIC: u8 = 4;
    pub const ASYMMETRIC: u8 = 5;
    pub const ENERGY: u8 = 6;
    pub const DASHPOT: u8 = 7;
    pub const SERDE: u8 = 8;
    pub const OVERFLOW: u8 = 9;
    pub const ACCEPTS_NAN: u8 = 10;
    pub const GLOBAL: u8 = 11;
    pub const PANIC: u8 = 12;
    /// Declares no inertial mass but reads it in its dashpot.
    pub const UNDECLARED_MASS: u8 = 13;
    /// Lets the energy switch leak into the force.
    pub const ENERGY_SWITCH: u8 = 14;
    /// The subject claims moments the model does not declare (a waived check).
    pub const CLAIMS_MOMENTS: u8 = 15;
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct Toy {
    kn: f64,
    ks: f64,
    fric: f64,
    dp_ratio: f64,
    bug: u8,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct ToyState {
    fs: [f64; 2],
    fn_: f64,
    fd: [f64; 3],
    slip: f64,
    dashpot: f64,
    #[serde(skip)]
    cache: f64,
}

const PROPS: &[PropertySpec] = &[
    PropertySpec {
        name: "kn",
        unit: "N/m",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "normal stiffness",
    },
    PropertySpec {
        name: "ks",
        unit: "N/m",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "shear stiffness",
    },
    PropertySpec {
        name: "fric",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "friction coefficient",
    },
    PropertySpec {
        name: "dp_ratio",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "critical-damping ratio",
    },
    PropertySpec {
        name: "toy_force",
        unit: "N",
        default: "[0, 0, 0]",
        range: "any",
        access: Access::ReadOnly,
        description: "spring force",
    },
];

fn unknown(name: &str) -> ContactError {
    ContactError::UnknownProperty {
        model: "toy",
        name: name.into(),
        known: known_names(PROPS),
    }
}

impl Toy {
    fn spring(&self, s: &ToyState) -> V3 {
        if self.bug == bug::SERDE {
            V3::new(s.fn_, s.cache, s.fs[1])
        } else {
            V3::new(s.fn_, s.fs[0], s.fs[1])
        }
    }
}

impl ContactModel for Toy {
    type State = ToyState;
    type Context = [f64; 3];
    const NAME: &'static str = "toy";
    fn description() -> &'static str {
        "compression-only spring with Coulomb slip (test model)"
    }
    fn properties() -> &'static [PropertySpec] {
        PROPS
    }
    fn set_property(&mut self, name: &str, v: &PropertyValue) -> Result<(), ContactError> {
        let (lo, hi, range) = (0.0, f64::MAX, "[0, inf)");
        let slot = match name {
            "kn" => &mut self.kn,
            "ks" => &mut self.ks,
            "fric" => &mut self.fric,
            "dp_ratio" => &mut self.dp_ratio,
            "toy_force" => {
                return Err(ContactError::ReadOnly {
                    model: "toy",
                    name: name.into(),
                });
            }
            _ => return Err(unknown(name)),
        };
        if self.bug == bug::ACCEPTS_NAN && name == "fric" {
            *slot = v.as_scalar().unwrap_or(0.0);
            return Ok(());
        }
        *slot = scalar_in("toy", name, v, lo, hi, range)?;
        Ok(())
    }
    fn property(
        &self,
        s: &ToyState,
        _: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        Ok(match name {
            "kn" => PropertyValue::Scalar(self.kn),
            "ks" => PropertyValue::Scalar(self.ks),
            "fric" => PropertyValue::Scalar(self.fric),
            "dp_ratio" => PropertyValue::Scalar(self.dp_ratio),
            "toy_force" => PropertyValue::Vector(self.spring(s).into()),
            _ => return Err(unknown(name)),
        })
    }
    fn validate(&self) -> Result<(), ContactError> {
        Ok(())
    }
    fn apply_method(
        &mut self,
        _: &mut ToyState,
        _: &ContactGeometry,
        m: &Method,
    ) -> Result<(), ContactError> {
        Err(ContactError::UnsupportedMethod {
            model: "toy",
            method: m.name(),
        })
    }
    fn step(&self, s: &mut ToyState, input: &StepInput, ctx: &[f64; 3]) -> ContactResponse {
        let g = input.geometry;
        if self.bug == bug::PANIC && input.dt < 1e-10 {
            panic!("toy: timestep too small");
        }
        if g.gap > 0.0 {
            s.fn_ = 0.0;
            s.fd = [0.0; 3];
            if self.bug != bug::OPEN_RESIDUAL {
                s.fs = [0.0; 2];
            }
            let force = if self.bug == bug::TENSION {
                V3::new(self.kn * g.gap, 0.0, 0.0)
            } else {
                self.spring(s)
            };
            return ContactResponse {
                force,
                active: false,
                ..Default::default()
            };
        }
        let mut kn = self.kn;
        let mut ks = self.ks;
        if self.bug == bug::ASYMMETRIC
            && let ContactEnds::BallBall { r1, r2 } = g.ends
        {
            ks *= 2.0 * r1 / (r1 + r2);
        }
        if self.bug == bug::GLOBAL {
            kn *= 1.0 + 0.5 * ctx[2] * ctx[2];
        }
        let mut fn_ = kn * g.gap; // absolute, compression negative
        if self.bug == bug::ENERGY_SWITCH && !input.energies {
            fn_ *= 1.0 + 1e-9;
        }
        let old = self.spring(s);
        let old_s = nalgebra::Vector2::new(old.y, old.z);
        let kz = if self.bug == bug::ANISOTROPIC {
            1.5 * ks
        } else {
            ks
        };
        let du_s = nalgebra::Vector2::new(input.du.y, input.du.z);
        let mut trial = old_s + nalgebra::Vector2::new(ks * du_s.x, kz * du_s.y);
        let mu = if self.bug == bug::FRICTION {
            1.01 * self.fric
        } else {
            self.fric
        };
        let limit = mu * (-fn_);
        let norm = trial.norm();
        let slipping = !input.elastic_only && norm > limit;
        if slipping {
            trial *= if norm > 0.0 { limit / norm } else { 0.0 };
        }
        if slipping && ks > 0.0 {
            let avg = (old_s + trial) * 0.5;
            let el = if self.bug == bug::ENERGY {
                nalgebra::Vector2::zeros()
            } else {
                (trial - old_s) / ks
            };
            s.slip += avg.dot(&(du_s - el));
        }
        s.fn_ = fn_;
        s.fs = [trial.x, trial.y];
        if self.bug == bug::SERDE {
            s.cache = trial.x;
        }
        let fd = if self.dp_ratio > 0.0 {
            let c = |k: f64| 2.0 * self.dp_ratio * (input.inertial_mass * k).sqrt() / input.dt;
            V3::new(c(kn) * input.du.x, c(ks) * input.du.y, c(ks) * input.du.z)
        } else {
            V3::zeros()
        };
        let book = if self.bug == bug::DASHPOT { 0.5 } else { 1.0 };
        s.dashpot += book * fd.dot(&input.du);
        s.fd = fd.into();
        ContactResponse {
            force: self.spring(s) + fd,
            active: true,
            ..Default::default()
        }
    }
    fn requirements(&self) -> Requirements {
        Requirements {
            inertial_mass: self.dp_ratio > 0.0 && self.bug != bug::UNDECLARED_MASS,
            context: true,
            ..Requirements::NONE
        }
    }
    fn effective_stiffness(&self, _: &ToyState, _: &ContactGeometry) -> EffectiveStiffness {
        EffectiveStiffness {
            normal: dashpot_corrected(self.kn, self.dp_ratio),
            shear: dashpot_corrected(self.ks, self.dp_ratio),
            ..Default::default()
        }
    }
    fn energies(&self, s: &ToyState) -> Energies {
        let f = self.spring(s);
        let e = |x: f64, k: f64| {
            if k <= 0.0 {
                0.0
            } else if self.bug == bug::OVERFLOW {
                (x * x * x * x).sqrt() / (2.0 * k)
            } else {
                x * x / (2.0 * k)
            }
        };
        Energies {
            strain: e(f.x, self.kn) + e(f.y, self.ks) + e(f.z, self.ks),
            slip: s.slip,
            dashpot: s.dashpot,
            ..Default::default()
        }
    }
    fn bond_status(&self, _: &ToyState) -> BondStatus {
        BondStatus::Unbonded
    }
    fn area(&self, _: &ContactGeometry) -> Option<f64> {
        None
    }
    fn current_response(&self, s: &ToyState) -> ContactResponse {
        ContactResponse {
            force: self.spring(s) + V3::from(s.fd),
            active: s.fn_ < 0.0,
            ..Default::default()
        }
    }
    fn is_active(&self, _: &ToyState, g: &ContactGeometry) -> bool {
        g.gap <= 0.0
    }
}

fn toy_params(bug: u8) -> BoxedStrategy<Toy> {
    (1.0..9.0f64, 0.0..1.5f64, 0.0..2.0f64)
        .prop_map(move |(k, r, fric)| {
            let kn = 10f64.powf(k);
            Toy {
                kn,
                ks: kn * r,
                fric,
                dp_ratio: 0.0,
                bug,
            }
        })
        .boxed()
}

fn toy_extreme(bug: u8) -> BoxedStrategy<Toy> {
    (
        -3.0..15.0f64,
        -3.0..15.0f64,
        0.0..1e3f64,
        prop_oneof![Just(0.0), 0.0..1e3f64],
    )
        .prop_map(move |(a, b, fric, dp_ratio)| Toy {
            kn: 10f64.powf(a),
            ks: 10f64.powf(b),
            fric,
            dp_ratio,
            bug,
        })
        .boxed()
}

fn toy(bug: u8) -> Subject<Toy> {
    let subject = toy_subject(bug);
    if bug == bug::CLAIMS_MOMENTS {
        subject.with_moments()
    } else {
        subject
    }
}

fn toy_subject(bug: u8) -> Subject<Toy> {
    Subject::new(format!("toy (bug {bug})"), toy_params(bug))
        .with_extreme_params(toy_extreme(bug))
        .with_geometries(&[
            harness::conformance::GeometryKind::BallBall,
            harness::conformance::GeometryKind::BallFacet,
            harness::conformance::GeometryKind::Faces,
        ])
        .with_dashpots(|m, beta| Toy {
            dp_ratio: beta,
            ..m.clone()
        })
        .with_context(|frame, _| frame.normal.into())
}

#[test]
fn the_toy_model_conforms() {
    let report = assert_conforms(&toy(bug::NONE));
    println!("{report}");
}

#[test]
fn every_planted_defect_is_caught_by_its_property() {
    let expect = [
        (bug::OPEN_RESIDUAL, "open_contact_is_force_free"),
        (bug::TENSION, "coulomb_envelope"),
        (bug::FRICTION, "coulomb_envelope"),
        (bug::ANISOTROPIC, "objectivity_shear_axes"),
        (bug::ASYMMETRIC, "action_reaction"),
        (bug::ENERGY, "energy_balance"),
        (bug::DASHPOT, "dashpot_energy"),
        (bug::SERDE, "save_restore"),
        (bug::OVERFLOW, "extreme_inputs"),
        (bug::ACCEPTS_NAN, "static_contract"),
        (bug::GLOBAL, "objectivity_rigid_rotation"),
        (bug::PANIC, "extreme_inputs"),
        (bug::UNDECLARED_MASS, "declared_requirements"),
        (bug::ENERGY_SWITCH, "declared_requirements"),
        (bug::CLAIMS_MOMENTS, "subject_matches_model"),
    ];
    let config = SuiteConfig::default();
    let mut missed = Vec::new();
    for (b, property) in expect {
        let report = run_suite(&toy(b), &config.clone().only(&[property]));
        let row = report.get(property).expect("property ran");
        match &row.outcome {
            Outcome::Failed(text) => println!(
                "bug {b} caught by {property}:\n{}\n",
                text.lines().next().unwrap_or("")
            ),
            other => missed.push(format!("bug {b}: {property} gave {other:?}")),
        }
    }
    assert!(missed.is_empty(), "planted defects not caught: {missed:#?}");
}

#[test]
fn a_run_is_reproducible() {
    let config = SuiteConfig::default()
        .with_cases(16)
        .only(&["coulomb_envelope"]);
    let a = run_suite(&toy(bug::FRICTION), &config);
    let b = run_suite(&toy(bug::FRICTION), &config);
    assert_eq!(a.results[0].outcome, b.results[0].outcome);
    assert_eq!(a.results[0].cases_run, b.results[0].cases_run);
}
