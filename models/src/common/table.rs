//! Piecewise-linear strength multiplier tables `m(d)`: the tension-softening and
//! slip-weakening curves (spring-network `sn_tentab`, `sn_cohtab`; a linear `sn_tendc` or
//! soft-bond's `kn/ζ` slope is a two-point table).

use contact_api::ContactError;
use serde::{Deserialize, Serialize};

/// A multiplier curve through `(d_0 = 0, m_0 = 1)`, the user's rows, and optionally
/// `(d_end, 0)`; beyond the last point it holds the last multiplier.
///
/// Points are `(distance, multiplier)` with distances non-decreasing (a zero-length segment is
/// a vertical drop) and multipliers in `[0, 1]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MultiplierCurve {
    /// `(distance (m), multiplier (-))` points, starting at `(0, 1)`.
    points: Vec<(f64, f64)>,
}

impl MultiplierCurve {
    /// Builds the curve from PFC-style rows `[multiplier, distance]` and an optional end
    /// distance at which the multiplier reaches 0 (`end_distance > 0`; 0 = none). Errors name
    /// `property` and the offending row.
    pub fn from_rows(
        model: &'static str,
        property: &str,
        rows: &[[f64; 2]],
        end_distance: f64,
    ) -> Result<Self, ContactError> {
        let mut points = vec![(0.0, 1.0)];
        for (i, r) in rows.iter().enumerate() {
            let (m, d) = (r[0], r[1]);
            let row = format!("row {} = [{}, {}]", i + 1, m, d);
            if !(m.is_finite() && (0.0..=1.0).contains(&m)) {
                return Err(ContactError::invalid(
                    model,
                    property,
                    row,
                    "multipliers in [0, 1]",
                ));
            }
            let last = points.last().expect("non-empty").0;
            if !(d.is_finite() && d >= last) {
                return Err(ContactError::invalid(
                    model,
                    property,
                    row,
                    "distances >= 0 and in non-decreasing order",
                ));
            }
            points.push((d, m));
        }
        if end_distance > 0.0 {
            let last = points.last().expect("non-empty").0;
            if !(end_distance.is_finite() && end_distance >= last) {
                return Err(ContactError::invalid(
                    model,
                    property,
                    format!("end distance {end_distance}"),
                    "an end distance beyond the last table row",
                ));
            }
            points.push((end_distance, 0.0));
        }
        Ok(MultiplierCurve { points })
    }

    /// Linear decay from 1 at 0 to 0 at `end_distance` (> 0).
    pub fn linear(end_distance: f64) -> Self {
        MultiplierCurve {
            points: vec![(0.0, 1.0), (end_distance, 0.0)],
        }
    }

    /// True when the curve is the constant 1 (no softening defined).
    pub fn is_trivial(&self) -> bool {
        self.points.len() <= 1
    }

    /// The multiplier at distance `d` (≥ 0).
    pub fn at(&self, d: f64) -> f64 {
        let p = &self.points;
        if d <= 0.0 {
            // A zero-length first segment is an immediate drop.
            let mut m = p[0].1;
            for q in p.iter().skip(1) {
                if q.0 > 0.0 {
                    break;
                }
                m = q.1;
            }
            return if d < 0.0 { 1.0 } else { m };
        }
        for w in p.windows(2) {
            let ((d0, m0), (d1, m1)) = (w[0], w[1]);
            if d <= d1 {
                if d1 == d0 {
                    continue;
                }
                return m0 + (m1 - m0) * (d - d0) / (d1 - d0);
            }
        }
        p.last().expect("non-empty").1
    }

    /// The smallest distance at which the multiplier reaches 0, if it ever does.
    pub fn zero_at(&self) -> Option<f64> {
        self.points.iter().find(|q| q.1 <= 0.0).map(|q| q.0)
    }

    /// The points `(distance, multiplier)`.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn table_interpolates_and_holds() {
        let rows = [[0.64, 2e-6], [0.36, 4e-6], [0.16, 6e-6], [0.04, 8e-6]];
        let c = MultiplierCurve::from_rows("m", "sn_tentab", &rows, 1e-5).unwrap();
        assert_relative_eq!(c.at(1e-6), 0.82, max_relative = 1e-12);
        assert_relative_eq!(c.at(4e-6), 0.36, max_relative = 1e-12);
        assert_relative_eq!(c.at(9e-6), 0.02, max_relative = 1e-12);
        assert_eq!(c.at(2e-5), 0.0);
        assert_eq!(c.zero_at(), Some(1e-5));
        let held = MultiplierCurve::from_rows("m", "sn_tentab", &rows, 0.0).unwrap();
        assert_relative_eq!(held.at(1.0), 0.04, max_relative = 1e-15);
        assert_eq!(held.zero_at(), None);
    }

    #[test]
    fn edge_cases() {
        let empty = MultiplierCurve::from_rows("m", "t", &[], 0.0).unwrap();
        assert!(empty.is_trivial());
        assert_eq!(empty.at(1.0), 1.0);
        let one = MultiplierCurve::from_rows("m", "t", &[[0.5, 1.0]], 0.0).unwrap();
        assert_relative_eq!(one.at(0.5), 0.75, max_relative = 1e-15);
        let drop = MultiplierCurve::from_rows("m", "t", &[[0.5, 0.0]], 0.0).unwrap();
        assert_eq!(drop.at(0.0), 0.5);
        let step = MultiplierCurve::from_rows("m", "t", &[[0.5, 1.0], [0.2, 1.0]], 0.0).unwrap();
        assert_relative_eq!(step.at(1.0), 0.5, max_relative = 1e-15);
        assert_relative_eq!(step.at(1.5), 0.2, max_relative = 1e-15);
        let err = MultiplierCurve::from_rows("m", "sn_tentab", &[[0.5, 2.0], [0.4, 1.0]], 0.0)
            .unwrap_err();
        assert!(err.to_string().contains("row 2"));
        assert!(MultiplierCurve::from_rows("m", "t", &[[1.5, 1.0]], 0.0).is_err());
        assert!(MultiplierCurve::from_rows("m", "t", &[[0.5, 2.0]], 1.0).is_err());
        assert!(MultiplierCurve::from_rows("m", "t", &[[f64::NAN, 2.0]], 0.0).is_err());
    }
}
