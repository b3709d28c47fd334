//! Helpers shared by the spring-network tests: a one-contact driver and the §2 decks.
#![allow(dead_code)]

use contact_api::{
    ContactGeometry, ContactModel, ContactResponse, GapInterval, Method, PropertyValue, StepInput,
};
use models::{PoissonInput, SpringNetwork, SpringNetworkState};
use nalgebra::Vector3;

/// docs/protocols.md §2: per-area stiffness, area, velocity, timestep.
pub const KN: f64 = 1e11;
pub const AREA: f64 = 0.25;
pub const H: f64 = 0.5;
pub const V: f64 = 1e-4;
pub const DT: f64 = 1.5e-4;

/// One contact driven by prescribed relative motion (the gap follows `du.x`).
pub struct Drive {
    pub model: SpringNetwork,
    pub state: SpringNetworkState,
    pub geometry: ContactGeometry,
    pub ctx: PoissonInput,
    pub last: ContactResponse,
    /// Trapezoidal work of the returned force and moment (J).
    pub work: f64,
}

impl Drive {
    /// Assign-stiffness `kn`, `κ = 1`, bonded at gap 0 on faces of area `AREA`.
    pub fn bonded(model: SpringNetwork) -> Self {
        let mut d = Drive::unbonded(model);
        d.model
            .apply_method(
                &mut d.state,
                &d.geometry,
                &Method::AssignStiffness {
                    kn: KN,
                    kratio: 1.0,
                },
            )
            .unwrap();
        d.model
            .apply_method(
                &mut d.state,
                &d.geometry,
                &Method::Bond {
                    gap: GapInterval::default(),
                },
            )
            .unwrap();
        d
    }

    pub fn unbonded(model: SpringNetwork) -> Self {
        model.validate().unwrap();
        Drive {
            model,
            state: SpringNetworkState::default(),
            geometry: ContactGeometry::faces(AREA, H),
            ctx: PoissonInput::default(),
            last: ContactResponse::default(),
            work: 0.0,
        }
    }

    pub fn step(&mut self, du: Vector3<f64>, dth: Vector3<f64>) -> ContactResponse {
        self.geometry.gap += du.x;
        let input = StepInput::new(self.geometry, du, dth, DT);
        let r = self.model.step(&mut self.state, &input, &self.ctx);
        self.work += 0.5 * (self.last.force + r.force).dot(&du)
            + 0.5 * (self.last.moment + r.moment).dot(&dth);
        self.last = r;
        r
    }

    pub fn open(&mut self, dx: f64) -> ContactResponse {
        self.step(Vector3::new(dx, 0.0, 0.0), Vector3::zeros())
    }

    pub fn shear(&mut self, dy: f64) -> ContactResponse {
        self.step(Vector3::new(0.0, dy, 0.0), Vector3::zeros())
    }

    pub fn scalar(&self, name: &str) -> f64 {
        self.model
            .property(&self.state, &self.geometry, name)
            .unwrap()
            .as_scalar()
            .unwrap()
    }

    /// `strain + dissipated` (J).
    pub fn energy(&self) -> f64 {
        let e = self.model.energies(&self.state);
        e.strain + e.total_dissipated()
    }
}

/// A model with the given properties set by name (as a scene would).
pub fn with(props: &[(&str, PropertyValue)]) -> SpringNetwork {
    let mut m = SpringNetwork::default();
    for (n, v) in props {
        m.set_property(n, v).unwrap();
    }
    m
}

pub fn s(x: f64) -> PropertyValue {
    PropertyValue::Scalar(x)
}

/// The softening table of docs/protocols.md §2 (multiplier, distance).
pub fn table() -> PropertyValue {
    PropertyValue::Table(vec![[0.64, 2e-6], [0.36, 4e-6], [0.16, 6e-6], [0.04, 8e-6]])
}

/// Independent piecewise-linear evaluation of `(0,1)`, rows, `(end,0)` (for expectations).
pub fn curve(rows: &[[f64; 2]], end: f64, d: f64) -> f64 {
    let mut pts = vec![(0.0, 1.0)];
    pts.extend(rows.iter().map(|r| (r[1], r[0])));
    if end > 0.0 {
        pts.push((end, 0.0));
    }
    for w in pts.windows(2) {
        if d <= w[1].0 && w[1].0 > w[0].0 {
            let t = (d - w[0].0) / (w[1].0 - w[0].0);
            return w[0].1 + t * (w[1].1 - w[0].1);
        }
    }
    pts.last().unwrap().1
}

/// Tiny deterministic generator (xorshift64*), uniform in [0, 1).
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-1, 1).
    pub fn sym(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }
}
