//! The solver: bodies, domain and one contact set, cycled PFC-style.
//!
//! One cycle:
//! 1. timestep (automatic every `interval` cycles, or fixed);
//! 2. law of motion of every ball ([`crate::cycle`]) with the forces of the last cycle;
//! 3. domain update (strain rate), periodic wrap, stop faces;
//! 4. Verlet-list check: the contact list is rebuilt (and merged, keeping history) only when
//!    `2·max|Δx| + Σ_periodic |ΔL|` since the last build reaches the skin;
//!    Walls ([`crate::wall`]) move by `v·Δt` in the same step; with walls the list is also
//!    rebuilt when `max|Δx_ball| + max|Δx_wall|` reaches the skin (a ball–wall gap shrinks by
//!    at most the sum of the two displacements);
//! 5. force–displacement law of every contact (parallel, per contact), then of every
//!    ball–facet contact ([`crate::contact::wall`]);
//! 6. gather of the contact loads on the balls (parallel, per ball, fixed order), then of the
//!    ball–facet loads (sequential, contact order).
//!
//! Without walls the wall steps are skipped (one emptiness test per cycle).
//!
//! Everything parallel writes per-contact or per-ball slots and every float reduction is either
//! sequential or a `max`/`min`, so results are bit-identical for any thread count.

use crate::body::Balls;
use crate::broadphase::{BroadPhase, Pair};
use crate::contact::wall::WallContactSet;
use crate::contact::{ContactSet, ContactTemplate};
use crate::cycle;
use crate::domain::Domain;
use crate::error::{Result, SpecimenError, check_range};
use crate::wall::Wall;
use contact_api::ContactModel;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The allowed range of a timestep recompute interval, as errors state it (the solver's,
/// the lab key's and the scene keys' `timestep_interval` and `intervals`).
pub(crate) const TIMESTEP_INTERVAL_ALLOWED: &str = "an integer from 1 to 4294967295 (cycles)";

/// How the timestep is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Timestep {
    /// From the contacts' effective stiffnesses ([`crate::cycle`] module docs), times `safety`
    /// (in (0, 1]), recomputed every `interval` cycles (≥ 1; 1 is PFC's behaviour).
    Auto {
        /// Safety factor, (0, 1].
        safety: f64,
        /// Recompute every this many cycles, ≥ 1.
        interval: u32,
    },
    /// A fixed timestep (s), > 0.
    Fixed(f64),
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverParams {
    /// Local damping α ∈ [0, 1) for every ball (PFC `ball attribute damp`).
    pub damping: f64,
    /// Timestep choice.
    pub timestep: Timestep,
    /// Gravitational acceleration (m/s²).
    pub gravity: Vector3<f64>,
    /// Verlet skin (m), > 0; `None`: 0.2 × the mean radius.
    pub skin: Option<f64>,
    /// Proximity (m) ≥ 0: contacts are created for gaps up to this value (PFC `cmat
    /// proximity`), e.g. to bond across small gaps.
    pub proximity: f64,
    /// Seed of the solver's random stream (per-contact property draws and the like).
    pub seed: u64,
}

impl Default for SolverParams {
    /// No damping, automatic timestep (safety 1, every cycle), no gravity, automatic skin,
    /// no proximity, seed 0.
    fn default() -> Self {
        SolverParams {
            damping: 0.0,
            timestep: Timestep::Auto {
                safety: 1.0,
                interval: 1,
            },
            gravity: Vector3::zeros(),
            skin: None,
            proximity: 0.0,
            seed: 0,
        }
    }
}

/// Options of [`Solver::run`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunOptions {
    /// Maximum number of cycles.
    pub max_cycles: u64,
    /// Zero every free velocity and spin every this many cycles (PFC `calm`).
    pub calm_every: Option<u64>,
    /// Stop once the average mechanical ratio is at or below this value.
    pub ratio_limit: Option<f64>,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// `max_cycles` were done.
    Cycles,
    /// The average ratio reached the limit.
    Ratio,
    /// The callback returned `Break`.
    Callback,
}

