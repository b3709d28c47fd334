//! A randomised tetrahedral mesh of a box: a cubic grid cut into tetrahedra, with seeded node
//! jitter. Two lattices ([`TetLattice`]):
//! * **Kuhn** (Freudenthal): 6 tetrahedra per cube; the target edge length `h` is the length
//!   of the axis-parallel edges, face and body diagonals are √2 and √3 times longer; blocks
//!   have no seed.
//! * **BCC** ([`super::bcc`]): 12 disphenoids per cube (edges `h` and `(√3/2)·h`), halves on the
//!   box surface; each block's seed is its lattice node. On the unjittered lattice every node
//!   line is perpendicular to the face it crosses, so the spring network passes the patch test
//!   exactly (the Kuhn lattice does not: its neighbour centroid lines are oblique).
//!
//! * Grid: `n_a = ceil(L_a/h)` cells per axis, spacing `h_a = L_a/n_a ≤ h`.
//! * Jitter: every coordinate of an interior node moves by a uniform amount in `[−J·h_a, J·h_a]`;
//!   a node on one box face moves only tangentially; nodes on box edges and corners stay fixed,
//!   so the box surface is reproduced exactly.
//! * Repair: on a Kuhn mesh the worst case of that jitter is `6V/(h_x h_y h_z) = 1 − 6J`
//!   ([`kuhn_volume_bound`]), which is ≤ 0 from `J = 1/6`, although such tetrahedra are rare. So
//!   after jittering, the jitter of the four nodes of every tetrahedron whose volume over its
//!   nominal volume is below [`TetMeshOptions::min_volume_ratio`] is halved, repeatedly (at
//!   most 64 rounds), until none is left.
//! * Quality, guaranteed for any seed: volume over nominal volume `≥ min_volume_ratio`
//!   (default 0.1; no tetrahedron inverts); on a Kuhn mesh also max edge / min edge ≤
//!   [`edge_ratio_bound`] (4.04 for J = 0.2 on a cubic grid).

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

use nalgebra::{Matrix3, Point3, Vector3};

use super::bcc::{BccLattice, TetNode};
use super::block::{Block, BlockSet};
use super::error::{GeoResult, GeometryError, check_box, finite, positive};
use super::polyhedron::{ConvexPolyhedron, FaceTag};
use super::rng::SplitMix64;

/// Largest number of tetrahedra a mesh may have (guards against absurd inputs).
pub const MAX_TETS: usize = 20_000_000;

/// Options of [`TetMesh::generate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TetMeshOptions {
    /// Box lower corner (m).
    pub min: Point3<f64>,
    /// Box upper corner (m).
    pub max: Point3<f64>,
    /// Target edge length `h` (m): the grid spacing is `L/ceil(L/h)` per axis.
    pub edge: f64,
    /// Jitter amplitude `J` as a fraction of the spacing, in `[0, 0.25)`; 0.2 recommended.
    pub jitter: f64,
    /// RNG seed.
    pub seed: u64,
    /// Guaranteed lower bound on `6V/(h_x h_y h_z)` (1 without jitter), in `[0, 0.9]`; nodes of
    /// worse tetrahedra get their jitter halved until none is left. 0.1 by default.
    pub min_volume_ratio: f64,
    /// The lattice that is jittered: [`TetLattice::Kuhn`] (default) or [`TetLattice::Bcc`].
    #[serde(default)]
    pub lattice: TetLattice,
}

/// The cubic lattice a [`TetMesh`] subdivides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TetLattice {
    /// Kuhn (Freudenthal): 6 tetrahedra per cube, edges `h`, `√2·h`, `√3·h`; blocks without a
    /// seed (`h` from trimmed centroids). Neighbour centroid lines are oblique to their faces.
    #[default]
    Kuhn,
    /// Body-centred cubic ([`super::bcc`]): 12 disphenoids per cube with edges `h` and
    /// `(√3/2)·h`, halves on the box surface; each block's seed is its lattice node, and on the
    /// unjittered lattice every node line is perpendicular to its face.
    Bcc,
    /// No lattice: the unstructured Delaunay mesh of [`super::delaunay`] (a well-spaced random
    /// point set, mean edge about `h`); blocks without a seed. Jitter does not apply, and
    /// [`TetMesh::generate`] refuses it (use [`super::delaunay::UnstructuredMesh`]).
    Delaunay,
}

