//! Timing the stepping loop: ns per contact-step on a packing or any saved state, on given
//! numbers of threads, and the process's peak memory. Used by `bondlab bench`.
//!
//! [`bench_solver`] times one copy of a state per thread count, each in a rayon pool of its
//! own, **interleaved**: a round of each copy in turn, [`Timing::rounds`] times, so that the
//! load of other processes on a shared machine (which drifts over seconds) falls on every
//! thread count alike. Each round gives ns per active contact-step from its own wall time
//! ([`BenchRound::ns_per_contact_step`]); a [`BenchResult`] reports the median and the best
//! round, and the speed-up is the ratio of the medians of one run ([`BenchResult::speed_up`]).
//!
//! * Packings (`specimens/data/*.csv`, see its README): the [`benchmark_law`] at [`BENCH_DT`], balls in Morton
//!   order, [`WARMUP`] cycles, then the timed cycles.
//! * Bonded bricks ([`bonded_brick`]): a quick stand-in for the §1.1–1.2 brick, not the full
//!   servo: placement of [`crate::genesis::distribute`] with the brick parameters at the given
//!   resolution, `relax_cycles` cycles of the linear genesis law (velocities zeroed every 100),
//!   then soft-bond S0 at every contact ([`crate::bonding::bond_variant`] with
//!   [`BondVariant::default`]), and a compressive strain rate on z so that the bonds load while
//!   timed (automatic timestep, safety 0.8).
//! * Scaling ([`tile_packing`]): a periodic packing repeated along one axis, to show the cost
//!   per step is linear in the number of balls.

use crate::bonding::{BondVariant, bond_variant};
use crate::contact::ContactTemplate;
use crate::domain::Domain;
use crate::error::{Result, SpecimenError, check_range, invalid};
use crate::genesis::{BrickParams, GenesisReport, brick_genesis, distribute, genesis_template};
use crate::packing::Packing;
use crate::solver::{RunOptions, Solver, SolverParams, Timestep};
use contact_api::ContactModel;
use models::{Linear, SoftBond};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use std::ops::ControlFlow;
use std::time::Instant;

/// The benchmark law of `specimens/data/README.md`: linear kn 1e5 N/m, ks 4e4 N/m, friction 0.5.
pub fn benchmark_law() -> Linear {
    Linear {
        kn: 1e5,
        ks: 4e4,
        fric: 0.5,
        ..Default::default()
    }
}

/// The benchmark timestep (s).
pub const BENCH_DT: f64 = 1e-6;

/// Warm-up cycles before timing, per solver (each thread count's copy warms up in its own pool).
pub const WARMUP: u64 = 100;

/// Rounds `bondlab bench` splits each interleaved timing into unless told otherwise.
pub const DEFAULT_ROUNDS: u64 = 5;

/// Most rounds one timing may be split into (see [`Timing::new`]).
pub const MAX_ROUNDS: u64 = 100;

/// How many timed steps each thread count runs, and in how many interleaved rounds.
///
/// The copies of a state, one per thread count, are cycled in turn, a round of each per turn
/// ([`bench_solver`]), so that load from other processes on a shared machine, which drifts over
/// seconds, hits every thread count alike and the ratio of their medians means something.
/// One round is the old back-to-back timing: the whole run of one thread count, then the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    steps: u64,
    rounds: u64,
}

impl Timing {
    /// `steps` timed steps per thread count (≥ 1) in `rounds` rounds, in [1, [`MAX_ROUNDS`]] and
    /// at most `steps` (each round needs a step).
    pub fn new(steps: u64, rounds: u64) -> Result<Self> {
        if steps == 0 {
            return Err(invalid("bench steps", steps, ">= 1"));
        }
        if !(1..=MAX_ROUNDS).contains(&rounds) || rounds > steps {
            return Err(invalid(
                "bench rounds",
                rounds,
                &format!("1 to {}, at most the steps", MAX_ROUNDS.min(steps)),
            ));
        }
        Ok(Timing { steps, rounds })
    }

    /// `steps` timed steps in one round (a single run).
    pub fn single(steps: u64) -> Result<Self> {
        Self::new(steps, 1)
    }

