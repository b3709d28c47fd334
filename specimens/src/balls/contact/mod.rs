//! Ball–ball contacts of one model type, in struct-of-arrays storage.
//!
//! A [`ContactSet<M>`] holds, for every contact, the sorted pair of ball ids, the contact frame
//! (owned and transported by the kernel), the model value (the contact's parameters), its
//! state, and the kernel's output of the last step ([`ContactOutput`]: global force and torques,
//! branch vector, gap, activity, events). The set is monomorphised over `M`, so the law is
//! inlined into the force loop; a scene that mixes models keeps one set per model type.
//!
//! ## Geometry (ball–ball)
//! With `d = x2 − x1` (minimum image) and `n = d/|d|`: gap `g = |d| − r1 − r2` (negative when
//! overlapping), contact point `xc = x1 + (r1 + g/2)·n` (the middle of the overlap), branch
//! vector `l = d` (from ball 1 to the image of ball 2).
//!
//! ## Kinematics
//! `v_rel = (v2 + s·ε̇L + ω2×(xc − x2)) − (v1 + ω1×(xc − x1))`, where `s·ε̇L` is the velocity
//! offset of the periodic image of ball 2; the model receives `du = v_rel·Δt` and
//! `dθ = (ω2 − ω1)·Δt` in frame components, after the frame was transported to the new normal
//! and twisted by `½(ω1 + ω2)·n·Δt`.
//!
//! ## Loads
//! The model's force `F` (frame components, on end 1, tension positive) and moment `M` become
//! global `F1 = F`, torque on ball 1 `(xc − x1)×F1 + M1`, force on ball 2 `−F1`, torque on ball 2
//! `(xc − x2)×(−F1) − M1`. Balls gather these in a fixed order (increasing contact index), so the
//! sum does not depend on the thread count.
//!
//! ## Kernels
//! The step runs in the lane-batched kernel (module `batch`: stages over blocks of contacts, the
//! arithmetic in SIMD lanes) on CPUs with AVX2 or AVX-512, and one contact at a time
//! otherwise; both give the same bits (`isa::kernel`). Each is compiled once per capability set
//! (`caps`): the union of the contacts' [`Requirements`] decides whether the step computes the
//! relative rotation and moments and the pair's inertial mass, so a law that reads neither (a
//! linear packing without dashpots) pays for neither.
//!
//! ## Persistence
//! Contacts are kept sorted by `(i, j)`. When the Verlet list is rebuilt the old and new sorted
//! lists are merged: a pair in both keeps its history; a new pair gets a fresh state and a model
//! from the [`ContactTemplate`]; a pair that dropped out of the search distance is removed only
//! when it is unbonded and was inactive at the last step. The pair key needs no image shift:
//! periodic axes are longer than twice the search distance, so one image at most is in reach
//! (and a stored shift would change each time a ball wraps).

use crate::body::Balls;
use crate::broadphase::Pair;
use crate::cycle::{StiffnessTerms, add_terms, ball_timestep};
use crate::domain::{Domain, ImageKernel};
use crate::error::Result;
use contact_api::{
    ContactEnds, ContactFrame, ContactGeometry, ContactModel, Events, Method, Requirements,
    StepInput,
};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod batch;
pub mod frame;
mod frame_store;
mod model_store;

use frame_store::{FrameBlock, FrameStore, LANES};
use model_store::ModelStore;
pub use model_store::Models;
pub mod wall;

/// Smallest parallel work unit of the contact loop (contacts per rayon task).
const MIN_CONTACTS_PER_TASK: usize = 512;
/// Frame blocks per rayon task of the contact loop: tasks start on a block boundary.
const BLOCKS_PER_TASK: usize = MIN_CONTACTS_PER_TASK / LANES;
const _: () = assert!(MIN_CONTACTS_PER_TASK.is_multiple_of(LANES));
/// Smallest parallel work unit of the per-ball loops.
pub(crate) const MIN_BALLS_PER_TASK: usize = 256;

/// The kernel's capability bits: which optional parts of the step it computes, decided from the
/// union of the contacts' [`Requirements`] and compiled in as a `const` parameter `K`, so a
/// scene pays only for what its laws read (a linear packing without dashpots runs no relative
/// rotation, no moment projection and no inertial mass).
pub(crate) mod caps {
    use contact_api::Requirements;
    use nalgebra::Vector3;

    /// Relative rotation in, moments out (`Requirements::rotational`).
    pub(crate) const ROTATION: u8 = 1;
    /// The pair's inertial mass (`Requirements::inertial_mass`).
    pub(crate) const MASS: u8 = 2;
    /// Every part: the general kernel.
    pub(crate) const ALL: u8 = ROTATION | MASS;

    /// The bits a kernel needs to serve laws with requirements `r`.
    pub(crate) fn of(r: Requirements) -> u8 {
        (if r.rotational() { ROTATION } else { 0 }) | (if r.inertial_mass { MASS } else { 0 })
    }

    #[inline(always)]
    pub(crate) const fn rotation(k: u8) -> bool {
        k & ROTATION != 0
    }

    #[inline(always)]
    pub(crate) const fn mass(k: u8) -> bool {
        k & MASS != 0
    }

    /// What an input the law declared it does not read holds: NaN, so a law that reads it
    /// after all shows it at once instead of running on a plausible zero.
    pub(crate) const UNREAD_VECTOR: Vector3<f64> = Vector3::new(f64::NAN, f64::NAN, f64::NAN);
}

/// How a new contact gets its model: a base value and methods applied to it at creation
/// (e.g. `Method::Deformability` to derive `kn`, `ks` from the contact's radii).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct ContactTemplate<M: ContactModel> {
    /// Parameters every new contact starts from.
    pub model: M,
    /// Methods applied in order to each new contact, with its geometry at creation.
    pub methods: Vec<Method>,
}

impl<M: ContactModel> ContactTemplate<M> {
    /// A template that copies `model` unchanged.
    pub fn new(model: M) -> Self {
        ContactTemplate {
            model,
            methods: Vec::new(),
        }
    }

    /// Adds a method applied at creation.
    pub fn with_method(mut self, method: Method) -> Self {
        self.methods.push(method);
        self
    }

    /// The model and state of a new contact with this geometry.
    pub fn instantiate(&self, geometry: &ContactGeometry) -> Result<(M, M::State)> {
        let mut m = self.model.clone();
        let mut s = M::State::default();
        for method in &self.methods {
            m.apply_method(&mut s, geometry, method)?;
        }
        m.validate()?;
        Ok((m, s))
    }
}

