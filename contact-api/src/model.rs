//! The `ContactModel` trait: the one contract every model, built-in or user-written, fulfils.

use crate::{
    ContactError, ContactGeometry, ContactResponse, EffectiveStiffness, Energies, Method,
    PropertySpec, PropertyValue, Requirements, StepInput,
};
use serde::{Serialize, de::DeserializeOwned};
use std::fmt::Debug;

/// Bond status of a contact, common to every model (models with no bond report `Unbonded`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum BondStatus {
    /// Never bonded, or unbonded by a method.
    Unbonded,
    /// Bonded and intact.
    Bonded,
    /// Bonded, past the tensile peak, on the softening envelope.
    Softening,
    /// Bonded, past the shear peak, sliding on a weakening cohesion.
    Sliding,
    /// The bond broke in tension; the contact now follows the unbonded law.
    BrokenTension,
    /// The bond broke in shear; the contact now follows the unbonded law.
    BrokenShear,
}

impl BondStatus {
    /// True while a bond carries load (bonded, softening or sliding).
    pub fn is_bonded(self) -> bool {
        matches!(
            self,
            BondStatus::Bonded | BondStatus::Softening | BondStatus::Sliding
        )
    }

    /// Short label for reports.
    pub fn label(self) -> &'static str {
        match self {
            BondStatus::Unbonded => "unbonded",
            BondStatus::Bonded => "bonded",
            BondStatus::Softening => "softening",
            BondStatus::Sliding => "sliding",
            BondStatus::BrokenTension => "broken_tension",
            BondStatus::BrokenShear => "broken_shear",
        }
    }
}

/// A contact model: typed parameters (the implementing value itself), per-contact state, and
/// one law.
///
/// * The value of the implementing type **is** the parameter set of one contact (stiffnesses,
///   strengths, modes). It is plain data with serde, so scenes and checkpoints store it;
///   `Default` gives PFC's defaults.
/// * [`ContactModel::State`] is the history of one contact (stored forces, damage, flags,
///   energies). A fresh contact starts from `State::default()`.
/// * [`ContactModel::step`] is the law. It never allocates and never fails: parameters are
///   checked once, by [`ContactModel::validate`], when they are set.
/// * [`ContactModel::Context`] carries extra per-step input for models that need it (the
///   spring network's block stresses); models that need none use `()`.
///
/// Conventions (docs/conventions.md §1–3): tension positive; contact frame `(n, t1, t2)` with `n` from end
/// 1 to end 2; forces reported on end 1; the kernel transports the frame, so stored shear
/// forces and moments (kept in frame components) turn with it.
pub trait ContactModel:
    Clone + Debug + Default + Send + Sync + Serialize + DeserializeOwned + PartialEq + 'static
{
    /// Per-contact history.
    type State: Clone + Debug + Default + PartialEq + Send + Sync + Serialize + DeserializeOwned;
    /// Extra per-step input (a typed hook, not a bag); `()` for most models.
    type Context: Default + Sync;

    /// Model name as used by scenes and the CLI, e.g. `"linear"`.
    const NAME: &'static str;

    /// One-paragraph description for `bondlab models`.
    fn description() -> &'static str;

    /// The property table (names, units, defaults, ranges).
    fn properties() -> &'static [PropertySpec];

    /// Sets a writable property by name, checking its range.
    fn set_property(&mut self, name: &str, value: &PropertyValue) -> Result<(), ContactError>;

    /// Reads a property (writable or reported) by name; reported ones may depend on the state
    /// and the geometry (e.g. a bond stress or the cross-section area).
    fn property(
        &self,
        state: &Self::State,
        geometry: &ContactGeometry,
        name: &str,
    ) -> Result<PropertyValue, ContactError>;

    /// Checks the whole parameter set (including combinations, e.g. a table's order).
    fn validate(&self) -> Result<(), ContactError>;

    /// Applies a method (deformability, bond, …) to one contact.
    fn apply_method(
        &mut self,
        state: &mut Self::State,
        geometry: &ContactGeometry,
        method: &Method,
    ) -> Result<(), ContactError>;

    /// One step of the law. See [`StepInput`] and [`ContactResponse`] for the frame and signs.
    fn step(
        &self,
        state: &mut Self::State,
        input: &StepInput,
        context: &Self::Context,
    ) -> ContactResponse;

    /// Stiffness for the stable timestep, dashpot-corrected.
    fn effective_stiffness(
        &self,
        state: &Self::State,
        geometry: &ContactGeometry,
    ) -> EffectiveStiffness;

    /// Stored and dissipated energies.
    fn energies(&self, state: &Self::State) -> Energies;

    /// Bond status (models without bonds always return `Unbonded`).
    fn bond_status(&self, state: &Self::State) -> BondStatus;

    /// The area over which the contact transmits stress (m²), if it has one; point-contact laws
    /// (linear) return `None` unless a user area is set.
    fn area(&self, geometry: &ContactGeometry) -> Option<f64>;

    /// The last force and moment the law returned, without stepping (for reports and for the
    /// kernel after a restore).
    fn current_response(&self, state: &Self::State) -> ContactResponse;

    /// What [`ContactModel::step`] reads and returns with these parameters (see
    /// [`Requirements`]): a driver computes no input the law does not read. The default
    /// declares everything, which is always correct; a model that declares less must honour
    /// it bit for bit (the conformance suite checks it with the undeclared inputs poisoned).
    fn requirements(&self) -> Requirements {
        Requirements::ALL
    }

    /// Whether a contact at this gap needs the law evaluated at all (PFC's activity distance:
    /// `gap <= rgap`, or bonded). Inactive contacts carry no force.
    fn is_active(&self, state: &Self::State, geometry: &ContactGeometry) -> bool;
}
