//! [`BlockAssembly<M>`]: rigid blocks, their contacts and the cycle.
//!
//! One cycle: (1) law of motion ([`super::motion::integrate`]) from the last resultants;
//! (2) every contact model steps with the new motion and the **previous** cycle's block
//! stresses (Jacobi lag, docs/assembly.md §10); (3) resultants and block stresses are gathered.
//! A fresh assembly has zero forces and stresses.

use contact_api::Method;
use serde::{Deserialize, Serialize};

use super::body::RigidBlocks;
use super::contacts::BlockContacts;
use super::context::BlockModel;
use super::error::{BlockResult, invalid};
use super::motion::integrate;
use super::scaling::{BlockTimestep, automatic_timestep, density_scale};
use crate::geometry::{BlockContact, BlockSet};

/// Parameters of a block assembly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlockParams {
    /// Density ρ (kg/m³) of the physical masses.
    pub density: f64,
    /// Local damping α ∈ [0, 1).
    pub damping: f64,
    /// Timestep rule.
    pub timestep: BlockTimestep,
    /// PFC "solve elastic": suspend every failure/slip limit of the models.
    pub elastic_only: bool,
}

impl Default for BlockParams {
    /// ρ = 2670, α = 0.7, density scaling with safety 0.5 (docs/protocols.md §3).
    fn default() -> Self {
        BlockParams {
            density: 2670.0,
            damping: 0.7,
            timestep: BlockTimestep::default(),
            elastic_only: false,
        }
    }
}

/// Rigid blocks with a fixed list of face contacts driven by model `M`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound(serialize = "", deserialize = ""))]
pub struct BlockAssembly<M: BlockModel> {
    /// The bodies.
    pub blocks: RigidBlocks,
    /// The contacts.
    pub contacts: BlockContacts<M>,
    /// Parameters.
    pub params: BlockParams,
    /// Timestep in use (s; 1 under density scaling).
    pub dt: f64,
    /// Cycles run.
    pub cycles: u64,
    /// The divergence guard's budget and the energy balance ([`super::energy`]); not saved.
    #[serde(skip)]
    pub(crate) watch: super::energy::BlockWatch,
    /// Blocks whose stress is borrowed from their neighbours ([`Self::borrow_stress`]), with
    /// the contacts and areas to borrow from; empty: none.
    #[serde(default)]
    borrowed: Vec<(usize, Vec<(usize, f64)>)>,
}

impl<M: BlockModel> BlockAssembly<M> {
    /// An assembly of `set` with the face contacts `list` (indices into `set`), every contact a
    /// copy of `template` with `method` applied, bonded when `bond`. The timestep (and density
    /// scaling) is set from the initial stiffness.
    pub fn new(
        set: &BlockSet,
        list: &[BlockContact],
        template: &M,
        method: Option<&Method>,
        bond: bool,
        params: BlockParams,
    ) -> BlockResult<Self> {
        if !(params.damping >= 0.0 && params.damping < 1.0) {
            return Err(invalid("local damping", params.damping, "in [0, 1)"));
        }
        let blocks = RigidBlocks::from_set(set, params.density)?;
        let contacts = BlockContacts::new(&blocks, list, template, method, bond)?;
        let mut a = BlockAssembly {
            blocks,
            contacts,
            params,
            dt: 0.0,
            cycles: 0,
            watch: Default::default(),
            borrowed: Vec::new(),
        };
        a.update_timestep()?;
        Ok(a)
    }

