//! Ball–facet contacts of one model type (the same `M` as the ball–ball contacts), one per
//! (ball, wall) pair.
//!
//! ## Geometry
//! With `p` the closest point of the wall to the ball centre `x_b` ([`Wall::closest_point`]:
//! face, edge or vertex region of the nearest facet on whose active side the centre lies) and
//! `d = |p − x_b|`: normal `n = (p − x_b)/d` (end 1 = the ball, end 2 = the wall), gap
//! `g = d − R` (negative when overlapping), contact point `x_c = x_b + (R + g/2)·n` (the middle
//! of the overlap, as for two balls). The model sees `ContactEnds::BallFacet { r: R }`: the
//! facet is an end of infinite radius (docs/assembly.md §9), so linear deformability uses
//! `r = L = R` and soft-bond `R̄ = λ·R`, `L = R`. A ball whose centre is behind every facet of
//! the wall gets no load from it (gap `+inf`, inactive, law not called).
//!
//! ## Kinematics
//! `v_rel = v_wall − (v_b + ω_b×(x_c − x_b))`, `du = v_rel·Δt`, `dθ = (0 − ω_b)·Δt` in frame
//! components, after the frame was transported (`contact::frame`) to the new normal and twisted
//! by `½(ω_b + 0)·n·Δt` (the ball–ball rule with a non-rotating end 2). Inertial mass: `m_b`.
//!
//! ## Loads
//! The model's force `F` (on end 1, tension positive) becomes the global force on the ball,
//! with torque `(x_c − x_b)×F + M`; the wall gets `−F` ([`WallContactSet::wall_force`]).
//! Balls add their wall loads after the ball–ball gather, in increasing contact order (sorted
//! by ball, then wall): the sums do not depend on the thread count.
//!
//! ## Persistence
//! Contacts are kept sorted by `(ball, wall)`. Detection runs with the Verlet rebuild: every
//! ball within `skin + proximity` of a wall (gap) is a candidate; the merge keeps the history
//! of pairs already present and drops a pair that left the search distance only when it is
//! unbonded and was inactive at the last step (as ball–ball contacts). A contact that moves
//! from one facet to another keeps its state; its stored shear force and moments turn with the
//! frame (background note §2.7).

use crate::body::Balls;
use crate::contact::{ContactTemplate, frame};
use crate::error::Result;
use crate::wall::Wall;
use contact_api::{
    ContactEnds, ContactFrame, ContactGeometry, ContactModel, Events, Method, StepInput,
};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Smallest parallel work unit of the wall-contact loop.
const MIN_WALL_CONTACTS_PER_TASK: usize = 64;

/// What the kernel keeps of a ball–facet contact's last step, in global components.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallContactOutput {
    /// Force on the ball (N); the wall gets the opposite. Compression pushes the ball away from
    /// the wall (`force · n < 0`).
    pub force: Vector3<f64>,
    /// Torque on the ball about its centre (N·m): lever-arm torque plus the model's moment.
    pub torque: Vector3<f64>,
    /// Contact point `x_c` (m).
    pub point: Vector3<f64>,
    /// Gap (m), negative when overlapping; `+inf` when the ball is behind the wall.
    pub gap: f64,
    /// Facet of the wall the closest point lies on.
    pub facet: u32,
    /// Whether the contact carried load at the last step.
    pub active: bool,
    /// Events raised at the last step.
    pub events: Events,
}

impl Default for WallContactOutput {
    fn default() -> Self {
        WallContactOutput {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            point: Vector3::zeros(),
            gap: f64::INFINITY,
            facet: 0,
            active: false,
            events: Events::default(),
        }
    }
}

/// Scratch buffers for merging (kept so rebuilds do not allocate once warm).
#[derive(Debug, Clone)]
struct Spare<M: ContactModel> {
    keys: Vec<[u32; 2]>,
    frames: Vec<ContactFrame>,
    models: Vec<M>,
    states: Vec<M::State>,
    outputs: Vec<WallContactOutput>,
    candidates: Vec<([u32; 2], f64, Vector3<f64>)>,
}

impl<M: ContactModel> Default for Spare<M> {
    fn default() -> Self {
        Spare {
            keys: Vec::new(),
            frames: Vec::new(),
            models: Vec::new(),
            states: Vec::new(),
            outputs: Vec::new(),
            candidates: Vec::new(),
        }
    }
}

