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

use super::{OutputSettings, Scene, Step};
use crate::bonding::bond_variant;
use crate::checkpoint::{Header, MAGIC};
use crate::error::{Result, SpecimenError, invalid};
use crate::genesis::{GenesisPhase, brick_genesis_observed};
use crate::history::{History, HistoryRow, Sample};
use crate::lab::report::{Consistency, write_combined_report};
use crate::lab::{
    LabJob, LabOutcome, LabParams, LabSpec, LabSummary, LiveStatus, Running, default_jobs,
    run_list_watched,
};
use crate::solver::{self, Solver, StopReason};
use crate::vtk::{Pvd, write_balls_vtu, write_contacts_vtu};
use contact_api::ContactModel;
use models::{Linear, SoftBond};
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
}

/// A saved state of either model a scene uses.
#[derive(Debug, Clone)]
pub enum AnyState {
    /// Linear contacts (the genesis states).
    Linear(Box<Solver<Linear>>),
    /// Soft-bond contacts (the bonded states).
    SoftBond(Box<Solver<SoftBond>>),
}

type Current = Option<AnyState>;

macro_rules! with_current {
    ($cur:expr, $s:ident => $body:expr, none => $none:expr) => {
        match $cur {
            Some(AnyState::Linear($s)) => $body,
            Some(AnyState::SoftBond($s)) => $body,
            None => $none,
        }
    };
}

/// Loads a checkpoint of either model (its header says which).
pub fn load_state(path: &Path) -> Result<AnyState> {
    Ok(load_state_with_history(path)?.0)
}

