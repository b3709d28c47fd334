//! Save and restore the whole solver state, and the history rows that led to it.
//!
//! File layout, three postcard values one after the other: the [`Header`] (magic
//! `BONDLAB\0`, format version, model name); the state: balls, domain, contacts (pairs,
//! frames, model values, states, last outputs), the new-contact template, settings, timestep,
//! time, cycle count, the RNG, the Verlet-list bookkeeping, the walls (vertices, velocity,
//! displacements) and their ball–facet contacts and templates; then the history section, a
//! sequence of [`HistoryRow`]s (the rows of `history.csv` written up to the save, in order;
//! empty for [`Solver::save`], filled by the scene runner through
//! [`Solver::save_with_history`]). Scratch buffers are rebuilt on load. A restored solver
//! continues bit-identically to the one that was saved; the history is carried as data and
//! does not affect the state.
//!
//! Version history: 1, balls and ball–ball contacts; 2, walls added; 3, the history section
//! added. Version-2 files still load, with no history (`None` from
//! [`Solver::load_with_history`]; a resumed scene then keeps `history.csv` as it is, see
//! [`crate::history`]). Files of other versions are rejected with a message naming the
//! versions (re-create them with this build).
//!
//! Writes are atomic: the file is written to `PATH.tmp`, synced, then renamed over `PATH`, so an
//! interrupted save leaves the previous file intact.

use crate::body::Balls;
use crate::broadphase::BroadPhase;
use crate::contact::wall::WallContactSet;
use crate::contact::{ContactSet, ContactTemplate};
use crate::domain::Domain;
use crate::error::{Result, SpecimenError};
use crate::history::{HistoryRow, valid_phase};
use crate::solver::{Solver, SolverParams, check_params};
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
pub const FORMAT_VERSION: u32 = 3;
/// The older version still read: no history section.
const NO_HISTORY_VERSION: u32 = 2;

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
    /// Encodes the whole state (header + body) into bytes, with an empty history.
    pub fn to_checkpoint_bytes(&self) -> Result<Vec<u8>> {
        self.to_checkpoint_bytes_with_history(&[])
    }

    /// Encodes the whole state (header + body) and `history` into bytes.
    pub fn to_checkpoint_bytes_with_history(&self, history: &[HistoryRow]) -> Result<Vec<u8>> {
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
        out.extend(postcard::to_stdvec(history).map_err(|e| ck_err(Path::new("<memory>"), e))?);
        Ok(out)
    }

    /// Decodes a state written by [`Solver::to_checkpoint_bytes`] (or with a history, which
    /// is checked and dropped); `path` names the source in errors.
    pub fn from_checkpoint_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        Ok(Self::from_checkpoint_bytes_with_history(bytes, path)?.0)
    }

    /// Decodes a state and its history; the history is `None` for a version-2 file (which
    /// has none). `path` names the source in errors.
    pub fn from_checkpoint_bytes_with_history(
        bytes: &[u8],
        path: &Path,
    ) -> Result<(Self, Option<Vec<HistoryRow>>)> {
        let (header, rest) = read_header(bytes, path)?;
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
        let (st, mut tail): (State<M>, &[u8]) =
            postcard::take_from_bytes(rest).map_err(|e| ck_err(path, format!("body: {e}")))?;
        let history = if header.version == NO_HISTORY_VERSION {
            None
        } else {
            let (h, t): (Vec<HistoryRow>, &[u8]) = postcard::take_from_bytes(tail)
                .map_err(|e| ck_err(path, format!("history: {e}")))?;
            if let Some(k) = h.iter().position(|r| !valid_phase(&r.phase)) {
                return Err(ck_err(
                    path,
                    format!(
                        "history row {}: phase {:?} is empty or holds a comma or line break",
                        k + 1,
                        h[k].phase
                    ),
                ));
            }
            tail = t;
            Some(h)
        };
        if !tail.is_empty() {
            return Err(ck_err(path, format!("{} trailing bytes", tail.len())));
        }
        check_state(&st, path)?;
        let n = st.balls.len();
        let mut contacts = st.contacts;
        contacts.rebuild_adjacency(n);
        let mut wall_contacts = st.wall_contacts;
        wall_contacts.rebuild_index(n);
        let solver = Solver {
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
            guard: Default::default(),
            book: None,
        };
        Ok((solver, history))
    }

    /// Saves the state to `path` atomically (temporary file + rename), with an empty history.
    pub fn save(&self, path: &Path) -> Result<()> {
        atomic_write(path, &self.to_checkpoint_bytes()?)
    }

    /// Saves the state and `history` to `path` atomically (temporary file + rename).
    pub fn save_with_history(&self, path: &Path, history: &[HistoryRow]) -> Result<()> {
        atomic_write(path, &self.to_checkpoint_bytes_with_history(history)?)
    }

    /// Restores a state saved by [`Solver::save`] or [`Solver::save_with_history`] (the
    /// history is checked and dropped).
    pub fn load(path: &Path) -> Result<Self> {
        Ok(Self::load_with_history(path)?.0)
    }

    /// Restores a state and its history (`None` for a version-2 file).
    pub fn load_with_history(path: &Path) -> Result<(Self, Option<Vec<HistoryRow>>)> {
        let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
        Self::from_checkpoint_bytes_with_history(&bytes, path)
    }
}

