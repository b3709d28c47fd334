//! The conformance suite on a small bonded reference model with moments (brittle bonds of
//! tensile and shear strength, linear bending/twisting springs while bonded, the unbonded law of
//! `conformance_toy` after breakage), and on broken copies of it, so the bonded code paths of the
//! suite are exercised before the soft-bond and spring-network models arrive.

use contact_api::*;
use harness::conformance::{
    GeometryKind, Outcome, Subject, SuiteConfig, assert_conforms, run_suite,
};
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

const NO_BUG: u8 = 0;
/// After a tensile break the contact keeps its tensile force.
const TENSION_AFTER_BREAK: u8 = 1;
/// Bending stiffness about t2 differs from the one about t1.
const ANISOTROPIC_BENDING: u8 = 2;
/// Bonding does not reset the stored force (a bond made under load is not stress-free), and the
/// Bond method ignores its gap interval.
const BOND_WITHOUT_RESET: u8 = 3;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct BondToy {
    kn: f64,
    ks: f64,
    kr: f64,
    fric: f64,
    ten: f64,
    coh: f64,
    bug: u8,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct BondToyState {
    f: [f64; 3],
    m: [f64; 3],
    status: u8, // 0 unbonded, 1 bonded, 2 broken in tension, 3 broken in shear
    slip: f64,
    breakage: f64,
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
        name: "kr",
        unit: "N·m/rad",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "rotational stiffness",
    },
    PropertySpec {
        name: "fric",
        unit: "-",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "friction",
    },
    PropertySpec {
        name: "ten",
        unit: "N",
        default: "0",
        range: "[0, inf]",
        access: Access::ReadWrite,
        description: "tensile strength",
    },
    PropertySpec {
        name: "coh",
        unit: "N",
        default: "0",
        range: "[0, inf]",
        access: Access::ReadWrite,
        description: "shear strength",
    },
    PropertySpec {
        name: "state",
        unit: "-",
        default: "0",
        range: "0..3",
        access: Access::ReadOnly,
        description: "bond state code",
    },
];

impl BondToy {
    fn stiff(&self) -> V3 {
        V3::new(self.kn, self.ks, self.ks)
    }
    fn energy(&self, s: &BondToyState) -> f64 {
        let e = |x: f64, k: f64| if k > 0.0 { x * x / (2.0 * k) } else { 0.0 };
        let kb = if self.bug == ANISOTROPIC_BENDING {
            2.0 * self.kr
        } else {
            self.kr
        };
        e(s.f[0], self.kn)
            + e(s.f[1], self.ks)
            + e(s.f[2], self.ks)
            + e(s.m[0], self.kr)
            + e(s.m[1], self.kr)
            + e(s.m[2], kb)
    }
}