/// What the kernel keeps of a contact's last step, in global components.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactOutput {
    /// Force on ball 1 (N), global; ball 2 gets the opposite. Compression pushes ball 1 away
    /// from ball 2 (`force · n < 0`).
    pub force: Vector3<f64>,
    /// Torque on ball 1 about its centre (N·m): lever-arm torque plus the model's moment.
    pub torque1: Vector3<f64>,
    /// Torque on ball 2 about its centre (N·m).
    pub torque2: Vector3<f64>,
    /// Branch vector from ball 1 to (the image of) ball 2 (m).
    pub branch: Vector3<f64>,
    /// Gap (m), negative when overlapping.
    pub gap: f64,
    /// Whether the contact carried load at the last step.
    pub active: bool,
    /// Events raised at the last step.
    pub events: Events,
}

/// Scratch of the merge (kept to avoid allocating at each rebuild): which old contacts stay,
/// and the new ones. A clone of a contact set starts with empty ones: they hold no state, only
/// capacity.
#[derive(Debug)]
struct MergeBuffers<M: ContactModel> {
    keep: Vec<bool>,
    /// The candidates not in the list, each with how many kept old contacts precede it.
    new: Vec<(usize, Pair)>,
    _model: std::marker::PhantomData<M>,
}

impl<M: ContactModel> Clone for MergeBuffers<M> {
    fn clone(&self) -> Self {
        MergeBuffers::default()
    }
}

impl<M: ContactModel> Default for MergeBuffers<M> {
    fn default() -> Self {
        MergeBuffers {
            keep: Vec::new(),
            new: Vec::new(),
            _model: std::marker::PhantomData,
        }
    }
}

/// The ball–ball contacts of one model type (see the module docs).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct ContactSet<M: ContactModel> {
    pairs: Vec<Pair>,
    /// In blocks of the kernel's lane count ([`frame_store`]).
    frames: FrameStore,
    /// Parameters, stored once per distinct set ([`model_store`]); serialized per contact.
    models: ModelStore<M>,
    states: Vec<M::State>,
    outputs: Vec<ContactOutput>,
    /// Per-ball adjacency (CSR): contacts of ball `b` are `adj[adj_start[b]..adj_start[b+1]]`,
    /// each entry `2·contact + end` (end 0 or 1). Rebuilt from `pairs`, never saved.
    #[serde(skip)]
    adj_start: Vec<u32>,
    #[serde(skip)]
    adj: Vec<u32>,
    #[serde(skip)]
    cursor: Vec<u32>,
    #[serde(skip)]
    spare: MergeBuffers<M>,
    /// Per-contact timestep terms of the last force computation that was asked for them
    /// (scratch, only grows; see [`ContactSet::compute_forces`]).
    #[serde(skip)]
    terms: Vec<StiffnessTerms>,
    /// Bumped by every change of the contacts' models, states, outputs or list (every `&mut`
    /// method), so a timestep estimate made in the force pass can tell it is still current.
    #[serde(skip)]
    version: u64,
    /// Union of the contacts' [`ContactModel::requirements`], `None` when a model changed since
    /// it was taken (recomputed by the next force computation).
    #[serde(skip)]
    requirements: Option<Requirements>,
    /// Whether the laws book their dissipation ([`StepInput::energies`]); off unless a scene
    /// asks for energies. A run setting, not part of the saved state.
    #[serde(skip)]
    energies: bool,
}

impl<M: ContactModel> Default for ContactSet<M> {
    fn default() -> Self {
        ContactSet {
            pairs: Vec::new(),
            frames: FrameStore::default(),
            models: ModelStore::default(),
            states: Vec::new(),
            outputs: Vec::new(),
            adj_start: Vec::new(),
            adj: Vec::new(),
            cursor: Vec::new(),
            spare: MergeBuffers::default(),
            terms: Vec::new(),
            version: 0,
            requirements: None,
            energies: false,
        }
    }
}

/// Geometry of a pair at the current positions: minimum-image branch, unit normal, gap, shift.
#[inline]
fn pair_geometry(
    pos: &[Vector3<f64>],
    radius: &[f64],
    domain: &ImageKernel,
    p: Pair,
    fallback_normal: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, f64, [i32; 3]) {
    let (i, j) = (p[0] as usize, p[1] as usize);
    let (d, shift) = domain.min_image(pos[j] - pos[i]);
    let dist = d.norm();
    let n = if dist > 1e-300 {
        d * (1.0 / dist)
    } else {
        *fallback_normal
    };
    (d, n, dist - radius[i] - radius[j], shift)
}

/// A contact for pair `p` made from `template` at the current positions: its frame (from the
/// normal), parameters, fresh state and an output holding only the geometry.
fn new_contact<M: ContactModel>(
    pos: &[Vector3<f64>],
    radius: &[f64],
    kernel: &ImageKernel,
    template: &ContactTemplate<M>,
    p: Pair,
) -> Result<(ContactFrame, M, M::State, ContactOutput)> {
    let (d, n, gap, _) = pair_geometry(pos, radius, kernel, p, &Vector3::x());
    let geom = ContactGeometry {
        gap,
        ends: ContactEnds::BallBall {
            r1: radius[p[0] as usize],
            r2: radius[p[1] as usize],
        },
    };
    let (model, state) = template.instantiate(&geom)?;
    let output = ContactOutput {
        branch: d,
        gap,
        ..Default::default()
    };
    Ok((ContactFrame::from_normal(n), model, state, output))
}

impl<M: ContactModel> ContactSet<M> {
    /// Number of contacts (active or not).
    #[inline]
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True when there is no contact.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Ball pairs `[i, j]`, `i < j`, sorted.
    pub fn pairs(&self) -> &[Pair] {
        &self.pairs
    }

    /// The frame of contact `c` (global components); `c < len()`.
    ///
    /// # Panics
    /// When `c` is out of range.
    pub fn frame(&self, c: usize) -> ContactFrame {
        assert!(c < self.len(), "contact {c} of {}", self.len());
        self.frames.get(c)
    }

