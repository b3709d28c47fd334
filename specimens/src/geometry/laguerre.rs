//! Laguerre (power, radical) tessellation of weighted sites in a box, pure Rust.
//!
//! The power of a point `x` with respect to site `i` (centre `pᵢ`, radius `rᵢ`, weight
//! `wᵢ = rᵢ²`) is `powᵢ(x) = |x − pᵢ|² − wᵢ`; the cell of `i` is where its power is the smallest.
//! Cells and sites share the box, and a cell is built by clipping the box by the *radical plane*
//! of each candidate neighbour `j`,
//! `n·x = n·(pᵢ + pⱼ)/2 + (wᵢ − wⱼ)/(2d)`, `n = (pⱼ − pᵢ)/d`, `d = |pⱼ − pᵢ|`,
//! whose face is tagged `FaceTag::Neighbour(j)`; box walls keep `FaceTag::Boundary(w)`.
//! The planes of `i` toward `j` and of `j` toward `i` are exact negatives of each other in
//! floating point.

use nalgebra::{Point3, Unit};

use super::block::{Block, BlockSet};
use super::error::{GeoResult, GeometryError, check_box};
use super::packing::Site;
use super::plane::Plane;
use super::polyhedron::{ClipOutcome, ConvexPolyhedron, FaceTag};

/// Builds the Laguerre cells of weighted sites inside a box.
pub trait Tessellator {
    /// The cell of each site, clipped to the box `[min, max]`, or `None` where the cell is empty
    /// (a small ball can own no power cell). Site centres must lie in the box.
    fn power_cells(
        &self,
        sites: &[Site],
        min: Point3<f64>,
        max: Point3<f64>,
    ) -> GeoResult<Vec<Option<ConvexPolyhedron>>>;
}

/// The radical plane of site `i` toward site `j`, with normal from `i` to `j` (the cell of `i`
/// is on its inside). Errors on coincident centres.
pub fn radical_plane(i: &Site, j: &Site) -> GeoResult<Plane> {
    let diff = j.centre - i.centre;
    let d = diff.norm();
    if !(d > 0.0) || !d.is_finite() {
        return Err(GeometryError::InvalidInput(format!(
            "coincident or non-finite sites at {:?} and {:?}",
            i.centre, j.centre
        )));
    }
    let n = diff / d;
    let mid = i.centre.coords + j.centre.coords;
    let offset = 0.5 * n.dot(&mid) + (i.radius * i.radius - j.radius * j.radius) / (2.0 * d);
    Ok(Plane {
        normal: Unit::new_unchecked(n),
        offset,
    })
}

fn validate(sites: &[Site], min: &Point3<f64>, max: &Point3<f64>) -> GeoResult<()> {
    check_box(min, max)?;
    for (k, s) in sites.iter().enumerate() {
        if !(s.radius.is_finite() && s.radius >= 0.0) {
            return Err(GeometryError::InvalidInput(format!(
                "site {k} radius {} is not finite and ≥ 0",
                s.radius
            )));
        }
        if (0..3).any(|a| !(s.centre[a] >= min[a] && s.centre[a] <= max[a])) {
            return Err(GeometryError::InvalidInput(format!(
                "site {k} at {:?} is outside the box",
                s.centre
            )));
        }
    }
    Ok(())
}

/// Reference tessellator: clips each box cell by the radical plane of *every* other site, in
/// order of distance. O(n²); meant as an independent check of [`GridPowerCells`].
#[derive(Debug, Clone, Copy, Default)]
pub struct BruteForcePowerCells;

impl Tessellator for BruteForcePowerCells {
    fn power_cells(
        &self,
        sites: &[Site],
        min: Point3<f64>,
        max: Point3<f64>,
    ) -> GeoResult<Vec<Option<ConvexPolyhedron>>> {
        validate(sites, &min, &max)?;
        let boxp = ConvexPolyhedron::cuboid(min, max)?;
        let mut out = Vec::with_capacity(sites.len());
        for (i, si) in sites.iter().enumerate() {
            let mut order: Vec<usize> = (0..sites.len()).filter(|&j| j != i).collect();
            order.sort_by(|&a, &b| {
                let da = (sites[a].centre - si.centre).norm_squared();
                let db = (sites[b].centre - si.centre).norm_squared();
                da.total_cmp(&db).then(a.cmp(&b))
            });
            let mut cell = boxp.clone();
            let mut empty = false;
            for j in order {
                let plane = radical_plane(si, &sites[j])?;
                if cell.clip(&plane, FaceTag::Neighbour(j)) == ClipOutcome::Removed {
                    empty = true;
                    break;
                }
            }
            out.push(if empty { None } else { Some(cell) });
        }
        Ok(out)
    }
}

/// Fast tessellator: sites binned on a cubic grid; each cell is clipped by the sites of grid
/// shells of growing Chebyshev distance `k` around its own grid cell, nearest first, until no
/// unvisited site can cut it.
///
/// Security radius (weights accounted for): let `R` be the largest distance from `pᵢ` to a
/// vertex of the current cell (the cell lies in the ball of radius `R` about `pᵢ`). A site `j` at
/// distance `d > R` can cut only if some `x` of the cell has `powⱼ(x) < powᵢ(x)`; since
/// `|x − pⱼ| ≥ d − R` and `|x − pᵢ| ≤ R`, that needs `(d − R)² − w_max < R² − wᵢ`. So once every
/// site closer than `R + √max(0, R² − wᵢ + w_max)` has been used the cell is final. After shell
/// `k`, every unvisited site is at least `k·c` away (`c` = grid cell size).
#[derive(Debug, Clone, Copy, Default)]
pub struct GridPowerCells;

