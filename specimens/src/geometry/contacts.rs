//! Contacts between face-adjacent blocks, from the `FaceTag::Neighbour` tags of a tessellation.

use contact_api::geometry::ContactEnds;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::block::BlockSet;
use super::error::{GeoResult, GeometryError, finite};
use super::polyhedron::{FaceTag, polygon_measures};

/// How the contact length `h` is measured (docs/models/springnetwork.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LengthRule {
    /// `Seed` when both blocks have a seed, `CentroidProjected` otherwise (the project rule).
    #[default]
    Auto,
    /// `h = (p_j − p_i)·n` with `p` the seeds; an error if a block has none.
    Seed,
    /// `h = (c_j − c_i)·n` with `c` the block centroids.
    CentroidProjected,
    /// `h = |c_j − c_i|` (under-stiffens by cos θ; for matching other codes only).
    CentroidDistance,
}

/// Options of [`face_contacts`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactOptions {
    /// Contacts whose area is below this fraction of the smaller of the two blocks' total
    /// surface areas are not made (PFC `facet-total`, docs/protocols.md §3: 0.01).
    pub min_area_fraction: f64,
    /// Rule for `h`.
    pub length_rule: LengthRule,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions {
            min_area_fraction: 0.01,
            length_rule: LengthRule::Auto,
        }
    }
}

/// A contact between two face-adjacent blocks; all of them are bonded at creation, and their
/// geometry (area, `h`) is meant to be frozen while bonded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlockContact {
    /// Index of end 1 in [`BlockSet::blocks`] (`i < j`).
    pub i: usize,
    /// Index of end 2 in [`BlockSet::blocks`].
    pub j: usize,
    /// Shared-face area (m²): the mean of the areas seen from both blocks.
    pub area: f64,
    /// Shared-face area centroid (m): the mean of both sides' centroids.
    pub centroid: Point3<f64>,
    /// Unit normal from block `i` to block `j` (the outward normal of `i`'s face).
    pub normal: Vector3<f64>,
    /// Lattice length `h` (m), > 0, per the [`LengthRule`].
    pub h: f64,
    /// `|A_i − A_j| / A`: disagreement of the two sides' face areas (round-off for a
    /// conforming tessellation; 1 when only one side has the face).
    pub area_mismatch: f64,
}

impl BlockContact {
    /// The contact's ends as a model sees them: `Faces { area, length: h }`.
    pub fn ends(&self) -> ContactEnds {
        ContactEnds::Faces {
            area: self.area,
            length: self.h,
        }
    }
}

/// Counts from [`face_contacts`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactStats {
    /// Contacts made.
    pub contacts: usize,
    /// Adjacent pairs skipped by the area filter.
    pub below_area_filter: usize,
    /// Pairs where only one block has a face toward the other (tiny faces lost to the clip
    /// tolerance); made from the one side if they pass the filter.
    pub one_sided: usize,
    /// Pairs skipped because `h ≤ 0` (e.g. a seed outside its own cell).
    pub non_positive_length: usize,
    /// Largest `area_mismatch` among the contacts made.
    pub max_area_mismatch: f64,
}

struct Side {
    area: f64,
    normal: Vector3<f64>,
    centroid: Point3<f64>,
}

