//! The single-contact driver: prescribed relative motion on independent contacts of one model.
//!
//! Each contact ([`ContactSetup`]) has its own label, parameters, geometry, start-up methods,
//! motion history and optional per-step context. [`run`] steps all contacts in lockstep with a
//! fixed `dt` (they do not interact), records them every `record_every` steps, and stops when
//! every motion is exhausted, the step cap is reached, or the [`StopRule`] fires.
//!
//! Per step and contact: `du = velocity·dt`, `dθ = spin·dt` (contact frame, end 2 relative to
//! end 1); the gap is updated first (`gap += du.x`, so [`StepInput::geometry`] is the end-of-step
//! geometry), then the law is stepped. The contact frame is fixed: a single-contact history has no
//! rigid rotation to transport.

use crate::error::HarnessError;
pub use crate::history::{
    Breakage, ContactHistory, Extreme, FailureMode, FinishedContact, Peaks, Run,
};
use crate::motion::Segment;
use crate::record::Record;
use contact_api::{
    BondStatus, ContactError, ContactGeometry, ContactModel, ContactResponse, Events, Method,
    StepInput,
};
use nalgebra::Vector3;

/// When to end a run before the motion histories are exhausted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StopRule {
    /// Run every segment to the end (or to the step cap).
    #[default]
    Never,
    /// Once every contact that was bonded after the start-up methods has lost its bond, run
    /// `extra_steps` more steps and stop. Never fires when no contact started bonded.
    AfterBondsBroken {
        /// Steps to run after the last bond broke.
        extra_steps: u64,
    },
    /// Once every contact has carried load at some step and none carries load now, run
    /// `extra_steps` more steps and stop.
    AfterAllInactive {
        /// Steps to run after the last contact became inactive.
        extra_steps: u64,
    },
}

/// Settings shared by every contact of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverConfig {
    /// Fixed timestep (s), > 0.
    pub dt: f64,
    /// Inertial mass of each pair (kg), > 0; used by dashpots only.
    pub inertial_mass: f64,
    /// Suspend every non-linear limit of the law (PFC "solve elastic").
    pub elastic_only: bool,
    /// Record every this many steps (≥ 1); step 0 and each contact's last step are always
    /// recorded.
    pub record_every: u64,
    /// Early stop.
    pub stop: StopRule,
    /// Hard cap on the number of steps, if any (≥ 1).
    pub max_steps: Option<u64>,
    /// Relaxation factor `r` of the constant-normal-stress feedback, in (0, 1]. Each step of a
    /// [`Segment::normal_stress`] segment opens the contact by
    /// `du.x = r·(σ·A − Fn)/k`, with `A = M::area`, `Fn` the previous normal force and
    /// `k = effective_stiffness().normal`. For a linear spring whose effective stiffness is
    /// its true stiffness, the stress error shrinks by `(1 − r)` per step (`r = 1` lands in one
    /// step); dashpot-corrected stiffnesses are larger, which only slows convergence. Default
    /// 0.5 (error below 1e-12 of the initial error after 40 steps).
    pub stress_relaxation: f64,
}

impl Default for DriverConfig {
    fn default() -> Self {
        DriverConfig {
            dt: 1e-6,
            inertial_mass: 1.0,
            elastic_only: false,
            record_every: 1,
            stop: StopRule::Never,
            max_steps: None,
            stress_relaxation: 0.5,
        }
    }
}

impl DriverConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), HarnessError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(HarnessError::invalid(
                "dt",
                self.dt,
                "a finite time step > 0 (s)",
            ));
        }
        if !(self.inertial_mass.is_finite() && self.inertial_mass > 0.0) {
            return Err(HarnessError::invalid(
                "inertial_mass",
                self.inertial_mass,
                "a finite mass > 0 (kg)",
            ));
        }
        if self.record_every == 0 {
            return Err(HarnessError::invalid("record_every", 0, "an integer >= 1"));
        }
        if self.max_steps == Some(0) {
            return Err(HarnessError::invalid(
                "max_steps",
                0,
                "an integer >= 1, or none",
            ));
        }
        let r = self.stress_relaxation;
        if !(r.is_finite() && r > 0.0 && r <= 1.0) {
            return Err(HarnessError::invalid("stress_relaxation", r, "(0, 1]"));
        }
        Ok(())
    }
}

