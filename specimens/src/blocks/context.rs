//! What a contact model needs from the blocks besides the relative motion: its
//! [`ContactModel::Context`], built from the two blocks' stresses.

use contact_api::{ContactFrame, ContactGeometry, ContactModel};
use nalgebra::{Matrix3, Vector3};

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

    /// Preloads a **bonded** contact so that the total force it reports on end 1 is `total`
    /// (N, contact-frame components, tension positive) while its context is `ctx`: the model's
    /// stored spring force becomes `total` minus whatever the model adds from the context (the
    /// spring network's Poisson force). Used to start a specimen in equilibrium under an
    /// initial stress ([`super::prestress`]). Returns `false` (state untouched) when the model
    /// cannot be preloaded or the contact is not bonded.
    fn preload(
        &self,
        state: &mut Self::State,
        geometry: &ContactGeometry,
        total: &Vector3<f64>,
        ctx: &Self::Context,
    ) -> bool;
}

impl BlockModel for models::SoftBond {
    #[inline]
    fn block_context(_: &ContactFrame, _: &Matrix3<f64>, _: &Matrix3<f64>) {}

    /// The spring force is the whole force (no context term).
    fn preload(
        &self,
        state: &mut models::SoftBondState,
        _: &ContactGeometry,
        total: &Vector3<f64>,
        _: &(),
    ) -> bool {
        if !self.bond_status(state).is_bonded() {
            return false;
        }
        state.force = *total;
        state.active = true;
        true
    }
}

impl BlockModel for models::Linear {
    #[inline]
    fn block_context(_: &ContactFrame, _: &Matrix3<f64>, _: &Matrix3<f64>) {}

    /// Not supported: the linear law has no bonds (an initial stress could not carry tension).
    fn preload(
        &self,
        _: &mut models::LinearState,
        _: &ContactGeometry,
        _: &Vector3<f64>,
        _: &(),
    ) -> bool {
        false
    }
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

    /// Spring force `total − F_P` with the Poisson force `F_P = ν·((tr σ̄)·I − σ̄)·n·A` of
    /// `ctx` (zero when `sn_pois = 0`), and the Poisson force stored as the model would store
    /// it, so the contact's total force is `total`.
    fn preload(
        &self,
        state: &mut models::SpringNetworkState,
        geometry: &ContactGeometry,
        total: &Vector3<f64>,
        ctx: &models::PoissonInput,
    ) -> bool {
        if !state.is_bonded() {
            return false;
        }
        let fp = if self.pois > 0.0 {
            ctx.force(self.pois, self.section(geometry).area, self.non_diag)
        } else {
            Vector3::zeros()
        };
        state.force = total - fp;
        state.pois_force = fp;
        state.active = true;
        true
    }
}
