//! Scenes in TOML: a specimen's genesis parameters and the steps run on it.
//!
//! ```toml
//! name = "brick-A10"            # optional, default the file stem
//! jobs = 2                      # lab runs at a time (default: the thread count); [1, 1024]
//! energies = false              # energy balance of every lab run (PFC's `model energy on`):
//!                               #   boundary work, strain, kinetic, dissipation in each
//!                               #   summary.json (crate::energy); true or false, default false
//!
//! [genesis]                     # every key optional; defaults docs/protocols.md §1.1
//! resolution = 10.0             # balls across the lateral width
//! d_avg = 2.5e-3                # m
//! ratio = 1.66                  # d_max/d_min
//! porosity = 0.36
//! seed = 10001
//! density = 2000.0              # kg/m³
//! damping = 0.7
//! emod = 1e8                    # Pa, genesis linear E*
//! kratio = 2.5                  # genesis κ*
//! fric = 0.0
//! relax_cycles = 1000           # with calm every relax_calm cycles
//! relax_calm = 100
//! relax_ratio = 5e-3
//! iso_stress = -1e5             # Pa, tension positive
//! servo_gain = 1e-4             # 1/(Pa·s)
//! servo_tolerance = 1e-2
//! iso_ratio = 1e-3
//! safety = 0.8                  # timestep safety factor
//! max_cycles = 2000000          # per solve phase
//! model = "linear"              # the genesis contact law, any registered model (default
//!                               #   "linear": deformability emod/kratio, fric); another model
//!                               #   gets `fric` when it has that property, and its own
//!                               #   parameters from [genesis.properties]
//!
//! [genesis.properties]          # optional: properties of the genesis model, set by name
//! fric = 0.0                    #   (e.g. hz_emod = 1e9 for a Hertz law)
//!
//! [output]
//! history_every = 100           # cycles between history rows (history.csv)
//! vtk = true                    # VTK snapshots at the start and end of every step
//! vtk_every = 0                 # and every this many cycles inside steps (0: none)
//! compression_positive = false  # lab figures compression positive (default: tension positive)
//!
//! [[steps]]
//! kind = "genesis"              # §1.1, saved as `state` (default "iso")
//! state = "iso"
//!
//! [[steps]]
//! kind = "bond"                 # §1.2 from `from` (default: the current state)
//! from = "iso"
//! variants = [                  # each saved as "bonded-<tag>"; see BondVariant for the keys
//!   { tag = "S0", soft = 0.0, cut = 1.0 },
//!   { tag = "S10", soft = 10.0, cut = 0.0, ten_std = 2e6 },
//! ]
//!
//! [[steps]]
//! kind = "restore"              # `state = "bonded-S0"` (from the output folder) or `file = "x.ckpt"`
//! state = "bonded-S0"
//!
//! [[steps]]
//! kind = "cycle"                # also "solve" (ratio, max_cycles), "save" (state), "vtk" (name)
//! cycles = 1000
//!
//! [[steps]]
//! kind = "lab"                  # a lab test of docs/protocols.md §1.3–1.4 (crate::lab)
//! test = "triax"                # tt, tt2, ucs, ucs2, triax
//! from = "bonded-S0"            # saved state it starts from (default: a copy of the current)
//! rate = 1.0                    # 1/s, axial strain rate magnitude (default 1.0)
//! confinement = -1e5            # Pa, triax only (required there), < 0
//! name = "triax-S0-p100kPa"     # output folder DIR/<name>/ (default: LabSpec::default_name)
//! max_cycles = 5000000          # safety cap of the loading stage (default LabParams)
//! servo_tolerance = 1e-3        # triax only: confinement tolerance (relative) and
//! servo_ratio = 1e-4            #   average ratio (defaults LabParams)
//! seating = "ground-flat"       # ucs only: "ground-flat" (default) or "touching" (lab::platens)
//! platen_friction = 0.0         # ucs only: ball–platen friction μ, finite and >= 0 (default:
//!                               #   the bonded model's fric, docs/protocols.md §1.4); default name
//!                               #   gets `-mu<μ>` (e.g. ucs-S0-mu0)
//! platen_bmul = 0.0             # ucs only: the platen contacts' sb_bmul λb (bending limit
//! platen_tmul = 0.0             #   λb·|Fn|·R̄/4) and sb_tmul λt (twisting limit
//!                               #   λt·(2/3)·μ·|Fn|·R̄), finite and >= 0 (default 1); default
//!                               #   name gets `-bmul<λb>`, `-tmul<λt>`
//! timestep_safety = 0.5         # safety factor of the automatic timestep, (0, 1] (default:
//!                               #   the state's own, the genesis `safety`); an error on a
//!                               #   state with a fixed timestep; default name gets
//!                               #   `-safety<s>` (e.g. tt2-S0-safety0.5)
//! timestep_interval = 10        # recompute the automatic timestep every this many cycles,
//!                               #   an integer >= 1 (default: the state's own, 1 for every
//!                               #   genesis); an error on a state with a fixed timestep;
//!                               #   default name gets `-interval<n>` (after `-safety<s>`)
//!
//! [[steps]]
//! kind = "safety_sweep"         # the timestep sweep (scene::safety), from ONE state
//! from = "bonded-S0"            # saved state (default: the current state)
//! name = "safety"               # output folder DIR/<name>/ (default "safety")
//! safeties = [0.25, 0.5, 0.8, 1.0]  # each in (0, 1], distinct (default these); the
//!                               #   smallest is the reference of the relative differences
//! intervals = [1, 10, 50]       # timestep recompute intervals (cycles), integers >= 1,
//!                               #   distinct (default [1]); rows: every (safety, interval)
//!                               #   pair; reference: smallest safety at smallest interval
//! tests = ["tt2", "ucs2"]       # tension then unconfined compression (default these)
//! rate = 1.0                    # 1/s (default 1.0)
//! ```
//!
//! Every `lab` step leaves the current state as it was, so consecutive `lab` steps are
//! independent: they run as one list, `jobs` at a time ([`crate::lab::run_list`]; results
//! identical to running them one by one). A scene with `lab` steps also writes
//! `lab-report.md` and the group figures ([`crate::lab::report`]) into the output folder.
//!
//! Unknown keys, wrong types and out-of-range values are errors naming the file, the line and
//! the key ([`SceneError`]).

