//! Random sequential addition (RSA) of non-overlapping balls in a box, with a cell grid and a
//! voxel list that targets the space still free, so that the packing gets close to saturation
//! ("as many as fit") in seconds.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::error::{GeoResult, GeometryError, check_box, positive};
use super::rng::SplitMix64;

/// A ball: a Laguerre site with weight `radius²`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Site {
    /// Centre (m).
    pub centre: Point3<f64>,
    /// Radius (m), > 0.
    pub radius: f64,
}

/// Options of [`random_packing`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PackingOptions {
    /// Box lower corner (m).
    pub min: Point3<f64>,
    /// Box upper corner (m).
    pub max: Point3<f64>,
    /// Smallest radius (m).
    pub r_min: f64,
    /// Largest radius (m); radii are uniform in `[r_min, r_max]`.
    pub r_max: f64,
    /// Cap on the number of balls.
    pub max_balls: usize,
    /// Cap on the number of placement attempts in all (both phases).
    pub max_attempts: usize,
    /// Each phase ends after this many consecutive failed attempts.
    pub max_consecutive_failures: usize,
    /// Run the second, voxel-targeted phase (see [`random_packing`]).
    pub saturate: bool,
    /// RNG seed.
    pub seed: u64,
}

impl PackingOptions {
    /// docs/protocols.md §3 defaults for a box: radii 0.5–0.6, at most 1e5 balls, at most 4e6
    /// attempts, phases ending after 1e5 consecutive failures, saturation phase on.
    pub fn protocol(min: Point3<f64>, max: Point3<f64>, seed: u64) -> Self {
        PackingOptions {
            min,
            max,
            r_min: 0.5,
            r_max: 0.6,
            max_balls: 100_000,
            max_attempts: 4_000_000,
            max_consecutive_failures: 100_000,
            saturate: true,
            seed,
        }
    }
}

/// With `saturate`, phase 1 of [`random_packing`] ends after this many failures in a row.
pub const PHASE1_FAILURES: usize = 2_000;

/// Largest number of voxels of the saturation phase (the voxel size grows to respect it).
const MAX_VOXELS: usize = 20_000_000;

struct Packer<'a> {
    opts: &'a PackingOptions,
    cell: f64,
    dims: [usize; 3],
    grid: Vec<Vec<u32>>,
    sites: Vec<Site>,
}

