//! Counts what a domain decomposition of a specimen would exchange (docs/scale-out.md): for
//! 2, 8 and 64 ranks, with slabs along the longest axis and with a recursive coordinate
//! bisection (RCB), the balls within a ghost layer of each rank's region, the contacts that
//! cross region boundaries, the bytes a rank sends per cycle, and the parallel efficiency
//! expected on two networks from a measured single-thread cycle time.
//!
//! `cargo run --release -p specimens --example ghost_layers -- [--cycles N] [--ball-step-ns NS]
//! [--checkpoint FILE.ckpt]... [--brick RES]... [--tile NX,NY,NZ]`
//!
//! Options apply to the specimens after them. `--ball-step-ns NS` takes the single-thread
//! cycle time as NS ns per ball (a figure measured on an idle machine, docs/performance.md)
//! instead of the cycle time measured here, which a machine shared with other work inflates.
//!
//! * `--checkpoint`: a saved soft-bond state, e.g. `bonded-S0.ckpt` of
//!   `bondlab run specimens/scenes/brick-A10.toml`;
//! * `--brick RES`: the bonded S0 brick `bondlab bench --brick RES` times
//!   ([`specimens::bench::bonded_brick`]);
//! * `--tile NX,NY,NZ`: the 20k benchmark packing repeated NX × NY × NZ times (5,5,2: 1M).
//!
//! The ghost layer is `w = 2·r_max + skin` (+ the proximity): the largest centre distance at
//! which a pair can enter the neighbour list before the next rebuild.
use specimens::bench::{BrickBench, bonded_brick, tile_packing};
use specimens::packing::builtin_packing;
use specimens::{ContactTemplate, Solver, SolverParams, Timestep};
use std::time::Instant;

/// Bytes a ghost ball costs per cycle: position, velocity and angular velocity (9 × f64).
const GHOST_BYTES: f64 = 72.0;
/// Networks: (name, one-way latency s, bandwidth B/s).
const NETS: [(&str, f64, f64); 2] = [
    ("HDR InfiniBand (1.5 us, 12.5 GB/s)", 1.5e-6, 12.5e9),
    ("10 GbE TCP (25 us, 1.25 GB/s)", 25e-6, 1.25e9),
];

struct Specimen {
    name: String,
    pos: Vec<[f64; 3]>,
    pairs: Vec<[usize; 2]>,
    lo: [f64; 3],
    len: [f64; 3],
    periodic: [bool; 3],
    w: f64,
    state_bytes: usize,
    /// Wall time of one cycle on one thread (s) the efficiencies use.
    cycle_s: f64,
    /// Where it comes from.
    cycle_from: String,
}

fn measure<M: contact_api::ContactModel>(
    name: String,
    mut s: Solver<M>,
    cycles: u64,
    ball_step_ns: Option<f64>,
) -> Specimen {
    let b = s.balls();
    let pos: Vec<[f64; 3]> = b.pos().iter().map(|p| [p.x, p.y, p.z]).collect();
    let rmax = b.radius().iter().copied().fold(0.0, f64::max);
    let d = s.domain();
    let (lo, len) = (d.lo(), d.lengths());
    let periodic = [d.is_periodic(0), d.is_periodic(1), d.is_periodic(2)];
    let w = 2.0 * rmax + s.skin() + s.params().proximity;
    let pairs: Vec<[usize; 2]> = s
        .contacts()
        .pairs()
        .iter()
        .map(|p| [p[0] as usize, p[1] as usize])
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let t = Instant::now();
    pool.install(|| s.cycle(cycles)).expect("cycles");
    let measured = t.elapsed().as_secs_f64() / cycles as f64;
    let (cycle_s, cycle_from) = match ball_step_ns {
        Some(ns) => (
            ns * 1e-9 * pos.len() as f64,
            format!(
                "{ns} ns per ball-step (idle machine) x balls; measured here {:.3} ms",
                1e3 * measured
            ),
        ),
        None => (measured, format!("measured here over {cycles} cycles")),
    };
    Specimen {
        name,
        pos,
        pairs,
        lo: [lo.x, lo.y, lo.z],
        len: [len.x, len.y, len.z],
        periodic,
        w,
        state_bytes: std::mem::size_of::<M>() + std::mem::size_of::<M::State>(),
        cycle_s,
        cycle_from,
    }
}

/// An axis-aligned region [lo, hi) of a rank.
type Region = ([f64; 3], [f64; 3]);