/// What a per-step context provider is told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContextInput {
    /// The step about to be taken (1-based).
    pub step: u64,
    /// Time at the end of that step (s).
    pub time: f64,
    /// Geometry at the end of the step (gap already updated).
    pub geometry: ContactGeometry,
    /// The response of the previous step (force on end 1, tension positive).
    pub last_response: ContactResponse,
}

/// Closure that updates the model context in place before each step.
pub type ContextUpdate<C> = Box<dyn FnMut(&ContextInput, &mut C)>;

/// Where a contact's [`ContactModel::Context`] comes from.
pub enum ContextSource<C> {
    /// The same value every step (`C::default()` unless set).
    Fixed(C),
    /// A closure that updates the value before each step (e.g. a mean block-stress tensor that
    /// follows the contact force). It starts from `C::default()`.
    Update(ContextUpdate<C>),
}

impl<C: Default> Default for ContextSource<C> {
    fn default() -> Self {
        ContextSource::Fixed(C::default())
    }
}

/// One contact to drive.
pub struct ContactSetup<M: ContactModel> {
    /// Unique, non-empty label (the `contact` CSV column and the plot legend).
    pub label: String,
    /// The parameters (already set; [`run`] validates them).
    pub model: M,
    /// Initial geometry; the driver updates `gap` each step.
    pub geometry: ContactGeometry,
    /// Methods applied in order on a fresh state before the first step (deformability, bond, …).
    pub methods: Vec<Method>,
    /// The motion history.
    pub motion: Vec<Segment>,
    /// The per-step context.
    pub context: ContextSource<M::Context>,
}

impl<M: ContactModel> ContactSetup<M> {
    /// A contact with no methods, no motion and the default context.
    pub fn new(label: impl Into<String>, model: M, geometry: ContactGeometry) -> Self {
        ContactSetup {
            label: label.into(),
            model,
            geometry,
            methods: Vec::new(),
            motion: Vec::new(),
            context: ContextSource::default(),
        }
    }

    /// Adds start-up methods.
    pub fn with_methods(mut self, methods: impl IntoIterator<Item = Method>) -> Self {
        self.methods.extend(methods);
        self
    }

    /// Appends motion segments.
    pub fn with_motion(mut self, segments: impl IntoIterator<Item = Segment>) -> Self {
        self.motion.extend(segments);
        self
    }

    /// Uses a fixed context value.
    pub fn with_context(mut self, context: M::Context) -> Self {
        self.context = ContextSource::Fixed(context);
        self
    }

    /// Uses a per-step context closure.
    pub fn with_context_fn(
        mut self,
        update: impl FnMut(&ContextInput, &mut M::Context) + 'static,
    ) -> Self {
        self.context = ContextSource::Update(Box::new(update));
        self
    }
}

struct Live<M: ContactModel> {
    label: String,
    model: M,
    state: M::State,
    geometry: ContactGeometry,
    motion: Vec<Segment>,
    segment: usize,
    segment_step: u64,
    done: bool,
    steps: u64,
    u: Vector3<f64>,
    theta: Vector3<f64>,
    last: ContactResponse,
    work: f64,
    pending: Events,
    started_bonded: bool,
    was_active: bool,
    history: ContactHistory,
    /// Update `history.peaks` every step (always in [`run`]; a [`Stepper`] may go without).
    peaks: bool,
}

/// A contact's context: where it comes from, and the value a closure updates.
struct Context<C> {
    source: ContextSource<C>,
    value: C,
}