    /// Every contact's frame, in contact order (global components). Frames are stored in
    /// blocks for the kernel, so this yields copies.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = ContactFrame> + '_ {
        self.frames.iter()
    }

    /// Model values (the contacts' parameters): `models()[c]` is contact `c`'s. They are
    /// stored once per distinct set ([`Models::distinct`]).
    pub fn models(&self) -> Models<'_, M> {
        self.models.view()
    }

    /// The distinct parameter sets, mutable: a change made to each is made to every contact
    /// (e.g. to change a property at every contact). Use [`ContactSet::set_model`] for one.
    pub fn distinct_models_mut(&mut self) -> &mut [M] {
        self.version += 1;
        self.requirements = None;
        self.models.distinct_mut()
    }

    /// Sets contact `c`'s parameters (`c < len()`).
    ///
    /// # Panics
    /// When `c` is out of range.
    pub fn set_model(&mut self, c: usize, model: M) {
        self.version += 1;
        self.requirements = None;
        self.models.set(c, model);
    }

    /// Contact states.
    pub fn states(&self) -> &[M::State] {
        &self.states
    }

    /// Contact states, mutable.
    pub fn states_mut(&mut self) -> &mut [M::State] {
        self.version += 1;
        &mut self.states
    }

    /// Kernel outputs of the last step.
    pub fn outputs(&self) -> &[ContactOutput] {
        &self.outputs
    }

    /// The contact geometry handed to the model for contact `c` (its last gap and the radii from
    /// `radius`, the balls' radii); `None` when `c` or a ball id is out of range.
    pub fn contact_geometry(&self, c: usize, radius: &[f64]) -> Option<ContactGeometry> {
        let p = *self.pairs.get(c)?;
        Some(ContactGeometry {
            gap: self.outputs[c].gap,
            ends: ContactEnds::BallBall {
                r1: *radius.get(p[0] as usize)?,
                r2: *radius.get(p[1] as usize)?,
            },
        })
    }

    /// Unchecked [`ContactSet::contact_geometry`] for the kernel.
    #[inline]
    pub(crate) fn geometry(&self, c: usize, radius: &[f64]) -> ContactGeometry {
        let p = self.pairs[c];
        ContactGeometry {
            gap: self.outputs[c].gap,
            ends: ContactEnds::BallBall {
                r1: radius[p[0] as usize],
                r2: radius[p[1] as usize],
            },
        }
    }

    /// Calls `f` on contact `c`'s parameters and state (`c` in range); the parameters it
    /// leaves are stored back, shared with equal ones.
    #[inline]
    pub(crate) fn update_contact<R>(
        &mut self,
        c: usize,
        f: impl FnOnce(&mut M, &mut M::State) -> R,
    ) -> R {
        self.version += 1;
        self.requirements = None;
        let state = &mut self.states[c];
        self.models.update(c, |m| f(m, state))
    }

    /// Number of contacts active at the last step.
    pub fn active_count(&self) -> usize {
        self.outputs.iter().filter(|o| o.active).count()
    }

    /// Applies `method` to every contact whose last gap lies in `gaps` (pass
    /// `GapInterval::up_to(f64::INFINITY)` for all); returns how many were changed.
    pub fn apply_method(
        &mut self,
        method: &Method,
        radius: &[f64],
        gaps: contact_api::GapInterval,
    ) -> Result<usize> {
        self.version += 1;
        self.requirements = None;
        let mut n = 0;
        for c in 0..self.pairs.len() {
            if gaps.contains(self.outputs[c].gap) {
                let g = self.geometry(c, radius);
                let state = &mut self.states[c];
                self.models
                    .update(c, |m| m.apply_method(state, &g, method))?;
                n += 1;
            }
        }
        Ok(n)
    }

    /// Keeps only the contacts for which `keep(index)` is true (order preserved), then rebuilds
    /// the adjacency. Returns how many were removed.
    pub(crate) fn retain(&mut self, n_balls: usize, mut keep: impl FnMut(usize) -> bool) -> usize {
        let n = self.pairs.len();
        let mut w = 0;
        for r in 0..n {
            if keep(r) {
                self.swap_contacts(w, r);
                w += 1;
            }
        }
        self.truncate_contacts(w);
        self.models.compact();
        self.rebuild_adjacency(n_balls);
        n - w
    }

    /// The same contacts (pairs, frames, geometry) with another model: each contact's model is
    /// made by `template` from its current geometry and its state starts fresh; forces and
    /// moments are zero until the next force computation.
    pub fn with_model<N: ContactModel>(
        &self,
        template: &ContactTemplate<N>,
        radius: &[f64],
    ) -> Result<ContactSet<N>> {
        let mut out = ContactSet::<N>::default();
        for c in 0..self.pairs.len() {
            let g = self.geometry(c, radius);
            let (m, st) = template.instantiate(&g)?;
            out.active_flag_push(m.is_active(&st, &g), &self.outputs[c]);
            out.models.push(m);
            out.states.push(st);
        }
        out.pairs = self.pairs.clone();
        out.frames = self.frames.clone();
        out.energies = self.energies;
        out.rebuild_adjacency(radius.len());
        Ok(out)
    }

    fn active_flag_push(&mut self, active: bool, old: &ContactOutput) {
        self.outputs.push(ContactOutput {
            branch: old.branch,
            gap: old.gap,
            active,
            ..Default::default()
        });
    }

    /// Contacts of ball `b`: entries `2·contact + end` (end 0: the ball is end 1 of the contact).
    #[inline]
    pub(crate) fn ball_contacts(&self, b: usize) -> &[u32] {
        &self.adj[self.adj_start[b] as usize..self.adj_start[b + 1] as usize]
    }

    /// Merges the sorted candidate list into the contact list (see the module docs), then
    /// rebuilds the per-ball adjacency. In place: the list is never held twice. A template
    /// that refuses a new contact's geometry leaves the list unchanged.
    pub(crate) fn merge(
        &mut self,
        candidates: &[Pair],
        balls: &Balls,
        domain: &Domain,
        template: &ContactTemplate<M>,
    ) -> Result<()> {
        let pos = balls.pos();
        let radius = balls.radius();
        let kernel = domain.image_kernel();
        let mut sp = std::mem::take(&mut self.spare);
        sp.keep.clear();
        sp.new.clear();
        let n_old = self.pairs.len();
        self.requirements = None;
        // Pass 1: which old contacts stay, and which candidates are new; each new contact is
        // made once here only to see that its template accepts it, so an error leaves the
        // list as it was (made again in pass 3: cheaper than holding every new contact, which
        // on a first build is the whole list).
        let (mut a, mut b, mut kept) = (0usize, 0usize, 0usize);
        let result = (|| -> Result<()> {
            while a < n_old || b < candidates.len() {
                let take_old =
                    b >= candidates.len() || (a < n_old && self.pairs[a] <= candidates[b]);
                if take_old {
                    let in_new = b < candidates.len() && self.pairs[a] == candidates[b];
                    b += usize::from(in_new);
                    let keep = in_new || self.kept_outside(a);
                    sp.keep.push(keep);
                    kept += usize::from(keep);
                    a += 1;
                } else {
                    let p = candidates[b];
                    new_contact(pos, radius, &kernel, template, p)?;
                    sp.new.push((kept, p));
                    b += 1;
                }
            }
            Ok(())
        })();
        if let Err(e) = result {
            self.spare = sp;
            return Err(e);
        }
        // Pass 2, in place: the kept contacts moved down, order kept. One list at a time:
        // building the merged list beside the old one held every contact array twice at the
        // peak.
        let mut w = 0;
        for (r, &keep) in sp.keep.iter().enumerate() {
            if keep {
                if w != r {
                    self.swap_contacts(w, r);
                }
                w += 1;
            }
        }
        self.truncate_contacts(w);
        // Pass 3: the list grown to its new length, then filled from the back, each kept
        // contact moved up past the new ones that go before it, so nothing unread is
        // overwritten.
        let n = w + sp.new.len();
        self.reserve_contacts(n);
        self.pairs.resize(n, [0, 0]);
        self.frames.resize_frames(n);
        self.models.resize_index(n);
        self.states.resize(n, M::State::default());
        self.outputs.resize(n, ContactOutput::default());
        let (mut r, mut at) = (w, n);
        for &(rank, p) in sp.new.iter().rev() {
            while r > rank {
                r -= 1;
                at -= 1;
                self.swap_contacts(at, r);
            }
            at -= 1;
            // Pass 1 made it from the same geometry; a template that now refuses it would be
            // non-deterministic, and its error stops the run (the list is then not usable).
            let (frame, model, state, output) = new_contact(pos, radius, &kernel, template, p)?;
            self.pairs[at] = p;
            self.frames.set(at, &frame);
            self.models.put(at, model);
            self.states[at] = state;
            self.outputs[at] = output;
        }
        debug_assert_eq!(r, at);
        self.models.compact();
        self.spare = sp;
        self.rebuild_adjacency(balls.len());
        Ok(())
    }

    /// Swaps contacts `a` and `b` in every per-contact array.
    fn swap_contacts(&mut self, a: usize, b: usize) {
        self.pairs.swap(a, b);
        self.frames.swap(a, b);
        self.models.swap(a, b);
        self.states.swap(a, b);
        self.outputs.swap(a, b);
    }

    /// Keeps the first `n` contacts in every per-contact array (the palette as it is).
    fn truncate_contacts(&mut self, n: usize) {
        self.pairs.truncate(n);
        self.frames.truncate(n);
        self.models.truncate(n);
        self.states.truncate(n);
        self.outputs.truncate(n);
    }

    /// Room for `n` contacts in all in every per-contact array: an array short of it gets
    /// `n` and 1/32 more (so a list growing slowly is not reallocated at every rebuild), not
    /// the doubling of `Vec`'s own growth.
    fn reserve_contacts(&mut self, n: usize) {
        fn room<T>(v: &mut Vec<T>, n: usize) {
            if v.capacity() < n {
                v.reserve_exact(n + n / 32 - v.len());
            }
        }
        room(&mut self.pairs, n);
        room(&mut self.states, n);
        room(&mut self.outputs, n);
        self.frames.reserve_frames(n + n / 32);
        self.models.reserve_contacts(n + n / 32);
    }

    /// Whether the merge keeps old contact `a` that is not among the candidates: it carries
    /// load or a bond.
    #[inline]
    fn kept_outside(&self, a: usize) -> bool {
        self.outputs[a].active || self.models.get(a).bond_status(&self.states[a]).is_bonded()
    }

    /// Rebuilds the per-ball adjacency from `pairs` (counting sort): each ball lists its
    /// contacts by increasing contact index (the gather order). As `pairs` is sorted by
    /// `(i, j)` with `i < j`, a ball's end-2 contacts come before its end-1 contacts.
    pub(crate) fn rebuild_adjacency(&mut self, n_balls: usize) {
        self.version += 1;
        // adj_start[b + 1]: entries of ball b (counts first).
        self.adj_start.clear();
        self.adj_start.resize(n_balls + 1, 0);
        for p in &self.pairs {
            self.adj_start[p[0] as usize + 1] += 1;
            self.adj_start[p[1] as usize + 1] += 1;
        }
        for b in 0..n_balls {
            self.adj_start[b + 1] += self.adj_start[b];
        }
        self.adj.clear();
        self.adj.resize(2 * self.pairs.len(), 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.adj_start[..n_balls]);
        for (c, p) in self.pairs.iter().enumerate() {
            for (ball, e) in [
                (p[0] as usize, 2 * c as u32),
                (p[1] as usize, 2 * c as u32 + 1),
            ] {
                let at = &mut self.cursor[ball];
                self.adj[*at as usize] = e;
                *at += 1;
            }
        }
    }

    /// The change counter: equal values mean no model, state, output or contact changed in
    /// between, except by [`ContactSet::compute_forces`] itself.
    #[inline]
    pub(crate) fn version(&self) -> u64 {
        self.version
    }

    /// One force–displacement step of every contact, in parallel; results in `outputs`.
    /// With `prime`, the increments are zero (initial forces from the geometry alone).
    /// With `timestep_terms`, each contact also writes its terms of the stable-timestep sums
    /// ([`crate::cycle`] module docs) from its new state, gap and normal — the same values,
    /// with the same operations, as [`crate::cycle::stable_timestep`] computes from them
    /// afterwards — for [`ContactSet::gather`] to sum per ball.
    pub(crate) fn compute_forces(
        &mut self,
        balls: &Balls,
        domain: &Domain,
        dt: f64,
        prime: bool,
        timestep_terms: bool,
    ) {
        self.version += 1;
        let k = caps::of(self.requirements());
        let kernel = ForceKernel {
            pos: balls.pos(),
            vel: balls.vel(),
            spin: balls.spin(),
            radius: balls.radius(),
            mass: balls.mass(),
            image: domain.image_kernel(),
            ctx: M::Context::default(),
            dt,
            prime,
            pairs: &self.pairs,
            models: self.models.view(),
            energies: self.energies,
        };
        // Every entry is rewritten by the kernel: growing is the only allocation.
        if timestep_terms {
            self.terms.resize(self.pairs.len(), StiffnessTerms::UNUSED);
        }
        let parts = KernelParts {
            states: &mut self.states,
            frames: &mut self.frames,
            outputs: &mut self.outputs,
            terms: &mut self.terms,
        };
        // One kernel per capability set (see [`caps`]), each with and without timestep terms.
        match (timestep_terms, k) {
            (false, 0) => parts.run::<false, 0>(&kernel),
            (false, caps::ROTATION) => parts.run::<false, { caps::ROTATION }>(&kernel),
            (false, caps::MASS) => parts.run::<false, { caps::MASS }>(&kernel),
            (false, _) => parts.run::<false, { caps::ALL }>(&kernel),
            (true, 0) => parts.run::<true, 0>(&kernel),
            (true, caps::ROTATION) => parts.run::<true, { caps::ROTATION }>(&kernel),
            (true, caps::MASS) => parts.run::<true, { caps::MASS }>(&kernel),
            (true, _) => parts.run::<true, { caps::ALL }>(&kernel),
        }
    }

    /// The union of the contacts' [`ContactModel::requirements`] (cached until a model
    /// changes): what the force kernel computes for this set.
    pub fn requirements(&mut self) -> Requirements {
        if let Some(r) = self.requirements {
            return r;
        }
        let r = self
            .models
            .iter()
            .fold(Requirements::NONE, |r, m| r.union(m.requirements()));
        self.requirements = Some(r);
        r
    }

    /// Whether the laws book their dissipation ([`StepInput::energies`]).
    pub fn energies(&self) -> bool {
        self.energies
    }

    /// Turns the laws' energy bookkeeping on or off (off by default: PFC's `model energy`).
    /// Only the contacts' energies depend on it; forces and motion are the same bits.
    pub fn set_energies(&mut self, on: bool) {
        self.version += 1;
        self.energies = on;
    }

    /// Sums the contact loads on every ball (fixed order: increasing contact index, see
    /// [`ContactSet::rebuild_adjacency`]), adds applied forces and gravity, and writes the
    /// balls' unbalanced force and moment.
    ///
    /// With `timestep`, the last [`ContactSet::compute_forces`] must have been asked for the
    /// timestep terms: the same loop also sums them per ball (in the order of pass 2 of
    /// [`crate::cycle::stable_timestep`], so the same bits) and this returns the smallest
    /// per-ball stable step (s, before the safety factor, `+inf` when no ball has stiffness;
    /// ball–ball contacts only). Without, it returns `None`.
    pub(crate) fn gather(
        &self,
        balls: &mut Balls,
        gravity: Vector3<f64>,
        timestep: bool,
    ) -> Option<f64> {
        let view = balls.gather_view();
        let g = Gather {
            outputs: &self.outputs,
            adj: &self.adj,
            adj_start: &self.adj_start,
            applied_f: view.applied_force,
            applied_m: view.applied_moment,
            mass: view.mass,
            gravity,
            terms: if timestep { &self.terms } else { &[] },
            radius: view.radius,
            inertia: view.inertia,
        };
        debug_assert!(!timestep || self.terms.len() >= self.pairs.len());
        let avx2 = isa::has_avx2();
        let chunks = (
            view.force.par_chunks_mut(MIN_BALLS_PER_TASK),
            view.moment.par_chunks_mut(MIN_BALLS_PER_TASK),
        )
            .into_par_iter()
            .enumerate();
        if timestep {
            // `min` is exact in any order: thread-count independent.
            let dt = chunks
                .map(|(chunk, (f, t))| g.run::<true>(avx2, chunk * MIN_BALLS_PER_TASK, f, t))
                .reduce(|| f64::INFINITY, f64::min);
            Some(dt)
        } else {
            chunks.for_each(|(chunk, (f, t))| {
                g.run::<false>(avx2, chunk * MIN_BALLS_PER_TASK, f, t);
            });
            None
        }
    }
}