/// Summary of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunReport {
    /// Cycles done by this run.
    pub cycles: u64,
    /// Average mechanical ratio at the end.
    pub ratio: f64,
    /// Why it stopped.
    pub reason: StopReason,
}

/// Wall time (s) spent in each part of the cycle, accumulated by [`Solver::cycle_profiled`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    /// Timestep update, law of motion, domain update, wrap and stop faces (one fused pass).
    pub integrate: f64,
    /// The Verlet check.
    pub boundaries: f64,
    /// Broad phase and contact merge (only on the cycles that rebuild).
    pub rebuild: f64,
    /// Force–displacement law of every contact (geometry, frame transport, model).
    pub forces: f64,
    /// Gather of the contact loads on the balls.
    pub gather: f64,
}

impl PhaseTimes {
    /// Sum of all parts (s).
    pub fn total(&self) -> f64 {
        self.integrate + self.boundaries + self.rebuild + self.forces + self.gather
    }
}

/// Checks solver settings against the ranges [`SolverParams`] documents (used by
/// [`Solver::new`] and when a checkpoint is loaded).
pub(crate) fn check_params(params: &SolverParams) -> Result<()> {
    check_range("damping", params.damping, 0.0, 0.999_999, "[0, 1)")?;
    match params.timestep {
        Timestep::Auto { safety, interval } => {
            check_range("timestep safety factor", safety, 1e-6, 1.0, "(0, 1]")?;
            if interval == 0 {
                return Err(crate::error::invalid("timestep interval", 0, ">= 1"));
            }
        }
        Timestep::Fixed(dt) => {
            check_range(
                "fixed timestep (s)",
                dt,
                f64::MIN_POSITIVE,
                f64::MAX,
                "(0, inf)",
            )?;
        }
    }
    for k in 0..3 {
        check_range(
            "gravity (m/s^2)",
            params.gravity[k],
            f64::MIN,
            f64::MAX,
            "finite",
        )?;
    }
    check_range("proximity (m)", params.proximity, 0.0, f64::MAX, "[0, inf)")?;
    if let Some(s) = params.skin {
        check_range("skin (m)", s, f64::MIN_POSITIVE, f64::MAX, "(0, inf)")?;
    }
    Ok(())
}

/// A ball assembly with contacts of model `M` (see the module docs).
#[derive(Debug, Clone)]
pub struct Solver<M: ContactModel> {
    pub(crate) balls: Balls,
    pub(crate) domain: Domain,
    pub(crate) contacts: ContactSet<M>,
    pub(crate) template: ContactTemplate<M>,
    pub(crate) params: SolverParams,
    pub(crate) skin: f64,
    pub(crate) dt: f64,
    pub(crate) time: f64,
    pub(crate) cycles: u64,
    pub(crate) rng: Pcg64,
    pub(crate) disp: Vec<Vector3<f64>>,
    pub(crate) lengths_at_build: Vector3<f64>,
    pub(crate) rebuilds: u64,
    pub(crate) broad: BroadPhase,
    pub(crate) candidates: Vec<Pair>,
    pub(crate) walls: Vec<Wall>,
    pub(crate) wall_contacts: WallContactSet<M>,
    /// The stable-timestep estimate made in the last cycle's force and gather passes for the
    /// next cycle (the contacts' change counter at that time, the smallest per-ball step
    /// before the safety factor); see [`Solver::fused_timestep_due`].
    pub(crate) dt_next: Option<(u64, f64)>,
    /// The energy budget of the current run ([`crate::guard`]); not saved.
    pub(crate) guard: crate::guard::Guard,
    /// The energy balance's running totals while bookkeeping is on ([`crate::energy`]);
    /// `None` (the default) costs one test per cycle. Not saved.
    pub(crate) book: Option<crate::energy::EnergyBook>,
}

