//! Bodies, stored as structures of arrays.
//!
//! Only balls for now ([`Balls`]). Every per-ball quantity lives in its own `Vec`, indexed by the
//! ball id, so the hot loops stream through memory. The number of balls is fixed once they are
//! added: the accessors hand out slices, which cannot change the length.

use crate::error::{Result, check_range, invalid};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Per-component fixity of a body: bits 0–2 fix the velocity components x, y, z, bits 3–5 the
/// spin components x, y, z.
///
/// A fixed component is not updated by forces and is excluded from calming; it keeps the value
/// it was given, except that fixed *velocity* components follow the domain's affine field
/// `v = ε̇·(x − centre)` while a domain strain rate is set (docs/assembly.md §4).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Fixity(pub u8);

impl Fixity {
    /// Nothing fixed.
    pub const FREE: Fixity = Fixity(0);
    /// All three velocity components fixed.
    pub const VELOCITY: Fixity = Fixity(0b000_111);
    /// All three spin components fixed.
    pub const SPIN: Fixity = Fixity(0b111_000);
    /// Velocity and spin fixed.
    pub const ALL: Fixity = Fixity(0b111_111);

    /// Fixity of velocity component `axis` only (0 = x, 1 = y, 2 = z); other axes give `FREE`.
    pub fn velocity_axis(axis: usize) -> Fixity {
        if axis < 3 {
            Fixity(1 << axis)
        } else {
            Fixity::FREE
        }
    }

    /// True when velocity component `axis` is fixed.
    #[inline]
    pub fn velocity(self, axis: usize) -> bool {
        self.0 & (1 << axis) != 0
    }

    /// True when spin component `axis` is fixed.
    #[inline]
    pub fn spin(self, axis: usize) -> bool {
        self.0 & (8 << axis) != 0
    }

    /// True when no translational component is fixed (the body counts in the mechanical ratio).
    #[inline]
    pub fn translation_free(self) -> bool {
        self.0 & 0b111 == 0
    }

    /// Union of two fixities.
    pub fn union(self, other: Fixity) -> Fixity {
        Fixity(self.0 | other.0)
    }
}

/// The arrays the gather writes (unbalanced force and moment) and reads, in one borrow
/// ([`Balls::gather_view`]; radius and inertia for the fused stable-timestep sums).
pub(crate) struct GatherView<'a> {
    pub(crate) force: &'a mut [Vector3<f64>],
    pub(crate) moment: &'a mut [Vector3<f64>],
    pub(crate) applied_force: &'a [Vector3<f64>],
    pub(crate) applied_moment: &'a [Vector3<f64>],
    pub(crate) mass: &'a [f64],
    pub(crate) radius: &'a [f64],
    pub(crate) inertia: &'a [f64],
}

/// Balls in struct-of-arrays storage. SI units: positions (m), velocities (m/s), spins (rad/s),
/// radii (m), masses (kg), moments of inertia (kg·m²), forces (N), moments (N·m).
///
/// `force` and `moment` hold the **unbalanced** (out-of-balance) resultant of the last force
/// computation: contact forces + applied forces + gravity, before local damping.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Balls {
    pos: Vec<Vector3<f64>>,
    vel: Vec<Vector3<f64>>,
    spin: Vec<Vector3<f64>>,
    radius: Vec<f64>,
    mass: Vec<f64>,
    inertia: Vec<f64>,
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
    applied_force: Vec<Vector3<f64>>,
    applied_moment: Vec<Vector3<f64>>,
    fixity: Vec<Fixity>,
    group: Vec<u32>,
}

macro_rules! slices {
    ($($name:ident, $name_mut:ident, $ty:ty, $doc:literal;)*) => {$(
        #[doc = concat!("All balls' ", $doc, ".")]
        #[inline]
        pub fn $name(&self) -> &[$ty] { &self.$name }
        #[doc = concat!("All balls' ", $doc, ", mutable (the length cannot change).")]
        #[inline]
        pub fn $name_mut(&mut self) -> &mut [$ty] { &mut self.$name }
    )*};
}