/// `by_hand`: a [`Stepper`]'s contact, which needs no motion (its steps are given one by one).
/// The context is returned beside the contact, so that the contact is `Send` whatever the
/// model's context is.
fn prepare<M: ContactModel>(
    setup: ContactSetup<M>,
    by_hand: bool,
) -> Result<(Live<M>, Context<M::Context>), HarnessError> {
    let ContactSetup {
        label,
        mut model,
        geometry,
        methods,
        motion,
        context,
    } = setup;
    let where_ = format!("contact `{label}`");
    let err = |e: ContactError| HarnessError::model(&where_, e);
    if !(geometry.gap.is_finite() && geometry.ends.is_valid()) {
        return Err(HarnessError::invalid(
            format!("geometry of contact `{label}`"),
            format!("{geometry:?}"),
            "a finite gap and finite positive radii / area / length",
        ));
    }
    if motion.is_empty() && !by_hand {
        return Err(HarnessError::invalid(
            format!("motion of contact `{label}`"),
            "no segment",
            "at least one segment",
        ));
    }
    for (i, s) in motion.iter().enumerate() {
        s.validate(i).map_err(|e| match e {
            HarnessError::InvalidSetting {
                name,
                value,
                allowed,
            } => HarnessError::InvalidSetting {
                name: format!("contact `{label}` {name}"),
                value,
                allowed,
            },
            other => other,
        })?;
        if s.normal_stress.is_some() && model.area(&geometry).is_none() {
            return Err(HarnessError::NoArea {
                contact: label.clone(),
                model: M::NAME,
                segment: i,
            });
        }
    }
    model.validate().map_err(err)?;
    let mut state = M::State::default();
    for m in &methods {
        model.apply_method(&mut state, &geometry, m).map_err(err)?;
    }
    model.validate().map_err(err)?;
    let last = model.current_response(&state);
    let initial_status = model.bond_status(&state);
    let history = ContactHistory {
        label: label.clone(),
        model: M::NAME,
        initial_status,
        records: Vec::new(),
        peaks: Peaks::default(),
        steps: 0,
    };
    let mut live = Live {
        label,
        model,
        state,
        geometry,
        motion,
        segment: 0,
        segment_step: 0,
        done: false,
        steps: 0,
        u: Vector3::zeros(),
        theta: Vector3::zeros(),
        last,
        work: 0.0,
        pending: Events::NONE,
        started_bonded: initial_status.is_bonded(),
        was_active: last.active,
        history,
        peaks: true,
    };
    if !by_hand {
        live.record(0.0);
    }
    let context = Context {
        source: context,
        value: M::Context::default(),
    };
    Ok((live, context))
}

impl<M: ContactModel> Live<M> {
    fn record(&mut self, dt: f64) {
        let r = self.take_record(dt);
        self.history.records.push(r);
    }

    /// The record now; clears the events gathered since the previous one.
    fn take_record(&mut self, dt: f64) -> Record {
        let f = self.last.force;
        let m = self.last.moment;
        let r = Record {
            step: self.steps,
            time: self.steps as f64 * dt,
            gap: self.geometry.gap,
            normal_displacement: self.u.x,
            shear_displacement: [self.u.y, self.u.z],
            twist_rotation: self.theta.x,
            bending_rotation: [self.theta.y, self.theta.z],
            normal_force: f.x,
            shear_force: [f.y, f.z],
            twist_moment: m.x,
            bending_moment: [m.y, m.z],
            area: self.model.area(&self.geometry),
            active: self.last.active,
            bond_status: self.model.bond_status(&self.state),
            energies: self.model.energies(&self.state),
            work: self.work,
            events: self.pending,
        };
        self.pending = Events::NONE;
        r
    }

    fn recorded_last_step(&self) -> bool {
        self.history.records.last().map(|r| r.step) == Some(self.steps)
    }

    /// One step of this contact; sets `done` when its motion is exhausted.
    fn advance(
        &mut self,
        cfg: &DriverConfig,
        context: &mut Context<M::Context>,
    ) -> Result<(), HarnessError> {
        let seg = self.motion[self.segment];
        let step = self.steps + 1;
        let mut du = seg.velocity * cfg.dt;
        let dtheta = seg.spin * cfg.dt;
        if let Some(sigma) = seg.normal_stress {
            let area = self
                .model
                .area(&self.geometry)
                .ok_or_else(|| HarnessError::NoArea {
                    contact: self.label.clone(),
                    model: M::NAME,
                    segment: self.segment,
                })?;
            let k = self
                .model
                .effective_stiffness(&self.state, &self.geometry)
                .normal;
            if !(k.is_finite() && k > 0.0) {
                return Err(HarnessError::NoStiffness {
                    contact: self.label.clone(),
                    stiffness: k,
                    step,
                });
            }
            du.x = cfg.stress_relaxation * (sigma * area - self.last.force.x) / k;
        }
        let ctx = match &mut context.source {
            ContextSource::Fixed(c) => &*c,
            ContextSource::Update(f) => {
                let input = ContextInput {
                    step,
                    time: step as f64 * cfg.dt,
                    geometry: ContactGeometry {
                        gap: self.geometry.gap + du.x,
                        ..self.geometry
                    },
                    last_response: self.last,
                };
                f(&input, &mut context.value);
                &context.value
            }
        };
        self.apply(du, dtheta, cfg, ctx);
        self.segment_step += 1;
        if self.segment_step >= seg.steps {
            self.segment += 1;
            self.segment_step = 0;
            if self.segment >= self.motion.len() {
                self.done = true;
            }
        }
        Ok(())
    }

