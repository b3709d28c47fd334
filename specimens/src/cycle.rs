//! The law of motion and the stable timestep.
//!
//! ## Law of motion (leapfrog, equivalent to velocity Verlet)
//! Velocities are stored at half steps. Each cycle, for every free component `k` of a ball with
//! unbalanced force `F` (contact + applied + gravity, from the last force computation):
//! `F_k ← F_k − α·|F_k|·sign(v_k)` (local non-viscous damping, α ∈ [0, 1), `sign(0) = 0`,
//! `v_k` the velocity entering this update), then `v_k ← v_k + F_k/m·Δt`, and `x ← x + v·Δt`.
//! Spins follow the same rule with the moment and the moment of inertia (no gyroscopic term:
//! spheres). Fixed velocity components keep their value, or take the domain's affine field
//! `ε̇_k·(x_k − c_k)` while a strain rate is set; fixed spin components keep their value.
//!
//! ## Automatic timestep
//! For each ball, over its contacts active at the last step, with the models' effective
//! stiffnesses `(kn, ks, k_twist, k_bend)`, unit normal `n` and lever arm `a = r + g/2`:
//! `K_t,i = Σ kn·n_i² + ks·(1 − n_i²)`,
//! `K_r,i = Σ k_twist·n_i² + (k_bend + ks·a²)·(1 − n_i²)`;
//! `Δt_b = min_i (√(m/K_t,i), √(I/K_r,i))`, and `Δt = safety · min_b Δt_b`.
//! Ball–facet contacts add to the sums of their ball in the same way (lever arm `R + g/2`);
//! the wall, being kinematic, needs no step.

use crate::body::{Balls, Fixity};
use crate::contact::wall::WallContactSet;
use crate::contact::{ContactSet, MIN_BALLS_PER_TASK};
use crate::domain::Domain;
use contact_api::ContactModel;
use nalgebra::Vector3;
use rayon::prelude::*;

/// `sign(v)` with `sign(0) = 0` (and `sign(NaN) = 0`), as selects.
#[inline(always)]
fn sign(v: f64) -> f64 {
    let p = if v > 0.0 { 1.0 } else { 0.0 };
    let m = if v < 0.0 { 1.0 } else { 0.0 };
    p - m
}

/// Affine-field constants of the domain *before* its update in a cycle (fixed velocity
/// components follow `ε̇·(x − centre)` of that domain).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AffineField {
    affine: bool,
    rate: Vector3<f64>,
    centre: Vector3<f64>,
}

impl AffineField {
    pub(crate) fn of(domain: &Domain) -> Self {
        AffineField {
            affine: domain.has_strain_rate(),
            rate: domain.strain_rate(),
            centre: domain.centre(),
        }
    }
}

