//! Errors of the assembly solver. Every fallible public function returns [`Result`].

use contact_api::ContactError;
use thiserror::Error;

/// Everything that can go wrong while building or running an assembly.
#[derive(Debug, Error)]
pub enum SpecimenError {
    /// A parameter outside its allowed range, NaN, or inconsistent with another one.
    #[error("invalid {what}: {value} (allowed: {allowed})")]
    InvalidInput {
        /// What the value is (e.g. `ball radius`, `damping`).
        what: String,
        /// The offending value, as text.
        value: String,
        /// The allowed range or kind.
        allowed: String,
    },
    /// A periodic axis too short for the minimum-image convention at the current search distance.
    #[error(
        "periodic axis {axis} is {length:.6e} m long, which is not more than twice the contact search distance {cutoff:.6e} m; enlarge the domain or reduce the skin/proximity"
    )]
    DomainTooSmall {
        /// Axis index (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Current box length on that axis (m).
        length: f64,
        /// Largest search distance `r_i + r_j + skin + proximity` (m).
        cutoff: f64,
    },
    /// The automatic timestep has no stiffness to work from.
    #[error(
        "automatic timestep undefined: no contact has stiffness yet; set a fixed timestep (Timestep::Fixed)"
    )]
    NoTimestep,
    /// A contact model rejected a method or property.
    #[error("contact model: {0}")]
    Contact(#[from] ContactError),
    /// A checkpoint that cannot be read back (wrong magic, version, model or corrupt data).
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// File path.
        path: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A file-system error, with the path involved.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The state became non-finite (NaN or infinite velocity or position).
    #[error(
        "the state became non-finite at cycle {cycle} (ball {ball}); the timestep is probably too large"
    )]
    NonFinite {
        /// Cycle count when detected.
        cycle: u64,
        /// First offending ball.
        ball: usize,
    },
    /// The divergence guard stopped a run ([`crate::guard`]): the state became non-finite,
    /// or its kinetic energy outgrew the energy budget of the run.
    #[error(
        "the run diverged at cycle {cycle} (timestep {timestep:.3e} s), at {at}: {why}; most likely at fault: {knob}. The state was not saved: the checkpoints on disk are those of the last good step"
    )]
    Diverged {
        /// Cycle count when detected.
        cycle: u64,
        /// The ball or contact at fault (e.g. `ball 17 (velocity not finite)`).
        at: String,
        /// The timestep of the cycle (s).
        timestep: f64,
        /// What the guard saw.
        why: String,
        /// The setting most likely at fault, and what to do about it.
        knob: String,
    },
    /// A thread pool could not be built.
    #[error("thread pool: {0}")]
    ThreadPool(String),
    /// The caller asked the work to stop ([`crate::scene::Observer::stop_requested`]) before
    /// it finished: nothing of it was saved.
    #[error("stopped on request before the end; nothing of this step was saved")]
    Stopped,
}

/// Result alias for the crate.
pub type Result<T> = std::result::Result<T, SpecimenError>;

/// Shorthand for [`SpecimenError::InvalidInput`].
pub(crate) fn invalid(what: &str, value: impl std::fmt::Display, allowed: &str) -> SpecimenError {
    SpecimenError::InvalidInput {
        what: what.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// Checks that `x` is finite and in `[lo, hi]`.
pub(crate) fn check_range(what: &str, x: f64, lo: f64, hi: f64, allowed: &str) -> Result<f64> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(x)
    } else {
        Err(invalid(what, x, allowed))
    }
}
