//! # Conformance suite: property-based checks every [`ContactModel`] must pass
//!
//! The suite is generic over the trait, so a model written by a user gets the same checks as the
//! built-in ones by describing it once, in a [`Subject`]:
//!
//! ```no_run
//! use harness::conformance::{Subject, assert_conforms};
//! use proptest::prelude::*;
//!
//! // inside a #[test]: valid parameter sets (dashpots off), then the whole suite
//! let params = (1e3..1e9f64, 0.0..2.0f64)
//!     .prop_map(|(kn, fric)| models::Linear { kn, ks: kn / 2.0, fric, ..Default::default() });
//! assert_conforms(&Subject::new("linear", params.boxed()));
//! ```
//!
//! [`run_suite`] returns a [`SuiteReport`] (one row per property: cases run, pass/fail, the first
//! shrunk counterexample as text); [`assert_conforms`] panics with that report when anything fails.
//!
//! ## The properties
//! | name | what is asserted | tolerance |
//! |---|---|---|
//! | `static_contract` | every drawn parameter set validates; every table name reads; NaN, out-of-range and `+inf` (unless the range is closed at `inf]`) writes are rejected with an `InvalidValue` naming the property and leave the model untouched; read-only names give `ReadOnly`, unknown names `UnknownProperty`; invalid method arguments give `Err` without panicking; `has_area` subjects report a positive finite area | exact |
//! | `open_contact_is_force_free` | an unbonded contact whose gap is beyond the touch gap (optionally after being loaded) returns exactly zero force and moment and `active == false` | exact |
//! | `coulomb_envelope` | unbonded (never bonded, or broken): `force.x ≤ 0`, and `|Fs| ≤ μ·|Fn|·(1 + 1e-12)`; moments exactly zero unless `carries_moments` | `1e-12` relative: one rescaling `Fs·μFn/|Fs|` rounds to a few ulp |
//! | `objectivity_shear_axes` | the same motion expressed with shear axes turned by α about `n` gives forces and moments whose shear/bending parts are turned by α, normal/twist unchanged | `SuiteConfig::frame_tol` (1e-12) × the largest force (moment) seen so far in the history: rounding of an incremental update is absolute, proportional to the stored magnitude, and grows by a few ulp per step |
//! | `objectivity_rigid_rotation` | a pair rotated rigidly by a random rotation every step, frame transported with [`ContactFrame::transport`], returns the rotated global force and moment of the unrotated run | as above |
//! | `action_reaction` | swapping the ends (normal reversed, motion of 1 relative to 2, radii swapped) gives the same global force and moment on each body | as above |
//! | `energy_balance` | with dashpots off, trapezoidal work `Σ ½(F₀+F₁)·du + ½(M₀+M₁)·dθ` equals `strain + total_dissipated()` after every step; every energy is `≥ −tol` | `SuiteConfig::energy_tol` (1e-9) × `Σ|F̄||du| + |M̄||dθ|` plus `1e-12·Σ k·du²` (see [`checks`]) |
//! | `dashpot_energy` | with dashpots on, at constant velocity, the dashpot energy grows by `F_d·du` each step (`F_d` = force difference to the same run without dashpots) and never decreases | `energy_tol` × `|F_d||du|` |
//! | `save_restore` | `(model, state)` through postcard and serde_json mid-run restores equal, and the continuation is bit-for-bit identical (every response component, final energies, final state bytes); `current_response` after the restore equals the last response | exact (bits) |
//! | `extreme_inputs` | stiffness, friction, strength, timestep, mass and radius over many decades: no panic, every output finite | exact |
//! | `declared_requirements` | the law gives the same bits with the inputs its [`ContactModel::requirements`] leave out set to NaN (`dtheta`, `inertial_mass`) and with `StepInput::energies` off; a law that declares no moments returns exactly zero moments; half the cases with dashpots on | exact (bits) |
//! | `subject_matches_model` | the subject's switches agree with the model: `.with_moments()` only for a model whose `requirements()` declare moments; `.bonding(..)` whenever `Method::Bond` bonds the model; every area the model reports (with or without `.with_area()`) finite and positive | exact |
//!
//! ## What the suite assumes about a subject (the contract of [`Subject`])
//! * `params` draws **valid** parameter sets with **dashpots off**, in a range where forces and
//!   energies stay far from overflow; `extreme_params` (optional) may span many decades and may
//!   switch dashpots on.
//! * The unbonded law is compression only, with a Coulomb limit on the shear force whose friction
//!   coefficient `Subject::friction` returns (default: the `fric` property). Moment limits are the
//!   model's business and are not checked.
//! * The contact touches at `Subject::touch_gap` (default: the `rgap` property, else 0): an unbonded
//!   contact with a larger gap carries nothing.
//! * The law sees only contact-frame components (and the context the subject builds from the frame),
//!   is isotropic in the shear plane, and symmetric in its two ends.
//! * Models that can bond accept `Method::Bond { gap: (-inf, touch_gap] }` at the touch gap, start
//!   stress-free, and (when `has_tension_when_bonded`) carry tension when opened with
//!   `elastic_only`. Bonded runs take half the cases of every history property.
//! * Property ranges are written `[lo, hi)`-style (`inf` for infinity); a range the suite cannot
//!   parse (`0 or 1`) is only tested with NaN. An infinite bound is accepted only when the
//!   range is closed there (`[0, inf]`).
//! * A context that depends on the frame must be built from the `&ContactFrame` the closure
//!   receives, so the frame checks can move it consistently.

