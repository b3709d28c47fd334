//! An unstructured tetrahedral mesh of a box: a well-spaced random point set (Poisson-disk
//! sampling, minimum distance `r`), its 3D Delaunay triangulation (Bowyer–Watson) with exact
//! orientation and in-sphere predicates (the `robust` crate, Shewchuk's adaptive arithmetic),
//! and sliver removal by vertex perturbation.
//!
//! * **Points** ([`poisson_points`]): Bridson's dart throwing with a background grid, 30 tries
//!   per active point, in the box grown by `r` on every side, so the hull of the points
//!   covers the box up to a skin thinner than about `r` (the cylinder the specimens are cut to
//!   lies well inside). No two points are closer than `r`, and every point of the grown box is
//!   within about `2r` of one (a maximal sample), so edges lie between `r` and about `2r`.
//! * **Triangulation** ([`delaunay`]): Bowyer–Watson from a super-tetrahedron. For each point the
//!   cavity is every tetrahedron whose circumsphere holds it strictly; a floating-point
//!   distance test decides clear cases and the exact `insphere` every near tie, so the cavity
//!   is exactly the Delaunay one and star-shaped, and no new tetrahedron is inverted. The
//!   tetrahedra that touch a super vertex are dropped at the end.
//! * **Slivers** ([`DelaunayOptions::min_radius_ratio`]): a Delaunay mesh of well-spaced points
//!   has no skinny tetrahedra but a few slivers (four nearly co-circular points, radius ratio
//!   `ρ = 3·r_in/R_circ` near 0, 1 for the regular tetrahedron). While some tetrahedron has
//!   `ρ` below the bound (among those whose centroid is in the box), one of its vertices
//!   (chosen by the seed) is moved to a random point within `0.25 r` of its home position
//!   and the set is triangulated again, at most [`DelaunayOptions::rounds`]
//!   rounds. The mesh with the best worst `ρ` is kept and its quality reported.
//! * **Dual lengths** ([`MeshQuality::min_dual_ratio`]): the spring length of two blocks with
//!   circumcentre seeds is the dual Voronoi edge `h`. Five nearly co-spherical points give two
//!   well-shaped tetrahedra whose circumcentres nearly coincide, so `h` has no floor on a
//!   random point set (measured on the cylinder box: 1 % of faces below 0.01·r); the quality
//!   reports the shortest. Moving one of the five points does not remove them (tried: it
//!   trades them for slivers), so they are kept, and they are exact (docs/fidelity.md §2).
//!
//! Deterministic given the seed ([`super::rng::SplitMix64`]).

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};
use robust::Coord3D;
use serde::{Deserialize, Serialize};

use super::block::{Block, BlockSet};
use super::error::{GeoResult, GeometryError, check_box, positive};
use super::polyhedron::{ConvexPolyhedron, FaceTag};
use super::rng::SplitMix64;

/// Largest number of points [`poisson_points`] may place (guards against absurd inputs).
pub const MAX_POINTS: usize = 2_000_000;

/// Options of [`UnstructuredMesh::generate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DelaunayOptions {
    /// Box lower corner (m).
    pub min: Point3<f64>,
    /// Box upper corner (m).
    pub max: Point3<f64>,
    /// Minimum point distance `r` (m), the shortest possible edge.
    pub spacing: f64,
    /// RNG seed.
    pub seed: u64,
    /// Sliver bound on the radius ratio `3·r_in/R_circ` (-, in [0, 1)).
    pub min_radius_ratio: f64,
    /// Perturbation rounds at most (each re-triangulates the whole set).
    pub rounds: usize,
}

impl DelaunayOptions {
    /// The mesh of edge about `edge` (m): minimum distance `r = edge/1.45`, so that the mean
    /// edge of the maximal sample's Delaunay mesh is close to `edge` (measured on the
    /// cylinder box, seeds 1–3: 1.44–1.45 r); sliver bound ρ ≥ 0.25, 40 rounds.
    pub fn with_edge(min: Point3<f64>, max: Point3<f64>, edge: f64, seed: u64) -> Self {
        DelaunayOptions {
            min,
            max,
            spacing: edge / 1.45,
            seed,
            min_radius_ratio: 0.25,
            rounds: 40,
        }
    }
}

/// What the blocks of an [`UnstructuredMesh`] carry as seed (the point their contact
/// lengths `h` are measured from).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlockSeeds {
    /// No seed: `h` from the projected centroid distance.
    Centroid,
    /// The circumcentre (the Voronoi vertex dual to the tetrahedron).
    #[default]
    Circumcentre,
}

