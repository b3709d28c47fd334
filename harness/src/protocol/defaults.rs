//! Per-model defaults of the generic protocols, in one place.
//!
//! To give a model its own protocol defaults, add one arm to [`model_defaults`]. Protocols apply
//! `properties` with `set_property`, then `methods` (parameter methods such as deformability,
//! on a scratch state), then the user's overrides, then validate. Bonding is not a default: each
//! protocol decides it (it tries `Method::Bond` and treats `UnsupportedMethod` as "cannot bond").

use contact_api::{ContactGeometry, Method, PropertyValue};

/// Defaults a protocol needs for one model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDefaults {
    /// Geometry of the contact at the start (gap 0).
    pub geometry: ContactGeometry,
    /// Properties set first, in order.
    pub properties: Vec<(&'static str, PropertyValue)>,
    /// Parameter methods applied after the properties (e.g. deformability).
    pub methods: Vec<Method>,
    /// Timestep (s).
    pub dt: f64,
    /// Inertial mass of the pair (kg), for dashpots.
    pub inertial_mass: f64,
    /// Characteristic displacement (m): the overlap reached by unbonded protocols, and about
    /// the elastic opening at failure of bonded ones. Protocols move `scale/1000` per step.
    pub displacement_scale: f64,
    /// Normal stress (Pa, compression negative) held by `shear` on models that report an area.
    pub shear_normal_stress: f64,
}

/// Two balls of radius 1.25e-3 m (the brick's mean ball), density 2000 kg/m³.
fn brick_balls() -> (ContactGeometry, f64) {
    let r: f64 = 1.25e-3;
    let mass = 2000.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    (ContactGeometry::balls(r, r), 0.5 * mass)
}

/// The defaults for the model named `model` (`M::NAME`); unknown (user) models get the generic
/// set: the brick's ball pair with the model's own defaults.
pub fn model_defaults(model: &str) -> ModelDefaults {
    let (geometry, inertial_mass) = brick_balls();
    let generic = ModelDefaults {
        geometry,
        properties: Vec::new(),
        methods: Vec::new(),
        dt: 1e-6,
        inertial_mass,
        displacement_scale: 1e-5,
        shear_normal_stress: -1e6,
    };
    match model {
        // PFC linear law with explicit stiffnesses (N/m), round values so the closed-form checks
        // read easily (deformability E* = 1e8 Pa would give E*·π·r²/L = 1.96e5 N/m for this
        // pair). The 1e-5 m overlap then carries 10 N.
        "linear" => ModelDefaults {
            properties: vec![
                ("kn", PropertyValue::Scalar(1e6)),
                ("ks", PropertyValue::Scalar(5e5)),
                ("fric", PropertyValue::Scalar(0.5)),
            ],
            ..generic
        },
        // docs/protocols.md §2: per-area stiffness kn = 1e11 Pa/m, κ = 1 (assign-stiffness, no
        // Poisson correction) on a 0.5 m × 0.5 m block face (A = 0.25 m², lattice length 0.5 m),
        // dt = 1.5e-4 s and 1e-4 m/s (scale/1000 per step); the seed's strengths: σt = 1e6 Pa,
        // bond friction angle 15°, residual friction tan 10°.
        "springnetwork" => ModelDefaults {
            geometry: ContactGeometry::faces(0.25, 0.5),
            properties: vec![
                ("sn_ten", PropertyValue::Scalar(1e6)),
                ("sn_fa", PropertyValue::Scalar(15.0)),
                ("fric", PropertyValue::Scalar(10f64.to_radians().tan())),
            ],
            methods: vec![Method::AssignStiffness {
                kn: 1e11,
                kratio: 1.0,
            }],
            dt: 1.5e-4,
            inertial_mass: 1.0,
            displacement_scale: 1.5e-5,
            ..generic
        },
        // The brick's soft-bond (docs/protocols.md §1.2): deformability E* = 50e9 Pa, κ* = 2.5
        // (kn = 2e13 Pa/m), σc = 20e6 Pa, c = 100e6 Pa, fric 0.5. The elastic opening at the
        // tensile peak is σc/kn = 1e-6 m.
        "softbond" => ModelDefaults {
            properties: vec![
                ("sb_ten", PropertyValue::Scalar(20e6)),
                ("sb_coh", PropertyValue::Scalar(100e6)),
                ("fric", PropertyValue::Scalar(0.5)),
            ],
            methods: vec![Method::Deformability {
                emod: 50e9,
                kratio: 2.5,
            }],
            displacement_scale: 1e-6,
            shear_normal_stress: -1e6,
            ..generic
        },
        _ => generic,
    }
}
