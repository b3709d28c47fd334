//! Trimming block sets to a faceted cylinder, sliver removal, and selection by cylinder.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use nalgebra::{Point3, Unit, Vector3};

use super::block::BlockSet;
use super::error::{GeoResult, GeometryError, finite, positive};
use super::plane::Plane;
use super::polyhedron::{ClipOutcome, FaceTag};

/// Default number of side facets of a trimming cylinder: 64 (the inscribed 64-gon has 0.16 %
/// less cross-section area than the circle).
pub const DEFAULT_FACETS: usize = 64;

/// A finite circular cylinder, faceted by `facets` side planes.
///
/// The faceted solid is the prism over the regular `facets`-gon *inscribed* in the circle of
/// radius `radius` (its vertices lie on the circle), between two caps at `±height/2` from
/// `centre` along `axis`. Clip tags: `Clip(k)` for side facet `k` (`k < facets`, facet `k`
/// centred at angle `2π(k + ½)/facets` from the first perpendicular axis), `Clip(facets)` for the
/// bottom cap and `Clip(facets + 1)` for the top cap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    /// Centre of the axis segment (m).
    pub centre: Point3<f64>,
    /// Axis direction (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Radius (m) of the circle through the facet vertices.
    pub radius: f64,
    /// Height (m), cap to cap.
    pub height: f64,
    /// Number of side facets (≥ 3).
    pub facets: usize,
}

impl Cylinder {
    /// A cylinder along z with [`DEFAULT_FACETS`] facets.
    pub fn along_z(centre: Point3<f64>, radius: f64, height: f64) -> Cylinder {
        Cylinder {
            centre,
            axis: Vector3::z_axis(),
            radius,
            height,
            facets: DEFAULT_FACETS,
        }
    }

    fn frame(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let a = self.axis.into_inner();
        let helper = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = (helper - a * a.dot(&helper)).normalize();
        let v = a.cross(&u);
        (u, v, a)
    }

    fn check(&self) -> GeoResult<()> {
        positive(self.radius, "cylinder radius")?;
        positive(self.height, "cylinder height")?;
        for c in self.centre.iter().chain(self.axis.iter()) {
            finite(*c, "cylinder centre/axis")?;
        }
        if self.facets < 3 {
            return Err(GeometryError::InvalidInput(format!(
                "a cylinder needs at least 3 facets, got {}",
                self.facets
            )));
        }
        Ok(())
    }

    /// The clip planes (outward normals) with their tags: the side facets, then bottom and top.
    pub fn planes(&self) -> GeoResult<Vec<(Plane, FaceTag)>> {
        self.check()?;
        let (u, v, a) = self.frame();
        let n = self.facets;
        let apothem = self.radius * (PI / n as f64).cos();
        let mut out = Vec::with_capacity(n + 2);
        for k in 0..n {
            let phi = 2.0 * PI * (k as f64 + 0.5) / n as f64;
            let normal = u * phi.cos() + v * phi.sin();
            let p = self.centre + normal * apothem;
            out.push((Plane::from_point_normal(&p, normal)?, FaceTag::Clip(k)));
        }
        let half = 0.5 * self.height;
        out.push((
            Plane::from_point_normal(&(self.centre - a * half), -a)?,
            FaceTag::Clip(n),
        ));
        out.push((
            Plane::from_point_normal(&(self.centre + a * half), a)?,
            FaceTag::Clip(n + 1),
        ));
        Ok(out)
    }

    /// Volume of the faceted solid (m³): `½·N·R²·sin(2π/N)·height`.
    pub fn faceted_volume(&self) -> f64 {
        let n = self.facets as f64;
        0.5 * n * self.radius * self.radius * (2.0 * PI / n).sin() * self.height
    }

    /// True when `p` is inside the *circular* cylinder (radius and caps), within `tol` (m).
    pub fn contains(&self, p: &Point3<f64>, tol: f64) -> bool {
        let d = p - self.centre;
        let along = d.dot(&self.axis);
        let radial = (d - self.axis.into_inner() * along).norm();
        along.abs() <= 0.5 * self.height + tol && radial <= self.radius + tol
    }
}