/// `None` when `bytes` start with `magic`, else why not: "not a `what` (bad magic: …)" with
/// the size of the file and its first bytes. Postcard writes a `[u8; 8]` magic as its 8
/// bytes, unprefixed, so this is checked on the raw bytes before anything is decoded: a text
/// file, an empty file or another program's output says what it is not, rather than giving a
/// decoding error.
pub(crate) fn magic_mismatch(bytes: &[u8], magic: &[u8; 8], what: &str) -> Option<String> {
    if bytes.len() >= magic.len() && bytes[..magic.len()] == magic[..] {
        return None;
    }
    let show = |b: &[u8]| -> String {
        b.iter()
            .map(|&c| {
                if c.is_ascii_graphic() || c == b' ' {
                    char::from(c)
                } else {
                    '.'
                }
            })
            .collect()
    };
    Some(format!(
        "not a {what} (bad magic: it would start with the 8 bytes {:?}; this file, {} bytes, \
         starts with {:?})",
        show(magic),
        bytes.len(),
        show(&bytes[..bytes.len().min(8)])
    ))
}

/// Reads and checks the [`Header`] at the start of `bytes` (`path` names the source in
/// errors); returns it and the bytes after it. A file that does not start with [`MAGIC`] is
/// "not a bondlab checkpoint" ([`magic_mismatch`]); a version this build does not read names
/// the versions it reads.
pub fn read_header<'a>(bytes: &'a [u8], path: &Path) -> Result<(Header, &'a [u8])> {
    if let Some(why) = magic_mismatch(bytes, &MAGIC, "bondlab checkpoint") {
        return Err(ck_err(path, why));
    }
    let (header, rest): (Header, &[u8]) = postcard::take_from_bytes(bytes).map_err(|e| {
        ck_err(
            path,
            format!("header: {e} (the file starts like a checkpoint but is cut short or corrupt)"),
        )
    })?;
    if header.version != FORMAT_VERSION && header.version != NO_HISTORY_VERSION {
        return Err(ck_err(
            path,
            format!(
                "format version {} (this build reads version {FORMAT_VERSION}, and version \
                 {NO_HISTORY_VERSION} without a history; re-create the file with this build)",
                header.version
            ),
        ));
    }
    Ok((header, rest))
}