/// What the contact kernel writes, split into rayon chunks by [`KernelParts::run`].
struct KernelParts<'a, M: ContactModel> {
    states: &'a mut [M::State],
    frames: &'a mut FrameStore,
    outputs: &'a mut [ContactOutput],
    /// Timestep terms (used with `TS` only; then as long as `outputs`).
    terms: &'a mut [StiffnessTerms],
}

impl<M: ContactModel> KernelParts<'_, M> {
    /// Steps every contact with the kernel of capability bits `K`, in chunks of contacts per
    /// rayon task, each a plain sequential loop over zipped slices (no per-item producer
    /// overhead); every contact writes only its own slots.
    fn run<const TS: bool, const K: u8>(self, kernel: &ForceKernel<'_, M>) {
        let isa = isa::kernel();
        let n = self.outputs.len();
        if TS {
            (
                self.states.par_chunks_mut(MIN_CONTACTS_PER_TASK),
                self.frames.blocks_mut().par_chunks_mut(BLOCKS_PER_TASK),
                self.outputs.par_chunks_mut(MIN_CONTACTS_PER_TASK),
                self.terms[..n].par_chunks_mut(MIN_CONTACTS_PER_TASK),
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(chunk, (states, frames, outputs, terms))| {
                    let base = chunk * MIN_CONTACTS_PER_TASK;
                    kernel.run::<TS, K>(isa, base, states, frames, outputs, terms);
                });
        } else {
            (
                self.states.par_chunks_mut(MIN_CONTACTS_PER_TASK),
                self.frames.blocks_mut().par_chunks_mut(BLOCKS_PER_TASK),
                self.outputs.par_chunks_mut(MIN_CONTACTS_PER_TASK),
            )
                .into_par_iter()
                .enumerate()
                .for_each(|(chunk, (states, frames, outputs))| {
                    let base = chunk * MIN_CONTACTS_PER_TASK;
                    kernel.run::<TS, K>(isa, base, states, frames, outputs, &mut []);
                });
        }
    }
}

