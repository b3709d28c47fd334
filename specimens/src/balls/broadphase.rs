//! Broad phase: a linked-cell list that finds every pair of balls whose centres are closer than
//! `r_i + r_j + extra` (m), with periodic images by the minimum-image convention.
//!
//! * Cell edge ≥ `2·r_max + extra`, so every candidate of a ball lies in its own or one of the
//!   26 neighbouring cells. On stop axes the grid spans the balls' bounding box (balls may sit
//!   outside the domain); on periodic axes it spans the domain and wraps.
//! * Balls are counting-sorted by cell (stable in ball id), and the output is sorted by `(i, j)`
//!   with `i < j`, so the pair order never depends on anything but the positions.
//! * The search runs in parallel over fixed blocks of ball ids, each into its own reused
//!   buffer; the blocks are concatenated in order (the same list for any thread count).
//! * The caller (the solver) keeps the list as a Verlet list: `extra = skin + proximity`, and it
//!   rebuilds only when some ball has moved more than half the skin (see
//!   [`crate::solver::Solver`]).
//! * Periodic axes must be longer than twice the largest search distance, so that at most one
//!   image of a ball is in reach ([`crate::SpecimenError::DomainTooSmall`] otherwise).

use crate::domain::Domain;
use crate::error::{Result, SpecimenError, check_range};
use nalgebra::Vector3;
use rayon::prelude::*;

/// A candidate pair `[i, j]` of ball ids with `i < j`.
pub type Pair = [u32; 2];

/// Reusable buffers of the cell list (no allocation once they have grown).
#[derive(Debug, Clone, Default)]
pub struct BroadPhase {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_balls: Vec<u32>,
    cursor: Vec<u32>,
    /// Per-block pair buffers of the parallel search (reused).
    blocks: Vec<Vec<Pair>>,
}

/// Balls per block of the parallel pair search (fixed: the output never depends on threads).
const BALLS_PER_BLOCK: usize = 256;

/// Grid geometry for one build.
struct Grid {
    lo: Vector3<f64>,
    len: Vector3<f64>,
    n: [usize; 3],
    periodic: [bool; 3],
}

impl Grid {
    #[inline]
    fn cell_coords(&self, x: &Vector3<f64>) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((x[k] - self.lo[k]) / self.len[k] * self.n[k] as f64).floor();
            c[k] = if f <= 0.0 {
                0
            } else {
                (f as usize).min(self.n[k] - 1)
            };
        }
        c
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Distinct neighbour cell coordinates along axis `k` of cell coordinate `c` (at most 3).
    #[inline]
    fn axis_neighbours(&self, k: usize, c: usize) -> ([usize; 3], usize) {
        let n = self.n[k];
        let mut out = [0usize; 3];
        let mut m = 0;
        for d in [-1i64, 0, 1] {
            let v = c as i64 + d;
            let v = if self.periodic[k] {
                v.rem_euclid(n as i64)
            } else if v < 0 || v >= n as i64 {
                continue;
            } else {
                v
            } as usize;
            if !out[..m].contains(&v) {
                out[m] = v;
                m += 1;
            }
        }
        (out, m)
    }
}

