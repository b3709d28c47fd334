//! The loading stage of a lab test: boundary conditions, cycling with histories, the §1.4
//! stop conditions and safety caps, and the start/peak/end snapshots.

use super::output::{self, Snapshot};
use super::platens::{self, Platens};
use super::record::{LabRow, LabSummary, RunFacts, summarise};
use super::setup::{BrickSetup, prepare};
use super::{LabParams, LabSpec, LabTest, StopReason, triax};
use crate::body::Fixity;
use crate::error::{Result, SpecimenError};
use crate::solver::{RunOptions, Solver};
use contact_api::{ContactModel, Events};
use nalgebra::Vector3;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, mpsc};
use std::time::{Duration, Instant};

/// The result of a lab run.
#[derive(Debug, Clone)]
pub struct LabOutcome {
    /// The summary (also `summary.json`).
    pub summary: LabSummary,
    /// The history samples (also `history.csv`).
    pub rows: Vec<LabRow>,
}

/// Runs `spec` on a copy of `bonded` (docs/protocols.md §1.3–1.4). With `out`, writes
/// `out/<spec.name>/` ([`super::output`]); the outcome is the same with or without it.
pub fn run_test<M: ContactModel>(
    bonded: &Solver<M>,
    spec: &LabSpec,
    params: &LabParams,
    out: Option<&Path>,
) -> Result<LabOutcome> {
    run_test_live(bonded, spec, params, out, None)
}

/// [`run_test`], telling `live` how far it is as it goes (for [`run_list_watched`]).
fn run_test_live<M: ContactModel>(
    bonded: &Solver<M>,
    spec: &LabSpec,
    params: &LabParams,
    out: Option<&Path>,
    live: Option<&Live>,
) -> Result<LabOutcome> {
    spec.validate()?;
    params.validate()?;
    let t0 = Instant::now();
    let dir = out.map(|o| o.join(&spec.name));
    if let Some(d) = &dir {
        output::ensure_dir(d)?;
    }
    let mut s = bonded.clone();
    if let Some(f) = params.timestep_safety {
        // Before the set-up, whose timestep recompute then already uses it.
        s.set_timestep_safety(f)?;
    }
    if let Some(n) = params.timestep_interval {
        s.set_timestep_interval(n)?;
    }
    let (rows, facts, snaps) = match spec.test {
        LabTest::Triax => triax::run(&mut s, spec, params, dir.as_deref(), live)?,
        _ => {
            let setup = prepare(&mut s, params.gap)?;
            brick(&mut s, &setup, spec, params, dir.is_some(), live)?
        }
    };
    let mut facts = facts;
    facts.wall_seconds = crate::wall_seconds(t0);
    facts.timestep_safety_overridden = params.timestep_safety.is_some();
    facts.timestep_interval_overridden = params.timestep_interval.is_some();
    facts.energy = s.energy_balance();
    let summary = summarise(spec, &rows, &facts);
    if let Some(d) = &dir {
        let sign = output::FigureSign::of(params.compression_positive);
        output::write_run(d, spec, &rows, &summary, &snaps, params.vtk, sign)?;
    }
    Ok(LabOutcome { summary, rows })
}

/// One run of a list: the state it starts from, the test, and its settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LabJob {
    /// Index of the starting state in the `states` given to [`run_list`].
    pub state: usize,
    /// What to run.
    pub spec: LabSpec,
    /// Its settings.
    pub params: LabParams,
}

/// What a lab run is doing, as a heartbeat line tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LiveStage {
    /// Copying the state and installing the loading (boundary balls, platens).
    Starting,
    /// `triax` stage 1: the servo brings the cell to the confinement.
    Confining,
    /// The loading stage, sampled every few cycles.
    Loading,
}

/// How far a lab run still going has got ([`run_list_watched`]'s heartbeat).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveStatus {
    /// What it is doing.
    pub stage: LiveStage,
    /// Cycles done so far, every stage together.
    pub cycles: u64,
    /// Axial strain e_zz at the last sample (-, extension positive).
    pub strain_zz: f64,
    /// Axial stress σ_zz at the last sample (Pa, tension positive).
    pub stress_zz_pa: f64,
    /// The extreme σ_zz so far in the loading direction (Pa, tension positive): the peak
    /// the post-peak stop condition measures against.
    pub peak_zz_pa: f64,
    /// Wall time since the run started (s).
    pub elapsed_s: f64,
}

