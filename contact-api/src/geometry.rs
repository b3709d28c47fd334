//! What a model is told about the shape of a contact.

use serde::{Deserialize, Serialize};

/// The two ends of a contact, as far as a contact law needs to know them.
///
/// Lengths in metres, areas in square metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ContactEnds {
    /// Two balls of radii `r1`, `r2` (m), both > 0.
    BallBall {
        /// Radius of end 1 (m).
        r1: f64,
        /// Radius of end 2 (m).
        r2: f64,
    },
    /// A ball of radius `r` (m) against a planar wall facet (end 2, zero curvature).
    BallFacet {
        /// Ball radius (m).
        r: f64,
    },
    /// Two faces in contact over a known area (rigid blocks sharing a face).
    Faces {
        /// Contact area (m²), > 0.
        area: f64,
        /// Lattice length `h` (m): distance between the two blocks' reference points (seeds or
        /// centroids) projected on the normal. Used by stiffness-from-modulus methods.
        length: f64,
    },
}

impl ContactEnds {
    /// Curvature radius used by point-contact laws: `min(r1, r2)` for two balls, the ball radius
    /// against a facet, and the equal-area disk radius `√(A/π)` for faces (m).
    pub fn min_radius(&self) -> f64 {
        match *self {
            ContactEnds::BallBall { r1, r2 } => r1.min(r2),
            ContactEnds::BallFacet { r } => r,
            ContactEnds::Faces { area, .. } => (area / std::f64::consts::PI).sqrt(),
        }
    }

    /// The deformability length `L` (m): `r1 + r2` for two balls, `r` against a facet, and the
    /// lattice length `h` for faces.
    pub fn deformability_length(&self) -> f64 {
        match *self {
            ContactEnds::BallBall { r1, r2 } => r1 + r2,
            ContactEnds::BallFacet { r } => r,
            ContactEnds::Faces { length, .. } => length,
        }
    }

    /// True when every length is finite and positive.
    pub fn is_valid(&self) -> bool {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        match *self {
            ContactEnds::BallBall { r1, r2 } => ok(r1) && ok(r2),
            ContactEnds::BallFacet { r } => ok(r),
            ContactEnds::Faces { area, length } => ok(area) && ok(length),
        }
    }
}

/// The geometric state of a contact at the end of the current step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactGeometry {
    /// Contact gap `g_c` (m): signed surface separation, negative when the ends overlap.
    pub gap: f64,
    /// The ends (radii or face area).
    pub ends: ContactEnds,
}

impl ContactGeometry {
    /// Two touching balls (gap 0).
    pub fn balls(r1: f64, r2: f64) -> Self {
        ContactGeometry {
            gap: 0.0,
            ends: ContactEnds::BallBall { r1, r2 },
        }
    }

    /// A ball touching a facet (gap 0).
    pub fn ball_facet(r: f64) -> Self {
        ContactGeometry {
            gap: 0.0,
            ends: ContactEnds::BallFacet { r },
        }
    }

    /// Two faces of area `area` touching, with lattice length `length` (gap 0).
    pub fn faces(area: f64, length: f64) -> Self {
        ContactGeometry {
            gap: 0.0,
            ends: ContactEnds::Faces { area, length },
        }
    }

    /// Same geometry at another gap.
    pub fn with_gap(mut self, gap: f64) -> Self {
        self.gap = gap;
        self
    }
}
