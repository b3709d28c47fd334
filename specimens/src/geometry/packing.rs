//! Random sequential addition of non-overlapping balls in a box, with a cell grid.

use nalgebra::Point3;

use super::error::{GeoResult, GeometryError, check_box, positive};
use super::rng::SplitMix64;

/// A ball: a Laguerre site with weight `radius²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// Centre (m).
    pub centre: Point3<f64>,
    /// Radius (m), > 0.
    pub radius: f64,
}

/// Options of [`random_packing`].
#[derive(Debug, Clone, Copy, PartialEq)]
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
    /// Cap on the number of placement attempts in all.
    pub max_attempts: usize,
    /// Stop after this many consecutive failed attempts ("as many as fit").
    pub max_consecutive_failures: usize,
    /// RNG seed.
    pub seed: u64,
}

impl PackingOptions {
    /// protocols.md §3 defaults for a box: radii 0.5–0.6, at most 1e5 balls, at most 4e6
    /// attempts, stopping after 2e5 consecutive failures.
    pub fn protocol(min: Point3<f64>, max: Point3<f64>, seed: u64) -> Self {
        PackingOptions {
            min,
            max,
            r_min: 0.5,
            r_max: 0.6,
            max_balls: 100_000,
            max_attempts: 4_000_000,
            max_consecutive_failures: 200_000,
            seed,
        }
    }
}

/// Places balls one at a time: draw a radius uniform in `[r_min, r_max]`, then a centre uniform
/// in the box shrunk by that radius (every ball lies wholly inside the box); accept it if it
/// overlaps no ball placed so far (`|c_i − c_j| ≥ r_i + r_j`), checked on a cubic grid of cell
/// size `2·r_max` (so only the 27 cells around the candidate are searched). Stops at the first of
/// the three caps. Deterministic given the seed.
///
/// Errors on invalid options or a box too small for one ball of radius `r_max`.
pub fn random_packing(opts: &PackingOptions) -> GeoResult<Vec<Site>> {
    let r_min = positive(opts.r_min, "r_min")?;
    let r_max = positive(opts.r_max, "r_max")?;
    if r_max < r_min {
        return Err(GeometryError::InvalidInput(format!(
            "r_max = {r_max} < r_min = {r_min}"
        )));
    }
    let mut dims = [0usize; 3];
    let cell = 2.0 * r_max;
    check_box(&opts.min, &opts.max)?;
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
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); ncell];
    let cell_of = |p: &Point3<f64>| -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - opts.min[a]) / cell) as usize).min(dims[a] - 1))
    };
    let mut rng = SplitMix64::new(opts.seed);
    let mut sites: Vec<Site> = Vec::new();
    let mut failures = 0usize;
    for _ in 0..opts.max_attempts {
        if sites.len() >= opts.max_balls || failures >= opts.max_consecutive_failures {
            break;
        }
        let r = rng.range(r_min, r_max);
        let c = Point3::new(
            rng.range(opts.min.x + r, opts.max.x - r),
            rng.range(opts.min.y + r, opts.max.y - r),
            rng.range(opts.min.z + r, opts.max.z - r),
        );
        let ci = cell_of(&c);
        let mut ok = true;
        'search: for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let q = [ci[0] as i64 + dx, ci[1] as i64 + dy, ci[2] as i64 + dz];
                    if (0..3).any(|a| q[a] < 0 || q[a] >= dims[a] as i64) {
                        continue;
                    }
                    let idx = q[0] as usize + dims[0] * (q[1] as usize + dims[1] * q[2] as usize);
                    for &s in &grid[idx] {
                        let o = &sites[s as usize];
                        let rr = o.radius + r;
                        if (o.centre - c).norm_squared() < rr * rr {
                            ok = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if ok {
            let idx = ci[0] + dims[0] * (ci[1] + dims[1] * ci[2]);
            grid[idx].push(sites.len() as u32);
            sites.push(Site {
                centre: c,
                radius: r,
            });
            failures = 0;
        } else {
            failures += 1;
        }
    }
    Ok(sites)
}