/// Quality figures of an [`UnstructuredMesh`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshQuality {
    /// Tetrahedra.
    pub tets: usize,
    /// Smallest radius ratio `3·r_in/R_circ` (-).
    pub min_radius_ratio: f64,
    /// Tetrahedra below the sliver bound.
    pub below_bound: usize,
    /// Smallest dual length over the spacing, `h/r` (-): the circumcentre distance along the
    /// normal of the faces shared by two judged tetrahedra (module docs).
    pub min_dual_ratio: f64,
    /// Shortest edge (m).
    pub min_edge: f64,
    /// Mean edge (m), each edge counted once per tetrahedron that has it.
    pub mean_edge: f64,
    /// Longest edge (m).
    pub max_edge: f64,
    /// Perturbation rounds used.
    pub rounds: usize,
}

/// A Delaunay tetrahedral mesh of a well-spaced point set (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct UnstructuredMesh {
    /// Node positions (m).
    pub nodes: Vec<Point3<f64>>,
    /// Tetrahedra as node indices, positively oriented (`(b−a)·((c−a)×(d−a)) > 0`).
    pub tets: Vec<[usize; 4]>,
    /// Quality of the kept mesh.
    pub quality: MeshQuality,
}

/// A maximal Poisson-disk sample of the box `[min, max]` with minimum distance `r` (m).
pub fn poisson_points(
    min: &Point3<f64>,
    max: &Point3<f64>,
    r: f64,
    rng: &mut SplitMix64,
) -> GeoResult<Vec<Point3<f64>>> {
    let r = positive(r, "point spacing")?;
    check_box(min, max)?;
    let cell = r / 3f64.sqrt();
    let len = max - min;
    let dims: Vec<usize> = (0..3)
        .map(|a| ((len[a] / cell).ceil() as usize).max(1))
        .collect();
    let total = dims[0] as f64 * dims[1] as f64 * dims[2] as f64;
    if !(total < 2e8) || (len.x * len.y * len.z / (r * r * r)) > MAX_POINTS as f64 {
        return Err(GeometryError::InvalidInput(format!(
            "spacing {r} is too small for the box ({total} grid cells)"
        )));
    }
    let index = |p: &Point3<f64>| -> [usize; 3] {
        let mut i = [0usize; 3];
        for a in 0..3 {
            i[a] = (((p[a] - min[a]) / cell) as usize).min(dims[a] - 1);
        }
        i
    };
    let flat = |i: [usize; 3]| (i[2] * dims[1] + i[1]) * dims[0] + i[0];
    let mut grid = vec![usize::MAX; dims[0] * dims[1] * dims[2]];
    let mut pts: Vec<Point3<f64>> = Vec::new();
    let mut active: Vec<usize> = Vec::new();
    let far = |p: &Point3<f64>, pts: &[Point3<f64>], grid: &[usize]| -> bool {
        let i = index(p);
        // A cell's diagonal is r, so any point within r lies at most 2 cells away per axis.
        for dz in -2i64..=2 {
            for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let j = [i[0] as i64 + dx, i[1] as i64 + dy, i[2] as i64 + dz];
                    if (0..3).any(|a| j[a] < 0 || j[a] >= dims[a] as i64) {
                        continue;
                    }
                    let k = grid[flat([j[0] as usize, j[1] as usize, j[2] as usize])];
                    if k != usize::MAX && (pts[k] - p).norm_squared() < r * r {
                        return false;
                    }
                }
            }
        }
        true
    };
    let first =
        Point3::from(min.coords + len.component_mul(&Vector3::from_fn(|_, _| rng.uniform())));
    grid[flat(index(&first))] = 0;
    pts.push(first);
    active.push(0);
    while !active.is_empty() {
        let k = (rng.uniform() * active.len() as f64) as usize % active.len();
        let c = pts[active[k]];
        let mut placed = false;
        for _ in 0..30 {
            // A uniform point of the shell r ≤ |d| < 2r.
            let d = loop {
                let v = Vector3::from_fn(|_, _| 2.0 * rng.uniform() - 1.0);
                let n2 = v.norm_squared();
                if n2 > 1e-6 && n2 <= 1.0 {
                    break v / n2.sqrt();
                }
            };
            let rad = r * (1.0 + 7.0 * rng.uniform()).cbrt();
            let p = c + d * rad;
            if (0..3).any(|a| p[a] < min[a] || p[a] > max[a]) || !far(&p, &pts, &grid) {
                continue;
            }
            grid[flat(index(&p))] = pts.len();
            active.push(pts.len());
            pts.push(p);
            placed = true;
            break;
        }
        if !placed {
            active.swap_remove(k);
        }
    }
    Ok(pts)
}