    /// One step with the increments `du` (m) and `dtheta` (rad): the gap first, then the law,
    /// work, displacements, events and peaks.
    fn apply(
        &mut self,
        du: Vector3<f64>,
        dtheta: Vector3<f64>,
        cfg: &DriverConfig,
        ctx: &M::Context,
    ) {
        let step = self.steps + 1;
        self.geometry.gap += du.x;
        let input = StepInput {
            geometry: self.geometry,
            du,
            dtheta,
            inertial_mass: cfg.inertial_mass,
            dt: cfg.dt,
            elastic_only: cfg.elastic_only,
            energies: true,
        };
        let was_bonded = self.peaks && self.model.bond_status(&self.state).is_bonded();
        let resp = self.model.step(&mut self.state, &input, ctx);
        self.work += 0.5 * (self.last.force + resp.force).dot(&du)
            + 0.5 * (self.last.moment + resp.moment).dot(&dtheta);
        self.u += du;
        self.theta += dtheta;
        self.last = resp;
        self.pending.insert(resp.events);
        self.was_active |= resp.active;
        self.steps = step;
        if self.peaks {
            self.update_peaks(was_bonded);
        }
    }

    fn update_peaks(&mut self, was_bonded: bool) {
        let f = self.last.force;
        let fnorm = f.x;
        let area = self.model.area(&self.geometry);
        let extreme = Extreme {
            force: fnorm,
            stress: area.map(|a| fnorm / a),
            step: self.steps,
            normal_displacement: self.u.x,
        };
        let p = &mut self.history.peaks;
        if fnorm > 0.0 && p.tension.is_none_or(|e| fnorm > e.force) {
            p.tension = Some(extreme);
        }
        if fnorm < 0.0 && p.compression.is_none_or(|e| fnorm < e.force) {
            p.compression = Some(extreme);
        }
        let fs = f.y.hypot(f.z);
        if fs > 0.0 && p.shear.is_none_or(|(s, _)| fs > s) {
            p.shear = Some((fs, self.steps));
        }
        if p.breakage.is_none() {
            let ev = self.last.events;
            let status = self.model.bond_status(&self.state);
            let mode = if ev.contains(Events::BOND_BROKE_TENSION) {
                Some(FailureMode::Tension)
            } else if ev.contains(Events::BOND_BROKE_SHEAR) {
                Some(FailureMode::Shear)
            } else if was_bonded && status == BondStatus::BrokenTension {
                Some(FailureMode::Tension)
            } else if was_bonded && status == BondStatus::BrokenShear {
                Some(FailureMode::Shear)
            } else {
                None
            };
            if let Some(mode) = mode {
                p.breakage = Some(Breakage {
                    step: self.steps,
                    mode,
                    normal_displacement: self.u.x,
                    shear_displacement: self.u.y.hypot(self.u.z),
                });
            }
        }
    }
}

fn check_labels<M: ContactModel>(setups: &[ContactSetup<M>]) -> Result<(), HarnessError> {
    if setups.is_empty() {
        return Err(HarnessError::invalid(
            "contacts",
            "none",
            "at least one contact",
        ));
    }
    for (i, s) in setups.iter().enumerate() {
        if s.label.trim().is_empty() {
            return Err(HarnessError::invalid(
                format!("label of contact {i}"),
                "\"\"",
                "a non-empty label",
            ));
        }
        if setups[..i].iter().any(|o| o.label == s.label) {
            return Err(HarnessError::invalid(
                format!("label of contact {i}"),
                &s.label,
                "a label not used by another contact",
            ));
        }
    }
    Ok(())
}

fn stop_condition<M: ContactModel>(rule: StopRule, live: &[Live<M>]) -> Option<u64> {
    match rule {
        StopRule::Never => None,
        StopRule::AfterBondsBroken { extra_steps } => {
            let mut bonded = live.iter().filter(|c| c.started_bonded).peekable();
            bonded.peek()?;
            let all_broken = live
                .iter()
                .filter(|c| c.started_bonded)
                .all(|c| !c.model.bond_status(&c.state).is_bonded());
            all_broken.then_some(extra_steps)
        }
        StopRule::AfterAllInactive { extra_steps } => live
            .iter()
            .all(|c| c.was_active && !c.last.active)
            .then_some(extra_steps),
    }
}

