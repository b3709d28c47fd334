//! Block–block contacts: a fixed list from the tessellation, generic over the contact model.
//!
//! ## Kinematics (per contact, per step)
//! * Contact point: the face centroid `p⁰` moves rigidly with **both** blocks and the contact
//!   takes the mean, `x_c = ½·[(x_1 + R_1·(p⁰ − x⁰_1)) + (x_2 + R_2·(p⁰ − x⁰_2))]`.
//! * Normal: the face normal `n⁰` (end 1 → end 2) turned with the mean rotation,
//!   `n = (R_1·n⁰ + R_2·n⁰)/|…|`; the frame is transported to it (minimal rotation, then the
//!   twist `½(ω_1 + ω_2)·n·Δt`), so stored shear forces and moments turn with the pair.
//! * Relative motion of end 2 with respect to end 1 at `x_c` over the step:
//!   `du = [(v_2 + ω_2 × (x_c − x_2)) − (v_1 + ω_1 × (x_c − x_1))]·Δt`, `dθ = (ω_2 − ω_1)·Δt`,
//!   both in frame components; the gap accumulates `du.x` (opening positive, 0 at creation).
//! * The model's force (on end 1, tension positive) and moment act at `x_c`: block 1 gets `F`
//!   and `(x_c − x_1) × F + M`, block 2 gets `−F` and `(x_c − x_2) × (−F) − M`.
//!
//! ## Determinism
//! The model steps run in parallel (rayon) into per-contact slots; forces, moments and block
//! stresses are then gathered serially in contact order, so results do not depend on the
//! number of threads.

use contact_api::{
    ContactFrame, ContactGeometry, ContactModel, ContactResponse, Method, StepInput,
};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::body::RigidBlocks;
use super::context::BlockModel;
use super::error::{BlockResult, invalid};
use crate::geometry::BlockContact;

/// Contacts below this count run serially (rayon overhead).
const PARALLEL_MIN: usize = 4096;

/// One contact's result of a step, in global components.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactLoad {
    /// Contact point (m).
    pub point: Vector3<f64>,
    /// Force on end 1 (N); end 2 gets the opposite.
    pub force: Vector3<f64>,
    /// Internal moment on end 1 (N·m); end 2 gets the opposite.
    pub moment: Vector3<f64>,
}

/// The fixed contact list of a block assembly (SoA), every contact with its own model value
/// (stiffness is per contact: `kn = E/h`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound(serialize = "", deserialize = ""))]
pub struct BlockContacts<M: ContactModel> {
    /// End 1 (block index).
    pub i: Vec<usize>,
    /// End 2 (block index).
    pub j: Vec<usize>,
    /// Face centroid at creation (m).
    pub point0: Vec<Vector3<f64>>,
    /// Face normal at creation (unit, end 1 → end 2).
    pub normal0: Vec<Vector3<f64>>,
    /// Current frame.
    pub frame: Vec<ContactFrame>,
    /// Current geometry (gap, `Faces { area, length: h }`).
    pub geometry: Vec<ContactGeometry>,
    /// Model parameters of each contact.
    pub model: Vec<M>,
    /// Model state of each contact.
    pub state: Vec<M::State>,
    /// Last loads (global components); the frame-component response is
    /// `model.current_response(state)`.
    pub load: Vec<ContactLoad>,
}

