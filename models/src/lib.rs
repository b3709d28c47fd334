//! # models — bondlab's reference contact models
//!
//! * [`linear`]: PFC's linear law (springs with Coulomb slip, dashpots, deformability).
//! * [`softbond`]: PFC's soft-bond law (area-based springs with force and moment, tensile
//!   softening, Mohr–Coulomb shear strength, friction-limited unbonded law).
//! * [`springnetwork`]: the rigid-body spring network (RBSN) with the Poisson correction,
//!   tension softening, slip weakening and healing.
//!
//! Each model implements [`contact_api::ContactModel`]; its value is the parameter set of one
//! contact and its `State` the history. The small parts every law shares (dashpots, Coulomb
//! limits, bond cross-sections, property helpers) live in [`common`], so a new model is composed
//! of them rather than rewriting them.

pub mod common;
pub mod linear;
pub mod registry;
pub mod softbond;
pub mod springnetwork;

pub use linear::{Linear, LinearDissipation, LinearState, NormalUpdate};
pub use registry::{
    Builtins, EachModel, ModelInfo, ModelSet, ModelVisitor, NoModels, RegistryError, UnknownModel,
    With, builtin, catalog,
};
pub use softbond::{BondState, FrictionAngle, SoftBond, SoftBondState};
pub use springnetwork::{PoissonInput, SpringNetwork, SpringNetworkState};