/// A run's [`LiveStatus`], written by the run and read by the heartbeat; empty while the run
/// has not started or has ended.
#[derive(Debug, Default)]
pub(crate) struct Live(Mutex<Option<(Instant, LiveStatus)>>, AtomicBool);

impl Live {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<(Instant, LiveStatus)>> {
        // A run that panicked mid-update leaves a status that is still worth printing.
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn start(&self) {
        *self.lock() = Some((
            Instant::now(),
            LiveStatus {
                stage: LiveStage::Starting,
                cycles: 0,
                strain_zz: 0.0,
                stress_zz_pa: 0.0,
                peak_zz_pa: 0.0,
                elapsed_s: 0.0,
            },
        ));
    }

    /// Applies `f` to the status of a started run.
    pub(crate) fn update(&self, f: impl FnOnce(&mut LiveStatus)) {
        if let Some((_, st)) = self.lock().as_mut() {
            f(st);
        }
    }

    fn finish(&self) {
        *self.lock() = None;
    }

    /// Whether the list was asked to stop ([`run_list_stoppable`]): the run ends at its next
    /// check with [`SpecimenError::Stopped`].
    pub(crate) fn stop_requested(&self) -> bool {
        self.1.load(Ordering::Relaxed)
    }

    fn request_stop(&self) {
        self.1.store(true, Ordering::Relaxed);
    }

    fn status(&self) -> Option<LiveStatus> {
        self.lock().map(|(t0, st)| LiveStatus {
            elapsed_s: t0.elapsed().as_secs_f64(),
            ..st
        })
    }
}

/// A run of a list still going, as the heartbeat of [`run_list_watched`] gets it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Running {
    /// Its index in the list.
    pub index: usize,
    /// How far it has got.
    pub status: LiveStatus,
}

/// The heartbeat line of a run still going: name, cycles, elapsed wall time, and how far it is
/// from its stop condition: the last e_zz and σ_zz (MPa, tension positive), the peak so far
/// and the |σ_zz| below which the post-peak condition stops it once armed (|e_zz| ≥
/// [`LabParams::arm_strain`]), and for `triax` the axial strain at which it stops.
pub fn heartbeat_line(job: &LabJob, st: &LiveStatus) -> String {
    let head = format!(
        "  ... {} still going: {} cycles, {:.1} s",
        job.spec.name, st.cycles, st.elapsed_s
    );
    match st.stage {
        LiveStage::Starting => format!("{head}, setting up"),
        LiveStage::Confining => format!(
            "{head}, confining to p = {:.4} MPa",
            job.spec.confinement.unwrap_or(f64::NAN) / 1e6
        ),
        LiveStage::Loading => {
            let frac = job.spec.test.stop_fraction();
            let armed = if st.strain_zz.abs() >= job.params.arm_strain {
                "armed".to_string()
            } else {
                format!("armed at |e_zz| {:e}", job.params.arm_strain)
            };
            let cap = if job.spec.test == LabTest::Triax {
                format!(", or at |e_zz| {:e}", job.params.triax_strain)
            } else {
                String::new()
            };
            format!(
                "{head}, e_zz {:.3e}, szz {:.3} MPa, peak {:.3} MPa; stops when |szz| < {:.3} MPa ({:.0} % of the peak, {armed}){cap}",
                st.strain_zz,
                st.stress_zz_pa / 1e6,
                st.peak_zz_pa / 1e6,
                frac * st.peak_zz_pa.abs() / 1e6,
                100.0 * frac
            )
        }
    }
}

/// Most concurrent runs [`run_list`] accepts.
pub const MAX_JOBS: usize = 1024;

/// The default number of concurrent runs: the thread count of the current rayon pool (the
/// number of cores, unless called inside `ThreadPool::install`).
pub fn default_jobs() -> usize {
    rayon::current_num_threads()
}

