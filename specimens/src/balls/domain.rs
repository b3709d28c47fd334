//! The model domain: an axis-aligned box with a per-axis boundary condition and a diagonal
//! strain rate.
//!
//! * `Periodic` axes: positions are wrapped into `[lo, hi)`; pair vectors use the minimum
//!   image; a periodic image of a body is offset by the box length and its velocity by `ε̇·L`.
//! * `Stop` axes: a ball whose centre leaves the box has its free velocity and spin zeroed.
//! * A strain rate `ε̇` (1/s, diagonal, positive = extension) changes each length as
//!   `L ← L·(1 + ε̇·Δt)` about the fixed centre, every cycle, and defines the affine velocity
//!   field `v = ε̇·(x − centre)` that fixed velocity components follow (docs/assembly.md §4). Free bodies
//!   are not moved affinely: the strain reaches them through the periodic images and contacts.

use crate::error::{Result, check_range, invalid};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Boundary condition of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Boundary {
    /// Opposite faces are identified; contacts form across them.
    Periodic,
    /// Bodies leaving the box are stopped (velocity and spin zeroed); no images.
    Stop,
}

/// Axis-aligned box (m) with boundary conditions and a diagonal strain rate (1/s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    condition: [Boundary; 3],
    strain_rate: Vector3<f64>,
}

impl Domain {
    /// A box from `lo` to `hi` (m, `lo < hi` on every axis) with the given conditions and no
    /// strain rate.
    pub fn new(lo: Vector3<f64>, hi: Vector3<f64>, condition: [Boundary; 3]) -> Result<Self> {
        let mut d = Domain {
            lo,
            hi,
            condition,
            strain_rate: Vector3::zeros(),
        };
        d.set_extent(lo, hi)?;
        Ok(d)
    }

    /// A box periodic on all three axes.
    pub fn periodic(lo: Vector3<f64>, hi: Vector3<f64>) -> Result<Self> {
        Self::new(lo, hi, [Boundary::Periodic; 3])
    }

    /// Changes the box extent (m), keeping conditions and strain rate. Positions are not moved.
    pub fn set_extent(&mut self, lo: Vector3<f64>, hi: Vector3<f64>) -> Result<()> {
        for k in 0..3 {
            if !(lo[k].is_finite() && hi[k].is_finite() && hi[k] > lo[k]) {
                return Err(invalid(
                    "domain extent (m)",
                    format!("axis {k}: [{}, {}]", lo[k], hi[k]),
                    "finite with lo < hi",
                ));
            }
        }
        self.lo = lo;
        self.hi = hi;
        Ok(())
    }

    /// Lower corner (m).
    #[inline]
    pub fn lo(&self) -> Vector3<f64> {
        self.lo
    }

    /// Upper corner (m).
    #[inline]
    pub fn hi(&self) -> Vector3<f64> {
        self.hi
    }

    /// Edge lengths (m).
    #[inline]
    pub fn lengths(&self) -> Vector3<f64> {
        self.hi - self.lo
    }

    /// Centre (m).
    #[inline]
    pub fn centre(&self) -> Vector3<f64> {
        (self.lo + self.hi) * 0.5
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        let l = self.lengths();
        l.x * l.y * l.z
    }

    /// Boundary conditions per axis.
    #[inline]
    pub fn condition(&self) -> [Boundary; 3] {
        self.condition
    }

    /// True when axis `k` is periodic.
    #[inline]
    pub fn is_periodic(&self, k: usize) -> bool {
        self.condition[k] == Boundary::Periodic
    }

    /// Sets the boundary conditions. Switching an axis from periodic to stop makes existing
    /// contacts across that face invalid: the solver's `set_condition` drops them; call that
    /// one when a solver owns the domain.
    pub fn set_condition(&mut self, condition: [Boundary; 3]) {
        self.condition = condition;
    }

    /// Diagonal strain rate `(ε̇xx, ε̇yy, ε̇zz)` (1/s), positive = extension.
    #[inline]
    pub fn strain_rate(&self) -> Vector3<f64> {
        self.strain_rate
    }

