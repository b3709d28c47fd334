//! What a run hands back: per-contact histories, per-step extremes, breakage.

use crate::record::Record;
use contact_api::{BondStatus, ContactGeometry, ContactModel};

/// How a bond failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailureMode {
    /// Broke in tension.
    Tension,
    /// Broke in shear.
    Shear,
}

impl FailureMode {
    /// Label for reports.
    pub fn label(self) -> &'static str {
        match self {
            FailureMode::Tension => "tension",
            FailureMode::Shear => "shear",
        }
    }
}

/// An extreme normal force and where it happened (checked every step, not only at records).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extreme {
    /// The force (N, tension positive).
    pub force: f64,
    /// The normal stress at that step (Pa), if the model has an area.
    pub stress: Option<f64>,
    /// Step number.
    pub step: u64,
    /// Accumulated normal displacement at that step (m, opening positive).
    pub normal_displacement: f64,
}

/// When and how a bond broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Breakage {
    /// Step at which it broke.
    pub step: u64,
    /// Mode.
    pub mode: FailureMode,
    /// Accumulated normal displacement then (m).
    pub normal_displacement: f64,
    /// Accumulated shear displacement magnitude then (m).
    pub shear_displacement: f64,
}

/// Per-step extremes of one contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Peaks {
    /// Largest tensile normal force (> 0), if any.
    pub tension: Option<Extreme>,
    /// Largest compressive normal force (< 0, most negative), if any.
    pub compression: Option<Extreme>,
    /// Largest shear force magnitude (N), if non-zero, and its step.
    pub shear: Option<(f64, u64)>,
    /// The first breakage, if the bond broke.
    pub breakage: Option<Breakage>,
}

/// The recorded history of one contact.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactHistory {
    /// Contact label.
    pub label: String,
    /// Model name (`M::NAME`).
    pub model: &'static str,
    /// Bond status after the start-up methods.
    pub initial_status: BondStatus,
    /// Records, in step order.
    pub records: Vec<Record>,
    /// Extremes over every step.
    pub peaks: Peaks,
    /// Steps this contact was driven.
    pub steps: u64,
}

/// A finished contact: its history plus the final parameters and state, for further checks.
#[derive(Debug, Clone)]
pub struct FinishedContact<M: ContactModel> {
    /// Recorded history.
    pub history: ContactHistory,
    /// Parameters after the start-up methods.
    pub model: M,
    /// Final state.
    pub state: M::State,
    /// Final geometry.
    pub geometry: ContactGeometry,
}

/// Result of [`crate::driver::run`].
#[derive(Debug, Clone)]
pub struct Run<M: ContactModel> {
    /// One entry per contact, in setup order.
    pub contacts: Vec<FinishedContact<M>>,
    /// The timestep used (s).
    pub dt: f64,
    /// Total steps taken (the longest contact).
    pub steps: u64,
}

impl<M: ContactModel> Run<M> {
    /// The histories alone, for reports.
    pub fn histories(&self) -> Vec<ContactHistory> {
        self.contacts.iter().map(|c| c.history.clone()).collect()
    }
}
