//! The contact frame: a right-handed orthonormal basis `(n, t1, t2)` carried by each contact.
//!
//! Models work only in contact-frame components: a local vector `v` has `v.x` along the
//! normal `n` (end 1 → end 2), and `v.y`, `v.z` along the shear axes `t1`, `t2`. The kernel
//! (the single-contact driver, or the assembly solver) owns the frame and *transports* it
//! every step: when the normal turns from `n_old` to `n_new`, the shear axes are turned by the
//! smallest rotation that takes `n_old` onto `n_new`, then spun about `n_new` by the twist of the
//! contact pair. Because the stored shear force and moments are kept in local components, they
//! rotate with the frame for free; this is why large strain is always on (docs/conventions.md §2).

use nalgebra::{Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// Right-handed orthonormal contact basis in global coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactFrame {
    /// Unit normal, from end 1 to end 2 (global components).
    pub normal: Vector3<f64>,
    /// First shear axis, orthogonal to `normal`.
    pub t1: Vector3<f64>,
    /// Second shear axis, `normal × t1`.
    pub t2: Vector3<f64>,
}

impl ContactFrame {
    /// Builds a frame from a normal, choosing `t1` deterministically (orthogonal to the global
    /// axis least aligned with `n`). `normal` need not be unit length but must be non-zero.
    pub fn from_normal(normal: Vector3<f64>) -> Self {
        let n = normal.normalize();
        let a = n.abs();
        let helper = if a.x <= a.y && a.x <= a.z {
            Vector3::x()
        } else if a.y <= a.z {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let t1 = (helper - n * n.dot(&helper)).normalize();
        let t2 = n.cross(&t1);
        ContactFrame { normal: n, t1, t2 }
    }

    /// Builds a frame from a normal and a preferred first shear axis (projected onto the plane).
    pub fn from_normal_and_t1(normal: Vector3<f64>, t1_hint: Vector3<f64>) -> Self {
        let n = normal.normalize();
        let t = t1_hint - n * n.dot(&t1_hint);
        // A hint (nearly) parallel to n carries no direction: fall back to the default axis.
        if t.norm() < 1e-6 * t1_hint.norm().max(f64::MIN_POSITIVE) {
            return Self::from_normal(n);
        }
        // Second Gram-Schmidt pass: one pass leaves n·t1 ~ ε/|t| when the hint is close to n.
        let t = t - n * n.dot(&t);
        let t1 = t.normalize();
        ContactFrame {
            normal: n,
            t1,
            t2: n.cross(&t1),
        }
    }

    /// Global → local components `(n, t1, t2)`.
    #[inline]
    pub fn to_local(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.normal.dot(v), self.t1.dot(v), self.t2.dot(v))
    }

    /// Local `(n, t1, t2)` → global components.
    #[inline]
    pub fn to_global(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.normal * v.x + self.t1 * v.y + self.t2 * v.z
    }

    /// Transports the frame to a new normal: minimal rotation `n_old → n_new`, then a spin of
    /// `twist` radians about `n_new` (the mean spin of the two ends along the normal times the
    /// step). Re-orthonormalises to stop drift over millions of steps.
    pub fn transport(&mut self, new_normal: Vector3<f64>, twist: f64) {
        let n_new = new_normal.normalize();
        let axis = self.normal.cross(&n_new);
        let s = axis.norm();
        let c = self.normal.dot(&n_new);
        let mut t1 = if s > 1e-300 {
            let rot = Rotation3::from_axis_angle(&Unit::new_unchecked(axis / s), s.atan2(c));
            rot * self.t1
        } else if c < 0.0 {
            // Normal flipped: turn half a revolution about t2 (keeps right-handedness).
            -self.t1
        } else {
            self.t1
        };
        if twist != 0.0 {
            let rot = Rotation3::from_axis_angle(&Unit::new_unchecked(n_new), twist);
            t1 = rot * t1;
        }
        *self = Self::from_normal_and_t1(n_new, t1);
    }

    /// The rotation matrix whose rows are `n`, `t1`, `t2` (global → local).
    pub fn matrix(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::from_rows(&[
            self.normal.transpose(),
            self.t1.transpose(),
            self.t2.transpose(),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn frame_is_orthonormal_and_right_handed() {
        for n in [
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, -2.0, 0.7),
            Vector3::new(0.0, 0.0, -1.0),
        ] {
            let f = ContactFrame::from_normal(n);
            assert_relative_eq!(f.normal.norm(), 1.0, epsilon = 1e-15);
            assert_relative_eq!(f.t1.norm(), 1.0, epsilon = 1e-15);
            assert!(f.normal.dot(&f.t1).abs() < 1e-15);
            assert_relative_eq!(f.normal.cross(&f.t1), f.t2, epsilon = 1e-15);
            let v = Vector3::new(0.2, 0.5, -0.9);
            assert_relative_eq!(f.to_global(&f.to_local(&v)), v, epsilon = 1e-15);
        }
    }

    #[test]
    fn transport_carries_a_shear_vector_with_a_rigid_rotation() {
        // Rotate the whole contact rigidly by 30° about z: a global shear vector attached to the
        // frame must come out rotated by the same 30°.
        let n0 = Vector3::new(1.0, 0.0, 0.0);
        let mut f = ContactFrame::from_normal_and_t1(n0, Vector3::y());
        let local_shear = Vector3::new(0.0, 2.0, 0.0);
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), 30f64.to_radians());
        f.transport(rot * n0, 0.0);
        assert_relative_eq!(
            f.to_global(&local_shear),
            rot * Vector3::new(0.0, 2.0, 0.0),
            epsilon = 1e-14
        );
    }

    #[test]
    fn a_hint_nearly_parallel_to_the_normal_still_gives_an_orthonormal_frame() {
        let n = Vector3::new(0.3, -0.4, 0.866).normalize();
        for eps in [1e-3, 1e-5, 1e-7, 1e-11] {
            let f = ContactFrame::from_normal_and_t1(n, n + Vector3::new(eps, 0.0, 0.0));
            assert!(
                f.normal.dot(&f.t1).abs() < 1e-15,
                "eps {eps}: n·t1 = {}",
                f.normal.dot(&f.t1)
            );
            assert_relative_eq!(f.t1.norm(), 1.0, epsilon = 1e-15);
        }
    }

    #[test]
    fn twist_spins_the_shear_axes_about_the_normal() {
        let mut f = ContactFrame::from_normal_and_t1(Vector3::z(), Vector3::x());
        f.transport(Vector3::z(), std::f64::consts::FRAC_PI_2);
        assert_relative_eq!(f.t1, Vector3::y(), epsilon = 1e-15);
        assert_relative_eq!(f.t2, -Vector3::x(), epsilon = 1e-15);
    }
}