    /// Recomputes the timestep (and the scaled masses) from the current contact stiffness.
    pub fn update_timestep(&mut self) -> BlockResult<()> {
        self.dt = match self.params.timestep {
            BlockTimestep::Fixed(dt) => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(invalid("timestep", dt, "finite, > 0"));
                }
                dt
            }
            BlockTimestep::Auto(s) => automatic_timestep(&self.blocks, &self.contacts, s)?,
            BlockTimestep::Scaled(s) => density_scale(&mut self.blocks, &self.contacts, s)?,
        };
        Ok(())
    }

    /// Runs `n` cycles. Stops at once with [`BlockError::NonFinite`] or
    /// [`BlockError::Diverged`] when the run diverges (the divergence guard,
    /// [`super::energy`]).
    pub fn cycle(&mut self, n: u64) -> BlockResult<()> {
        self.guard_start(n);
        for _ in 0..n {
            let old = self.booking().then(|| self.book_before());
            let motion = integrate(&mut self.blocks, self.dt, self.params.damping);
            if let Some(old) = &old {
                self.book_after_motion(old);
            }
            self.contacts
                .step(&self.blocks, self.dt, self.params.elastic_only);
            self.contacts.gather(&mut self.blocks);
            self.lend_stress();
            self.cycles += 1;
            if old.is_some() {
                self.book_after_gather();
            }
            self.guard_check(motion)?;
        }
        Ok(())
    }

    /// Recomputes resultants and stresses from the stored contact loads and the current
    /// applied loads (no motion, no model step).
    pub fn refresh_resultants(&mut self) {
        self.contacts.gather(&mut self.blocks);
        self.lend_stress();
    }

    /// From now on each block of `ids` takes as its stress the contact-area-weighted mean of
    /// its other neighbours' stresses (zero with none), in place of its own contact sum.
    ///
    /// Why: a held loading block (a platen piece) takes a reaction from its holder that is no
    /// contact, so `(1/V)·Σ r ⊗ F` over its contacts alone is not a stress of the material:
    /// on a thin piece it grows as the piece thins, and through the Poisson correction of its
    /// contacts (which uses the mean of both blocks' stresses) it blows the run up. The
    /// neighbours' stress is what the material at the loaded face carries.
    pub fn borrow_stress(&mut self, ids: &[usize]) {
        let mut lender = vec![false; self.blocks.len()];
        for &b in ids {
            lender[b] = true;
        }
        let mut from: Vec<Vec<(usize, f64)>> = vec![Vec::new(); self.blocks.len()];
        for k in 0..self.contacts.len() {
            let (a, b) = (self.contacts.i[k], self.contacts.j[k]);
            let area = match self.contacts.geometry[k].ends {
                contact_api::ContactEnds::Faces { area, .. } => area,
                _ => 0.0,
            };
            if lender[a] && !lender[b] {
                from[a].push((b, area));
            } else if lender[b] && !lender[a] {
                from[b].push((a, area));
            }
        }
        self.borrowed = ids
            .iter()
            .map(|&b| (b, std::mem::take(&mut from[b])))
            .collect();
        self.lend_stress();
    }

    fn lend_stress(&mut self) {
        for (b, from) in &self.borrowed {
            let total: f64 = from.iter().map(|(_, a)| a).sum();
            let mut s = nalgebra::Matrix3::zeros();
            if total > 0.0 {
                for (n, a) in from {
                    s += self.blocks.stress[*n] * (*a / total);
                }
            }
            self.blocks.stress[*b] = s;
        }
    }

    /// Deletes the blocks `k` with `remove[k]` and every contact touching them (the others keep
    /// their state and force; indices are compacted, order kept), then recomputes resultants and
    /// block stresses. Faces left without a contact are traction free. The timestep (and density
    /// scaling) is **not** recomputed: call [`Self::update_timestep`] if the stiffness sums
    /// changed enough to matter. Returns the number of contacts removed.
    pub fn remove_blocks(&mut self, remove: &[bool]) -> BlockResult<usize> {
        let nb = self.blocks.len();
        if remove.len() != nb {
            return Err(invalid(
                "block removal mask",
                format!("{} entries", remove.len()),
                &format!("one per block ({nb})"),
            ));
        }
        let mut map = vec![usize::MAX; nb];
        let mut next = 0;
        for k in 0..nb {
            if !remove[k] {
                map[k] = next;
                next += 1;
            }
        }
        self.blocks.retain_mask(remove);
        let removed = self.contacts.retain_ends(&map);
        // Borrowed stresses follow their blocks; a removed block neither borrows nor lends.
        if !self.borrowed.is_empty() {
            let ids: Vec<usize> = self
                .borrowed
                .iter()
                .filter_map(|(b, _)| (map[*b] != usize::MAX).then_some(map[*b]))
                .collect();
            self.borrow_stress(&ids);
        }
        self.refresh_resultants();
        Ok(removed)
    }

    /// Mechanical ratio (average): `Σ|F_unbalanced| / Σ|F_contact|` over free blocks, with the
    /// contact-force sum over each free block's contacts (0 when nothing is loaded).
    pub fn mechanical_ratio(&self) -> f64 {
        let b = &self.blocks;
        let free: Vec<bool> = (0..b.len()).map(|k| b.fixity[k].0 == 0).collect();
        let unbalanced: f64 = (0..b.len())
            .filter(|&k| free[k])
            .map(|k| b.force[k].norm())
            .sum();
        let mut applied = 0.0;
        for k in 0..self.contacts.len() {
            let f = self.contacts.load[k].force.norm();
            applied += f * (free[self.contacts.i[k]] as u8 + free[self.contacts.j[k]] as u8) as f64;
        }
        if applied > 0.0 {
            unbalanced / applied
        } else {
            0.0
        }
    }
}