/// Runs every job of `list` on a copy of its state, up to `jobs` at a time (`jobs` in
/// [1, [`MAX_JOBS`]], an error otherwise). The runs are independent (each starts from its own
/// copy of a restored state), so they run concurrently: `min(jobs, list.len())` worker threads
/// take the jobs in list order (put the heavy ones first), each running its solver in its own
/// rayon pool of `max(1, T / workers)` threads, T the thread count of the calling pool. Every
/// run's rows and summary (wall time aside) are bit-identical to running it alone on any
/// thread count (the solver's sums are in a fixed order).
///
/// `done(index, result)` is called on the calling thread as each run finishes (in finishing
/// order, e.g. for one progress line per run). The results come back in the order of `list`.
pub fn run_list<M, F>(
    states: &[Solver<M>],
    list: &[LabJob],
    out: Option<&Path>,
    jobs: usize,
    done: F,
) -> Result<Vec<Result<LabOutcome>>>
where
    M: ContactModel,
    F: FnMut(usize, &Result<LabOutcome>),
{
    run_list_watched(
        states,
        list,
        out,
        jobs,
        done,
        None::<(Duration, fn(&[Running]))>,
    )
}

/// [`run_list`] with a heartbeat: with `heartbeat = Some((every, beat))`, `beat` is called on
/// the calling thread every `every` (at most that often) with the runs still going, started
/// and not yet reported to `done`, in list order (not called when none is going), so a long
/// list written to a file says how far it is between finished runs ([`heartbeat_line`]).
/// The runs and their results are the same with or without it.
pub fn run_list_watched<M, F, H>(
    states: &[Solver<M>],
    list: &[LabJob],
    out: Option<&Path>,
    jobs: usize,
    done: F,
    heartbeat: Option<(Duration, H)>,
) -> Result<Vec<Result<LabOutcome>>>
where
    M: ContactModel,
    F: FnMut(usize, &Result<LabOutcome>),
    H: FnMut(&[Running]),
{
    run_list_stoppable(
        states,
        list,
        out,
        jobs,
        done,
        heartbeat,
        None::<fn() -> bool>,
    )
}

/// How often [`run_list_stoppable`] asks whether to stop.
pub const STOP_POLL: Duration = Duration::from_millis(100);

