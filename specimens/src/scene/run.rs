//! Running a [`Scene`]: steps in order, checkpoints, history, VTK snapshots, per-state reports.
//!
//! Outputs in the output folder: `<state>.ckpt` for every saved state (atomic writes),
//! `history.csv` ([`crate::history`]), `vtk/NNNN-<label>-{balls,contacts}.vtu` and the
//! ParaView collection `scene.pvd` (balls are part 0, contacts part 1); for `lab` steps
//! `<run name>/` ([`crate::lab::output`]), `lab-report.md` and the group figures, which cover
//! every lab run in the output folder, earlier scenes' included
//! ([`crate::lab::report::write_combined_report`]).
//!
//! Every saved state carries the rows `history.csv` holds when it is saved (its own
//! included: a bonded state's row is written before the state). With
//! [`RunOptions::resume`], a genesis or bond step whose `<state>.ckpt` exists is not run
//! again: the state is loaded and `history.csv` is rewritten (atomically) from the rows it
//! carries, then later steps append to it. So the rows that win are those present when the
//! latest reused state (in scene order) was saved: rows of a step a crash interrupted, or of
//! steps after that state that run again (`cycle`, `solve`, `save` always do), are dropped,
//! never duplicated, and a lost `history.csv` is rebuilt. A state loaded without being reused
//! (the `from` state of a `bond` step, a `restore` step, the start states of `lab` steps)
//! leaves the rows alone: `history.csv` is the log of the scene, not the ancestry of one
//! state. Before its first reused state a resumed scene starts from no rows, as a fresh run
//! does (it leaves the old file untouched until it writes a row); a version-2 checkpoint,
//! which carries no rows, keeps those of the old file instead ([`crate::history`]). Hence a
//! resumed run writes the same `history.csv` as an uninterrupted one whenever the states it
//! reuses were saved by the same scene.

use super::{GenesisModel, OutputSettings, Scene, Step};
use crate::bonding::{BondVariant, bond_variant};
use crate::checkpoint::read_header;
use crate::contact::ContactTemplate;
use crate::error::{Result, SpecimenError, invalid};
use crate::genesis::{
    BrickParams, GenesisPhase, GenesisReport, brick_genesis_until, genesis_template,
};
use crate::history::{History, HistoryRow, Sample};
use crate::lab::report::{Consistency, write_combined_report};
use crate::lab::{LabJob, LabOutcome, LabParams, LabSpec, LabSummary, LiveStatus, default_jobs};
use crate::solver::{self, Solver, StopReason};
use crate::vtk::{Pvd, write_balls_vtu, write_contacts_vtu};
use contact_api::{Access, ContactModel, Method, PropertyValue};
use models::registry::{Builtins, ModelSet, ModelVisitor};
use models::{Linear, SoftBond};
use std::any::Any;
use std::fmt;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a run tells its caller while it goes (progress bars, logs). Every method has an empty
/// default. Calls come from the thread running the solver; [`Observer::lab`] from the one
/// running the scene (the runs of a lab batch report back to it as they finish).
pub trait Observer: Send {
    /// A phase starts (`total`: its cycle count when known in advance).
    fn phase(&mut self, _label: &str, _total: Option<u64>) {}
    /// What the phase just begun stops on, for a solve without a cycle count (called right
    /// after [`Observer::phase`]; e.g. to estimate the time left from the trend).
    fn goal(&mut self, _goal: &Goal) {}
    /// Progress inside the phase: cycles done in it, average ratio, diagonal cell stress (Pa).
    fn progress(&mut self, _cycles: u64, _ratio: f64, _stress: [f64; 3]) {}
    /// The phase ended.
    fn phase_done(&mut self) {}
    /// A state was saved (or found, when resuming).
    fn state(&mut self, _report: &StateReport) {}
    /// A lab run finished.
    fn lab(&mut self, _summary: &LabSummary) {}
    /// The lab runs of a batch still going, every [`RunOptions::heartbeat`] while some are
    /// ([`crate::lab::run_list_watched`]; [`crate::lab::heartbeat_line`] words one).
    fn lab_running(&mut self, _running: &[(&LabJob, LiveStatus)]) {}
    /// A sample of a sweep step finished (in completion order).
    fn sweep_sample(&mut self, _sample: &super::sweep::SweepSample) {}
    /// Whether the caller wants the run to stop (e.g. on Ctrl-C from the Python package).
    /// Asked before every step and bond variant, at every progress interval
    /// ([`RunOptions::progress_every`] cycles) of a genesis, `cycle` or `solve` step, and
    /// every [`crate::lab::STOP_POLL`] while a batch of lab runs goes (each run then stops
    /// at its next history sample and writes nothing; finished runs stay). The run ends
    /// after the last checkpoint it wrote ([`SceneRun::stopped`]); the step cut short saved
    /// nothing, and a rerun with `resume` runs it again from its start.
    fn stop_requested(&mut self) -> bool {
        false
    }
}

/// The stop condition of a solve, as [`Observer::goal`] reports it: every given criterion
/// must hold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Goal {
    /// Average mechanical ratio at or below this (–).
    pub ratio: Option<f64>,
    /// Diagonal cell stress `[σxx, σyy, σzz]` (Pa, compression negative) within a relative
    /// tolerance of this target: `(target, tolerance)`, `|σi − ti| ≤ tolerance·|ti|`.
    pub stress: Option<([f64; 3], f64)>,
}

/// An observer that says nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Quiet;
impl Observer for Quiet {}

