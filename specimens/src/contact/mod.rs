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
//! ## Persistence
//! Contacts are kept sorted by `(i, j)`. When the Verlet list is rebuilt the old and new sorted
//! lists are merged: a pair in both keeps its history; a new pair gets a fresh state and a model
//! from the [`ContactTemplate`]; a pair that dropped out of the search distance is removed only
//! when it is unbonded and was inactive at the last step. The pair key needs no image shift:
//! periodic axes are longer than twice the search distance, so one image at most is in reach
//! (and a stored shift would change each time a ball wraps).

use crate::body::Balls;
use crate::broadphase::Pair;
use crate::domain::{Domain, ImageKernel};
use crate::error::Result;
use contact_api::{
    ContactEnds, ContactFrame, ContactGeometry, ContactModel, Events, Method, StepInput,
};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub mod frame;
pub mod wall;

/// Smallest parallel work unit of the contact loop (contacts per rayon task).
const MIN_CONTACTS_PER_TASK: usize = 512;
/// Smallest parallel work unit of the per-ball loops.
pub(crate) const MIN_BALLS_PER_TASK: usize = 256;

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

/// Scratch buffers for merging (kept to avoid allocating at each rebuild).
#[derive(Debug, Clone)]
struct MergeBuffers<M: ContactModel> {
    pairs: Vec<Pair>,
    frames: Vec<ContactFrame>,
    models: Vec<M>,
    states: Vec<M::State>,
    outputs: Vec<ContactOutput>,
}

impl<M: ContactModel> Default for MergeBuffers<M> {
    fn default() -> Self {
        MergeBuffers {
            pairs: Vec::new(),
            frames: Vec::new(),
            models: Vec::new(),
            states: Vec::new(),
            outputs: Vec::new(),
        }
    }
}

/// The ball–ball contacts of one model type (see the module docs).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct ContactSet<M: ContactModel> {
    pairs: Vec<Pair>,
    frames: Vec<ContactFrame>,
    models: Vec<M>,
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
}