impl<M: ContactModel> Solver<M> {
    /// Builds a solver: wraps positions into the periodic box, finds the contacts (new ones get
    /// their model from `template`), computes the initial forces from the geometry, and the
    /// first timestep.
    pub fn new(
        balls: Balls,
        domain: Domain,
        template: ContactTemplate<M>,
        params: SolverParams,
    ) -> Result<Self> {
        check_params(&params)?;
        template.model.validate()?;
        let skin = match params.skin {
            Some(s) => check_range("skin (m)", s, f64::MIN_POSITIVE, f64::MAX, "(0, inf)")?,
            None => {
                let n = balls.len().max(1) as f64;
                let mean = balls.radius().iter().sum::<f64>() / n;
                if mean > 0.0 { 0.2 * mean } else { 1e-3 }
            }
        };
        let n = balls.len();
        let mut s = Solver {
            balls,
            domain,
            contacts: ContactSet::default(),
            template,
            params,
            skin,
            dt: 0.0,
            time: 0.0,
            cycles: 0,
            rng: Pcg64::seed_from_u64(params.seed),
            disp: vec![Vector3::zeros(); n],
            lengths_at_build: Vector3::zeros(),
            rebuilds: 0,
            broad: BroadPhase::new(),
            candidates: Vec::new(),
            walls: Vec::new(),
            wall_contacts: WallContactSet::default(),
            dt_next: None,
            guard: Default::default(),
            book: None,
        };
        cycle::apply_boundaries(&mut s.balls, &s.domain);
        s.rebuild()?;
        s.refresh_forces(true);
        s.update_timestep(true)?;
        Ok(s)
    }

    /// The balls.
    pub fn balls(&self) -> &Balls {
        &self.balls
    }

    /// The balls, mutable (velocities, fixity, applied loads, …). Changing positions by more
    /// than the skin between cycles should be followed by [`Solver::rebuild`].
    pub fn balls_mut(&mut self) -> &mut Balls {
        // Radii, masses and inertias enter the timestep.
        self.dt_next = None;
        &mut self.balls
    }

    /// The domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The domain, mutable (strain rate). Extent or condition changes should be followed by
    /// [`Solver::rebuild`].
    pub fn domain_mut(&mut self) -> &mut Domain {
        &mut self.domain
    }

    /// The contacts.
    pub fn contacts(&self) -> &ContactSet<M> {
        &self.contacts
    }

    /// The contacts, mutable (properties, methods).
    pub fn contacts_mut(&mut self) -> &mut ContactSet<M> {
        &mut self.contacts
    }

    /// The template new contacts are made from.
    pub fn template(&self) -> &ContactTemplate<M> {
        &self.template
    }

    /// Replaces the template used for contacts created from now on.
    pub fn set_template(&mut self, template: ContactTemplate<M>) -> Result<()> {
        template.model.validate()?;
        self.template = template;
        Ok(())
    }

    /// The settings.
    pub fn params(&self) -> &SolverParams {
        &self.params
    }

    /// Sets the local damping α ∈ [0, 1).
    pub fn set_damping(&mut self, alpha: f64) -> Result<()> {
        self.params.damping = check_range("damping", alpha, 0.0, 0.999_999, "[0, 1)")?;
        Ok(())
    }

    /// Sets the safety factor of the automatic timestep (in (0, 1], as [`Timestep::Auto`]) and
    /// recomputes the timestep with it, so Δt = `safety` × the stable estimate (s) from the
    /// next cycle on; the recompute interval is kept. A state with a [`Timestep::Fixed`]
    /// timestep has no safety factor to change: an error naming `timestep_safety`. Setting
    /// the factor the state already has changes nothing (not even a recompute), so an
    /// explicit override equal to the state's own factor runs bit for bit as no override.
    pub fn set_timestep_safety(&mut self, safety: f64) -> Result<()> {
        check_range("timestep_safety", safety, 1e-6, 1.0, "(0, 1]")?;
        match self.params.timestep {
            Timestep::Fixed(dt) => Err(crate::error::invalid(
                "timestep_safety",
                format!("{safety} on a state with a fixed timestep ({dt:e} s)"),
                "only an automatic timestep has a safety factor",
            )),
            Timestep::Auto { safety: old, .. } if old == safety => Ok(()),
            Timestep::Auto { interval, .. } => {
                self.params.timestep = Timestep::Auto { safety, interval };
                self.recompute_timestep()
            }
        }
    }