    /// Sets the diagonal strain rate (1/s); every component must be finite.
    pub fn set_strain_rate(&mut self, rate: Vector3<f64>) -> Result<()> {
        for k in 0..3 {
            check_range(
                "domain strain rate (1/s)",
                rate[k],
                f64::MIN,
                f64::MAX,
                "finite",
            )?;
        }
        self.strain_rate = rate;
        Ok(())
    }

    /// True while some strain-rate component is non-zero.
    #[inline]
    pub fn has_strain_rate(&self) -> bool {
        self.strain_rate != Vector3::zeros()
    }

    /// Advances the box by one step: `L ← L·(1 + ε̇·Δt)` about the centre.
    pub fn advance(&mut self, dt: f64) {
        if !self.has_strain_rate() {
            return;
        }
        let c = self.centre();
        let half = self.lengths() * 0.5;
        for k in 0..3 {
            let h = half[k] * (1.0 + self.strain_rate[k] * dt);
            self.lo[k] = c[k] - h;
            self.hi[k] = c[k] + h;
        }
    }

    /// The affine velocity field `ε̇·(x − centre)` (m/s) at `x`.
    #[inline]
    pub fn affine_velocity(&self, x: &Vector3<f64>) -> Vector3<f64> {
        (x - self.centre()).component_mul(&self.strain_rate)
    }

    /// Minimum image of a pair vector `d = x2 − x1` (m): returns `d + s·L` (component-wise) and
    /// the integer image shift `s` of end 2, with each periodic component in `[−L/2, L/2]`.
    /// Stop axes are left unchanged (shift 0).
    #[inline]
    pub fn min_image(&self, d: Vector3<f64>) -> (Vector3<f64>, [i32; 3]) {
        let l = self.lengths();
        let mut out = d;
        let mut shift = [0i32; 3];
        for k in 0..3 {
            if self.condition[k] == Boundary::Periodic {
                // Wrapped positions give |d| < L: a compare is enough (no libm `round`).
                let half = 0.5 * l[k];
                let s = if d[k] > half {
                    if d[k] <= 1.5 * l[k] {
                        -1.0
                    } else {
                        -(d[k] / l[k]).round()
                    }
                } else if d[k] < -half {
                    if d[k] >= -1.5 * l[k] {
                        1.0
                    } else {
                        -(d[k] / l[k]).round()
                    }
                } else {
                    0.0
                };
                out[k] = d[k] + s * l[k];
                shift[k] = s as i32;
            }
        }
        (out, shift)
    }

    /// Velocity offset (m/s) of the image of a body shifted by `shift` box lengths: `s·ε̇·L`.
    #[inline]
    pub fn image_velocity(&self, shift: [i32; 3]) -> Vector3<f64> {
        let l = self.lengths();
        Vector3::new(
            shift[0] as f64 * self.strain_rate.x * l.x,
            shift[1] as f64 * self.strain_rate.y * l.y,
            shift[2] as f64 * self.strain_rate.z * l.z,
        )
    }

    /// The precomputed per-step image constants.
    pub(crate) fn image_kernel(&self) -> ImageKernel {
        let l = self.lengths();
        let mut k = ImageKernel {
            len: [l.x, l.y, l.z],
            half: [0.5 * l.x, 0.5 * l.y, 0.5 * l.z],
            periodic: [false; 3],
            image_vel: [0.0; 3],
            reach: [f64::INFINITY; 3],
        };
        for a in 0..3 {
            k.periodic[a] = self.condition[a] == Boundary::Periodic;
            if k.periodic[a] {
                k.reach[a] = k.half[a];
            }
            k.image_vel[a] = self.strain_rate[a] * l[a];
        }
        k
    }

    /// Wraps `x` into `[lo, hi)` on the periodic axes. Returns true when it moved.
    #[inline]
    pub fn wrap(&self, x: &mut Vector3<f64>) -> bool {
        let mut moved = false;
        for k in 0..3 {
            if self.condition[k] == Boundary::Periodic && (x[k] < self.lo[k] || x[k] >= self.hi[k])
            {
                let l = self.hi[k] - self.lo[k];
                let mut y = self.lo[k] + (x[k] - self.lo[k]).rem_euclid(l);
                if y >= self.hi[k] || y < self.lo[k] {
                    y = self.lo[k];
                }
                x[k] = y;
                moved = true;
            }
        }
        moved
    }