    /// Timed steps per thread count, all rounds together.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Rounds.
    pub fn rounds(&self) -> u64 {
        self.rounds
    }

    /// The steps of each round: `steps / rounds`, the first `steps % rounds` rounds one more, so
    /// they add up to [`Self::steps`].
    pub fn round_steps(&self) -> Vec<u64> {
        let (q, extra) = (self.steps / self.rounds, self.steps % self.rounds);
        (0..self.rounds).map(|k| q + u64::from(k < extra)).collect()
    }
}

/// One timed round of one solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchRound {
    /// Cycles in the round.
    pub steps: u64,
    /// Wall time of the round (s).
    pub wall: f64,
    /// Active contacts when the round started.
    pub active_start: usize,
    /// Active contacts when the round ended.
    pub active_end: usize,
}

impl BenchRound {
    /// Mean of the active contacts at the start and at the end of the round: the count changes
    /// while the balls move (a loaded brick, a relaxing packing), and the mean of the two ends
    /// follows a steady drift where either end alone would be one-sided.
    pub fn mean_active(&self) -> f64 {
        0.5 * (self.active_start + self.active_end) as f64
    }

    /// ns per active contact-step: this round's wall time over its steps times
    /// [`Self::mean_active`] (at least 1).
    pub fn ns_per_contact_step(&self) -> f64 {
        self.wall / (self.steps as f64 * self.mean_active().max(1.0)) * 1e9
    }

    /// Steps per second of this round.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.wall.max(1e-12)
    }
}

/// The median of `v`: its middle value, or the mean of the two middle ones for an even count;
/// `None` when `v` is empty. Order is [`f64::total_cmp`] (a NaN sorts last).
pub fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(s[n / 2]),
        _ => Some(0.5 * (s[n / 2 - 1] + s[n / 2])),
    }
}

/// The best (smallest) value of `v`, ignoring NaN; `None` when `v` has no number.
pub fn best(v: &[f64]) -> Option<f64> {
    v.iter()
        .copied()
        .filter(|x| !x.is_nan())
        .min_by(f64::total_cmp)
}

/// The timing of one solver on one thread count.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    /// Balls.
    pub balls: usize,
    /// Threads of the pool it ran in.
    pub threads: usize,
    /// Timed steps, all rounds together.
    pub steps: u64,
    /// Wall time of the timed steps, all rounds together (s).
    pub wall: f64,
    /// Active contacts at the end.
    pub active: usize,
    /// Contact pairs held at the end (active or inside the skin).
    pub pairs: usize,
    /// Contact-list rebuilds during the timed steps.
    pub rebuilds: u64,
    /// [`state_checksum`] at the end: equal for every thread count.
    pub checksum: u64,
    /// The rounds, in the order they ran (one for a single run).
    pub rounds: Vec<BenchRound>,
}

impl BenchResult {
    /// ns per active contact-step of each round ([`BenchRound::ns_per_contact_step`]).
    pub fn round_ns_per_contact_step(&self) -> Vec<f64> {
        self.rounds
            .iter()
            .map(BenchRound::ns_per_contact_step)
            .collect()
    }

    /// Median over the rounds of ns per active contact-step (NaN without rounds).
    pub fn median_ns_per_contact_step(&self) -> f64 {
        median(&self.round_ns_per_contact_step()).unwrap_or(f64::NAN)
    }

    /// Best (smallest) round's ns per active contact-step (NaN without rounds).
    pub fn best_ns_per_contact_step(&self) -> f64 {
        best(&self.round_ns_per_contact_step()).unwrap_or(f64::NAN)
    }

    /// ns per active contact-step over the whole timed run: the total wall time over the sum of
    /// each round's steps times its [`BenchRound::mean_active`] (the same as the median for a
    /// single run).
    pub fn mean_ns_per_contact_step(&self) -> f64 {
        let work: f64 = self
            .rounds
            .iter()
            .map(|r| r.steps as f64 * r.mean_active().max(1.0))
            .sum();
        self.wall / work.max(1.0) * 1e9
    }

    /// ns per pair-step over the whole timed run, with the pairs held at the end.
    pub fn ns_per_pair_step(&self) -> f64 {
        self.wall / (self.steps as f64 * self.pairs.max(1) as f64) * 1e9
    }