/// Recursive coordinate bisection of the balls `idx` into `parts` regions (a power of two):
/// the longest side of the box split at the median ball.
fn rcb(
    sp: &Specimen,
    idx: &mut [usize],
    bx: Region,
    parts: usize,
    out: &mut Vec<(Region, Vec<usize>)>,
) {
    if parts == 1 {
        out.push((bx, idx.to_vec()));
        return;
    }
    let (lo, hi) = bx;
    let a = (0..3)
        .max_by(|&i, &j| (hi[i] - lo[i]).total_cmp(&(hi[j] - lo[j])))
        .unwrap();
    idx.sort_by(|&i, &j| sp.pos[i][a].total_cmp(&sp.pos[j][a]).then(i.cmp(&j)));
    let m = idx.len() / 2;
    let cut = if idx.is_empty() {
        0.5 * (lo[a] + hi[a])
    } else {
        sp.pos[idx[m]][a]
    };
    let (mut h1, mut l2) = (hi, lo);
    h1[a] = cut;
    l2[a] = cut;
    let (left, right) = idx.split_at_mut(m);
    rcb(sp, left, (lo, h1), parts / 2, out);
    rcb(sp, right, (l2, hi), parts / 2, out);
}

/// Slabs of equal thickness along axis `a`.
fn slabs(sp: &Specimen, a: usize, parts: usize) -> Vec<(Region, Vec<usize>)> {
    let t = sp.len[a] / parts as f64;
    let mut out: Vec<(Region, Vec<usize>)> = (0..parts)
        .map(|k| {
            let mut lo = sp.lo;
            let mut hi = [
                sp.lo[0] + sp.len[0],
                sp.lo[1] + sp.len[1],
                sp.lo[2] + sp.len[2],
            ];
            lo[a] = sp.lo[a] + k as f64 * t;
            hi[a] = lo[a] + t;
            ((lo, hi), Vec::new())
        })
        .collect();
    for (i, p) in sp.pos.iter().enumerate() {
        let k = (((p[a] - sp.lo[a]) / t).floor() as isize).clamp(0, parts as isize - 1) as usize;
        out[k].1.push(i);
    }
    out
}

/// Distance from point `p` to region `r`, periodic axes by the minimum image.
fn dist(sp: &Specimen, p: &[f64; 3], r: &Region) -> f64 {
    let mut s = 0.0;
    for (a, &x) in p.iter().enumerate() {
        let one = |x: f64| (r.0[a] - x).max(0.0).max(x - r.1[a]);
        let mut d = one(x);
        if sp.periodic[a] {
            d = d.min(one(x - sp.len[a])).min(one(x + sp.len[a]));
        }
        s += d * d;
    }
    s.sqrt()
}

struct Row {
    owned_max: usize,
    ghosts_mean: f64,
    ghosts_max: usize,
    neighbours_max: usize,
    cut_pairs: usize,
    pairs_max: usize,
}

fn count(sp: &Specimen, parts: &[(Region, Vec<usize>)]) -> Row {
    let n = sp.pos.len();
    let mut owner = vec![0usize; n];
    for (k, (_, v)) in parts.iter().enumerate() {
        v.iter().for_each(|&i| owner[i] = k);
    }
    let mut ghosts = vec![0usize; parts.len()];
    let mut neighbours = vec![0usize; parts.len()];
    for (k, (r, _)) in parts.iter().enumerate() {
        let mut from = vec![false; parts.len()];
        for (i, p) in sp.pos.iter().enumerate() {
            if owner[i] != k && dist(sp, p, r) < sp.w {
                ghosts[k] += 1;
                from[owner[i]] = true;
            }
        }
        neighbours[k] = from.iter().filter(|&&f| f).count();
    }
    // Pairs a rank computes: those with a ball it owns (a cut pair on both of its ranks).
    let mut per = vec![0usize; parts.len()];
    let mut cut = 0;
    for &[i, j] in &sp.pairs {
        per[owner[i]] += 1;
        if owner[i] != owner[j] {
            per[owner[j]] += 1;
            cut += 1;
        }
    }
    Row {
        owned_max: parts.iter().map(|(_, v)| v.len()).max().unwrap_or(0),
        ghosts_mean: ghosts.iter().sum::<usize>() as f64 / parts.len() as f64,
        ghosts_max: ghosts.iter().copied().max().unwrap_or(0),
        neighbours_max: neighbours.iter().copied().max().unwrap_or(0),
        cut_pairs: cut,
        pairs_max: per.iter().copied().max().unwrap_or(0),
    }
}

