//! Oriented planes `n·x = d` with unit normal `n`.

use nalgebra::{Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{GeoResult, GeometryError};

/// An oriented plane `{x : n·x = d}` with unit normal `n` (dimensionless) and offset `d` (m).
///
/// The half-space `n·x ≤ d` is the plane's *inside*: a face's plane has `n` pointing out of the
/// polyhedron, and clipping by a plane keeps the inside.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal, pointing to the outside half-space.
    pub normal: Unit<Vector3<f64>>,
    /// Offset `d` (m): `n·x = d` on the plane.
    pub offset: f64,
}

impl Plane {
    /// The plane `normal·x = offset`, where `normal` need not be unit (both are rescaled).
    ///
    /// Errors if the normal is zero or anything is not finite.
    pub fn new(normal: Vector3<f64>, offset: f64) -> GeoResult<Plane> {
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0 && offset.is_finite()) {
            return Err(GeometryError::InvalidInput(format!(
                "plane normal {normal:?} / offset {offset} must be finite with a non-zero normal"
            )));
        }
        Ok(Plane {
            normal: Unit::new_unchecked(normal / len),
            offset: offset / len,
        })
    }

    /// The plane through `point` with outward normal `normal` (need not be unit).
    pub fn from_point_normal(point: &Point3<f64>, normal: Vector3<f64>) -> GeoResult<Plane> {
        let p = Plane::new(normal, 0.0)?;
        let d = p.normal.dot(&point.coords);
        if !d.is_finite() {
            return Err(GeometryError::InvalidInput(format!(
                "plane point {point:?} not finite"
            )));
        }
        Ok(Plane { offset: d, ..p })
    }

    /// Signed distance of `x` from the plane (m): > 0 outside, < 0 inside.
    pub fn signed_distance(&self, x: &Point3<f64>) -> f64 {
        self.normal.dot(&x.coords) - self.offset
    }

    /// The same plane with the opposite orientation.
    pub fn flipped(&self) -> Plane {
        Plane {
            normal: -self.normal,
            offset: -self.offset,
        }
    }

    /// The plane moved by `offset` (m, a rigid translation).
    pub fn translated(&self, offset: &Vector3<f64>) -> Plane {
        Plane {
            normal: self.normal,
            offset: self.offset + self.normal.dot(offset),
        }
    }
}