/// How to run a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Output folder (created).
    pub out: PathBuf,
    /// Reuse checkpoints already in `out` for genesis and bond steps instead of recomputing
    /// them; `history.csv` is rebuilt from the rows the reused states carry (module docs).
    pub resume: bool,
    /// Cycles between [`Observer::progress`] calls, ≥ 1.
    pub progress_every: u64,
    /// Wall time between [`Observer::lab_running`] calls while lab runs are going (> 0).
    pub heartbeat: std::time::Duration,
}

impl RunOptions {
    /// Defaults for folder `out`: no resume, progress every 50 cycles, a lab heartbeat every
    /// 30 s.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        RunOptions {
            out: out.into(),
            resume: false,
            progress_every: 50,
            heartbeat: std::time::Duration::from_secs(30),
        }
    }
}

/// What a saved state looks like.
#[derive(Debug, Clone, PartialEq)]
pub struct StateReport {
    /// State name.
    pub name: String,
    /// Checkpoint written.
    pub path: PathBuf,
    /// Contact model name.
    pub model: &'static str,
    /// Number of balls.
    pub balls: usize,
    /// Porosity.
    pub porosity: f64,
    /// Coordination number.
    pub coordination: f64,
    /// Diagonal cell stress (Pa, tension positive).
    pub stress: [f64; 3],
    /// Average ratio.
    pub ratio: f64,
    /// Intact bonds (soft-bond states), and how many the bonding step made.
    pub bonds: Option<usize>,
    /// Cycles of the step that made the state (0 for bonding, restored, resumed).
    pub cycles: u64,
    /// Solver cycle count at the state.
    pub total_cycles: u64,
    /// Wall time of the step (s).
    pub wall: f64,
    /// Reused from an earlier run (`resume`).
    pub resumed: bool,
    /// Reused from a version-2 checkpoint, which carries no history: `history.csv` was kept
    /// as the earlier run left it (rows of an interrupted step may repeat), not rebuilt.
    pub no_history: bool,
    /// For genesis states: whether every stress component is within the servo tolerance of
    /// the target.
    pub stress_ok: Option<bool>,
}

/// The result of [`run_scene`].
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRun {
    /// Every saved state, in order.
    pub states: Vec<StateReport>,
    /// Rows in `history.csv` at the end: carried by reused states (or kept from the old
    /// file) and written by this run. 0 when a resumed run reused no state and wrote no row
    /// (the file is left as it was then).
    pub history_rows: u64,
    /// VTK files written.
    pub vtk_files: usize,
    /// Wall time (s).
    pub wall: f64,
    /// Every lab run of this scene, in order.
    pub lab: Vec<LabSummary>,
    /// Every lab run `lab-report.md` covers: the runs earlier scenes left in the output
    /// folder (not rerun by this one), then [`SceneRun::lab`]; empty when this scene ran no
    /// lab step (no report is written then).
    pub lab_report: Vec<LabSummary>,
    /// The consistency checks between the runs of [`SceneRun::lab_report`]
    /// ([`crate::lab::report::consistency`]), as in `lab-report.md`.
    pub lab_checks: Vec<Consistency>,
    /// Every sweep step's table ([`super::sweep`]), in order.
    pub sweeps: Vec<(super::sweep::SweepSpec, Vec<super::sweep::SweepRow>)>,
    /// Every safety sweep step's table ([`super::safety`]), in order (its runs are not in
    /// [`SceneRun::lab`] nor in `lab-report.md`: they differ only in the timestep, and the
    /// sweep's own table compares them).
    pub safety_sweeps: Vec<(super::safety::SafetySpec, Vec<super::safety::SafetyRow>)>,
    /// True when [`Observer::stop_requested`] ended the run before its last step: the steps
    /// not run are missing from the fields above, the checkpoints written stay, `history.csv`
    /// is flushed, and a `cycle` or `solve` step cut short saved nothing.
    pub stopped: bool,
}

/// A saved state of any model a scene uses.
#[derive(Debug, Clone)]
pub enum AnyState {
    /// Linear contacts (the built-in genesis states).
    Linear(Box<Solver<Linear>>),
    /// Soft-bond contacts (the bonded states).
    SoftBond(Box<Solver<SoftBond>>),
    /// Contacts of another registered model (a genesis with `[genesis] model`, e.g. Hertz).
    Other(OtherState),
}

/// A solver of a model other than linear and soft-bond, behind one virtual call per scene
/// operation (a whole cycle run, a save, a bonding): inside each the solver runs
/// monomorphised, as it does for the built-in models.
pub struct OtherState(Box<dyn SceneSolver>);

impl OtherState {
    /// The model name (`ContactModel::NAME`).
    pub fn model(&self) -> &'static str {
        self.0.model()
    }

    /// The solver, when its model is `M`.
    pub fn get<M: ContactModel>(&self) -> Option<&Solver<M>> {
        self.0.as_any().downcast_ref()
    }

    /// The solver, when its model is `M`.
    pub fn get_mut<M: ContactModel>(&mut self) -> Option<&mut Solver<M>> {
        self.0.as_any_mut().downcast_mut()
    }
}

impl Clone for OtherState {
    fn clone(&self) -> Self {
        OtherState(self.0.clone_box())
    }
}

impl fmt::Debug for OtherState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OtherState")
            .field("model", &self.model())
            .field("balls", &self.0.balls())
            .finish_non_exhaustive()
    }
}

impl AnyState {
    /// Wraps a solver of any model: [`AnyState::Linear`] and [`AnyState::SoftBond`] for the
    /// built-in ones, [`AnyState::Other`] otherwise.
    pub fn from_solver<M: ContactModel>(s: Solver<M>) -> AnyState {
        let b: Box<dyn Any> = Box::new(s);
        let b = match b.downcast::<Solver<Linear>>() {
            Ok(l) => return AnyState::Linear(l),
            Err(b) => b,
        };
        let b = match b.downcast::<Solver<SoftBond>>() {
            Ok(sb) => return AnyState::SoftBond(sb),
            Err(b) => b,
        };
        match b.downcast::<Solver<M>>() {
            Ok(s) => AnyState::Other(OtherState(s)),
            Err(_) => unreachable!("the box holds a Solver<M>"),
        }
    }