/// [`run_list_watched`] that can be stopped: `stop()` is called on the calling thread every
/// [`STOP_POLL`]; once it returns true, every run still going ends at its next history
/// sample (or confinement-servo status update), and runs not yet started do not start. Their
/// results are [`SpecimenError::Stopped`] and they write no `summary.json` (so a `resume`
/// runs them again from the start, with the same bits as an uninterrupted run); runs already
/// finished keep their results and files. A run that is never stopped is the same as with
/// [`run_list_watched`], bit for bit (the check only reads a flag).
pub fn run_list_stoppable<M, F, H, S>(
    states: &[Solver<M>],
    list: &[LabJob],
    out: Option<&Path>,
    jobs: usize,
    mut done: F,
    heartbeat: Option<(Duration, H)>,
    mut stop: Option<S>,
) -> Result<Vec<Result<LabOutcome>>>
where
    M: ContactModel,
    F: FnMut(usize, &Result<LabOutcome>),
    H: FnMut(&[Running]),
    S: FnMut() -> bool,
{
    if !(1..=MAX_JOBS).contains(&jobs) {
        return Err(crate::error::invalid(
            "lab jobs",
            jobs,
            &format!("[1, {MAX_JOBS}]"),
        ));
    }
    let workers = jobs.min(list.len()).max(1);
    let per_run = (rayon::current_num_threads() / workers).max(1);
    let next = AtomicUsize::new(0);
    let mut slots: Vec<Option<Result<LabOutcome>>> = (0..list.len()).map(|_| None).collect();
    let live: Vec<Live> = (0..list.len()).map(|_| Live::default()).collect();
    let (tx, rx) = mpsc::channel::<(usize, Result<LabOutcome>)>();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let (tx, next, live) = (tx.clone(), &next, &live);
            scope.spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(per_run)
                    .build()
                    .map_err(|e| e.to_string());
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = list.get(k) else { break };
                    if live[k].stop_requested() {
                        if tx.send((k, Err(SpecimenError::Stopped))).is_err() {
                            break;
                        }
                        continue;
                    }
                    live[k].start();
                    let r = match &pool {
                        Ok(p) => p.install(|| run_job(states, job, out, &live[k])),
                        Err(e) => Err(SpecimenError::ThreadPool(e.clone())),
                    };
                    live[k].finish();
                    if tx.send((k, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut heartbeat = heartbeat;
        let mut next_beat = heartbeat.as_ref().map(|(every, _)| Instant::now() + *every);
        let mut next_poll = stop.as_ref().map(|_| Instant::now() + STOP_POLL);
        loop {
            let wake = match (next_beat, next_poll) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            let got = match wake {
                None => rx.recv().map_err(|_| mpsc::RecvTimeoutError::Disconnected),
                Some(t) => rx.recv_timeout(t.saturating_duration_since(Instant::now())),
            };
            if let (Some(t), Some(ask)) = (next_poll, stop.as_mut())
                && Instant::now() >= t
            {
                if ask() {
                    for l in &live {
                        l.request_stop();
                    }
                    // Asked once: the runs now end by themselves.
                    next_poll = None;
                } else {
                    next_poll = Some(Instant::now() + STOP_POLL);
                }
            }
            match got {
                Ok((k, r)) => {
                    done(k, &r);
                    slots[k] = Some(r);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if next_beat.is_none_or(|t| Instant::now() < t) {
                        continue;
                    }
                    if let Some((every, beat)) = heartbeat.as_mut() {
                        let running: Vec<Running> = live
                            .iter()
                            .enumerate()
                            .filter(|(k, _)| slots[*k].is_none())
                            .filter_map(|(index, l)| {
                                l.status().map(|status| Running { index, status })
                            })
                            .collect();
                        if !running.is_empty() {
                            beat(&running);
                        }
                        next_beat = Some(Instant::now() + *every);
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    Ok(slots
        .into_iter()
        .map(|r| r.expect("every job sends its result before its worker ends"))
        .collect())
}

fn run_job<M: ContactModel>(
    states: &[Solver<M>],
    job: &LabJob,
    out: Option<&Path>,
    live: &Live,
) -> Result<LabOutcome> {
    match states.get(job.state) {
        Some(s) => run_test_live(s, &job.spec, &job.params, out, Some(live)),
        None => Err(crate::error::invalid(
            "lab state index",
            job.state,
            &format!("< {}", states.len()),
        )),
    }
}

/// Which way the peak goes and when the post-peak condition holds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PeakWatch {
    tension: bool,
    fraction: f64,
    /// The extreme so far (max for tension, min for compression); 0 at the start.
    pub(crate) extreme: f64,
    /// |extreme| at the last peak snapshot.
    captured: f64,
}

impl PeakWatch {
    pub(crate) fn new(test: LabTest) -> Self {
        PeakWatch {
            tension: test.is_tension(),
            fraction: test.stop_fraction(),
            extreme: 0.0,
            captured: 0.0,
        }
    }

    /// Takes a sample of σ_zz; returns whether it is a new extreme worth a peak snapshot
    /// (at least 2 % beyond the last one, so a snapshot costs at most ~50 clones per run and
    /// the kept one is within 2 % of the peak stress).
    pub(crate) fn sample(&mut self, v: f64) -> bool {
        let better = if self.tension {
            v > self.extreme
        } else {
            v < self.extreme
        };
        if !better {
            return false;
        }
        self.extreme = v;
        if v.abs() >= 1.02 * self.captured {
            self.captured = v.abs();
            true
        } else {
            false
        }
    }

    /// The §1.4 post-peak condition on the current value `v`.
    pub(crate) fn past_peak(&self, v: f64) -> bool {
        if self.tension {
            self.extreme > 0.0 && v < self.fraction * self.extreme
        } else {
            self.extreme < 0.0 && v > self.fraction * self.extreme
        }
    }
}

/// Accumulates bond breakages from the events of the last cycle (broken contacts that
/// separate are later dropped from the contact list, so statuses would undercount). With a
/// zone ([`BreakCount::zoned`]) it also sorts them by where they are along z.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BreakCount {
    pub(crate) tension: usize,
    pub(crate) shear: usize,
    /// Breaks in the end quarters, `|z − centre| > ¼·Lz0`.
    pub(crate) ends: usize,
    /// Breaks in the middle half, `|z − centre| ≤ ¼·Lz0`.
    pub(crate) middle: usize,
    /// `[centre z, Lz0]` (m) of the zones; `None`: no zones (triax).
    zone: Option<[f64; 2]>,
}

impl BreakCount {
    /// A count that also sorts the breaks into the end quarters and the middle half of a
    /// specimen of height `lz0` (m) about `centre_z` (m), by the z of the contact's middle
    /// (halfway along the branch from ball 1).
    pub(crate) fn zoned(centre_z: f64, lz0: f64) -> Self {
        BreakCount {
            zone: Some([centre_z, lz0]),
            ..Default::default()
        }
    }

    pub(crate) fn add<M: ContactModel>(&mut self, s: &Solver<M>) {
        let pos = s.balls().pos();
        let pairs = s.contacts().pairs();
        for (p, o) in pairs.iter().zip(s.contacts().outputs()) {
            let t = o.events.contains(Events::BOND_BROKE_TENSION);
            let sh = o.events.contains(Events::BOND_BROKE_SHEAR);
            if !(t || sh) {
                continue;
            }
            self.tension += usize::from(t);
            self.shear += usize::from(sh);
            if let Some([cz, lz]) = self.zone {
                let z = pos[p[0] as usize].z + 0.5 * o.branch.z;
                if in_end_quarters(z, cz, lz) {
                    self.ends += 1;
                } else {
                    self.middle += 1;
                }
            }
        }
    }
}

/// True when `z` (m) lies in an end quarter of a specimen of height `lz0` (m) about
/// `centre_z` (m): `|z − centre| > ¼·Lz0` (the middle half, boundaries included, is false).
pub(crate) fn in_end_quarters(z: f64, centre_z: f64, lz0: f64) -> bool {
    (z - centre_z).abs() > 0.25 * lz0
}

/// Cycles between samples for a strain increment `sample_strain` at rate `rate`.
pub(crate) fn sample_every(sample_strain: f64, rate: f64, dt: f64) -> u64 {
    ((sample_strain / (rate * dt)).round() as u64).max(1)
}

type Staged = (Vec<LabRow>, RunFacts, Vec<Snapshot>);

/// `tt`, `tt2`, `ucs`, `ucs2` on a prepared free brick.
fn brick<M: ContactModel>(
    s: &mut Solver<M>,
    setup: &BrickSetup,
    spec: &LabSpec,
    params: &LabParams,
    snapshots: bool,
    live: Option<&Live>,
) -> Result<Staged> {
    let rate = spec.rate;
    let test = spec.test;
    let mut plates: Option<Platens> = None;
    match test {
        LabTest::Tt => {
            // Grips: velocity and spin fixed; the two ends move apart at ½·ε̇·Lz0 each.
            let v = 0.5 * rate * setup.gauge_lengths.z;
            for (list, vz) in [(&setup.top, v), (&setup.bottom, -v)] {
                for &b in list.iter() {
                    let f = s.balls().fixity()[b];
                    s.balls_mut().fixity_mut()[b] = f.union(Fixity::ALL);
                    s.balls_mut().vel_mut()[b] = Vector3::new(0.0, 0.0, vz);
                    s.balls_mut().spin_mut()[b] = Vector3::zeros();
                }
            }
        }
        LabTest::Tt2 | LabTest::Ucs2 => {
            // z-velocity fixed: it follows the affine field of the domain strain rate.
            let sign = if test == LabTest::Tt2 { 1.0 } else { -1.0 };
            for &b in setup.top.iter().chain(&setup.bottom) {
                let f = s.balls().fixity()[b];
                s.balls_mut().fixity_mut()[b] = f.union(Fixity::velocity_axis(2));
            }
            s.domain_mut()
                .set_strain_rate(Vector3::new(0.0, 0.0, sign * rate))?;
            let c = s.domain().centre();
            for &b in setup.top.iter().chain(&setup.bottom) {
                let z = s.balls().pos()[b].z;
                s.balls_mut().vel_mut()[b].z = sign * rate * (z - c.z);
            }
        }
        LabTest::Ucs => {
            // The boundary balls stay free: the platens load the ends.
            plates = Some(platens::install(
                s,
                setup,
                rate,
                params.seating,
                params.platen_friction,
                [params.platen_bmul, params.platen_tmul],
            )?);
        }
        LabTest::Triax => unreachable!("triax has its own stage"),
    }
    let bonds_total = setup.bonds;
    let timestep = s.timestep();
    let every = sample_every(params.sample_strain, rate, timestep);
    let centre = setup.sphere_centre;
    let radius = setup.sphere_radius;
    let measure = |s: &Solver<M>, cycle: u64, br: &BreakCount| -> Result<LabRow> {
        let (st, _) = s.sphere_stress(centre, radius)?;
        let mut e = setup.strains(s.balls().pos());
        if let Some(p) = &plates {
            e.z = p.strain(s);
        }
        Ok(LabRow {
            cycle,
            strain: [e.x, e.y, e.z],
            stress: [st[(0, 0)], st[(1, 1)], st[(2, 2)]],
            broken_tension: br.tension,
            broken_shear: br.shear,
            broken_ends: br.ends,
        })
    };
    let mut snaps = Vec::new();
    if snapshots {
        snaps.push(Snapshot::of("start", s));
    }
    let mut rows = Vec::with_capacity(4096);
    rows.push(measure(s, 0, &BreakCount::default())?);
    let mut watch = PeakWatch::new(test);
    let mut peak: Option<Solver<M>> = None;
    let mut breaks = BreakCount::zoned(centre.z, setup.cell_lengths.z);
    let mut stop: Option<StopReason> = None;
    let mut err: Option<SpecimenError> = None;
    if params.energies {
        s.set_energies(true);
    }
    let start = s.cycle_count();
    let report = s.run(
        &RunOptions {
            max_cycles: params.max_cycles,
            ..Default::default()
        },
        |s| {
            breaks.add(s);
            let c = s.cycle_count() - start;
            if !c.is_multiple_of(every) {
                return ControlFlow::Continue(());
            }
            let row = match measure(s, c, &breaks) {
                Ok(r) => r,
                Err(e) => {
                    err = Some(e);
                    return ControlFlow::Break(());
                }
            };
            let v = row.stress[2];
            let ez = row.strain[2];
            rows.push(row);
            if watch.sample(v) && snapshots {
                peak = Some(s.clone());
            }
            if let Some(l) = live {
                l.update(|st| {
                    *st = LiveStatus {
                        stage: LiveStage::Loading,
                        cycles: c,
                        strain_zz: ez,
                        stress_zz_pa: v,
                        peak_zz_pa: watch.extreme,
                        ..*st
                    }
                });
                // One atomic load per history sample: the stop request of the list.
                if l.stop_requested() {
                    err = Some(SpecimenError::Stopped);
                    return ControlFlow::Break(());
                }
            }
            if ez.abs() >= params.arm_strain && watch.past_peak(v) {
                stop = Some(StopReason::PostPeak);
            } else if ez.abs() > params.max_strain {
                stop = Some(StopReason::NotReached(format!(
                    "|e_zz| passed the safety cap {:e}",
                    params.max_strain
                )));
            }
            if stop.is_some() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )?;
    if let Some(e) = err {
        return Err(e);
    }
    let stop = stop.unwrap_or_else(|| {
        StopReason::NotReached(format!(
            "{} cycles (the safety cap) done first",
            report.cycles
        ))
    });
    if snapshots {
        if let Some(p) = &peak {
            snaps.push(Snapshot::of("peak", p));
        }
        snaps.push(Snapshot::of("end", s));
    }
    let facts = RunFacts {
        bonds_total,
        cycles: report.cycles,
        servo_cycles: None,
        wall_seconds: 0.0,
        balls: s.balls().len(),
        stop,
        modulus_strain: params.modulus_strain,
        broken_zones: Some([breaks.ends, breaks.middle]),
        platen_friction: plates.map(|p| p.friction),
        timestep_s: timestep,
        timestep_safety: super::record::auto_safety(s),
        timestep_interval: super::record::auto_interval(s),
        // Set by `run_test`, which knows the parameters.
        timestep_safety_overridden: false,
        timestep_interval_overridden: false,
        energy: None,
    };
    Ok((rows, facts, snaps))
}

#[cfg(test)]
mod tests {
    use super::in_end_quarters;

    #[test]
    fn end_quarters_are_beyond_a_quarter_height_from_the_centre() {
        // Height 4 about z = 1: the middle half is [0, 2], the end quarters [-1, 0) and (2, 3].
        for (z, end) in [
            (1.0, false),
            (0.0, false),
            (2.0, false),
            (-0.01, true),
            (2.01, true),
            (-1.0, true),
            (3.0, true),
        ] {
            assert_eq!(in_end_quarters(z, 1.0, 4.0), end, "z = {z}");
        }
    }
}