/// Everything the contact kernel reads, shared by the parallel chunks.
struct ForceKernel<'a, M: ContactModel> {
    pos: &'a [Vector3<f64>],
    vel: &'a [Vector3<f64>],
    spin: &'a [Vector3<f64>],
    radius: &'a [f64],
    mass: &'a [f64],
    image: ImageKernel,
    ctx: M::Context,
    dt: f64,
    prime: bool,
    pairs: &'a [Pair],
    models: Models<'a, M>,
    /// [`StepInput::energies`]: whether the laws book their dissipation.
    energies: bool,
}

impl<M: ContactModel> ForceKernel<'_, M> {
    /// The kernel in the build `isa` chose: the lane-batched one ([`batch`]) compiled for
    /// AVX-512, for AVX2 or for the baseline target, or the per-contact one (all give the same
    /// bits).
    #[inline(always)]
    fn run<const TS: bool, const K: u8>(
        &self,
        isa: isa::Kernel,
        base: usize,
        states: &mut [M::State],
        frames: &mut [FrameBlock],
        outputs: &mut [ContactOutput],
        terms: &mut [StiffnessTerms],
    ) {
        match isa {
            // SAFETY: `isa::kernel()` returns `Avx512` only when the CPU has AVX-512F.
            #[cfg(target_arch = "x86_64")]
            isa::Kernel::Avx512 => unsafe {
                self.chunk_avx512::<TS, K>(base, states, frames, outputs, terms)
            },
            // SAFETY: `isa::kernel()` returns `Avx2` only when the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            isa::Kernel::Avx2 => unsafe {
                self.chunk_avx2::<TS, K>(base, states, frames, outputs, terms)
            },
            isa::Kernel::PerContact => self.chunk::<TS, K>(base, states, frames, outputs, terms),
            #[cfg(not(target_arch = "x86_64"))]
            isa::Kernel::Batched => {
                self.chunk_batched::<TS, K>(base, states, frames, outputs, terms)
            }
        }
    }

    /// [`ForceKernel::chunk_batched`] compiled for AVX2 (same operations, so the same bits).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn chunk_avx2<const TS: bool, const K: u8>(
        &self,
        base: usize,
        states: &mut [M::State],
        frames: &mut [FrameBlock],
        outputs: &mut [ContactOutput],
        terms: &mut [StiffnessTerms],
    ) {
        self.chunk_batched::<TS, K>(base, states, frames, outputs, terms)
    }

    /// [`ForceKernel::chunk_batched`] compiled for AVX-512F (same operations, same bits).
    ///
    /// # Safety
    /// The CPU must support AVX-512F.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn chunk_avx512<const TS: bool, const K: u8>(
        &self,
        base: usize,
        states: &mut [M::State],
        frames: &mut [FrameBlock],
        outputs: &mut [ContactOutput],
        terms: &mut [StiffnessTerms],
    ) {
        self.chunk_batched::<TS, K>(base, states, frames, outputs, terms)
    }

    /// One step of contacts `base..base + outputs.len()` (see the module docs), one contact at
    /// a time; with `TS`, also their timestep terms into `terms` (same length as `outputs`).
    /// The reference of the lane-batched build ([`ForceKernel::chunk_batched`]) and its path
    /// for priming steps.
    #[inline(always)]
    fn chunk<const TS: bool, const K: u8>(
        &self,
        base: usize,
        states: &mut [M::State],
        frames: &mut [FrameBlock],
        outputs: &mut [ContactOutput],
        terms: &mut [StiffnessTerms],
    ) {
        debug_assert!(base.is_multiple_of(LANES));
        let end = base + outputs.len();
        let items = self
            .models
            .range(base, end - base)
            .iter()
            .zip(states.iter_mut())
            .zip(outputs.iter_mut())
            .enumerate();
        for (k, ((model, state), out)) in items {
            let block = &mut frames[k / LANES];
            let mut frame = block.get(k % LANES);
            self.contact::<TS, K>(base + k, model, state, &mut frame, out, terms, k);
            block.set(k % LANES, &frame);
        }
    }

    /// [`ForceKernel::contact`] out of line, for the lanes of the batched kernel that need a
    /// cold branch (rare: one copy of the law is enough).
    #[cold]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn contact_cold<const TS: bool, const K: u8>(
        &self,
        c: usize,
        model: &M,
        state: &mut M::State,
        frame: &mut ContactFrame,
        out: &mut ContactOutput,
        terms: &mut [StiffnessTerms],
        k: usize,
    ) {
        self.contact::<TS, K>(c, model, state, frame, out, terms, k)
    }

    /// One step of contact `c` (see the module docs); with `TS`, its timestep terms into
    /// `terms[k]`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn contact<const TS: bool, const K: u8>(
        &self,
        c: usize,
        model: &M,
        state: &mut M::State,
        frame: &mut ContactFrame,
        out: &mut ContactOutput,
        terms: &mut [StiffnessTerms],
        k: usize,
    ) {
        let (pos, vel, spin, radius, mass) =
            (self.pos, self.vel, self.spin, self.radius, self.mass);
        let kernel = &self.image;
        let dt = self.dt;
        let p = self.pairs[c];
        let (i, j) = (p[0] as usize, p[1] as usize);
        let (xi, xj) = (pos[i], pos[j]);
        let (r1, r2) = (radius[i], radius[j]);
        // Same geometry as `pair_geometry`, with the image shift as floats.
        let (d, shift) = kernel.min_image_f(&(xj - xi));
        let dist = d.norm();
        let n = if dist > 1e-300 {
            d * (1.0 / dist)
        } else {
            frame.normal
        };
        let gap = dist - r1 - r2;
        let geometry = ContactGeometry {
            gap,
            ends: ContactEnds::BallBall { r1, r2 },
        };
        // The contract: a contact that was inactive and still is needs no law call and
        // carries nothing; its frame is transported when it becomes active again.
        if !out.active && !model.is_active(state, &geometry) {
            *out = ContactOutput {
                branch: d,
                gap,
                ..Default::default()
            };
            if TS {
                terms[k].set_unused();
            }
            return;
        }
        let a1 = r1 + 0.5 * gap; // xc − x1 = a1·n
        let a2 = r2 + 0.5 * gap; // xc − x2 = −a2·n
        let (w1, w2) = (spin[i], spin[j]);
        let (du, dtheta) = if self.prime {
            frame::transport(frame, &n, 0.0);
            (Vector3::zeros(), Vector3::zeros())
        } else {
            frame::transport(frame, &n, 0.5 * (w1 + w2).dot(&n) * dt);
            let v2 = vel[j] + kernel.image_velocity_f(&shift);
            let vrel = v2 + w2.cross(&(n * -a2)) - vel[i] - w1.cross(&(n * a1));
            let dtheta = if caps::rotation(K) {
                frame.to_local(&((w2 - w1) * dt))
            } else {
                caps::UNREAD_VECTOR
            };
            (frame.to_local(&(vrel * dt)), dtheta)
        };
        let inertial_mass = if caps::mass(K) {
            let (m1, m2) = (mass[i], mass[j]);
            m1 * m2 / (m1 + m2)
        } else {
            f64::NAN
        };
        let input = StepInput {
            geometry,
            du,
            dtheta,
            inertial_mass,
            dt,
            elastic_only: false,
            energies: self.energies,
        };
        let r = model.step(state, &input, &self.ctx);
        if TS {
            // As pass 1 of `stable_timestep`: the new state, gap and transported normal.
            terms[k] = if r.active {
                let st = model.effective_stiffness(state, &input.geometry);
                StiffnessTerms::of(&st, &frame.normal, gap)
            } else {
                StiffnessTerms::UNUSED
            };
        }
        let f = frame.to_global(&r.force);
        // Both lever arms lie along n: xc − x1 = a1·n, xc − x2 = −a2·n.
        let nxf = n.cross(&f);
        let (torque1, torque2) = if caps::rotation(K) {
            let m = frame.to_global(&r.moment);
            (nxf * a1 + m, nxf * a2 - m)
        } else {
            (nxf * a1, nxf * a2)
        };
        *out = ContactOutput {
            force: f,
            torque1,
            torque2,
            branch: d,
            gap,
            active: r.active,
            events: r.events,
        };
    }
}