    /// Steps per second: the median over the rounds of each round's steps per second (NaN
    /// without rounds).
    pub fn steps_per_s(&self) -> f64 {
        let v: Vec<f64> = self.rounds.iter().map(BenchRound::steps_per_s).collect();
        median(&v).unwrap_or(f64::NAN)
    }

    /// Speed-up over `reference` (e.g. the 1-thread timing of the same interleaved run): the
    /// ratio of the medians of ns per active contact-step, reference over this.
    pub fn speed_up(&self, reference: &BenchResult) -> f64 {
        reference.median_ns_per_contact_step() / self.median_ns_per_contact_step()
    }

    /// The same with the best rounds: reference's best over this one's best.
    pub fn best_speed_up(&self, reference: &BenchResult) -> f64 {
        reference.best_ns_per_contact_step() / self.best_ns_per_contact_step()
    }
}

/// Times `n` cycles of `s` in the current rayon pool.
fn timed_round<M: ContactModel>(s: &mut Solver<M>, n: u64) -> Result<BenchRound> {
    let active_start = s.contacts().active_count();
    let t = Instant::now();
    s.cycle(n)?;
    let wall = t.elapsed().as_secs_f64();
    Ok(BenchRound {
        steps: n,
        wall,
        active_start,
        active_end: s.contacts().active_count(),
    })
}

/// The result of `s` after its timed `rounds`, `rebuilds_before` being its rebuild count before
/// the first.
fn result_of<M: ContactModel>(
    s: &Solver<M>,
    threads: usize,
    rounds: Vec<BenchRound>,
    rebuilds_before: u64,
) -> BenchResult {
    BenchResult {
        balls: s.balls().len(),
        threads,
        steps: rounds.iter().map(|r| r.steps).sum(),
        wall: rounds.iter().map(|r| r.wall).sum(),
        active: s.contacts().active_count(),
        pairs: s.contacts().len(),
        rebuilds: s.rebuild_count() - rebuilds_before,
        checksum: state_checksum(s),
        rounds,
    }
}

/// Warms up `s` ([`WARMUP`] cycles) and times `steps` cycles in the current rayon pool, in one
/// round.
pub fn time_solver<M: ContactModel>(s: &mut Solver<M>, steps: u64) -> Result<BenchResult> {
    s.cycle(WARMUP)?;
    let r0 = s.rebuild_count();
    let round = timed_round(s, steps)?;
    Ok(result_of(s, rayon::current_num_threads(), vec![round], r0))
}