    /// The contact model name of the state.
    pub fn model(&self) -> &'static str {
        self.ops().model()
    }

    /// The state as a checkpoint (no history rows).
    pub fn to_checkpoint_bytes(&self) -> Result<Vec<u8>> {
        self.ops().checkpoint_bytes()
    }

    /// Times the state as [`crate::bench::bench_solver`] does, the automatic timestep
    /// recomputed every `timestep_interval` cycles when given.
    pub fn bench(
        &mut self,
        threads: &[usize],
        timing: crate::bench::Timing,
        timestep_interval: Option<u32>,
    ) -> Result<Vec<crate::bench::BenchResult>> {
        self.ops_mut().bench(threads, timing, timestep_interval)
    }

    fn ops(&self) -> &dyn SceneSolver {
        match self {
            AnyState::Linear(s) => s.as_ref(),
            AnyState::SoftBond(s) => s.as_ref(),
            AnyState::Other(o) => o.0.as_ref(),
        }
    }

    fn ops_mut(&mut self) -> &mut dyn SceneSolver {
        match self {
            AnyState::Linear(s) => s.as_mut(),
            AnyState::SoftBond(s) => s.as_mut(),
            AnyState::Other(o) => o.0.as_mut(),
        }
    }
}

/// What a scene does with a state of any model, each entry one whole monomorphised
/// operation.
trait SceneSolver: Send + Sync + 'static {
    fn clone_box(&self) -> Box<dyn SceneSolver>;
    fn model(&self) -> &'static str;
    fn balls(&self) -> usize;
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
    fn report(&self, name: &str, path: PathBuf, cycles: u64, wall: f64) -> StateReport;
    fn save(&self, path: &Path, rows: &[HistoryRow]) -> Result<()>;
    fn checkpoint_bytes(&self) -> Result<Vec<u8>>;
    fn snapshot(&self, io: &mut Io, label: &str) -> Result<()>;
    fn drive(
        &mut self,
        io: &mut Io,
        label: &str,
        opts: solver::RunOptions,
    ) -> Result<solver::RunReport>;
    fn bond(&self, v: &BondVariant) -> Result<(Solver<SoftBond>, usize)>;
    fn bench(
        &mut self,
        threads: &[usize],
        timing: crate::bench::Timing,
        timestep_interval: Option<u32>,
    ) -> Result<Vec<crate::bench::BenchResult>>;
}

impl<M: ContactModel> SceneSolver for Solver<M> {
    fn clone_box(&self) -> Box<dyn SceneSolver> {
        Box::new(self.clone())
    }
    fn model(&self) -> &'static str {
        M::NAME
    }
    fn balls(&self) -> usize {
        Solver::balls(self).len()
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
    fn report(&self, name: &str, path: PathBuf, cycles: u64, wall: f64) -> StateReport {
        report(self, name, path, cycles, wall)
    }
    fn save(&self, path: &Path, rows: &[HistoryRow]) -> Result<()> {
        self.save_with_history(path, rows)
    }
    fn checkpoint_bytes(&self) -> Result<Vec<u8>> {
        self.to_checkpoint_bytes()
    }
    fn snapshot(&self, io: &mut Io, label: &str) -> Result<()> {
        io.snapshot(self, label)
    }
    fn drive(
        &mut self,
        io: &mut Io,
        label: &str,
        opts: solver::RunOptions,
    ) -> Result<solver::RunReport> {
        drive(self, io, label, opts)
    }
    fn bond(&self, v: &BondVariant) -> Result<(Solver<SoftBond>, usize)> {
        bond_variant(self.clone(), v)
    }
    fn bench(
        &mut self,
        threads: &[usize],
        timing: crate::bench::Timing,
        timestep_interval: Option<u32>,
    ) -> Result<Vec<crate::bench::BenchResult>> {
        if let Some(n) = timestep_interval {
            self.set_timestep_interval(n)?;
        }
        crate::bench::bench_solver(self, threads, timing)
    }
}

type Current = Option<AnyState>;

/// What a step needs of the state it starts from, as far as the scene text tells.
#[derive(Debug, Clone, PartialEq)]
enum Made {
    /// Bonded by a `bond` step: soft-bond contacts.
    Bonded,
    /// Made by the genesis: contacts of the genesis model.
    Genesis,
    /// Read from a file or carried through a save of a state of unknown kind.
    Unknown,
}

