//! One step of the contact law: what goes in, what comes out.

use crate::geometry::ContactGeometry;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Everything the law needs for one step, besides the model's own parameters and state.
///
/// All vectors are in contact-frame components `(n, t1, t2)` (see [`crate::ContactFrame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInput {
    /// Geometry at the end of the step (gap already includes `du.x`).
    pub geometry: ContactGeometry,
    /// Relative translation of end 2 with respect to end 1 at the contact point over the step (m):
    /// `du.x > 0` opens the contact, `du.y`, `du.z` are shear increments.
    pub du: Vector3<f64>,
    /// Relative rotation of end 2 with respect to end 1 over the step (rad): `dtheta.x` is the
    /// twist about `n`, `dtheta.y`, `dtheta.z` the bending rotation about `t1`, `t2`.
    pub dtheta: Vector3<f64>,
    /// Inertial mass of the pair (kg): `m1·m2/(m1+m2)` for two bodies, `m_ball` against a wall.
    /// Used only by dashpots.
    pub inertial_mass: f64,
    /// Timestep (s), > 0.
    pub dt: f64,
    /// When true, every non-linear limit (slip, bond failure, softening) is suspended: the
    /// "solve elastic" switch of PFC.
    pub elastic_only: bool,
    /// When false, the law may skip its dissipation bookkeeping (the running totals of
    /// [`crate::Energies`]): PFC's `model energy off`, the assembly's default unless a scene
    /// asks for energies. Forces, moments, events and every other part of the state must be
    /// bit-identical either way (the conformance suite checks it). The harness keeps it on.
    pub energies: bool,
}

impl StepInput {
    /// A step with the given increments, unit inertial mass and failure allowed.
    pub fn new(geometry: ContactGeometry, du: Vector3<f64>, dtheta: Vector3<f64>, dt: f64) -> Self {
        StepInput {
            geometry,
            du,
            dtheta,
            inertial_mass: 1.0,
            dt,
            elastic_only: false,
            energies: true,
        }
    }
}

/// Events a step may raise; a small bit set (no allocation).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Events(pub u8);

impl Events {
    /// The bond failed in tension (brittle, or softening reached its cut).
    pub const BOND_BROKE_TENSION: Events = Events(1);
    /// The bond failed in shear.
    pub const BOND_BROKE_SHEAR: Events = Events(2);
    /// Frictional sliding started this step.
    pub const SLIP_STARTED: Events = Events(4);
    /// Frictional sliding stopped this step.
    pub const SLIP_STOPPED: Events = Events(8);
    /// A bond passed its tensile strength and entered softening (or slip weakening).
    pub const SOFTENING_STARTED: Events = Events(16);
    /// The contact became active (touched, or was bonded) this step.
    pub const ACTIVATED: Events = Events(32);

    /// No event.
    pub const NONE: Events = Events(0);

    /// True when every bit of `other` is set.
    #[inline]
    pub fn contains(self, other: Events) -> bool {
        self.0 & other.0 == other.0 && other.0 != 0
    }

    /// Sets the bits of `other`.
    #[inline]
    pub fn insert(&mut self, other: Events) {
        self.0 |= other.0;
    }

    /// True when no bit is set.
    #[inline]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True when the bond broke this step (either mode).
    #[inline]
    pub fn bond_broke(self) -> bool {
        self.0 & (Self::BOND_BROKE_TENSION.0 | Self::BOND_BROKE_SHEAR.0) != 0
    }

    /// Names of the set events, for reports.
    pub fn names(self) -> Vec<&'static str> {
        let table = [
            (Self::BOND_BROKE_TENSION, "bond_broke_tension"),
            (Self::BOND_BROKE_SHEAR, "bond_broke_shear"),
            (Self::SLIP_STARTED, "slip_started"),
            (Self::SLIP_STOPPED, "slip_stopped"),
            (Self::SOFTENING_STARTED, "softening_started"),
            (Self::ACTIVATED, "activated"),
        ];
        table
            .iter()
            .filter(|(e, _)| self.contains(*e))
            .map(|(_, n)| *n)
            .collect()
    }
}

impl std::ops::BitOr for Events {
    type Output = Events;
    fn bitor(self, rhs: Events) -> Events {
        Events(self.0 | rhs.0)
    }
}

/// What one step of the law returns.
///
/// Sign convention (docs/conventions.md §3): `force` is the force **on end 1** exerted by end 2, in
/// contact-frame components, so `force.x > 0` is **tension** and `force.x < 0` compression.
/// End 2 receives `-force`. `moment` is the internal moment on end 1 (twist about `n`, bending
/// about `t1`, `t2`); end 2 receives `-moment`. The kernel adds the lever-arm torques of the force
/// about each body's centre itself.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactResponse {
    /// Total contact force on end 1 (N), contact frame, tension positive.
    pub force: Vector3<f64>,
    /// Internal moment on end 1 (N·m), contact frame `(twist, bend t1, bend t2)`.
    pub moment: Vector3<f64>,
    /// Whether the contact carries load this step (touching, or bonded).
    pub active: bool,
    /// Events raised this step.
    pub events: Events,
}
