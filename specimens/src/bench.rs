//! Timing the stepping loop: ns per contact-step on a packing or any saved state, on a given
//! number of threads, and the process's peak memory. Used by `bondlab bench` and the
//! `bench_linear` example.
//!
//! * Packings (`../shared/data/*.csv`): the [`benchmark_law`] at [`BENCH_DT`], balls in Morton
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

/// The benchmark law of `../shared/data/README.md`: linear kn 1e5 N/m, ks 4e4 N/m, friction 0.5.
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

/// Warm-up cycles before timing.
pub const WARMUP: u64 = 100;

/// One timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchResult {
    /// Balls.
    pub balls: usize,
    /// Threads of the pool it ran in.
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Wall time of the timed steps (s).
    pub wall: f64,
    /// Active contacts at the end.
    pub active: usize,
    /// Contact pairs held (active or inside the skin).
    pub pairs: usize,
    /// Contact-list rebuilds during the timed steps.
    pub rebuilds: u64,
    /// [`state_checksum`] at the end: equal for every thread count.
    pub checksum: u64,
}

impl BenchResult {
    /// ns per active contact-step.
    pub fn ns_per_contact_step(&self) -> f64 {
        self.wall / (self.steps as f64 * self.active.max(1) as f64) * 1e9
    }
    /// ns per pair-step.
    pub fn ns_per_pair_step(&self) -> f64 {
        self.wall / (self.steps as f64 * self.pairs.max(1) as f64) * 1e9
    }
    /// Steps per second.
    pub fn steps_per_s(&self) -> f64 {
        self.steps as f64 / self.wall.max(1e-12)
    }
}

/// Warms up `s` ([`WARMUP`] cycles) and times `steps` cycles in the current rayon pool.
pub fn time_solver<M: ContactModel>(s: &mut Solver<M>, steps: u64) -> Result<BenchResult> {
    s.cycle(WARMUP)?;
    let r0 = s.rebuild_count();
    let t = Instant::now();
    s.cycle(steps)?;
    let wall = t.elapsed().as_secs_f64();
    Ok(BenchResult {
        balls: s.balls().len(),
        threads: rayon::current_num_threads(),
        steps,
        wall,
        active: s.contacts().active_count(),
        pairs: s.contacts().len(),
        rebuilds: s.rebuild_count() - r0,
        checksum: state_checksum(s),
    })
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

/// Runs `f` in a pool of `threads` threads.
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SpecimenError::ThreadPool(e.to_string()))?
        .install(f)
}

/// The benchmark on a packing: balls renumbered in Morton order (unless `reorder` is false),
/// the [`benchmark_law`], fixed timestep [`BENCH_DT`], timed on `threads` threads.
pub fn bench_packing(
    p: &Packing,
    steps: u64,
    threads: usize,
    reorder: bool,
) -> Result<BenchResult> {
    let mut balls = p.balls.clone();
    if reorder {
        let order = balls.spatial_order(p.domain.lo());
        balls.permute(&order)?;
    }
    let domain = p.domain.clone();
    in_pool(threads, move || {
        let params = SolverParams {
            timestep: Timestep::Fixed(BENCH_DT),
            ..Default::default()
        };
        let mut s = Solver::new(balls, domain, ContactTemplate::new(benchmark_law()), params)?;
        time_solver(&mut s, steps)
    })
}

/// Peak resident memory of this process (`VmHWM` in `/proc/self/status`), in bytes; `None`
/// where that file does not exist.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Times `steps` cycles of a saved state (any model a scene writes) on `threads` threads.
pub fn bench_checkpoint(path: &std::path::Path, steps: u64, threads: usize) -> Result<BenchResult> {
    let state = crate::scene::load_state(path)?;
    in_pool(threads, move || match state {
        crate::scene::AnyState::Linear(mut s) => time_solver(s.as_mut(), steps),
        crate::scene::AnyState::SoftBond(mut s) => time_solver(s.as_mut(), steps),
    })
}

/// How [`bonded_brick`] builds its brick (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrickBench {
    /// Balls across the lateral width (protocols.md §1.1 resolution; 10 is the A10 brick), in
    /// [1, 100].
    pub resolution: f64,
    /// Relaxation cycles of the linear genesis law before bonding, ≥ 1.
    pub relax_cycles: u64,
    /// Compressive strain rate on z while timed (1/s), ≥ 0 (applied as `−rate`).
    pub strain_rate: f64,
}

impl BrickBench {
    /// The A10 brick: resolution 10, 500 relaxation cycles, 0.1/s.
    pub fn a10() -> Self {
        BrickBench {
            resolution: 10.0,
            relax_cycles: 500,
            strain_rate: 0.1,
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
    Ok(s)
}

/// Times `steps` cycles of a copy of `s` on `threads` threads (after [`WARMUP`] cycles).
pub fn bench_solver<M: ContactModel>(
    s: &Solver<M>,
    steps: u64,
    threads: usize,
) -> Result<BenchResult> {
    let mut s = s.clone();
    in_pool(threads, move || time_solver(&mut s, steps))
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

/// Wall time (s) of the whole protocols.md §1.1 genesis with `p` on `threads` threads, and its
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
        let one = bench_packing(&p, 2, 1, false).unwrap();
        let two = bench_packing(&tile_packing(&p, 2, 2).unwrap(), 2, 1, false).unwrap();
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
        let r = bench_solver(&s, 5, 1).unwrap();
        assert_eq!(r.steps, 5);
        assert!(r.active > 0);
        assert!(bonded_brick(&BrickBench::with_resolution(0.5)).is_err());
    }
}
