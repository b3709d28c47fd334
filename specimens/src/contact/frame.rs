//! The kernel's frame transport: the same rule as [`ContactFrame::transport`] (minimal
//! rotation `n_old → n_new`, then a twist about `n_new`, then re-orthonormalisation), written
//! without trigonometric calls for the per-step hot path.
//!
//! * Minimal rotation by Rodrigues' formula with `k = n_old × n_new`, `c = n_old·n_new`:
//!   `R·v = c·v + k×v + k·(k·v)/(1 + c)` — exact, no angle needed; for the shear axis
//!   (`t1 ⊥ n_old`) it reduces to `R·t1 = t1 − (n_new·t1)/(1 + c)·(n_old + n_new)`. A flipped normal
//!   (`c ≤ −1 + 1e-12`) falls back to `ContactFrame::transport`.
//! * Twist `φ` about `n_new`: `t1 ← t1·cos φ + (n×t1)·sin φ` with `cos`, `sin` by their Taylor
//!   series to `φ⁴`/`φ⁵` when `|φ| < 1e-2` (relative error below 1e-14), exact otherwise.
//! * Then `t1` is projected on the plane of `n_new` and re-normalised (one Newton step, as
//!   its length is 1 to round-off), `t2 = n × t1`.

use contact_api::ContactFrame;
use nalgebra::Vector3;

/// Transports `frame` to the unit normal `n_new` (already normalised) with a twist (rad).
#[inline]
pub fn transport(frame: &mut ContactFrame, n_new: &Vector3<f64>, twist: f64) {
    let n_old = frame.normal;
    if n_old == *n_new && twist == 0.0 {
        return;
    }
    let c = n_old.dot(n_new);
    if c <= -1.0 + 1e-12 {
        frame.transport(*n_new, twist);
        return;
    }
    // For t ⊥ n_old, Rodrigues' minimal rotation reduces to t − (n_new·t)/(1 + c)·(n_old + n_new).
    let t = frame.t1;
    let mut t1 = t - (n_old + n_new) * (n_new.dot(&t) / (1.0 + c));
    if twist != 0.0 {
        let (s, co) = if twist.abs() < 1e-2 {
            let p2 = twist * twist;
            // Multiplications by reciprocal constants (a division costs ~15 cycles each).
            const S3: f64 = 1.0 / 6.0;
            const S5: f64 = 1.0 / 20.0;
            const C4: f64 = 1.0 / 12.0;
            (
                twist * (1.0 - p2 * S3 * (1.0 - p2 * S5)),
                1.0 - p2 * 0.5 * (1.0 - p2 * C4),
            )
        } else {
            twist.sin_cos()
        };
        t1 = t1 * co + n_new.cross(&t1) * s;
    }
    let t1 = t1 - n_new * n_new.dot(&t1);
    // |t1| stays 1 to round-off (both rotations are exact), so one Newton step of 1/√x about
    // 1 re-normalises it without a square root or a division.
    let q = t1.norm_squared();
    if q.is_nan() || q <= 0.5 || q >= 2.0 {
        frame.transport(*n_new, twist);
        return;
    }
    let t1 = t1 * (1.5 - 0.5 * q);
    frame.normal = *n_new;
    frame.t1 = t1;
    frame.t2 = n_new.cross(&t1);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    fn random_unit(rng: &mut Pcg64) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    #[test]
    fn agrees_with_the_contract_transport() {
        let mut rng = Pcg64::seed_from_u64(7);
        for i in 0..2000 {
            let n0 = random_unit(&mut rng);
            let mut a = ContactFrame::from_normal(n0);
            let mut b = a;
            // Small steps (the hot path) and large ones.
            let scale = if i % 2 == 0 { 1e-3 } else { 1.0 };
            let n1 = (n0 + random_unit(&mut rng) * scale).normalize();
            let twist = rng.random_range(-1.0..1.0) * scale * 0.1;
            a.transport(n1, twist);
            transport(&mut b, &n1, twist);
            assert!(
                (a.t1 - b.t1).norm() < 1e-12,
                "{i}: {:?} vs {:?}",
                a.t1,
                b.t1
            );
            assert!((a.t2 - b.t2).norm() < 1e-12);
            assert!((a.normal - b.normal).norm() < 1e-15);
        }
    }

    #[test]
    fn flipped_normal_falls_back() {
        let mut a = ContactFrame::from_normal(Vector3::x());
        let mut b = a;
        a.transport(-Vector3::x(), 0.0);
        transport(&mut b, &-Vector3::x(), 0.0);
        assert_eq!(a, b);
    }
}
