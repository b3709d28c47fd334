//! Block assemblies as polyhedral VTU: every block at its current pose, with cell data.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::body::RigidBlocks;
use super::error::{BlockResult, invalid};
use crate::geometry::BlockSet;
use crate::geometry::vtu::PolyhedraVtu;

/// The blocks of `blocks` (matched to the geometry of `set` by block id, so `set` may hold
/// blocks deleted since) at their current pose `x_b + R_b·(v − x⁰_b)`, with cell data
/// `block_id`, `group`, `volume` (m³), `displacement` (m, the given per-block vectors, e.g.
/// measured from a reset reference), `stress_xx`, `stress_yy`, `stress_zz` (Pa, tension
/// positive, the block stress of the last force computation) and `fixity` (the bit mask).
pub fn assembly_vtu(
    set: &BlockSet,
    blocks: &RigidBlocks,
    displacement: &[Vector3<f64>],
) -> BlockResult<PolyhedraVtu> {
    if displacement.len() != blocks.len() {
        return Err(invalid(
            "VTU displacement",
            format!("{} vectors", displacement.len()),
            &format!("one per block ({})", blocks.len()),
        ));
    }
    let index: HashMap<usize, usize> = set.index_of_ids();
    let mut v = PolyhedraVtu::new();
    let mut vol = Vec::with_capacity(blocks.len());
    for k in 0..blocks.len() {
        let g = *index.get(&blocks.id[k]).ok_or_else(|| {
            invalid(
                "VTU block",
                blocks.id[k],
                "an id of the block set the assembly was built from",
            )
        })?;
        let shape = &set.blocks[g].shape;
        let verts: Vec<Point3<f64>> = shape
            .vertices()
            .iter()
            .map(|p| Point3::from(blocks.material_point(k, p)))
            .collect();
        let loops: Vec<Vec<usize>> = shape.faces().iter().map(|f| f.vertices.clone()).collect();
        v.add_cell(&verts, &loops)?;
        vol.push(blocks.volume[k]);
    }
    v.add_cell_ints("block_id", blocks.id.iter().map(|&i| i as i64).collect())?;
    v.add_cell_ints("group", blocks.group.iter().map(|&g| g as i64).collect())?;
    v.add_cell_ints("fixity", blocks.fixity.iter().map(|f| f.0 as i64).collect())?;
    v.add_cell_scalars("volume", vol)?;
    v.add_cell_vectors("displacement", displacement.to_vec())?;
    for (name, d) in [("stress_xx", 0), ("stress_yy", 1), ("stress_zz", 2)] {
        v.add_cell_scalars(name, blocks.stress.iter().map(|s| s[(d, d)]).collect())?;
    }
    Ok(v)
}

/// Writes [`assembly_vtu`] to `path` atomically.
pub fn write_assembly_vtu(
    path: &Path,
    set: &BlockSet,
    blocks: &RigidBlocks,
    displacement: &[Vector3<f64>],
) -> BlockResult<()> {
    assembly_vtu(set, blocks, displacement)?.write(path)?;
    Ok(())
}
