//! Shared set-up for the soft-bond tests: the default contact of issue 3 and a tiny driver.
#![allow(dead_code)]

use contact_api::{
    ContactGeometry, ContactModel, ContactResponse, GapInterval, Method, PropertyValue, StepInput,
};
use models::{SoftBond, SoftBondState};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Ball radii (m).
pub const R: f64 = 1.25e-3;
/// Effective modulus (Pa) and stiffness ratio.
pub const EMOD: f64 = 50e9;
pub const KRATIO: f64 = 2.5;
/// Tensile strength and cohesion (Pa).
pub const TEN: f64 = 20e6;
pub const COH: f64 = 100e6;
pub const FRIC: f64 = 0.5;
/// Timestep (s); only dashpots use it.
pub const DT: f64 = 1e-7;

/// kn = E*/L (Pa/m).
pub fn kn() -> f64 {
    EMOD / (2.0 * R)
}
pub fn ks() -> f64 {
    kn() / KRATIO
}
pub fn area() -> f64 {
    PI * R * R
}
pub fn inertia() -> f64 {
    PI * R.powi(4) / 4.0
}
pub fn polar() -> f64 {
    PI * R.powi(4) / 2.0
}

/// The default soft-bond contact with strengths, not yet bonded.
pub fn model(soft: f64, cut: f64) -> SoftBond {
    let mut m = SoftBond::default();
    let g = ContactGeometry::balls(R, R);
    let mut scratch = SoftBondState::default();
    m.apply_method(
        &mut scratch,
        &g,
        &Method::Deformability {
            emod: EMOD,
            kratio: KRATIO,
        },
    )
    .unwrap();
    for (n, v) in [
        ("sb_ten", TEN),
        ("sb_coh", COH),
        ("fric", FRIC),
        ("sb_soft", soft),
        ("sb_cut", cut),
    ] {
        m.set_property(n, &PropertyValue::Scalar(v)).unwrap();
    }
    m.validate().unwrap();
    m
}

/// A single contact being driven: model, state and the current gap.
pub struct Rig {
    pub m: SoftBond,
    pub s: SoftBondState,
    pub gap: f64,
    pub ends: contact_api::ContactEnds,
    /// Trapezoidal work of spring forces and moments (J), excluding dashpots.
    pub work: f64,
}

impl Rig {
    pub fn new(m: SoftBond) -> Self {
        Rig {
            m,
            s: SoftBondState::default(),
            gap: 0.0,
            ends: contact_api::ContactEnds::BallBall { r1: R, r2: R },
            work: 0.0,
        }
    }

    /// Bonded at gap 0.
    pub fn bonded(soft: f64, cut: f64) -> Self {
        let mut r = Rig::new(model(soft, cut));
        r.bond();
        r
    }

    pub fn geometry(&self) -> ContactGeometry {
        ContactGeometry {
            gap: self.gap,
            ends: self.ends,
        }
    }

    pub fn bond(&mut self) {
        let g = self.geometry();
        self.m
            .apply_method(
                &mut self.s,
                &g,
                &Method::Bond {
                    gap: GapInterval::up_to(self.gap.max(0.0)),
                },
            )
            .unwrap();
        assert!(self.s.bond.is_bonded());
    }

    pub fn step(&mut self, du: Vector3<f64>, dth: Vector3<f64>) -> ContactResponse {
        let (f0, m0) = (self.s.force, self.s.moment);
        self.gap += du.x;
        let input = StepInput::new(self.geometry(), du, dth, DT);
        let out = self.m.step(&mut self.s, &input, &());
        self.work += 0.5 * (f0 + self.s.force).dot(&du) + 0.5 * (m0 + self.s.moment).dot(&dth);
        out
    }

    pub fn open(&mut self, dun: f64) -> ContactResponse {
        self.step(Vector3::new(dun, 0.0, 0.0), Vector3::zeros())
    }

    pub fn prop(&self, name: &str) -> f64 {
        self.m
            .property(&self.s, &self.geometry(), name)
            .unwrap()
            .as_scalar()
            .unwrap()
    }

    pub fn energies(&self) -> contact_api::Energies {
        self.m.energies(&self.s)
    }
}

/// Relative deviation `|a − b| / |b|` (absolute when b = 0).
pub fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a.abs()
    } else {
        ((a - b) / b).abs()
    }
}
