//! A scene's independent work spread over processes (an ensemble): the lab runs of a batch of
//! `lab` steps, the samples of a `sweep` step and the runs of a `safety_sweep` step.
//!
//! Rank 0 runs the scene as a single process would. At each of those steps it splits the
//! step's units (runs or samples) between the ranks by expected cost ([`expected_lab_cost`],
//! [`expected_sample_cost`]: the dearest first, each to the rank with the least work so far),
//! sends every other rank its share ([`Work`], with the starting states as checkpoint bytes),
//! runs its own share meanwhile, and receives the others' units as they finish: every file of
//! a unit's folder, which it writes into the output folder as the unit had run there, the
//! marker file (`summary.json` of a run, `sample.json` of a sample) last. The results it goes
//! on with are read back from those files, which hold every number exactly (shortest
//! round-trip decimals), so the report, the tables and every file are those of the
//! single-process run, whatever the number of ranks: each unit is deterministic by itself
//! and its results do not depend on the threads it had. The other ranks ([`serve`]) wait for
//! work, run it in a scratch folder with their own threads, and send each unit back as it
//! finishes.
//!
//! A unit that fails (an error, or a panic on another rank) is reported with the rank that
//! ran it, by number and host, and its name; the step fails after every other unit has
//! finished and been written, and [`RunOptions::resume`](super::RunOptions::resume) then runs
//! only the units whose marker file is missing, on any number of ranks.
//!
//! The transport is a [`Link`]; the `bondlab` program implements it over MPI (cargo feature
//! `mpi`). Messages are frames of byte parts ([`frame`]): a JSON header (whose numbers
//! round-trip exactly), then raw parts (checkpoints, files).

use super::Observer;
use super::sweep::{self, SweepSample, SweepSpec};
use crate::checkpoint::atomic_write;
use crate::error::{Result, SpecimenError, invalid};
use crate::genesis::BrickParams;
use crate::lab::output::read_run;
use crate::lab::{
    LabJob, LabOutcome, LabSummary, LabTest, LiveStatus, Running, run_list, run_list_stoppable,
};
use crate::solver::Solver;
use models::SoftBond;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How the ranks of an ensemble reach each other (rank 0 runs the scene).
pub trait Link: Send {
    /// Ranks in all, ≥ 1.
    fn size(&self) -> usize;
    /// This rank's number, `0..size()`.
    fn rank(&self) -> usize;
    /// This process's host, for reports.
    fn host(&self) -> String;
    /// Sends `bytes` to rank `to` (may wait until it is received).
    fn send(&mut self, to: usize, bytes: &[u8]) -> Result<()>;
    /// The next message from any rank, if one has arrived: its sender and bytes (no wait).
    fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>>;
    /// Waits for the next message from rank 0.
    fn receive_from_root(&mut self) -> Result<Vec<u8>>;
}

/// The work of one step, as every rank sees it; each runs the units of it that it is given.
// One per step, sent once to each rank: the size of a variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Work {
    /// Lab runs, `at_a_time` at once: job `k` on a copy of its starting state (the states
    /// travel as checkpoint bytes after the header, in `LabJob::state` order).
    Lab {
        /// Every run of the step.
        jobs: Vec<LabJob>,
        /// Runs at a time on one rank.
        at_a_time: usize,
    },
    /// Resolution-sweep samples ([`sweep::samples_of`] gives their order).
    Samples {
        /// The scene's genesis table.
        genesis: BrickParams,
        /// The sweep.
        spec: SweepSpec,
    },
}

/// What rank 0 tells another rank.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum ToWorker {
    /// Run `units` of `work` (the dearest first), into the folder `dir` of the step.
    Batch { work: Work, units: Vec<usize> },
    /// The scene is over.
    Stop,
}

/// What another rank tells rank 0 of one unit: its files follow as raw parts, in `files`
/// order (paths relative to the unit's folder, `/`-separated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Done {
    unit: usize,
    host: String,
    error: Option<String>,
    files: Vec<String>,
}

/// Byte parts as one message: the count, then each part's length and bytes (u64 little
/// endian).
pub fn frame(parts: &[&[u8]]) -> Vec<u8> {
    let mut v = Vec::with_capacity(8 + parts.iter().map(|p| 8 + p.len()).sum::<usize>());
    v.extend_from_slice(&(parts.len() as u64).to_le_bytes());
    for p in parts {
        v.extend_from_slice(&(p.len() as u64).to_le_bytes());
        v.extend_from_slice(p);
    }
    v
}

/// The parts of a [`frame`]; an error for a truncated or malformed message.
pub fn unframe(bytes: &[u8]) -> Result<Vec<&[u8]>> {
    let bad = || {
        invalid(
            "ensemble message",
            format!("{} bytes", bytes.len()),
            "a whole frame",
        )
    };
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8]> {
        let end = at
            .checked_add(n)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(bad)?;
        let s = &bytes[at..end];
        at = end;
        Ok(s)
    };
    let word = |s: &[u8]| u64::from_le_bytes(s.try_into().expect("8 bytes"));
    let n = usize::try_from(word(take(8)?)).map_err(|_| bad())?;
    let mut parts = Vec::with_capacity(n.min(1 << 16));
    for _ in 0..n {
        let len = usize::try_from(word(take(8)?)).map_err(|_| bad())?;
        parts.push(take(len)?);
    }
    if at != bytes.len() {
        return Err(bad());
    }
    Ok(parts)
}