impl Packer<'_> {
    fn cell_of(&self, p: &Point3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.opts.min[a]) / self.cell) as usize).min(self.dims[a] - 1))
    }

    fn fits(&self, c: &Point3<f64>, r: f64) -> bool {
        if (0..3).any(|a| c[a] - r < self.opts.min[a] || c[a] + r > self.opts.max[a]) {
            return false;
        }
        let ci = self.cell_of(c);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let q = [ci[0] as i64 + dx, ci[1] as i64 + dy, ci[2] as i64 + dz];
                    if (0..3).any(|a| q[a] < 0 || q[a] >= self.dims[a] as i64) {
                        continue;
                    }
                    let idx = q[0] as usize
                        + self.dims[0] * (q[1] as usize + self.dims[1] * q[2] as usize);
                    for &s in &self.grid[idx] {
                        let o = &self.sites[s as usize];
                        let rr = o.radius + r;
                        if (o.centre - c).norm_squared() < rr * rr {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }

    fn insert(&mut self, c: Point3<f64>, r: f64) {
        let ci = self.cell_of(&c);
        let idx = ci[0] + self.dims[0] * (ci[1] + self.dims[1] * ci[2]);
        self.grid[idx].push(self.sites.len() as u32);
        self.sites.push(Site {
            centre: c,
            radius: r,
        });
    }
}

/// Voxels of the region where a centre of a ball of radius `r_min` could go; a voxel is dead
/// once it lies wholly inside some ball's exclusion sphere (radius `r_i + r_min`).
struct Voxels {
    lo: Point3<f64>,
    size: f64,
    dims: [usize; 3],
    dead: Vec<bool>,
    live: Vec<u32>,
}

impl Voxels {
    fn new(opts: &PackingOptions) -> Option<Voxels> {
        let lo = opts.min + Vector3::repeat(opts.r_min);
        let ext = (opts.max - Vector3::repeat(opts.r_min)) - lo;
        if ext.iter().any(|&e| !(e > 0.0)) {
            return None;
        }
        let vol = ext.x * ext.y * ext.z;
        let size = (opts.r_min / 4.0).max((vol / MAX_VOXELS as f64).cbrt());
        let dims = [0, 1, 2].map(|a| ((ext[a] / size).ceil() as usize).max(1));
        let n = dims[0] * dims[1] * dims[2];
        Some(Voxels {
            lo,
            size,
            dims,
            dead: vec![false; n],
            live: Vec::new(),
        })
    }

    fn kill_around(&mut self, s: &Site, r_min: f64) {
        let reach = s.radius + r_min - 0.5 * 3f64.sqrt() * self.size;
        if reach <= 0.0 {
            return;
        }
        let range = |a: usize| {
            let f = |x: f64| ((x - self.lo[a]) / self.size).floor();
            let i0 = f(s.centre[a] - reach).max(0.0) as usize;
            let i1 = (f(s.centre[a] + reach).max(-1.0) + 1.0) as usize;
            (i0, i1.min(self.dims[a]))
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        let r2 = reach * reach;
        for k in rz.0..rz.1 {
            for j in ry.0..ry.1 {
                for i in rx.0..rx.1 {
                    let c = self.lo
                        + Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * self.size;
                    if (c - s.centre).norm_squared() <= r2 {
                        self.dead[i + self.dims[0] * (j + self.dims[1] * k)] = true;
                    }
                }
            }
        }
    }

    fn origin(&self, v: usize) -> Point3<f64> {
        let i = v % self.dims[0];
        let j = (v / self.dims[0]) % self.dims[1];
        let k = v / (self.dims[0] * self.dims[1]);
        self.lo + Vector3::new(i as f64, j as f64, k as f64) * self.size
    }
}

/// Places balls one at a time, random sequential addition: draw a radius uniform in
/// `[r_min, r_max]` and a centre, and accept the ball if it lies wholly inside the box and
/// overlaps no ball placed so far (`|c_i − c_j| ≥ r_i + r_j`, checked on a grid of cell size
/// `2·r_max`). Deterministic given the seed.
///
/// * Phase 1: centres uniform in the box shrunk by the radius, until
///   `max_consecutive_failures` failures in a row (with `saturate`: at most
///   [`PHASE1_FAILURES`] in a row, after which the voxel list is the cheaper way on).
/// * Phase 2 (`saturate`): the box is divided into voxels (edge `r_min/4`, or larger to keep at
///   most 2e7); a voxel dies once it lies inside the exclusion sphere (radius `r_i + r_min`) of a
///   placed ball, and centres are drawn uniformly in the live voxels only — the same RSA
///   statistics, without the draws that cannot succeed — again until
///   `max_consecutive_failures` failures in a row or no voxel is left.
///
/// Both phases share the `max_attempts` and `max_balls` caps. Errors on invalid options or a
/// box too small for one ball of radius `r_max`.
pub fn random_packing(opts: &PackingOptions) -> GeoResult<Vec<Site>> {
    let r_min = positive(opts.r_min, "r_min")?;
    let r_max = positive(opts.r_max, "r_max")?;
    if r_max < r_min {
        return Err(GeometryError::InvalidInput(format!(
            "r_max = {r_max} < r_min = {r_min}"
        )));
    }
    check_box(&opts.min, &opts.max)?;
    let cell = 2.0 * r_max;
    let mut dims = [0usize; 3];
    for (a, dim) in dims.iter_mut().enumerate() {
        let len = opts.max[a] - opts.min[a];
        if !(len > 2.0 * r_max) {
            return Err(GeometryError::InvalidInput(format!(
                "box extent {len} on axis {a} does not fit a ball of radius {r_max}"
            )));
        }
        let n = (len / cell).ceil();
        if n > 1e4 {
            return Err(GeometryError::InvalidInput(format!(
                "box extent {len} on axis {a} is too large for the grid"
            )));
        }
        *dim = n.max(1.0) as usize;
    }
    let ncell = dims[0]
        .checked_mul(dims[1])
        .and_then(|x| x.checked_mul(dims[2]))
        .filter(|&n| n <= 50_000_000)
        .ok_or_else(|| GeometryError::InvalidInput("packing grid too large".into()))?;
    let mut p = Packer {
        opts,
        cell,
        dims,
        grid: vec![Vec::new(); ncell],
        sites: Vec::new(),
    };
    let mut rng = SplitMix64::new(opts.seed);
    let mut attempts = 0usize;
    let mut failures = 0usize;
    let phase1_failures = if opts.saturate {
        opts.max_consecutive_failures.min(PHASE1_FAILURES)
    } else {
        opts.max_consecutive_failures
    };
    while attempts < opts.max_attempts
        && p.sites.len() < opts.max_balls
        && failures < phase1_failures
    {
        attempts += 1;
        let r = rng.range(r_min, r_max);
        let c = Point3::new(
            rng.range(opts.min.x + r, opts.max.x - r),
            rng.range(opts.min.y + r, opts.max.y - r),
            rng.range(opts.min.z + r, opts.max.z - r),
        );
        if p.fits(&c, r) {
            p.insert(c, r);
            failures = 0;
        } else {
            failures += 1;
        }
    }
    if !opts.saturate {
        return Ok(p.sites);
    }
    let Some(mut vox) = Voxels::new(opts) else {
        return Ok(p.sites);
    };
    for s in &p.sites {
        vox.kill_around(s, r_min);
    }
    vox.live = (0..vox.dead.len() as u32)
        .filter(|&v| !vox.dead[v as usize])
        .collect();
    failures = 0;
    while attempts < opts.max_attempts
        && p.sites.len() < opts.max_balls
        && failures < opts.max_consecutive_failures
        && !vox.live.is_empty()
    {
        let k = (rng.uniform() * vox.live.len() as f64) as usize;
        let k = k.min(vox.live.len() - 1);
        let v = vox.live[k] as usize;
        if vox.dead[v] {
            vox.live.swap_remove(k);
            continue;
        }
        attempts += 1;
        let r = rng.range(r_min, r_max);
        let o = vox.origin(v);
        let c = o + Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()) * vox.size;
        if p.fits(&c, r) {
            p.insert(c, r);
            let s = p.sites[p.sites.len() - 1];
            vox.kill_around(&s, r_min);
            failures = 0;
        } else {
            failures += 1;
        }
    }
    Ok(p.sites)
}
