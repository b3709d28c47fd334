//! Rigid blocks (a convex polyhedron plus identity, group and optional seed) and sets of them.

use serde::{Deserialize, Serialize};
use std::collections::HashMap;

use nalgebra::{Point3, Vector3};

use super::error::{GeoResult, GeometryError};
use super::polyhedron::{ConvexPolyhedron, FaceTag};

/// One rigid block.
///
/// `id` is stable through trimming and deletion; `FaceTag::Neighbour(j)` on a face names the
/// block whose `id` is `j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Block {
    /// Stable identifier, unique within a [`BlockSet`].
    pub id: usize,
    /// Group tag (e.g. 0 for the original specimen, 1 for a replica).
    pub group: u32,
    /// The block's shape (m).
    pub shape: ConvexPolyhedron,
    /// Generating point (m) for blocks made from seeds (Laguerre cells); `None` otherwise.
    pub seed: Option<Point3<f64>>,
    /// Radius (m) of the generating ball, whose square is the Laguerre weight; `None` otherwise.
    pub seed_radius: Option<f64>,
}

/// An ordered collection of blocks with unique ids.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct BlockSet {
    /// The blocks, in generation order.
    pub blocks: Vec<Block>,
}

impl BlockSet {
    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    /// True when there are no blocks.
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// Map from block id to index in [`Self::blocks`].
    pub fn index_of_ids(&self) -> HashMap<usize, usize> {
        self.blocks
            .iter()
            .enumerate()
            .map(|(k, b)| (b.id, k))
            .collect()
    }

    /// One more than the largest id (0 when empty): ids at or above it are free.
    pub fn next_id(&self) -> usize {
        self.blocks.iter().map(|b| b.id + 1).max().unwrap_or(0)
    }

    /// Sum of block volumes (m³).
    pub fn total_volume(&self) -> f64 {
        self.blocks.iter().map(|b| b.shape.volume()).sum()
    }

    /// A copy moved by `offset` (m) with group `group`, whose ids (and neighbour tags) are
    /// shifted by [`Self::next_id`], so that it can be [`Self::append`]ed to `self` without
    /// clashes and without contacts between the two copies.
    pub fn replica(&self, offset: &Vector3<f64>, group: u32) -> BlockSet {
        let shift = self.next_id();
        let blocks = self
            .blocks
            .iter()
            .map(|b| {
                let mut shape = b.shape.clone();
                shape.translate(offset);
                shape.map_tags(|t| match t {
                    FaceTag::Neighbour(j) => FaceTag::Neighbour(j + shift),
                    other => other,
                });
                Block {
                    id: b.id + shift,
                    group,
                    shape,
                    seed: b.seed.map(|s| s + offset),
                    seed_radius: b.seed_radius,
                }
            })
            .collect();
        BlockSet { blocks }
    }

    /// Appends `other`; errors (leaving `self` unchanged) if an id would repeat.
    pub fn append(&mut self, other: BlockSet) -> GeoResult<()> {
        let ids = self.index_of_ids();
        if let Some(b) = other.blocks.iter().find(|b| ids.contains_key(&b.id)) {
            return Err(GeometryError::InvalidInput(format!(
                "block id {} already present",
                b.id
            )));
        }
        self.blocks.extend(other.blocks);
        Ok(())
    }

    /// Ids of the blocks with at least one face tagged `tag` (e.g. `FaceTag::Clip(k)` of a
    /// trimming cylinder's cap: the platen blocks; or a side facet: the outer-surface blocks).
    pub fn ids_with_tag(&self, tag: FaceTag) -> Vec<usize> {
        self.ids_where_any_face(|t| t == tag)
    }

    /// Ids of the blocks with at least one face whose tag satisfies `pred`.
    pub fn ids_where_any_face(&self, mut pred: impl FnMut(FaceTag) -> bool) -> Vec<usize> {
        self.blocks
            .iter()
            .filter(|b| b.shape.faces().iter().any(|f| pred(f.tag)))
            .map(|b| b.id)
            .collect()
    }

    /// Total area (m²) of the faces tagged `tag` over all blocks (e.g. the cross-section at a
    /// trimming cylinder's cap).
    pub fn tagged_area(&self, tag: FaceTag) -> f64 {
        self.blocks
            .iter()
            .map(|b| {
                (0..b.shape.faces().len())
                    .filter(|&k| b.shape.faces()[k].tag == tag)
                    .map(|k| b.shape.face_area(k))
                    .sum::<f64>()
            })
            .sum()
    }

    /// Keeps the blocks for which `keep` is true; returns how many were removed.
    pub fn retain(&mut self, keep: impl FnMut(&Block) -> bool) -> usize {
        let before = self.blocks.len();
        self.blocks.retain(keep);
        before - self.blocks.len()
    }
}