/// Sliver thresholds (docs/protocols.md §3: aspect ratio > 10, volume < 1e-5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SliverRule {
    /// Blocks with a volume below this (m³, absolute) are slivers.
    pub min_volume: f64,
    /// Blocks with an aspect ratio ([`MassProperties::aspect_ratio`](super::MassProperties::aspect_ratio))
    /// above this are slivers.
    pub max_aspect_ratio: f64,
    /// In [`trim_to_cylinder`], a cut piece whose volume is below this fraction of the block's
    /// volume before the cut is a sliver too (default 0: docs/protocols.md §3 gives only absolute
    /// thresholds; PFC's `rblock cut` uses `size relative 0.05` by default).
    pub min_volume_fraction: f64,
    /// In [`trim_to_cylinder`], test only the blocks that the trim cut (default `true`), so that
    /// an elongated but uncut interior block is never deleted (which would leave a void).
    pub only_cut: bool,
    /// In [`trim_to_cylinder`], a piece with a face on a cap of the cylinder and a volume of at
    /// least [`Self::min_volume`] is never a sliver, whatever its aspect ratio (default
    /// `false`, the deck's rule). Such pieces become the platen blocks, which are
    /// held, so their shape sets neither the timestep nor the settling; deleting them leaves
    /// holes in the cap, and the platen stress (force over the cap faces) then over-counts by
    /// the missing fraction (2–3 % on the edge-3 Delaunay cylinder, 10–13 % on BCC).
    #[serde(default)]
    pub keep_cap_pieces: bool,
}

impl Default for SliverRule {
    fn default() -> Self {
        SliverRule {
            min_volume: 1e-5,
            max_aspect_ratio: 10.0,
            min_volume_fraction: 0.0,
            only_cut: true,
            keep_cap_pieces: false,
        }
    }
}

impl SliverRule {
    /// True when a block of this volume (m³) and aspect ratio is a sliver.
    pub fn is_sliver(&self, volume: f64, aspect_ratio: f64) -> bool {
        !(volume >= self.min_volume) || !(aspect_ratio <= self.max_aspect_ratio)
    }
}

/// What [`trim_to_cylinder`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TrimReport {
    /// Blocks left.
    pub kept: usize,
    /// Of the kept, blocks that were cut by a cylinder plane.
    pub cut: usize,
    /// Blocks wholly outside, deleted.
    pub outside: usize,
    /// Blocks deleted as slivers.
    pub slivers: usize,
}

/// Clips every block to the faceted cylinder (so the specimen surface is exactly the faceted
/// cylinder), deletes blocks left empty, then deletes slivers per `rule` (only among the blocks
/// that were cut, unless `rule.only_cut` is false). New faces carry the cylinder's `Clip` tags. Face tags of the survivors
/// still name deleted neighbours; contacts are only made between blocks that both exist.
pub fn trim_to_cylinder(
    set: &mut BlockSet,
    cylinder: &Cylinder,
    rule: &SliverRule,
) -> GeoResult<TrimReport> {
    let planes = cylinder.planes()?;
    if !(0.0..1.0).contains(&rule.min_volume_fraction) {
        return Err(GeometryError::InvalidInput(format!(
            "min_volume_fraction = {} must be in [0, 1)",
            rule.min_volume_fraction
        )));
    }
    let mut report = TrimReport::default();
    let mut keep = vec![true; set.blocks.len()];
    for (k, b) in set.blocks.iter_mut().enumerate() {
        let mut was_cut = false;
        let v0 = if rule.min_volume_fraction > 0.0 {
            b.shape.volume()
        } else {
            0.0
        };
        for (plane, tag) in &planes {
            match b.shape.clip(plane, *tag) {
                ClipOutcome::Untouched => {}
                ClipOutcome::Cut => was_cut = true,
                ClipOutcome::Removed => {
                    keep[k] = false;
                    report.outside += 1;
                    break;
                }
            }
        }
        let on_cap = || {
            let nf = cylinder.facets;
            b.shape
                .faces()
                .iter()
                .any(|f| f.tag == FaceTag::Clip(nf) || f.tag == FaceTag::Clip(nf + 1))
        };
        if keep[k] {
            let m = b.shape.mass_properties();
            let small_piece = was_cut && !(m.volume >= rule.min_volume_fraction * v0);
            let platen_piece = rule.keep_cap_pieces && m.volume >= rule.min_volume && on_cap();
            if platen_piece {
                report.cut += 1;
            } else if small_piece
                || ((was_cut || !rule.only_cut) && rule.is_sliver(m.volume, m.aspect_ratio()))
            {
                keep[k] = false;
                report.slivers += 1;
            } else if was_cut {
                report.cut += 1;
            }
        }
    }
    let mut it = keep.iter();
    set.retain(|_| *it.next().expect("one flag per block"));
    report.kept = set.len();
    Ok(report)
}

/// Deletes the slivers of a set per `rule` (every block, whatever `only_cut`); returns how many.
pub fn remove_slivers(set: &mut BlockSet, rule: &SliverRule) -> usize {
    set.retain(|b| {
        let m = b.shape.mass_properties();
        !rule.is_sliver(m.volume, m.aspect_ratio())
    })
}

/// Ids of the blocks whose centroid lies inside the circular `cylinder` (e.g. the blocks of a
/// hole to delete later, docs/protocols.md §4).
pub fn ids_with_centroid_inside(set: &BlockSet, cylinder: &Cylinder) -> Vec<usize> {
    set.blocks
        .iter()
        .filter(|b| cylinder.contains(&b.shape.centroid(), 0.0))
        .map(|b| b.id)
        .collect()
}
