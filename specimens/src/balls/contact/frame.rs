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
//! * `t1` is projected on the plane of `n_new` (removes round-off drift), the twist turns it
//!   and gives `t2 = n × t1 = (n×u)·cos φ − u·sin φ` without a second cross product, and both
//!   are re-normalised by one Newton step (their length is 1 to round-off).

use contact_api::ContactFrame;
use nalgebra::Vector3;

/// Transports `frame` to the unit normal `n_new` (already normalised) with a twist (rad).
#[inline(always)]
pub fn transport(frame: &mut ContactFrame, n_new: &Vector3<f64>, twist: f64) {
    let n0 = frame.normal;
    let n = *n_new;
    if n0 == n && twist == 0.0 {
        return;
    }
    let c = n0.dot(&n);
    if c.is_nan() || c <= -1.0 + 1e-12 {
        return transport_general(frame, n_new, twist);
    }
    // For t ⊥ n_old, Rodrigues' minimal rotation reduces to t − (n_new·t)/(1 + c)·(n_old + n_new).
    let t = frame.t1;
    let k = n.dot(&t) / (1.0 + c);
    let u = t - (n0 + n) * k;
    // Drop the round-off component along n, so t1 stays ⊥ n over millions of steps.
    let u = u - n * n.dot(&u);
    // Twist about n: t1 = u·cos φ + (n×u)·sin φ, and t2 = n×t1 = (n×u)·cos φ − u·sin φ
    // (as n×(n×u) = −u for u ⊥ n): one cross product for both axes.
    let v = n.cross(&u);
    let (t1, t2) = if twist != 0.0 {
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
        (u * co + v * s, v * co - u * s)
    } else {
        (u, v)
    };
    // |t1| = |t2| stay 1 to round-off (both rotations are exact), so one Newton step of 1/√x
    // about 1 re-normalises them without a square root or a division.
    let q = t1.norm_squared();
    if q.is_nan() || q <= 0.5 || q >= 2.0 {
        return transport_general(frame, n_new, twist);
    }
    let g = 1.5 - 0.5 * q;
    frame.normal = n;
    frame.t1 = t1 * g;
    frame.t2 = t2 * g;
}

/// The flipped-normal and degenerate cases: the contract routine.
#[cold]
#[inline(never)]
fn transport_general(frame: &mut ContactFrame, n_new: &Vector3<f64>, twist: f64) {
    frame.transport(*n_new, twist);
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
    fn long_chains_stay_orthonormal_and_follow_the_contract() {
        // 50k small steps of a rolling, twisting contact, applied to the contract transport and
        // to the kernel's: the kernel frame stays orthonormal and right-handed to round-off and
        // ends where the contract's does.
        let mut rng = Pcg64::seed_from_u64(11);
        let mut n = random_unit(&mut rng);
        let mut a = ContactFrame::from_normal(n);
        let mut b = a;
        for _ in 0..50_000 {
            n = (n + random_unit(&mut rng) * 1e-3).normalize();
            let twist = rng.random_range(-1.0..1.0) * 1e-3;
            a.transport(n, twist);
            transport(&mut b, &n, twist);
        }
        assert!((b.t1.norm() - 1.0).abs() < 1e-14);
        assert!(b.normal.dot(&b.t1).abs() < 1e-14);
        assert!((b.normal.cross(&b.t1) - b.t2).norm() < 1e-14);
        assert!((a.t1 - b.t1).norm() < 1e-11, "{}", (a.t1 - b.t1).norm());
        assert!((a.t2 - b.t2).norm() < 1e-11);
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