/// The ball–facet contacts of one model type and the template of each wall (module docs).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct WallContactSet<M: ContactModel> {
    keys: Vec<[u32; 2]>,
    frames: Vec<ContactFrame>,
    models: Vec<M>,
    states: Vec<M::State>,
    outputs: Vec<WallContactOutput>,
    templates: Vec<ContactTemplate<M>>,
    /// Contacts of ball `b` are `ball_start[b]..ball_start[b+1]`; empty when there is none.
    #[serde(skip)]
    ball_start: Vec<u32>,
    #[serde(skip)]
    spare: Spare<M>,
    /// Whether the laws book their dissipation (`StepInput::energies`); a run setting.
    #[serde(skip)]
    energies: bool,
}

impl<M: ContactModel> Default for WallContactSet<M> {
    fn default() -> Self {
        WallContactSet {
            keys: Vec::new(),
            frames: Vec::new(),
            models: Vec::new(),
            states: Vec::new(),
            outputs: Vec::new(),
            templates: Vec::new(),
            ball_start: Vec::new(),
            spare: Spare::default(),
            energies: false,
        }
    }
}

/// Normal, gap and closest point of ball `x` (radius `r`) against `wall`.
#[inline]
fn facet_geometry(
    wall: &Wall,
    x: &Vector3<f64>,
    r: f64,
) -> Option<(Vector3<f64>, f64, Vector3<f64>, u32)> {
    let c = wall.closest_point(x)?;
    // `closest_point` only accepts centres strictly in front of a facet, so distance > 0.
    let n = (c.point - x) * (1.0 / c.distance);
    Some((n, c.distance - r, c.point, c.facet as u32))
}

impl<M: ContactModel> WallContactSet<M> {
    /// Number of contacts (active or not).
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when there is no contact.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// `[ball, wall]` of every contact, sorted.
    pub fn keys(&self) -> &[[u32; 2]] {
        &self.keys
    }

    /// Contact frames (normal from the ball to the wall).
    pub fn frames(&self) -> &[ContactFrame] {
        &self.frames
    }

    /// Model values.
    pub fn models(&self) -> &[M] {
        &self.models
    }

    /// Model values, mutable.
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
    pub fn outputs(&self) -> &[WallContactOutput] {
        &self.outputs
    }

    /// The template of wall `w`'s new contacts.
    pub fn template(&self, w: usize) -> Option<&ContactTemplate<M>> {
        self.templates.get(w)
    }

    /// Number of contacts active at the last step.
    pub fn active_count(&self) -> usize {
        self.outputs.iter().filter(|o| o.active).count()
    }

    /// The geometry handed to the model for contact `c` (last gap, the ball's radius from
    /// `radius`); `None` when out of range.
    pub fn contact_geometry(&self, c: usize, radius: &[f64]) -> Option<ContactGeometry> {
        let k = self.keys.get(c)?;
        Some(ContactGeometry {
            gap: self.outputs[c].gap,
            ends: ContactEnds::BallFacet {
                r: *radius.get(k[0] as usize)?,
            },
        })
    }

    #[inline]
    pub(crate) fn geometry(&self, c: usize, radius: &[f64]) -> ContactGeometry {
        ContactGeometry {
            gap: self.outputs[c].gap,
            ends: ContactEnds::BallFacet {
                r: radius[self.keys[c][0] as usize],
            },
        }
    }

    /// Contacts of ball `b` (a range of contact indices; empty when `b` has none).
    #[inline]
    pub fn ball_range(&self, b: usize) -> Range<usize> {
        if b + 1 < self.ball_start.len() {
            self.ball_start[b] as usize..self.ball_start[b + 1] as usize
        } else {
            0..0
        }
    }

    pub(crate) fn push_template(&mut self, t: ContactTemplate<M>) {
        self.templates.push(t);
    }

    pub(crate) fn pop_template(&mut self) {
        self.templates.pop();
    }

    pub(crate) fn set_template(&mut self, w: usize, t: ContactTemplate<M>) {
        self.templates[w] = t;
    }

    /// Force the balls exert on wall `w` (N, global): `−Σ F` over its contacts, in order.
    pub fn wall_force(&self, w: usize) -> Vector3<f64> {
        let mut f = Vector3::zeros();
        for (k, o) in self.keys.iter().zip(&self.outputs) {
            if k[1] as usize == w && o.active {
                f -= o.force;
            }
        }
        f
    }