impl TetMeshOptions {
    /// Options with jitter 0.2 and `min_volume_ratio` 0.1.
    pub fn new(min: Point3<f64>, max: Point3<f64>, edge: f64, seed: u64) -> Self {
        TetMeshOptions {
            min,
            max,
            edge,
            jitter: 0.2,
            seed,
            min_volume_ratio: 0.1,
            lattice: TetLattice::Kuhn,
        }
    }
}

/// A conforming tetrahedral mesh of a box.
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    /// Node positions (m).
    pub nodes: Vec<Point3<f64>>,
    /// Tetrahedra as node indices, positively oriented (`(b−a)·((c−a)×(d−a)) > 0`).
    pub tets: Vec<[usize; 4]>,
    /// Cells per axis.
    pub divisions: [usize; 3],
    /// Grid spacing per axis (m).
    pub spacing: Vector3<f64>,
    /// Box lower corner (m).
    pub min: Point3<f64>,
    /// Box upper corner (m).
    pub max: Point3<f64>,
    /// Number of nodes whose jitter was reduced by the repair.
    pub repaired_nodes: usize,
    /// Per tetrahedron: cell volume `h_x h_y h_z` over its nominal volume (6 on a Kuhn mesh,
    /// 12 for a BCC disphenoid, 24 for a half disphenoid), so `volume_scale·V/(h_x h_y h_z)`
    /// is 1 before jitter.
    pub volume_scale: Vec<f64>,
    /// Per tetrahedron, how its node (the block seed) is placed; `None` for a Kuhn mesh, whose
    /// blocks have no seed (their `h` comes from the centroids, docs/models/springnetwork.md §1).
    pub node_rule: Option<Vec<TetNode>>,
}

/// Quality figures of a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TetQuality {
    /// Smallest volume over nominal volume, `volume_scale·V/(h_x h_y h_z)` (1 unjittered).
    pub min_volume_ratio: f64,
    /// Largest `6V/(h_x h_y h_z)`.
    pub max_volume_ratio: f64,
    /// Shortest edge (m).
    pub min_edge: f64,
    /// Longest edge (m).
    pub max_edge: f64,
    /// Largest per-tetrahedron ratio longest / shortest edge.
    pub max_tet_edge_ratio: f64,
}

/// A rigorous lower bound on `6V/(h_x h_y h_z)` of a Kuhn tetrahedron whose four vertices are
/// each moved by at most `J·h_a` along each axis `a`.
///
/// After scaling each axis by `1/h_a` the volume is `det(v₁−v₀, v₂−v₀, v₃−v₀)/6`, which is affine
/// in each of the 12 jitter coordinates (each appears in one row only), so its minimum over the
/// box of jitters is attained at one of the 2¹² corners, all of which are evaluated. The six Kuhn
/// tetrahedra of a cell are images of each other under axis permutations, so one suffices.
/// The result is `1 − 6J` (tested): positive, so no inversion is possible, only for `J < 1/6`.
pub fn kuhn_volume_bound(jitter: f64) -> f64 {
    let base = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(1.0, 1.0, 1.0),
    ];
    let mut best = f64::INFINITY;
    for m in 0u32..4096 {
        let mut p = base;
        for (k, pk) in p.iter_mut().enumerate() {
            for a in 0..3 {
                pk[a] += if (m >> (3 * k + a)) & 1 == 1 {
                    jitter
                } else {
                    -jitter
                };
            }
        }
        let d = Matrix3::from_columns(&[p[1] - p[0], p[2] - p[0], p[3] - p[0]]).determinant();
        best = best.min(d);
    }
    best
}