pub mod ensemble;
mod run;
pub mod safety;
pub mod sweep;

pub use run::{
    AnyState, Goal, Observer, OtherState, Quiet, RunOptions, SceneRun, StateReport, check_steps,
    genesis_template_for, load_state, load_state_in, load_state_with_history,
    load_state_with_history_in, run_scene, run_scene_spread, run_scene_with,
};

use crate::bonding::BondVariant;
use crate::genesis::BrickParams;
use crate::lab::{LabParams, LabSpec, LabTest, Seating};
use contact_api::{ContactModel, textspan};
use serde::Deserialize;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A scene file that cannot be used: the file, and the line and key where known.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct SceneError {
    /// The scene file.
    pub path: PathBuf,
    /// "line N, `key`: what is wrong".
    pub message: String,
}

/// Output settings of a scene.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSettings {
    /// Cycles between history rows, ≥ 1.
    pub history_every: u64,
    /// VTK snapshots at the start and end of every step.
    pub vtk: bool,
    /// Cycles between VTK snapshots inside steps (0: only at the start and end).
    pub vtk_every: u64,
    /// Lab figures (each run's and the group figures) compression positive, the
    /// geomechanics habit; default tension positive. The CSV and JSON numbers do not change.
    pub compression_positive: bool,
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings {
            history_every: 100,
            vtk: true,
            vtk_every: 0,
            compression_positive: false,
        }
    }
}

/// One step of a scene.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// The §1.1 genesis, saved as `state`.
    Genesis {
        /// State name.
        state: String,
    },
    /// The §1.2 bonding, one saved state per variant (`bonded-<tag>`); the last one becomes
    /// the current state.
    Bond {
        /// The state bonded (default: the current one).
        from: Option<String>,
        /// The variants.
        variants: Vec<BondVariant>,
    },
    /// Save the current state under a name.
    Save {
        /// State name.
        state: String,
    },
    /// Continue from a saved state (in the output folder) or a checkpoint file.
    Restore {
        /// State name (`DIR/<state>.ckpt`).
        state: Option<String>,
        /// Or a checkpoint file (relative to the scene file).
        file: Option<PathBuf>,
    },
    /// Cycle the current state.
    Cycle {
        /// Number of cycles, ≥ 1.
        cycles: u64,
    },
    /// Cycle to an average ratio.
    Solve {
        /// Ratio limit, > 0.
        ratio: f64,
        /// Cycle cap (error beyond it).
        max_cycles: u64,
    },
    /// A VTK snapshot of the current state.
    Vtk {
        /// Snapshot name.
        name: String,
    },
    /// A lab test ([`crate::lab`]) on a copy of a saved or the current state.
    Lab {
        /// The state it starts from (`DIR/<from>.ckpt`); `None`: the current state.
        from: Option<String>,
        /// Test, rate, confinement, run name, variant tag (the `from` name without `bonded-`).
        spec: LabSpec,
        /// Settings (caps and triax tolerances from the step's keys, else the defaults).
        params: LabParams,
    },
    /// The resolution sweep ([`sweep`]): for every resolution and seed, genesis with the
    /// scene's `[genesis]` table, bonding and two lab tests; a table of mean and spread.
    Sweep {
        /// What to run.
        spec: sweep::SweepSpec,
    },
    /// The timestep sweep ([`safety`]): from one bonded state, a tension and a compression
    /// test per (safety factor, recompute interval) pair; a table of the differences from the
    /// smallest safety at the smallest interval.
    SafetySweep {
        /// The state it starts from (`DIR/<from>.ckpt`); `None`: the current state.
        from: Option<String>,
        /// What to run (the variant tag is the `from` name without `bonded-`).
        spec: safety::SafetySpec,
    },
}

impl Step {
    /// Short label for reports and file names.
    pub fn kind(&self) -> &'static str {
        match self {
            Step::Genesis { .. } => "genesis",
            Step::Bond { .. } => "bond",
            Step::Save { .. } => "save",
            Step::Restore { .. } => "restore",
            Step::Cycle { .. } => "cycle",
            Step::Solve { .. } => "solve",
            Step::Vtk { .. } => "vtk",
            Step::Lab { .. } => "lab",
            Step::Sweep { .. } => "sweep",
            Step::SafetySweep { .. } => "safety_sweep",
        }
    }
}