    /// Applies `method` to every contact (of wall `wall`, or of all walls with `None`) whose
    /// last gap lies in `gaps`; returns how many were changed.
    pub fn apply_method(
        &mut self,
        method: &Method,
        radius: &[f64],
        gaps: contact_api::GapInterval,
        wall: Option<usize>,
    ) -> Result<usize> {
        let mut n = 0;
        for c in 0..self.keys.len() {
            if wall.is_none_or(|w| self.keys[c][1] as usize == w)
                && gaps.contains(self.outputs[c].gap)
            {
                let g = self.geometry(c, radius);
                self.models[c].apply_method(&mut self.states[c], &g, method)?;
                n += 1;
            }
        }
        Ok(n)
    }

    /// Rebuilds the per-ball ranges from `keys` (sorted by ball).
    pub(crate) fn rebuild_index(&mut self, n_balls: usize) {
        self.ball_start.clear();
        if self.keys.is_empty() {
            return;
        }
        self.ball_start.resize(n_balls + 1, 0);
        for k in &self.keys {
            self.ball_start[k[0] as usize + 1] += 1;
        }
        for b in 0..n_balls {
            self.ball_start[b + 1] += self.ball_start[b];
        }
    }

    /// Finds the (ball, wall) pairs within `extra` (gap) and merges them into the contact list
    /// (module docs); new contacts get the model of their wall's template.
    pub(crate) fn detect(&mut self, walls: &[Wall], balls: &Balls, extra: f64) -> Result<()> {
        let pos = balls.pos();
        let radius = balls.radius();
        let mut sp = std::mem::take(&mut self.spare);
        sp.candidates.clear();
        for (b, x) in pos.iter().enumerate() {
            let r = radius[b];
            let reach = r + extra;
            for (w, wall) in walls.iter().enumerate() {
                if wall.box_distance2(x) > reach * reach {
                    continue;
                }
                if let Some((n, gap, _, _)) = facet_geometry(wall, x, r)
                    && gap <= extra
                {
                    sp.candidates.push(([b as u32, w as u32], gap, n));
                }
            }
        }
        sp.keys.clear();
        sp.frames.clear();
        sp.models.clear();
        sp.states.clear();
        sp.outputs.clear();
        let n_old = self.keys.len();
        let (mut a, mut c) = (0usize, 0usize);
        let result = (|| -> Result<()> {
            let nc = sp.candidates.len();
            while a < n_old || c < nc {
                let take_old = c >= nc || (a < n_old && self.keys[a] <= sp.candidates[c].0);
                if take_old {
                    let in_new = c < nc && self.keys[a] == sp.candidates[c].0;
                    if in_new {
                        c += 1;
                    }
                    if in_new
                        || self.outputs[a].active
                        || self.models[a].bond_status(&self.states[a]).is_bonded()
                    {
                        sp.keys.push(self.keys[a]);
                        sp.frames.push(self.frames[a]);
                        sp.models.push(self.models[a].clone());
                        sp.states.push(self.states[a].clone());
                        sp.outputs.push(self.outputs[a]);
                    }
                    a += 1;
                } else {
                    let (key, gap, n) = sp.candidates[c];
                    let geom = ContactGeometry {
                        gap,
                        ends: ContactEnds::BallFacet {
                            r: radius[key[0] as usize],
                        },
                    };
                    let (m, s) = self.templates[key[1] as usize].instantiate(&geom)?;
                    sp.keys.push(key);
                    sp.frames.push(ContactFrame::from_normal(n));
                    sp.models.push(m);
                    sp.states.push(s);
                    sp.outputs.push(WallContactOutput {
                        gap,
                        ..Default::default()
                    });
                    c += 1;
                }
            }
            Ok(())
        })();
        if result.is_ok() {
            std::mem::swap(&mut self.keys, &mut sp.keys);
            std::mem::swap(&mut self.frames, &mut sp.frames);
            std::mem::swap(&mut self.models, &mut sp.models);
            std::mem::swap(&mut self.states, &mut sp.states);
            std::mem::swap(&mut self.outputs, &mut sp.outputs);
        }
        self.spare = sp;
        result?;
        self.rebuild_index(balls.len());
        Ok(())
    }

    /// Turns the laws' energy bookkeeping on or off (see `ContactSet::set_energies`).
    pub fn set_energies(&mut self, on: bool) {
        self.energies = on;
    }