/// FNV-1a over the bits of every ball's position, velocity and spin component: equal checksums
/// mean bit-identical states (results do not depend on the thread count).
pub fn state_checksum<M: ContactModel>(s: &Solver<M>) -> u64 {
    let b = s.balls();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for v in b.pos().iter().chain(b.vel()).chain(b.spin()) {
        for k in 0..3 {
            h = (h ^ v[k].to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// A rayon pool of `threads` threads.
fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SpecimenError::ThreadPool(e.to_string()))
}

/// Runs `f` in a pool of `threads` threads.
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    pool(threads)?.install(f)
}

/// One copy of the timed state on one thread count, with its own pool for the whole timing.
struct Lane<M: ContactModel> {
    threads: usize,
    pool: rayon::ThreadPool,
    solver: Solver<M>,
    rounds: Vec<BenchRound>,
    rebuilds_before: u64,
}

/// Times a copy of `s` on each of `threads` (a thread count per entry, each ≥ 1), interleaved:
/// every copy gets its own rayon pool, built once, and [`WARMUP`] cycles in it; then the copies
/// run in turn, one round of [`Timing::round_steps`] each per turn, in the order of `threads`.
/// Every copy runs the same steps, so their [`BenchResult::checksum`]s must agree.
///
/// All the copies are held at once, so the process's peak memory grows with the thread counts.
pub fn bench_solver<M: ContactModel>(
    s: &Solver<M>,
    threads: &[usize],
    timing: Timing,
) -> Result<Vec<BenchResult>> {
    bench_solver_owned(s.clone(), threads, timing)
}

/// [`bench_solver`] on `s` itself: the last thread count times `s`, the others copies of it,
/// so the process holds one copy fewer (the peak memory it reports is the solver's own at one
/// thread count).
pub fn bench_solver_owned<M: ContactModel>(
    s: Solver<M>,
    threads: &[usize],
    timing: Timing,
) -> Result<Vec<BenchResult>> {
    if threads.is_empty() || threads.contains(&0) {
        return Err(invalid(
            "bench thread counts",
            format!("{threads:?}"),
            "one or more counts, each >= 1",
        ));
    }
    let mut lanes = Vec::with_capacity(threads.len());
    let mut copies: Vec<(usize, Solver<M>)> = Vec::with_capacity(threads.len());
    if let Some((&last, rest)) = threads.split_last() {
        copies.extend(rest.iter().map(|&t| (t, s.clone())));
        copies.push((last, s));
    }
    for (t, mut solver) in copies {
        let pool = pool(t)?;
        pool.install(|| solver.cycle(WARMUP))?;
        let rebuilds_before = solver.rebuild_count();
        lanes.push(Lane {
            threads: t,
            pool,
            solver,
            rounds: Vec::with_capacity(timing.rounds() as usize),
            rebuilds_before,
        });
    }
    for n in timing.round_steps() {
        // The same order every turn: each round then follows the other copies' rounds (which
        // evicted its data from the caches alike), and a drift of the host's load over a turn
        // is small next to one over the whole timing.
        for lane in &mut lanes {
            let round = lane.pool.install(|| timed_round(&mut lane.solver, n))?;
            lane.rounds.push(round);
        }
    }
    Ok(lanes
        .into_iter()
        .map(|l| result_of(&l.solver, l.threads, l.rounds, l.rebuilds_before))
        .collect())
}

/// The benchmark on a packing: balls renumbered in Morton order (unless `reorder` is false),
/// the [`benchmark_law`], fixed timestep [`BENCH_DT`], timed on each of `threads` as
/// [`bench_solver`] does.
pub fn bench_packing(
    p: &Packing,
    threads: &[usize],
    timing: Timing,
    reorder: bool,
) -> Result<Vec<BenchResult>> {
    bench_packing_owned(p.clone(), threads, timing, reorder)
}

/// [`bench_packing`] on a packing it may consume: its balls become the solver's, so the peak
/// memory it reports is the solver's own, without a second copy of the balls (a 100k tile
/// holds about 30 MB of them).
pub fn bench_packing_owned(
    p: Packing,
    threads: &[usize],
    timing: Timing,
    reorder: bool,
) -> Result<Vec<BenchResult>> {
    let mut balls = p.balls;
    if reorder {
        let order = balls.spatial_order(p.domain.lo());
        balls.permute(&order)?;
    }
    let params = SolverParams {
        timestep: Timestep::Fixed(BENCH_DT),
        ..Default::default()
    };
    let domain = p.domain;
    // Built in a pool of the first count, as the timed copies run in pools of their own: the
    // initial forces are parallel and rayon's global pool need not be started for them.
    let s = in_pool(threads.first().copied().unwrap_or(1).max(1), move || {
        Solver::new(balls, domain, ContactTemplate::new(benchmark_law()), params)
    })?;
    bench_solver_owned(s, threads, timing)
}

/// Peak resident memory of this process (`VmHWM` in `/proc/self/status`), in bytes; `None`
/// where that file does not exist.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Times a saved state of a built-in model on each of `threads` as [`bench_solver`] does.
///
/// With `timestep_interval`, the state's automatic timestep is recomputed every that many
/// cycles while timed ([`Solver::set_timestep_interval`]; an error on a fixed timestep).
pub fn bench_checkpoint(
    path: &std::path::Path,
    threads: &[usize],
    timing: Timing,
    timestep_interval: Option<u32>,
) -> Result<Vec<BenchResult>> {
    bench_checkpoint_in(
        path,
        threads,
        timing,
        timestep_interval,
        &models::registry::Builtins::default(),
    )
}

/// [`bench_checkpoint`] for a state of any model of `models` (its header names it).
pub fn bench_checkpoint_in(
    path: &std::path::Path,
    threads: &[usize],
    timing: Timing,
    timestep_interval: Option<u32>,
    models: &impl models::registry::ModelSet,
) -> Result<Vec<BenchResult>> {
    crate::scene::load_state_in(path, models)?.bench(threads, timing, timestep_interval)
}

/// How [`bonded_brick`] builds its brick (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrickBench {
    /// Balls across the lateral width (docs/protocols.md §1.1 resolution; 10 is the A10 brick), in
    /// [1, 100].
    pub resolution: f64,
    /// Relaxation cycles of the linear genesis law before bonding, ≥ 1.
    pub relax_cycles: u64,
    /// Compressive strain rate on z while timed (1/s), ≥ 0 (applied as `−rate`).
    pub strain_rate: f64,
    /// Recompute interval of the automatic timestep while timed (cycles, ≥ 1; 1 = every
    /// cycle, PFC's and every scene's default), set after bonding
    /// ([`Solver::set_timestep_interval`]); the build itself recomputes every cycle.
    pub timestep_interval: u32,
}

