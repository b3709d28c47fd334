//! What a contact model needs from the blocks besides the relative motion: its
//! [`ContactModel::Context`], built from the two blocks' stresses.

use contact_api::{ContactFrame, ContactModel};
use nalgebra::Matrix3;

/// A contact model the block engine can drive: it says how to build its per-step context from
/// the two blocks' stresses (previous step, global components, Pa, tension positive).
pub trait BlockModel: ContactModel {
    /// The context for one contact with frame `frame` between blocks whose stresses are
    /// `stress1` (end 1) and `stress2` (end 2).
    fn block_context(
        frame: &ContactFrame,
        stress1: &Matrix3<f64>,
        stress2: &Matrix3<f64>,
    ) -> Self::Context;

    /// Whether the model reads block stresses at all (if not, the engine may skip nothing but
    /// the context; block stress is always accumulated for reports).
    const USES_BLOCK_STRESS: bool;
}

impl BlockModel for models::SoftBond {
    const USES_BLOCK_STRESS: bool = false;
    #[inline]
    fn block_context(_: &ContactFrame, _: &Matrix3<f64>, _: &Matrix3<f64>) {}
}

impl BlockModel for models::Linear {
    const USES_BLOCK_STRESS: bool = false;
    #[inline]
    fn block_context(_: &ContactFrame, _: &Matrix3<f64>, _: &Matrix3<f64>) {}
}

impl BlockModel for models::SpringNetwork {
    const USES_BLOCK_STRESS: bool = true;
    /// The mean of the two blocks' stresses, rotated into the contact frame.
    #[inline]
    fn block_context(
        frame: &ContactFrame,
        stress1: &Matrix3<f64>,
        stress2: &Matrix3<f64>,
    ) -> models::PoissonInput {
        models::PoissonInput::from_global(frame, stress1, stress2)
    }
}
