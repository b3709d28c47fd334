//! The unbonded, friction-limited law shared by soft-bond and spring-network (Jiang-2015 type):
//! compression only, `|Fs| ≤ μ·|Fn|`, `|Mb| ≤ M_b*`, `|Mt| ≤ M_t*`.
//!
//! The two moment limits sit behind [`MomentLimitLaw`], one small swappable function, because
//! PFC's exact expressions are not documented (bondlab picks [`MomentLimitLaw::Jiang`], docs/models/softbond.md §9).

use super::friction::{cap_vector, slip_work, slip_work_scalar};
use contact_api::Energies;
use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// How the bending and twisting limits scale with the normal force.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MomentLimitLaw {
    /// Uniform springs over a disk of radius R̄ (the default, docs/models/softbond.md §4):
    /// bending `λb·|Fn|·R̄/4` (one edge of the disk unloads), twisting `λt·(2/3)·μ·|Fn|·R̄`
    /// (uniform-pressure Coulomb friction over the disk).
    #[default]
    Jiang,
    /// rrlinear-style rolling friction: bending `λb·μ·|Fn|·R̄`, twisting `λt·μ·|Fn|·R̄`.
    RollingFriction,
}

impl MomentLimitLaw {
    /// `(bending limit, twisting limit)` in N·m for a compressive normal force of magnitude
    /// `fn_abs` (N), section radius `radius` (m), friction `mu` and multipliers `bmul`, `tmul`.
    #[inline]
    pub fn limits(self, fn_abs: f64, radius: f64, mu: f64, bmul: f64, tmul: f64) -> (f64, f64) {
        match self {
            MomentLimitLaw::Jiang => (
                bmul * fn_abs * radius / 4.0,
                tmul * (2.0 / 3.0) * mu * fn_abs * radius,
            ),
            MomentLimitLaw::RollingFriction => {
                (bmul * mu * fn_abs * radius, tmul * mu * fn_abs * radius)
            }
        }
    }
}

/// Which friction limits were active this step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SlipFlags {
    /// Shear force on the Coulomb limit.
    pub shear: bool,
    /// Bending moment on its limit.
    pub bend: bool,
    /// Twisting moment on its limit.
    pub twist: bool,
}

/// Spring stiffnesses in force units, as the unbonded law needs them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SectionStiffness {
    /// Normal `kn·A` (N/m).
    pub normal: f64,
    /// Shear `ks·A` (N/m).
    pub shear: f64,
    /// Bending `kn·I` (N·m/rad).
    pub bend: f64,
    /// Twisting `ks·J` (N·m/rad).
    pub twist: f64,
}

/// Friction parameters of the unbonded law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionLimits {
    /// Friction coefficient μ (-).
    pub mu: f64,
    /// Bending multiplier λb (-).
    pub bmul: f64,
    /// Twisting multiplier λt (-).
    pub tmul: f64,
    /// Moment-limit law.
    pub law: MomentLimitLaw,
}

