//! # contact-api — the contract between a contact model and whatever drives it
//!
//! bondlab separates a contact *law* from the code that moves bodies. A law gets, each step, the
//! contact's geometry and the relative motion of its two ends in the **contact frame**, and
//! returns a force and moments in the same frame. Everything else (finding contacts, rotating
//! frames, summing forces on bodies, choosing the timestep) belongs to the driver: the
//! single-contact harness or the assembly solver.
//!
//! ## Conventions
//! * **Frame.** `n` is the unit normal from end 1 to end 2; `t1`, `t2` span the shear plane
//!   ([`ContactFrame`]). Local vectors are `(n, t1, t2)` components: `x` normal, `y`/`z` shear.
//!   For rotations, `x` is the twist about `n`, `y`/`z` the bending about `t1`/`t2`.
//! * **Motion.** [`StepInput::du`] is the displacement of end 2 relative to end 1 at the contact
//!   point over the step: `du.x > 0` opens the contact.
//! * **Force.** [`ContactResponse::force`] is the force on end 1 (end 2 gets the opposite):
//!   **tension positive**, compression negative. A spring therefore reads `F = +k·u`: opening a
//!   bonded contact by `u` gives the tensile force `kn·u`, pushing end 2 along `t1` drags end 1
//!   along `t1`. Stresses follow the same sign (tension positive), as PFC's output does.
//! * **Units.** SI throughout; each property row ([`PropertySpec`]) names its unit.
//!
//! ## Worked example
//! A toy model: one linear normal spring that never carries tension, written against the trait
//! in a few lines. Closing the contact by 1 µm with `kn = 1e6 N/m` gives a 1 N compression,
//! reported as `force.x = -1`.
//!
//! ```
//! use contact_api::*;
//! use nalgebra::Vector3;
//! use serde::{Deserialize, Serialize};
//!
//! #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
//! struct Spring { kn: f64 }
//!
//! #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
//! struct SpringState { fn_: f64 }
//!
//! const PROPS: &[PropertySpec] = &[PropertySpec {
//!     name: "kn", unit: "N/m", default: "0", range: "[0, inf)",
//!     access: Access::ReadWrite, description: "normal stiffness" }];
//!
//! impl ContactModel for Spring {
//!     type State = SpringState;
//!     type Context = ();
//!     const NAME: &'static str = "spring";
//!     fn description() -> &'static str { "compression-only normal spring" }
//!     fn properties() -> &'static [PropertySpec] { PROPS }
//!     fn set_property(&mut self, name: &str, v: &PropertyValue) -> Result<(), ContactError> {
//!         match name {
//!             "kn" => { self.kn = scalar_in("spring", name, v, 0.0, f64::INFINITY, "[0, inf)")?; Ok(()) }
//!             _ => Err(ContactError::UnknownProperty { model: "spring", name: name.into(), known: known_names(PROPS) }),
//!         }
//!     }
//!     fn property(&self, _: &SpringState, _: &ContactGeometry, name: &str) -> Result<PropertyValue, ContactError> {
//!         match name { "kn" => Ok(PropertyValue::Scalar(self.kn)),
//!             _ => Err(ContactError::UnknownProperty { model: "spring", name: name.into(), known: known_names(PROPS) }) }
//!     }
//!     fn validate(&self) -> Result<(), ContactError> { Ok(()) }
//!     fn apply_method(&mut self, _: &mut SpringState, _: &ContactGeometry, m: &Method) -> Result<(), ContactError> {
//!         Err(ContactError::UnsupportedMethod { model: "spring", method: m.name() })
//!     }
//!     fn step(&self, s: &mut SpringState, input: &StepInput, _: &()) -> ContactResponse {
//!         s.fn_ = (self.kn * input.geometry.gap).min(0.0); // absolute update, no tension
//!         ContactResponse { force: Vector3::new(s.fn_, 0.0, 0.0), active: input.geometry.gap <= 0.0, ..Default::default() }
//!     }
//!     fn effective_stiffness(&self, _: &SpringState, _: &ContactGeometry) -> EffectiveStiffness {
//!         EffectiveStiffness { normal: self.kn, ..Default::default() }
//!     }
//!     fn energies(&self, s: &SpringState) -> Energies {
//!         Energies { strain: if self.kn > 0.0 { s.fn_ * s.fn_ / (2.0 * self.kn) } else { 0.0 }, ..Default::default() }
//!     }
//!     fn bond_status(&self, _: &SpringState) -> BondStatus { BondStatus::Unbonded }
//!     fn area(&self, _: &ContactGeometry) -> Option<f64> { None }
//!     fn current_response(&self, s: &SpringState) -> ContactResponse {
//!         ContactResponse { force: Vector3::new(s.fn_, 0.0, 0.0), active: s.fn_ < 0.0, ..Default::default() }
//!     }
//!     fn is_active(&self, _: &SpringState, g: &ContactGeometry) -> bool { g.gap <= 0.0 }
//! }
//!
//! let model = Spring { kn: 1e6 };
//! let mut state = SpringState::default();
//! let geometry = ContactGeometry::balls(1e-3, 1e-3).with_gap(-1e-6);
//! let input = StepInput::new(geometry, Vector3::new(-1e-6, 0.0, 0.0), Vector3::zeros(), 1e-6);
//! let out = model.step(&mut state, &input, &());
//! assert!((out.force.x + 1.0).abs() < 1e-12); // 1 N of compression
//! ```

pub mod energy;
pub mod error;
pub mod frame;
pub mod geometry;
pub mod method;
pub mod model;
pub mod property;
pub mod requirements;
pub mod step;
pub mod stiffness;
pub mod textspan;

pub use energy::Energies;
pub use error::ContactError;
pub use frame::ContactFrame;
pub use geometry::{ContactEnds, ContactGeometry};
pub use method::{GapInterval, Method};
pub use model::{BondStatus, ContactModel};
pub use property::{
    Access, PropertySpec, PropertyValue, integer_in, known_names, scalar_in, scalar_or_infinity,
};
pub use requirements::Requirements;
pub use step::{ContactResponse, Events, StepInput};
pub use stiffness::{EffectiveStiffness, dashpot_corrected};
