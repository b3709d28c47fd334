//! Initial contact forces from a stress tensor: a specimen that starts in equilibrium under σ.
//!
//! [`BlockAssembly::install_stress`] gives every bonded contact the force on end 1
//! `F = σ·n·A` (N, global; `n` the contact normal from end 1 to end 2, `A` the face area,
//! σ in Pa, tension positive), the traction of σ on end 1's face.
//!
//! ## Spring part and Poisson part
//! A spring-network contact's total force is its spring force plus the Poisson force
//! `F_P = ν·((tr σ̄)·I − σ̄)·n·A` from the blocks' mean stress σ̄ of the previous step.
//! The installed **total** is `σ·n·A`, so the stored spring force is `σ·n·A − F_P(σ)`
//! ([`super::BlockModel::preload`]): with every block's stress equal to σ (below), the next
//! step's Poisson force is again `F_P(σ)` and the contact carries exactly `σ·n` per unit area.
//! The spring part is then `(σ − ν((tr σ)I − σ))·n·A = E·ε·n·A`, the traction of the elastic
//! strain `ε = ((1+ν)σ − ν(tr σ)I)/E` that σ produces in the isotropic continuum the corrected
//! lattice models, so the preloaded springs are the ones a loading to σ would have left.
//! Installing `σ·n·A` as spring force instead would add `F_P` on top: the interior would stay
//! balanced (a uniform extra traction) but the boundary would not, and the specimen would
//! creep to a different state.
//!
//! ## Equilibrium
//! The block stresses and resultants are recomputed right away from the installed forces and
//! the applied facet loads. A block whose faces all carry a contact or the facet traction of
//! the same σ ([`super::boundary::apply_facet_traction`]) then has zero resultant force and
//! moment and block stress exactly σ (`Σ (x_f − x_b) ⊗ σ·n_f·A_f = V·σ`), so the assembly is
//! at rest: cycling changes nothing (mechanical ratio at round-off). Faces with neither (area
//! filter, unloaded boundary) leave the block unbalanced by `σ·n_f·A_f`, which is physical:
//! such a face is traction free.

use contact_api::ContactEnds;
use nalgebra::Matrix3;

use super::assembly::BlockAssembly;
use super::context::BlockModel;
use super::error::{BlockResult, invalid};

impl<M: BlockModel> BlockAssembly<M> {
    /// Installs the initial contact forces of the uniform stress `sigma` (Pa, tension positive,
    /// symmetric) at every contact (see the module docs), then recomputes resultants and block
    /// stresses. Errors when σ is not finite and symmetric, or when a contact is not bonded or
    /// its model cannot be preloaded (e.g. the linear law).
    pub fn install_stress(&mut self, sigma: &Matrix3<f64>) -> BlockResult<()> {
        if sigma.iter().any(|x| !x.is_finite())
            || (sigma - sigma.transpose()).amax() > 1e-12 * sigma.amax()
        {
            return Err(invalid(
                "initial stress",
                format!("{sigma:?}"),
                "finite and symmetric",
            ));
        }
        let b = &self.blocks;
        let c = &mut self.contacts;
        for k in 0..c.i.len() {
            let (i, j) = (c.i[k], c.j[k]);
            let area = match c.geometry[k].ends {
                ContactEnds::Faces { area, .. } => area,
                _ => 0.0,
            };
            let frame = &c.frame[k];
            let n = frame.normal;
            let total = sigma * n * area;
            let ctx = M::block_context(frame, sigma, sigma);
            let local = frame.to_local(&total);
            if !c.model[k].preload(&mut c.state[k], &c.geometry[k], &local, &ctx) {
                return Err(invalid(
                    "initial stress at contact",
                    format!("{k} (blocks {i}, {j}), model {}", M::NAME),
                    "a bonded contact of a model that can be preloaded",
                ));
            }
            let pa = b.material_point(i, &c.point0[k].into());
            let pb = b.material_point(j, &c.point0[k].into());
            c.load[k].point = (pa + pb) * 0.5;
            let resp = c.model[k].current_response(&c.state[k]);
            c.load[k].force = frame.to_global(&resp.force);
            c.load[k].moment = frame.to_global(&resp.moment);
        }
        self.refresh_resultants();
        Ok(())
    }
}