impl BroadPhase {
    /// Empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes into `out` every pair `[i, j]` (`i < j`) whose minimum-image centre distance is
    /// below `radius[i] + radius[j] + extra` (m), sorted by `(i, j)`. `extra ≥ 0` (m).
    pub fn find_pairs(
        &mut self,
        pos: &[Vector3<f64>],
        radius: &[f64],
        domain: &Domain,
        extra: f64,
        out: &mut Vec<Pair>,
    ) -> Result<()> {
        out.clear();
        check_range(
            "search distance extra (m)",
            extra,
            0.0,
            f64::MAX,
            "[0, inf)",
        )?;
        let n_balls = pos.len();
        if n_balls != radius.len() {
            return Err(crate::error::invalid(
                "broad-phase input",
                format!("{} positions, {} radii", n_balls, radius.len()),
                "equal lengths",
            ));
        }
        if n_balls < 2 {
            return Ok(());
        }
        if n_balls > u32::MAX as usize {
            return Err(crate::error::invalid("ball count", n_balls, "< 2^32"));
        }
        let r_max = radius.iter().copied().fold(0.0, f64::max);
        let reach = 2.0 * r_max + extra;
        let mut lo = domain.lo();
        let mut len = domain.lengths();
        let mut periodic = [false; 3];
        for k in 0..3 {
            periodic[k] = domain.is_periodic(k);
            if periodic[k] {
                if len[k] <= 2.0 * reach {
                    return Err(SpecimenError::DomainTooSmall {
                        axis: k,
                        length: len[k],
                        cutoff: reach,
                    });
                }
            } else {
                let (a, b) = pos
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                        (a.min(x[k]), b.max(x[k]))
                    });
                lo[k] = a;
                len[k] = (b - a).max(reach);
            }
        }
        // Cells per axis, capped so the grid never has many more cells than balls.
        let mut n = [1usize; 3];
        for k in 0..3 {
            n[k] = ((len[k] / reach).floor() as usize).clamp(1, 1 << 10);
        }
        while n[0] * n[1] * n[2] > 8 * n_balls + 64 {
            let k = (0..3).max_by_key(|&k| n[k]).unwrap_or(0);
            n[k] = (n[k] / 2).max(1);
        }
        let grid = Grid {
            lo,
            len,
            n,
            periodic,
        };
        let n_cells = n[0] * n[1] * n[2];

        // Counting sort of ball ids by cell (stable in id).
        self.cell_of.clear();
        self.cell_of.resize(n_balls, 0);
        self.cell_of
            .par_iter_mut()
            .zip(pos.par_iter())
            .with_min_len(1024)
            .for_each(|(c, x)| *c = grid.index(grid.cell_coords(x)) as u32);
        self.cell_start.clear();
        self.cell_start.resize(n_cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_balls.clear();
        self.cell_balls.resize(n_balls, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..n_cells]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.cursor[c as usize];
            self.cell_balls[*slot as usize] = i as u32;
            *slot += 1;
        }

        // Balls in fixed blocks (independent of the thread count), each block's pairs into its
        // own reused buffer, in parallel; the blocks are then concatenated in order, so the
        // output is the same sorted list for any number of threads.
        let n_blocks = n_balls.div_ceil(BALLS_PER_BLOCK);
        if self.blocks.len() < n_blocks {
            self.blocks.resize_with(n_blocks, Vec::new);
        }
        let (cell_start, cell_balls) = (&self.cell_start, &self.cell_balls);
        self.blocks[..n_blocks]
            .par_iter_mut()
            .enumerate()
            .for_each(|(blk, buf)| {
                buf.clear();
                let lo_i = blk * BALLS_PER_BLOCK;
                let hi_i = (lo_i + BALLS_PER_BLOCK).min(n_balls);
                for i in lo_i..hi_i {
                    let xi = pos[i];
                    let ri = radius[i];
                    let c = grid.cell_coords(&xi);
                    let seg_start = buf.len();
                    let (nx, mx) = grid.axis_neighbours(0, c[0]);
                    let (ny, my) = grid.axis_neighbours(1, c[1]);
                    let (nz, mz) = grid.axis_neighbours(2, c[2]);
                    for &cz in &nz[..mz] {
                        for &cy in &ny[..my] {
                            for &cx in &nx[..mx] {
                                let cell = grid.index([cx, cy, cz]);
                                let a = cell_start[cell] as usize;
                                let b = cell_start[cell + 1] as usize;
                                for &j in &cell_balls[a..b] {
                                    let j = j as usize;
                                    if j <= i {
                                        continue;
                                    }
                                    let (d, _) = domain.min_image(pos[j] - xi);
                                    let cut = ri + radius[j] + extra;
                                    if d.norm_squared() < cut * cut {
                                        buf.push([i as u32, j as u32]);
                                    }
                                }
                            }
                        }
                    }
                    buf[seg_start..].sort_unstable();
                }
            });
        for buf in &self.blocks[..n_blocks] {
            out.extend_from_slice(buf);
        }
        Ok(())
    }
}

/// Reference O(N²) search with the same definition as [`BroadPhase::find_pairs`] (for tests and
/// small problems).
pub fn brute_force_pairs(
    pos: &[Vector3<f64>],
    radius: &[f64],
    domain: &Domain,
    extra: f64,
) -> Vec<Pair> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let (d, _) = domain.min_image(pos[j] - pos[i]);
            let cut = radius[i] + radius[j] + extra;
            if d.norm_squared() < cut * cut {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Boundary;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    fn random_balls(seed: u64, n: usize, d: &Domain) -> (Vec<Vector3<f64>>, Vec<f64>) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let (lo, l) = (d.lo(), d.lengths());
        let mut pos = Vec::new();
        let mut rad = Vec::new();
        for _ in 0..n {
            let u = Vector3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            );
            pos.push(lo + u.component_mul(&l));
            rad.push(rng.random_range(0.05..0.1));
        }
        (pos, rad)
    }

    #[test]
    fn matches_brute_force_on_random_periodic_and_mixed_packings() {
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        for seed in 0..6u64 {
            for cond in [
                [Boundary::Periodic; 3],
                [Boundary::Periodic, Boundary::Stop, Boundary::Periodic],
            ] {
                // Small boxes (2 cells per axis) and larger ones (several cells).
                let side = if seed % 2 == 0 { 0.9 } else { 2.3 };
                let d = Domain::new(
                    Vector3::new(-side / 2.0, 0.0, 0.0),
                    Vector3::new(side / 2.0, side, side * 1.5),
                    cond,
                )
                .unwrap();
                let (mut pos, rad) = random_balls(seed, 150 + 40 * seed as usize, &d);
                if cond[1] == Boundary::Stop {
                    pos[0].y = -0.3; // outside the box on a stop axis
                }
                let extra = 0.02 * seed as f64;
                bp.find_pairs(&pos, &rad, &d, extra, &mut out).unwrap();
                let brute = brute_force_pairs(&pos, &rad, &d, extra);
                assert!(!brute.is_empty());
                assert_eq!(out, brute, "seed {seed} {cond:?}");
            }
        }
    }

    #[test]
    fn rejects_a_periodic_box_too_small_for_minimum_image() {
        let d = Domain::periodic(Vector3::zeros(), Vector3::new(0.3, 1.0, 1.0)).unwrap();
        let (pos, rad) = random_balls(1, 20, &d);
        let mut out = Vec::new();
        let e = BroadPhase::new().find_pairs(&pos, &rad, &d, 0.0, &mut out);
        assert!(matches!(
            e,
            Err(SpecimenError::DomainTooSmall { axis: 0, .. })
        ));
    }
}