pub mod builtin;
mod checks;
mod drive;

use contact_api::{ContactFrame, ContactModel, StepInput};
use proptest::strategy::BoxedStrategy;
use std::fmt;
use std::rc::Rc;
use std::time::Duration;

pub use drive::GeometryKind;

/// Closure type producing the per-step context from the frame and the step input.
pub type ContextFn<M> = Rc<dyn Fn(&ContactFrame, &StepInput) -> <M as ContactModel>::Context>;

/// Closure type switching a model's dashpots on with a critical-damping ratio.
pub type DashpotFn<M> = Rc<dyn Fn(&M, f64) -> M>;

/// A model under test: how to draw its parameters and what it claims to do.
///
/// Build one with [`Subject::new`] and the `with_*` / flag methods; every field is public too.
pub struct Subject<M: ContactModel> {
    /// Name shown in the report.
    pub name: String,
    /// Valid parameter sets with dashpots off (the suite's main input).
    pub params: BoxedStrategy<M>,
    /// Parameter sets spanning many decades for `extreme_inputs` (defaults to `params`).
    pub extreme_params: Option<BoxedStrategy<M>>,
    /// Geometry kinds the model supports (default: ball–ball and ball–facet).
    pub geometries: Vec<GeometryKind>,
    /// Whether the model accepts `Method::Bond`.
    pub can_bond: bool,
    /// Whether `area()` always returns a positive area.
    pub has_area: bool,
    /// Whether the model returns moments (otherwise they must be exactly zero).
    pub carries_moments: bool,
    /// Whether a bonded contact carries tension (checked with `elastic_only`).
    pub has_tension_when_bonded: bool,
    /// Friction coefficient of the unbonded Coulomb limit (default: property `fric`).
    pub friction: Rc<dyn Fn(&M) -> f64>,
    /// Gap at which the unbonded contact touches (default: property `rgap`, else 0).
    pub touch_gap: Rc<dyn Fn(&M) -> f64>,
    /// Turns dashpots on with critical-damping ratio `beta` (enables `dashpot_energy`).
    pub with_dashpots: Option<DashpotFn<M>>,
    /// Per-step context (default: `Default::default()`).
    pub context: ContextFn<M>,
}

fn scalar_property<M: ContactModel>(model: &M, name: &str) -> Option<f64> {
    let geometry = contact_api::ContactGeometry::balls(1.0, 1.0);
    model
        .property(&M::State::default(), &geometry, name)
        .ok()
        .and_then(|v| v.as_scalar())
}

impl<M: ContactModel> Subject<M> {
    /// A subject with the defaults: ball–ball and ball–facet geometry, no bond, no area, no
    /// moments, friction from `fric`, touch gap from `rgap`, no dashpot hook, default context.
    pub fn new(name: impl Into<String>, params: BoxedStrategy<M>) -> Self {
        Subject {
            name: name.into(),
            params,
            extreme_params: None,
            geometries: vec![GeometryKind::BallBall, GeometryKind::BallFacet],
            can_bond: false,
            has_area: false,
            carries_moments: false,
            has_tension_when_bonded: false,
            friction: Rc::new(|m: &M| scalar_property(m, "fric").unwrap_or(0.0)),
            touch_gap: Rc::new(|m: &M| scalar_property(m, "rgap").unwrap_or(0.0)),
            with_dashpots: None,
            context: Rc::new(|_, _| Default::default()),
        }
    }