/// Upper bound on max edge / min edge of a Kuhn mesh with spacing `spacing` and jitter `J`:
/// `(1+2J)·|h| / ((1−2J)·min_a h_a)` (every edge has a component of nominal length `h_a` on some
/// axis, and the body diagonal is the longest nominal edge). For a cubic grid and J = 0.2: 4.04.
pub fn edge_ratio_bound(jitter: f64, spacing: &Vector3<f64>) -> f64 {
    (1.0 + 2.0 * jitter) * spacing.norm() / ((1.0 - 2.0 * jitter) * spacing.min())
}

/// The Kuhn subdivision of a `div` grid: node grid indices (half-spacing units, corners only,
/// `i + (n_x+1)·(j + (n_y+1)·k)` order) and 6 positively oriented tetrahedra per cube.
fn kuhn_lattice(div: [usize; 3]) -> (Vec<[usize; 3]>, Vec<[usize; 4]>) {
    let (nx, ny, nz) = (div[0] + 1, div[1] + 1, div[2] + 1);
    let node = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let mut index = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                index.push([2 * i, 2 * j, 2 * k]);
            }
        }
    }
    let perms: [[usize; 3]; 6] = [
        [0, 1, 2],
        [1, 2, 0],
        [2, 0, 1],
        [0, 2, 1],
        [2, 1, 0],
        [1, 0, 2],
    ];
    let mut tets = Vec::with_capacity(div[0] * div[1] * div[2] * 6);
    for k in 0..div[2] {
        for j in 0..div[1] {
            for i in 0..div[0] {
                for (pi, perm) in perms.iter().enumerate() {
                    let mut c = [i, j, k];
                    let mut t = [node(c[0], c[1], c[2]); 4];
                    for (step, &a) in perm.iter().enumerate() {
                        c[a] += 1;
                        t[step + 1] = node(c[0], c[1], c[2]);
                    }
                    if pi >= 3 {
                        // Odd permutation: negative orientation before the swap.
                        t.swap(2, 3);
                    }
                    tets.push(t);
                }
            }
        }
    }
    (index, tets)
}