impl Balls {
    /// No balls.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of balls.
    #[inline]
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no balls.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Adds a solid sphere of radius `radius` (m) and density `density` (kg/m³) at rest at
    /// `pos` (m), free, in group 0. Mass `ρ·4πr³/3`, inertia `2mr²/5`. Returns its index.
    pub fn add(&mut self, pos: Vector3<f64>, radius: f64, density: f64) -> Result<usize> {
        check_range(
            "ball radius (m)",
            radius,
            f64::MIN_POSITIVE,
            f64::MAX,
            "(0, inf)",
        )?;
        check_range(
            "ball density (kg/m^3)",
            density,
            f64::MIN_POSITIVE,
            f64::MAX,
            "(0, inf)",
        )?;
        if !(pos.x.is_finite() && pos.y.is_finite() && pos.z.is_finite()) {
            return Err(invalid("ball position (m)", format!("{pos:?}"), "finite"));
        }
        let mass = density * 4.0 / 3.0 * PI * radius * radius * radius;
        self.pos.push(pos);
        self.vel.push(Vector3::zeros());
        self.spin.push(Vector3::zeros());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * radius * radius);
        self.force.push(Vector3::zeros());
        self.moment.push(Vector3::zeros());
        self.applied_force.push(Vector3::zeros());
        self.applied_moment.push(Vector3::zeros());
        self.fixity.push(Fixity::FREE);
        self.group.push(0);
        Ok(self.pos.len() - 1)
    }

    slices! {
        pos, pos_mut, Vector3<f64>, "centre positions (m)";
        vel, vel_mut, Vector3<f64>, "velocities (m/s); between cycles these are the half-step (leapfrog) velocities";
        spin, spin_mut, Vector3<f64>, "angular velocities (rad/s)";
        radius, radius_mut, f64, "radii (m); changing one does not change its mass";
        mass, mass_mut, f64, "inertial masses (kg)";
        inertia, inertia_mut, f64, "moments of inertia (kg·m²)";
        force, force_mut, Vector3<f64>, "unbalanced forces of the last force computation (N)";
        moment, moment_mut, Vector3<f64>, "unbalanced moments of the last force computation (N·m)";
        applied_force, applied_force_mut, Vector3<f64>, "applied external forces (N), added every cycle";
        applied_moment, applied_moment_mut, Vector3<f64>, "applied external moments (N·m), added every cycle";
        fixity, fixity_mut, Fixity, "fixity flags";
        group, group_mut, u32, "group tags (user-defined)";
    }

    /// Checks a state read from a file (checkpoint loading): every per-ball array has one
    /// entry per ball, radii, masses and inertias are finite and positive, and positions,
    /// velocities, spins, forces, moments and applied loads are finite. The error names the
    /// first ball and quantity at fault.
    pub(crate) fn check_loaded(&self) -> std::result::Result<(), String> {
        let n = self.pos.len();
        let lens = [
            ("velocity", self.vel.len()),
            ("spin", self.spin.len()),
            ("radius", self.radius.len()),
            ("mass", self.mass.len()),
            ("inertia", self.inertia.len()),
            ("force", self.force.len()),
            ("moment", self.moment.len()),
            ("applied force", self.applied_force.len()),
            ("applied moment", self.applied_moment.len()),
            ("fixity", self.fixity.len()),
            ("group", self.group.len()),
        ];
        if let Some((what, l)) = lens.iter().find(|(_, l)| *l != n) {
            return Err(format!("{l} {what} entries for {n} balls"));
        }
        for b in 0..n {
            for (what, x) in [
                ("radius", self.radius[b]),
                ("mass", self.mass[b]),
                ("inertia", self.inertia[b]),
            ] {
                if !(x.is_finite() && x > 0.0) {
                    return Err(format!("ball {b}: {what} {x} (allowed: finite, > 0)"));
                }
            }
            for (what, v) in [
                ("position", &self.pos[b]),
                ("velocity", &self.vel[b]),
                ("spin", &self.spin[b]),
                ("force", &self.force[b]),
                ("moment", &self.moment[b]),
                ("applied force", &self.applied_force[b]),
                ("applied moment", &self.applied_moment[b]),
            ] {
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(format!("ball {b}: {what} is not finite"));
                }
            }
        }
        Ok(())
    }

    /// Total solid volume `Σ 4πr³/3` (m³), overlaps not subtracted.
    pub fn solid_volume(&self) -> f64 {
        self.radius.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum()
    }

    /// Largest radius (m), 0 when empty.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// Zeroes every velocity and spin component that is not fixed ("calm").
    pub fn calm(&mut self) {
        for ((v, w), f) in self.vel.iter_mut().zip(&mut self.spin).zip(&self.fixity) {
            for k in 0..3 {
                if !f.velocity(k) {
                    v[k] = 0.0;
                }
                if !f.spin(k) {
                    w[k] = 0.0;
                }
            }
        }
    }

    /// Reorders the balls: new ball `k` is old ball `order[k]`. `order` must be a permutation
    /// of `0..len()`. Use before building a solver (contacts refer to ball ids).
    pub fn permute(&mut self, order: &[u32]) -> Result<()> {
        let n = self.len();
        let mut seen = vec![false; n];
        if order.len() != n
            || order.iter().any(|&o| {
                let o = o as usize;
                o >= n || std::mem::replace(&mut seen[o], true)
            })
        {
            return Err(invalid(
                "ball order",
                order.len(),
                "a permutation of the ball ids",
            ));
        }
        fn apply<T: Clone>(v: &mut Vec<T>, order: &[u32]) {
            *v = order.iter().map(|&o| v[o as usize].clone()).collect();
        }
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.spin, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inertia, order);
        apply(&mut self.force, order);
        apply(&mut self.moment, order);
        apply(&mut self.applied_force, order);
        apply(&mut self.applied_moment, order);
        apply(&mut self.fixity, order);
        apply(&mut self.group, order);
        Ok(())
    }

    /// A cache-friendly order: balls sorted by the Morton (Z-order) index of their cell on a
    /// grid of edge `2·r_max` anchored at `lo` (m), ties by id. Neighbours in space end up close
    /// in memory, which speeds up the contact loop on large assemblies.
    pub fn spatial_order(&self, lo: Vector3<f64>) -> Vec<u32> {
        let cell = (2.0 * self.max_radius()).max(f64::MIN_POSITIVE);
        let spread = |mut x: u64| {
            // Interleave the low 21 bits with two zero bits each.
            x &= 0x1f_ffff;
            x = (x | x << 32) & 0x1f_0000_0000_ffff;
            x = (x | x << 16) & 0x1f_0000_ff00_00ff;
            x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
            x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
            x = (x | x << 2) & 0x1249_2492_4924_9249;
            x
        };
        let mut keys: Vec<(u64, u32)> = self
            .pos
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let c = |k: usize| ((x[k] - lo[k]) / cell).clamp(0.0, 2_097_151.0) as u64;
                (
                    spread(c(0)) | spread(c(1)) << 1 | spread(c(2)) << 2,
                    i as u32,
                )
            })
            .collect();
        keys.sort_unstable();
        keys.into_iter().map(|(_, i)| i).collect()
    }

    /// Mutable views of the arrays the integrator updates, in one borrow.
    #[allow(clippy::type_complexity)]
    pub(crate) fn integration_view(
        &mut self,
    ) -> (
        &mut [Vector3<f64>],
        &mut [Vector3<f64>],
        &mut [Vector3<f64>],
        &[Vector3<f64>],
        &[Vector3<f64>],
        &[f64],
        &[f64],
        &[Fixity],
    ) {
        (
            &mut self.pos,
            &mut self.vel,
            &mut self.spin,
            &self.force,
            &self.moment,
            &self.mass,
            &self.inertia,
            &self.fixity,
        )
    }

    /// Mutable force/moment with the read-only data the gather needs.
    pub(crate) fn gather_view(&mut self) -> GatherView<'_> {
        GatherView {
            force: &mut self.force,
            moment: &mut self.moment,
            applied_force: &self.applied_force,
            applied_moment: &self.applied_moment,
            mass: &self.mass,
            radius: &self.radius,
            inertia: &self.inertia,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_computes_mass_and_inertia_and_rejects_bad_input() {
        let mut b = Balls::new();
        let i = b.add(Vector3::new(1.0, 2.0, 3.0), 0.5, 2000.0).unwrap();
        assert_eq!(i, 0);
        let m = 2000.0 * 4.0 / 3.0 * PI * 0.125;
        assert!((b.mass()[0] - m).abs() < 1e-12 * m);
        assert!((b.inertia()[0] - 0.4 * m * 0.25).abs() < 1e-12 * m);
        assert!(b.add(Vector3::zeros(), -1.0, 1.0).is_err());
        assert!(b.add(Vector3::zeros(), 1.0, f64::NAN).is_err());
        assert!(
            b.add(Vector3::new(f64::INFINITY, 0.0, 0.0), 1.0, 1.0)
                .is_err()
        );
        assert_eq!(b.len(), 1);
    }

    #[test]
    fn permute_and_spatial_order() {
        let mut b = Balls::new();
        for i in 0..50 {
            let f = i as f64;
            b.add(
                Vector3::new((f * 0.37).fract(), (f * 0.71).fract(), (f * 0.13).fract()),
                0.01 + 1e-4 * f,
                1.0,
            )
            .unwrap();
        }
        let order = b.spatial_order(Vector3::zeros());
        let before = b.clone();
        b.permute(&order).unwrap();
        for (k, &o) in order.iter().enumerate() {
            assert_eq!(b.pos()[k], before.pos()[o as usize]);
            assert_eq!(b.radius()[k], before.radius()[o as usize]);
        }
        assert!(b.permute(&[0, 0]).is_err());
        let mut dup = order.clone();
        dup[1] = dup[0];
        assert!(b.permute(&dup).is_err());
    }

    #[test]
    fn calm_spares_fixed_components() {
        let mut b = Balls::new();
        b.add(Vector3::zeros(), 1.0, 1.0).unwrap();
        b.vel_mut()[0] = Vector3::new(1.0, 2.0, 3.0);
        b.spin_mut()[0] = Vector3::new(4.0, 5.0, 6.0);
        b.fixity_mut()[0] = Fixity::velocity_axis(1).union(Fixity(8 << 2));
        b.calm();
        assert_eq!(b.vel()[0], Vector3::new(0.0, 2.0, 0.0));
        assert_eq!(b.spin()[0], Vector3::new(0.0, 0.0, 6.0));
        assert!(!b.fixity()[0].translation_free());
    }
}
