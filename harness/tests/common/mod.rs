//! A small private test model: a bondable incremental spring pair.
//!
//! Normal and shear springs `kn`, `ks` (N/m), a bending/twisting spring `kr` (N·m/rad), tensile
//! strength `ften` (N) while bonded, compression only and no shear limit once unbonded, optional
//! `user_area` (m²). The context is an extra normal force (N) added to the spring force, so tests
//! can see that the driver passes it through.
#![allow(dead_code)]

use contact_api::*;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestSpring {
    pub kn: f64,
    pub ks: f64,
    pub kr: f64,
    pub ften: f64,
    pub user_area: f64,
}

impl Default for TestSpring {
    fn default() -> Self {
        TestSpring {
            kn: 1e6,
            ks: 5e5,
            kr: 1.0,
            ften: 5.0,
            user_area: 0.0,
        }
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TestState {
    pub spring: [f64; 3],
    pub moment: [f64; 3],
    pub bonded: bool,
    pub broken: bool,
    pub breakage: f64,
    pub last: [f64; 3],
    pub active: bool,
}

const PROPS: &[PropertySpec] = &[
    PropertySpec {
        name: "kn",
        unit: "N/m",
        default: "1e6",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "normal stiffness",
    },
    PropertySpec {
        name: "ks",
        unit: "N/m",
        default: "5e5",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "shear stiffness",
    },
    PropertySpec {
        name: "ften",
        unit: "N",
        default: "5",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "tensile strength",
    },
    PropertySpec {
        name: "user_area",
        unit: "m2",
        default: "0",
        range: "[0, inf)",
        access: Access::ReadWrite,
        description: "area (0 = none)",
    },
];

fn unknown(name: &str) -> ContactError {
    ContactError::UnknownProperty {
        model: "test_spring",
        name: name.into(),
        known: known_names(PROPS),
    }
}

impl ContactModel for TestSpring {
    type State = TestState;
    type Context = f64;
    const NAME: &'static str = "test_spring";

    fn description() -> &'static str {
        "bondable incremental spring pair (tests only)"
    }
    fn properties() -> &'static [PropertySpec] {
        PROPS
    }
    fn set_property(&mut self, name: &str, v: &PropertyValue) -> Result<(), ContactError> {
        let x = scalar_in("test_spring", name, v, 0.0, f64::INFINITY, "[0, inf)")?;
        match name {
            "kn" => self.kn = x,
            "ks" => self.ks = x,
            "ften" => self.ften = x,
            "user_area" => self.user_area = x,
            _ => return Err(unknown(name)),
        }
        Ok(())
    }
    fn property(
        &self,
        _: &TestState,
        _: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError> {
        Ok(PropertyValue::Scalar(match name {
            "kn" => self.kn,
            "ks" => self.ks,
            "ften" => self.ften,
            "user_area" => self.user_area,
            _ => return Err(unknown(name)),
        }))
    }
    fn validate(&self) -> Result<(), ContactError> {
        if self.kn.is_nan() || self.kn <= 0.0 {
            return Err(ContactError::invalid(
                "test_spring",
                "kn",
                self.kn,
                "(0, inf)",
            ));
        }
        Ok(())
    }
    fn apply_method(
        &mut self,
        s: &mut TestState,
        g: &ContactGeometry,
        m: &Method,
    ) -> Result<(), ContactError> {
        match m {
            Method::Bond { gap } => {
                if gap.contains(g.gap) {
                    *s = TestState {
                        bonded: true,
                        active: true,
                        ..TestState::default()
                    };
                }
                Ok(())
            }
            _ => Err(ContactError::UnsupportedMethod {
                model: "test_spring",
                method: m.name(),
            }),
        }
    }
    fn step(&self, s: &mut TestState, input: &StepInput, ctx: &f64) -> ContactResponse {
        let mut events = Events::NONE;
        let touching = input.geometry.gap <= 0.0;
        if !s.bonded && !touching {
            s.spring = [0.0; 3];
            s.moment = [0.0; 3];
        } else {
            s.spring[0] += self.kn * input.du.x;
            s.spring[1] += self.ks * input.du.y;
            s.spring[2] += self.ks * input.du.z;
            for i in 0..3 {
                s.moment[i] += self.kr * input.dtheta[i];
            }
            if s.bonded && s.spring[0] > self.ften && !input.elastic_only {
                s.bonded = false;
                s.broken = true;
                s.breakage += s.spring[0] * s.spring[0] / (2.0 * self.kn);
                events.insert(Events::BOND_BROKE_TENSION);
            }
            if !s.bonded {
                s.spring[0] = s.spring[0].min(0.0);
                if !touching {
                    s.spring = [0.0; 3];
                }
            }
        }
        s.active = s.bonded || touching;
        let f = Vector3::new(s.spring[0] + ctx, s.spring[1], s.spring[2]);
        s.last = [f.x, f.y, f.z];
        ContactResponse {
            force: f,
            moment: Vector3::from(s.moment),
            active: s.active,
            events,
        }
    }
    fn effective_stiffness(&self, _: &TestState, _: &ContactGeometry) -> EffectiveStiffness {
        EffectiveStiffness {
            normal: self.kn,
            shear: self.ks,
            twist: self.kr,
            bend: self.kr,
        }
    }
    fn energies(&self, s: &TestState) -> Energies {
        let m2: f64 = s.moment.iter().map(|m| m * m).sum();
        Energies {
            strain: s.spring[0].powi(2) / (2.0 * self.kn)
                + (s.spring[1].powi(2) + s.spring[2].powi(2)) / (2.0 * self.ks)
                + m2 / (2.0 * self.kr),
            breakage: s.breakage,
            ..Energies::default()
        }
    }
    fn bond_status(&self, s: &TestState) -> BondStatus {
        if s.bonded {
            BondStatus::Bonded
        } else if s.broken {
            BondStatus::BrokenTension
        } else {
            BondStatus::Unbonded
        }
    }
    fn area(&self, _: &ContactGeometry) -> Option<f64> {
        (self.user_area > 0.0).then_some(self.user_area)
    }
    fn current_response(&self, s: &TestState) -> ContactResponse {
        ContactResponse {
            force: Vector3::from(s.last),
            moment: Vector3::from(s.moment),
            active: s.active,
            events: Events::NONE,
        }
    }
    fn is_active(&self, s: &TestState, g: &ContactGeometry) -> bool {
        s.bonded || g.gap <= 0.0
    }
}

/// A fresh, empty temporary directory under the target dir's tmp or the system temp dir.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("bondlab-harness-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
