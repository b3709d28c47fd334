//! The activation correction shared by the point and area laws.

/// Fraction of the step spent in contact (PFC's activation correction): on the step an
/// inactive contact closes (`du_n < 0`) to an overlap `overlap ≥ 0` (m), only
/// `c = overlap/|du_n|` ∈ (0, 1] of the increment acted on the springs; otherwise `c = 1`.
///
/// Written as a select, not a branch: the sign of `du_n` is random from contact to contact,
/// so a branch on it (which the short-circuit `&&` compiled to) mispredicts about half the
/// time. The quotient of the other case (possibly ±inf or NaN) is discarded.
#[inline]
pub fn contact_fraction(was_active: bool, overlap: f64, du_n: f64) -> f64 {
    let closing = !was_active & (du_n < 0.0);
    let c = (overlap / -du_n).min(1.0);
    if closing { c } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fraction_of_the_closing_step() {
        assert_eq!(contact_fraction(false, 2e-6, -3e-6), 2.0 / 3.0);
        assert_eq!(contact_fraction(false, 5e-6, -3e-6), 1.0);
        assert_eq!(contact_fraction(true, 2e-6, -3e-6), 1.0);
        assert_eq!(contact_fraction(false, 0.0, 1e-6), 1.0);
    }
}