impl<M: BlockModel> BlockContacts<M> {
    /// Contacts for the face contacts `list` (block indices into `blocks`), each with a copy
    /// of `template`, the stiffness `method` applied (e.g. `ComputeStiffness`,
    /// `Deformability`; `None` to keep the template's), then bonded (`Method::Bond` at gap 0).
    pub fn new(
        blocks: &RigidBlocks,
        list: &[BlockContact],
        template: &M,
        method: Option<&Method>,
        bond: bool,
    ) -> BlockResult<Self> {
        template.validate()?;
        let n = list.len();
        let mut c = BlockContacts {
            i: Vec::with_capacity(n),
            j: Vec::with_capacity(n),
            point0: Vec::with_capacity(n),
            normal0: Vec::with_capacity(n),
            frame: Vec::with_capacity(n),
            geometry: Vec::with_capacity(n),
            model: Vec::with_capacity(n),
            state: Vec::with_capacity(n),
            load: vec![ContactLoad::default(); n],
        };
        for (k, bc) in list.iter().enumerate() {
            if bc.i >= blocks.len() || bc.j >= blocks.len() || bc.i == bc.j {
                return Err(invalid(
                    "contact ends",
                    format!("({}, {}) at contact {k}", bc.i, bc.j),
                    "two distinct block indices",
                ));
            }
            let geometry = ContactGeometry::faces(bc.area, bc.h);
            let mut model = template.clone();
            let mut state = M::State::default();
            if let Some(m) = method {
                model.apply_method(&mut state, &geometry, m)?;
            }
            if bond {
                model.apply_method(
                    &mut state,
                    &geometry,
                    &Method::Bond {
                        gap: Default::default(),
                    },
                )?;
            }
            c.i.push(bc.i);
            c.j.push(bc.j);
            c.point0.push(bc.centroid.coords);
            c.normal0.push(bc.normal);
            c.frame.push(ContactFrame::from_normal(bc.normal));
            c.geometry.push(geometry);
            c.model.push(model);
            c.state.push(state);
        }
        Ok(c)
    }

