//! The property name table: how scenes, `--set` and reports name a model's parameters.
//!
//! The hot path never looks at names: a model's parameters are a typed struct. Names are only
//! used when a scene or the CLI sets a value and when a report reads one back.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A property value as it appears in scenes and on the command line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PropertyValue {
    /// A number (integers and booleans are numbers too: `dp_mode = 2`, `sn_heal = 1`).
    Scalar(f64),
    /// A 3-vector in contact-frame components, e.g. `lin_force`.
    Vector([f64; 3]),
    /// A table of `(multiplier, distance)` rows, e.g. `sn_tentab`.
    Table(Vec<[f64; 2]>),
}

impl PropertyValue {
    /// The scalar, or `None` for vectors and tables.
    pub fn as_scalar(&self) -> Option<f64> {
        match self {
            PropertyValue::Scalar(x) => Some(*x),
            _ => None,
        }
    }

    /// Parses command-line text: a number (`2.5e6`, `true`/`false` as 1/0), a vector
    /// `[a, b, c]`, or a table `[[m1, d1], [m2, d2], ...]` (an empty table is `[]`).
    pub fn parse(text: &str) -> Result<PropertyValue, String> {
        let t = text.trim();
        match t {
            "true" => return Ok(PropertyValue::Scalar(1.0)),
            "false" => return Ok(PropertyValue::Scalar(0.0)),
            _ => {}
        }
        if !t.starts_with('[') {
            return t.parse::<f64>().map(PropertyValue::Scalar).map_err(|_| {
                format!("`{t}` is not a number, a [x, y, z] vector or a [[m, d], ...] table")
            });
        }
        let inner = t
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .ok_or_else(|| format!("`{t}`: unbalanced brackets"))?
            .trim();
        if inner.is_empty() {
            return Ok(PropertyValue::Table(Vec::new()));
        }
        if inner.starts_with('[') {
            let mut rows = Vec::new();
            let mut rest = inner;
            while !rest.is_empty() {
                let open = rest
                    .find('[')
                    .ok_or_else(|| format!("`{t}`: expected `[` in table"))?;
                let close = rest
                    .find(']')
                    .ok_or_else(|| format!("`{t}`: expected `]` in table"))?;
                if close < open {
                    return Err(format!("`{t}`: misplaced `]`"));
                }
                let row = parse_numbers(&rest[open + 1..close], t)?;
                if row.len() != 2 {
                    return Err(format!(
                        "`{t}`: each table row must be [multiplier, distance]"
                    ));
                }
                rows.push([row[0], row[1]]);
                rest = rest[close + 1..].trim_start_matches([',', ' ']).trim();
            }
            return Ok(PropertyValue::Table(rows));
        }
        let v = parse_numbers(inner, t)?;
        if v.len() != 3 {
            return Err(format!("`{t}`: a vector needs three components"));
        }
        Ok(PropertyValue::Vector([v[0], v[1], v[2]]))
    }
}