impl TetMesh {
    /// Builds the jittered Kuhn mesh (see the module docs). Deterministic given `opts.seed`.
    pub fn generate(opts: &TetMeshOptions) -> GeoResult<TetMesh> {
        let h = positive(opts.edge, "edge length")?;
        let jitter = finite(opts.jitter, "jitter")?;
        if !(0.0..0.25).contains(&jitter) {
            return Err(GeometryError::InvalidInput(format!(
                "jitter = {jitter} must be in [0, 0.25) (0.2 recommended)"
            )));
        }
        let mut div = [0usize; 3];
        let mut spacing = Vector3::zeros();
        check_box(&opts.min, &opts.max)?;
        for a in 0..3 {
            let len = opts.max[a] - opts.min[a];
            let n = (len / h).ceil();
            if !(1.0..1e6).contains(&n) {
                return Err(GeometryError::InvalidInput(format!(
                    "edge {h} gives {n} cells on axis {a}"
                )));
            }
            div[a] = n as usize;
            spacing[a] = len / n;
        }
        let cells = div[0] * div[1] * div[2];
        let per_cell = match opts.lattice {
            TetLattice::Kuhn => 6,
            TetLattice::Bcc => 12,
            TetLattice::Delaunay => {
                return Err(GeometryError::InvalidInput(
                    "the delaunay lattice is built by geometry::delaunay, not TetMesh".into(),
                ));
            }
        };
        if cells.saturating_mul(per_cell) > MAX_TETS {
            return Err(GeometryError::InvalidInput(format!(
                "{} tetrahedra exceed the limit {MAX_TETS}",
                cells.saturating_mul(per_cell)
            )));
        }
        let q_min = finite(opts.min_volume_ratio, "min_volume_ratio")?;
        if !(0.0..=0.9).contains(&q_min) {
            return Err(GeometryError::InvalidInput(format!(
                "min_volume_ratio = {q_min} must be in [0, 0.9]"
            )));
        }
        // Node grid in half-spacing units, tetrahedra, their volume scale and node rule.
        let (index, mut tets, volume_scale, node_rule) = match opts.lattice {
            TetLattice::Kuhn => {
                let (index, tets) = kuhn_lattice(div);
                let n = tets.len();
                (index, tets, vec![6.0; n], None)
            }
            TetLattice::Delaunay => unreachable!("refused above"),
            TetLattice::Bcc => {
                let lat = BccLattice::new(div);
                let rules = lat
                    .node_rule
                    .iter()
                    .zip(&lat.face)
                    .map(|(r, f)| match (*r, *f) {
                        (TetNode::Mirrored { centre, edge, .. }, Some((axis, side))) => {
                            TetNode::Mirrored {
                                centre,
                                edge,
                                axis,
                                at: if side == 0 {
                                    opts.min[axis]
                                } else {
                                    opts.max[axis]
                                },
                            }
                        }
                        (r, _) => r,
                    })
                    .collect();
                (lat.index, lat.tets, lat.volume_scale, Some(rules))
            }
        };
        if tets.len() > MAX_TETS {
            return Err(GeometryError::InvalidInput(format!(
                "{} tetrahedra exceed the limit {MAX_TETS}",
                tets.len()
            )));
        }
        let mut rng = SplitMix64::new(opts.seed);
        let mut nodes = Vec::with_capacity(index.len());
        let mut disp = Vec::with_capacity(index.len());
        for idx in &index {
            let on: [bool; 3] = [0, 1, 2].map(|a| idx[a] == 0 || idx[a] == 2 * div[a]);
            let n_on = on.iter().filter(|&&b| b).count();
            let mut p = Point3::origin();
            let mut u = Vector3::zeros();
            for a in 0..3 {
                // Exact box coordinates on the boundary; draws in a fixed order.
                p[a] = if idx[a] == 2 * div[a] {
                    opts.max[a]
                } else {
                    opts.min[a] + idx[a] as f64 * (0.5 * spacing[a])
                };
                let r = rng.range(-jitter, jitter);
                if n_on <= 1 && !on[a] {
                    u[a] = r * spacing[a];
                }
            }
            nodes.push(p);
            disp.push(u);
        }
        // Positive orientation, decided on the unjittered lattice.
        for t in tets.iter_mut() {
            let [a, b, c, d] = t.map(|i| nodes[i]);
            if (b - a).dot(&(c - a).cross(&(d - a))) < 0.0 {
                t.swap(2, 3);
            }
        }
        let grid = nodes;
        let place = |disp: &[Vector3<f64>]| -> Vec<Point3<f64>> {
            grid.iter().zip(disp).map(|(p, u)| p + u).collect()
        };
        let mut mesh = TetMesh {
            nodes: place(&disp),
            tets,
            divisions: div,
            spacing,
            min: opts.min,
            max: opts.max,
            repaired_nodes: 0,
            volume_scale,
            node_rule,
        };
        let cell = spacing.x * spacing.y * spacing.z;
        let mut repaired = vec![false; disp.len()];
        for round in 0..=64 {
            let bad: Vec<usize> = (0..mesh.tets.len())
                .filter(|&t| !(mesh.volume_scale[t] * mesh.tet_volume(t) / cell >= q_min))
                .collect();
            if bad.is_empty() {
                break;
            }
            if round == 64 {
                return Err(GeometryError::InvalidInput(format!(
                    "{} tetrahedra still below min_volume_ratio {q_min} after 64 repair rounds",
                    bad.len()
                )));
            }
            let mut mark = vec![false; disp.len()];
            for t in bad {
                for &n in &mesh.tets[t] {
                    mark[n] = true;
                }
            }
            for (k, m) in mark.iter().enumerate() {
                if *m {
                    disp[k] *= 0.5;
                    repaired[k] = true;
                }
            }
            mesh.nodes = place(&disp);
        }
        mesh.repaired_nodes = repaired.iter().filter(|&&r| r).count();
        Ok(mesh)
    }

    /// The lattice node (m) of tetrahedron `t`, its block seed: see [`TetNode`]; `None` on a
    /// Kuhn mesh.
    pub fn node(&self, t: usize) -> Option<Point3<f64>> {
        self.node_rule
            .as_ref()
            .map(|r| r[t].position(&self.nodes, &self.tets[t]))
    }