    /// Sets the strategy for `extreme_inputs`.
    pub fn with_extreme_params(mut self, params: BoxedStrategy<M>) -> Self {
        self.extreme_params = Some(params);
        self
    }

    /// Sets the supported geometry kinds.
    pub fn with_geometries(mut self, kinds: &[GeometryKind]) -> Self {
        self.geometries = kinds.to_vec();
        self
    }

    /// Declares that the model bonds, and whether a bond carries tension.
    pub fn bonding(mut self, has_tension_when_bonded: bool) -> Self {
        self.can_bond = true;
        self.has_tension_when_bonded = has_tension_when_bonded;
        self
    }

    /// Declares that `area()` always returns a positive area.
    pub fn with_area(mut self) -> Self {
        self.has_area = true;
        self
    }

    /// Declares that the model returns moments.
    pub fn with_moments(mut self) -> Self {
        self.carries_moments = true;
        self
    }

    /// Sets how the friction coefficient of the unbonded law is read.
    pub fn with_friction(mut self, f: impl Fn(&M) -> f64 + 'static) -> Self {
        self.friction = Rc::new(f);
        self
    }

    /// Sets how the touch gap (activity distance) is read.
    pub fn with_touch_gap(mut self, f: impl Fn(&M) -> f64 + 'static) -> Self {
        self.touch_gap = Rc::new(f);
        self
    }

    /// Sets the hook that switches dashpots on (critical-damping ratio `beta`).
    pub fn with_dashpots(mut self, f: impl Fn(&M, f64) -> M + 'static) -> Self {
        self.with_dashpots = Some(Rc::new(f));
        self
    }

    /// Sets the per-step context closure.
    pub fn with_context(
        mut self,
        f: impl Fn(&ContactFrame, &StepInput) -> M::Context + 'static,
    ) -> Self {
        self.context = Rc::new(f);
        self
    }
}

/// How hard the suite tries, and how strict it is.
#[derive(Debug, Clone)]
pub struct SuiteConfig {
    /// Proptest cases per property (default 256; env `BONDLAB_CONFORMANCE_CASES` overrides in
    /// [`SuiteConfig::from_env`]).
    pub cases: u32,
    /// Longest loading history, in steps (default 32).
    pub max_steps: usize,
    /// Seed of the ChaCha generator (fixed, so CI is reproducible).
    pub seed: [u8; 32],
    /// Shrinking budget per failing property.
    pub max_shrink_iters: u32,
    /// Run only the properties with these names (all when `None`).
    pub only: Option<Vec<String>>,
    /// Relative tolerance of the frame checks (objectivity, action–reaction), default 1e-12.
    pub frame_tol: f64,
    /// Relative tolerance of the energy checks, default 1e-9.
    pub energy_tol: f64,
}

impl Default for SuiteConfig {
    fn default() -> Self {
        SuiteConfig {
            cases: 256,
            max_steps: 32,
            seed: *b"bondlab conformance suite seed 1",
            max_shrink_iters: 400,
            only: None,
            frame_tol: 1e-12,
            energy_tol: 1e-9,
        }
    }
}

impl SuiteConfig {
    /// The defaults, with `BONDLAB_CONFORMANCE_CASES` (a number) and `BONDLAB_CONFORMANCE_ONLY`
    /// (comma-separated property names) read from the environment when set.
    pub fn from_env() -> Self {
        let mut c = SuiteConfig::default();
        if let Some(n) = std::env::var("BONDLAB_CONFORMANCE_CASES")
            .ok()
            .and_then(|s| s.trim().parse().ok())
        {
            c.cases = n;
        }
        if let Ok(s) = std::env::var("BONDLAB_CONFORMANCE_ONLY") {
            c.only = Some(s.split(',').map(|x| x.trim().to_string()).collect());
        }
        c
    }

    /// Same configuration with another number of cases.
    pub fn with_cases(mut self, cases: u32) -> Self {
        self.cases = cases;
        self
    }

