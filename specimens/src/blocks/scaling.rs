//! Timestep choice: fixed, automatic from the physical masses, or density scaling.
//!
//! Both automatic modes use the per-block stiffness sums of
//! [`super::contacts::BlockContacts::stiffness_sums`]:
//! `K_t = Σ_c (k_n + k_s)` (N/m) and `K_r = Σ_c [(k_n + k_s)·|x_c − x_b|² + k_twist + k_bend]`
//! (N·m/rad), with the models' effective (dashpot-corrected) stiffnesses. `K_r` includes the
//! lever-arm stiffness of the contact springs about the centroid, which dominates for blocks.
//!
//! * **Automatic**: `Δt = s·min_b min(√(m_b/K_t,b), √(I_min,b/K_r,b))`, `I_min` the smallest
//!   principal physical inertia, `s` the safety factor.
//! * **Density scaling** (quasi-static runs only, dynamics meaningless): `Δt = 1` and each free
//!   block's inertial mass and inertia are replaced by `m_b = K_t,b/s²` and
//!   `I_b = (K_r,b/s²)·1` (isotropic), i.e. the automatic rule solved for the mass with `Δt = 1`.
//!   A Gershgorin bound on the 6×6 block stiffness (both ends of each contact, force–rotation
//!   coupling included) keeps the leapfrog stable for `s ≤ 1`; the default `s = 0.5` leaves
//!   headroom for the Poisson coupling (loop gain `2ν`, docs/models/springnetwork.md §4).
//!   Physical masses are kept for reports.

use nalgebra::{Matrix3, SymmetricEigen};
use serde::{Deserialize, Serialize};

use super::body::RigidBlocks;
use super::contacts::BlockContacts;
use super::context::BlockModel;
use super::error::{BlockError, BlockResult, invalid};

/// How the timestep is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum BlockTimestep {
    /// A fixed step (s), > 0.
    Fixed(f64),
    /// Automatic from physical masses and contact stiffness, with this safety factor in (0, 1].
    Auto(f64),
    /// Density scaling: `Δt = 1` with inertial masses from stiffness, this safety factor in
    /// (0, 1].
    Scaled(f64),
}

impl Default for BlockTimestep {
    fn default() -> Self {
        BlockTimestep::Scaled(0.5)
    }
}

fn check_safety(s: f64) -> BlockResult<()> {
    if !(s.is_finite() && s > 0.0 && s <= 1.0) {
        return Err(invalid("timestep safety factor", s, "in (0, 1]"));
    }
    Ok(())
}

/// The automatic timestep (s) for the physical masses.
pub fn automatic_timestep<M: BlockModel>(
    blocks: &RigidBlocks,
    contacts: &BlockContacts<M>,
    safety: f64,
) -> BlockResult<f64> {
    check_safety(safety)?;
    let (kt, kr) = contacts.stiffness_sums(blocks);
    let mut dt = f64::INFINITY;
    for b in 0..blocks.len() {
        if kt[b] > 0.0 {
            dt = dt.min((blocks.mass[b] / kt[b]).sqrt());
        }
        if kr[b] > 0.0 {
            let i_min = SymmetricEigen::new(blocks.inertia[b]).eigenvalues.min();
            dt = dt.min((i_min / kr[b]).sqrt());
        }
    }
    if !dt.is_finite() {
        return Err(BlockError::NoStiffness);
    }
    Ok(safety * dt)
}

/// Density scaling: sets the inertial mass and inertia of every block with stiffness to
/// `K_t/s²`, `(K_r/s²)·1` (for `Δt = 1`); returns 1.0 (the timestep).
pub fn density_scale<M: BlockModel>(
    blocks: &mut RigidBlocks,
    contacts: &BlockContacts<M>,
    safety: f64,
) -> BlockResult<f64> {
    check_safety(safety)?;
    let (kt, kr) = contacts.stiffness_sums(blocks);
    if kt.iter().all(|&k| k <= 0.0) {
        return Err(BlockError::NoStiffness);
    }
    let f = 1.0 / (safety * safety);
    for b in 0..blocks.len() {
        if kt[b] > 0.0 {
            blocks.inertial_mass[b] = kt[b] * f;
        }
        if kr[b] > 0.0 {
            blocks.inertial_inertia[b] = Matrix3::identity() * (kr[b] * f);
        }
        let w = blocks.omega[b];
        blocks.ang_mom[b] = blocks.world_inertia(b) * w;
    }
    Ok(1.0)
}
