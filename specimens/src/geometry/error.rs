//! Errors of the geometry module.

use std::fmt;

/// What went wrong while building or processing block geometry.
#[derive(Debug, Clone, PartialEq)]
pub enum GeometryError {
    /// An input parameter is out of range or not finite; the message names it.
    InvalidInput(String),
    /// A polyhedron (or a cell) came out empty, or with (near-)zero volume.
    Empty(String),
    /// An I/O error while writing a file (the message includes the path).
    Io(String),
}

impl fmt::Display for GeometryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GeometryError::InvalidInput(m) => write!(f, "invalid geometry input: {m}"),
            GeometryError::Empty(m) => write!(f, "empty geometry: {m}"),
            GeometryError::Io(m) => write!(f, "geometry I/O error: {m}"),
        }
    }
}

impl std::error::Error for GeometryError {}

/// Result alias of the geometry module.
pub type GeoResult<T> = Result<T, GeometryError>;

/// Checks that `x` is finite, else an [`GeometryError::InvalidInput`] naming `what`.
pub(crate) fn finite(x: f64, what: &str) -> GeoResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(GeometryError::InvalidInput(format!(
            "{what} = {x} is not finite"
        )))
    }
}

/// Checks that `x` is finite and > 0, else an [`GeometryError::InvalidInput`] naming `what`.
pub(crate) fn positive(x: f64, what: &str) -> GeoResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(GeometryError::InvalidInput(format!(
            "{what} = {x} must be finite and > 0"
        )))
    }
}

/// Checks an axis-aligned box: finite corners with `min < max` on every axis.
pub(crate) fn check_box(min: &nalgebra::Point3<f64>, max: &nalgebra::Point3<f64>) -> GeoResult<()> {
    for a in 0..3 {
        finite(min[a], "box min")?;
        finite(max[a], "box max")?;
        if !(max[a] > min[a]) {
            return Err(GeometryError::InvalidInput(format!(
                "box extent on axis {a} is not positive: [{}, {}]",
                min[a], max[a]
            )));
        }
    }
    Ok(())
}