impl BrickBench {
    /// The A10 brick: resolution 10, 500 relaxation cycles, 0.1/s.
    pub fn a10() -> Self {
        BrickBench {
            resolution: 10.0,
            relax_cycles: 500,
            strain_rate: 0.1,
            timestep_interval: 1,
        }
    }

    /// The same at another resolution.
    pub fn with_resolution(resolution: f64) -> Self {
        BrickBench {
            resolution,
            ..Self::a10()
        }
    }
}

/// A bonded soft-bond S0 brick for timing (see the module docs); deterministic (seed of
/// [`BrickParams::default`]) and independent of the thread count.
pub fn bonded_brick(b: &BrickBench) -> Result<Solver<SoftBond>> {
    check_range("brick resolution", b.resolution, 1.0, 100.0, "[1, 100]")?;
    check_range(
        "brick strain rate (1/s)",
        b.strain_rate,
        0.0,
        f64::MAX,
        "[0, inf)",
    )?;
    if b.relax_cycles == 0 {
        return Err(invalid("brick relax cycles", 0, ">= 1"));
    }
    let p = BrickParams {
        resolution: b.resolution,
        ..Default::default()
    };
    let domain = p.domain()?;
    let (rmin, rmax) = p.radii();
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut balls = distribute(&domain, p.porosity, rmin, rmax, p.density, &mut rng)?;
    let order = balls.spatial_order(domain.lo());
    balls.permute(&order)?;
    let params = SolverParams {
        damping: p.damping,
        timestep: Timestep::Auto {
            safety: p.safety,
            interval: 1,
        },
        seed: p.seed,
        ..Default::default()
    };
    let mut s = Solver::new(balls, domain, genesis_template(&p), params)?;
    s.run(
        &RunOptions {
            max_cycles: b.relax_cycles,
            calm_every: Some(p.relax_calm.max(1)),
            ratio_limit: None,
        },
        |_| ControlFlow::Continue(()),
    )?;
    let (mut s, _) = bond_variant(s, &BondVariant::default())?;
    s.domain_mut()
        .set_strain_rate(Vector3::new(0.0, 0.0, -b.strain_rate))?;
    s.set_timestep_interval(b.timestep_interval)?;
    Ok(s)
}

/// `copies` copies of the periodic packing `p` side by side along `axis` (0, 1, 2), in a
/// domain `copies` times longer on that axis: the same local structure (the packing is
/// periodic, so the seams match), `copies` times the balls.
pub fn tile_packing(p: &Packing, copies: usize, axis: usize) -> Result<Packing> {
    if !(1..=1000).contains(&copies) {
        return Err(invalid("tile copies", copies, "[1, 1000]"));
    }
    if axis > 2 {
        return Err(invalid("tile axis", axis, "0, 1 or 2"));
    }
    if !p.domain.is_periodic(axis) {
        return Err(invalid("tile axis", axis, "a periodic axis of the packing"));
    }
    let (lo, len) = (p.domain.lo(), p.domain.lengths());
    let mut hi = p.domain.hi();
    hi[axis] = lo[axis] + copies as f64 * len[axis];
    let domain = Domain::periodic(lo, hi)?;
    let src = &p.balls;
    let mut balls = crate::body::Balls::new();
    for k in 0..copies {
        let mut shift = Vector3::zeros();
        shift[axis] = k as f64 * len[axis];
        for b in 0..src.len() {
            let mass = src.mass()[b];
            let r = src.radius()[b];
            let density = mass / crate::measure::sphere_volume(r);
            let i = balls.add(src.pos()[b] + shift, r, density)?;
            // The exact mass and inertia of the source ball (the density is only a round trip).
            balls.mass_mut()[i] = mass;
            balls.inertia_mut()[i] = src.inertia()[b];
            balls.vel_mut()[i] = src.vel()[b];
            balls.spin_mut()[i] = src.spin()[b];
            balls.fixity_mut()[i] = src.fixity()[b];
        }
    }
    Ok(Packing { balls, domain })
}