fn report(sp: &Specimen) {
    let n = sp.pos.len();
    let c = sp.pairs.len();
    println!(
        "\n## {}: {n} balls, {c} contacts (neighbour-list pairs), cell {:.4} x {:.4} x {:.4} m, ghost layer w = {:.3e} m, one cycle on one thread T1 = {:.3} ms ({}), contact model+state {} B",
        sp.name,
        sp.len[0],
        sp.len[1],
        sp.len[2],
        sp.w,
        1e3 * sp.cycle_s,
        sp.cycle_from,
        sp.state_bytes
    );
    println!(
        "\n| cut | ranks | region thickness / w | balls per rank (max) | ghosts per rank (mean / max) | ghosts / owned | neighbour ranks (max) | cut contacts (all ranks) | contacts per rank (max, cut ones twice) | bytes sent per rank per cycle | efficiency {} | efficiency {} |",
        NETS[0].0, NETS[1].0
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let a = (0..3)
        .max_by(|&i, &j| sp.len[i].total_cmp(&sp.len[j]))
        .unwrap();
    for ranks in [2usize, 8, 64] {
        let mut idx: Vec<usize> = (0..n).collect();
        let hi = [
            sp.lo[0] + sp.len[0],
            sp.lo[1] + sp.len[1],
            sp.lo[2] + sp.len[2],
        ];
        let mut rcb_parts = Vec::new();
        rcb(sp, &mut idx, (sp.lo, hi), ranks, &mut rcb_parts);
        for (cut, parts) in [("slabs", slabs(sp, a, ranks)), ("RCB", rcb_parts)] {
            let r = count(sp, &parts);
            let thick = parts
                .iter()
                .map(|((lo, hi), _)| (0..3).map(|k| hi[k] - lo[k]).fold(f64::INFINITY, f64::min))
                .fold(f64::INFINITY, f64::min);
            let bytes = r.ghosts_max as f64 * GHOST_BYTES;
            let comp = sp.cycle_s * r.pairs_max as f64 / c.max(1) as f64;
            let eff = |lat: f64, bw: f64| {
                // Halo: one message to and from each neighbour; the reductions (servo stress,
                // measurement sphere, ratio, timestep) as one allreduce of log2(P) rounds.
                let comm =
                    r.neighbours_max as f64 * lat + bytes / bw + 2.0 * (ranks as f64).log2() * lat;
                sp.cycle_s / (ranks as f64 * (comp + comm))
            };
            println!(
                "| {cut} | {ranks} | {:.2} | {} | {:.0} / {} | {:.2} | {} | {} ({:.1} %) | {} | {:.0} | {:.0} % | {:.0} % |",
                thick / sp.w,
                r.owned_max,
                r.ghosts_mean,
                r.ghosts_max,
                r.ghosts_max as f64 / r.owned_max.max(1) as f64,
                r.neighbours_max,
                r.cut_pairs,
                100.0 * r.cut_pairs as f64 / c.max(1) as f64,
                r.pairs_max,
                bytes,
                100.0 * eff(NETS[0].1, NETS[0].2),
                100.0 * eff(NETS[1].1, NETS[1].2)
            );
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut cycles = 20u64;
    let mut ns: Option<f64> = None;
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).ok_or("a value after each option")?;
        match args[i].as_str() {
            "--cycles" => cycles = v.parse()?,
            "--ball-step-ns" => ns = Some(v.parse()?),
            "--checkpoint" => {
                let s = Solver::<models::SoftBond>::load(std::path::Path::new(v))?;
                report(&measure(format!("checkpoint {v}"), s, cycles, ns));
            }
            "--brick" => {
                let res: f64 = v.parse()?;
                let s = bonded_brick(&BrickBench::with_resolution(res))?;
                report(&measure(
                    format!("bench brick resolution {res} (S0)"),
                    s,
                    cycles,
                    ns,
                ));
            }
            "--tile" => {
                let k: Vec<usize> = v.split(',').map(str::parse).collect::<Result<_, _>>()?;
                let [nx, ny, nz] = k[..] else {
                    return Err("--tile NX,NY,NZ".into());
                };
                let mut p = builtin_packing("bench-20000.csv", 2000.0)?;
                for (axis, copies) in [(0, nx), (1, ny), (2, nz)] {
                    p = tile_packing(&p, copies, axis)?;
                }
                let mut balls = p.balls.clone();
                let order = balls.spatial_order(p.domain.lo());
                balls.permute(&order)?;
                let params = SolverParams {
                    timestep: Timestep::Fixed(specimens::bench::BENCH_DT),
                    ..Default::default()
                };
                let s = Solver::new(
                    balls,
                    p.domain.clone(),
                    ContactTemplate::new(specimens::bench::benchmark_law()),
                    params,
                )?;
                report(&measure(
                    format!("bench-20000 tiled {nx}x{ny}x{nz} (linear)"),
                    s,
                    cycles,
                    ns,
                ));
            }
            other => return Err(format!("unknown option {other}").into()),
        }
        i += 2;
    }
    Ok(())
}