/// A parsed, validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Name (the `name` key or the file stem).
    pub name: String,
    /// The file it came from (relative paths in steps are resolved against its folder).
    pub path: PathBuf,
    /// Genesis parameters.
    pub genesis: BrickParams,
    /// The contact law of the genesis (`[genesis] model` and `[genesis.properties]`).
    pub genesis_model: GenesisModel,
    /// Outputs.
    pub output: OutputSettings,
    /// Steps, in order.
    pub steps: Vec<Step>,
    /// Lab runs at a time (the `jobs` key); `None`: [`crate::lab::default_jobs`].
    pub jobs: Option<usize>,
    /// Energy bookkeeping of the lab runs (the `energies` key, default false): each run's
    /// `summary.json` gets its energy balance ([`crate::energy`]).
    pub energies: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    name: Option<String>,
    jobs: Option<Spanned<i64>>,
    energies: Option<bool>,
    genesis: Option<Spanned<RawGenesis>>,
    output: Option<Spanned<OutputSettings>>,
    steps: Vec<Spanned<RawStep>>,
}

/// The genesis contact law of a scene: a registered model name and properties set by name.
///
/// The name is checked, and the properties set and validated, when the scene runs against a
/// model set ([`run_scene_with`]); errors name the file, the line and the key.
#[derive(Debug, Clone, PartialEq)]
pub struct GenesisModel {
    /// Model name (`ContactModel::NAME`), default `linear`.
    pub name: String,
    /// Properties set on every genesis contact, in file order (after `fric`).
    pub properties: Vec<(String, contact_api::PropertyValue)>,
    /// Whether the scene gave `[genesis] fric` itself (a model without a `fric` property
    /// rejects it then; otherwise it keeps its own default).
    pub fric_given: bool,
    /// "FILE: line N, `model`", for errors about the name.
    pub(crate) name_at: String,
    /// "FILE: line N, `key`" of each property, for errors about its value.
    pub(crate) properties_at: Vec<String>,
}

impl Default for GenesisModel {
    fn default() -> Self {
        GenesisModel {
            name: models::Linear::NAME.to_string(),
            properties: Vec::new(),
            fric_given: false,
            name_at: "[genesis] `model`".into(),
            properties_at: Vec::new(),
        }
    }
}

impl GenesisModel {
    /// Whether this is the built-in linear genesis law with nothing changed, which the
    /// genesis runs exactly as [`crate::genesis::genesis_template`] makes it.
    pub fn is_default_linear(&self) -> bool {
        self.name == models::Linear::NAME && self.properties.is_empty()
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawGenesis {
    model: Option<Spanned<String>>,
    properties: Option<Spanned<toml::Table>>,
    resolution: f64,
    d_avg: f64,
    ratio: f64,
    porosity: f64,
    seed: u64,
    density: f64,
    damping: f64,
    // Options: a scene with another genesis law must not set the linear law's keys, and
    // `fric` applies only where the law has that property (`check_genesis_model`).
    emod: Option<f64>,
    kratio: Option<f64>,
    fric: Option<f64>,
    relax_cycles: u64,
    relax_calm: u64,
    relax_ratio: f64,
    iso_stress: f64,
    servo_gain: f64,
    servo_tolerance: f64,
    iso_ratio: f64,
    safety: f64,
    max_cycles: u64,
}

impl Default for RawGenesis {
    fn default() -> Self {
        let p = BrickParams::default();
        RawGenesis {
            model: None,
            properties: None,
            resolution: p.resolution,
            d_avg: p.d_avg,
            ratio: p.size_ratio,
            porosity: p.porosity,
            seed: p.seed,
            density: p.density,
            damping: p.damping,
            emod: None,
            kratio: None,
            fric: None,
            relax_cycles: p.relax_cycles,
            relax_calm: p.relax_calm,
            relax_ratio: p.relax_ratio,
            iso_stress: p.iso_stress,
            servo_gain: p.servo_gain,
            servo_tolerance: p.servo_tolerance,
            iso_ratio: p.iso_ratio,
            safety: p.safety,
            max_cycles: p.max_cycles,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Genesis,
    Bond,
    Save,
    Restore,
    Cycle,
    Solve,
    Vtk,
    Lab,
    Sweep,
    #[serde(rename = "safety_sweep")]
    SafetySweep,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    kind: Kind,
    state: Option<String>,
    from: Option<String>,
    file: Option<PathBuf>,
    name: Option<String>,
    cycles: Option<u64>,
    ratio: Option<f64>,
    max_cycles: Option<u64>,
    variants: Option<Vec<Spanned<BondVariant>>>,
    test: Option<String>,
    rate: Option<f64>,
    confinement: Option<f64>,
    servo_tolerance: Option<f64>,
    servo_ratio: Option<f64>,
    resolutions: Option<Vec<f64>>,
    seeds: Option<Vec<u64>>,
    tests: Option<Vec<String>>,
    seating: Option<String>,
    platen_friction: Option<f64>,
    platen_bmul: Option<f64>,
    platen_tmul: Option<f64>,
    timestep_safety: Option<f64>,
    safeties: Option<Vec<f64>>,
    // Any TOML value, checked by `interval_value` (so a negative or fractional interval gets
    // the key's range in its error, not the deserializer's "expected u32").
    timestep_interval: Option<toml::Value>,
    intervals: Option<Vec<toml::Value>>,
}

/// Reads and validates a scene file.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    parse(path, &text)
}

/// A name usable as a file stem: letters, digits, `-`, `_`, `.` (not leading).
pub fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

struct Ctx<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Ctx<'_> {
    /// An error about `key` inside `span`: the key's own line when it is written there, else
    /// the line where the span starts.
    fn at(
        &self,
        span: Option<Range<usize>>,
        key: &str,
        message: impl std::fmt::Display,
    ) -> SceneError {
        let message = textspan::key_message(self.text, span, key, message);
        SceneError {
            path: self.path.to_path_buf(),
            message,
        }
    }
}

fn range_msg(value: impl std::fmt::Display, allowed: &str) -> String {
    format!("{value} is out of range (allowed: {allowed})")
}

/// Parses scene text; `path` names the file in errors and anchors relative paths.
pub fn parse(path: &Path, text: &str) -> Result<Scene, SceneError> {
    let cx = Ctx { path, text };
    let raw: RawScene = toml::from_str(text).map_err(|e| SceneError {
        path: path.to_path_buf(),
        message: textspan::describe(text, e.span(), e.message()),
    })?;
    let (mut genesis, gspan) = match raw.genesis {
        Some(g) => {
            let span = g.span();
            (g.into_inner(), Some(span))
        }
        None => (RawGenesis::default(), None),
    };
    let genesis_model = check_genesis_model(&cx, &mut genesis, gspan.clone())?;
    let genesis = check_genesis(&cx, genesis, gspan)?;
    let (output, ospan) = match raw.output {
        Some(o) => {
            let span = o.span();
            (o.into_inner(), Some(span))
        }
        None => (OutputSettings::default(), None),
    };
    if output.history_every == 0 {
        return Err(cx.at(ospan, "history_every", range_msg(0, ">= 1")));
    }
    if raw.steps.is_empty() {
        return Err(cx.at(None, "steps", "a scene needs at least one step"));
    }
    let max_jobs = crate::lab::run::MAX_JOBS;
    let jobs = match raw.jobs {
        Some(j) => {
            let (span, v) = (j.span(), *j.get_ref());
            if !(1..=max_jobs as i64).contains(&v) {
                return Err(cx.at(
                    Some(span),
                    "jobs",
                    range_msg(v, &format!("[1, {max_jobs}]")),
                ));
            }
            Some(v as usize)
        }
        None => None,
    };
    let mut steps: Vec<Step> = Vec::new();
    for s in raw.steps {
        let span = s.span();
        let step = check_step(&cx, s.into_inner(), span.clone())?;
        if let Step::Lab { spec, .. } = &step {
            let taken = steps
                .iter()
                .any(|o| matches!(o, Step::Lab { spec: t, .. } if t.name == spec.name));
            if taken {
                return Err(cx.at(
                    Some(span),
                    "kind",
                    format!(
                        "a second lab run named {:?} (give one a different `name`)",
                        spec.name
                    ),
                ));
            }
        }
        steps.push(step);
    }
    let name = raw.name.unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into())
    });
    Ok(Scene {
        name,
        path: path.to_path_buf(),
        genesis,
        genesis_model,
        output,
        steps,
        jobs,
        energies: raw.energies.unwrap_or(false),
    })
}

