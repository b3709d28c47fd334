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
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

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
        LabTest::Triax => triax::run(&mut s, spec, params, dir.as_deref())?,
        _ => {
            let setup = prepare(&mut s, params.gap)?;
            brick(&mut s, &setup, spec, params, dir.is_some())?
        }
    };
    let mut facts = facts;
    facts.wall_seconds = t0.elapsed().as_secs_f64();
    facts.timestep_safety_overridden = params.timestep_safety.is_some();
    facts.timestep_interval_overridden = params.timestep_interval.is_some();
    let summary = summarise(spec, &rows, &facts);
    if let Some(d) = &dir {
        output::write_run(d, spec, &rows, &summary, &snaps, params.vtk)?;
    }
    Ok(LabOutcome { summary, rows })
}

/// One run of a list: the state it starts from, the test, and its settings.
#[derive(Debug, Clone, PartialEq)]
pub struct LabJob {
    /// Index of the starting state in the `states` given to [`run_list`].
    pub state: usize,
    /// What to run.
    pub spec: LabSpec,
    /// Its settings.
    pub params: LabParams,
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
    mut done: F,
) -> Result<Vec<Result<LabOutcome>>>
where
    M: ContactModel,
    F: FnMut(usize, &Result<LabOutcome>),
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
    let (tx, rx) = mpsc::channel::<(usize, Result<LabOutcome>)>();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let (tx, next) = (tx.clone(), &next);
            scope.spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(per_run)
                    .build()
                    .map_err(|e| e.to_string());
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = list.get(k) else { break };
                    let r = match &pool {
                        Ok(p) => p.install(|| run_job(states, job, out)),
                        Err(e) => Err(SpecimenError::ThreadPool(e.clone())),
                    };
                    if tx.send((k, r)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (k, r) in rx {
            done(k, &r);
            slots[k] = Some(r);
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
) -> Result<LabOutcome> {
    match states.get(job.state) {
        Some(s) => run_test(s, &job.spec, &job.params, out),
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