    /// Same configuration restricted to the named properties.
    pub fn only(mut self, names: &[&str]) -> Self {
        self.only = Some(names.iter().map(|s| s.to_string()).collect());
        self
    }

    fn wants(&self, name: &str) -> bool {
        self.only
            .as_ref()
            .is_none_or(|v| v.iter().any(|n| n == name))
    }
}

/// Outcome of one property.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// Every case passed.
    Passed,
    /// A case failed; the text is the (shrunk) counterexample and why it failed.
    Failed(String),
    /// Not applicable to this subject (the text says why).
    Skipped(String),
}

/// One row of the report.
#[derive(Debug, Clone)]
pub struct PropertyResult {
    /// Property name (see the table in the module docs).
    pub name: &'static str,
    /// Test-case evaluations, shrinking included.
    pub cases_run: u32,
    /// Pass, fail or skip.
    pub outcome: Outcome,
    /// Wall time.
    pub elapsed: Duration,
}

impl PropertyResult {
    /// True when the property failed.
    pub fn failed(&self) -> bool {
        matches!(self.outcome, Outcome::Failed(_))
    }
}

/// Result of [`run_suite`].
#[derive(Debug, Clone)]
pub struct SuiteReport {
    /// Subject name.
    pub subject: String,
    /// One row per property that was asked for.
    pub results: Vec<PropertyResult>,
}

impl SuiteReport {
    /// True when no property failed (skipped ones do not count as failures).
    pub fn all_passed(&self) -> bool {
        !self.results.iter().any(PropertyResult::failed)
    }

    /// The row of a property, by name.
    pub fn get(&self, name: &str) -> Option<&PropertyResult> {
        self.results.iter().find(|r| r.name == name)
    }

    /// Names of the failed properties.
    pub fn failures(&self) -> Vec<&'static str> {
        self.results
            .iter()
            .filter(|r| r.failed())
            .map(|r| r.name)
            .collect()
    }
}

impl fmt::Display for SuiteReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "## Conformance of `{}`\n", self.subject)?;
        writeln!(f, "| property | cases | result | time (ms) |")?;
        writeln!(f, "|---|---|---|---|")?;
        for r in &self.results {
            let res = match &r.outcome {
                Outcome::Passed => "pass".to_string(),
                Outcome::Failed(_) => "**FAIL**".to_string(),
                Outcome::Skipped(why) => format!("skipped: {why}"),
            };
            writeln!(
                f,
                "| {} | {} | {} | {:.1} |",
                r.name,
                r.cases_run,
                res,
                r.elapsed.as_secs_f64() * 1e3
            )?;
        }
        for r in &self.results {
            if let Outcome::Failed(text) = &r.outcome {
                writeln!(f, "\n### `{}` failed\n{}", r.name, text)?;
            }
        }
        Ok(())
    }
}

/// Runs every property (or those `config.only` names) on `subject`.
pub fn run_suite<M: ContactModel>(subject: &Subject<M>, config: &SuiteConfig) -> SuiteReport {
    let results = checks::NAMES
        .iter()
        .zip(checks::all::<M>())
        .enumerate()
        .filter(|(_, (name, _))| config.wants(name))
        .map(|(i, (name, check))| {
            let t0 = std::time::Instant::now();
            let (cases_run, outcome) = check(subject, config, i as u8);
            PropertyResult {
                name,
                cases_run,
                outcome,
                elapsed: t0.elapsed(),
            }
        })
        .collect();
    SuiteReport {
        subject: subject.name.clone(),
        results,
    }
}

/// Names of every property, in the order they run.
pub fn property_names() -> Vec<&'static str> {
    checks::NAMES.to_vec()
}

/// Runs the suite with [`SuiteConfig::from_env`] and panics with the report if anything fails
/// (for use inside `#[test]`). Returns the report otherwise.
pub fn assert_conforms<M: ContactModel>(subject: &Subject<M>) -> SuiteReport {
    assert_conforms_with(subject, &SuiteConfig::from_env())
}

/// [`assert_conforms`] with an explicit configuration.
pub fn assert_conforms_with<M: ContactModel>(
    subject: &Subject<M>,
    config: &SuiteConfig,
) -> SuiteReport {
    let report = run_suite(subject, config);
    assert!(report.all_passed(), "{report}");
    report
}