impl ContactModel for BondToy {
    type State = BondToyState;
    type Context = ();
    const NAME: &'static str = "bondtoy";
    fn description() -> &'static str {
        "brittle bonded springs with moments (test model)"
    }
    fn properties() -> &'static [PropertySpec] {
        PROPS
    }
    fn set_property(&mut self, name: &str, v: &PropertyValue) -> Result<(), ContactError> {
        let finite = |v| scalar_in("bondtoy", name, v, 0.0, f64::MAX, "[0, inf)");
        let with_inf = |v| scalar_in("bondtoy", name, v, 0.0, f64::INFINITY, "[0, inf]");
        match name {
            "kn" => self.kn = finite(v)?,
            "ks" => self.ks = finite(v)?,
            "kr" => self.kr = finite(v)?,
            "fric" => self.fric = finite(v)?,
            "ten" => self.ten = with_inf(v)?,
            "coh" => self.coh = with_inf(v)?,
            "state" => {
                return Err(ContactError::ReadOnly {
                    model: "bondtoy",
                    name: name.into(),
                });
            }
            _ => {
                return Err(ContactError::UnknownProperty {
                    model: "bondtoy",
                    name: name.into(),
                    known: known_names(PROPS),
                });
            }
        }
        Ok(())
    }
    fn property(
        &self,
        s: &BondToyState,
        _: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        Ok(PropertyValue::Scalar(match name {
            "kn" => self.kn,
            "ks" => self.ks,
            "kr" => self.kr,
            "fric" => self.fric,
            "ten" => self.ten,
            "coh" => self.coh,
            "state" => s.status as f64,
            _ => {
                return Err(ContactError::UnknownProperty {
                    model: "bondtoy",
                    name: name.into(),
                    known: known_names(PROPS),
                });
            }
        }))
    }
    fn validate(&self) -> Result<(), ContactError> {
        Ok(())
    }
    fn apply_method(
        &mut self,
        s: &mut BondToyState,
        g: &ContactGeometry,
        m: &Method,
    ) -> Result<(), ContactError> {
        match m {
            Method::Bond { gap } => {
                if gap.contains(g.gap) || self.bug == BOND_WITHOUT_RESET {
                    s.status = 1;
                    if self.bug != BOND_WITHOUT_RESET {
                        s.f = [0.0; 3];
                        s.m = [0.0; 3];
                    } else {
                        s.f[0] = -1.0;
                    }
                }
                Ok(())
            }
            _ => Err(ContactError::UnsupportedMethod {
                model: "bondtoy",
                method: m.name(),
            }),
        }
    }
    fn step(&self, s: &mut BondToyState, input: &StepInput, _: &()) -> ContactResponse {
        let (du, dth, gap) = (input.du, input.dtheta, input.geometry.gap);
        let old = V3::from(s.f);
        let e_old = self.energy(s);
        if s.status == 1 {
            let f = old + self.stiff().component_mul(&du);
            let kb = if self.bug == ANISOTROPIC_BENDING {
                2.0 * self.kr
            } else {
                self.kr
            };
            let m = V3::from(s.m) + V3::new(self.kr * dth.x, self.kr * dth.y, kb * dth.z);
            let broke = if input.elastic_only {
                0
            } else if f.x > self.ten {
                2
            } else if f.y.hypot(f.z) > self.coh {
                3
            } else {
                0
            };
            s.f = f.into();
            s.m = m.into();
            if broke == 0 {
                return ContactResponse {
                    force: f,
                    moment: m,
                    active: true,
                    ..Default::default()
                };
            }
            // Breakage: the unbonded law applies in the same step.
            s.status = broke;
            s.m = [0.0; 3];
            if self.bug != TENSION_AFTER_BREAK {
                s.f[0] = s.f[0].min(0.0);
            }
            let mut fs = Vector2::new(s.f[1], s.f[2]);
            let limit = self.fric * (-s.f[0]).max(0.0);
            if fs.norm() > limit {
                fs *= if fs.norm() > 0.0 {
                    limit / fs.norm()
                } else {
                    0.0
                };
            }
            s.f[1] = fs.x;
            s.f[2] = fs.y;
            s.breakage += (e_old - self.energy(s)).max(0.0);
            let events = if broke == 2 {
                Events::BOND_BROKE_TENSION
            } else {
                Events::BOND_BROKE_SHEAR
            };
            return ContactResponse {
                force: V3::from(s.f),
                moment: V3::zeros(),
                active: gap <= 0.0,
                events,
            };
        }
        // Unbonded (never bonded or broken): incremental, compression only, Coulomb.
        if gap > 0.0 {
            s.breakage += e_old;
            s.f = [0.0; 3];
            return ContactResponse::default();
        }
        let fn_ = (old.x + self.kn * du.x).min(0.0).max(self.kn * gap);
        let fs_old = Vector2::new(old.y, old.z);
        let dus = Vector2::new(du.y, du.z);
        let mut fs = fs_old + dus * self.ks;
        let limit = self.fric * -fn_;
        if !input.elastic_only && fs.norm() > limit {
            fs *= if fs.norm() > 0.0 {
                limit / fs.norm()
            } else {
                0.0
            };
            if self.ks > 0.0 {
                s.slip += ((fs_old + fs) * 0.5).dot(&(dus - (fs - fs_old) / self.ks));
            }
        }
        s.f = [fn_, fs.x, fs.y];
        ContactResponse {
            force: V3::from(s.f),
            active: true,
            ..Default::default()
        }
    }
    fn effective_stiffness(&self, s: &BondToyState, _: &ContactGeometry) -> EffectiveStiffness {
        let kr = if s.status == 1 { self.kr } else { 0.0 };
        EffectiveStiffness {
            normal: self.kn,
            shear: self.ks,
            twist: kr,
            bend: kr,
        }
    }
    fn energies(&self, s: &BondToyState) -> Energies {
        Energies {
            strain: self.energy(s),
            slip: s.slip,
            breakage: s.breakage,
            ..Default::default()
        }
    }
    fn bond_status(&self, s: &BondToyState) -> BondStatus {
        match s.status {
            1 => BondStatus::Bonded,
            2 => BondStatus::BrokenTension,
            3 => BondStatus::BrokenShear,
            _ => BondStatus::Unbonded,
        }
    }
    fn area(&self, g: &ContactGeometry) -> Option<f64> {
        let r = g.ends.min_radius();
        Some(std::f64::consts::PI * r * r)
    }
    fn current_response(&self, s: &BondToyState) -> ContactResponse {
        ContactResponse {
            force: V3::from(s.f),
            moment: V3::from(s.m),
            active: s.status == 1 || s.f[0] < 0.0,
            ..Default::default()
        }
    }
    fn is_active(&self, s: &BondToyState, g: &ContactGeometry) -> bool {
        s.status == 1 || g.gap <= 0.0
    }
}

