//! Bond cross-sections: the disk over which area-based springs are spread.

use contact_api::ContactEnds;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A circular cross-section of radius `radius` in the contact plane. `Default` is the empty
/// section (all zero).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BondSection {
    /// Radius R̄ (m).
    pub radius: f64,
    /// Area `A = πR̄²` (m²).
    pub area: f64,
    /// Second moment about a diameter `I = πR̄⁴/4` (m⁴).
    pub inertia: f64,
    /// Polar moment `J = πR̄⁴/2` (m⁴).
    pub polar: f64,
}

impl BondSection {
    /// Disk of radius `r`.
    pub fn disk(r: f64) -> Self {
        let r2 = r * r;
        BondSection {
            radius: r,
            area: PI * r2,
            inertia: PI * r2 * r2 / 4.0,
            polar: PI * r2 * r2 / 2.0,
        }
    }

    /// Section of a contact: `R̄ = λ·min(R1,R2)` for two balls, `λ·R_ball` against a facet, the
    /// equal-area disk `√(A/π)` for faces; a positive `user_area` overrides all of them.
    pub fn of(ends: &ContactEnds, rmul: f64, user_area: f64) -> Self {
        if user_area > 0.0 {
            return Self::disk((user_area / PI).sqrt());
        }
        match *ends {
            ContactEnds::Faces { area, .. } => {
                let mut s = Self::disk((area / PI).sqrt());
                s.area = area;
                s
            }
            _ => Self::disk(rmul * ends.min_radius()),
        }
    }
}
