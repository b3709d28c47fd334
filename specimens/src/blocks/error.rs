//! Errors of the rigid-block engine.

use contact_api::ContactError;
use thiserror::Error;

use crate::error::SpecimenError;
use crate::geometry::GeometryError;

/// Everything that can go wrong while building or running a block assembly.
#[derive(Debug, Error)]
pub enum BlockError {
    /// A parameter outside its allowed range, NaN, or inconsistent with another one.
    #[error("invalid {what}: {value} (allowed: {allowed})")]
    InvalidInput {
        /// What the value is.
        what: String,
        /// The offending value, as text.
        value: String,
        /// The allowed range or kind.
        allowed: String,
    },
    /// Geometry generation or queries failed.
    #[error("geometry: {0}")]
    Geometry(#[from] GeometryError),
    /// A contact model rejected a method or property.
    #[error("contact model: {0}")]
    Contact(#[from] ContactError),
    /// An error of the shared assembly machinery (e.g. a file write).
    #[error("{0}")]
    Specimen(#[from] SpecimenError),
    /// A stop was requested (Ctrl-C from Python) before the run finished; what it had not
    /// finished is not written.
    #[error("stopped on request before the run finished")]
    Stopped,
    /// The state became non-finite (NaN or infinite velocity or position).
    #[error(
        "the block state became non-finite at cycle {cycle} (block {block}); the timestep is probably too large"
    )]
    NonFinite {
        /// Cycle count when detected.
        cycle: u64,
        /// First offending block (index).
        block: usize,
    },
    /// The kinetic energy grew past the energy budget (the divergence guard,
    /// [`super::energy`]).
    #[error(
        "the block run diverged at cycle {cycle} (block {block}, timestep {timestep:e}): {why}; \
         likely at fault: the timestep (a fixed one above the stable step, or the automatic or \
         density-scaling safety above 1) or a loading velocity too fast for the contacts"
    )]
    Diverged {
        /// Cycle count when detected.
        cycle: u64,
        /// The fastest block (index).
        block: usize,
        /// Timestep in use (s; 1 under density scaling).
        timestep: f64,
        /// What the guard saw.
        why: String,
    },
    /// No contact has stiffness: neither the automatic timestep nor density scaling can work.
    #[error("no contact stiffness: set a fixed timestep, or give the blocks contacts")]
    NoStiffness,
}

/// Result alias of the block engine.
pub type BlockResult<T> = std::result::Result<T, BlockError>;

/// Shorthand for [`BlockError::InvalidInput`].
pub(crate) fn invalid(what: &str, value: impl std::fmt::Display, allowed: &str) -> BlockError {
    BlockError::InvalidInput {
        what: what.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}
