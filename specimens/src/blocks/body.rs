//! Rigid block bodies in struct-of-arrays storage.
//!
//! Each block is a rigid body with its reference point at the volume centroid. Orientation is a
//! unit quaternion `q` taking body-frame vectors to global ones; the body frame is the global
//! frame at creation (`q = 1`), so the body-frame inertia tensor is the geometry's tensor
//! (full, not diagonalised) and the world tensor is `I_w = R·I_b·Rᵀ`.
//!
//! Two sets of mass properties are kept: the **physical** ones (`ρ·V`, `ρ·I`, used for reports
//! and for the automatic timestep) and the **inertial** ones that the law of motion divides by.
//! They are equal unless density scaling ([`super::scaling`]) replaced the inertial ones.
//!
//! Units: SI (or consistent model units): m, kg, kg·m², m/s, rad/s, N, N·m, Pa.

use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{BlockResult, invalid};
use crate::body::Fixity;
use crate::geometry::BlockSet;

/// The rigid blocks of an assembly (SoA). Index `b` is the position of the block in the
/// [`BlockSet`] it was built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigidBlocks {
    /// Stable geometry id of each block ([`crate::geometry::Block::id`]).
    pub id: Vec<usize>,
    /// Group tag (e.g. 0 original, 1 replica).
    pub group: Vec<u32>,
    /// Current centroid (m).
    pub pos: Vec<Vector3<f64>>,
    /// Centroid at creation (m); `pos − pos0` is the displacement.
    pub pos0: Vec<Vector3<f64>>,
    /// Generating seed at creation (m), for Laguerre blocks; `None` otherwise.
    pub seed0: Vec<Option<Vector3<f64>>>,
    /// Orientation: body → global rotation.
    pub orient: Vec<UnitQuaternion<f64>>,
    /// Centroid velocity (m/s), at the half step (leapfrog). Fixed components hold the
    /// prescribed value.
    pub vel: Vec<Vector3<f64>>,
    /// Angular velocity (rad/s), global components, at the half step. Fixed components hold
    /// the prescribed value.
    pub omega: Vec<Vector3<f64>>,
    /// Angular momentum about the centroid (kg·m²/s), global components, from the inertial
    /// inertia; the state variable of free rotation.
    pub ang_mom: Vec<Vector3<f64>>,
    /// Block volume (m³).
    pub volume: Vec<f64>,
    /// Physical mass `ρ·V` (kg).
    pub mass: Vec<f64>,
    /// Physical inertia tensor about the centroid in the body frame (kg·m²).
    pub inertia: Vec<Matrix3<f64>>,
    /// Mass the law of motion uses (kg): physical, or density-scaled.
    pub inertial_mass: Vec<f64>,
    /// Inertia tensor the law of motion uses, body frame (kg·m²).
    pub inertial_inertia: Vec<Matrix3<f64>>,
    /// Per-component fixity (velocity x, y, z; spin x, y, z).
    pub fixity: Vec<Fixity>,
    /// Resultant force of the last force computation (N): contacts plus applied loads.
    pub force: Vec<Vector3<f64>>,
    /// Resultant moment about the centroid of the last force computation (N·m).
    pub moment: Vec<Vector3<f64>>,
    /// Applied external force (N) and its point of application relative to the centroid (m,
    /// global components); added to `force`, its moment to `moment`, and its `r ⊗ F` to the
    /// block stress (a facet load).
    pub applied: Vec<Vec<(Vector3<f64>, Vector3<f64>)>>,
    /// Block stress of the last force computation (Pa, tension positive, symmetric):
    /// `σ = (1/V)·Σ (x_c − x_b) ⊗ F_c` over contacts and applied loads.
    pub stress: Vec<Matrix3<f64>>,
}