impl Tessellator for GridPowerCells {
    fn power_cells(
        &self,
        sites: &[Site],
        min: Point3<f64>,
        max: Point3<f64>,
    ) -> GeoResult<Vec<Option<ConvexPolyhedron>>> {
        validate(sites, &min, &max)?;
        let boxp = ConvexPolyhedron::cuboid(min, max)?;
        if sites.is_empty() {
            return Ok(Vec::new());
        }
        let ext = max - min;
        let vol = ext.x * ext.y * ext.z;
        let c = (vol / sites.len() as f64).cbrt() * 1.2;
        let mut dims = [1usize; 3];
        for a in 0..3 {
            dims[a] = ((ext[a] / c).ceil() as usize).clamp(1, 2000);
        }
        let cs = [0, 1, 2].map(|a| ext[a] / dims[a] as f64);
        let cmin = cs[0].min(cs[1]).min(cs[2]);
        let cell_of = |p: &Point3<f64>| -> [usize; 3] {
            [0, 1, 2].map(|a| (((p[a] - min[a]) / cs[a]) as usize).min(dims[a] - 1))
        };
        let mut grid: Vec<Vec<usize>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        for (k, s) in sites.iter().enumerate() {
            let q = cell_of(&s.centre);
            grid[q[0] + dims[0] * (q[1] + dims[1] * q[2])].push(k);
        }
        let w_max = sites
            .iter()
            .map(|s| s.radius * s.radius)
            .fold(0.0, f64::max);
        let kmax = dims[0].max(dims[1]).max(dims[2]);
        let mut out = Vec::with_capacity(sites.len());
        let mut cand: Vec<(f64, usize)> = Vec::new();
        for (i, si) in sites.iter().enumerate() {
            let wi = si.radius * si.radius;
            let q = cell_of(&si.centre);
            let mut cell = boxp.clone();
            let mut empty = false;
            let mut r = cell.max_vertex_distance(&si.centre);
            let reach_of = |r: f64| r + (r * r - wi + w_max).max(0.0).sqrt();
            for k in 0..=kmax {
                let reach = reach_of(r);
                if k >= 1 && (k - 1) as f64 * cmin >= reach {
                    break;
                }
                cand.clear();
                let lo = [0, 1, 2].map(|a| q[a].saturating_sub(k));
                let hi = [0, 1, 2].map(|a| (q[a] + k).min(dims[a] - 1));
                for z in lo[2]..=hi[2] {
                    for y in lo[1]..=hi[1] {
                        for x in lo[0]..=hi[0] {
                            let cheb = [x, y, z]
                                .iter()
                                .zip(q.iter())
                                .map(|(&u, &v)| u.abs_diff(v))
                                .max()
                                .unwrap_or(0);
                            if cheb != k {
                                continue;
                            }
                            for &j in &grid[x + dims[0] * (y + dims[1] * z)] {
                                if j != i {
                                    let d2 = (sites[j].centre - si.centre).norm_squared();
                                    cand.push((d2, j));
                                }
                            }
                        }
                    }
                }
                cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                for &(d2, j) in &cand {
                    // Sorted by distance: once one is out of reach, all the rest are.
                    let reach = reach_of(r);
                    if d2 >= reach * reach {
                        break;
                    }
                    let sj = &sites[j];
                    let d = d2.sqrt();
                    // Distance from pᵢ to the radical plane along the seed line.
                    let di = (d2 + wi - sj.radius * sj.radius) / (2.0 * d.max(f64::MIN_POSITIVE));
                    if di > r {
                        continue;
                    }
                    let plane = radical_plane(si, sj)?;
                    match cell.clip(&plane, FaceTag::Neighbour(j)) {
                        ClipOutcome::Removed => {
                            empty = true;
                            break;
                        }
                        ClipOutcome::Cut => r = cell.max_vertex_distance(&si.centre),
                        ClipOutcome::Untouched => {}
                    }
                }
                if empty {
                    break;
                }
            }
            out.push(if empty { None } else { Some(cell) });
        }
        Ok(out)
    }
}

/// The Laguerre blocks of `sites` in the box: block id = site index, seed and seed radius kept,
/// group 0. Sites with empty cells get no block (their ids are skipped); the second value counts
/// them.
pub fn laguerre_blocks(
    sites: &[Site],
    min: Point3<f64>,
    max: Point3<f64>,
    tessellator: &dyn Tessellator,
) -> GeoResult<(BlockSet, usize)> {
    let cells = tessellator.power_cells(sites, min, max)?;
    let mut blocks = Vec::with_capacity(cells.len());
    let mut empty = 0;
    for (i, c) in cells.into_iter().enumerate() {
        match c {
            Some(shape) => blocks.push(Block {
                id: i,
                group: 0,
                shape,
                seed: Some(sites[i].centre),
                seed_radius: Some(sites[i].radius),
            }),
            None => empty += 1,
        }
    }
    Ok((BlockSet { blocks }, empty))
}