/// Checks the whole scene before any work starts: every `from` and `restore` names a state
/// an earlier step saves (or one already in the output folder `out`, from an earlier run),
/// a `restore` file exists, every step that works on the current state has one, and every
/// `lab` and `safety_sweep` step starts from a bonded state where the scene says what the
/// state is. Without this, a bad name in step 2 is found only after step 1's genesis has run.
pub fn check_steps(scene: &Scene, out: &Path) -> Result<()> {
    let base = scene.path.parent().unwrap_or(Path::new("."));
    let genesis_made = if scene.genesis_model.name == SoftBond::NAME {
        Made::Unknown
    } else {
        Made::Genesis
    };
    let mut saved: Vec<(String, Made)> = Vec::new();
    let mut cur: Option<Made> = None;
    let here = |i: usize, step: &Step, key: &str| {
        format!(
            "{}: step {} ({}) `{key}`",
            scene.path.display(),
            i + 1,
            step.kind()
        )
    };
    let names = |saved: &[(String, Made)]| -> String {
        if saved.is_empty() {
            "none yet".into()
        } else {
            saved
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    // The kind of state `name`, or an error when neither the scene nor the folder has it.
    let find = |saved: &[(String, Made)], i: usize, step: &Step, key: &str, name: &str| {
        if let Some((_, m)) = saved.iter().rev().find(|(n, _)| n == name) {
            return Ok(m.clone());
        }
        let file = out.join(format!("{name}.ckpt"));
        if file.is_file() {
            return Ok(Made::Unknown);
        }
        Err(invalid(
            &here(i, step, key),
            name,
            &format!(
                "a state saved by an earlier step (so far: {}) or a file {} from an earlier run",
                names(saved),
                file.display()
            ),
        ))
    };
    let need_current = |cur: &Option<Made>, i: usize, step: &Step| {
        cur.clone().ok_or_else(|| {
            invalid(
                &here(i, step, "kind"),
                "no current state",
                "a genesis, bond or restore step before it (or a `from`)",
            )
        })
    };
    let bonded = |m: &Made, i: usize, step: &Step, key: &str| {
        if *m == Made::Genesis {
            return Err(invalid(
                &here(i, step, key),
                format!(
                    "a state of the genesis model `{}`",
                    scene.genesis_model.name
                ),
                "a bonded (softbond) state, saved by a bond step",
            ));
        }
        Ok(())
    };
    for (i, step) in scene.steps.iter().enumerate() {
        match step {
            Step::Genesis { state } => {
                saved.push((state.clone(), genesis_made.clone()));
                cur = Some(genesis_made.clone());
            }
            Step::Bond { from, variants } => {
                match from {
                    Some(n) => {
                        find(&saved, i, step, "from", n)?;
                    }
                    None => {
                        need_current(&cur, i, step)?;
                    }
                }
                for v in variants {
                    saved.push((v.state_name(), Made::Bonded));
                }
                cur = Some(Made::Bonded);
            }
            Step::Save { state } => {
                let m = need_current(&cur, i, step)?;
                saved.push((state.clone(), m));
            }
            Step::Restore { state, file } => {
                cur = Some(match (state, file) {
                    (Some(n), _) => find(&saved, i, step, "state", n)?,
                    (None, Some(f)) => {
                        let p = base.join(f);
                        if !p.is_file() {
                            return Err(invalid(
                                &here(i, step, "file"),
                                p.display(),
                                "an existing checkpoint file (relative to the scene file)",
                            ));
                        }
                        Made::Unknown
                    }
                    (None, None) => Made::Unknown,
                });
            }
            Step::Cycle { .. } | Step::Solve { .. } | Step::Vtk { .. } => {
                need_current(&cur, i, step)?;
            }
            Step::Lab { from, .. } | Step::SafetySweep { from, .. } => {
                let m = match from {
                    Some(n) => find(&saved, i, step, "from", n)?,
                    None => need_current(&cur, i, step)?,
                };
                bonded(&m, i, step, if from.is_some() { "from" } else { "kind" })?;
            }
            Step::Sweep { .. } => {}
        }
    }
    Ok(())
}

/// Creates the output folder `out` and checks that a file can be written in it, before any
/// work starts (rather than after a genesis, at its first checkpoint).
pub(crate) fn check_writable(out: &Path) -> Result<()> {
    let refuse = |e: std::io::Error| {
        invalid(
            "output folder",
            format!("{} ({e})", out.display()),
            "a folder this program can create and write files in",
        )
    };
    std::fs::create_dir_all(out).map_err(refuse)?;
    let probe = out.join(format!(".bondlab-write-check-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(refuse)?;
    std::fs::remove_file(&probe).map_err(refuse)
}

/// Loads a checkpoint of a built-in model (its header says which).
pub fn load_state(path: &Path) -> Result<AnyState> {
    Ok(load_state_with_history(path)?.0)
}

/// Loads a checkpoint of any model of `models` (its header says which).
pub fn load_state_in(path: &Path, models: &impl ModelSet) -> Result<AnyState> {
    Ok(load_state_with_history_in(path, models)?.0)
}

/// Loads a checkpoint of a built-in model and the history rows it carries (`None` for a
/// version-2 file, [`crate::checkpoint`]).
pub fn load_state_with_history(path: &Path) -> Result<(AnyState, Option<Vec<HistoryRow>>)> {
    load_state_with_history_in(path, &Builtins::default())
}

/// [`load_state_with_history`] for any model of `models`.
pub fn load_state_with_history_in(
    path: &Path,
    models: &impl ModelSet,
) -> Result<(AnyState, Option<Vec<HistoryRow>>)> {
    let bytes = std::fs::read(path).map_err(|e| SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let (h, _) = read_header(&bytes, path)?;
    Ok(if h.model == SoftBond::NAME {
        let (s, rows) = Solver::from_checkpoint_bytes_with_history(&bytes, path)?;
        (AnyState::SoftBond(Box::new(s)), rows)
    } else if h.model == Linear::NAME {
        let (s, rows) = Solver::from_checkpoint_bytes_with_history(&bytes, path)?;
        (AnyState::Linear(Box::new(s)), rows)
    } else {
        struct Load<'a>(&'a [u8], &'a Path);
        impl ModelVisitor for Load<'_> {
            type Output = Result<(AnyState, Option<Vec<HistoryRow>>)>;
            fn visit<M: ContactModel>(self) -> Self::Output {
                let (s, rows) = Solver::<M>::from_checkpoint_bytes_with_history(self.0, self.1)?;
                Ok((AnyState::from_solver(s), rows))
            }
        }
        models
            .visit(&h.model, Load(&bytes, path))
            .map_err(|e| SpecimenError::Checkpoint {
                path: path.display().to_string(),
                reason: format!("{e}; register the model with the program that reads it"),
            })??
    })
}

/// The genesis contact template of model `M` for `model` (see [`GenesisModel`]): `M`'s
/// defaults, `fric` from the genesis table when `M` has that property, then the scene's
/// properties, validated; the linear law also gets its deformability `(emod, kratio)`.
pub fn genesis_template_for<M: ContactModel>(
    p: &BrickParams,
    model: &GenesisModel,
) -> Result<ContactTemplate<M>> {
    let mut m = M::default();
    let has_fric = M::properties()
        .iter()
        .any(|s| s.name == "fric" && s.access == Access::ReadWrite);
    if has_fric {
        m.set_property("fric", &PropertyValue::Scalar(p.fric))?;
    } else if model.fric_given {
        return Err(invalid(
            &format!("[genesis] `fric` for model `{}`", M::NAME),
            p.fric,
            "a model with a `fric` property (this one has none; remove the key)",
        ));
    }
    for (k, ((name, value), at)) in model
        .properties
        .iter()
        .zip(&model.properties_at)
        .enumerate()
    {
        m.set_property(name, value).map_err(|e| {
            invalid(
                at,
                format!("{value} (property {} of [genesis.properties])", k + 1),
                &e.to_string(),
            )
        })?;
    }
    m.validate().map_err(|e| {
        invalid(
            &format!("[genesis.properties] of model `{}`", M::NAME),
            "the parameter set",
            &e.to_string(),
        )
    })?;
    let t = ContactTemplate::new(m);
    Ok(if M::NAME == Linear::NAME {
        t.with_method(Method::Deformability {
            emod: p.emod,
            kratio: p.kratio,
        })
    } else {
        t
    })
}

/// Checks the scene's genesis model against `models` before anything runs: the name is
/// registered, the properties are accepted, and no step needs the linear genesis law when
/// another one is named.
fn check_genesis_model(scene: &Scene, models: &impl ModelSet) -> Result<()> {
    let g = &scene.genesis_model;
    let uses_genesis = scene
        .steps
        .iter()
        .any(|s| matches!(s, Step::Genesis { .. }));
    if !g.is_default_linear()
        && let Some(i) = scene
            .steps
            .iter()
            .position(|s| matches!(s, Step::Sweep { .. }))
    {
        return Err(invalid(
            &format!("step {} (sweep) with {}", i + 1, g.name_at),
            &g.name,
            "the linear genesis law with no [genesis.properties] (sweeps run the built-in genesis)",
        ));
    }
    if !uses_genesis || g.is_default_linear() {
        return Ok(());
    }
    struct Check<'a>(&'a BrickParams, &'a GenesisModel);
    impl ModelVisitor for Check<'_> {
        type Output = Result<()>;
        fn visit<M: ContactModel>(self) -> Result<()> {
            genesis_template_for::<M>(self.0, self.1).map(|_| ())
        }
    }
    models
        .visit(&g.name, Check(&scene.genesis, g))
        .map_err(|e| invalid(&g.name_at, &e.name, &e.known))?
}

struct Io<'a> {
    out: PathBuf,
    settings: OutputSettings,
    history: History,
    obs: &'a mut dyn Observer,
    pvd: Pvd,
    vtk_files: usize,
    progress_every: u64,
    phase: String,
    phase_start: u64,
    err: Option<SpecimenError>,
    /// Set once the observer asked to stop.
    stop: bool,
}

impl Io<'_> {
    fn begin(&mut self, label: &str, total: Option<u64>, start: u64) {
        self.phase = label.to_string();
        self.phase_start = start;
        self.obs.phase(label, total);
    }

    fn end(&mut self) {
        self.obs.phase_done();
        if let Err(e) = self.history.flush() {
            self.err.get_or_insert(e);
        }
    }

    /// After every cycle: history, progress, interval snapshots.
    fn tick<M: ContactModel>(&mut self, s: &Solver<M>) {
        let c = s.cycle_count();
        if c.is_multiple_of(self.settings.history_every) {
            let sample = Sample::of(s);
            if let Err(e) = self.history.push(&sample, &self.phase) {
                self.err.get_or_insert(e);
            }
        }
        if c.is_multiple_of(self.progress_every) {
            let st = s.cell_stress();
            self.obs.progress(
                c - self.phase_start,
                s.average_ratio(),
                [st[(0, 0)], st[(1, 1)], st[(2, 2)]],
            );
            self.stop |= self.obs.stop_requested();
        }
        if self.settings.vtk
            && self.settings.vtk_every > 0
            && c.is_multiple_of(self.settings.vtk_every)
        {
            let label = format!("{}-c{c}", self.phase);
            if let Err(e) = self.snapshot(s, &label) {
                self.err.get_or_insert(e);
            }
        }
    }

    fn snapshot<M: ContactModel>(&mut self, s: &Solver<M>, label: &str) -> Result<()> {
        if !self.settings.vtk {
            return Ok(());
        }
        let dir = self.out.join("vtk");
        std::fs::create_dir_all(&dir).map_err(|e| SpecimenError::Io {
            path: dir.display().to_string(),
            source: e,
        })?;
        let k = self.vtk_files / 2;
        let label: String = label
            .chars()
            .map(|c| {
                if super::valid_name(&c.to_string()) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let balls = format!("vtk/{k:04}-{label}-balls.vtu");
        let contacts = format!("vtk/{k:04}-{label}-contacts.vtu");
        write_balls_vtu(s, &self.out.join(&balls))?;
        write_contacts_vtu(s, &self.out.join(&contacts))?;
        self.pvd.push(s.time(), &balls, 0);
        self.pvd.push(s.time(), &contacts, 1);
        self.vtk_files += 2;
        self.pvd.write(&self.out.join("scene.pvd"))
    }

    /// A reused state's rows become the history; without any (version 2), the old file's
    /// rows are kept. Returns whether the state had none.
    fn reuse(&mut self, rows: Option<Vec<HistoryRow>>) -> Result<bool> {
        match rows {
            Some(rows) => self.history.reset(rows).map(|()| false),
            None => self.history.adopt_file().map(|()| true),
        }
    }

    fn take_err(&mut self) -> Result<()> {
        match self.err.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

fn report<M: ContactModel>(
    s: &Solver<M>,
    name: &str,
    path: PathBuf,
    cycles: u64,
    wall: f64,
) -> StateReport {
    let sample = Sample::of(s);
    StateReport {
        name: name.to_string(),
        path,
        model: M::NAME,
        balls: s.balls().len(),
        porosity: sample.porosity,
        coordination: sample.coordination,
        stress: sample.stress,
        ratio: sample.ratio,
        bonds: (M::NAME == SoftBond::NAME).then_some(sample.bonds),
        cycles,
        total_cycles: s.cycle_count(),
        wall,
        resumed: false,
        no_history: false,
        stress_ok: None,
    }
}

fn drive<M: ContactModel>(
    s: &mut Solver<M>,
    io: &mut Io,
    label: &str,
    opts: solver::RunOptions,
) -> Result<solver::RunReport> {
    io.begin(
        label,
        opts.ratio_limit.is_none().then_some(opts.max_cycles),
        s.cycle_count(),
    );
    if let Some(r) = opts.ratio_limit {
        io.obs.goal(&Goal {
            ratio: Some(r),
            stress: None,
        });
    }
    let r = s.run(&opts, |s| {
        io.tick(s);
        if io.err.is_some() || io.stop {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    io.end();
    io.take_err()?;
    r
}

/// Runs every step of `scene` with the built-in models, writing into `opts.out`; see the
/// module docs.
pub fn run_scene(scene: &Scene, opts: &RunOptions, obs: &mut dyn Observer) -> Result<SceneRun> {
    run_scene_with(scene, opts, obs, &Builtins::default())
}

/// The genesis with the scene's observer hooks: one phase per genesis phase, history rows,
/// progress and the start snapshot, for any genesis law.
fn observed_genesis<M: ContactModel>(
    io: &mut Io,
    state: &str,
    p: &BrickParams,
    template: ContactTemplate<M>,
) -> Result<(Solver<M>, GenesisReport)> {
    let mut last: Option<GenesisPhase> = None;
    let mut started = false;
    let res = brick_genesis_until(p, template, |phase, s| {
        if !started {
            started = true;
            if let Err(e) = io.snapshot(s, &format!("{state}-start")) {
                io.err.get_or_insert(e);
            }
        }
        if last != Some(phase) {
            if last.is_some() {
                io.end();
            }
            last = Some(phase);
            let (label, total) = match phase {
                GenesisPhase::Relax => ("relax", Some(p.relax_cycles)),
                GenesisPhase::RelaxSolve => ("relax-solve", None),
                GenesisPhase::Servo => ("servo", None),
            };
            io.begin(label, total, s.cycle_count() - 1);
            match phase {
                GenesisPhase::Relax => {}
                GenesisPhase::RelaxSolve => io.obs.goal(&Goal {
                    ratio: Some(p.relax_ratio),
                    stress: None,
                }),
                GenesisPhase::Servo => io.obs.goal(&Goal {
                    ratio: Some(p.iso_ratio),
                    stress: Some(([p.iso_stress; 3], p.servo_tolerance)),
                }),
            }
        }
        io.tick(s);
        // `tick` asks the observer every `progress_every` cycles.
        if io.stop {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    if last.is_some() {
        io.end();
    }
    io.take_err()?;
    res
}

/// [`run_scene`] with the models of `models`: a `[genesis] model` or a checkpoint may name
/// any of them.
pub fn run_scene_with(
    scene: &Scene,
    opts: &RunOptions,
    obs: &mut dyn Observer,
    models: &impl ModelSet,
) -> Result<SceneRun> {
    run_scene_spread(scene, opts, obs, models, None)
}

/// [`run_scene_with`] on rank 0 of an ensemble: the independent work of `lab`, `sweep` and
/// `safety_sweep` steps is spread over the ranks of `link` ([`super::ensemble`]; the other
/// ranks run [`super::ensemble::serve`]), the files written are those of the run on one
/// process. `None` (or a link of one rank) runs everything here.
pub fn run_scene_spread(
    scene: &Scene,
    opts: &RunOptions,
    obs: &mut dyn Observer,
    models: &impl ModelSet,
    mut link: Option<&mut (dyn super::ensemble::Link + '_)>,
) -> Result<SceneRun> {
    let t0 = Instant::now();
    check_genesis_model(scene, models)?;
    if opts.progress_every == 0 {
        return Err(invalid("progress interval", 0, ">= 1"));
    }
    if opts.heartbeat.is_zero() {
        return Err(invalid("lab heartbeat interval", "0 s", "> 0 s"));
    }
    let heartbeat = opts.heartbeat;
    let out = opts.out.clone();
    check_steps(scene, &out)?;
    check_writable(&out)?;
    let hist_path = out.join("history.csv");
    let mut io = Io {
        out: out.clone(),
        settings: scene.output.clone(),
        history: if opts.resume {
            History::resume(&hist_path)
        } else {
            History::create(&hist_path)?
        },
        obs,
        pvd: Pvd::default(),
        vtk_files: 0,
        progress_every: opts.progress_every,
        phase: String::new(),
        phase_start: 0,
        err: None,
        stop: false,
    };
    let base = scene.path.parent().unwrap_or(Path::new("."));
    let ckpt = |name: &str| out.join(format!("{name}.ckpt"));
    let mut cur: Current = None;
    let mut states: Vec<StateReport> = Vec::new();
    let mut lab: Vec<(LabSpec, LabOutcome)> = Vec::new();
    let mut sweeps = Vec::new();
    let mut safety_sweeps = Vec::new();
    // Lab steps waiting to run as one list, and the distinct states they start from.
    let mut batch: Vec<LabJob> = Vec::new();
    let mut batch_states: Vec<(Option<String>, Solver<SoftBond>)> = Vec::new();
    let no_state = |kind: &str| {
        invalid(
            &format!("`{kind}` step"),
            "no current state",
            "a genesis or restore step before it",
        )
    };

    for (i, step) in scene.steps.iter().enumerate() {
        io.stop |= io.obs.stop_requested();
        if io.stop {
            break;
        }
        let t = Instant::now();
        match step {
            Step::Genesis { state } => {
                let path = ckpt(state);
                if opts.resume && path.exists() {
                    let (st, rows) = load_state_with_history_in(&path, models)?;
                    let mut r = st.ops().report(state, path, 0, 0.0);
                    cur = Some(st);
                    r.resumed = true;
                    r.no_history = io.reuse(rows)?;
                    io.obs.state(&r);
                    states.push(r);
                    continue;
                }
                let p = scene.genesis;
                let gm = &scene.genesis_model;
                let made = if gm.is_default_linear() {
                    observed_genesis(&mut io, state, &p, genesis_template(&p))
                        .map(|(s, g)| (AnyState::Linear(Box::new(s)), g))
                } else {
                    struct Genesis<'a, 'b, 'c>(
                        &'a mut Io<'b>,
                        &'c str,
                        &'c BrickParams,
                        &'c GenesisModel,
                    );
                    impl ModelVisitor for Genesis<'_, '_, '_> {
                        type Output = Result<(AnyState, GenesisReport)>;
                        fn visit<M: ContactModel>(self) -> Self::Output {
                            let t = genesis_template_for::<M>(self.2, self.3)?;
                            let (s, g) = observed_genesis(self.0, self.1, self.2, t)?;
                            Ok((AnyState::from_solver(s), g))
                        }
                    }
                    models
                        .visit(&gm.name, Genesis(&mut io, state, &p, gm))
                        .map_err(|e| invalid(&gm.name_at, &e.name, &e.known))?
                };
                // A stop request inside the genesis: nothing saved for this state (a rerun
                // or `resume` makes it again from the start, the same bits).
                let (s, g) = match made {
                    Err(SpecimenError::Stopped) if io.stop => break,
                    r => r?,
                };
                s.ops().snapshot(&mut io, state)?;
                s.ops().save(&path, io.history.rows())?;
                let mut r = s.ops().report(
                    state,
                    path,
                    g.relax_cycles + g.servo_cycles,
                    t.elapsed().as_secs_f64(),
                );
                r.stress_ok = Some(r.stress.iter().all(|&x| {
                    (x - p.iso_stress).abs() <= p.servo_tolerance * p.iso_stress.abs().max(1.0)
                }));
                io.obs.state(&r);
                states.push(r);
                cur = Some(s);
            }
            Step::Bond { from, variants } => {
                let src = match from {
                    Some(name) => {
                        let p = ckpt(name);
                        if !p.exists() {
                            return Err(invalid(
                                &format!("step {} (bond) `from`", i + 1),
                                name,
                                "a state saved earlier in this scene",
                            ));
                        }
                        load_state_in(&p, models)?
                    }
                    None => cur.clone().ok_or_else(|| no_state("bond"))?,
                };
                for v in variants {
                    io.stop |= io.obs.stop_requested();
                    if io.stop {
                        break;
                    }
                    let name = v.state_name();
                    let path = ckpt(&name);
                    let tv = Instant::now();
                    if opts.resume && path.exists() {
                        let (st, rows) = load_state_with_history_in(&path, models)?;
                        let mut r = st.ops().report(&name, path, 0, 0.0);
                        cur = Some(st);
                        r.resumed = true;
                        r.no_history = io.reuse(rows)?;
                        io.obs.state(&r);
                        states.push(r);
                        continue;
                    }
                    let (s, _n) = src.ops().bond(v)?;
                    io.snapshot(&s, &name)?;
                    // The row first, so that the state carries it.
                    io.history.push(&Sample::of(&s), &name)?;
                    s.save_with_history(&path, io.history.rows())?;
                    let r = report(&s, &name, path, 0, tv.elapsed().as_secs_f64());
                    io.obs.state(&r);
                    states.push(r);
                    cur = Some(AnyState::SoftBond(Box::new(s)));
                }
            }
            Step::Save { state } => {
                let path = ckpt(state);
                let s = cur.as_ref().ok_or_else(|| no_state("save"))?.ops();
                s.save(&path, io.history.rows())?;
                let r = s.report(state, path, 0, t.elapsed().as_secs_f64());
                io.obs.state(&r);
                states.push(r);
            }
            Step::Restore { state, file } => {
                let path = match (state, file) {
                    (Some(n), _) => ckpt(n),
                    (None, Some(f)) => base.join(f),
                    (None, None) => unreachable!("checked when parsing"),
                };
                cur = Some(load_state_in(&path, models)?);
            }
            Step::Lab { from, spec, params } => {
                // Consecutive lab steps leave the current state alone, so they are one list
                // of independent runs: gather them, then run the list at the last one.
                let k = match batch_states.iter().position(|(f, _)| f == from) {
                    Some(k) => k,
                    None => {
                        let src = match from {
                            Some(name) => {
                                let p = ckpt(name);
                                if !p.exists() {
                                    return Err(invalid(
                                        &format!("step {} (lab) `from`", i + 1),
                                        name,
                                        "a state saved in the output folder (run the genesis and bond steps, or restore)",
                                    ));
                                }
                                load_state_in(&p, models)?
                            }
                            None => cur.clone().ok_or_else(|| no_state("lab"))?,
                        };
                        let AnyState::SoftBond(s) = src else {
                            return Err(invalid(
                                &format!("step {} (lab) state", i + 1),
                                format!("{} contacts", src.model()),
                                "a bonded (softbond) state",
                            ));
                        };
                        batch_states.push((from.clone(), *s));
                        batch_states.len() - 1
                    }
                };
                batch.push(LabJob {
                    state: k,
                    spec: spec.clone(),
                    params: LabParams {
                        compression_positive: scene.output.compression_positive,
                        energies: scene.energies || params.energies,
                        ..*params
                    },
                });
                if !matches!(scene.steps.get(i + 1), Some(Step::Lab { .. })) {
                    let states: Vec<Solver<SoftBond>> =
                        batch_states.drain(..).map(|(_, s)| s).collect();
                    let list = std::mem::take(&mut batch);
                    let jobs = scene.jobs.unwrap_or_else(default_jobs);
                    let results = super::ensemble::lab_batch_stoppable(
                        &mut *io.obs,
                        &states,
                        &list,
                        &out,
                        jobs,
                        heartbeat,
                        opts.resume,
                        link.as_deref_mut(),
                    )?;
                    let mut cut = false;
                    for (job, r) in list.into_iter().zip(results) {
                        match r {
                            Some(r) => lab.push((job.spec, r)),
                            None => cut = true,
                        }
                    }
                    if cut {
                        io.stop = true;
                        break;
                    }
                }
            }
            Step::Vtk { name } => {
                let s = cur.as_ref().ok_or_else(|| no_state("vtk"))?;
                s.ops().snapshot(&mut io, name)?;
            }
            Step::Cycle { cycles } => {
                let label = format!("cycle-{}", i + 1);
                let s = cur.as_mut().ok_or_else(|| no_state("cycle"))?.ops_mut();
                s.snapshot(&mut io, &format!("{label}-start"))?;
                let opts = solver::RunOptions {
                    max_cycles: *cycles,
                    ..Default::default()
                };
                s.drive(&mut io, &label, opts)?;
                if io.stop {
                    break;
                }
                s.snapshot(&mut io, &format!("{label}-end"))?;
            }
            Step::Sweep { spec } => {
                let mut spec = spec.clone();
                if let Some(j) = scene.jobs {
                    spec.jobs = j;
                }
                let rows = super::ensemble::sweep_step(
                    &mut *io.obs,
                    &scene.genesis,
                    &spec,
                    &out,
                    opts.resume,
                    link.as_deref_mut(),
                )?;
                sweeps.push((spec.clone(), rows));
            }
            Step::SafetySweep { from, spec } => {
                let src = match from {
                    Some(name) => {
                        let p = ckpt(name);
                        if !p.exists() {
                            return Err(invalid(
                                &format!("step {} (safety_sweep) `from`", i + 1),
                                name,
                                "a state saved in the output folder (run the genesis and bond steps, or restore)",
                            ));
                        }
                        load_state_in(&p, models)?
                    }
                    None => cur.clone().ok_or_else(|| no_state("safety_sweep"))?,
                };
                let AnyState::SoftBond(state) = src else {
                    return Err(invalid(
                        &format!("step {} (safety_sweep) state", i + 1),
                        format!("{} contacts", src.model()),
                        "a bonded (softbond) state",
                    ));
                };
                let mut spec = spec.clone();
                if let Some(j) = scene.jobs {
                    spec.jobs = j;
                }
                io.obs.phase(
                    &format!(
                        "safety sweep {}: {} run(s)",
                        spec.name,
                        2 * spec.pairs().len()
                    ),
                    None,
                );
                let rows = super::ensemble::safety_step(
                    &mut *io.obs,
                    state.as_ref(),
                    &spec,
                    &out,
                    opts.resume,
                    link.as_deref_mut(),
                );
                io.obs.phase_done();
                safety_sweeps.push((spec, rows?));
            }
            Step::Solve { ratio, max_cycles } => {
                let label = format!("solve-{}", i + 1);
                let s = cur.as_mut().ok_or_else(|| no_state("solve"))?.ops_mut();
                s.snapshot(&mut io, &format!("{label}-start"))?;
                let opts = solver::RunOptions {
                    max_cycles: *max_cycles,
                    calm_every: None,
                    ratio_limit: Some(*ratio),
                };
                let r = s.drive(&mut io, &label, opts)?;
                if io.stop {
                    break;
                }
                s.snapshot(&mut io, &format!("{label}-end"))?;
                if r.reason != StopReason::Ratio {
                    return Err(invalid(
                        &format!(
                            "step {} (solve): no convergence after {} cycles",
                            i + 1,
                            r.cycles
                        ),
                        format!("ratio {:.3e}", r.ratio),
                        "raise max_cycles",
                    ));
                }
            }
        }
    }
    io.history.flush()?;
    let (lab_report, lab_checks) = if lab.is_empty() {
        (Vec::new(), Vec::new())
    } else {
        let r = write_combined_report(&out, &lab, scene.output.compression_positive)?;
        (r.runs, r.checks)
    };
    Ok(SceneRun {
        states,
        history_rows: io.history.rows().len() as u64,
        vtk_files: io.vtk_files,
        wall: t0.elapsed().as_secs_f64(),
        lab: lab.into_iter().map(|(_, o)| o.summary).collect(),
        lab_report,
        lab_checks,
        sweeps,
        safety_sweeps,
        stopped: io.stop,
    })
}
