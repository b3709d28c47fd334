//! Save and restore a [`BlockAssembly`]: versioned, atomic, bit-identical continuation.
//!
//! File layout: a postcard-encoded [`BlockHeader`] (magic `BONDBLK\0`, format version, model
//! name), then the postcard-encoded assembly (bodies with quaternions, angular momenta,
//! inertial masses, fixity and applied loads; contacts with frames, geometry, model values,
//! states and last loads; parameters, timestep, cycle count). Everything the next cycle reads
//! is in the file, so a restored assembly continues bit-identically to the uninterrupted one
//! (postcard writes f64 bit patterns). Writes are atomic ([`crate::checkpoint::atomic_write`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::assembly::BlockAssembly;
use super::context::BlockModel;
use super::error::BlockResult;
use crate::error::SpecimenError;

/// Magic bytes at the start of every block checkpoint (ball checkpoints use `BONDLAB\0`).
pub const BLOCK_MAGIC: [u8; 8] = *b"BONDBLK\0";
/// Current block checkpoint format version.
pub const BLOCK_FORMAT_VERSION: u32 = 1;

/// The block checkpoint header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockHeader {
    /// Always [`BLOCK_MAGIC`].
    pub magic: [u8; 8],
    /// Format version.
    pub version: u32,
    /// `ContactModel::NAME` of the contacts.
    pub model: String,
}

fn ck(path: &Path, reason: impl std::fmt::Display) -> SpecimenError {
    SpecimenError::Checkpoint {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

impl<M: BlockModel> BlockAssembly<M> {
    /// Encodes the whole assembly (header + body).
    pub fn to_checkpoint_bytes(&self) -> BlockResult<Vec<u8>> {
        let header = BlockHeader {
            magic: BLOCK_MAGIC,
            version: BLOCK_FORMAT_VERSION,
            model: M::NAME.to_string(),
        };
        let mem = Path::new("<memory>");
        let mut out = postcard::to_stdvec(&header).map_err(|e| ck(mem, e))?;
        out.extend(postcard::to_stdvec(self).map_err(|e| ck(mem, e))?);
        Ok(out)
    }

    /// Decodes bytes written by [`Self::to_checkpoint_bytes`]; `path` names the source in
    /// errors. Rejects a wrong magic, version or model, trailing bytes, per-block arrays of
    /// different lengths and contacts that refer to a missing block.
    pub fn from_checkpoint_bytes(bytes: &[u8], path: &Path) -> BlockResult<Self> {
        if let Some(why) =
            crate::checkpoint::magic_mismatch(bytes, &BLOCK_MAGIC, "bondlab block checkpoint")
        {
            return Err(ck(path, why).into());
        }
        let (h, rest): (BlockHeader, &[u8]) =
            postcard::take_from_bytes(bytes).map_err(|e| ck(path, format!("header: {e}")))?;
        if h.magic != BLOCK_MAGIC {
            return Err(ck(path, "not a bondlab block checkpoint (bad magic)").into());
        }
        if h.version != BLOCK_FORMAT_VERSION {
            return Err(ck(
                path,
                format!(
                    "format version {} (this build reads {BLOCK_FORMAT_VERSION})",
                    h.version
                ),
            )
            .into());
        }
        if h.model != M::NAME {
            return Err(ck(
                path,
                format!("contacts use model `{}`, expected `{}`", h.model, M::NAME),
            )
            .into());
        }
        let (a, tail): (Self, &[u8]) =
            postcard::take_from_bytes(rest).map_err(|e| ck(path, format!("body: {e}")))?;
        if !tail.is_empty() {
            return Err(ck(path, format!("{} trailing bytes", tail.len())).into());
        }
        let b = &a.blocks;
        let n = b.len();
        let lens = [
            b.id.len(),
            b.group.len(),
            b.pos0.len(),
            b.seed0.len(),
            b.orient.len(),
            b.vel.len(),
            b.omega.len(),
            b.ang_mom.len(),
            b.volume.len(),
            b.mass.len(),
            b.inertia.len(),
            b.inertial_mass.len(),
            b.inertial_inertia.len(),
            b.fixity.len(),
            b.force.len(),
            b.moment.len(),
            b.applied.len(),
            b.stress.len(),
        ];
        let c = &a.contacts;
        let nc = c.i.len();
        let clens = [
            c.j.len(),
            c.point0.len(),
            c.normal0.len(),
            c.frame.len(),
            c.geometry.len(),
            c.model.len(),
            c.state.len(),
            c.load.len(),
        ];
        if lens.iter().any(|&l| l != n) || clens.iter().any(|&l| l != nc) {
            return Err(ck(path, "inconsistent array lengths").into());
        }
        if (0..nc).any(|k| c.i[k] >= n || c.j[k] >= n || c.i[k] == c.j[k]) {
            return Err(ck(path, "contact refers to a missing block").into());
        }
        Ok(a)
    }

    /// Saves the assembly to `path` atomically.
    pub fn save(&self, path: &Path) -> BlockResult<()> {
        crate::checkpoint::atomic_write(path, &self.to_checkpoint_bytes()?)?;
        Ok(())
    }

    /// Restores an assembly saved by [`Self::save`].
    pub fn load(path: &Path) -> BlockResult<Self> {
        let bytes = std::fs::read(path).map_err(|e| SpecimenError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::from_checkpoint_bytes(&bytes, path)
    }
}