/// Drives every contact through its motion and returns the recorded histories.
///
/// Errors (never panics): a setting out of range ([`DriverConfig::validate`]), an empty or
/// duplicate label, an empty or non-finite motion, invalid geometry, a model error from
/// `validate` or a start-up method, or a normal-stress segment on a model without area or
/// stiffness.
pub fn run<M: ContactModel>(
    config: &DriverConfig,
    setups: Vec<ContactSetup<M>>,
) -> Result<Run<M>, HarnessError> {
    config.validate()?;
    check_labels(&setups)?;
    let (mut live, mut contexts): (Vec<_>, Vec<_>) = setups
        .into_iter()
        .map(|s| prepare(s, false))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip();
    let cap = config.max_steps.unwrap_or(u64::MAX);
    let mut step = 0u64;
    let mut stop_at: Option<u64> = None;
    while step < cap && live.iter().any(|c| !c.done) {
        if stop_at.is_some_and(|s| step >= s) {
            break;
        }
        step += 1;
        for (c, ctx) in live.iter_mut().zip(&mut contexts).filter(|(c, _)| !c.done) {
            c.advance(config, ctx)?;
            if c.done || step.is_multiple_of(config.record_every) {
                c.record(config.dt);
            }
        }
        if stop_at.is_none() {
            stop_at = stop_condition(config.stop, &live).map(|extra| step.saturating_add(extra));
        }
    }
    let contacts = live
        .into_iter()
        .map(|mut c| {
            if !c.recorded_last_step() {
                c.record(config.dt);
            }
            c.history.steps = c.steps;
            FinishedContact {
                history: c.history,
                model: c.model,
                state: c.state,
                geometry: c.geometry,
            }
        })
        .collect();
    Ok(Run {
        contacts,
        dt: config.dt,
        steps: step,
    })
}

/// One contact stepped by hand (e.g. from a script): each [`Stepper::step`] is one step of
/// [`run`] with the given increments, so the same increments give [`run`]'s records, bit for
/// bit; records are taken only when asked for ([`Stepper::take_record`]). The contact's
/// motion and context in its [`ContactSetup`] are not used (the motion may be empty; the
/// context is the model's default).
pub struct Stepper<M: ContactModel> {
    live: Live<M>,
    config: DriverConfig,
}

impl<M: ContactModel> Stepper<M> {
    /// Validates `config` and the contact (as [`run`] does) and applies its start-up methods.
    pub fn new(config: DriverConfig, setup: ContactSetup<M>) -> Result<Self, HarnessError> {
        config.validate()?;
        check_labels(std::slice::from_ref(&setup))?;
        Ok(Stepper {
            live: prepare(setup, true)?.0,
            config,
        })
    }

    /// One step with the increments `du` (m) and `dtheta` (rad), contact frame, end 2
    /// relative to end 1 (`du.x > 0` opens), with the model's default context.
    pub fn step(&mut self, du: Vector3<f64>, dtheta: Vector3<f64>) {
        // Made per step, so the stepper is `Send` whatever the context type is (for the
        // built-in models it is `()`).
        let ctx = M::Context::default();
        self.live.apply(du, dtheta, &self.config, &ctx);
    }

    /// The record now (time `steps·dt`); clears the events gathered since the previous one.
    pub fn take_record(&mut self) -> Record {
        self.live.take_record(self.config.dt)
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.live.steps
    }

    /// The settings.
    pub fn config(&self) -> &DriverConfig {
        &self.config
    }

    /// Stops tracking the peaks and breakage ([`Stepper::peaks`] then stays as it is): a
    /// few bond-status reads and comparisons less per step, for a caller that records what it
    /// needs (about a quarter of a bonded soft-bond step's cost).
    pub fn without_peaks(mut self) -> Self {
        self.live.peaks = false;
        self
    }

    /// The peaks and breakage so far (checked every step unless [`Stepper::without_peaks`]).
    pub fn peaks(&self) -> &Peaks {
        &self.live.history.peaks
    }
}
