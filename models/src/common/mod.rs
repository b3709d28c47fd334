//! Parts shared by the reference models.

pub mod dashpot;
pub mod friction;
pub mod props;
pub mod section;

pub use dashpot::{Dashpot, DashpotMode};
pub use friction::{cap_vector, slip_work};
pub use section::BondSection;
