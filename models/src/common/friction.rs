//! Friction-type limits and the slip work they dissipate.

use nalgebra::Vector2;

/// Caps `v` at magnitude `limit` (≥ 0). Returns true when it had to scale (the limit is active).
///
/// A zero limit sets `v` to zero; `v` already within the limit is left bit-identical.
#[inline]
pub fn cap_vector(v: &mut Vector2<f64>, limit: f64) -> bool {
    let mag = v.norm();
    if mag > limit {
        if limit > 0.0 {
            *v *= limit / mag;
        } else {
            *v = Vector2::zeros();
        }
        true
    } else {
        false
    }
}

/// Work dissipated by plastic slip over one step of an incremental spring of stiffness `k`:
/// `½(F_old + F_new)·(Δu − (F_new − F_old)/k)`. This is the trapezoidal work minus the change of
/// stored energy, i.e. the PFC slip-energy increment; zero when `k = 0`.
#[inline]
pub fn slip_work(old: &Vector2<f64>, new: &Vector2<f64>, du: &Vector2<f64>, k: f64) -> f64 {
    if k <= 0.0 {
        return 0.0;
    }
    let avg = (old + new) * 0.5;
    let plastic = du - (new - old) / k;
    avg.dot(&plastic)
}

/// Scalar version of [`slip_work`] (twisting moments).
#[inline]
pub fn slip_work_scalar(old: f64, new: f64, du: f64, k: f64) -> f64 {
    if k <= 0.0 {
        return 0.0;
    }
    0.5 * (old + new) * (du - (new - old) / k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn cap_scales_only_above_the_limit() {
        let mut v = Vector2::new(3.0, 4.0);
        assert!(!cap_vector(&mut v, 5.0));
        assert_eq!(v, Vector2::new(3.0, 4.0));
        assert!(cap_vector(&mut v, 2.5));
        assert_relative_eq!(v, Vector2::new(1.5, 2.0), epsilon = 1e-15);
        assert!(cap_vector(&mut v, 0.0));
        assert_eq!(v, Vector2::zeros());
    }

    #[test]
    fn slip_work_is_force_times_plastic_slip_on_a_plateau() {
        // On a plateau F stays at 2 N while the spring is driven 1e-3 m: all work is slip.
        let f = Vector2::new(2.0, 0.0);
        let w = slip_work(&f, &f, &Vector2::new(1e-3, 0.0), 1e4);
        assert_relative_eq!(w, 2e-3, max_relative = 1e-15);
        // Elastic step: no plastic slip.
        let w = slip_work(
            &Vector2::zeros(),
            &Vector2::new(10.0, 0.0),
            &Vector2::new(1e-3, 0.0),
            1e4,
        );
        assert!(w.abs() < 1e-18);
    }
}