/// One leapfrog update of every ball (see the module docs; the affine field of the domain
/// before its update), adding `v·Δt` to `disp`; then, with the updated domain `after`, the
/// periodic wrap and stop faces of [`apply_boundaries`]; returns the largest squared
/// displacement since the last rebuild (`+inf` when some entry is not finite). One parallel
/// pass: every ball is independent, so the results are those of three separate passes.
pub(crate) fn integrate_wrap(
    balls: &mut Balls,
    field: AffineField,
    after: &Domain,
    dt: f64,
    damping: f64,
    disp: &mut [Vector3<f64>],
) -> f64 {
    let any_stop = (0..3).any(|k| !after.is_periodic(k));
    let (pos, vel, spin, force, moment, mass, inertia, fixity) = balls.integration_view();
    let AffineField {
        affine,
        rate,
        centre,
    } = field;
    (
        pos.par_iter_mut(),
        vel.par_iter_mut(),
        spin.par_iter_mut(),
        disp.par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .with_min_len(MIN_BALLS_PER_TASK)
        .map(|(b, (x, v, w, dx))| {
            let fix = fixity[b];
            let inv_m = 1.0 / mass[b];
            let inv_i = 1.0 / inertia[b];
            let f = force[b];
            let t = moment[b];
            if fix == Fixity::FREE {
                for k in 0..3 {
                    let fk = f[k] - damping * f[k].abs() * sign(v[k]);
                    v[k] += fk * inv_m * dt;
                    let tk = t[k] - damping * t[k].abs() * sign(w[k]);
                    w[k] += tk * inv_i * dt;
                }
            } else {
                for k in 0..3 {
                    if fix.velocity(k) {
                        if affine {
                            v[k] = rate[k] * (x[k] - centre[k]);
                        }
                    } else {
                        let fk = f[k] - damping * f[k].abs() * sign(v[k]);
                        v[k] += fk * inv_m * dt;
                    }
                    if !fix.spin(k) {
                        let tk = t[k] - damping * t[k].abs() * sign(w[k]);
                        w[k] += tk * inv_i * dt;
                    }
                }
            }
            let step = *v * dt;
            *x += step;
            *dx += step;
            // Boundaries with the updated domain.
            after.wrap(x);
            if any_stop && after.outside_stop_faces(x) {
                for k in 0..3 {
                    if !fix.velocity(k) {
                        v[k] = 0.0;
                    }
                    if !fix.spin(k) {
                        w[k] = 0.0;
                    }
                }
            }
            // Displacement for the Verlet check (max is exact in any order).
            let s = dx.norm_squared();
            if s.is_finite() { s } else { f64::INFINITY }
        })
        .reduce(|| 0.0, f64::max)
}

/// Wraps positions on periodic axes and stops balls outside stop faces.
pub(crate) fn apply_boundaries(balls: &mut Balls, domain: &Domain) {
    let any_stop = (0..3).any(|k| !domain.is_periodic(k));
    let (pos, vel, spin, _, _, _, _, fixity) = balls.integration_view();
    (pos.par_iter_mut(), vel.par_iter_mut(), spin.par_iter_mut())
        .into_par_iter()
        .enumerate()
        .with_min_len(MIN_BALLS_PER_TASK)
        .for_each(|(b, (x, v, w))| {
            domain.wrap(x);
            if any_stop && domain.outside_stop_faces(x) {
                let fix = fixity[b];
                for k in 0..3 {
                    if !fix.velocity(k) {
                        v[k] = 0.0;
                    }
                    if !fix.spin(k) {
                        w[k] = 0.0;
                    }
                }
            }
        });
}

/// Stable timestep estimate before the safety factor (s); `None` when no ball has stiffness.
/// With `all_contacts`, inactive contacts count too (used before any force exists).
pub(crate) fn stable_timestep<M: ContactModel>(
    balls: &Balls,
    contacts: &ContactSet<M>,
    walls: &WallContactSet<M>,
    all_contacts: bool,
) -> Option<f64> {
    let radius = balls.radius();
    let mass = balls.mass();
    let inertia = balls.inertia();
    let outputs = contacts.outputs();
    let frames = contacts.frames();
    let models = contacts.models();
    let states = contacts.states();
    let dt = (0..balls.len())
        .into_par_iter()
        .with_min_len(MIN_BALLS_PER_TASK)
        .map(|b| {
            let mut kt = Vector3::<f64>::zeros();
            let mut kr = Vector3::<f64>::zeros();
            for &e in contacts.ball_contacts(b) {
                let c = (e >> 1) as usize;
                let o = &outputs[c];
                if !(o.active || all_contacts) {
                    continue;
                }
                let k = models[c].effective_stiffness(&states[c], &contacts.geometry(c, radius));
                let n = frames[c].normal;
                let arm = radius[b] + 0.5 * o.gap;
                for i in 0..3 {
                    let n2 = n[i] * n[i];
                    kt[i] += k.normal * n2 + k.shear * (1.0 - n2);
                    kr[i] += k.twist * n2 + (k.bend + k.shear * arm * arm) * (1.0 - n2);
                }
            }
            for c in walls.ball_range(b) {
                let o = &walls.outputs()[c];
                if !(o.active || all_contacts) || !o.gap.is_finite() {
                    continue;
                }
                let k = walls.models()[c]
                    .effective_stiffness(&walls.states()[c], &walls.geometry(c, radius));
                let n = walls.frames()[c].normal;
                let arm = radius[b] + 0.5 * o.gap;
                for i in 0..3 {
                    let n2 = n[i] * n[i];
                    kt[i] += k.normal * n2 + k.shear * (1.0 - n2);
                    kr[i] += k.twist * n2 + (k.bend + k.shear * arm * arm) * (1.0 - n2);
                }
            }
            // min_i √(m/K_i) = √(m/max_i K_i) exactly (division and √ are monotonic and
            // correctly rounded): two square roots per ball instead of six.
            let (kt, kr) = (kt.max(), kr.max());
            let mut t = f64::INFINITY;
            if kt > 0.0 {
                t = (mass[b] / kt).sqrt();
            }
            if kr > 0.0 {
                t = t.min((inertia[b] / kr).sqrt());
            }
            t
        })
        .reduce(|| f64::INFINITY, f64::min);
    (dt.is_finite() && dt > 0.0).then_some(dt)
}