/// Wall time (s) of the whole docs/protocols.md §1.1 genesis with `p` on `threads` threads, and its
/// report.
pub fn time_genesis(p: &BrickParams, threads: usize) -> Result<(f64, GenesisReport, u64)> {
    let p = *p;
    in_pool(threads, move || {
        let t = Instant::now();
        let (s, report) = brick_genesis(&p)?;
        Ok((t.elapsed().as_secs_f64(), report, s.cycle_count()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Packing {
        let domain = Domain::periodic(Vector3::zeros(), Vector3::repeat(1e-2)).unwrap();
        let mut balls = crate::body::Balls::new();
        for (k, x) in [[1e-3, 2e-3, 3e-3], [5e-3, 5e-3, 9.5e-3]]
            .iter()
            .enumerate()
        {
            let i = balls
                .add(
                    Vector3::new(x[0], x[1], x[2]),
                    1e-3 + k as f64 * 1e-4,
                    2000.0,
                )
                .unwrap();
            balls.vel_mut()[i] = Vector3::new(0.1, 0.0, k as f64);
        }
        Packing { balls, domain }
    }

    #[test]
    fn tiling_repeats_the_cell_and_keeps_the_balls() {
        let p = cube();
        let t = tile_packing(&p, 3, 2).unwrap();
        assert_eq!(t.balls.len(), 6);
        assert_eq!(t.domain.lengths().z, 3e-2);
        assert_eq!(t.domain.lengths().x, 1e-2);
        for k in 0..3 {
            for b in 0..2 {
                let i = 2 * k + b;
                let want = p.balls.pos()[b] + Vector3::new(0.0, 0.0, k as f64 * 1e-2);
                assert!((t.balls.pos()[i] - want).norm() < 1e-18);
                assert_eq!(t.balls.radius()[i], p.balls.radius()[b]);
                assert_eq!(t.balls.mass()[i], p.balls.mass()[b]);
                assert_eq!(t.balls.vel()[i], p.balls.vel()[b]);
            }
        }
        assert!(tile_packing(&p, 0, 2).is_err());
        assert!(tile_packing(&p, 2, 3).is_err());
    }

    #[test]
    fn tiled_packing_has_proportional_contacts() {
        // The seam of a periodic packing matches: 2 copies have twice the contacts.
        // Two balls at rest overlapping by 0.1 µm: they push apart slowly and stay paired;
        // both copies do the same.
        let mut p = cube();
        p.balls.pos_mut()[1] = Vector3::new(1e-3, 2e-3, 3e-3 + 2.1e-3 - 1e-7);
        p.balls.vel_mut().fill(Vector3::zeros());
        let t = Timing::single(2).unwrap();
        let one = bench_packing(&p, &[1], t, false).unwrap().remove(0);
        let two = bench_packing(&tile_packing(&p, 2, 2).unwrap(), &[1], t, false)
            .unwrap()
            .remove(0);
        assert!(one.pairs >= 1);
        assert_eq!(two.active, 2 * one.active);
        assert_eq!(two.pairs, 2 * one.pairs);
    }

    #[test]
    fn bonded_brick_is_bonded_and_loads() {
        let s = bonded_brick(&BrickBench {
            resolution: 3.0,
            relax_cycles: 50,
            strain_rate: 0.1,
            timestep_interval: 1,
        })
        .unwrap();
        let bonded = s
            .contacts()
            .models()
            .iter()
            .zip(s.contacts().states())
            .filter(|(m, st)| m.bond_status(st).is_bonded())
            .count();
        // S0 bonds every contact with gap <= 0 (g = 0), and only those.
        let touching = s
            .contacts()
            .outputs()
            .iter()
            .filter(|o| o.gap <= 0.0)
            .count();
        assert!(bonded > 0 && bonded == touching, "{bonded} vs {touching}");
        let r = bench_solver(&s, &[1], Timing::single(5).unwrap())
            .unwrap()
            .remove(0);
        assert_eq!(r.steps, 5);
        assert!(r.active > 0);
        assert!(bonded_brick(&BrickBench::with_resolution(0.5)).is_err());
        // The recompute interval applies to the timed cycles, not to the build.
        let every = |n| BrickBench {
            resolution: 3.0,
            relax_cycles: 50,
            strain_rate: 0.1,
            timestep_interval: n,
        };
        let ten = bonded_brick(&every(10)).unwrap();
        assert_eq!(
            ten.params().timestep,
            Timestep::Auto {
                safety: 0.8,
                interval: 10
            }
        );
        assert_eq!(ten.balls().pos(), s.balls().pos());
        assert_eq!(ten.timestep(), s.timestep());
        let e = bonded_brick(&every(0)).unwrap_err().to_string();
        assert!(e.contains("timestep_interval"), "{e}");
    }

    #[test]
    fn median_and_best_of_known_values() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[5.0]), Some(5.0));
        // Even counts: the mean of the two middle values.
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&[7.0, 1.0]), Some(4.0));
        assert_eq!(median(&[]), None);
        assert_eq!(best(&[3.0, 1.0, 2.0]), Some(1.0));
        assert_eq!(best(&[4.0, 1.0, 3.0, 0.5]), Some(0.5));
        assert_eq!(best(&[f64::NAN, 2.0]), Some(2.0));
        assert_eq!(best(&[]), None);
    }

    #[test]
    fn timing_splits_the_steps_and_checks_the_rounds() {
        assert_eq!(Timing::new(12, 4).unwrap().round_steps(), vec![3; 4]);
        assert_eq!(Timing::new(10, 4).unwrap().round_steps(), vec![3, 3, 2, 2]);
        assert_eq!(Timing::single(7).unwrap().round_steps(), vec![7]);
        assert_eq!(
            Timing::new(MAX_ROUNDS, MAX_ROUNDS).unwrap().rounds(),
            MAX_ROUNDS
        );
        for (steps, rounds) in [(10, 0), (1000, MAX_ROUNDS + 1), (3, 5), (0, 1)] {
            let e = Timing::new(steps, rounds).unwrap_err().to_string();
            let what = if steps == 0 {
                "bench steps"
            } else {
                "bench rounds"
            };
            assert!(e.contains(what), "{e}");
        }
        let e = Timing::new(1000, 0).unwrap_err().to_string();
        assert!(e.contains("1 to 100"), "{e}");
    }

    fn round(steps: u64, ns: f64, active: usize) -> BenchRound {
        BenchRound {
            steps,
            wall: ns * 1e-9 * steps as f64 * active as f64,
            active_start: active,
            active_end: active,
        }
    }

    fn result(threads: usize, rounds: Vec<BenchRound>) -> BenchResult {
        BenchResult {
            balls: 10,
            threads,
            steps: rounds.iter().map(|r| r.steps).sum(),
            wall: rounds.iter().map(|r| r.wall).sum(),
            active: 100,
            pairs: 120,
            rebuilds: 0,
            checksum: 0,
            rounds,
        }
    }

    #[test]
    fn rounds_give_median_best_and_speed_up() {
        // The mean of the active counts at both ends: 1 ms over 10 steps of 100 contacts.
        let r = BenchRound {
            steps: 10,
            wall: 1e-3,
            active_start: 90,
            active_end: 110,
        };
        assert!((r.ns_per_contact_step() - 1000.0).abs() < 1e-9);
        assert!((r.steps_per_s() - 1e4).abs() < 1e-6);
        let one = result(
            1,
            vec![
                round(4, 100.0, 100),
                round(4, 300.0, 100),
                round(4, 200.0, 100),
            ],
        );
        let two = result(
            2,
            vec![
                round(3, 50.0, 100),
                round(3, 120.0, 100),
                round(3, 100.0, 100),
                round(3, 80.0, 100),
            ],
        );
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs();
        assert!(close(one.median_ns_per_contact_step(), 200.0));
        assert!(close(one.best_ns_per_contact_step(), 100.0));
        assert!(close(two.median_ns_per_contact_step(), 90.0));
        assert!(close(two.best_ns_per_contact_step(), 50.0));
        assert!(close(one.mean_ns_per_contact_step(), 200.0));
        assert!(close(two.speed_up(&one), 200.0 / 90.0));
        assert!(close(two.best_speed_up(&one), 2.0));
        assert!(close(one.speed_up(&one), 1.0));
        // Steps/s from the median round: 4 steps of 100 contacts at 200 ns.
        assert!(close(one.steps_per_s(), 1e9 / (200.0 * 100.0)));
        assert!(result(1, Vec::new()).median_ns_per_contact_step().is_nan());
    }

    /// 4 × 4 × 4 balls on a 2 mm grid in a periodic 8 mm cube, radius 1.01 mm: every neighbour
    /// overlaps by 20 µm; all moving along x so the state changes every step.
    fn grid() -> Packing {
        let domain = Domain::periodic(Vector3::zeros(), Vector3::repeat(8e-3)).unwrap();
        let mut balls = crate::body::Balls::new();
        for i in 0..4 {
            for j in 0..4 {
                for k in 0..4 {
                    let c = |n: i32| 1e-3 + 2e-3 * n as f64;
                    let b = balls
                        .add(Vector3::new(c(i), c(j), c(k)), 1.01e-3, 2000.0)
                        .unwrap();
                    balls.vel_mut()[b] = Vector3::new(0.01 * (1 + i + j) as f64, 0.0, 0.0);
                }
            }
        }
        Packing { balls, domain }
    }

    #[test]
    fn interleaved_rounds_match_a_single_run() {
        let p = grid();
        let runs = bench_packing(&p, &[1, 2], Timing::new(10, 4).unwrap(), true).unwrap();
        assert_eq!(runs.len(), 2);
        for (r, t) in runs.iter().zip([1, 2]) {
            assert_eq!(r.threads, t);
            assert_eq!(r.balls, 64);
            assert!(r.active > 0);
            let steps: Vec<u64> = r.rounds.iter().map(|x| x.steps).collect();
            assert_eq!(steps, vec![3, 3, 2, 2]);
            assert_eq!(r.steps, 10);
            assert_eq!(r.wall, r.rounds.iter().map(|x| x.wall).sum::<f64>());
            // Each round starts where the previous one ended.
            for w in r.rounds.windows(2) {
                assert_eq!(w[0].active_end, w[1].active_start);
            }
            assert_eq!(r.rounds.last().unwrap().active_end, r.active);
            assert!(
                r.round_ns_per_contact_step()
                    .iter()
                    .all(|x| x.is_finite() && *x > 0.0)
            );
        }
        assert_eq!(runs[0].checksum, runs[1].checksum);
        assert_eq!(
            runs[1].speed_up(&runs[0]),
            runs[0].median_ns_per_contact_step() / runs[1].median_ns_per_contact_step()
        );
        assert_eq!(
            runs[1].best_speed_up(&runs[0]),
            runs[0].best_ns_per_contact_step() / runs[1].best_ns_per_contact_step()
        );
        // The rounds add up to the same cycles as one run of all the steps: the same state.
        let single = bench_packing(&p, &[2], Timing::single(10).unwrap(), true).unwrap();
        assert_eq!(single[0].rounds.len(), 1);
        assert_eq!(single[0].checksum, runs[0].checksum);
        // One more step is another state (the checksum sees the steps).
        let more = bench_packing(&p, &[1], Timing::single(11).unwrap(), true).unwrap();
        assert_ne!(more[0].checksum, runs[0].checksum);
        assert!(bench_packing(&p, &[], Timing::single(1).unwrap(), true).is_err());
        assert!(bench_packing(&p, &[1, 0], Timing::single(1).unwrap(), true).is_err());
    }
}