impl<M: ContactModel> Default for ContactSet<M> {
    fn default() -> Self {
        ContactSet {
            pairs: Vec::new(),
            frames: Vec::new(),
            models: Vec::new(),
            states: Vec::new(),
            outputs: Vec::new(),
            adj_start: Vec::new(),
            adj: Vec::new(),
            cursor: Vec::new(),
            spare: MergeBuffers::default(),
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

    /// Contact frames (global components).
    pub fn frames(&self) -> &[ContactFrame] {
        &self.frames
    }

    /// Model values (the contacts' parameters).
    pub fn models(&self) -> &[M] {
        &self.models
    }

    /// Model values, mutable (e.g. to change a property at every contact).
    pub fn models_mut(&mut self) -> &mut [M] {
        &mut self.models
    }

    /// Contact states.
    pub fn states(&self) -> &[M::State] {
        &self.states
    }

    /// Contact states, mutable.
    pub fn states_mut(&mut self) -> &mut [M::State] {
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

    /// Model and state of contact `c` together (kernel use; `c` in range).
    #[inline]
    pub(crate) fn model_state_mut(&mut self, c: usize) -> (&mut M, &mut M::State) {
        (&mut self.models[c], &mut self.states[c])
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
        let mut n = 0;
        for c in 0..self.pairs.len() {
            if gaps.contains(self.outputs[c].gap) {
                let g = self.geometry(c, radius);
                self.models[c].apply_method(&mut self.states[c], &g, method)?;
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
                self.pairs.swap(w, r);
                self.frames.swap(w, r);
                self.models.swap(w, r);
                self.states.swap(w, r);
                self.outputs.swap(w, r);
                w += 1;
            }
        }
        self.pairs.truncate(w);
        self.frames.truncate(w);
        self.models.truncate(w);
        self.states.truncate(w);
        self.outputs.truncate(w);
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
    /// rebuilds the per-ball adjacency.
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
        sp.pairs.clear();
        sp.frames.clear();
        sp.models.clear();
        sp.states.clear();
        sp.outputs.clear();
        let (mut a, mut b) = (0usize, 0usize);
        let n_old = self.pairs.len();
        let result = (|| -> Result<()> {
            while a < n_old || b < candidates.len() {
                let take_old =
                    b >= candidates.len() || (a < n_old && self.pairs[a] <= candidates[b]);
                if take_old {
                    let in_new = b < candidates.len() && self.pairs[a] == candidates[b];
                    if in_new {
                        b += 1;
                    }
                    let keep = in_new
                        || self.outputs[a].active
                        || self.models[a].bond_status(&self.states[a]).is_bonded();
                    if keep {
                        sp.pairs.push(self.pairs[a]);
                        sp.frames.push(self.frames[a]);
                        // Moving out of the old vectors would need Option; clone is cheap for
                        // plain-data models and happens only at rebuilds.
                        sp.models.push(self.models[a].clone());
                        sp.states.push(self.states[a].clone());
                        sp.outputs.push(self.outputs[a]);
                    }
                    a += 1;
                } else {
                    let p = candidates[b];
                    let (d, n, gap, _) = pair_geometry(pos, radius, &kernel, p, &Vector3::x());
                    let geom = ContactGeometry {
                        gap,
                        ends: ContactEnds::BallBall {
                            r1: radius[p[0] as usize],
                            r2: radius[p[1] as usize],
                        },
                    };
                    let (m, s) = template.instantiate(&geom)?;
                    sp.pairs.push(p);
                    sp.frames.push(ContactFrame::from_normal(n));
                    sp.models.push(m);
                    sp.states.push(s);
                    sp.outputs.push(ContactOutput {
                        branch: d,
                        gap,
                        ..Default::default()
                    });
                    b += 1;
                }
            }
            Ok(())
        })();
        if result.is_ok() {
            std::mem::swap(&mut self.pairs, &mut sp.pairs);
            std::mem::swap(&mut self.frames, &mut sp.frames);
            std::mem::swap(&mut self.models, &mut sp.models);
            std::mem::swap(&mut self.states, &mut sp.states);
            std::mem::swap(&mut self.outputs, &mut sp.outputs);
        }
        self.spare = sp;
        result?;
        self.rebuild_adjacency(balls.len());
        Ok(())
    }

    /// Rebuilds the per-ball adjacency from `pairs` (counting sort, increasing contact index).
    pub(crate) fn rebuild_adjacency(&mut self, n_balls: usize) {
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
            for (end, &b) in p.iter().enumerate() {
                let slot = &mut self.cursor[b as usize];
                self.adj[*slot as usize] = 2 * c as u32 + end as u32;
                *slot += 1;
            }
        }
    }

    /// One force–displacement step of every contact, in parallel; results in `outputs`.
    /// With `prime`, the increments are zero (initial forces from the geometry alone).
    pub(crate) fn compute_forces(&mut self, balls: &Balls, domain: &Domain, dt: f64, prime: bool) {
        let pos = balls.pos();
        let vel = balls.vel();
        let spin = balls.spin();
        let radius = balls.radius();
        let mass = balls.mass();
        let ctx = M::Context::default();
        let kernel = domain.image_kernel();
        // Chunks of contacts per rayon task, each a plain sequential loop over zipped slices
        // (no per-item producer overhead); every contact writes only its own slots.
        let pairs = &self.pairs;
        let models = &self.models;
        (
            self.states.par_chunks_mut(MIN_CONTACTS_PER_TASK),
            self.frames.par_chunks_mut(MIN_CONTACTS_PER_TASK),
            self.outputs.par_chunks_mut(MIN_CONTACTS_PER_TASK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(chunk, (states, frames, outputs))| {
                let base = chunk * MIN_CONTACTS_PER_TASK;
                let end = base + outputs.len();
                let items = pairs[base..end]
                    .iter()
                    .zip(&models[base..end])
                    .zip(states.iter_mut())
                    .zip(frames.iter_mut())
                    .zip(outputs.iter_mut());
                for ((((&p, model), state), frame), out) in items {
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
                        continue;
                    }
                    let a1 = r1 + 0.5 * gap; // xc − x1 = a1·n
                    let a2 = r2 + 0.5 * gap; // xc − x2 = −a2·n
                    let (w1, w2) = (spin[i], spin[j]);
                    let (du, dtheta) = if prime {
                        frame::transport(frame, &n, 0.0);
                        (Vector3::zeros(), Vector3::zeros())
                    } else {
                        frame::transport(frame, &n, 0.5 * (w1 + w2).dot(&n) * dt);
                        let v2 = vel[j] + kernel.image_velocity_f(&shift);
                        let vrel = v2 + w2.cross(&(n * -a2)) - vel[i] - w1.cross(&(n * a1));
                        (
                            frame.to_local(&(vrel * dt)),
                            frame.to_local(&((w2 - w1) * dt)),
                        )
                    };
                    let (m1, m2) = (mass[i], mass[j]);
                    let input = StepInput {
                        geometry,
                        du,
                        dtheta,
                        inertial_mass: m1 * m2 / (m1 + m2),
                        dt,
                        elastic_only: false,
                    };
                    let r = model.step(state, &input, &ctx);
                    let f = frame.to_global(&r.force);
                    let m = frame.to_global(&r.moment);
                    // Both lever arms lie along n: xc − x1 = a1·n, xc − x2 = −a2·n.
                    let nxf = n.cross(&f);
                    *out = ContactOutput {
                        force: f,
                        torque1: nxf * a1 + m,
                        torque2: nxf * a2 - m,
                        branch: d,
                        gap,
                        active: r.active,
                        events: r.events,
                    };
                }
            });
    }

    /// Sums the contact loads on every ball (fixed order), adds applied forces and gravity, and
    pub(crate) fn gather(&self, balls: &mut Balls, gravity: Vector3<f64>) {
        let (force, moment, applied_f, applied_m, mass) = balls.gather_view();
        let outputs = &self.outputs;
        (force.par_iter_mut(), moment.par_iter_mut())
            .into_par_iter()
            .enumerate()
            .with_min_len(MIN_BALLS_PER_TASK)
            .for_each(|(b, (f, t))| {
                let mut fs = applied_f[b] + gravity * mass[b];
                let mut ts = applied_m[b];
                for &e in self.ball_contacts(b) {
                    let o = &outputs[(e >> 1) as usize];
                    // Branch-free (the end alternates unpredictably): `fs + (−f) = fs − f`
                    // exactly, and the torque is picked by a select of the address.
                    let end1 = e & 1 == 0;
                    let sign = if end1 { 1.0 } else { -1.0 };
                    let t = if end1 { &o.torque1 } else { &o.torque2 };
                    fs += o.force * sign;
                    ts += *t;
                }
                *f = fs;
                *t = ts;
            });
    }
}
