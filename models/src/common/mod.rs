//! Parts shared by the reference models.

pub mod activation;
pub mod dashpot;
pub mod friction;
pub mod props;
pub mod section;
pub mod table;
pub mod unbonded;

pub use dashpot::{Dashpot, DashpotMode};
pub use friction::{cap_vector, slip_work};
pub use section::BondSection;
pub use table::MultiplierCurve;
pub use unbonded::{FrictionLimits, MomentLimitLaw, SectionStiffness, SlipFlags};