fn parse_numbers(s: &str, whole: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{whole}`: `{}` is not a number", x.trim()))
        })
        .collect()
}

impl fmt::Display for PropertyValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PropertyValue::Scalar(x) => write!(f, "{x}"),
            PropertyValue::Vector(v) => write!(f, "[{}, {}, {}]", v[0], v[1], v[2]),
            PropertyValue::Table(rows) => {
                write!(f, "[")?;
                for (i, r) in rows.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "[{}, {}]", r[0], r[1])?;
                }
                write!(f, "]")
            }
        }
    }
}

/// Whether a property can be set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Set by scenes and `--set`, read by reports.
    ReadWrite,
    /// Reported only (a stress, a state code, a derived modulus).
    ReadOnly,
}

/// One row of a model's property table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropertySpec {
    /// PFC-style name, e.g. `kn`, `sb_ten`.
    pub name: &'static str,
    /// SI unit, e.g. `N/m`, `Pa/m`, `Pa`, `-`, `deg`.
    pub unit: &'static str,
    /// Default value as text.
    pub default: &'static str,
    /// Allowed range as text, e.g. `[0, inf)`.
    pub range: &'static str,
    /// Read-write or read-only.
    pub access: Access,
    /// One line on what it is.
    pub description: &'static str,
}

/// Builds the "known: a, b, c" list used by unknown-property errors.
pub fn known_names(specs: &[PropertySpec]) -> String {
    specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
}

/// Checks a scalar: **finite** and within `[lo, hi]` (the bounds may be infinite, the value may
/// not: `kn = inf` is rejected). Use [`scalar_or_infinity`] where `+inf` is meaningful.
pub fn scalar_in(
    model: &'static str,
    name: &str,
    value: &PropertyValue,
    lo: f64,
    hi: f64,
    allowed: &str,
) -> Result<f64, crate::ContactError> {
    match value {
        PropertyValue::Scalar(x) if x.is_finite() && *x >= lo && *x <= hi => Ok(*x),
        _ => Err(crate::ContactError::invalid(model, name, value, allowed)),
    }
}

/// Checks a scalar that may be `+inf` (e.g. "never"): finite and `>= lo`, or `+inf`.
pub fn scalar_or_infinity(
    model: &'static str,
    name: &str,
    value: &PropertyValue,
    lo: f64,
    allowed: &str,
) -> Result<f64, crate::ContactError> {
    match value {
        PropertyValue::Scalar(x) if *x == f64::INFINITY || (x.is_finite() && *x >= lo) => Ok(*x),
        _ => Err(crate::ContactError::invalid(model, name, value, allowed)),
    }
}

/// Checks an integer-valued scalar within `[lo, hi]`.
pub fn integer_in(
    model: &'static str,
    name: &str,
    value: &PropertyValue,
    lo: i64,
    hi: i64,
) -> Result<i64, crate::ContactError> {
    let allowed = format!("an integer in [{lo}, {hi}]");
    match value {
        PropertyValue::Scalar(x) if x.fract() == 0.0 && *x >= lo as f64 && *x <= hi as f64 => {
            Ok(*x as i64)
        }
        _ => Err(crate::ContactError::invalid(model, name, value, &allowed)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_numbers_vectors_and_tables() {
        assert_eq!(
            PropertyValue::parse("2.5e6"),
            Ok(PropertyValue::Scalar(2.5e6))
        );
        assert_eq!(PropertyValue::parse("true"), Ok(PropertyValue::Scalar(1.0)));
        assert_eq!(
            PropertyValue::parse("[1, 2, 3]"),
            Ok(PropertyValue::Vector([1.0, 2.0, 3.0]))
        );
        assert_eq!(
            PropertyValue::parse("[[0.64, 2e-6], [0.36,4e-6]]"),
            Ok(PropertyValue::Table(vec![[0.64, 2e-6], [0.36, 4e-6]]))
        );
        assert_eq!(PropertyValue::parse("[]"), Ok(PropertyValue::Table(vec![])));
        assert!(PropertyValue::parse("abc").is_err());
        assert!(PropertyValue::parse("[[1, 2, 3]]").is_err());
        assert!(PropertyValue::parse("[1, 2]").is_err());
    }

    #[test]
    fn range_checks_reject_nan_and_out_of_range() {
        let ok = scalar_in(
            "m",
            "kn",
            &PropertyValue::Scalar(1.0),
            0.0,
            f64::INFINITY,
            "[0, inf)",
        );
        assert_eq!(ok, Ok(1.0));
        assert!(
            scalar_in(
                "m",
                "kn",
                &PropertyValue::Scalar(-1.0),
                0.0,
                f64::INFINITY,
                ""
            )
            .is_err()
        );
        assert!(
            scalar_in(
                "m",
                "kn",
                &PropertyValue::Scalar(f64::NAN),
                0.0,
                f64::INFINITY,
                ""
            )
            .is_err()
        );
        assert!(integer_in("m", "dp_mode", &PropertyValue::Scalar(1.5), 0, 3).is_err());
        assert_eq!(
            integer_in("m", "dp_mode", &PropertyValue::Scalar(3.0), 0, 3),
            Ok(3)
        );
    }
}