fn params(bug: u8) -> BoxedStrategy<BondToy> {
    // Strengths of 1e-4..1e0 N against forces of kn·scale: some bonds break, some do not.
    (
        1.0..7.0f64,
        0.1..1.5f64,
        0.0..2.0f64,
        -4.0..0.0f64,
        -4.0..0.0f64,
        -6.0..0.0f64,
    )
        .prop_map(move |(k, r, fric, t, c, kr)| {
            let kn = 10f64.powf(k);
            BondToy {
                kn,
                ks: kn * r,
                kr: kn * 10f64.powf(kr),
                fric,
                ten: 10f64.powf(t),
                coh: 10f64.powf(c),
                bug,
            }
        })
        .boxed()
}

fn extreme(bug: u8) -> BoxedStrategy<BondToy> {
    (
        -3.0..15.0f64,
        -3.0..15.0f64,
        -3.0..15.0f64,
        0.0..1e3f64,
        -10.0..100.0f64,
        -10.0..100.0f64,
    )
        .prop_map(move |(a, b, c, fric, t, h)| BondToy {
            kn: 10f64.powf(a),
            ks: 10f64.powf(b),
            kr: 10f64.powf(c),
            fric,
            ten: 10f64.powf(t),
            coh: 10f64.powf(h),
            bug,
        })
        .boxed()
}

fn subject(bug: u8) -> Subject<BondToy> {
    Subject::new(format!("bondtoy (bug {bug})"), params(bug))
        .with_extreme_params(extreme(bug))
        .with_geometries(&[
            GeometryKind::BallBall,
            GeometryKind::BallFacet,
            GeometryKind::Faces,
        ])
        .bonding(true)
        .with_moments()
        .with_area()
}

#[test]
fn the_bonded_toy_conforms() {
    println!("{}", assert_conforms(&subject(NO_BUG)));
}

#[test]
fn bonded_defects_are_caught() {
    for (bug, property) in [
        (TENSION_AFTER_BREAK, "coulomb_envelope"),
        (ANISOTROPIC_BENDING, "objectivity_shear_axes"),
        (BOND_WITHOUT_RESET, "energy_balance"),
    ] {
        let report = run_suite(&subject(bug), &SuiteConfig::default().only(&[property]));
        let row = report.get(property).expect("ran");
        assert!(
            matches!(row.outcome, Outcome::Failed(_)),
            "bug {bug} not caught by {property}: {report}"
        );
    }
}