    /// Replaces the timestep rule by a fixed timestep `dt` (s, finite, > 0) from the next
    /// cycle on, with no cap: unlike [`Solver::set_timestep_safety`], which stops at the
    /// stable estimate, this can go past it (the stability map runs Δt = f × the estimate
    /// for f up to 2, and the divergence guard must catch what diverges).
    pub fn set_fixed_timestep(&mut self, dt: f64) -> Result<()> {
        check_range("timestep (s)", dt, f64::MIN_POSITIVE, f64::MAX, "(0, inf)")?;
        self.params.timestep = Timestep::Fixed(dt);
        self.dt_next = None;
        self.update_timestep(true)
    }

    /// Sets how often the automatic timestep is recomputed: every `interval` cycles (≥ 1, as
    /// [`Timestep::Auto`]; 1 is PFC's behaviour, recomputing every cycle), on the cycles whose
    /// count is a multiple of `interval`; the safety factor is kept. The timestep is
    /// recomputed at once, so a run starts from a fresh estimate whatever the interval.
    ///
    /// What it trades: recomputing costs a pass over the contacts and the balls (fused into
    /// the force pass where there are no ball–facet contacts), about a fifth of the
    /// instructions of a bonded A10 cycle (callgrind: 6.47 M instructions per cycle at
    /// interval 1, 5.21 M at interval 10); in between, Δt stays what the last recompute gave.
    ///
    /// Why that is safe for a moderate interval: the estimate is `safety` × the smallest
    /// `√(m/K)` over the balls ([`crate::cycle`] module docs), `K` a ball's sum of its
    /// contacts' stiffnesses. A bond breaking or softening only lowers a sum (the held Δt is
    /// then smaller than needed); a sum grows by a new contact, which adds that one contact's
    /// stiffness to each of its two balls' sums (and, little, by contact normals turning
    /// between a ball's axes), so between two recomputes the held Δt lags the limit by what
    /// the contacts made in those `interval` cycles add, a small part of a ball's sum when it
    /// has several contacts. It stays below the stable limit as long as no ball's sum grows
    /// by more than a factor 1/safety² (1.56 at safety 0.8) between recomputes; what it costs
    /// in the results is measured by the interval sweep ([`crate::scene::safety`],
    /// `intervals`; scene `interval-A10.toml`).
    ///
    /// 0 is an error naming `timestep_interval` and the allowed range; a state with a
    /// [`Timestep::Fixed`] timestep has no interval to change: an error naming
    /// `timestep_interval`. Setting the interval the state already has changes nothing (not
    /// even a recompute), so an explicit override equal to the state's own interval runs bit
    /// for bit as no override.
    pub fn set_timestep_interval(&mut self, interval: u32) -> Result<()> {
        if interval == 0 {
            return Err(crate::error::invalid(
                "timestep_interval",
                0,
                TIMESTEP_INTERVAL_ALLOWED,
            ));
        }
        match self.params.timestep {
            Timestep::Fixed(dt) => Err(crate::error::invalid(
                "timestep_interval",
                format!("{interval} on a state with a fixed timestep ({dt:e} s)"),
                "only an automatic timestep has a recompute interval",
            )),
            Timestep::Auto { interval: old, .. } if old == interval => Ok(()),
            Timestep::Auto { safety, .. } => {
                self.params.timestep = Timestep::Auto { safety, interval };
                self.recompute_timestep()
            }
        }
    }