/// Reads `model` and `[genesis.properties]` out of the genesis table.
fn check_genesis_model(
    cx: &Ctx,
    g: &mut RawGenesis,
    span: Option<Range<usize>>,
) -> Result<GenesisModel, SceneError> {
    let at = |span: Option<Range<usize>>, key: &str| {
        // "line N, `key`" with no message: the location alone.
        let m = textspan::key_message(cx.text, span, key, "");
        format!(
            "{}: {}",
            cx.path.display(),
            m.trim_end_matches(": ").trim_end_matches(':')
        )
    };
    let mut m = GenesisModel {
        fric_given: g.fric.is_some(),
        ..Default::default()
    };
    if let Some(name) = g.model.take() {
        let sp = name.span();
        m.name = name.into_inner();
        m.name_at = at(Some(sp.clone()), "model");
        if !models::registry::valid_model_name(&m.name) {
            return Err(cx.at(
                Some(sp),
                "model",
                format!(
                    "{:?} is not a model name (allowed: a registered model, e.g. \"linear\")",
                    m.name
                ),
            ));
        }
    }
    if m.name != models::Linear::NAME {
        // The deformability keys are the linear law's; another law takes its parameters by
        // name, so a scene cannot believe it set a stiffness that nothing reads.
        for (key, given) in [("emod", g.emod.is_some()), ("kratio", g.kratio.is_some())] {
            if given {
                return Err(cx.at(
                    span.clone(),
                    key,
                    format!(
                        "applies to the linear genesis law only; set the properties of `{}` in [genesis.properties]",
                        m.name
                    ),
                ));
            }
        }
    }
    if let Some(table) = g.properties.take() {
        let tspan = table.span();
        // The table is sorted by key: put the properties back in file order, which is the
        // order they are set in.
        let mut entries: Vec<_> = table.into_inner().into_iter().collect();
        entries.sort_by_key(|(key, _)| {
            textspan::find_key(cx.text, Some(tspan.start..cx.text.len()), key)
                .map_or(usize::MAX, |(_, at)| at)
        });
        for (key, value) in entries {
            let where_ = Some(tspan.clone());
            if key == "fric" && m.fric_given {
                return Err(cx.at(
                    where_,
                    "fric",
                    "given twice: as [genesis] fric and in [genesis.properties]; keep one",
                ));
            }
            let v = property_value(&value).map_err(|e| cx.at(where_.clone(), &key, e))?;
            m.properties_at.push(at(where_, &key));
            m.properties.push((key, v));
        }
    }
    Ok(m)
}