    /// Signed volume (m³) of tetrahedron `t`.
    pub fn tet_volume(&self, t: usize) -> f64 {
        let [a, b, c, d] = self.tets[t].map(|i| self.nodes[i]);
        (b - a).dot(&(c - a).cross(&(d - a))) / 6.0
    }

    /// Volume ratios and edge lengths over the mesh.
    pub fn quality(&self) -> TetQuality {
        let cell = self.spacing.x * self.spacing.y * self.spacing.z;
        let mut q = TetQuality {
            min_volume_ratio: f64::INFINITY,
            max_volume_ratio: f64::NEG_INFINITY,
            min_edge: f64::INFINITY,
            max_edge: 0.0,
            max_tet_edge_ratio: 0.0,
        };
        for t in 0..self.tets.len() {
            let r = self.volume_scale[t] * self.tet_volume(t) / cell;
            q.min_volume_ratio = q.min_volume_ratio.min(r);
            q.max_volume_ratio = q.max_volume_ratio.max(r);
            let v = self.tets[t].map(|i| self.nodes[i]);
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for a in 0..4 {
                for b in a + 1..4 {
                    let l = (v[a] - v[b]).norm();
                    lo = lo.min(l);
                    hi = hi.max(l);
                }
            }
            q.min_edge = q.min_edge.min(lo);
            q.max_edge = q.max_edge.max(hi);
            q.max_tet_edge_ratio = q.max_tet_edge_ratio.max(hi / lo);
        }
        q
    }

    /// Face adjacency: for each tetrahedron and each local face `f` (opposite local vertex `f`),
    /// its tag: `Neighbour(t')` for a face shared with tetrahedron `t'`, `Boundary(w)` for a face
    /// on box wall `w` (see [`FaceTag`]). Errors if a face is shared by more than two
    /// tetrahedra or an unshared face is not on the box surface.
    pub fn face_tags(&self) -> GeoResult<Vec<[FaceTag; 4]>> {
        let mut seen: HashMap<[usize; 3], (usize, usize)> =
            HashMap::with_capacity(self.tets.len() * 2);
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
                    if tags[t2][f2].is_some() || tags[t][f].is_some() {
                        return Err(GeometryError::InvalidInput(format!(
                            "face {key:?} shared by more than two tetrahedra"
                        )));
                    }
                    tags[t2][f2] = Some(FaceTag::Neighbour(t));
                    tags[t][f] = Some(FaceTag::Neighbour(t2));
                } else {
                    seen.insert(key, (t, f));
                }
            }
        }
        for (key, (t, f)) in seen {
            if tags[t][f].is_some() {
                return Err(GeometryError::InvalidInput(format!(
                    "face {key:?} shared by more than two tetrahedra"
                )));
            }
            let wall = (0..6).find(|&w| {
                let a = w / 2;
                let x = if w % 2 == 0 { self.min[a] } else { self.max[a] };
                key.iter().all(|&n| self.nodes[n][a] == x)
            });
            match wall {
                Some(w) => tags[t][f] = Some(FaceTag::Boundary(w)),
                None => {
                    return Err(GeometryError::InvalidInput(format!(
                        "face {key:?} of tetrahedron {t} is unshared but not on the box"
                    )));
                }
            }
        }
        Ok(tags
            .into_iter()
            .map(|t| t.map(|x| x.expect("every face tagged")))
            .collect())
    }

    /// The tetrahedra as blocks (id = tetrahedron index, group 0), faces tagged as in
    /// [`Self::face_tags`]; seeds from [`Self::node`] on a BCC mesh, none on a Kuhn mesh.
    pub fn blocks(&self) -> GeoResult<BlockSet> {
        let tags = self.face_tags()?;
        let blocks = self
            .tets
            .iter()
            .zip(tags)
            .enumerate()
            .map(|(t, (tet, tg))| {
                Ok(Block {
                    id: t,
                    group: 0,
                    shape: ConvexPolyhedron::tetrahedron(tet.map(|i| self.nodes[i]), tg)?,
                    seed: self.node(t),
                    seed_radius: None,
                })
            })
            .collect::<GeoResult<Vec<_>>>()?;
        Ok(BlockSet { blocks })
    }
}
