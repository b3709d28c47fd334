//! What a contact model needs from the blocks besides the relative motion: its
//! [`ContactModel::Context`], built from the two blocks' stresses.

use contact_api::{ContactFrame, ContactModel};
use nalgebra::Matrix3;

/// A contact model the block engine can drive: it says how to build its per-step context from
/// the two blocks' stresses (previous step, global components, Pa, tension positive). Block
/// stress is accumulated every step whatever the model (it is cheap next to the model step and
/// reports use it); models with `Context = ()` ignore it.
pub trait BlockModel: ContactModel {
    /// The context for one contact with frame `frame` between blocks whose stresses are
    /// `stress1` (end 1) and `stress2` (end 2).
    fn block_context(
        frame: &ContactFrame,
        stress1: &Matrix3<f64>,
        stress2: &Matrix3<f64>,
    ) -> Self::Context;
}

impl BlockModel for models::SoftBond {
    #[inline]
    fn block_context(_: &ContactFrame, _: &Matrix3<f64>, _: &Matrix3<f64>) {}
}

impl BlockModel for models::Linear {
    #[inline]
    fn block_context(_: &ContactFrame, _: &Matrix3<f64>, _: &Matrix3<f64>) {}
}

impl BlockModel for models::SpringNetwork {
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
