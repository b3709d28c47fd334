//! Stress boundary conditions on block faces: applied facet tractions and roller faces.
//!
//! * **Facet traction** ([`apply_facet_traction`]): each selected exposed face `f` of a block
//!   gets the force `σ·n_f·A_f` (N; `n_f` the face's outward normal, `A_f` its area, σ in Pa,
//!   tension positive, so a tensile σ pulls the face outward) applied at the face's area
//!   centroid. It enters the block's resultant force and moment and, as docs/assembly.md §10 says, its
//!   `r ⊗ F` enters the block stress of the Poisson correction. The load is a *dead* load: its
//!   direction and lever arm `r = x_f − x_b` (global components, taken when applied) do not
//!   follow the block's rotation, which is consistent with the small-strain decks it serves.
//!   A block whose faces all carry either a contact or the traction of a uniform σ has block
//!   stress exactly σ (Gauss: `Σ_f (x_f − x_b) ⊗ σ·n_f·A_f = V·σ`).
//! * **Roller** ([`fix_rollers`]): a block with a face on box wall `w` (axis `a = w/2`) gets its
//!   velocity component `a` fixed at zero and its spins about the two other axes fixed at zero,
//!   so the face can neither move along its normal nor tilt; it slides freely in its plane.
//!   The roller reaction is not counted in the block stress (it is not a facet load); for a
//!   pre-stressed specimen apply the initial traction on the roller faces as well, so the
//!   reaction starts at zero.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use super::body::RigidBlocks;
use super::error::{BlockResult, invalid};
use crate::body::Fixity;
use crate::geometry::polyhedron::polygon_measures;
use crate::geometry::{BlockSet, FaceTag};

/// What [`apply_facet_traction`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FacetLoadReport {
    /// Faces loaded.
    pub faces: usize,
    /// Blocks with at least one loaded face.
    pub blocks: usize,
    /// Sum of the loaded face areas (m²).
    pub area: f64,
    /// Sum of the applied forces (N) (zero for a closed surface under a uniform σ).
    pub total_force: Vector3<f64>,
}

fn check_stress(sigma: &Matrix3<f64>) -> BlockResult<()> {
    if sigma.iter().any(|x| !x.is_finite()) {
        return Err(invalid(
            "stress tensor",
            format!("{sigma:?}"),
            "finite components",
        ));
    }
    if (sigma - sigma.transpose()).amax() > 1e-12 * sigma.amax() {
        return Err(invalid(
            "stress tensor",
            format!("{sigma:?}"),
            "symmetric (σ_ij = σ_ji)",
        ));
    }
    Ok(())
}

/// Applies the traction of the uniform stress `sigma` (Pa, tension positive, symmetric) on every
/// face of `set` whose tag satisfies `select`, as facet loads of `blocks` (which must have been
/// built from `set`, same order, not yet moved). Appends to the existing applied loads.
pub fn apply_facet_traction(
    set: &BlockSet,
    blocks: &mut RigidBlocks,
    sigma: &Matrix3<f64>,
    mut select: impl FnMut(FaceTag) -> bool,
) -> BlockResult<FacetLoadReport> {
    check_stress(sigma)?;
    if set.len() != blocks.len() {
        return Err(invalid(
            "facet traction blocks",
            format!("{} geometry blocks, {} bodies", set.len(), blocks.len()),
            "the bodies built from this block set",
        ));
    }
    let mut rep = FacetLoadReport::default();
    for (k, b) in set.blocks.iter().enumerate() {
        let mut any = false;
        for f in b.shape.faces() {
            if !select(f.tag) {
                continue;
            }
            let (area, _, centroid) = polygon_measures(b.shape.vertices(), &f.vertices);
            let force = sigma * f.plane.normal.into_inner() * area;
            blocks.applied[k].push((force, centroid.coords - blocks.pos0[k]));
            rep.faces += 1;
            rep.area += area;
            rep.total_force += force;
            any = true;
        }
        rep.blocks += any as usize;
    }
    Ok(rep)
}

/// Fixes every block of `set` with a face tagged `Boundary(w)` for a `w` in `walls` (0 = −x,
/// 1 = +x, 2 = −y, 3 = +y, 4 = −z, 5 = +z) as a roller on that wall (see the module docs);
/// returns the number of blocks fixed. The fixed components are set to zero.
pub fn fix_rollers(
    set: &BlockSet,
    blocks: &mut RigidBlocks,
    walls: &[usize],
) -> BlockResult<usize> {
    if let Some(w) = walls.iter().find(|&&w| w >= 6) {
        return Err(invalid("roller wall", w, "0..=5 (2·axis + side)"));
    }
    if set.len() != blocks.len() {
        return Err(invalid(
            "roller blocks",
            format!("{} geometry blocks, {} bodies", set.len(), blocks.len()),
            "the bodies built from this block set",
        ));
    }
    let mut n = 0;
    for (k, b) in set.blocks.iter().enumerate() {
        let mut fix = Fixity::FREE;
        for f in b.shape.faces() {
            if let FaceTag::Boundary(w) = f.tag
                && walls.contains(&w)
            {
                let a = w / 2;
                fix = fix
                    .union(Fixity::velocity_axis(a))
                    .union(Fixity(1 << (3 + (a + 1) % 3)))
                    .union(Fixity(1 << (3 + (a + 2) % 3)));
            }
        }
        if fix != Fixity::FREE {
            let (mut v, mut w) = (blocks.vel[k], blocks.omega[k]);
            for c in 0..3 {
                if fix.velocity(c) {
                    v[c] = 0.0;
                }
                if fix.spin(c) {
                    w[c] = 0.0;
                }
            }
            blocks.set_velocity(k, v, w);
            blocks.fix(k, fix);
            n += 1;
        }
    }
    Ok(n)
}
