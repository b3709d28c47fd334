//! Small helpers for property tables.

use contact_api::{Access, ContactError, PropertySpec, PropertyValue, known_names};

/// `UnknownProperty` error listing the model's names.
pub fn unknown(model: &'static str, specs: &[PropertySpec], name: &str) -> ContactError {
    ContactError::UnknownProperty {
        model,
        name: name.to_string(),
        known: known_names(specs),
    }
}

/// `ReadOnly` error.
pub fn read_only(model: &'static str, name: &str) -> ContactError {
    ContactError::ReadOnly {
        model,
        name: name.to_string(),
    }
}

/// True when `name` is a read-only row of `specs`.
pub fn is_read_only(specs: &[PropertySpec], name: &str) -> bool {
    specs
        .iter()
        .any(|s| s.name == name && s.access == contact_api::Access::ReadOnly)
}

/// A scalar property value.
pub fn scalar(x: f64) -> PropertyValue {
    PropertyValue::Scalar(x)
}

/// A boolean as a scalar 0/1.
pub fn flag(b: bool) -> PropertyValue {
    PropertyValue::Scalar(if b { 1.0 } else { 0.0 })
}

/// A contact-frame vector.
pub fn vector(v: &nalgebra::Vector3<f64>) -> PropertyValue {
    PropertyValue::Vector([v.x, v.y, v.z])
}

/// Checks a value already stored in a struct field (for `validate`).
pub fn check_field(
    model: &'static str,
    name: &str,
    x: f64,
    lo: f64,
    hi: f64,
    allowed: &str,
) -> Result<(), ContactError> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(())
    } else {
        Err(ContactError::invalid(model, name, x, allowed))
    }
}

/// A read-write row of a property table.
pub const fn rw(
    name: &'static str,
    unit: &'static str,
    default: &'static str,
    range: &'static str,
    description: &'static str,
) -> PropertySpec {
    PropertySpec {
        name,
        unit,
        default,
        range,
        access: Access::ReadWrite,
        description,
    }
}

/// A read-only (reported) row of a property table.
pub const fn ro(name: &'static str, unit: &'static str, description: &'static str) -> PropertySpec {
    PropertySpec {
        name,
        unit,
        default: "-",
        range: "-",
        access: Access::ReadOnly,
        description,
    }
}