/// A unit's result as rank 0 keeps it: the value, or the error's text.
fn owned<R: Clone>(r: &Result<R>) -> std::result::Result<R, String> {
    match r {
        Ok(x) => Ok(x.clone()),
        Err(e) => Err(e.to_string()),
    }
}

fn json_err(what: &str, e: serde_json::Error) -> SpecimenError {
    invalid(what, e.to_string(), "a message of this bondlab version")
}

/// Expected cost of a lab run on a state of `balls` balls (arbitrary unit, ball-cycles): the
/// cycles of the test at 1 s⁻¹ on the S0 A10 brick (the table of [`crate::lab`]), over the
/// strain rate, times 0.8 over the timestep safety (cycles go as 1/Δt), times the balls.
pub fn expected_lab_cost(job: &LabJob, balls: usize) -> f64 {
    let cycles = match job.spec.test {
        LabTest::Tt => 4.0e3,
        LabTest::Tt2 => 4.1e3,
        LabTest::Ucs => 2.1e4,
        LabTest::Ucs2 => 1.6e4,
        LabTest::Triax => 1.7e5,
    };
    let safety = job.params.timestep_safety.unwrap_or(0.8);
    cycles / job.spec.rate.max(1e-12) * (0.8 / safety.max(1e-6)) * balls.max(1) as f64
}

/// Expected cost of a sweep sample (arbitrary unit): its balls, which go as the resolution
/// cubed (the chain's cycles barely depend on it).
pub fn expected_sample_cost(resolution: f64) -> f64 {
    resolution.powi(3)
}

/// The units `pending` split between `ranks` by `cost`: the dearest first (ties by index),
/// each to the rank with the least cost so far (ties to the lowest rank). Each rank's list is
/// in the order it takes them, dearest first.
pub fn assign(cost: &[f64], pending: &[usize], ranks: usize) -> Vec<Vec<usize>> {
    let mut order = pending.to_vec();
    order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; ranks.max(1)];
    let mut share = vec![Vec::new(); ranks.max(1)];
    for k in order {
        let r = (0..load.len())
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .expect("one rank at least");
        load[r] += cost[k];
        share[r].push(k);
    }
    share
}

/// The lab run stored in `dir/<name>/` (its `summary.json` and `history.csv`), if whole.
fn stored_run(dir: &Path, name: &str) -> Option<LabOutcome> {
    let d = dir.join(name);
    if !d.join("summary.json").is_file() {
        return None;
    }
    read_run(&d).ok().flatten()
}