    /// True when `x` lies outside the box on some stop axis.
    #[inline]
    pub fn outside_stop_faces(&self, x: &Vector3<f64>) -> bool {
        (0..3).any(|k| {
            self.condition[k] == Boundary::Stop && (x[k] < self.lo[k] || x[k] > self.hi[k])
        })
    }
}

/// Per-step constants of the periodic geometry, precomputed once for the contact loop.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ImageKernel {
    len: [f64; 3],
    half: [f64; 3],
    periodic: [bool; 3],
    image_vel: [f64; 3],
    /// `L/2` on periodic axes, `+inf` on stop axes (no image is ever taken there).
    reach: [f64; 3],
}

impl ImageKernel {
    /// Same result as [`Domain::min_image`].
    #[inline]
    pub(crate) fn min_image(&self, d: Vector3<f64>) -> (Vector3<f64>, [i32; 3]) {
        let mut out = d;
        let mut shift = [0i32; 3];
        for k in 0..3 {
            if self.periodic[k] {
                let (l, h) = (self.len[k], self.half[k]);
                let s = if d[k] > h {
                    if d[k] <= 3.0 * h {
                        -1.0
                    } else {
                        -(d[k] / l).round()
                    }
                } else if d[k] < -h {
                    if d[k] >= -3.0 * h {
                        1.0
                    } else {
                        -(d[k] / l).round()
                    }
                } else {
                    0.0
                };
                out[k] = d[k] + s * l;
                shift[k] = s as i32;
            }
        }
        (out, shift)
    }

    /// [`ImageKernel::min_image`] with the shift as floats, for the hot contact loop: the
    /// same `s` and the same `d + s·L` (bit-identical), computed with compares and selects;
    /// components beyond `3L/2` (never seen with wrapped positions) take the general path.
    #[inline(always)]
    pub(crate) fn min_image_f(&self, d: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let h = &self.reach;
        if d.x.abs() > 3.0 * h[0] || d.y.abs() > 3.0 * h[1] || d.z.abs() > 3.0 * h[2] {
            return self.min_image_f_far(d);
        }
        let (x, sx) = image_axis(d.x, h[0], self.len[0]);
        let (y, sy) = image_axis(d.y, h[1], self.len[1]);
        let (z, sz) = image_axis(d.z, h[2], self.len[2]);
        (Vector3::new(x, y, z), Vector3::new(sx, sy, sz))
    }

    /// The per-axis constants of [`ImageKernel::min_image_f`] and
    /// [`ImageKernel::image_velocity_f`], for the lane-batched contact kernel (which repeats
    /// their operations over blocks of contacts): box lengths `L` (m), reach `L/2` on periodic
    /// axes and `+inf` on stop axes (m), and image velocity offsets `ε̇·L` (m/s).
    #[inline(always)]
    pub(crate) fn lane_constants(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        (self.len, self.reach, self.image_vel)
    }

    #[cold]
    #[inline(never)]
    fn min_image_f_far(&self, d: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let (out, s) = self.min_image(*d);
        (out, Vector3::new(s[0] as f64, s[1] as f64, s[2] as f64))
    }

    /// Velocity offset of the image with float shift `s` (from [`ImageKernel::min_image_f`]).
    #[inline(always)]
    pub(crate) fn image_velocity_f(&self, s: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            s.x * self.image_vel[0],
            s.y * self.image_vel[1],
            s.z * self.image_vel[2],
        )
    }

    /// Same result as [`Domain::image_velocity`] (tests; the kernel uses the float shift).
    #[cfg(test)]
    pub(crate) fn image_velocity(&self, shift: [i32; 3]) -> Vector3<f64> {
        Vector3::new(
            shift[0] as f64 * self.image_vel[0],
            shift[1] as f64 * self.image_vel[1],
            shift[2] as f64 * self.image_vel[2],
        )
    }
}