/// All contacts between blocks of `set` that share a face (a face of `i` tagged
/// `Neighbour(id_j)` while block `id_j` exists), with the area filter and `h` of `opts`.
///
/// Sorted by `(i, j)`. Errors on an invalid option, or for `LengthRule::Seed` when a block has
/// no seed.
pub fn face_contacts(
    set: &BlockSet,
    opts: &ContactOptions,
) -> GeoResult<(Vec<BlockContact>, ContactStats)> {
    let frac = finite(opts.min_area_fraction, "min_area_fraction")?;
    if frac < 0.0 {
        return Err(GeometryError::InvalidInput(
            "min_area_fraction must be ≥ 0".into(),
        ));
    }
    let index = set.index_of_ids();
    // (i, j, side of i) for every face toward an existing neighbour; merged below.
    let mut halves: Vec<(usize, usize, Side)> = Vec::new();
    let mut surface = Vec::with_capacity(set.len());
    for (i, b) in set.blocks.iter().enumerate() {
        surface.push(b.shape.surface_area());
        for f in b.shape.faces() {
            if let FaceTag::Neighbour(id) = f.tag
                && let Some(&j) = index.get(&id)
                && j != i
            {
                let (area, _, centroid) = polygon_measures(b.shape.vertices(), &f.vertices);
                halves.push((
                    i,
                    j,
                    Side {
                        area,
                        normal: f.plane.normal.into_inner(),
                        centroid,
                    },
                ));
            }
        }
    }
    // Key every half by the unordered pair; sides of i come first when i < j.
    halves.sort_by(|a, b| {
        (a.0.min(a.1), a.0.max(a.1), a.0 > a.1).cmp(&(b.0.min(b.1), b.0.max(b.1), b.0 > b.1))
    });
    let centroids: Vec<Point3<f64>> = set.blocks.iter().map(|b| b.shape.centroid()).collect();
    let mut stats = ContactStats::default();
    let mut out = Vec::new();
    let mut k = 0;
    while k < halves.len() {
        let (a, b) = (halves[k].0, halves[k].1);
        let (lo, hi) = (a.min(b), a.max(b));
        // Sum all faces of one side toward the other (normally one face).
        let mut from_lo: Option<Side> = None;
        let mut from_hi: Option<Side> = None;
        while k < halves.len()
            && halves[k].0.min(halves[k].1) == lo
            && halves[k].0.max(halves[k].1) == hi
        {
            let (s, _, ref side) = halves[k];
            let slot = if s == lo { &mut from_lo } else { &mut from_hi };
            match slot {
                None => {
                    *slot = Some(Side {
                        area: side.area,
                        normal: side.normal,
                        centroid: side.centroid,
                    })
                }
                Some(acc) => {
                    let t = acc.area + side.area;
                    if t > 0.0 {
                        acc.centroid = Point3::from(
                            (acc.centroid.coords * acc.area + side.centroid.coords * side.area) / t,
                        );
                    }
                    acc.area = t;
                }
            }
            k += 1;
        }
        let (area, centroid, normal, mismatch) = match (&from_lo, &from_hi) {
            (Some(p), Some(q)) => {
                let area = 0.5 * (p.area + q.area);
                let n = p.normal - q.normal;
                let n = if n.norm() > 0.0 {
                    n.normalize()
                } else {
                    p.normal
                };
                let c = Point3::from((p.centroid.coords + q.centroid.coords) * 0.5);
                let mm = if area > 0.0 {
                    (p.area - q.area).abs() / area
                } else {
                    0.0
                };
                (area, c, n, mm)
            }
            (Some(p), None) => {
                stats.one_sided += 1;
                (p.area, p.centroid, p.normal, 1.0)
            }
            (None, Some(q)) => {
                stats.one_sided += 1;
                (q.area, q.centroid, -q.normal, 1.0)
            }
            (None, None) => continue,
        };
        if !(area > 0.0) || area < frac * surface[lo].min(surface[hi]) {
            stats.below_area_filter += 1;
            continue;
        }
        let (bl, bh) = (&set.blocks[lo], &set.blocks[hi]);
        let rule = match opts.length_rule {
            LengthRule::Auto if bl.seed.is_some() && bh.seed.is_some() => LengthRule::Seed,
            LengthRule::Auto => LengthRule::CentroidProjected,
            r => r,
        };
        let h = match rule {
            LengthRule::Seed => match (bl.seed, bh.seed) {
                (Some(p), Some(q)) => (q - p).dot(&normal),
                _ => {
                    return Err(GeometryError::InvalidInput(format!(
                        "LengthRule::Seed but block {} or {} has no seed",
                        bl.id, bh.id
                    )));
                }
            },
            LengthRule::CentroidDistance => (centroids[hi] - centroids[lo]).norm(),
            _ => (centroids[hi] - centroids[lo]).dot(&normal),
        };
        if !(h > 0.0) {
            stats.non_positive_length += 1;
            continue;
        }
        stats.max_area_mismatch = stats.max_area_mismatch.max(mismatch);
        out.push(BlockContact {
            i: lo,
            j: hi,
            area,
            centroid,
            normal,
            h,
            area_mismatch: mismatch,
        });
    }
    stats.contacts = out.len();
    Ok((out, stats))
}

/// For each block, how many of `contacts` it takes part in.
pub fn contact_counts(n_blocks: usize, contacts: &[BlockContact]) -> Vec<usize> {
    let mut c = vec![0; n_blocks];
    for k in contacts {
        c[k.i] += 1;
        c[k.j] += 1;
    }
    c
}