/// The consistency checks of a decoded state: array lengths agree, indices are in range,
/// every quantity the cycle reads is finite (and positive where it divides). A corrupt file
/// that still decodes is rejected here with what is wrong, instead of failing (or
/// panicking) later in a cycle.
fn check_state<M: ContactModel>(st: &State<M>, path: &Path) -> Result<()> {
    let bad = |why: String| Err(ck_err(path, format!("corrupt state: {why}")));
    if let Err(why) = st.balls.check_loaded() {
        return bad(why);
    }
    let n = st.balls.len();
    if st.disp.len() != n {
        return bad(format!(
            "{} displacement entries for {n} balls",
            st.disp.len()
        ));
    }
    let d = &st.domain;
    if Domain::new(d.lo(), d.hi(), d.condition()).is_err()
        || !d.strain_rate().iter().all(|x| x.is_finite())
    {
        return bad(format!(
            "domain [{:?}, {:?}] with strain rate {:?} (allowed: finite, lo < hi)",
            d.lo(),
            d.hi(),
            d.strain_rate()
        ));
    }
    let finite_pos = |x: f64| x.is_finite() && x > 0.0;
    if !(finite_pos(st.skin) && finite_pos(st.dt) && st.time.is_finite()) {
        return bad(format!(
            "skin {} m, timestep {} s, time {} s (allowed: finite, skin and timestep > 0)",
            st.skin, st.dt, st.time
        ));
    }
    if !(st.lengths_at_build.iter().all(|x| x.is_finite())
        && st.disp.iter().all(|v| v.iter().all(|x| x.is_finite())))
    {
        return bad("Verlet-list bookkeeping is not finite".into());
    }
    if let Err(e) = check_params(&st.params) {
        return bad(format!("solver settings: {e}"));
    }
    if let Err(e) = st.template.model.validate() {
        return bad(format!("contact template: {e}"));
    }
    let c = &st.contacts;
    let nc = c.pairs().len();
    let lens = [
        c.frames().len(),
        c.models().len(),
        c.states().len(),
        c.outputs().len(),
    ];
    if lens.iter().any(|&l| l != nc) {
        return bad(format!(
            "{nc} contacts with {lens:?} frames, models, states and outputs"
        ));
    }
    if c.pairs().iter().any(|p| p[0] >= p[1] || p[1] as usize >= n) {
        return bad("contact refers to a missing ball".into());
    }
    for (k, w) in st.walls.iter().enumerate() {
        if let Err(why) = w.check_loaded() {
            return bad(format!("wall {k}: {why}"));
        }
    }
    if !st.wall_contacts.check(n, st.walls.len()) {
        return bad("wall contact refers to a missing ball or wall".into());
    }
    Ok(())
}

/// `PATH.tmp`, where atomic writes of `path` go first.
pub(crate) fn tmp_path(path: &Path) -> std::path::PathBuf {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::path::PathBuf::from(tmp)
}