/// One axis of the minimum image: the wrapped component of `x` and the image shift
/// `s = [x < −h] − [x > h]` for half-length `h` and length `l`, as masks (no blend needed, so
/// the same code serves the per-contact and the lane-batched kernels); on stop axes `h = ∞`
/// gives `s = 0` and `x` unchanged.
#[inline(always)]
pub(crate) fn image_axis(x: f64, h: f64, l: f64) -> (f64, f64) {
    let up = if x < -h { 1.0 } else { 0.0 };
    let down = if x > h { 1.0 } else { 0.0 };
    let s = up - down;
    (if h < f64::INFINITY { x + s * l } else { x }, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Domain {
        Domain::periodic(Vector3::new(-1.0, -1.0, -2.0), Vector3::new(1.0, 1.0, 2.0)).unwrap()
    }

    #[test]
    fn rejects_degenerate_boxes_and_bad_rates() {
        assert!(Domain::periodic(Vector3::zeros(), Vector3::new(1.0, 0.0, 1.0)).is_err());
        let mut d = unit();
        assert!(d.set_strain_rate(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    }

    #[test]
    fn min_image_and_wrap() {
        let d = unit();
        let (v, s) = d.min_image(Vector3::new(1.9, -0.5, -3.5));
        assert!((v - Vector3::new(-0.1, -0.5, 0.5)).norm() < 1e-12);
        assert_eq!(s, [-1, 0, 1]);
        let mut x = Vector3::new(1.25, -3.5, 2.0);
        assert!(d.wrap(&mut x));
        assert!((x - Vector3::new(-0.75, 0.5, -2.0)).norm() < 1e-12);
        let mut y = Vector3::new(0.0, 0.0, 0.0);
        assert!(!d.wrap(&mut y));
    }

    #[test]
    fn strain_rate_changes_box_about_centre_and_gives_image_velocity() {
        let mut d = unit();
        d.set_strain_rate(Vector3::new(0.0, 0.0, -0.5)).unwrap();
        d.advance(0.1);
        assert!((d.lengths().z - 4.0 * 0.95).abs() < 1e-12);
        assert!(d.centre().norm() < 1e-15);
        let l = d.lengths().z;
        assert!((d.image_velocity([0, 0, 1]).z + 0.5 * l).abs() < 1e-12);
        assert!((d.affine_velocity(&Vector3::new(0.0, 0.0, 1.0)).z + 0.5).abs() < 1e-15);
    }

    #[test]
    fn image_kernel_matches_the_domain() {
        let mut d = Domain::new(
            Vector3::new(-1.0, -1.0, -2.0),
            Vector3::new(1.0, 1.0, 2.0),
            [Boundary::Periodic, Boundary::Stop, Boundary::Periodic],
        )
        .unwrap();
        d.set_strain_rate(Vector3::new(0.3, -0.2, 0.1)).unwrap();
        let k = d.image_kernel();
        for i in 0..200 {
            let f = i as f64 * 0.173;
            let v = Vector3::new(f.sin() * 7.0, f.cos() * 3.0, (1.3 * f).sin() * 4.1);
            let (a, sa) = d.min_image(v);
            let (b, sb) = k.min_image(v);
            assert_eq!((a, sa), (b, sb));
            assert_eq!(d.image_velocity(sa), k.image_velocity(sb));
            let (c, sc) = k.min_image_f(&v);
            assert_eq!(a, c);
            assert_eq!(sa.map(f64::from), [sc.x, sc.y, sc.z]);
            assert_eq!(d.image_velocity(sa), k.image_velocity_f(&sc));
        }
    }

    #[test]
    fn stop_axes_are_not_wrapped() {
        let d = Domain::new(
            Vector3::zeros(),
            Vector3::new(1.0, 1.0, 1.0),
            [Boundary::Periodic, Boundary::Stop, Boundary::Stop],
        )
        .unwrap();
        let (v, s) = d.min_image(Vector3::new(0.9, 0.9, 0.0));
        assert!((v.x + 0.1).abs() < 1e-12 && v.y == 0.9);
        assert_eq!(s, [-1, 0, 0]);
        assert!(d.outside_stop_faces(&Vector3::new(0.5, 1.5, 0.5)));
    }
}
