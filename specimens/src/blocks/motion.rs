//! The law of motion of rigid blocks: leapfrog translation, angular-momentum rotation with a
//! quaternion update, local damping, per-component fixity.
//!
//! ## Translation (per free component `k`)
//! `F_k ← F_k − α·|F_k|·sign(v_k)` (local non-viscous damping, α ∈ [0, 1), `sign(0) = 0`, `v_k`
//! the velocity entering the update), `v_k ← v_k + F_k/m·Δt`, then `x ← x + v·Δt`. Fixed
//! components keep their prescribed velocity.
//!
//! ## Rotation
//! The state is the angular momentum `L` about the centroid (global components), so a
//! torque-free body conserves `L` exactly whatever its inertia:
//! 1. damping on the moment, per global component, with the sign of `ω_k`;
//! 2. `L ← L + M·Δt`;
//! 3. `ω ← ω(L, q)`, a predictor `q½ = exp(ω·Δt/2)·q`, then `ω½ = ω(L, q½)` and
//!    `q ← exp(ω½·Δt)·q` (second-order midpoint rule; `ω½` is stored).
//!
//! `ω(L, q)` solves `I_w·ω = L` with `I_w = R(q)·I_b·Rᵀ`. With fixed spin components it solves the
//! constrained system instead: each fixed row of `I_w·ω = L` is replaced by `ω_k = prescribed`,
//! i.e. the reaction moment acts only about fixed axes; `L` is then reset to `I_w(q½)·ω½`.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::body::RigidBlocks;

/// The sign of `v` as −1, 0 or 1 (0 for ±0; the local damping's direction).
#[inline]
pub(super) fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Removes the round-off drift of a product of unit quaternions.
#[inline]
fn renormalised(q: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(q.into_inner())
}

/// Spin from angular momentum at orientation `q`, honouring fixed spin components.
fn spin(
    inertia_body: &Matrix3<f64>,
    q: &UnitQuaternion<f64>,
    l: &Vector3<f64>,
    prescribed: &Vector3<f64>,
    fixed: [bool; 3],
) -> (Vector3<f64>, Matrix3<f64>) {
    let r = q.to_rotation_matrix().into_inner();
    let iw = r * inertia_body * r.transpose();
    if fixed == [true; 3] {
        return (*prescribed, iw);
    }
    let mut a = iw;
    let mut rhs = *l;
    for k in 0..3 {
        if fixed[k] {
            a.set_row(k, &Vector3::ith(k, 1.0).transpose());
            rhs[k] = prescribed[k];
        }
    }
    let w = a.lu().solve(&rhs).unwrap_or(*prescribed);
    (w, iw)
}

/// One leapfrog update of every block with timestep `dt` (s) and local damping `alpha`, from
/// the forces and moments in `blocks.force` / `blocks.moment`. Returns `Σ (|v|² + |ω|²)` of
/// the updated blocks (m²/s² and 1/s² summed as numbers): finite exactly when every velocity
/// and spin is (the divergence guard's every-cycle test, [`super::energy`]).
pub fn integrate(blocks: &mut RigidBlocks, dt: f64, alpha: f64) -> f64 {
    let mut motion = 0.0;
    for b in 0..blocks.len() {
        let fix = blocks.fixity[b];
        let m = blocks.inertial_mass[b];
        let f = blocks.force[b];
        let v = &mut blocks.vel[b];
        for k in 0..3 {
            if !fix.velocity(k) {
                let fk = f[k] - alpha * f[k].abs() * sign(v[k]);
                v[k] += fk / m * dt;
            }
        }
        let v = *v;
        blocks.pos[b] += v * dt;

        let fixed = [fix.spin(0), fix.spin(1), fix.spin(2)];
        let q = blocks.orient[b];
        let w_old = blocks.omega[b];
        if fixed == [true; 3] {
            // Prescribed spin: the reaction moment balances everything.
            let w = w_old;
            blocks.orient[b] = renormalised(UnitQuaternion::from_scaled_axis(w * dt) * q);
            blocks.ang_mom[b] = blocks.world_inertia(b) * w;
            motion += v.norm_squared() + w.norm_squared();
            continue;
        }
        let mut mo = blocks.moment[b];
        for k in 0..3 {
            mo[k] -= alpha * mo[k].abs() * sign(w_old[k]);
        }
        let l = blocks.ang_mom[b] + mo * dt;
        let ib = blocks.inertial_inertia[b];
        let (w0, _) = spin(&ib, &q, &l, &w_old, fixed);
        let q_half = UnitQuaternion::from_scaled_axis(w0 * (0.5 * dt)) * q;
        let (w, iw_half) = spin(&ib, &q_half, &l, &w_old, fixed);
        blocks.orient[b] = renormalised(UnitQuaternion::from_scaled_axis(w * dt) * q);
        blocks.omega[b] = w;
        blocks.ang_mom[b] = if fixed.iter().any(|&x| x) {
            iw_half * w
        } else {
            l
        };
        motion += v.norm_squared() + w.norm_squared();
    }
    motion
}