/// A TOML value as a model property: a number (booleans 1/0), a 3-vector or a table of
/// `[multiplier, distance]` rows.
fn property_value(v: &toml::Value) -> Result<contact_api::PropertyValue, String> {
    use contact_api::PropertyValue;
    let num = |v: &toml::Value| match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let expected = "a number, a [x, y, z] vector or a [[m, d], ...] table";
    match v {
        toml::Value::Boolean(b) => Ok(PropertyValue::Scalar(if *b { 1.0 } else { 0.0 })),
        toml::Value::Array(a) if a.iter().all(|x| x.is_array()) => a
            .iter()
            .map(|row| {
                match row
                    .as_array()
                    .map(|r| r.iter().map(num).collect::<Vec<_>>())
                {
                    Some(r) if r.len() == 2 && r.iter().all(Option::is_some) => {
                        Ok([r[0].unwrap_or_default(), r[1].unwrap_or_default()])
                    }
                    _ => Err(format!(
                        "table rows must be [multiplier, distance] (got {row})"
                    )),
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(PropertyValue::Table),
        toml::Value::Array(a) => match a.iter().map(num).collect::<Option<Vec<_>>>() {
            Some(x) if x.len() == 3 => Ok(PropertyValue::Vector([x[0], x[1], x[2]])),
            _ => Err(format!("{v} is not {expected}")),
        },
        other => num(other)
            .map(PropertyValue::Scalar)
            .ok_or_else(|| format!("{other} is not {expected}")),
    }
}

fn check_genesis(
    cx: &Ctx,
    g: RawGenesis,
    span: Option<Range<usize>>,
) -> Result<BrickParams, SceneError> {
    let big = f64::MAX;
    let tiny = f64::MIN_POSITIVE;
    let d = BrickParams::default();
    let (emod, kratio, fric) = (
        g.emod.unwrap_or(d.emod),
        g.kratio.unwrap_or(d.kratio),
        g.fric.unwrap_or(d.fric),
    );
    let checks: [(&str, f64, f64, f64, &str); 16] = [
        ("resolution", g.resolution, 2.0, 1000.0, "[2, 1000]"),
        ("d_avg", g.d_avg, tiny, big, "(0, inf) m"),
        ("ratio", g.ratio, 1.0, 100.0, "[1, 100]"),
        ("porosity", g.porosity, 0.01, 0.99, "[0.01, 0.99]"),
        ("density", g.density, tiny, big, "(0, inf) kg/m3"),
        ("damping", g.damping, 0.0, 0.999_999, "[0, 1)"),
        ("emod", emod, tiny, big, "(0, inf) Pa"),
        ("kratio", kratio, 0.0, big, "[0, inf)"),
        ("fric", fric, 0.0, big, "[0, inf)"),
        ("relax_ratio", g.relax_ratio, tiny, big, "(0, inf)"),
        ("iso_stress", g.iso_stress, -big, big, "finite, Pa"),
        ("servo_gain", g.servo_gain, tiny, big, "(0, inf) 1/(Pa s)"),
        ("servo_tolerance", g.servo_tolerance, tiny, 1.0, "(0, 1]"),
        ("iso_ratio", g.iso_ratio, tiny, big, "(0, inf)"),
        ("safety", g.safety, 1e-6, 1.0, "(0, 1]"),
        ("max_cycles", g.max_cycles as f64, 1.0, big, ">= 1"),
    ];
    for (key, v, lo, hi, allowed) in checks {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(cx.at(span.clone(), key, range_msg(v, allowed)));
        }
    }
    if g.relax_calm == 0 {
        return Err(cx.at(span, "relax_calm", range_msg(0, ">= 1")));
    }
    Ok(BrickParams {
        resolution: g.resolution,
        d_avg: g.d_avg,
        size_ratio: g.ratio,
        porosity: g.porosity,
        density: g.density,
        damping: g.damping,
        emod,
        kratio,
        fric,
        seed: g.seed,
        relax_cycles: g.relax_cycles,
        relax_calm: g.relax_calm,
        relax_ratio: g.relax_ratio,
        iso_stress: g.iso_stress,
        servo_gain: g.servo_gain,
        servo_tolerance: g.servo_tolerance,
        iso_ratio: g.iso_ratio,
        safety: g.safety,
        max_cycles: g.max_cycles,
    })
}

fn check_step(cx: &Ctx, s: RawStep, span: Range<usize>) -> Result<Step, SceneError> {
    let sp = Some(span.clone());
    let kind = match s.kind {
        Kind::SafetySweep => "safety_sweep".to_string(),
        k => format!("{k:?}").to_lowercase(),
    };
    // Keys a kind does not use are errors (a typo'd kind would otherwise be silently odd).
    let given = [
        ("state", s.state.is_some()),
        ("from", s.from.is_some()),
        ("file", s.file.is_some()),
        ("name", s.name.is_some()),
        ("cycles", s.cycles.is_some()),
        ("ratio", s.ratio.is_some()),
        ("max_cycles", s.max_cycles.is_some()),
        ("variants", s.variants.is_some()),
        ("test", s.test.is_some()),
        ("rate", s.rate.is_some()),
        ("confinement", s.confinement.is_some()),
        ("servo_tolerance", s.servo_tolerance.is_some()),
        ("servo_ratio", s.servo_ratio.is_some()),
        ("resolutions", s.resolutions.is_some()),
        ("seeds", s.seeds.is_some()),
        ("tests", s.tests.is_some()),
        ("seating", s.seating.is_some()),
        ("platen_friction", s.platen_friction.is_some()),
        ("platen_bmul", s.platen_bmul.is_some()),
        ("platen_tmul", s.platen_tmul.is_some()),
        ("timestep_safety", s.timestep_safety.is_some()),
        ("safeties", s.safeties.is_some()),
        ("timestep_interval", s.timestep_interval.is_some()),
        ("intervals", s.intervals.is_some()),
    ];
    let allowed: &[&str] = match s.kind {
        Kind::Genesis => &["state"],
        Kind::Bond => &["from", "variants"],
        Kind::Save => &["state"],
        Kind::Restore => &["state", "file"],
        Kind::Cycle => &["cycles"],
        Kind::Solve => &["ratio", "max_cycles"],
        Kind::Vtk => &["name"],
        Kind::Lab => &[
            "test",
            "from",
            "rate",
            "confinement",
            "name",
            "max_cycles",
            "servo_tolerance",
            "servo_ratio",
            "seating",
            "platen_friction",
            "platen_bmul",
            "platen_tmul",
            "timestep_safety",
            "timestep_interval",
        ],
        Kind::Sweep => &["name", "resolutions", "seeds", "variants", "tests", "rate"],
        Kind::SafetySweep => &["from", "name", "safeties", "intervals", "tests", "rate"],
    };
    for (key, set) in given {
        if set && !allowed.contains(&key) {
            return Err(cx.at(
                sp.clone(),
                key,
                format!(
                    "not a key of a `{kind}` step (its keys: {})",
                    allowed.join(", ")
                ),
            ));
        }
    }
    let name_ok = |key: &str, v: &str| {
        if valid_name(v) {
            Ok(v.to_string())
        } else {
            Err(name_error(cx, sp.clone(), key, v))
        }
    };
    let required = |key: &str| cx.at(sp.clone(), "kind", format!("a `{kind}` step needs `{key}`"));
    Ok(match s.kind {
        Kind::Genesis => Step::Genesis {
            state: name_ok("state", s.state.as_deref().unwrap_or("iso"))?,
        },
        Kind::Save => Step::Save {
            state: name_ok(
                "state",
                s.state.as_deref().ok_or_else(|| required("state"))?,
            )?,
        },
        Kind::Vtk => Step::Vtk {
            name: name_ok("name", s.name.as_deref().ok_or_else(|| required("name"))?)?,
        },
        Kind::Restore => {
            if s.state.is_some() == s.file.is_some() {
                return Err(cx.at(
                    sp,
                    "kind",
                    "a `restore` step needs exactly one of `state`, `file`",
                ));
            }
            Step::Restore {
                state: s
                    .state
                    .as_deref()
                    .map(|v| name_ok("state", v))
                    .transpose()?,
                file: s.file,
            }
        }
        Kind::Cycle => {
            let n = s.cycles.ok_or_else(|| required("cycles"))?;
            if n == 0 {
                return Err(cx.at(sp, "cycles", range_msg(0, ">= 1")));
            }
            Step::Cycle { cycles: n }
        }
        Kind::Solve => {
            let r = s.ratio.ok_or_else(|| required("ratio"))?;
            if !(r.is_finite() && r > 0.0) {
                return Err(cx.at(sp, "ratio", range_msg(r, "(0, inf)")));
            }
            let m = s.max_cycles.unwrap_or(1_000_000);
            if m == 0 {
                return Err(cx.at(sp, "max_cycles", range_msg(0, ">= 1")));
            }
            Step::Solve {
                ratio: r,
                max_cycles: m,
            }
        }
        Kind::Lab => check_lab(cx, &s, sp.clone())?,
        Kind::Sweep => check_sweep(cx, s, sp.clone())?,
        Kind::SafetySweep => check_safety_sweep(cx, s, sp.clone())?,
        Kind::Bond => {
            let from = s.from.as_deref().map(|v| name_ok("from", v)).transpose()?;
            let raw = s.variants.ok_or_else(|| required("variants"))?;
            if raw.is_empty() {
                return Err(cx.at(sp, "variants", "at least one variant is needed"));
            }
            let mut variants: Vec<BondVariant> = Vec::new();
            for v in raw {
                let vspan = Some(v.span());
                let v = v.into_inner();
                if let Err(e) = v.validate() {
                    let (key, msg) = match e {
                        crate::SpecimenError::InvalidInput {
                            what,
                            value,
                            allowed,
                        } => (what, range_msg(value, &allowed)),
                        other => ("tag".to_string(), other.to_string()),
                    };
                    return Err(cx.at(vspan, &key, msg));
                }
                if variants.iter().any(|w| w.tag == v.tag) {
                    return Err(cx.at(vspan, "tag", format!("duplicate variant tag {:?}", v.tag)));
                }
                variants.push(v);
            }
            Step::Bond { from, variants }
        }
    })
}

fn check_sweep(cx: &Ctx, s: RawStep, sp: Option<Range<usize>>) -> Result<Step, SceneError> {
    let required = |key: &str| cx.at(sp.clone(), "kind", format!("a `sweep` step needs `{key}`"));
    let name = s.name.unwrap_or_else(|| "resolution".to_string());
    if !valid_name(&name) {
        return Err(cx.at(sp, "name", format!("{name:?} is not a valid name")));
    }
    let variant = match s.variants {
        Some(v) if v.len() == 1 => {
            let vspan = Some(v[0].span());
            let v = v.into_iter().next().expect("one").into_inner();
            if let Err(e) = v.validate() {
                return Err(cx.at(vspan, "variants", e.to_string()));
            }
            v
        }
        Some(v) => {
            return Err(cx.at(
                sp,
                "variants",
                format!("{} variants: a sweep bonds with exactly one", v.len()),
            ));
        }
        None => BondVariant {
            tag: "S0".to_string(),
            ..BondVariant::default()
        },
    };
    let tests = match &s.tests {
        None => [LabTest::Tt2, LabTest::Ucs2],
        Some(t) if t.len() == 2 => {
            let parse = |x: &str| {
                LabTest::parse(x)
                    .map_err(|_| cx.at(sp.clone(), "tests", format!("{x:?} is not a lab test")))
            };
            [parse(&t[0])?, parse(&t[1])?]
        }
        Some(t) => {
            return Err(cx.at(
                sp,
                "tests",
                format!("{} tests: give a tension and a compression test", t.len()),
            ));
        }
    };
    let spec = sweep::SweepSpec {
        name,
        resolutions: s.resolutions.ok_or_else(|| required("resolutions"))?,
        seeds: s.seeds.unwrap_or_else(|| vec![10001]),
        variant,
        tests,
        rate: s.rate.unwrap_or(1.0),
        jobs: 0,
    };
    spec.validate()
        .map_err(|e| spec_error(cx, sp.clone(), e, "sweep `"))?;
    Ok(Step::Sweep { spec })
}

/// A sweep spec's validation error as a scene error on its key: `what` is
/// "<prefix><key>`" for a bad value; anything else is put on `kind`.
fn spec_error(
    cx: &Ctx,
    sp: Option<Range<usize>>,
    e: crate::SpecimenError,
    prefix: &str,
) -> SceneError {
    let (key, msg) = match e {
        crate::SpecimenError::InvalidInput {
            what,
            value,
            allowed,
        } => (
            what.trim_start_matches(prefix)
                .trim_end_matches('`')
                .to_string(),
            range_msg(value, &allowed),
        ),
        other => ("kind".to_string(), other.to_string()),
    };
    cx.at(sp, &key, msg)
}

/// A timestep recompute interval (cycles) written as `key`: a TOML integer from 1 to
/// `u32::MAX`; 0, a negative, a larger one, a float (even `10.0`) or another type is an error
/// naming the key and the allowed range.
fn interval_value(
    cx: &Ctx,
    sp: Option<Range<usize>>,
    key: &str,
    v: &toml::Value,
) -> Result<u32, SceneError> {
    let allowed = crate::solver::TIMESTEP_INTERVAL_ALLOWED;
    match v {
        toml::Value::Integer(n) => u32::try_from(*n)
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| cx.at(sp, key, range_msg(n, allowed))),
        toml::Value::Float(f) => Err(cx.at(
            sp,
            key,
            format!("{f:?} is not an integer (allowed: {allowed})"),
        )),
        other => Err(cx.at(
            sp,
            key,
            format!(
                "{} {other} is not an integer (allowed: {allowed})",
                other.type_str()
            ),
        )),
    }
}

/// The error for a state or step name `v` of `key` that [`valid_name`] refuses.
fn name_error(cx: &Ctx, sp: Option<Range<usize>>, key: &str, v: &str) -> SceneError {
    cx.at(
        sp,
        key,
        format!("{v:?} is not a valid name (letters, digits, `-`, `_`, `.`)"),
    )
}

/// An optional name key (e.g. `from`), checked by [`valid_name`].
fn optional_name(
    cx: &Ctx,
    sp: Option<Range<usize>>,
    key: &str,
    v: Option<&str>,
) -> Result<Option<String>, SceneError> {
    match v {
        Some(v) if !valid_name(v) => Err(name_error(cx, sp, key, v)),
        other => Ok(other.map(str::to_string)),
    }
}

fn check_safety_sweep(cx: &Ctx, s: RawStep, sp: Option<Range<usize>>) -> Result<Step, SceneError> {
    let from = optional_name(cx, sp.clone(), "from", s.from.as_deref())?;
    let variant = from
        .as_deref()
        .map(|f| f.strip_prefix("bonded-").unwrap_or(f).to_string())
        .unwrap_or_else(|| "current".to_string());
    let mut spec = safety::SafetySpec::new(&variant);
    if let Some(n) = s.name {
        spec.name = n;
    }
    if let Some(v) = s.safeties {
        spec.safeties = v;
    }
    if let Some(v) = &s.intervals {
        spec.intervals = v
            .iter()
            .map(|x| interval_value(cx, sp.clone(), "intervals", x))
            .collect::<Result<_, _>>()?;
    }
    if let Some(r) = s.rate {
        spec.rate = r;
    }
    match &s.tests {
        None => {}
        Some(t) if t.len() == 2 => {
            let parse = |x: &str| {
                LabTest::parse(x)
                    .map_err(|_| cx.at(sp.clone(), "tests", format!("{x:?} is not a lab test")))
            };
            spec.tests = [parse(&t[0])?, parse(&t[1])?];
        }
        Some(t) => {
            return Err(cx.at(
                sp,
                "tests",
                format!("{} tests: give a tension and a compression test", t.len()),
            ));
        }
    }
    spec.validate()
        .map_err(|e| spec_error(cx, sp.clone(), e, "safety sweep `"))?;
    Ok(Step::SafetySweep { from, spec })
}

fn check_lab(cx: &Ctx, s: &RawStep, sp: Option<Range<usize>>) -> Result<Step, SceneError> {
    let test_name = s
        .test
        .as_deref()
        .ok_or_else(|| cx.at(sp.clone(), "kind", "a `lab` step needs `test`"))?;
    let test = LabTest::parse(test_name).map_err(|_| {
        cx.at(
            sp.clone(),
            "test",
            format!("{test_name:?} is not a lab test (allowed: tt, tt2, ucs, ucs2, triax)"),
        )
    })?;
    let from = optional_name(cx, sp.clone(), "from", s.from.as_deref())?;
    let rate = s.rate.unwrap_or(1.0);
    if !(rate.is_finite() && (1e-9..=1e3).contains(&rate)) {
        return Err(cx.at(sp, "rate", range_msg(rate, "[1e-9, 1e3] 1/s")));
    }
    match (test, s.confinement) {
        (LabTest::Triax, None) => {
            return Err(cx.at(
                sp,
                "kind",
                "a `triax` lab step needs `confinement` (Pa, < 0)",
            ));
        }
        (LabTest::Triax, Some(p)) if !(p.is_finite() && p < 0.0) => {
            return Err(cx.at(sp, "confinement", range_msg(p, "< 0 Pa (compression)")));
        }
        (LabTest::Triax, Some(_)) => {}
        (t, Some(_)) => {
            return Err(cx.at(
                sp,
                "confinement",
                format!("only `triax` takes a confinement, not `{}`", t.name()),
            ));
        }
        (_, None) => {}
    }
    if test != LabTest::Triax {
        for (key, set) in [
            ("servo_tolerance", s.servo_tolerance.is_some()),
            ("servo_ratio", s.servo_ratio.is_some()),
        ] {
            if set {
                return Err(cx.at(
                    sp,
                    key,
                    format!("only `triax` has a servo, not `{}`", test.name()),
                ));
            }
        }
    }
    let mut params = LabParams::default();
    if let Some(v) = s.seating.as_deref() {
        params.seating = match (test, v) {
            (LabTest::Ucs, "ground-flat") => Seating::GroundFlat,
            (LabTest::Ucs, "touching") => Seating::Touching,
            (LabTest::Ucs, _) => {
                return Err(cx.at(
                    sp,
                    "seating",
                    format!("{v:?} is not a seating (allowed: ground-flat, touching)"),
                ));
            }
            (t, _) => {
                return Err(cx.at(
                    sp,
                    "seating",
                    format!("only `ucs` has platens, not `{}`", t.name()),
                ));
            }
        };
    }
    if let Some(mu) = s.platen_friction {
        if test != LabTest::Ucs {
            return Err(cx.at(
                sp,
                "platen_friction",
                format!("only `ucs` has platens, not `{}`", test.name()),
            ));
        }
        if !(mu.is_finite() && mu >= 0.0) {
            return Err(cx.at(sp, "platen_friction", range_msg(mu, "finite, >= 0")));
        }
        params.platen_friction = Some(mu);
    }
    for (key, v, slot) in [
        ("platen_bmul", s.platen_bmul, &mut params.platen_bmul),
        ("platen_tmul", s.platen_tmul, &mut params.platen_tmul),
    ] {
        if let Some(m) = v {
            if test != LabTest::Ucs {
                return Err(cx.at(
                    sp,
                    key,
                    format!("only `ucs` has platens, not `{}`", test.name()),
                ));
            }
            if !(m.is_finite() && m >= 0.0) {
                return Err(cx.at(sp, key, range_msg(m, "finite, >= 0")));
            }
            *slot = Some(m);
        }
    }
    if let Some(f) = s.timestep_safety {
        // The solver's own range for an automatic timestep's safety factor.
        if !(f.is_finite() && (1e-6..=1.0).contains(&f)) {
            return Err(cx.at(sp, "timestep_safety", range_msg(f, "(0, 1]")));
        }
        params.timestep_safety = Some(f);
    }
    let interval = s
        .timestep_interval
        .as_ref()
        .map(|v| interval_value(cx, sp.clone(), "timestep_interval", v))
        .transpose()?;
    params.timestep_interval = interval;
    if let Some(m) = s.max_cycles {
        if m == 0 {
            return Err(cx.at(sp, "max_cycles", range_msg(0, ">= 1")));
        }
        params.max_cycles = m;
    }
    for (key, v, slot) in [
        (
            "servo_tolerance",
            s.servo_tolerance,
            &mut params.servo_tolerance,
        ),
        ("servo_ratio", s.servo_ratio, &mut params.servo_ratio),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && (1e-12..=1.0).contains(&v)) {
                return Err(cx.at(sp, key, range_msg(v, "[1e-12, 1]")));
            }
            *slot = v;
        }
    }
    let variant = from
        .as_deref()
        .map(|f| f.strip_prefix("bonded-").unwrap_or(f).to_string())
        .unwrap_or_else(|| "current".to_string());
    let name = match s.name.as_deref() {
        Some(n) if !valid_name(n) => return Err(name_error(cx, sp, "name", n)),
        Some(n) => n.to_string(),
        None => {
            let mut n = LabSpec::default_name(test, rate, s.confinement, &variant);
            if let Some(mu) = s.platen_friction {
                n.push_str(&format!("-mu{mu}"));
            }
            if let Some(m) = s.platen_bmul {
                n.push_str(&format!("-bmul{m}"));
            }
            if let Some(m) = s.platen_tmul {
                n.push_str(&format!("-tmul{m}"));
            }
            if let Some(f) = s.timestep_safety {
                n.push_str(&format!("-safety{f}"));
            }
            if let Some(k) = interval {
                n.push_str(&format!("-interval{k}"));
            }
            n
        }
    };
    Ok(Step::Lab {
        from,
        spec: LabSpec {
            test,
            rate,
            confinement: s.confinement,
            name,
            variant,
        },
        params,
    })
}
