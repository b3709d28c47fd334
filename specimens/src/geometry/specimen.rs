//! Ready-made block specimens: the cylinders of docs/protocols.md §3 (tetrahedral and Laguerre).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::block::BlockSet;
use super::contacts::{BlockContact, ContactOptions, ContactStats, contact_counts, face_contacts};
use super::delaunay::{BlockSeeds, DelaunayOptions, UnstructuredMesh};
use super::error::GeoResult;
use super::laguerre::{GridPowerCells, laguerre_blocks};
use super::packing::{PackingOptions, random_packing};
use super::tetmesh::{TetLattice, TetMesh, TetMeshOptions};
use super::trim::{Cylinder, SliverRule, TrimReport, trim_to_cylinder};

/// Options shared by the cylinder specimens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderSpecimenOptions {
    /// Lower corner of the block region (m).
    pub min: Point3<f64>,
    /// Upper corner of the block region (m).
    pub max: Point3<f64>,
    /// Trimming cylinder.
    pub cylinder: Cylinder,
    /// Sliver deletion thresholds.
    pub slivers: SliverRule,
    /// Contact area filter and `h` rule.
    pub contacts: ContactOptions,
    /// Delete blocks left without any contact (repeatedly, until none), so that no block floats
    /// free.
    pub remove_isolated: bool,
    /// Append a copy shifted by this offset (m) with this group tag (the original is group 0).
    pub replica: Option<(Vector3<f64>, u32)>,
}

impl CylinderSpecimenOptions {
    /// docs/protocols.md §3: box x ∈ [−30, −10], y ∈ [−10, 10], z ∈ [−20, 20]; cylinder radius 8,
    /// height 32, centre (−20, 0, 0), axis z, 64 facets; slivers: aspect ratio > 10 or volume
    /// < 1e-5; contacts below 1 % of the smaller surface area dropped; isolated blocks removed;
    /// a replica shifted +20 in x with group 1.
    pub fn protocol() -> Self {
        CylinderSpecimenOptions {
            min: Point3::new(-30.0, -10.0, -20.0),
            max: Point3::new(-10.0, 10.0, 20.0),
            cylinder: Cylinder::along_z(Point3::new(-20.0, 0.0, 0.0), 8.0, 32.0),
            slivers: SliverRule::default(),
            contacts: ContactOptions::default(),
            remove_isolated: true,
            replica: Some((Vector3::new(20.0, 0.0, 0.0), 1)),
        }
    }
}

/// What happened while building a specimen.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SpecimenReport {
    /// Balls placed (Laguerre specimens only).
    pub balls: usize,
    /// Blocks generated in the box, before trimming.
    pub generated: usize,
    /// Laguerre sites whose cell was empty.
    pub empty_cells: usize,
    /// Trimming counts.
    pub trim: TrimReport,
    /// Blocks deleted for having no contact.
    pub isolated: usize,
    /// Contact counts of the final set (original and replica together).
    pub contacts: ContactStats,
    /// Blocks of one copy (the original) after all deletions.
    pub blocks_per_copy: usize,
}

/// Blocks and their bonded face contacts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Specimen {
    /// The blocks (original, then the replica if any).
    pub blocks: BlockSet,
    /// Contacts between face-adjacent blocks (indices into `blocks.blocks`).
    pub contacts: Vec<BlockContact>,
    /// Counts.
    pub report: SpecimenReport,
}

/// Trims `blocks` (generated in `opts`' box) to the cylinder, deletes slivers and isolated
/// blocks, adds the replica and the face contacts: the last stage of every cylinder builder.
pub fn cylinder_from_blocks(
    blocks: BlockSet,
    opts: &CylinderSpecimenOptions,
) -> GeoResult<Specimen> {
    finish(blocks, opts, SpecimenReport::default())
}

fn finish(
    mut blocks: BlockSet,
    opts: &CylinderSpecimenOptions,
    mut report: SpecimenReport,
) -> GeoResult<Specimen> {
    report.generated = blocks.len();
    report.trim = trim_to_cylinder(&mut blocks, &opts.cylinder, &opts.slivers)?;
    let (mut contacts, mut stats) = face_contacts(&blocks, &opts.contacts)?;
    if opts.remove_isolated {
        loop {
            let counts = contact_counts(blocks.len(), &contacts);
            let mut it = counts.iter();
            let removed = blocks.retain(|_| *it.next().expect("one count per block") > 0);
            if removed == 0 {
                break;
            }
            report.isolated += removed;
            (contacts, stats) = face_contacts(&blocks, &opts.contacts)?;
        }
    }
    report.blocks_per_copy = blocks.len();
    if let Some((offset, group)) = opts.replica {
        let copy = blocks.replica(&offset, group);
        blocks.append(copy)?;
        (contacts, stats) = face_contacts(&blocks, &opts.contacts)?;
    }
    report.contacts = stats;
    Ok(Specimen {
        blocks,
        contacts,
        report,
    })
}