impl RigidBlocks {
    /// Rigid bodies for every block of `set`, with density `density` (kg/m³), at rest, free,
    /// orientation identity; mass and inertia from the geometry's mass properties.
    pub fn from_set(set: &BlockSet, density: f64) -> BlockResult<Self> {
        if !(density.is_finite() && density > 0.0) {
            return Err(invalid("density", density, "finite, > 0"));
        }
        let n = set.len();
        let mut rb = RigidBlocks {
            id: Vec::with_capacity(n),
            group: Vec::with_capacity(n),
            pos: Vec::with_capacity(n),
            pos0: Vec::with_capacity(n),
            seed0: Vec::with_capacity(n),
            orient: vec![UnitQuaternion::identity(); n],
            vel: vec![Vector3::zeros(); n],
            omega: vec![Vector3::zeros(); n],
            ang_mom: vec![Vector3::zeros(); n],
            volume: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            inertia: Vec::with_capacity(n),
            inertial_mass: Vec::with_capacity(n),
            inertial_inertia: Vec::with_capacity(n),
            fixity: vec![Fixity::FREE; n],
            force: vec![Vector3::zeros(); n],
            moment: vec![Vector3::zeros(); n],
            applied: vec![Vec::new(); n],
            stress: vec![Matrix3::zeros(); n],
        };
        for b in &set.blocks {
            let mp = b.shape.mass_properties();
            if !(mp.volume > 0.0) {
                return Err(invalid(
                    "block volume",
                    mp.volume,
                    &format!("> 0 (block id {})", b.id),
                ));
            }
            rb.id.push(b.id);
            rb.group.push(b.group);
            rb.pos.push(mp.centroid.coords);
            rb.pos0.push(mp.centroid.coords);
            rb.seed0.push(b.seed.map(|s| s.coords));
            rb.volume.push(mp.volume);
            rb.mass.push(density * mp.volume);
            rb.inertia.push(mp.inertia * density);
            rb.inertial_mass.push(density * mp.volume);
            rb.inertial_inertia.push(mp.inertia * density);
        }
        Ok(rb)
    }

    /// Drops the blocks `k` with `remove[k]` (same length as the blocks), keeping the order
    /// of the others.
    pub fn retain_mask(&mut self, remove: &[bool]) {
        fn keep<T>(v: &mut Vec<T>, remove: &[bool]) {
            let mut it = remove.iter();
            v.retain(|_| !*it.next().unwrap_or(&false));
        }
        keep(&mut self.id, remove);
        keep(&mut self.group, remove);
        keep(&mut self.pos, remove);
        keep(&mut self.pos0, remove);
        keep(&mut self.seed0, remove);
        keep(&mut self.orient, remove);
        keep(&mut self.vel, remove);
        keep(&mut self.omega, remove);
        keep(&mut self.ang_mom, remove);
        keep(&mut self.volume, remove);
        keep(&mut self.mass, remove);
        keep(&mut self.inertia, remove);
        keep(&mut self.inertial_mass, remove);
        keep(&mut self.inertial_inertia, remove);
        keep(&mut self.fixity, remove);
        keep(&mut self.force, remove);
        keep(&mut self.moment, remove);
        keep(&mut self.applied, remove);
        keep(&mut self.stress, remove);
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no blocks.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Displacement of the centroid since creation (m).
    pub fn displacement(&self, b: usize) -> Vector3<f64> {
        self.pos[b] - self.pos0[b]
    }

    /// World-frame inertial inertia tensor `R·I_b·Rᵀ` (kg·m²).
    pub fn world_inertia(&self, b: usize) -> Matrix3<f64> {
        let r = self.orient[b].to_rotation_matrix().into_inner();
        r * self.inertial_inertia[b] * r.transpose()
    }

    /// A point fixed to block `b` whose position at creation was `p0` (m), now (m).
    pub fn material_point(&self, b: usize, p0: &Point3<f64>) -> Vector3<f64> {
        self.pos[b] + self.orient[b] * (p0.coords - self.pos0[b])
    }

    /// Sets the velocity (m/s) and spin (rad/s) of block `b`, and its angular momentum to
    /// match (`L = I_w·ω`).
    pub fn set_velocity(&mut self, b: usize, vel: Vector3<f64>, omega: Vector3<f64>) {
        self.vel[b] = vel;
        self.omega[b] = omega;
        self.ang_mom[b] = self.world_inertia(b) * omega;
    }

    /// Fixes components of block `b` (their current velocity/spin is the prescribed value).
    pub fn fix(&mut self, b: usize, fixity: Fixity) {
        self.fixity[b] = self.fixity[b].union(fixity);
    }

    /// Translational plus rotational kinetic energy of the inertial masses (J):
    /// `½·m·v² + ½·ω·I_w·ω`.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|b| {
                let iw = self.world_inertia(b);
                0.5 * self.inertial_mass[b] * self.vel[b].norm_squared()
                    + 0.5 * self.omega[b].dot(&(iw * self.omega[b]))
            })
            .sum()
    }

    /// Total angular momentum about the origin (kg·m²/s): `Σ (x × m·v + L)`.
    pub fn total_angular_momentum(&self) -> Vector3<f64> {
        (0..self.len())
            .map(|b| self.pos[b].cross(&(self.vel[b] * self.inertial_mass[b])) + self.ang_mom[b])
            .sum()
    }
}
