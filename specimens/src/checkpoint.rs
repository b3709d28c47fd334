//! Save and restore the whole solver state.
//!
//! File layout: a postcard-encoded [`Header`] (magic `BONDLAB\0`, format version, model name),
//! then the postcard-encoded state: balls, domain, contacts (pairs, frames, model values,
//! states, last outputs), the new-contact template, settings, timestep, time, cycle count,
//! the RNG, the Verlet-list bookkeeping, the walls (vertices, velocity, displacements) and
//! their ball–facet contacts and templates. Scratch buffers are rebuilt on load. A restored
//! solver continues bit-identically to the one that was saved.
//!
//! Version history: 1, balls and ball–ball contacts; 2, walls added. Files of another version
//! are rejected with a message naming both versions (re-create them with this build).
//!
//! Writes are atomic: the file is written to `PATH.tmp`, synced, then renamed over `PATH`, so an
//! interrupted save leaves the previous file intact.

use crate::body::Balls;
use crate::broadphase::BroadPhase;
use crate::contact::wall::WallContactSet;
use crate::contact::{ContactSet, ContactTemplate};
use crate::domain::Domain;
use crate::error::{Result, SpecimenError};
use crate::solver::{Solver, SolverParams};
use crate::wall::Wall;
use contact_api::ContactModel;
use nalgebra::Vector3;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// Magic bytes at the start of every checkpoint.
pub const MAGIC: [u8; 8] = *b"BONDLAB\0";
/// Current checkpoint format version.
pub const FORMAT_VERSION: u32 = 2;

/// The checkpoint header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Always [`MAGIC`].
    pub magic: [u8; 8],
    /// Format version ([`FORMAT_VERSION`] when written by this build).
    pub version: u32,
    /// `ContactModel::NAME` of the contact set.
    pub model: String,
}

#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct State<M: ContactModel> {
    balls: Balls,
    domain: Domain,
    contacts: ContactSet<M>,
    template: ContactTemplate<M>,
    params: SolverParams,
    skin: f64,
    dt: f64,
    time: f64,
    cycles: u64,
    rng: Pcg64,
    disp: Vec<Vector3<f64>>,
    lengths_at_build: Vector3<f64>,
    rebuilds: u64,
    walls: Vec<Wall>,
    wall_contacts: WallContactSet<M>,
}

fn ck_err(path: &Path, reason: impl std::fmt::Display) -> SpecimenError {
    SpecimenError::Checkpoint {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

fn io_err(path: &Path, e: std::io::Error) -> SpecimenError {
    SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

impl<M: ContactModel> Solver<M> {
    /// Encodes the whole state (header + body) into bytes.
    pub fn to_checkpoint_bytes(&self) -> Result<Vec<u8>> {
        let header = Header {
            magic: MAGIC,
            version: FORMAT_VERSION,
            model: M::NAME.to_string(),
        };
        let state = State::<M> {
            balls: self.balls.clone(),
            domain: self.domain.clone(),
            contacts: self.contacts.clone(),
            template: self.template.clone(),
            params: self.params,
            skin: self.skin,
            dt: self.dt,
            time: self.time,
            cycles: self.cycles,
            rng: self.rng.clone(),
            disp: self.disp.clone(),
            lengths_at_build: self.lengths_at_build,
            rebuilds: self.rebuilds,
            walls: self.walls.clone(),
            wall_contacts: self.wall_contacts.clone(),
        };
        let mut out = postcard::to_stdvec(&header).map_err(|e| ck_err(Path::new("<memory>"), e))?;
        out.extend(postcard::to_stdvec(&state).map_err(|e| ck_err(Path::new("<memory>"), e))?);
        Ok(out)
    }

    /// Decodes a state written by [`Solver::to_checkpoint_bytes`]; `path` names the source in
    /// errors.
    pub fn from_checkpoint_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        let (header, rest): (Header, &[u8]) =
            postcard::take_from_bytes(bytes).map_err(|e| ck_err(path, format!("header: {e}")))?;
        if header.magic != MAGIC {
            return Err(ck_err(path, "not a bondlab checkpoint (bad magic)"));
        }
        if header.version != FORMAT_VERSION {
            return Err(ck_err(
                path,
                format!(
                    "format version {} (this build reads version {FORMAT_VERSION} only; \
                     re-create the file with this build)",
                    header.version
                ),
            ));
        }
        if header.model != M::NAME {
            return Err(ck_err(
                path,
                format!(
                    "contacts use model `{}`, expected `{}`",
                    header.model,
                    M::NAME
                ),
            ));
        }
        let (st, tail): (State<M>, &[u8]) =
            postcard::take_from_bytes(rest).map_err(|e| ck_err(path, format!("body: {e}")))?;
        if !tail.is_empty() {
            return Err(ck_err(path, format!("{} trailing bytes", tail.len())));
        }
        let n = st.balls.len();
        if st.disp.len() != n {
            return Err(ck_err(path, "inconsistent per-ball array lengths"));
        }
        if st
            .contacts
            .pairs()
            .iter()
            .any(|p| p[0] >= p[1] || p[1] as usize >= n)
        {
            return Err(ck_err(path, "contact refers to a missing ball"));
        }
        if !st.wall_contacts.check(n, st.walls.len()) {
            return Err(ck_err(
                path,
                "wall contact refers to a missing ball or wall",
            ));
        }
        let mut contacts = st.contacts;
        contacts.rebuild_adjacency(n);
        let mut wall_contacts = st.wall_contacts;
        wall_contacts.rebuild_index(n);
        Ok(Solver {
            balls: st.balls,
            domain: st.domain,
            contacts,
            template: st.template,
            params: st.params,
            skin: st.skin,
            dt: st.dt,
            time: st.time,
            cycles: st.cycles,
            rng: st.rng,
            disp: st.disp,
            lengths_at_build: st.lengths_at_build,
            rebuilds: st.rebuilds,
            broad: BroadPhase::new(),
            candidates: Vec::new(),
            walls: st.walls,
            wall_contacts,
            dt_next: None,
        })
    }

    /// Saves the state to `path` atomically (temporary file + rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        atomic_write(path, &self.to_checkpoint_bytes()?)
    }

    /// Restores a state saved by [`Solver::save`].
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
        Self::from_checkpoint_bytes(&bytes, path)
    }
}

/// Writes `bytes` to `PATH.tmp`, syncs it, and renames it over `path`, so readers see either
/// the old file or the complete new one.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
        f.write_all(bytes).map_err(|e| io_err(&tmp, e))?;
        f.sync_all().map_err(|e| io_err(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}