    /// One force–displacement step of every contact (of wall `only`, when given), in parallel
    /// into per-contact slots. With `prime`, the increments are zero.
    pub(crate) fn compute_forces(
        &mut self,
        walls: &[Wall],
        balls: &Balls,
        dt: f64,
        prime: bool,
        only: Option<u32>,
    ) {
        let pos = balls.pos();
        let vel = balls.vel();
        let spin = balls.spin();
        let radius = balls.radius();
        let mass = balls.mass();
        let energies = self.energies;
        let ctx = M::Context::default();
        (
            self.keys.par_iter(),
            self.models.par_iter(),
            self.states.par_iter_mut(),
            self.frames.par_iter_mut(),
            self.outputs.par_iter_mut(),
        )
            .into_par_iter()
            .with_min_len(MIN_WALL_CONTACTS_PER_TASK)
            .for_each(|(key, model, state, frame, out)| {
                if only.is_some_and(|w| w != key[1]) {
                    return;
                }
                let (b, wall) = (key[0] as usize, &walls[key[1] as usize]);
                let (x, r) = (pos[b], radius[b]);
                let Some((n, gap, _, facet)) = facet_geometry(wall, &x, r) else {
                    *out = WallContactOutput {
                        point: x,
                        ..Default::default()
                    };
                    return;
                };
                let geometry = ContactGeometry {
                    gap,
                    ends: ContactEnds::BallFacet { r },
                };
                let arm = r + 0.5 * gap; // x_c − x_b = arm·n
                let point = x + n * arm;
                if !out.active && !model.is_active(state, &geometry) {
                    *out = WallContactOutput {
                        point,
                        gap,
                        facet,
                        ..Default::default()
                    };
                    return;
                }
                let w = spin[b];
                let (du, dtheta) = if prime {
                    frame::transport(frame, &n, 0.0);
                    (Vector3::zeros(), Vector3::zeros())
                } else {
                    frame::transport(frame, &n, 0.5 * w.dot(&n) * dt);
                    let vrel = wall.velocity() - vel[b] - w.cross(&(n * arm));
                    (frame.to_local(&(vrel * dt)), frame.to_local(&(-w * dt)))
                };
                let input = StepInput {
                    geometry,
                    du,
                    dtheta,
                    inertial_mass: mass[b],
                    dt,
                    elastic_only: false,
                    energies,
                };
                let res = model.step(state, &input, &ctx);
                let f = frame.to_global(&res.force);
                let m = frame.to_global(&res.moment);
                *out = WallContactOutput {
                    force: f,
                    torque: n.cross(&f) * arm + m,
                    point,
                    gap,
                    facet,
                    active: res.active,
                    events: res.events,
                };
            });
    }

    /// Adds every contact's load to its ball's unbalanced force and moment, in contact order.
    pub(crate) fn gather(&self, balls: &mut Balls) {
        for (k, o) in self.keys.iter().zip(&self.outputs) {
            if o.active {
                let b = k[0] as usize;
                balls.force_mut()[b] += o.force;
                balls.moment_mut()[b] += o.torque;
            }
        }
    }

    /// The same contacts with another model type: every wall's template becomes `template`
    /// and each contact gets a model made from its current geometry and a fresh state.
    pub(crate) fn with_model<N: ContactModel>(
        &self,
        template: &ContactTemplate<N>,
        radius: &[f64],
    ) -> Result<WallContactSet<N>> {
        let mut out = WallContactSet::<N>::default();
        for c in 0..self.keys.len() {
            let g = self.geometry(c, radius);
            let (m, st) = template.instantiate(&g)?;
            out.outputs.push(WallContactOutput {
                point: self.outputs[c].point,
                gap: self.outputs[c].gap,
                facet: self.outputs[c].facet,
                active: m.is_active(&st, &g),
                ..Default::default()
            });
            out.models.push(m);
            out.states.push(st);
        }
        out.keys = self.keys.clone();
        out.frames = self.frames.clone();
        out.templates = vec![template.clone(); self.templates.len()];
        out.rebuild_index(radius.len());
        Ok(out)
    }

    /// Checks the keys against the ball and wall counts (checkpoint loading).
    pub(crate) fn check(&self, n_balls: usize, n_walls: usize) -> bool {
        let n = self.keys.len();
        self.templates.len() == n_walls
            && [
                self.frames.len(),
                self.models.len(),
                self.states.len(),
                self.outputs.len(),
            ]
            .iter()
            .all(|&l| l == n)
            && self
                .keys
                .iter()
                .all(|k| (k[0] as usize) < n_balls && (k[1] as usize) < n_walls)
            && self.keys.windows(2).all(|p| p[0] < p[1])
    }
}