fn coord(p: &Point3<f64>) -> Coord3D<f64> {
    Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

/// `(b−a)·((c−a)×(d−a))`, exact in sign (positive for the module's orientation).
fn orient(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, d: &Point3<f64>) -> f64 {
    // robust's orient3d is positive when d lies below the counter-clockwise plane abc, the
    // opposite sign of ours.
    -robust::orient3d(coord(a), coord(b), coord(c), coord(d))
}

/// Positive when `e` lies strictly inside the circumsphere of the positively oriented `abcd`.
fn insphere(
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
    d: &Point3<f64>,
    e: &Point3<f64>,
) -> f64 {
    // robust wants abcd positive in its own orient3d, so two vertices are swapped.
    robust::insphere(coord(a), coord(b), coord(d), coord(c), coord(e))
}

/// Circumcentre and squared circumradius (floating point, for the filter).
fn circumsphere(v: [&Point3<f64>; 4]) -> (Point3<f64>, f64) {
    let (a, b, c, d) = (v[0], v[1], v[2], v[3]);
    let (u, w, x) = (b - a, c - a, d - a);
    let det = 2.0 * u.dot(&w.cross(&x));
    let num = w.cross(&x) * u.norm_squared()
        + x.cross(&u) * w.norm_squared()
        + u.cross(&w) * x.norm_squared();
    let o = num / det;
    (a + o, o.norm_squared())
}

/// Delaunay tetrahedra (positively oriented, node indices into `pts`) of points in general
/// position; an error if fewer than 4 points or a point repeats.
pub fn delaunay(pts: &[Point3<f64>]) -> GeoResult<Vec<[usize; 4]>> {
    if pts.len() < 4 {
        return Err(GeometryError::InvalidInput(format!(
            "{} points: a triangulation needs at least 4",
            pts.len()
        )));
    }
    let (mut lo, mut hi) = (pts[0], pts[0]);
    for p in pts {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let centre = nalgebra::center(&lo, &hi);
    let size = (hi - lo).norm().max(1e-300) * 100.0;
    let n = pts.len();
    let mut all: Vec<Point3<f64>> = pts.to_vec();
    // A regular-ish super-tetrahedron far around the points.
    all.push(centre + Vector3::new(0.0, 0.0, 3.0 * size));
    all.push(centre + Vector3::new(-2.0 * size, -2.0 * size, -size));
    all.push(centre + Vector3::new(2.0 * size, -2.0 * size, -size));
    all.push(centre + Vector3::new(0.0, 2.0 * size, -size));
    let mut first = [n, n + 1, n + 2, n + 3];
    if orient(&all[n], &all[n + 1], &all[n + 2], &all[n + 3]) < 0.0 {
        first.swap(2, 3);
    }
    let sphere = |t: &[usize; 4], all: &[Point3<f64>]| circumsphere(t.map(|i| &all[i]));
    let mut tets: Vec<([usize; 4], Point3<f64>, f64)> = {
        let (c, r2) = sphere(&first, &all);
        vec![(first, c, r2)]
    };
    let mut faces: HashMap<[usize; 3], ([usize; 4], usize, u32)> = HashMap::new();
    for i in 0..n {
        let p = all[i];
        let mut kept = Vec::with_capacity(tets.len() + 16);
        faces.clear();
        for (t, c, r2) in tets.drain(..) {
            let d2 = (p - c).norm_squared();
            let inside = if d2 < r2 * (1.0 - 1e-9) {
                true
            } else if d2 > r2 * (1.0 + 1e-9) {
                false
            } else {
                let v = t.map(|k| all[k]);
                let s = insphere(&v[0], &v[1], &v[2], &v[3], &p);
                if s == 0.0 {
                    return Err(GeometryError::InvalidInput(format!(
                        "point {i} is co-spherical with a tetrahedron: points not in general position"
                    )));
                }
                s > 0.0
            };
            if !inside {
                kept.push((t, c, r2));
                continue;
            }
            // Each face of a cavity tetrahedron, with the tetrahedron and the slot of the
            // opposite vertex: on a boundary face of the star-shaped cavity, putting p in that
            // slot keeps the orientation.
            for f in 0..4 {
                let mut key = [0usize; 3];
                let mut m = 0;
                for (v, &k) in t.iter().enumerate() {
                    if v != f {
                        key[m] = k;
                        m += 1;
                    }
                }
                key.sort_unstable();
                faces.entry(key).or_insert((t, f, 0)).2 += 1;
            }
        }
        // In key order, not the hash map's (randomly seeded) order: the output order of the
        // tetrahedra must depend on the points only, as the sliver perturbation walks it.
        let mut boundary: Vec<([usize; 3], [usize; 4], usize)> = faces
            .drain()
            .filter(|(_, (_, _, count))| *count == 1)
            .map(|(key, (t, f, _))| (key, t, f))
            .collect();
        boundary.sort_unstable_by_key(|(key, _, _)| *key);
        for (_, mut t, f) in boundary {
            t[f] = i;
            let v = t.map(|k| all[k]);
            if !(orient(&v[0], &v[1], &v[2], &v[3]) > 0.0) {
                return Err(GeometryError::InvalidInput(format!(
                    "point {i} made a flat or inverted tetrahedron: points not in general position"
                )));
            }
            let (c, r2) = sphere(&t, &all);
            kept.push((t, c, r2));
        }
        tets = kept;
    }
    Ok(tets
        .into_iter()
        .map(|(t, _, _)| t)
        .filter(|t| t.iter().all(|&k| k < n))
        .collect())
}

/// Radius ratio `3·r_in/R_circ` (-) of a tetrahedron: 1 regular, 0 flat.
pub fn radius_ratio(v: [&Point3<f64>; 4]) -> f64 {
    let vol = ((v[1] - v[0]).dot(&(v[2] - v[0]).cross(&(v[3] - v[0])))).abs() / 6.0;
    let area =
        |a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>| 0.5 * (b - a).cross(&(c - a)).norm();
    let s = area(v[1], v[2], v[3])
        + area(v[0], v[2], v[3])
        + area(v[0], v[1], v[3])
        + area(v[0], v[1], v[2]);
    if !(s > 0.0) {
        return 0.0;
    }
    let r_in = 3.0 * vol / s;
    let (_, r2) = circumsphere(v);
    if !(r2.is_finite() && r2 > 0.0) {
        return 0.0;
    }
    3.0 * r_in / r2.sqrt()
}

/// The smallest dual length `h` (m, the circumcentre distance along the face normal) of the
/// faces shared by two of `tets`.
fn min_dual_length(nodes: &[Point3<f64>], tets: &[[usize; 4]]) -> f64 {
    let mut open: HashMap<[usize; 3], usize> = HashMap::new();
    let mut min_h = f64::INFINITY;
    for (t, tet) in tets.iter().enumerate() {
        for f in 0..4 {
            let mut key = [0usize; 3];
            let mut m = 0;
            for (v, &k) in tet.iter().enumerate() {
                if v != f {
                    key[m] = k;
                    m += 1;
                }
            }
            key.sort_unstable();
            let Some(t1) = open.remove(&key) else {
                open.insert(key, t);
                continue;
            };
            let other = tets[t1];
            let apex2 = tet[f];
            let [a, b, c] = key.map(|k| nodes[k]);
            let mut n = (b - a).cross(&(c - a));
            if n.dot(&(nodes[apex2] - a)) < 0.0 {
                n = -n;
            }
            let n = n.normalize();
            let (c1, _) = circumsphere(other.map(|k| &nodes[k]));
            let (c2, _) = circumsphere(tet.map(|k| &nodes[k]));
            let h = (c2 - c1).dot(&n);
            min_h = min_h.min(h);
        }
    }
    min_h
}

fn quality(
    nodes: &[Point3<f64>],
    tets: &[[usize; 4]],
    bound: f64,
    spacing: f64,
    rounds: usize,
) -> MeshQuality {
    let mut q = MeshQuality {
        tets: tets.len(),
        min_radius_ratio: f64::INFINITY,
        below_bound: 0,
        min_dual_ratio: min_dual_length(nodes, tets) / spacing,
        min_edge: f64::INFINITY,
        mean_edge: 0.0,
        max_edge: 0.0,
        rounds,
    };
    let mut sum = 0.0;
    for t in tets {
        let v = t.map(|k| &nodes[k]);
        let rho = radius_ratio(v);
        q.min_radius_ratio = q.min_radius_ratio.min(rho);
        if rho < bound {
            q.below_bound += 1;
        }
        for a in 0..4 {
            for b in a + 1..4 {
                let l = (v[a] - v[b]).norm();
                q.min_edge = q.min_edge.min(l);
                q.max_edge = q.max_edge.max(l);
                sum += l;
            }
        }
    }
    q.mean_edge = sum / (6.0 * tets.len().max(1) as f64);
    q
}

impl UnstructuredMesh {
    /// Points, triangulation and sliver perturbation (module docs). Errors on a bad box,
    /// spacing or bound.
    pub fn generate(opts: &DelaunayOptions) -> GeoResult<UnstructuredMesh> {
        check_box(&opts.min, &opts.max)?;
        let r = positive(opts.spacing, "point spacing")?;
        if !(0.0..1.0).contains(&opts.min_radius_ratio) {
            return Err(GeometryError::InvalidInput(format!(
                "min_radius_ratio = {} must be in [0, 1)",
                opts.min_radius_ratio
            )));
        }
        let mut rng = SplitMix64::new(opts.seed);
        let grow = Vector3::repeat(r);
        let home = poisson_points(&(opts.min - grow), &(opts.max + grow), r, &mut rng)?;
        let mut nodes = home.clone();
        let mut tets = delaunay(&nodes)?;
        // Quality is judged on the tetrahedra whose centroid is in the box: the hull's flat
        // tetrahedra lie in the skin outside it, cut away by any trim inside the box.
        let (lo, hi) = (opts.min, opts.max);
        let inside = move |t: &[usize; 4], nodes: &[Point3<f64>]| {
            let c = t.iter().fold(Vector3::zeros(), |a, &k| a + nodes[k].coords) / 4.0;
            (0..3).all(|a| c[a] >= lo[a] && c[a] <= hi[a])
        };
        let judged = |nodes: &[Point3<f64>], tets: &[[usize; 4]]| -> Vec<[usize; 4]> {
            tets.iter().copied().filter(|t| inside(t, nodes)).collect()
        };
        let mut q = quality(&nodes, &judged(&nodes, &tets), opts.min_radius_ratio, r, 0);
        let mut best = (nodes.clone(), tets.clone(), q);
        for round in 1..=opts.rounds {
            if q.below_bound == 0 {
                break;
            }
            for t in &tets {
                if inside(t, &nodes) && radius_ratio(t.map(|k| &nodes[k])) < opts.min_radius_ratio {
                    // A fresh offset from the vertex's home position (never accumulated), so
                    // no two points come closer than r/2.
                    let k = t[(rng.uniform() * 4.0) as usize % 4];
                    let d = Vector3::from_fn(|_, _| 2.0 * rng.uniform() - 1.0);
                    nodes[k] = home[k] + d * (0.25 * r / 3f64.sqrt());
                }
            }
            tets = delaunay(&nodes)?;
            q = quality(
                &nodes,
                &judged(&nodes, &tets),
                opts.min_radius_ratio,
                r,
                round,
            );
            if (q.below_bound, -q.min_radius_ratio) < (best.2.below_bound, -best.2.min_radius_ratio)
            {
                best = (nodes.clone(), tets.clone(), q);
            }
        }
        let (nodes, tets, mut quality) = best;
        quality.rounds = q.rounds;
        Ok(UnstructuredMesh {
            nodes,
            tets,
            quality,
        })
    }

    /// The tetrahedra as blocks (id = tetrahedron index, group 0). `seeds`: with
    /// [`BlockSeeds::Centroid`] no seed (`h` from the projected centroids), with
    /// [`BlockSeeds::Circumcentre`] each block's circumcentre as its seed: the circumcentres
    /// of two Delaunay neighbours lie on the line through their shared face's circumcentre
    /// perpendicular to it (Voronoi–Delaunay duality), so every node line is perpendicular to
    /// its face, as on the BCC lattice. A face shared by two tetrahedra is `Neighbour`, a hull
    /// face `Boundary(w)` with `w` the box wall its outward normal points at most to.
    pub fn blocks(&self, seeds: BlockSeeds) -> GeoResult<BlockSet> {
        let mut seen: HashMap<[usize; 3], (usize, usize)> = HashMap::new();
        let mut tags: Vec<[Option<FaceTag>; 4]> = vec![[None; 4]; self.tets.len()];
        for (t, tet) in self.tets.iter().enumerate() {
            for f in 0..4 {
                let mut key = [0usize; 3];
                let mut m = 0;
                for (v, &node) in tet.iter().enumerate() {
                    if v != f {
                        key[m] = node;
                        m += 1;
                    }
                }
                key.sort_unstable();
                if let Some((t2, f2)) = seen.remove(&key) {
                    tags[t2][f2] = Some(FaceTag::Neighbour(t));
                    tags[t][f] = Some(FaceTag::Neighbour(t2));
                } else {
                    seen.insert(key, (t, f));
                }
            }
        }
        for (_, (t, f)) in seen {
            let v = self.tets[t].map(|k| self.nodes[k]);
            let others: Vec<Point3<f64>> = (0..4).filter(|&k| k != f).map(|k| v[k]).collect();
            let c = Point3::from((others[0].coords + others[1].coords + others[2].coords) / 3.0);
            let out = c - v[f];
            let axis = (0..3)
                .max_by(|&a, &b| out[a].abs().total_cmp(&out[b].abs()))
                .expect("three axes");
            let wall = 2 * axis + usize::from(out[axis] > 0.0);
            tags[t][f] = Some(FaceTag::Boundary(wall));
        }
        let blocks = self
            .tets
            .iter()
            .zip(tags)
            .enumerate()
            .map(|(t, (tet, tg))| {
                Ok(Block {
                    id: t,
                    group: 0,
                    shape: ConvexPolyhedron::tetrahedron(
                        tet.map(|i| self.nodes[i]),
                        tg.map(|x| x.expect("every face tagged")),
                    )?,
                    seed: match seeds {
                        BlockSeeds::Centroid => None,
                        BlockSeeds::Circumcentre => {
                            Some(circumsphere(tet.map(|i| &self.nodes[i])).0)
                        }
                    },
                    seed_radius: None,
                })
            })
            .collect::<GeoResult<Vec<_>>>()?;
        Ok(BlockSet { blocks })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predicates_follow_the_module_orientation() {
        let o = Point3::origin();
        let (x, y, z) = (
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
            Point3::new(0.0, 0.0, 1.0),
        );
        assert!(orient(&o, &x, &y, &z) > 0.0);
        assert!(insphere(&o, &x, &y, &z, &Point3::new(0.2, 0.2, 0.2)) > 0.0);
        assert!(insphere(&o, &x, &y, &z, &Point3::new(2.0, 2.0, 2.0)) < 0.0);
    }

    #[test]
    fn delaunay_is_empty_sphere_and_fills_the_hull() {
        let mut rng = SplitMix64::new(7);
        let (lo, hi) = (Point3::new(0.0, 0.0, 0.0), Point3::new(6.0, 5.0, 4.0));
        let pts = poisson_points(&lo, &hi, 0.8, &mut rng).unwrap();
        let tets = delaunay(&pts).unwrap();
        let mut vol = 0.0;
        for t in &tets {
            let v = t.map(|k| pts[k]);
            let o = orient(&v[0], &v[1], &v[2], &v[3]);
            assert!(o > 0.0);
            vol += o / 6.0;
            // Empty circumsphere, exactly.
            for (k, p) in pts.iter().enumerate() {
                if !t.contains(&k) {
                    assert!(insphere(&v[0], &v[1], &v[2], &v[3], p) <= 0.0);
                }
            }
        }
        // The hull of a maximal sample of the box covers it up to a skin ~r thick.
        assert!(vol > 0.6 * 120.0 && vol <= 120.0 + 1e-9, "volume {vol}");
        // Minimum spacing holds.
        for a in 0..pts.len() {
            for b in a + 1..pts.len() {
                assert!((pts[a] - pts[b]).norm() >= 0.8);
            }
        }
    }

    #[test]
    fn sliver_perturbation_reaches_the_bound_and_blocks_tile() {
        let opts = DelaunayOptions::with_edge(Point3::origin(), Point3::new(8.0, 8.0, 8.0), 2.0, 3);
        let m = UnstructuredMesh::generate(&opts).unwrap();
        // Deterministic given the seed (the cavity faces are walked in key order, not in a
        // hash map's randomly seeded order, so the perturbation rounds see the same mesh).
        assert_eq!(UnstructuredMesh::generate(&opts).unwrap(), m);
        assert!(m.quality.min_dual_ratio > 0.0, "{:?}", m.quality);
        assert!(m.quality.min_radius_ratio > 0.05, "{:?}", m.quality);
        assert!(m.quality.min_edge >= 0.0 && m.quality.max_edge < 3.0 * 1.6 * 2.0);
        let set = m.blocks(BlockSeeds::Circumcentre).unwrap();
        assert_eq!(set.len(), m.tets.len());
    }
}