/// The tetrahedral cylinder: on [`TetLattice::Delaunay`] the unstructured mesh of
/// [`super::delaunay`] with mean edge about `edge` (m) (`jitter` unused), else a jittered mesh of the box on `lattice` with target edge `edge` (m)
/// and jitter `jitter` (fraction of the spacing, see [`TetMesh`]; minimum volume ratio 0.1),
/// trimmed, with contacts (`h` from projected centroids on a Kuhn mesh, from the lattice
/// nodes on a BCC mesh).
pub fn cylinder_tet(
    opts: &CylinderSpecimenOptions,
    edge: f64,
    jitter: f64,
    lattice: TetLattice,
    seed: u64,
) -> GeoResult<Specimen> {
    if lattice == TetLattice::Delaunay {
        // Unstructured: edge about `edge`; jitter does not apply.
        let mesh = UnstructuredMesh::generate(&DelaunayOptions::with_edge(
            opts.min, opts.max, edge, seed,
        ))?;
        return finish(
            mesh.blocks(BlockSeeds::default())?,
            opts,
            SpecimenReport::default(),
        );
    }
    let mesh = TetMesh::generate(&TetMeshOptions {
        jitter,
        lattice,
        ..TetMeshOptions::new(opts.min, opts.max, edge, seed)
    })?;
    finish(mesh.blocks()?, opts, SpecimenReport::default())
}

/// The Laguerre cylinder: a random ball packing of the box (`packing`'s box is replaced by the
/// specimen box), its Laguerre cells (each block keeps its seed), trimmed, with contacts
/// (`h` from projected seed distances).
pub fn cylinder_laguerre(
    opts: &CylinderSpecimenOptions,
    packing: &PackingOptions,
) -> GeoResult<Specimen> {
    let sites = random_packing(&PackingOptions {
        min: opts.min,
        max: opts.max,
        ..*packing
    })?;
    let (blocks, empty) = laguerre_blocks(&sites, opts.min, opts.max, &GridPowerCells)?;
    let report = SpecimenReport {
        balls: sites.len(),
        empty_cells: empty,
        ..SpecimenReport::default()
    };
    finish(blocks, opts, report)
}

/// Options of [`plate_with_hole_tet`] (docs/protocols.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlateSpecimenOptions {
    /// Lower corner of the plate (m).
    pub min: Point3<f64>,
    /// Upper corner of the plate (m).
    pub max: Point3<f64>,
    /// Target edge length (m) of the tetrahedral mesh.
    pub edge: f64,
    /// Jitter (fraction of the spacing).
    pub jitter: f64,
    /// Tetrahedral lattice.
    #[serde(default)]
    pub lattice: TetLattice,
    /// RNG seed.
    pub seed: u64,
    /// The hole: blocks whose centroid lies inside this (circular) cylinder are the hole blocks.
    pub hole: Cylinder,
    /// Contact area filter and `h` rule.
    pub contacts: ContactOptions,
    /// Append a copy shifted by this offset (m) with this group tag (the original is group 0).
    pub replica: Option<(Vector3<f64>, u32)>,
}

impl PlateSpecimenOptions {
    /// docs/protocols.md §4: x ∈ [−50 + x0, 50 + x0] with x0 = −100/1.5, y ∈ [−5, 5],
    /// z ∈ [−50, 50]; edge 10/3, jitter 0.2; a hole of radius 10 along y through
    /// (x0, 0, 0); a replica shifted by −2·x0 = +133.3 in x (the two plates sit side by side,
    /// symmetric about x = 0, 33.3 apart), group 1.
    pub fn protocol() -> Self {
        let x0 = -100.0 / 1.5;
        PlateSpecimenOptions {
            min: Point3::new(-50.0 + x0, -5.0, -50.0),
            max: Point3::new(50.0 + x0, 5.0, 50.0),
            edge: 10.0 / 3.0,
            jitter: 0.2,
            lattice: TetLattice::Kuhn,
            seed: 1,
            hole: Cylinder {
                axis: Vector3::y_axis(),
                ..Cylinder::along_z(Point3::new(x0, 0.0, 0.0), 10.0, 20.0)
            },
            contacts: ContactOptions::default(),
            replica: Some((Vector3::new(-2.0 * x0, 0.0, 0.0), 1)),
        }
    }
}

/// A plate with the blocks of its hole still in place.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateSpecimen {
    /// Blocks (hole blocks included) and contacts.
    pub specimen: Specimen,
    /// Ids of the hole blocks (both copies), to delete after the first equilibrium.
    pub hole_ids: Vec<usize>,
}

/// The tetrahedral plate of docs/protocols.md §4 with its hole blocks selected by centroid (the hole
/// is as jagged as the mesh; nothing is cut).
pub fn plate_with_hole_tet(opts: &PlateSpecimenOptions) -> GeoResult<PlateSpecimen> {
    let mesh = TetMesh::generate(&TetMeshOptions {
        jitter: opts.jitter,
        lattice: opts.lattice,
        ..TetMeshOptions::new(opts.min, opts.max, opts.edge, opts.seed)
    })?;
    let mut blocks = mesh.blocks()?;
    let mut hole = super::trim::ids_with_centroid_inside(&blocks, &opts.hole);
    let mut report = SpecimenReport {
        generated: blocks.len(),
        blocks_per_copy: blocks.len(),
        ..SpecimenReport::default()
    };
    if let Some((offset, group)) = opts.replica {
        let shift = blocks.next_id();
        let copy = blocks.replica(&offset, group);
        blocks.append(copy)?;
        hole.extend(hole.clone().iter().map(|id| id + shift));
    }
    let (contacts, stats) = face_contacts(&blocks, &opts.contacts)?;
    report.contacts = stats;
    Ok(PlateSpecimen {
        specimen: Specimen {
            blocks,
            contacts,
            report,
        },
        hole_ids: hole,
    })
}
