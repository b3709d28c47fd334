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
        _ => generic,
    }
}