/// Everything the gather reads, shared by the parallel chunks.
struct Gather<'a> {
    outputs: &'a [ContactOutput],
    adj: &'a [u32],
    adj_start: &'a [u32],
    applied_f: &'a [Vector3<f64>],
    applied_m: &'a [Vector3<f64>],
    mass: &'a [f64],
    gravity: Vector3<f64>,
    /// Per-contact timestep terms (read only with `TS`).
    terms: &'a [StiffnessTerms],
    radius: &'a [f64],
    inertia: &'a [f64],
}

impl Gather<'_> {
    /// [`Gather::chunk`], in its AVX2 build when `avx2` (the caller checked the CPU).
    #[inline(always)]
    fn run<const TS: bool>(
        &self,
        avx2: bool,
        base: usize,
        f: &mut [Vector3<f64>],
        t: &mut [Vector3<f64>],
    ) -> f64 {
        if avx2 {
            // SAFETY: `avx2` is `isa::has_avx2()`, true only when the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            return unsafe { self.chunk_avx2::<TS>(base, f, t) };
        }
        self.chunk::<TS>(base, f, t)
    }

    /// [`Gather::chunk`] compiled for AVX2 (same operations, so the same bits).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn chunk_avx2<const TS: bool>(
        &self,
        base: usize,
        f: &mut [Vector3<f64>],
        t: &mut [Vector3<f64>],
    ) -> f64 {
        self.chunk::<TS>(base, f, t)
    }

    /// Loads of balls `base..base + f.len()`, each ball's contacts by increasing index; the
    /// ball's end picks the sign of the force (`fs + f·(−1)` is exactly `fs − f`) and the
    /// torque. With `TS`, returns the smallest stable step
    /// of these balls from the contacts' timestep terms (the adjacency order, as pass 2 of
    /// `stable_timestep`); `+inf` otherwise.
    #[inline(always)]
    fn chunk<const TS: bool>(
        &self,
        base: usize,
        f: &mut [Vector3<f64>],
        t: &mut [Vector3<f64>],
    ) -> f64 {
        let outputs = self.outputs;
        let mut dt_min = f64::INFINITY;
        for (k, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
            let b = base + k;
            let mut fs = self.applied_f[b] + self.gravity * self.mass[b];
            let mut ts = self.applied_m[b];
            let (lo, hi) = (self.adj_start[b] as usize, self.adj_start[b + 1] as usize);
            let (mut kt, mut kr) = (Vector3::<f64>::zeros(), Vector3::<f64>::zeros());
            let r = if TS { self.radius[b] } else { 0.0 };
            // One loop over both ends, with the end picked by arithmetic and a reference
            // select: the trip count varies from ball to ball, so each loop exit mispredicts.
            for &e in &self.adj[lo..hi] {
                let o = &outputs[(e >> 1) as usize];
                let end2 = e & 1 != 0;
                // `fs + f·(−1)` is `fs − f` exactly.
                fs += o.force * (1.0 - 2.0 * f64::from(e & 1));
                ts += if end2 { &o.torque2 } else { &o.torque1 };
                if TS {
                    add_terms(&mut kt, &mut kr, &self.terms[(e >> 1) as usize], r);
                }
            }
            *f = fs;
            *t = ts;
            if TS {
                dt_min = dt_min.min(ball_timestep(&kt, &kr, self.mass[b], self.inertia[b]));
            }
        }
        dt_min
    }
}

