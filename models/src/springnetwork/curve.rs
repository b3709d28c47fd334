//! Softening curves: the validated `(multiplier, distance)` tables of the spring network
//! (`sn_tentab` + `sn_tendc`, `sn_cohtab` + `sn_cohdc`) and the plastic return map on them.

use crate::common::MultiplierCurve;
use contact_api::ContactError;
use serde::{Deserialize, Serialize};

/// A softening law given as PFC table rows `[multiplier, distance]` plus an optional critical
/// distance at which the multiplier reaches 0.
///
/// The curve `m(d)` runs piecewise-linearly through `(d = 0, m = 1)`, the rows in order, and
/// `(critical, 0)` when `critical > 0`; beyond its last point it holds the last multiplier. Rows
/// must have multipliers in `[0, 1]` and non-decreasing distances `≥ 0` (a repeated distance is
/// a vertical drop); `critical` must be `0` (none) or beyond the last row. The fields are private
/// so the compiled curve can never disagree with the rows; build it with [`Softening::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Softening {
    rows: Vec<[f64; 2]>,
    critical: f64,
    curve: MultiplierCurve,
}

impl Default for Softening {
    /// No softening: no rows, no critical distance (the constant curve `m = 1`).
    fn default() -> Self {
        Softening {
            rows: Vec::new(),
            critical: 0.0,
            curve: MultiplierCurve::from_rows("", "", &[], 0.0).expect("the empty table is valid"),
        }
    }
}

impl Softening {
    /// Validates `rows` and `critical` (m, ≥ 0) and compiles the curve. Errors are
    /// `InvalidValue` on `property` (the name being set), naming the offending row.
    pub fn new(
        model: &'static str,
        property: &str,
        rows: &[[f64; 2]],
        critical: f64,
    ) -> Result<Self, ContactError> {
        if !(critical.is_finite() && critical >= 0.0) {
            return Err(ContactError::invalid(model, property, critical, "[0, inf)"));
        }
        let curve = MultiplierCurve::from_rows(model, property, rows, critical)?;
        Ok(Softening {
            rows: rows.to_vec(),
            critical,
            curve,
        })
    }

    /// The table rows `[multiplier, distance]` as given.
    pub fn rows(&self) -> &[[f64; 2]] {
        &self.rows
    }

    /// The critical distance (m); 0 = none.
    pub fn critical(&self) -> f64 {
        self.critical
    }

    /// The compiled curve.
    pub fn curve(&self) -> &MultiplierCurve {
        &self.curve
    }

    /// True when neither rows nor a critical distance are given (no softening defined).
    pub fn is_none(&self) -> bool {
        self.curve.is_trivial()
    }

    /// Multiplier at distance `d` (m).
    #[inline]
    pub fn at(&self, d: f64) -> f64 {
        self.curve.at(d)
    }

    /// Same law with other rows (keeps the critical distance).
    pub fn with_rows(
        &self,
        model: &'static str,
        property: &str,
        rows: &[[f64; 2]],
    ) -> Result<Self, ContactError> {
        Self::new(model, property, rows, self.critical)
    }

    /// Same law with another critical distance (keeps the rows).
    pub fn with_critical(
        &self,
        model: &'static str,
        property: &str,
        critical: f64,
    ) -> Result<Self, ContactError> {
        Self::new(model, property, &self.rows, critical)
    }

    /// True when the compiled curve is the one the rows describe (a deserialised value could
    /// have been edited by hand).
    pub fn is_consistent(&self, model: &'static str) -> bool {
        Self::new(model, "table", &self.rows, self.critical).is_ok_and(|s| s.curve == self.curve)
    }
}

/// Plastic return map on a softening envelope `S(x) = base + scale·m(x)`.
///
/// Given a trial stress `trial > S(x)` at plastic distance `x` (m) and the elastic stiffness `k`
/// (stress per unit plastic displacement, Pa/m), returns the smallest `Δ ≥ 0` with
/// `trial − k·Δ = S(x + Δ)`: the plastic increment that puts the stress back on the envelope.
/// Works segment by segment on the piecewise-linear `m`, so a segment steeper than `k` (or a
/// vertical drop) is crossed, never solved on. Returns 0 when `k ≤ 0` (no plastic measure).
pub fn plastic_increment(
    curve: &MultiplierCurve,
    x: f64,
    trial: f64,
    k: f64,
    base: f64,
    scale: f64,
) -> f64 {
    if k.is_nan() || k <= 0.0 {
        return 0.0;
    }
    let pts = curve.points();
    let mut p = x.max(0.0);
    for w in pts.windows(2) {
        let ((d0, m0), (d1, m1)) = (w[0], w[1]);
        if d1 <= p {
            continue;
        }
        let slope = scale * (m1 - m0) / (d1 - d0);
        let env_p = base + scale * m0 + slope * (p - d0);
        let g_p = trial - k * (p - x) - env_p;
        if g_p <= 0.0 {
            return p - x;
        }
        let g_end = g_p - (k + slope) * (d1 - p);
        if g_end <= 0.0 {
            return p - x + g_p / (k + slope);
        }
        p = d1;
    }
    let m_last = pts.last().map_or(1.0, |q| q.1);
    let g_p = trial - k * (p - x) - (base + scale * m_last);
    (p - x + (g_p / k).max(0.0)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn return_map_lands_on_the_envelope() {
        let s = Softening::new(
            "m",
            "t",
            &[[0.64, 2e-6], [0.36, 4e-6], [0.16, 6e-6], [0.04, 8e-6]],
            1e-5,
        )
        .unwrap();
        let (k, base, scale) = (1e11, 1e5, 2e5);
        for (x, trial) in [
            (0.0, 3.5e5),
            (1e-6, 3.2e5),
            (5e-6, 9e5),
            (9.5e-6, 2e5),
            (2e-5, 2e5),
        ] {
            let d = plastic_increment(s.curve(), x, trial, k, base, scale);
            assert!(d >= 0.0);
            assert_relative_eq!(
                trial - k * d,
                base + scale * s.at(x + d),
                max_relative = 1e-12
            );
        }
    }

    #[test]
    fn steep_segments_and_drops_are_crossed() {
        // Drop from 1 to 0.5 at 0, then a segment steeper than k.
        let s = Softening::new("m", "t", &[[0.5, 0.0], [0.0, 1e-7]], 0.0).unwrap();
        let d = plastic_increment(s.curve(), 0.0, 1.0, 1.0, 0.0, 1.0);
        assert_relative_eq!(1.0 - d, s.at(d), max_relative = 1e-12);
    }
}