/// Loads a checkpoint of either model and the history rows it carries (`None` for a
/// version-2 file, [`crate::checkpoint`]).
pub fn load_state_with_history(path: &Path) -> Result<(AnyState, Option<Vec<HistoryRow>>)> {
    let bytes = std::fs::read(path).map_err(|e| SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let (h, _): (Header, &[u8]) =
        postcard::take_from_bytes(&bytes).map_err(|e| SpecimenError::Checkpoint {
            path: path.display().to_string(),
            reason: format!("header: {e}"),
        })?;
    if h.magic != MAGIC {
        return Err(SpecimenError::Checkpoint {
            path: path.display().to_string(),
            reason: "not a bondlab checkpoint (bad magic)".into(),
        });
    }
    Ok(if h.model == SoftBond::NAME {
        let (s, rows) = Solver::from_checkpoint_bytes_with_history(&bytes, path)?;
        (AnyState::SoftBond(Box::new(s)), rows)
    } else if h.model == Linear::NAME {
        let (s, rows) = Solver::from_checkpoint_bytes_with_history(&bytes, path)?;
        (AnyState::Linear(Box::new(s)), rows)
    } else {
        return Err(SpecimenError::Checkpoint {
            path: path.display().to_string(),
            reason: format!("model `{}` (scenes use linear and softbond)", h.model),
        });
    })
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
        if io.err.is_some() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    io.end();
    io.take_err()?;
    r
}

/// Runs every step of `scene`, writing into `opts.out`; see the module docs.
pub fn run_scene(scene: &Scene, opts: &RunOptions, obs: &mut dyn Observer) -> Result<SceneRun> {
    let t0 = Instant::now();
    if opts.progress_every == 0 {
        return Err(invalid("progress interval", 0, ">= 1"));
    }
    if opts.heartbeat.is_zero() {
        return Err(invalid("lab heartbeat interval", "0 s", "> 0 s"));
    }
    let heartbeat = opts.heartbeat;
    let out = opts.out.clone();
    std::fs::create_dir_all(&out).map_err(|e| SpecimenError::Io {
        path: out.display().to_string(),
        source: e,
    })?;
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
        let t = Instant::now();
        match step {
            Step::Genesis { state } => {
                let path = ckpt(state);
                if opts.resume && path.exists() {
                    let (st, rows) = load_state_with_history(&path)?;
                    cur = Some(st);
                    let mut r = with_current!(&cur, s => report(s.as_ref(), state, path, 0, 0.0), none => unreachable!());
                    r.resumed = true;
                    r.no_history = io.reuse(rows)?;
                    io.obs.state(&r);
                    states.push(r);
                    continue;
                }
                let p = scene.genesis;
                let mut last: Option<GenesisPhase> = None;
                let mut started = false;
                let res = brick_genesis_observed(&p, |phase, s| {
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
                });
                if last.is_some() {
                    io.end();
                }
                io.take_err()?;
                let (s, g) = res?;
                io.snapshot(&s, state)?;
                s.save_with_history(&path, io.history.rows())?;
                let mut r = report(
                    &s,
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
                cur = Some(AnyState::Linear(Box::new(s)));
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
                        load_state(&p)?
                    }
                    None => cur.clone().ok_or_else(|| no_state("bond"))?,
                };
                for v in variants {
                    let name = v.state_name();
                    let path = ckpt(&name);
                    let tv = Instant::now();
                    if opts.resume && path.exists() {
                        let (st, rows) = load_state_with_history(&path)?;
                        cur = Some(st);
                        let mut r = with_current!(&cur, s => report(s.as_ref(), &name, path, 0, 0.0), none => unreachable!());
                        r.resumed = true;
                        r.no_history = io.reuse(rows)?;
                        io.obs.state(&r);
                        states.push(r);
                        continue;
                    }
                    let (s, _n) = match &src {
                        AnyState::Linear(s) => bond_variant((**s).clone(), v)?,
                        AnyState::SoftBond(s) => bond_variant((**s).clone(), v)?,
                    };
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
                let r = with_current!(&cur, s => {
                    s.save_with_history(&path, io.history.rows())?;
                    report(s.as_ref(), state, path, 0, t.elapsed().as_secs_f64())
                }, none => return Err(no_state("save")));
                io.obs.state(&r);
                states.push(r);
            }
            Step::Restore { state, file } => {
                let path = match (state, file) {
                    (Some(n), _) => ckpt(n),
                    (None, Some(f)) => base.join(f),
                    (None, None) => unreachable!("checked when parsing"),
                };
                cur = Some(load_state(&path)?);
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
                                load_state(&p)?
                            }
                            None => cur.clone().ok_or_else(|| no_state("lab"))?,
                        };
                        let AnyState::SoftBond(s) = src else {
                            return Err(invalid(
                                &format!("step {} (lab) state", i + 1),
                                "linear contacts",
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
                        ..*params
                    },
                });
                if !matches!(scene.steps.get(i + 1), Some(Step::Lab { .. })) {
                    let states: Vec<Solver<SoftBond>> =
                        batch_states.drain(..).map(|(_, s)| s).collect();
                    let list = std::mem::take(&mut batch);
                    let jobs = scene.jobs.unwrap_or_else(default_jobs);
                    io.obs.phase(
                        &format!(
                            "lab: {} run(s), {} at a time",
                            list.len(),
                            jobs.min(list.len())
                        ),
                        None,
                    );
                    // Both closures tell the observer; they run one at a time on this thread.
                    let obs = std::cell::RefCell::new(&mut io.obs);
                    let results = run_list_watched(
                        &states,
                        &list,
                        Some(&out),
                        jobs,
                        |_, r| {
                            if let Ok(o) = r {
                                obs.borrow_mut().lab(&o.summary);
                            }
                        },
                        Some((heartbeat, |running: &[Running]| {
                            let going: Vec<(&LabJob, LiveStatus)> =
                                running.iter().map(|r| (&list[r.index], r.status)).collect();
                            obs.borrow_mut().lab_running(&going);
                        })),
                    );
                    io.obs.phase_done();
                    for (job, r) in list.into_iter().zip(results?) {
                        lab.push((job.spec, r?));
                    }
                }
            }
            Step::Vtk { name } => {
                with_current!(&cur, s => io.snapshot(s.as_ref(), name)?, none => return Err(no_state("vtk")));
            }
            Step::Cycle { cycles } => {
                let label = format!("cycle-{}", i + 1);
                with_current!(&mut cur, s => {
                    io.snapshot(s.as_ref(), &format!("{label}-start"))?;
                    drive(s.as_mut(), &mut io, &label, solver::RunOptions { max_cycles: *cycles, ..Default::default() })?;
                    io.snapshot(s.as_ref(), &format!("{label}-end"))?;
                }, none => return Err(no_state("cycle")));
            }
            Step::Sweep { spec } => {
                let mut spec = spec.clone();
                if let Some(j) = scene.jobs {
                    spec.jobs = j;
                }
                let spec = &spec;
                io.obs.phase(&format!("sweep {}", spec.name), None);
                // Samples finish on worker threads; the observer (not `Send`) hears of them
                // here, as they arrive.
                let (tx, rx) = std::sync::mpsc::channel();
                let genesis = scene.genesis;
                let result = std::thread::scope(|sc| {
                    let worker = sc.spawn(|| {
                        let tx = tx;
                        super::sweep::run_sweep(&genesis, spec, &out, &|x| {
                            let _ = tx.send(x.clone());
                        })
                    });
                    for x in rx.iter() {
                        io.obs.sweep_sample(&x);
                    }
                    worker.join()
                });
                io.obs.phase_done();
                let (_, rows) = result.map_err(|_| {
                    invalid(
                        &format!("step {} (sweep)", i + 1),
                        "a worker panicked",
                        "no panic",
                    )
                })??;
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
                        load_state(&p)?
                    }
                    None => cur.clone().ok_or_else(|| no_state("safety_sweep"))?,
                };
                let AnyState::SoftBond(state) = src else {
                    return Err(invalid(
                        &format!("step {} (safety_sweep) state", i + 1),
                        "linear contacts",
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
                let obs = &mut io.obs;
                let rows =
                    super::safety::run_safety_sweep(state.as_ref(), &spec, &out, |r| obs.lab(r));
                io.obs.phase_done();
                safety_sweeps.push((spec, rows?));
            }
            Step::Solve { ratio, max_cycles } => {
                let label = format!("solve-{}", i + 1);
                with_current!(&mut cur, s => {
                    io.snapshot(s.as_ref(), &format!("{label}-start"))?;
                    let r = drive(s.as_mut(), &mut io, &label, solver::RunOptions {
                        max_cycles: *max_cycles,
                        calm_every: None,
                        ratio_limit: Some(*ratio),
                    })?;
                    io.snapshot(s.as_ref(), &format!("{label}-end"))?;
                    if r.reason != StopReason::Ratio {
                        return Err(invalid(
                            &format!("step {} (solve): no convergence after {} cycles", i + 1, r.cycles),
                            format!("ratio {:.3e}", r.ratio),
                            "raise max_cycles",
                        ));
                    }
                }, none => return Err(no_state("solve")));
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
    })
}