/// Ball count from which the contact loop prefetches the second balls ([`prefetch`]).
///
/// Why: the loop reads about 80 bytes of ball data per end (position, velocity, spin, radius);
/// below 4096 balls (320 KiB) those arrays stay in a core's L2 cache, there are no misses to
/// hide, and the prefetch loop is only extra instructions: on bench-2000 it cost 10–20 %
/// (specimens/PERFORMANCE.md, eleventh round), on bench-20000 it saves 1–13 %.
pub(crate) const PREFETCH_MIN_BALLS: usize = 4096;

/// Asks the CPU to start loading the cache line holding `r` (a hint: no effect on results).
///
/// Why: the contact loop reads ball `j` of every pair at indices the hardware prefetcher
/// cannot predict; at 20k balls such misses, not arithmetic, set the cost per contact.
/// Issuing the loads a block ahead hides their latency. (The gather's reads of the contacts
/// where a ball is end 2 are as scattered, but a prefetch loop there, with its trip count
/// varying from ball to ball, doubled the gather's mispredicted branches on bench-2000.)
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint; it never faults, and `r` is a valid reference anyway.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

/// Run-time selection of the instruction set for the hot loops.
pub(crate) mod isa {
    /// True when the hot loops may run their AVX2 build: the CPU has it and
    /// `BONDLAB_NO_AVX2` is not set (to compare builds). The AVX2 build performs the same IEEE
    /// operations in the same order (Rust never fuses `a·b + c` into an FMA nor reassociates),
    /// so results are bit-identical; only the encoding differs (three-operand VEX, fewer moves).
    #[inline]
    pub(crate) fn has_avx2() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            use std::sync::OnceLock;
            static AVX2: OnceLock<bool> = OnceLock::new();
            *AVX2.get_or_init(|| {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::env::var_os("BONDLAB_NO_AVX2").is_none()
            })
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// Which build of the ball–ball contact kernel runs (all give the same bits).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub(crate) enum Kernel {
        /// The per-contact kernel (`BONDLAB_PER_CONTACT` set, to compare kernels; and x86-64
        /// CPUs without AVX2).
        PerContact,
        /// The lane-batched kernel for the baseline target (not on x86-64, see [`kernel`]).
        #[cfg(not(target_arch = "x86_64"))]
        Batched,
        /// The lane-batched kernel compiled for AVX2 (four lanes).
        #[cfg(target_arch = "x86_64")]
        Avx2,
        /// The lane-batched kernel compiled for AVX-512F (eight lanes); not with
        /// `BONDLAB_NO_AVX512` set, nor with `BONDLAB_NO_AVX2`.
        #[cfg(target_arch = "x86_64")]
        Avx512,
    }

    /// The contact kernel build for this CPU and environment (see [`Kernel`]).
    #[inline]
    pub(crate) fn kernel() -> Kernel {
        use std::sync::OnceLock;
        static KERNEL: OnceLock<Kernel> = OnceLock::new();
        *KERNEL.get_or_init(|| {
            if std::env::var_os("BONDLAB_PER_CONTACT").is_some() {
                return Kernel::PerContact;
            }
            // x86-64 without AVX2 (SSE2: two lanes, selects without blends): the batched
            // kernel executed ≈ 15 % more instructions per cycle than the per-contact one
            // (callgrind, bench-2000), so there it runs with AVX2 or AVX-512 only.
            #[cfg(target_arch = "x86_64")]
            {
                if !has_avx2() {
                    return Kernel::PerContact;
                }
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::env::var_os("BONDLAB_NO_AVX512").is_none()
                {
                    return Kernel::Avx512;
                }
                Kernel::Avx2
            }
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Batched
        })
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// The AVX2 build of the contact kernel (the lane-batched one) and of the gather give the
    /// same bits as the baseline per-contact kernel and gather, on a moving, spinning periodic
    /// packing with history (every fallback lane: `batch::tests`).
    #[test]
    fn avx2_build_is_bit_identical() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let s = crate::test_packing::cycled_solver(5, 30);
        let (balls, image) = (s.balls(), s.domain().image_kernel());
        let mut a = s.contacts().clone();
        let mut b = a.clone();
        assert!(a.active_count() > 50, "{}", a.active_count());
        for (set, avx2) in [(&mut a, false), (&mut b, true)] {
            let k = ForceKernel {
                pos: balls.pos(),
                vel: balls.vel(),
                spin: balls.spin(),
                radius: balls.radius(),
                mass: balls.mass(),
                image,
                ctx: (),
                dt: 1e-6,
                prime: false,
                pairs: &set.pairs,
                models: set.models.view(),
                energies: true,
            };
            if avx2 {
                // SAFETY: checked above.
                unsafe {
                    k.chunk_avx2::<false, { caps::ALL }>(
                        0,
                        &mut set.states,
                        set.frames.blocks_mut(),
                        &mut set.outputs,
                        &mut [],
                    )
                };
            } else {
                k.chunk::<false, { caps::ALL }>(
                    0,
                    &mut set.states,
                    set.frames.blocks_mut(),
                    &mut set.outputs,
                    &mut [],
                );
            }
        }
        let bits = |v: &Vector3<f64>| v.map(f64::to_bits);
        for (oa, ob) in a.outputs.iter().zip(&b.outputs) {
            assert_eq!(bits(&oa.force), bits(&ob.force));
            assert_eq!(bits(&oa.torque1), bits(&ob.torque1));
            assert_eq!(bits(&oa.torque2), bits(&ob.torque2));
            assert_eq!(oa.gap.to_bits(), ob.gap.to_bits());
            assert_eq!(oa.active, ob.active);
        }
        for (fa, fb) in a.frames.iter().zip(b.frames.iter()) {
            assert_eq!(bits(&fa.t1), bits(&fb.t1));
            assert_eq!(bits(&fa.t2), bits(&fb.t2));
        }
        // Gather: both builds, same loads.
        let n = balls.len();
        let (mut f1, mut t1) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
        let (mut f2, mut t2) = (f1.clone(), t1.clone());
        let g = Gather {
            outputs: &a.outputs,
            adj: &a.adj,
            adj_start: &a.adj_start,
            applied_f: balls.applied_force(),
            applied_m: balls.applied_moment(),
            mass: balls.mass(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            terms: &[],
            radius: balls.radius(),
            inertia: balls.inertia(),
        };
        g.chunk::<false>(0, &mut f1, &mut t1);
        // SAFETY: checked above.
        unsafe { g.chunk_avx2::<false>(0, &mut f2, &mut t2) };
        assert!(f1.iter().any(|f| f.norm() > 1e-3));
        for k in 0..n {
            assert_eq!(bits(&f1[k]), bits(&f2[k]));
            assert_eq!(bits(&t1[k]), bits(&t2[k]));
        }
    }
}

