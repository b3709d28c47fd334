//! Per-contact history of a soft-bond contact and its bond-state codes.

use contact_api::{BondStatus, Energies};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::common::{BondSection, SlipFlags};

/// Bond state of one soft-bond contact; [`BondState::code`] is the `sb_state` integer.
///
/// | code | state | law |
/// |---|---|---|
/// | 0 | [`BondState::Unbonded`]: never bonded, or unbonded by `Method::Unbond` | unbonded |
/// | 1 | [`BondState::BrokenTension`]: broke in tension (brittle, or softened to the cut) | unbonded |
/// | 2 | [`BondState::BrokenShear`]: broke in shear | unbonded |
/// | 3 | [`BondState::Bonded`]: intact, elastic | bonded |
/// | 4 | [`BondState::Softening`]: past the tensile peak, on the softening envelope | bonded |
///
/// Codes 0–3 are the ones PFC's parallel bond uses for `pb_state`; 4 is bondlab's (PFC's own
/// soft-bond codes are undocumented).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BondState {
    /// 0: never bonded, or unbonded by a method.
    #[default]
    Unbonded,
    /// 1: the bond broke in tension.
    BrokenTension,
    /// 2: the bond broke in shear.
    BrokenShear,
    /// 3: bonded and intact.
    Bonded,
    /// 4: bonded, softening in tension.
    Softening,
}

impl BondState {
    /// The `sb_state` integer (see the table on [`BondState`]).
    pub fn code(self) -> i64 {
        match self {
            BondState::Unbonded => 0,
            BondState::BrokenTension => 1,
            BondState::BrokenShear => 2,
            BondState::Bonded => 3,
            BondState::Softening => 4,
        }
    }

    /// True while the bond carries load (codes 3 and 4).
    #[inline]
    pub fn is_bonded(self) -> bool {
        matches!(self, BondState::Bonded | BondState::Softening)
    }

    /// The model-independent status.
    pub fn status(self) -> BondStatus {
        match self {
            BondState::Unbonded => BondStatus::Unbonded,
            BondState::BrokenTension => BondStatus::BrokenTension,
            BondState::BrokenShear => BondStatus::BrokenShear,
            BondState::Bonded => BondStatus::Bonded,
            BondState::Softening => BondStatus::Softening,
        }
    }
}

/// History of one soft-bond contact.
///
/// Forces and moments are on end 1, in contact-frame components, tension positive:
/// `force = (Fn, Fs1, Fs2)` (N), `moment = (Mt, Mb1, Mb2)` (N·m; twist about `n`, bending about
/// `t1`, `t2`). They are the spring parts only; the dashpot force is kept apart.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SoftBondState {
    /// Spring force on end 1 (N), contact frame, tension positive.
    pub force: Vector3<f64>,
    /// Spring moment on end 1 (N·m): `(twist, bend t1, bend t2)`.
    pub moment: Vector3<f64>,
    /// Dashpot force on end 1 (N), contact frame.
    pub dashpot_force: Vector3<f64>,
    /// Bond state (`sb_state`).
    pub bond: BondState,
    /// Elongation past the tensile peak at the critical periphery point (m); meaningful while
    /// softening. Decreases on unloading.
    pub soft_elongation: f64,
    /// Largest `soft_elongation` reached (m): the envelope point the bond sits at or below,
    /// `σ_env(e_max) = σc − (kn/ζ)·e_max` is its current tensile strength.
    pub soft_elongation_max: f64,
    /// Which unbonded friction limits were active in the last step (`sb_slip`, `sb_slipb`,
    /// `sb_slipt`); all false while bonded.
    pub slip: SlipFlags,
    /// True when the contact was active at the end of the last step.
    pub active: bool,
    /// Cross-section of the last step (R̄, A, I, J), kept so that the energies can be evaluated
    /// without the geometry.
    pub section: BondSection,
    /// Accumulated dissipation; the `strain` field is unused (see `SoftBond::energies`).
    pub dissipated: Energies,
}