/// Writes `bytes` to `PATH.tmp`, syncs it, and renames it over `path`, so readers see either
/// the old file or the complete new one.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_path(path);
    {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io_err(&tmp, e))?;
        f.write_all(bytes).map_err(|e| io_err(&tmp, e))?;
        f.sync_all().map_err(|e| io_err(&tmp, e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::history::Sample;
    use crate::solver::Timestep;
    use models::Linear;

    /// Three overlapping balls in a periodic box, cycled a little.
    fn small() -> Solver<Linear> {
        let mut b = Balls::new();
        for (k, x) in [0.0, 1.9e-3, 3.8e-3].into_iter().enumerate() {
            b.add(Vector3::new(x, 1e-4 * k as f64, 0.0), 1e-3, 2000.0)
                .unwrap();
        }
        let domain = Domain::periodic(Vector3::repeat(-0.05), Vector3::repeat(0.05)).unwrap();
        let template = ContactTemplate::new(Linear {
            kn: 1e5,
            ks: 4e4,
            fric: 0.5,
            ..Default::default()
        });
        let params = SolverParams {
            timestep: Timestep::Fixed(1e-7),
            ..Default::default()
        };
        let mut s = Solver::new(b, domain, template, params).unwrap();
        s.cycle(20).unwrap();
        s
    }

    fn rows(s: &Solver<Linear>) -> Vec<HistoryRow> {
        ["relax", "servo", "bonded-S0"]
            .iter()
            .enumerate()
            .map(|(k, p)| HistoryRow {
                sample: Sample {
                    cycle: 10 * k as u64,
                    ..Sample::of(s)
                },
                phase: p.to_string(),
            })
            .collect()
    }

    #[test]
    fn history_rows_travel_with_the_state() {
        let s = small();
        let h = rows(&s);
        let dir = std::env::temp_dir().join(format!("bondlab-ck-hist-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("state.ckpt");
        s.save_with_history(&path, &h).unwrap();
        let (b, back) = Solver::<Linear>::load_with_history(&path).unwrap();
        assert_eq!(back.as_deref(), Some(&h[..]));
        assert_eq!(
            b.to_checkpoint_bytes().unwrap(),
            s.to_checkpoint_bytes().unwrap()
        );
        // The history does not change the state; without one, an empty history.
        let plain = Solver::<Linear>::load(&path).unwrap();
        assert_eq!(
            plain.to_checkpoint_bytes().unwrap(),
            s.to_checkpoint_bytes().unwrap()
        );
        s.save(&path).unwrap();
        assert_eq!(
            Solver::<Linear>::load_with_history(&path).unwrap().1,
            Some(Vec::new())
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn version_2_files_load_without_a_history() {
        let s = small();
        // Version 2 is version 3 without the history section (here the empty sequence, one
        // zero byte at the end); the version is the varint right after the magic.
        let mut v2 = s.to_checkpoint_bytes().unwrap();
        assert_eq!((v2[8], v2.last()), (FORMAT_VERSION as u8, Some(&0)));
        v2[8] = 2;
        v2.pop();
        let p = Path::new("old.ckpt");
        let (b, h) = Solver::<Linear>::from_checkpoint_bytes_with_history(&v2, p).unwrap();
        assert_eq!(h, None);
        assert_eq!(
            b.to_checkpoint_bytes().unwrap(),
            s.to_checkpoint_bytes().unwrap()
        );
        // A version-2 header on a version-3 body: the history bytes are trailing bytes.
        let mut mixed = s.to_checkpoint_bytes_with_history(&rows(&s)).unwrap();
        mixed[8] = 2;
        let e = Solver::<Linear>::from_checkpoint_bytes(&mixed, p).unwrap_err();
        assert!(e.to_string().contains("trailing bytes"), "{e}");
        mixed[8] = 1;
        let e = Solver::<Linear>::from_checkpoint_bytes(&mixed, p)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("old.ckpt") && e.contains("format version 1") && e.contains("version 3"),
            "{e}"
        );
    }

    #[test]
    fn a_corrupt_history_section_is_an_error_naming_the_file() {
        let s = small();
        let good = s.to_checkpoint_bytes_with_history(&rows(&s)).unwrap();
        let body = s.to_checkpoint_bytes().unwrap().len() - 1;
        let p = Path::new("out/bonded-S0.ckpt");
        let err = |bytes: &[u8]| {
            Solver::<Linear>::from_checkpoint_bytes_with_history(bytes, p)
                .map(|_| ())
                .expect_err("rejected")
                .to_string()
        };
        // Cut inside the history section, a row count past the end, a phase of the wrong
        // kind, bytes after it.
        let e = err(&good[..good.len() - 3]);
        assert!(
            e.starts_with("checkpoint out/bonded-S0.ckpt: history: "),
            "{e}"
        );
        let mut long = good.clone();
        long[body] = 0x7f;
        assert!(err(&long).contains("history: "));
        let mut bad = s.to_checkpoint_bytes_with_history(&rows(&s)[..1]).unwrap();
        // The last row's phase `relax` is its last 5 bytes: make it `re,ax`.
        let n = bad.len();
        bad[n - 3] = b',';
        let e = err(&bad);
        assert!(e.contains("history row 1: phase \"re,ax\""), "{e}");
        let mut extra = good.clone();
        extra.push(0);
        assert!(err(&extra).contains("1 trailing bytes"));
        // Missing section altogether.
        assert!(err(&good[..body]).contains("history: "));
    }
}