#[cfg(test)]
mod merge_tests {
    use super::*;
    use models::Linear;

    type Entry = (
        Pair,
        ContactFrame,
        Linear,
        models::LinearState,
        ContactOutput,
    );

    fn entries(set: &ContactSet<Linear>) -> Vec<Entry> {
        (0..set.len())
            .map(|c| {
                (
                    set.pairs[c],
                    set.frames.get(c),
                    set.models.get(c).clone(),
                    set.states[c].clone(),
                    set.outputs[c],
                )
            })
            .collect()
    }

    /// The in-place merge against the plain definition: every old contact that is a candidate
    /// or carries load keeps its frame, parameters, state and output; every other candidate
    /// is a fresh contact; the list is sorted by pair. A template error changes nothing.
    #[test]
    fn merge_in_place_matches_the_definition() {
        let s = crate::test_packing::cycled_solver(5, 30);
        let (balls, domain) = (s.balls(), s.domain());
        let mut set = s.contacts().clone();
        // Distinct parameters on some contacts, so the palette is exercised.
        for c in (0..set.len()).step_by(7) {
            let mut m = set.models.get(c).clone();
            m.kn *= 1.0 + c as f64 * 1e-3;
            set.set_model(c, m);
        }
        let old = entries(&set);
        assert!(old.iter().any(|e| e.4.active) && old.iter().any(|e| !e.4.active));
        let n_balls = balls.len() as u32;
        let present: std::collections::BTreeSet<Pair> = old.iter().map(|e| e.0).collect();
        // Candidates: two old pairs in three, and pairs not in the list.
        let mut candidates: Vec<Pair> = old
            .iter()
            .enumerate()
            .filter(|(k, _)| k % 3 != 0)
            .map(|(_, e)| e.0)
            .collect();
        let mut x = 12345u64;
        while candidates.len() < old.len() {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let (i, j) = ((x >> 33) as u32 % n_balls, (x >> 13) as u32 % n_balls);
            if i < j && !present.contains(&[i, j]) {
                candidates.push([i, j]);
            }
        }
        candidates.sort();
        candidates.dedup();
        let template = ContactTemplate::new(set.models.get(0).clone());

        // A template that fails leaves the list as it was.
        let bad = ContactTemplate::new(Linear {
            kn: -1.0,
            ..Default::default()
        });
        let mut failed = set.clone();
        assert!(failed.merge(&candidates, balls, domain, &bad).is_err());
        assert!(entries(&failed) == old);

        let kernel = domain.image_kernel();
        let mut expected: Vec<Entry> = old
            .iter()
            .filter(|e| e.4.active || candidates.binary_search(&e.0).is_ok())
            .cloned()
            .collect();
        for &p in candidates.iter().filter(|p| !present.contains(*p)) {
            let (d, n, gap, _) =
                pair_geometry(balls.pos(), balls.radius(), &kernel, p, &Vector3::x());
            let geom = ContactGeometry {
                gap,
                ends: ContactEnds::BallBall {
                    r1: balls.radius()[p[0] as usize],
                    r2: balls.radius()[p[1] as usize],
                },
            };
            let (m, st) = template.instantiate(&geom).unwrap();
            let out = ContactOutput {
                branch: d,
                gap,
                ..Default::default()
            };
            expected.push((p, ContactFrame::from_normal(n), m, st, out));
        }
        expected.sort_by_key(|e| e.0);
        let added = candidates.iter().filter(|p| !present.contains(*p)).count();
        let kept = expected.len() - added;
        assert!(
            added > 0 && kept < old.len(),
            "some added ({added}), some dropped"
        );

        set.merge(&candidates, balls, domain, &template).unwrap();
        assert!(entries(&set) == expected);
        // The palette holds only the values in use, and the adjacency lists every end once.
        let used: std::collections::BTreeSet<u64> =
            set.models.iter().map(|m| m.kn.to_bits()).collect();
        assert_eq!(set.models().distinct().len(), used.len());
        for (c, p) in set.pairs.iter().enumerate() {
            assert!(set.ball_contacts(p[0] as usize).contains(&(2 * c as u32)));
            assert!(
                set.ball_contacts(p[1] as usize)
                    .contains(&(2 * c as u32 + 1))
            );
        }
    }
}
