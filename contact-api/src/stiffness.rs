//! Effective stiffness reported to the timestep logic.

use serde::{Deserialize, Serialize};

/// Stiffness a contact adds to each of its two bodies, for the critical-timestep estimate.
///
/// Translational values in N/m, rotational values in N·m/rad. Dashpot corrections
/// (`k/(√(1+β²)−β)²`) are already applied by the model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EffectiveStiffness {
    /// Normal translational stiffness (N/m).
    pub normal: f64,
    /// Shear translational stiffness (N/m).
    pub shear: f64,
    /// Twisting stiffness about the normal (N·m/rad).
    pub twist: f64,
    /// Bending stiffness about each shear axis (N·m/rad).
    pub bend: f64,
}

/// Timestep reduction of a damped spring: `k_eff = k/(√(1+β²) − β)²`, β the critical-damping ratio.
#[inline]
pub fn dashpot_corrected(k: f64, beta: f64) -> f64 {
    if beta <= 0.0 {
        return k;
    }
    let d = (1.0 + beta * beta).sqrt() - beta;
    k / (d * d)
}