    /// The current timestep (s).
    pub fn timestep(&self) -> f64 {
        self.dt
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Cycles done since creation.
    pub fn cycle_count(&self) -> u64 {
        self.cycles
    }

    /// Number of contact-list rebuilds since creation.
    pub fn rebuild_count(&self) -> u64 {
        self.rebuilds
    }

    /// The Verlet skin (m).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// The solver's random stream (seeded by [`SolverParams::seed`], saved in checkpoints).
    pub fn rng_mut(&mut self) -> &mut Pcg64 {
        &mut self.rng
    }

    /// Rebuilds the contact list now (broad phase + merge, history kept), ball–ball and
    /// ball–facet.
    pub fn rebuild(&mut self) -> Result<()> {
        let before = self.book_contacts();
        let extra = self.skin + self.params.proximity;
        self.broad.find_pairs(
            self.balls.pos(),
            self.balls.radius(),
            &self.domain,
            extra,
            &mut self.candidates,
        )?;
        self.contacts
            .merge(&self.candidates, &self.balls, &self.domain, &self.template)?;
        if !self.walls.is_empty() {
            self.detect_wall_contacts()?;
        }
        for d in &mut self.disp {
            *d = Vector3::zeros();
        }
        self.lengths_at_build = self.domain.lengths();
        self.rebuilds += 1;
        self.book_rebuilt(before);
        Ok(())
    }

    /// Recomputes contact forces from the current geometry with zero increments (absolute
    /// parts only) and gathers them; used after building or changing the state by hand.
    pub fn refresh_forces(&mut self, prime: bool) {
        let dt = if self.dt > 0.0 { self.dt } else { 1.0 };
        self.contacts
            .compute_forces(&self.balls, &self.domain, dt, prime, false);
        self.wall_contacts
            .compute_forces(&self.walls, &self.balls, dt, prime, None);
        self.gather_loads();
    }

    /// Ball–ball gather (which resets every ball's load), then the ball–facet loads on top.
    pub(crate) fn gather_loads(&mut self) {
        self.gather_loads_with(false);
    }

    /// [`Solver::gather_loads`]; with `timestep` (the force pass wrote the timestep terms),
    /// keeps the ball–ball stable-step estimate for the next cycle in `dt_next`.
    fn gather_loads_with(&mut self, timestep: bool) {
        let est = self
            .contacts
            .gather(&mut self.balls, self.params.gravity, timestep);
        self.dt_next = est.map(|dt| (self.contacts.version(), dt));
        if !self.wall_contacts.is_empty() {
            self.wall_contacts.gather(&mut self.balls);
        }
    }

    /// Whether this cycle's force pass should prepare the next cycle's automatic timestep:
    /// the next cycle recomputes it (`interval`) and there are no ball–facet contacts (their
    /// terms are not fused). The estimate is then exactly [`cycle::stable_timestep`] of the
    /// state after this cycle: the kernel computes each contact's terms from its new state,
    /// gap and normal, the gather sums them per ball in the same order, and
    /// [`Solver::update_timestep`] uses it only if nothing changed the contacts (their change
    /// counter) or the balls ([`Solver::balls_mut`]) in between. It saves the two extra passes
    /// over contacts and balls (and their fork-joins) of a separate timestep computation.
    fn fused_timestep_due(&self) -> bool {
        match self.params.timestep {
            Timestep::Auto { interval, .. } => {
                self.wall_contacts.is_empty() && (self.cycles + 1).is_multiple_of(interval as u64)
            }
            Timestep::Fixed(_) => false,
        }
    }

    fn update_timestep(&mut self, force: bool) -> Result<()> {
        match self.params.timestep {
            Timestep::Fixed(dt) => self.dt = dt,
            Timestep::Auto { safety, interval } => {
                let fused = self.dt_next.take();
                if force || self.cycles.is_multiple_of(interval as u64) {
                    // The estimate of the last force pass, if still current (see
                    // `fused_timestep_due`); a `None` estimate takes the general path below.
                    if !force
                        && self.wall_contacts.is_empty()
                        && let Some((version, t)) = fused
                        && version == self.contacts.version()
                        && let Some(t) = cycle::timestep_estimate(t)
                    {
                        self.dt = safety * t;
                        return Ok(());
                    }
                    let est = cycle::stable_timestep(
                        &self.balls,
                        &self.contacts,
                        &self.wall_contacts,
                        false,
                    )
                    .or_else(|| {
                        (self.dt <= 0.0)
                            .then(|| {
                                cycle::stable_timestep(
                                    &self.balls,
                                    &self.contacts,
                                    &self.wall_contacts,
                                    true,
                                )
                            })
                            .flatten()
                    });
                    match est {
                        Some(t) => self.dt = safety * t,
                        None if self.dt > 0.0 => {}
                        None => return Err(SpecimenError::NoTimestep),
                    }
                }
            }
        }
        Ok(())
    }

    /// One cycle (see the module docs).
    pub fn step(&mut self) -> Result<()> {
        self.step_timed::<false>(&mut PhaseTimes::default())
    }

    /// One cycle; with `TIMED`, adds the wall time of each part to `times` (the untimed
    /// instantiation has no clock reads).
    fn step_timed<const TIMED: bool>(&mut self, times: &mut PhaseTimes) -> Result<()> {
        let mut clock = TIMED.then(std::time::Instant::now);
        let mut lap = |slot: &mut f64| {
            if let Some(t) = clock.as_mut() {
                let now = std::time::Instant::now();
                *slot += (now - *t).as_secs_f64();
                *t = now;
            }
        };
        self.update_timestep(false)?;
        let dt = self.dt;
        // Law of motion, domain update, wrap/stop faces and the displacement check in one pass.
        let field = cycle::AffineField::of(&self.domain);
        self.domain.advance(dt);
        let max_d2 = self.integrate(field, dt);
        lap(&mut times.integrate);
        if !max_d2.is_finite() {
            // The divergence guard's first test (crate::guard): no extra pass.
            return Err(self.non_finite_error());
        }
        let dl = self.domain.lengths() - self.lengths_at_build;
        let mut drift = 2.0 * max_d2.sqrt();
        for k in 0..3 {
            if self.domain.is_periodic(k) {
                drift += dl[k].abs();
            }
        }
        if !self.walls.is_empty() {
            let mut wmax: f64 = 0.0;
            for w in &mut self.walls {
                w.advance(dt);
                wmax = wmax.max(w.moved.norm());
            }
            drift = drift.max(max_d2.sqrt() + wmax);
        }
        lap(&mut times.boundaries);
        if drift >= self.skin {
            self.rebuild()?;
            lap(&mut times.rebuild);
        }
        let fused = self.fused_timestep_due();
        self.contacts
            .compute_forces(&self.balls, &self.domain, dt, false, fused);
        if !self.wall_contacts.is_empty() {
            self.wall_contacts
                .compute_forces(&self.walls, &self.balls, dt, false, None);
        }
        lap(&mut times.forces);
        self.gather_loads_with(fused);
        if self.book.is_some() {
            self.book_step_end(dt);
        }
        lap(&mut times.gather);
        self.time += dt;
        self.cycles += 1;
        Ok(())
    }

    /// Runs `n` cycles like [`Solver::cycle`] and adds the wall time of each part of the cycle
    /// to `times` (diagnostics; the results are the same as with [`Solver::cycle`]).
    pub fn cycle_profiled(&mut self, n: u64, times: &mut PhaseTimes) -> Result<()> {
        rayon::scope(|_| {
            for _ in 0..n {
                self.step_timed::<true>(times)?;
            }
            Ok(())
        })
    }

    /// Runs `n` cycles.
    pub fn cycle(&mut self, n: u64) -> Result<()> {
        self.run(
            &RunOptions {
                max_cycles: n,
                ..Default::default()
            },
            |_| ControlFlow::Continue(()),
        )
        .map(|_| ())
    }

    /// Runs cycles until `max_cycles`, the ratio limit, or the callback (called after every
    /// cycle, e.g. for a servo or histories) returns `Break`.
    ///
    /// The whole loop runs on a thread of the current rayon pool (the global one unless called
    /// inside `ThreadPool::install`), so the per-cycle parallel loops do not pay for entering
    /// the pool from outside each time; hence the `Send` bound on the callback.
    pub fn run<F>(&mut self, opts: &RunOptions, callback: F) -> Result<RunReport>
    where
        F: FnMut(&mut Self) -> ControlFlow<()> + Send,
    {
        rayon::scope(|_| self.run_in_pool(opts, callback))
    }

    fn run_in_pool<F>(&mut self, opts: &RunOptions, mut callback: F) -> Result<RunReport>
    where
        F: FnMut(&mut Self) -> ControlFlow<()>,
    {
        if let Some(l) = opts.ratio_limit {
            check_range("ratio limit", l, 0.0, f64::MAX, "[0, inf)")?;
        }
        if opts.calm_every == Some(0) {
            return Err(crate::error::invalid("calm interval", 0, ">= 1"));
        }
        let mut done = 0;
        self.guard_start();
        let reason = loop {
            if done >= opts.max_cycles {
                break StopReason::Cycles;
            }
            self.step()?;
            self.guard_check()?;
            done += 1;
            if let Some(m) = opts.calm_every
                && done.is_multiple_of(m)
            {
                self.book_calm();
                self.balls.calm();
            }
            if let Some(l) = opts.ratio_limit
                && self.average_ratio() <= l
            {
                break StopReason::Ratio;
            }
            if callback(self).is_break() {
                break StopReason::Callback;
            }
        };
        // The cycles since the last energy check are checked too, however few.
        self.guard_finish()?;
        Ok(self.report(done, reason))
    }

    /// Cycles until the average ratio is at or below `limit` (or `max_cycles`).
    pub fn solve(&mut self, limit: f64, max_cycles: u64) -> Result<RunReport> {
        self.run(
            &RunOptions {
                max_cycles,
                calm_every: None,
                ratio_limit: Some(limit),
            },
            |_| ControlFlow::Continue(()),
        )
    }

    fn report(&self, cycles: u64, reason: StopReason) -> RunReport {
        RunReport {
            cycles,
            ratio: self.average_ratio(),
            reason,
        }
    }

    /// Applies `method` (e.g. `Method::Bond`) to every contact whose current gap lies in `gaps`;
    /// returns how many contacts it was applied to. Forces are not recomputed: call
    /// [`Solver::refresh_forces`] if the next cycle must start from the new state's forces.
    pub fn apply_method(
        &mut self,
        method: &contact_api::Method,
        gaps: contact_api::GapInterval,
    ) -> Result<usize> {
        self.contacts
            .apply_method(method, self.balls.radius(), gaps)
    }

    /// Calls `f` on every contact in order (model, state, geometry, the solver's random
    /// stream), e.g. to draw per-contact strengths reproducibly. Stops at the first error.
    pub fn map_contacts<F>(&mut self, mut f: F) -> Result<()>
    where
        F: FnMut(&mut M, &mut M::State, &contact_api::ContactGeometry, &mut Pcg64) -> Result<()>,
    {
        let radius = self.balls.radius();
        let n = self.contacts.len();
        for c in 0..n {
            let g = self.contacts.geometry(c, radius);
            let rng = &mut self.rng;
            self.contacts.update_contact(c, |m, st| f(m, st, &g, rng))?;
        }
        Ok(())
    }

    /// Zeroes every ball's velocity, spin, unbalanced force and moment (fixed components too),
    /// and the Verlet displacement bookkeeping is kept.
    pub fn reset_motion(&mut self) {
        let n = self.balls.len();
        for k in 0..n {
            self.balls.vel_mut()[k] = Vector3::zeros();
            self.balls.spin_mut()[k] = Vector3::zeros();
            self.balls.force_mut()[k] = Vector3::zeros();
            self.balls.moment_mut()[k] = Vector3::zeros();
        }
    }

    /// Replaces the contact model at every existing contact, and for contacts created later, by
    /// `template` (docs/protocols.md §1.2): pairs and frames are kept, each contact gets a model made
    /// from its current geometry and a fresh state (forces, moments and history zero); ball
    /// velocities, spins and forces are zeroed. Typically followed by `apply_method(Bond …)`,
    /// then [`Solver::refresh_forces`]`(true)` and [`Solver::recompute_timestep`].
    ///
    /// Walls are carried over (position, velocity); their ball–facet contacts are kept the same
    /// way, with models from `template` (which becomes every wall's template too: set another
    /// one with [`Solver::set_wall_template`]). [`Solver::apply_method`] does not touch them.
    pub fn replace_model<N: ContactModel>(self, template: ContactTemplate<N>) -> Result<Solver<N>> {
        template.model.validate()?;
        let contacts = self.contacts.with_model(&template, self.balls.radius())?;
        let wall_contacts = self
            .wall_contacts
            .with_model(&template, self.balls.radius())?;
        let mut s = Solver {
            balls: self.balls,
            domain: self.domain,
            contacts,
            template,
            params: self.params,
            skin: self.skin,
            dt: self.dt,
            time: self.time,
            cycles: self.cycles,
            rng: self.rng,
            disp: self.disp,
            lengths_at_build: self.lengths_at_build,
            rebuilds: self.rebuilds,
            broad: self.broad,
            candidates: self.candidates,
            walls: self.walls,
            wall_contacts,
            dt_next: None,
            guard: Default::default(),
            book: None,
        };
        s.reset_motion();
        Ok(s)
    }

    /// Recomputes the timestep now (automatic mode; fixed mode just re-reads it).
    pub fn recompute_timestep(&mut self) -> Result<()> {
        self.update_timestep(true)
    }

    /// Changes the boundary conditions. Contacts that cross a face of an axis switched from
    /// periodic to stop are removed (bonded or not), then the contact list is rebuilt. Returns
    /// the number of contacts removed.
    pub fn set_condition(&mut self, condition: [crate::domain::Boundary; 3]) -> Result<usize> {
        let old = self.domain.condition();
        let l = self.domain.lengths();
        let switched: Vec<usize> = (0..3)
            .filter(|&k| {
                old[k] == crate::domain::Boundary::Periodic
                    && condition[k] == crate::domain::Boundary::Stop
            })
            .collect();
        let pos = self.balls.pos();
        let pairs = self.contacts.pairs().to_vec();
        let outputs = self.contacts.outputs().to_vec();
        let removed = self.contacts.retain(pos.len(), |c| {
            let raw = pos[pairs[c][1] as usize] - pos[pairs[c][0] as usize];
            !switched
                .iter()
                .any(|&k| (raw[k] - outputs[c].branch[k]).abs() > 0.5 * l[k])
        });
        self.domain.set_condition(condition);
        self.rebuild()?;
        Ok(removed)
    }

    /// Changes the domain extent (m) and rebuilds the contact list. Positions are not moved;
    /// on periodic axes they are wrapped into the new box.
    pub fn set_extent(&mut self, lo: Vector3<f64>, hi: Vector3<f64>) -> Result<()> {
        self.domain.set_extent(lo, hi)?;
        cycle::apply_boundaries(&mut self.balls, &self.domain);
        self.rebuild()
    }

    /// Average mechanical ratio: `Σ|F_unbalanced| / Σ(Σ_c|F_c| + |F_applied| + m|g|)` over the
    /// balls with no fixed translational component (docs/assembly.md §7); ball–facet contacts count
    /// like contacts (once: the wall is never free). 0 when nothing is loaded.
    /// Computed on demand, sequentially (one pass over balls and one over contacts).
    pub fn average_ratio(&self) -> f64 {
        let b = &self.balls;
        let fix = b.fixity();
        let g = self.params.gravity.norm();
        let mut num = 0.0;
        let mut den = 0.0;
        for (k, f) in fix.iter().enumerate() {
            if f.translation_free() {
                num += b.force()[k].norm();
                den += b.applied_force()[k].norm() + g * b.mass()[k];
            }
        }
        for (p, o) in self.contacts.pairs().iter().zip(self.contacts.outputs()) {
            if o.active {
                let ends = fix[p[0] as usize].translation_free() as u32
                    + fix[p[1] as usize].translation_free() as u32;
                if ends > 0 {
                    den += o.force.norm() * ends as f64;
                }
            }
        }
        let wc = &self.wall_contacts;
        for (k, o) in wc.keys().iter().zip(wc.outputs()) {
            if o.active && fix[k[0] as usize].translation_free() {
                den += o.force.norm();
            }
        }
        if den > 0.0 { num / den } else { 0.0 }
    }
}