/// Runs a batch of lab jobs on `states`, writing into `dir`: on this process as
/// [`run_list_watched`] does, or spread over the ranks of `link`. With `resume`, a run whose
/// folder already holds a whole run is read back instead of run again. The outcomes come back
/// in the order of `list`; the first failed run is the error on one process, every failure
/// (rank, host and run) on several.
#[allow(clippy::too_many_arguments)]
pub(crate) fn lab_batch(
    obs: &mut dyn Observer,
    states: &[Solver<SoftBond>],
    list: &[LabJob],
    dir: &Path,
    jobs: usize,
    heartbeat: Duration,
    resume: bool,
    link: Option<&mut (dyn Link + '_)>,
) -> Result<Vec<LabOutcome>> {
    lab_batch_stoppable(obs, states, list, dir, jobs, heartbeat, resume, link)?
        .into_iter()
        .map(|o| o.ok_or(SpecimenError::Stopped))
        .collect()
}

/// [`lab_batch`] that [`Observer::stop_requested`] can cut short on one process (asked every
/// [`crate::lab::STOP_POLL`]): the runs it stopped are `None` (they wrote no `summary.json`),
/// the finished ones are kept.
#[allow(clippy::too_many_arguments)]
pub(crate) fn lab_batch_stoppable(
    obs: &mut dyn Observer,
    states: &[Solver<SoftBond>],
    list: &[LabJob],
    dir: &Path,
    jobs: usize,
    heartbeat: Duration,
    resume: bool,
    link: Option<&mut (dyn Link + '_)>,
) -> Result<Vec<Option<LabOutcome>>> {
    let mut got: Vec<Option<LabOutcome>> = list
        .iter()
        .map(|j| {
            if resume {
                stored_run(dir, &j.spec.name)
            } else {
                None
            }
        })
        .collect();
    for o in got.iter().flatten() {
        obs.lab(&o.summary);
    }
    let pending: Vec<usize> = (0..list.len()).filter(|&k| got[k].is_none()).collect();
    let mut stopped = false;
    match link.filter(|l| l.size() > 1) {
        None => {
            let sub: Vec<LabJob> = pending.iter().map(|&k| list[k].clone()).collect();
            label(
                obs,
                &format!(
                    "lab: {} run(s), {} at a time",
                    sub.len(),
                    jobs.min(sub.len())
                ),
            );
            // Both closures tell the observer; they run one at a time on this thread.
            let obs = std::cell::RefCell::new(obs);
            let results = run_list_stoppable(
                states,
                &sub,
                Some(dir),
                jobs,
                |_, r| {
                    if let Ok(o) = r {
                        obs.borrow_mut().lab(&o.summary);
                    }
                },
                Some((heartbeat, |running: &[Running]| {
                    let going: Vec<(&LabJob, LiveStatus)> =
                        running.iter().map(|r| (&sub[r.index], r.status)).collect();
                    obs.borrow_mut().lab_running(&going);
                })),
                Some(|| obs.borrow_mut().stop_requested()),
            );
            obs.into_inner().phase_done();
            for (&k, r) in pending.iter().zip(results?) {
                match r {
                    Err(SpecimenError::Stopped) => stopped = true,
                    r => got[k] = Some(r?),
                }
            }
        }
        Some(link) => {
            let balls: Vec<usize> = states.iter().map(|s| s.balls().len()).collect();
            let cost: Vec<f64> = list
                .iter()
                .map(|j| expected_lab_cost(j, balls.get(j.state).copied().unwrap_or(1)))
                .collect();
            let bytes: Vec<Vec<u8>> = states
                .iter()
                .map(|s| s.to_checkpoint_bytes())
                .collect::<Result<_>>()?;
            let work = Work::Lab {
                jobs: list.to_vec(),
                at_a_time: jobs,
            };
            label(
                obs,
                &format!(
                    "lab: {} run(s) over {} ranks, {} at a time on each",
                    pending.len(),
                    link.size(),
                    jobs
                ),
            );
            let units = Units {
                names: list.iter().map(|j| j.spec.name.clone()).collect(),
                folders: list.iter().map(|j| PathBuf::from(&j.spec.name)).collect(),
                cost,
                marker: "summary.json",
            };
            let local = |mine: &[usize], tell: &Tell<LabOutcome>| {
                let sub: Vec<LabJob> = mine.iter().map(|&k| list[k].clone()).collect();
                match run_list(states, &sub, Some(dir), jobs, |i, r| {
                    tell.tell(mine[i], owned(r));
                }) {
                    Ok(_) => {}
                    Err(e) => mine.iter().for_each(|&k| tell.tell(k, Err(e.to_string()))),
                }
            };
            let read = |d: &Path| -> Result<LabOutcome> {
                read_run(d)?
                    .ok_or_else(|| invalid("lab run", d.display(), "a folder with summary.json"))
            };
            let ran = distribute(
                link,
                &work,
                &bytes,
                &units,
                &pending,
                dir,
                local,
                read,
                |o| obs.lab(&o.summary),
            );
            obs.phase_done();
            for (k, o) in ran? {
                got[k] = Some(o);
            }
        }
    }
    if !stopped {
        assert!(
            got.iter().all(Option::is_some),
            "every run ran or was stored"
        );
    }
    Ok(got)
}

/// Starts an observer phase (no cycle count: a batch of runs).
fn label(obs: &mut dyn Observer, text: &str) {
    obs.phase(text, None);
}

/// Runs a sweep step writing under `out/<spec.name>/`, on this process or spread over the
/// ranks of `link`; with `resume`, samples whose folder holds `sample.json` are read back.
/// Returns the rows (the samples in report order are written by [`sweep::finish`]).
pub(crate) fn sweep_step(
    obs: &mut dyn Observer,
    genesis: &BrickParams,
    spec: &SweepSpec,
    out: &Path,
    resume: bool,
    link: Option<&mut (dyn Link + '_)>,
) -> Result<Vec<sweep::SweepRow>> {
    spec.validate()?;
    let dir = out.join(&spec.name);
    let all = sweep::samples_of(spec);
    let mut got: Vec<Option<SweepSample>> = all
        .iter()
        .map(|&(r, s)| {
            resume
                .then(|| sweep::stored_sample(&dir.join(sweep::sample_folder(r, s))))
                .flatten()
        })
        .collect();
    for x in got.iter().flatten() {
        obs.sweep_sample(x);
    }
    let pending: Vec<usize> = (0..all.len()).filter(|&k| got[k].is_none()).collect();
    match link.filter(|l| l.size() > 1) {
        None => {
            obs.phase(&format!("sweep {}", spec.name), None);
            // Samples finish on worker threads; the observer (not `Send`) hears of them
            // here, as they arrive.
            let (tx, rx) = std::sync::mpsc::channel::<SweepSample>();
            let result = std::thread::scope(|sc| {
                let worker = sc.spawn(|| {
                    let tx = tx;
                    sweep::run_samples(genesis, spec, &dir, &pending, spec.jobs, &|_, x| {
                        if let Ok(x) = x {
                            let _ = tx.send(x.clone());
                        }
                    })
                });
                for x in rx.iter() {
                    obs.sweep_sample(&x);
                }
                worker.join()
            });
            obs.phase_done();
            let ran = result.map_err(|_| invalid("sweep", "a worker panicked", "no panic"))??;
            for (k, x) in ran {
                got[k] = Some(x?);
            }
        }
        Some(link) => {
            obs.phase(
                &format!(
                    "sweep {}: {} sample(s) over {} ranks",
                    spec.name,
                    pending.len(),
                    link.size()
                ),
                None,
            );
            let work = Work::Samples {
                genesis: *genesis,
                spec: spec.clone(),
            };
            let units = Units {
                names: all
                    .iter()
                    .map(|&(r, s)| sweep::sample_folder(r, s))
                    .collect(),
                folders: all
                    .iter()
                    .map(|&(r, s)| PathBuf::from(sweep::sample_folder(r, s)))
                    .collect(),
                cost: all.iter().map(|&(r, _)| expected_sample_cost(r)).collect(),
                marker: sweep::SAMPLE_FILE,
            };
            let threads = rayon::current_num_threads();
            let local = |mine: &[usize], tell: &Tell<SweepSample>| {
                let jobs = if spec.jobs == 0 { threads } else { spec.jobs };
                if let Err(e) = sweep::run_samples(genesis, spec, &dir, mine, jobs, &|k, x| {
                    tell.tell(k, owned(x));
                }) {
                    mine.iter().for_each(|&k| tell.tell(k, Err(e.to_string())));
                }
            };
            let read = |d: &Path| -> Result<SweepSample> {
                sweep::stored_sample(d).ok_or_else(|| {
                    invalid("sweep sample", d.display(), "a folder with sample.json")
                })
            };
            let ran = distribute(link, &work, &[], &units, &pending, &dir, local, read, |x| {
                obs.sweep_sample(x)
            });
            obs.phase_done();
            for (k, x) in ran? {
                got[k] = Some(x);
            }
        }
    }
    let samples: Vec<SweepSample> = got
        .into_iter()
        .map(|x| x.expect("every sample ran or was stored"))
        .collect();
    sweep::finish(spec, &samples, &dir)
}

/// Runs a safety-sweep step from `state` writing under `out/<spec.name>/`, on this process or
/// spread over the ranks of `link`; with `resume`, whole runs are read back.
pub(crate) fn safety_step(
    obs: &mut dyn Observer,
    state: &Solver<SoftBond>,
    spec: &super::safety::SafetySpec,
    out: &Path,
    resume: bool,
    link: Option<&mut (dyn Link + '_)>,
) -> Result<Vec<super::safety::SafetyRow>> {
    spec.validate()?;
    let dir = out.join(&spec.name);
    let (list, order) = super::safety::runs(spec);
    let ordered: Vec<LabJob> = order.iter().map(|&k| list[k].clone()).collect();
    let jobs = if spec.jobs == 0 {
        crate::lab::default_jobs()
    } else {
        spec.jobs
    };
    let outcomes = lab_batch_quiet(obs, state, &ordered, &dir, jobs, resume, link)?;
    let mut summaries: Vec<Option<LabSummary>> = vec![None; list.len()];
    for (&k, o) in order.iter().zip(outcomes) {
        summaries[k] = Some(o.summary);
    }
    let summaries: Vec<LabSummary> = summaries.into_iter().flatten().collect();
    super::safety::finish(spec, &summaries, &dir)
}

/// [`lab_batch`] for a safety sweep: one state, no heartbeat and no phase of its own (the
/// caller's), each run's summary told to the observer as it finishes.
fn lab_batch_quiet(
    obs: &mut dyn Observer,
    state: &Solver<SoftBond>,
    list: &[LabJob],
    dir: &Path,
    jobs: usize,
    resume: bool,
    link: Option<&mut (dyn Link + '_)>,
) -> Result<Vec<LabOutcome>> {
    struct NoPhase<'a>(&'a mut dyn Observer);
    impl Observer for NoPhase<'_> {
        fn lab(&mut self, s: &LabSummary) {
            self.0.lab(s);
        }
    }
    // A heartbeat beyond any run: the sweep's phase line says what is going.
    lab_batch(
        &mut NoPhase(obs),
        std::slice::from_ref(state),
        list,
        dir,
        jobs,
        Duration::from_secs(365 * 24 * 3600),
        resume,
        link,
    )
}

/// The units of a step as rank 0 hands them out.
struct Units {
    /// Names for reports.
    names: Vec<String>,
    /// Folders, relative to the step's folder.
    folders: Vec<PathBuf>,
    /// Expected costs.
    cost: Vec<f64>,
    /// The file written last in a unit's folder.
    marker: &'static str,
}

static BROKEN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether rank 0 gave up on a step while other ranks may still be running its units (a
/// message it could not read): they cannot be told to stop then, only ended.
pub fn broken() -> bool {
    BROKEN.load(std::sync::atomic::Ordering::Relaxed)
}

/// A unit that failed, and the rank that ran it.
struct Failure {
    rank: usize,
    host: String,
    unit: usize,
    error: String,
}

/// How rank 0's own share tells of each unit as it finishes (from any thread).
struct Tell<R>(std::sync::mpsc::Sender<(usize, std::result::Result<R, String>)>);

impl<R> Tell<R> {
    fn tell(&self, k: usize, r: std::result::Result<R, String>) {
        let _ = self.0.send((k, r));
    }
}

/// Rank 0's side of a step: sends every other rank its share of `pending`, runs its own with
/// `local` on a thread of its own (in a pool of the current thread count), and takes every
/// unit as it finishes: a local one as `local` tells it, another rank's by writing its files
/// into `dir` and reading its result back with `read`; `seen` hears of each. Returns every
/// pending unit's result by index, or, after all have finished, an error naming every failed
/// unit with its rank.
#[allow(clippy::too_many_arguments)]
fn distribute<R, L, F>(
    link: &mut dyn Link,
    work: &Work,
    states: &[Vec<u8>],
    units: &Units,
    pending: &[usize],
    dir: &Path,
    local: L,
    read: F,
    mut seen: impl FnMut(&R),
) -> Result<Vec<(usize, R)>>
where
    R: Send,
    L: FnOnce(&[usize], &Tell<R>) + Send,
    F: Fn(&Path) -> Result<R>,
{
    let size = link.size();
    let share = assign(&units.cost, pending, size);
    for (r, mine) in share.iter().enumerate().skip(1) {
        let header = serde_json::to_vec(&ToWorker::Batch {
            work: work.clone(),
            units: mine.clone(),
        })
        .map_err(|e| json_err("ensemble batch", e))?;
        let mut parts: Vec<&[u8]> = vec![&header];
        parts.extend(states.iter().map(Vec::as_slice));
        link.send(r, &frame(&parts))?;
    }
    let owner: Vec<usize> = {
        let mut o = vec![0; units.names.len()];
        for (r, mine) in share.iter().enumerate() {
            mine.iter().for_each(|&k| o[k] = r);
        }
        o
    };
    let host = link.host();
    let threads = rayon::current_num_threads();
    let mut results: Vec<(usize, R)> = Vec::new();
    let mut failures: Vec<Failure> = Vec::new();
    let mut left = pending.len();
    let (tx, rx) = std::sync::mpsc::channel::<(usize, std::result::Result<R, String>)>();
    let mine = share[0].clone();
    let mut local_left = mine.len();
    let looped = std::thread::scope(|sc| -> Result<()> {
        sc.spawn(move || {
            let tell = Tell(tx);
            let ran = crate::bench::in_pool(threads, || {
                local(&mine, &tell);
                Ok(())
            });
            if let Err(e) = ran {
                mine.iter().for_each(|&k| tell.tell(k, Err(e.to_string())));
            }
        });
        let mut local_open = true;
        while left > 0 {
            let mut idle = true;
            if let Some((from, bytes)) = link.try_receive()? {
                idle = false;
                let parts = unframe(&bytes)?;
                let done: Done =
                    serde_json::from_slice(parts[0]).map_err(|e| json_err("ensemble result", e))?;
                let k = done.unit;
                if k >= units.names.len() || parts.len() != 1 + done.files.len() {
                    return Err(invalid(
                        "ensemble result",
                        format!("unit {k} with {} part(s)", parts.len()),
                        "a unit of this step and its files",
                    ));
                }
                left -= 1;
                let outcome = match done.error {
                    Some(e) => Err(e),
                    None => write_unit(
                        &dir.join(&units.folders[k]),
                        units.marker,
                        &done.files,
                        &parts[1..],
                    )
                    .and_then(|_| read(&dir.join(&units.folders[k])))
                    .map_err(|e| format!("rank 0 could not store it: {e}")),
                };
                match outcome {
                    Ok(r) => {
                        seen(&r);
                        results.push((k, r));
                    }
                    Err(error) => failures.push(Failure {
                        rank: from,
                        host: done.host,
                        unit: k,
                        error,
                    }),
                }
            }
            if local_open {
                match rx.try_recv() {
                    Ok((k, r)) => {
                        idle = false;
                        left -= 1;
                        local_left -= 1;
                        match r {
                            Ok(r) => {
                                seen(&r);
                                results.push((k, r));
                            }
                            Err(error) => failures.push(Failure {
                                rank: 0,
                                host: host.clone(),
                                unit: k,
                                error,
                            }),
                        }
                    }
                    Err(std::sync::mpsc::TryRecvError::Empty) => {}
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                        // The local thread ended (a panic) before telling of every unit.
                        local_open = false;
                        for &k in &share[0] {
                            if !results.iter().any(|(j, _)| *j == k)
                                && !failures.iter().any(|f| f.rank == 0 && f.unit == k)
                            {
                                failures.push(Failure {
                                    rank: 0,
                                    host: host.clone(),
                                    unit: k,
                                    error: "its worker thread panicked".into(),
                                });
                                left -= 1;
                            }
                        }
                        local_left = 0;
                    }
                }
            }
            if idle {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        let _ = local_left;
        Ok(())
    });
    if looped.is_err() {
        // A message that could not be read: the other ranks may still be busy.
        BROKEN.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    looped?;
    if !failures.is_empty() {
        return Err(failed(&failures, units, &owner, dir));
    }
    results.sort_by_key(|(k, _)| *k);
    Ok(results)
}

/// The error of a step whose units failed: every rank with failures, by number and host,
/// with each failed unit's name and error, of how many it ran.
fn failed(failures: &[Failure], units: &Units, owner: &[usize], dir: &Path) -> SpecimenError {
    let mut ranks: Vec<usize> = failures.iter().map(|f| f.rank).collect();
    ranks.sort_unstable();
    ranks.dedup();
    let parts: Vec<String> = ranks
        .iter()
        .map(|&r| {
            let fs: Vec<&Failure> = failures.iter().filter(|f| f.rank == r).collect();
            let of = owner.iter().filter(|&&o| o == r).count();
            let list: Vec<String> = fs
                .iter()
                .map(|f| format!("`{}` ({})", units.names[f.unit], f.error))
                .collect();
            format!(
                "rank {r} on {} failed {} of its {of} unit(s): {}",
                fs[0].host,
                fs.len(),
                list.join(", ")
            )
        })
        .collect();
    invalid(
        "ensemble",
        parts.join("; "),
        &format!(
            "every unit finished; the others are written in {}, and `--resume` runs only the missing ones",
            dir.display()
        ),
    )
}

/// Writes a unit's files into `folder`, the marker last.
fn write_unit(folder: &Path, marker: &str, names: &[String], parts: &[&[u8]]) -> Result<()> {
    let mut order: Vec<usize> = (0..names.len()).collect();
    order.sort_by_key(|&i| names[i] == marker);
    for i in order {
        let rel = Path::new(&names[i]);
        if rel.is_absolute()
            || rel
                .components()
                .any(|c| !matches!(c, std::path::Component::Normal(_)))
        {
            return Err(invalid(
                "ensemble file",
                &names[i],
                "a path inside the unit's folder",
            ));
        }
        let path = folder.join(rel);
        if let Some(p) = path.parent() {
            std::fs::create_dir_all(p).map_err(|e| SpecimenError::Io {
                path: p.display().to_string(),
                source: e,
            })?;
        }
        atomic_write(&path, parts[i])?;
    }
    Ok(())
}

/// Every file under `folder`, as (path relative to it with `/` separators, bytes), sorted.
fn collect_files(folder: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    fn walk(base: &Path, d: &Path, out: &mut Vec<(String, Vec<u8>)>) -> Result<()> {
        let io = |p: &Path| {
            let path = p.display().to_string();
            move |e| SpecimenError::Io { path, source: e }
        };
        for e in std::fs::read_dir(d).map_err(io(d))? {
            let p = e.map_err(io(d))?.path();
            if p.is_dir() {
                walk(base, &p, out)?;
            } else {
                let rel = p.strip_prefix(base).expect("under base");
                let name: Vec<String> = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy().into_owned())
                    .collect();
                out.push((name.join("/"), std::fs::read(&p).map_err(io(&p))?));
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(folder, folder, &mut out)?;
    out.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(out)
}

/// Another rank's side: waits for work from rank 0, runs its units with the current rayon
/// pool's threads in `scratch` (a folder of this process's own), sends each back as it
/// finishes (its files, or its error), and returns when rank 0 says the scene is over.
pub fn serve(link: &mut dyn Link, scratch: &Path) -> Result<()> {
    let host = link.host();
    let mut batch = 0usize;
    loop {
        let bytes = link.receive_from_root()?;
        let parts = unframe(&bytes)?;
        let Some(head) = parts.first() else {
            return Err(invalid("ensemble message", "no parts", "a header"));
        };
        let msg: ToWorker =
            serde_json::from_slice(head).map_err(|e| json_err("ensemble message", e))?;
        let (work, units) = match msg {
            ToWorker::Stop => return Ok(()),
            ToWorker::Batch { work, units } => (work, units),
        };
        batch += 1;
        let dir = scratch.join(format!("batch-{batch}"));
        std::fs::create_dir_all(&dir).map_err(|e| SpecimenError::Io {
            path: dir.display().to_string(),
            source: e,
        })?;
        let mut sent = vec![false; units.len()];
        let host = host.as_str();
        match &work {
            Work::Lab { jobs, at_a_time } => {
                let states: Vec<Solver<SoftBond>> = parts[1..]
                    .iter()
                    .map(|b| Solver::from_checkpoint_bytes(b, Path::new("<state from rank 0>")))
                    .collect::<Result<_>>()?;
                let sub: Vec<LabJob> = units.iter().map(|&k| jobs[k].clone()).collect();
                let mut err = None;
                let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    run_list(&states, &sub, Some(&dir), *at_a_time, |i, r| {
                        let folder = dir.join(&sub[i].spec.name);
                        let error = r.as_ref().err().map(|e| e.to_string());
                        match send_done(link, host, units[i], &folder, error) {
                            Ok(()) => sent[i] = true,
                            Err(e) => {
                                err.get_or_insert(e);
                            }
                        }
                    })
                }));
                if let Some(e) = err {
                    return Err(e);
                }
                let why = match ran {
                    Ok(Ok(_)) => None,
                    Ok(Err(e)) => Some(e.to_string()),
                    Err(_) => Some("a run panicked on this rank".to_string()),
                };
                if let Some(why) = why {
                    for (i, job) in sub.iter().enumerate() {
                        if !sent[i] {
                            send_done(
                                link,
                                host,
                                units[i],
                                &dir.join(&job.spec.name),
                                Some(why.clone()),
                            )?;
                        }
                    }
                }
            }
            Work::Samples { genesis, spec } => {
                let all = sweep::samples_of(spec);
                let jobs = if spec.jobs == 0 {
                    rayon::current_num_threads()
                } else {
                    spec.jobs
                };
                let (tx, rx) = std::sync::mpsc::channel::<(usize, Option<String>)>();
                let pos = |k: usize| {
                    units
                        .iter()
                        .position(|&u| u == k)
                        .expect("a unit of this rank")
                };
                let threads = rayon::current_num_threads();
                let (d, u) = (&dir, &units);
                let ran = std::thread::scope(|sc| -> Result<bool> {
                    let h = sc.spawn(move || {
                        let (tx, dir, units) = (tx, d, u);
                        crate::bench::in_pool(threads, || {
                            sweep::run_samples(genesis, spec, dir, units, jobs, &|k, x| {
                                let _ = tx.send((k, x.as_ref().err().map(|e| e.to_string())));
                            })
                        })
                    });
                    for (k, error) in rx.iter() {
                        let (r, s) = all[k];
                        send_done(link, host, k, &dir.join(sweep::sample_folder(r, s)), error)?;
                        sent[pos(k)] = true;
                    }
                    Ok(h.join().is_ok())
                })?;
                if !ran {
                    for (i, &k) in units.iter().enumerate() {
                        if !sent[i] {
                            let (r, s) = all[k];
                            send_done(
                                link,
                                host,
                                k,
                                &dir.join(sweep::sample_folder(r, s)),
                                Some("a sample panicked on this rank".into()),
                            )?;
                        }
                    }
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Sends rank 0 one unit's result: its files from `folder` (then removed), or `error`.
fn send_done(
    link: &mut dyn Link,
    host: &str,
    unit: usize,
    folder: &Path,
    error: Option<String>,
) -> Result<()> {
    let (files, error) = match error {
        Some(e) => (Vec::new(), Some(e)),
        None => match collect_files(folder) {
            Ok(f) => (f, None),
            Err(e) => (
                Vec::new(),
                Some(format!("its files could not be read: {e}")),
            ),
        },
    };
    let header = serde_json::to_vec(&Done {
        unit,
        host: host.to_string(),
        error,
        files: files.iter().map(|(n, _)| n.clone()).collect(),
    })
    .map_err(|e| json_err("ensemble result", e))?;
    let mut p: Vec<&[u8]> = vec![&header];
    p.extend(files.iter().map(|(_, b)| b.as_slice()));
    link.send(0, &frame(&p))?;
    let _ = std::fs::remove_dir_all(folder);
    Ok(())
}

/// Tells every other rank that the scene is over ([`serve`] returns).
pub fn stop_workers(link: &mut dyn Link) -> Result<()> {
    let header = serde_json::to_vec(&ToWorker::Stop).map_err(|e| json_err("ensemble stop", e))?;
    for r in 1..link.size() {
        link.send(r, &frame(&[&header]))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_and_bad_ones_are_errors() {
        let parts: [&[u8]; 3] = [b"head", b"", &[0, 1, 2, 255]];
        let f = frame(&parts);
        assert_eq!(unframe(&f).unwrap(), parts.to_vec());
        assert!(unframe(&f[..f.len() - 1]).is_err());
        let mut long = f.clone();
        long.push(0);
        assert!(unframe(&long).is_err());
        assert!(unframe(&[]).is_err());
    }

    #[test]
    fn the_dearest_units_go_first_to_the_least_loaded_rank() {
        // Costs 8, 1, 5, 4, 3 over two ranks: 8 -> r0; 5 -> r1; 4 -> r1 (5 < 8); 3 -> r0
        // (8 < 9); 1 -> r1 (9 < 11)... ties and order as documented.
        let cost = [8.0, 1.0, 5.0, 4.0, 3.0];
        let s = assign(&cost, &[0, 1, 2, 3, 4], 2);
        assert_eq!(s, vec![vec![0, 4], vec![2, 3, 1]]);
        let load = |v: &Vec<usize>| v.iter().map(|&k| cost[k]).sum::<f64>();
        assert_eq!((load(&s[0]), load(&s[1])), (11.0, 10.0));
        // Only the pending units; more ranks than units leaves some idle.
        assert_eq!(assign(&cost, &[1, 3], 3), vec![vec![3], vec![1], vec![]]);
        // One rank takes every unit, dearest first.
        assert_eq!(
            assign(&cost, &[0, 1, 2, 3, 4], 1),
            vec![vec![0, 2, 3, 4, 1]]
        );
    }

    /// Ranks in one process: channels in place of MPI.
    struct Mock {
        rank: usize,
        to: Vec<std::sync::mpsc::Sender<(usize, Vec<u8>)>>,
        rx: std::sync::mpsc::Receiver<(usize, Vec<u8>)>,
    }

    impl Link for Mock {
        fn size(&self) -> usize {
            self.to.len()
        }
        fn rank(&self) -> usize {
            self.rank
        }
        fn host(&self) -> String {
            format!("mock{}", self.rank)
        }
        fn send(&mut self, to: usize, bytes: &[u8]) -> Result<()> {
            self.to[to]
                .send((self.rank, bytes.to_vec()))
                .expect("rank alive");
            Ok(())
        }
        fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>> {
            Ok(self.rx.try_recv().ok())
        }
        fn receive_from_root(&mut self) -> Result<Vec<u8>> {
            Ok(self.rx.recv().expect("rank 0 alive").1)
        }
    }

    fn ranks(n: usize) -> Vec<Mock> {
        let (to, rxs): (Vec<_>, Vec<_>) = (0..n).map(|_| std::sync::mpsc::channel()).unzip();
        rxs.into_iter()
            .enumerate()
            .map(|(rank, rx)| Mock {
                rank,
                to: to.clone(),
                rx,
            })
            .collect()
    }

    /// Runs `list` on two mock ranks into `dir`.
    fn on_two(
        state: &Solver<SoftBond>,
        list: &[LabJob],
        dir: &Path,
        resume: bool,
    ) -> Result<Vec<LabOutcome>> {
        let mut r = ranks(2);
        let mut worker = r.pop().unwrap();
        let mut root = r.pop().unwrap();
        let scratch = dir.with_extension("scratch");
        std::thread::scope(|sc| {
            let w = sc.spawn(|| serve(&mut worker, &scratch));
            let out = lab_batch(
                &mut super::super::Quiet,
                std::slice::from_ref(state),
                list,
                dir,
                1,
                Duration::from_secs(3600),
                resume,
                Some(&mut root),
            );
            stop_workers(&mut root).unwrap();
            w.join().unwrap().unwrap();
            out
        })
    }

    #[test]
    fn two_ranks_give_the_runs_of_one_and_name_a_failed_unit_with_its_rank() {
        use crate::bench::{BrickBench, bonded_brick};
        use crate::lab::{LabParams, LabSpec};
        let state = bonded_brick(&BrickBench {
            resolution: 4.0,
            relax_cycles: 100,
            strain_rate: 0.0,
            timestep_interval: 1,
        })
        .unwrap();
        let job = |test, rate| LabJob {
            state: 0,
            spec: LabSpec::new(test, rate, None, "S0"),
            params: LabParams {
                vtk: false,
                ..LabParams::default()
            },
        };
        // Costs: ucs2 at 5/s first (rank 0), tt2 at 2/s next (rank 1), tt2 at 5/s (rank 1).
        let list = vec![
            job(LabTest::Tt2, 5.0),
            job(LabTest::Ucs2, 5.0),
            job(LabTest::Tt2, 2.0),
        ];
        assert_eq!(
            assign(
                &list
                    .iter()
                    .map(|j| expected_lab_cost(j, 100))
                    .collect::<Vec<_>>(),
                &[0, 1, 2],
                2
            ),
            vec![vec![1], vec![2, 0]]
        );
        let base = std::env::temp_dir().join(format!("bondlab-ensemble-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let (one, two) = (base.join("one"), base.join("two"));
        let serial = lab_batch(
            &mut super::super::Quiet,
            std::slice::from_ref(&state),
            &list,
            &one,
            1,
            Duration::from_secs(3600),
            false,
            None,
        )
        .unwrap();
        let spread = on_two(&state, &list, &two, false).unwrap();
        for (a, b) in serial.iter().zip(&spread) {
            assert_eq!(a.rows, b.rows, "{}", a.summary.name);
            let strip = |s: &LabSummary| {
                serde_json::to_string(&LabSummary {
                    wall_seconds: 0.0,
                    ..s.clone()
                })
                .unwrap()
            };
            assert_eq!(strip(&a.summary), strip(&b.summary));
            for f in ["history.csv", "stress_strain.svg", "stress_strain.png"] {
                let read = |d: &Path| std::fs::read(d.join(&a.summary.name).join(f)).unwrap();
                assert_eq!(read(&one), read(&two), "{} {f}", a.summary.name);
            }
        }
        // A run that fails on rank 1 is named with its rank; the others are written, and
        // a resume runs only the missing one.
        let mut bad = list.clone();
        bad[2].params.sample_strain = 1.0;
        let three = base.join("three");
        let e = on_two(&state, &bad, &three, false).unwrap_err().to_string();
        assert!(
            e.contains("rank 1 on mock1 failed 1 of its 2 unit(s): `tt2-S0-r2`")
                && e.contains("sample_strain")
                && e.contains("--resume"),
            "{e}"
        );
        let kept = three.join("ucs2-S0-r5").join("summary.json");
        assert!(kept.is_file() && three.join("tt2-S0-r5").join("summary.json").is_file());
        assert!(!three.join("tt2-S0-r2").join("summary.json").exists());
        let before = std::fs::metadata(&kept).unwrap().modified().unwrap();
        let resumed = on_two(&state, &list, &three, true).unwrap();
        assert_eq!(
            std::fs::metadata(&kept).unwrap().modified().unwrap(),
            before
        );
        for (a, b) in serial.iter().zip(&resumed) {
            assert_eq!(a.rows, b.rows, "{}", a.summary.name);
        }
        let _ = std::fs::remove_dir_all(&base);
    }
}