/// Applies the unbonded limits to a trial force and moment (contact frame, tension positive,
/// `force.x` already ≤ 0) and books the dissipation of each limited part into `energies`
/// (`slip`, `bending`, `twisting`; only for the parts whose limit is active this step).
/// `old_*` are the values at the start of the step, `du`,
/// `dtheta` the increments that produced the trial. Returns which limits were active.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn apply_limits(
    limits: &FrictionLimits,
    radius: f64,
    k: &SectionStiffness,
    old_force: &Vector3<f64>,
    old_moment: &Vector3<f64>,
    du: &Vector3<f64>,
    dtheta: &Vector3<f64>,
    force: &mut Vector3<f64>,
    moment: &mut Vector3<f64>,
    energies: &mut Energies,
) -> SlipFlags {
    let fn_abs = (-force.x).max(0.0);
    let (mb_max, mt_max) = limits
        .law
        .limits(fn_abs, radius, limits.mu, limits.bmul, limits.tmul);

    let mut fs = Vector2::new(force.y, force.z);
    let shear = cap_vector(&mut fs, limits.mu * fn_abs);
    // Each part books dissipation only on a step where its limit is active: on an elastic step
    // the plastic part is zero (computing it would only add round-off).
    if shear {
        energies.slip += slip_work(
            &Vector2::new(old_force.y, old_force.z),
            &fs,
            &Vector2::new(du.y, du.z),
            k.shear,
        );
    }

    let mut mb = Vector2::new(moment.y, moment.z);
    let bend = cap_vector(&mut mb, mb_max);
    if bend {
        energies.bending += slip_work(
            &Vector2::new(old_moment.y, old_moment.z),
            &mb,
            &Vector2::new(dtheta.y, dtheta.z),
            k.bend,
        );
    }

    let mut mt = moment.x;
    let twist = mt.abs() > mt_max;
    if twist {
        mt = mt_max.copysign(mt);
        energies.twisting += slip_work_scalar(old_moment.x, mt, dtheta.x, k.twist);
    }

    force.y = fs.x;
    force.z = fs.y;
    *moment = Vector3::new(mt, mb.x, mb.y);
    SlipFlags { shear, bend, twist }
}

/// Strain energy of area-based springs (J): `Fn²/2kn·A + |Fs|²/2ks·A + Mt²/2ks·J + |Mb|²/2kn·I`.
#[inline]
pub fn strain_energy(k: &SectionStiffness, force: &Vector3<f64>, moment: &Vector3<f64>) -> f64 {
    let part = |x2: f64, kk: f64| if kk > 0.0 { x2 / (2.0 * kk) } else { 0.0 };
    part(force.x * force.x, k.normal)
        + part(force.y * force.y + force.z * force.z, k.shear)
        + part(moment.x * moment.x, k.twist)
        + part(moment.y * moment.y + moment.z * moment.z, k.bend)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn jiang_limits_closed_form() {
        let (b, t) = MomentLimitLaw::Jiang.limits(100.0, 2e-3, 0.5, 1.0, 1.0);
        assert_relative_eq!(b, 100.0 * 2e-3 / 4.0, max_relative = 1e-15);
        assert_relative_eq!(t, 2.0 / 3.0 * 0.5 * 100.0 * 2e-3, max_relative = 1e-15);
        let (b, t) = MomentLimitLaw::RollingFriction.limits(100.0, 2e-3, 0.5, 2.0, 3.0);
        assert_relative_eq!(b, 2.0 * 0.5 * 100.0 * 2e-3, max_relative = 1e-15);
        assert_relative_eq!(t, 3.0 * 0.5 * 100.0 * 2e-3, max_relative = 1e-15);
    }

    #[test]
    fn limits_cap_every_part_and_book_its_dissipation() {
        let limits = FrictionLimits {
            mu: 0.5,
            bmul: 1.0,
            tmul: 1.0,
            law: MomentLimitLaw::Jiang,
        };
        let k = SectionStiffness {
            normal: 1e6,
            shear: 1e6,
            bend: 1.0,
            twist: 1.0,
        };
        let mut f = Vector3::new(-10.0, 8.0, 0.0);
        let mut m = Vector3::new(1.0, 0.0, 1.0);
        let mut e = Energies::default();
        let flags = apply_limits(
            &limits,
            0.1,
            &k,
            &Vector3::new(-10.0, 0.0, 0.0),
            &Vector3::zeros(),
            &Vector3::new(0.0, 8e-6, 0.0),
            &Vector3::new(1.0, 0.0, 1.0),
            &mut f,
            &mut m,
            &mut e,
        );
        assert!(flags.shear && flags.bend && flags.twist);
        assert_relative_eq!(f.y, 5.0, max_relative = 1e-15);
        assert_relative_eq!(m.z, 10.0 * 0.1 / 4.0, max_relative = 1e-15);
        assert_relative_eq!(m.x, 2.0 / 3.0 * 0.5 * 10.0 * 0.1, max_relative = 1e-15);
        assert!(e.slip > 0.0 && e.bending > 0.0 && e.twisting > 0.0);
    }
}
