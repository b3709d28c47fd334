//! Methods: operations that turn engineering inputs into parameters, or change bond status.

use serde::{Deserialize, Serialize};

/// A closed gap interval `[low, high]` (m); `low` may be `-inf`. PFC's `bond gap g` is
/// `[-inf, g]`, `bond gap g1 g2` is `[g1, g2]`, and the default is `[-inf, 0]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GapInterval {
    /// Lower bound (m), may be `-inf`.
    pub low: f64,
    /// Upper bound (m).
    pub high: f64,
}

impl GapInterval {
    /// `(-inf, high]`.
    pub fn up_to(high: f64) -> Self {
        GapInterval {
            low: f64::NEG_INFINITY,
            high,
        }
    }

    /// True when `gap` lies in the interval.
    pub fn contains(&self, gap: f64) -> bool {
        gap >= self.low && gap <= self.high
    }
}

impl Default for GapInterval {
    fn default() -> Self {
        GapInterval::up_to(0.0)
    }
}

/// A method call on one contact. Models return
/// [`crate::ContactError::UnsupportedMethod`] for the ones they do not implement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Method {
    /// Stiffness from an effective modulus `emod` (Pa) and a stiffness ratio `kratio = kn/ks`
    /// (PFC `deformability emod E* kratio κ*`). Linear: `kn = E*·π·r²/L` (N/m);
    /// soft-bond: `kn = E*/L` (Pa/m).
    Deformability {
        /// Effective modulus E* (Pa), > 0.
        emod: f64,
        /// κ* = kn/ks, ≥ 0 (0 means ks = 0).
        kratio: f64,
    },
    /// Lattice stiffness for a target Young's modulus `emod` (Pa) and Poisson's ratio
    /// `poisson` (spring network `compute-stiffness`).
    ComputeStiffness {
        /// Young's modulus E (Pa), > 0.
        emod: f64,
        /// Poisson's ratio ν, in [0, 0.5).
        poisson: f64,
    },
    /// Explicit per-area stiffness `kn` (Pa/m) and ratio `kratio` (spring network
    /// `assign-stiffness`, no Poisson correction).
    AssignStiffness {
        /// Normal stiffness per unit area (Pa/m), ≥ 0.
        kn: f64,
        /// kn/ks, > 0.
        kratio: f64,
    },
    /// Bond the contact if its current gap lies in `gap`; starts stress-free.
    Bond {
        /// Gap interval (m).
        gap: GapInterval,
    },
    /// Remove the bond if the current gap lies in `gap`.
    Unbond {
        /// Gap interval (m).
        gap: GapInterval,
    },
    /// Freeze the current contact area into `user_area`.
    FreezeArea,
}

impl Method {
    /// PFC-style method name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Deformability { .. } => "deformability",
            Method::ComputeStiffness { .. } => "compute-stiffness",
            Method::AssignStiffness { .. } => "assign-stiffness",
            Method::Bond { .. } => "bond",
            Method::Unbond { .. } => "unbond",
            Method::FreezeArea => "area",
        }
    }
}