    /// Keeps the contacts whose two ends survive a block deletion, renumbering the ends by
    /// `map` (old block index → new, `usize::MAX` for a deleted block); returns how many
    /// contacts were dropped.
    pub fn retain_ends(&mut self, map: &[usize]) -> usize {
        let drop: Vec<bool> = (0..self.len())
            .map(|k| map[self.i[k]] == usize::MAX || map[self.j[k]] == usize::MAX)
            .collect();
        fn keep<T>(v: &mut Vec<T>, drop: &[bool]) {
            let mut it = drop.iter();
            v.retain(|_| !*it.next().unwrap_or(&false));
        }
        keep(&mut self.i, &drop);
        keep(&mut self.j, &drop);
        keep(&mut self.point0, &drop);
        keep(&mut self.normal0, &drop);
        keep(&mut self.frame, &drop);
        keep(&mut self.geometry, &drop);
        keep(&mut self.model, &drop);
        keep(&mut self.state, &drop);
        keep(&mut self.load, &drop);
        for k in 0..self.i.len() {
            self.i[k] = map[self.i[k]];
            self.j[k] = map[self.j[k]];
        }
        drop.iter().filter(|&&d| d).count()
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.i.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Steps every contact's model with the blocks' current motion and the stresses in
    /// `blocks.stress` (the previous step's), writing [`Self::load`].
    pub fn step(&mut self, blocks: &RigidBlocks, dt: f64, elastic_only: bool) {
        let BlockContacts {
            i,
            j,
            point0,
            normal0,
            frame,
            geometry,
            model,
            state,
            load,
        } = self;
        let work = |k: usize,
                    frame: &mut ContactFrame,
                    geometry: &mut ContactGeometry,
                    state: &mut M::State,
                    load: &mut ContactLoad| {
            let (a, b) = (i[k], j[k]);
            let (ra, rb) = (blocks.orient[a], blocks.orient[b]);
            let pa = blocks.pos[a] + ra * (point0[k] - blocks.pos0[a]);
            let pb = blocks.pos[b] + rb * (point0[k] - blocks.pos0[b]);
            let xc = (pa + pb) * 0.5;
            let n = ra * normal0[k] + rb * normal0[k];
            let (wa, wb) = (blocks.omega[a], blocks.omega[b]);
            let n = n.normalize();
            frame.transport(n, 0.5 * (wa + wb).dot(&n) * dt);
            let va = blocks.vel[a] + wa.cross(&(xc - blocks.pos[a]));
            let vb = blocks.vel[b] + wb.cross(&(xc - blocks.pos[b]));
            let du = frame.to_local(&((vb - va) * dt));
            let dtheta = frame.to_local(&((wb - wa) * dt));
            geometry.gap += du.x;
            let m = &model[k];
            let resp = if m.is_active(state, geometry) {
                let ctx = M::block_context(frame, &blocks.stress[a], &blocks.stress[b]);
                let (ma, mb) = (blocks.inertial_mass[a], blocks.inertial_mass[b]);
                let input = StepInput {
                    geometry: *geometry,
                    du,
                    dtheta,
                    inertial_mass: ma * mb / (ma + mb),
                    dt,
                    elastic_only,
                    energies: true,
                };
                m.step(state, &input, &ctx)
            } else {
                ContactResponse::default()
            };
            *load = ContactLoad {
                point: xc,
                force: frame.to_global(&resp.force),
                moment: frame.to_global(&resp.moment),
            };
        };
        if frame.len() >= PARALLEL_MIN {
            frame
                .par_iter_mut()
                .zip(geometry.par_iter_mut())
                .zip(state.par_iter_mut())
                .zip(load.par_iter_mut())
                .enumerate()
                .for_each(|(k, (((f, g), s), l))| work(k, f, g, s, l));
        } else {
            for (k, (((f, g), s), l)) in frame
                .iter_mut()
                .zip(geometry.iter_mut())
                .zip(state.iter_mut())
                .zip(load.iter_mut())
                .enumerate()
            {
                work(k, f, g, s, l);
            }
        }
    }

    /// Gathers [`Self::load`] and the applied loads into the blocks' resultant force, moment
    /// and stress (`σ = sym((1/V)·Σ r ⊗ F)`, `r = x_c − x_b`), in contact order.
    pub fn gather(&self, blocks: &mut RigidBlocks) {
        // `blocks.stress` accumulates `Σ r ⊗ F` first (no scratch allocation in the cycle).
        let nb = blocks.len();
        let sum = &mut blocks.stress;
        for b in 0..nb {
            let mut f = Vector3::zeros();
            let mut m = Vector3::zeros();
            let mut s = Matrix3::zeros();
            for (fa, r) in &blocks.applied[b] {
                f += fa;
                m += r.cross(fa);
                s += r * fa.transpose();
            }
            blocks.force[b] = f;
            blocks.moment[b] = m;
            sum[b] = s;
        }
        for k in 0..self.len() {
            let (a, b) = (self.i[k], self.j[k]);
            let l = &self.load[k];
            let r_a = l.point - blocks.pos[a];
            let r_b = l.point - blocks.pos[b];
            blocks.force[a] += l.force;
            blocks.moment[a] += r_a.cross(&l.force) + l.moment;
            blocks.stress[a] += r_a * l.force.transpose();
            blocks.force[b] -= l.force;
            blocks.moment[b] -= r_b.cross(&l.force) + l.moment;
            blocks.stress[b] -= r_b * l.force.transpose();
        }
        for b in 0..nb {
            let s = blocks.stress[b] / blocks.volume[b];
            blocks.stress[b] = (s + s.transpose()) * 0.5;
        }
    }

    /// Sums of the effective stiffnesses per block for the timestep and density scaling:
    /// `K_t = Σ (k_n + k_s)` (N/m) and `K_r = Σ [(k_n + k_s)·|x_c − x_b|² + k_twist + k_bend]`
    /// (N·m/rad), over the block's active contacts.
    pub fn stiffness_sums(&self, blocks: &RigidBlocks) -> (Vec<f64>, Vec<f64>) {
        let nb = blocks.len();
        let (mut kt, mut kr) = (vec![0.0; nb], vec![0.0; nb]);
        for k in 0..self.len() {
            if !self.model[k].is_active(&self.state[k], &self.geometry[k]) {
                continue;
            }
            let e = self.model[k].effective_stiffness(&self.state[k], &self.geometry[k]);
            let t = e.normal + e.shear;
            let rot = e.twist + e.bend;
            for b in [self.i[k], self.j[k]] {
                let r = (blocks.material_point(b, &self.point0[k].into()) - blocks.pos[b])
                    .norm_squared();
                kt[b] += t;
                kr[b] += t * r + rot;
            }
        }
        (kt, kr)
    }
}
