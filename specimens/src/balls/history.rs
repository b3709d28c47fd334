//! Cell histories to CSV: one row per sample with the cycle, time, diagonal cell stress,
//! average ratio, porosity, coordination number and intact bonds, tagged with the phase.
//!
//! A [`History`] keeps every row it holds in memory as well ([`History::rows`], ~100 bytes a
//! row), so that the scene runner can store them in each checkpoint it saves
//! ([`crate::checkpoint`]): the history travels with the state.
//!
//! What happens to the file:
//!
//! * a fresh run ([`History::create`]) replaces it with the header alone;
//! * a resumed run ([`History::resume`]) leaves it as it is until it either reuses a saved
//!   state, then the file is rewritten from the rows that state carries ([`History::reset`]),
//!   or writes a row before any reuse, then it is rewritten to the header alone first (a
//!   resumed scene rebuilds its own history, as a fresh run of it would write it; rows of
//!   earlier scenes are kept only in the states they saved). Rows of a step interrupted by
//!   a crash are thus dropped, never duplicated, and a lost file is rebuilt. A scene that
//!   neither reuses a state nor writes a row leaves the file untouched.
//! * a saved state without a history (a version-2 checkpoint) makes the runner fall back to
//!   the old behaviour: the rows in the file are read back ([`read`]) and appended to
//!   ([`History::adopt_file`]).
//!
//! Every rewrite is atomic (`PATH.tmp`, synced, renamed over `PATH`). Rows are buffered and
//! flushed at [`History::flush`] and on drop.

use crate::error::{Result, SpecimenError};
use crate::solver::Solver;
use contact_api::ContactModel;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The CSV header.
pub const HEADER: &str =
    "cycle,time_s,sxx_pa,syy_pa,szz_pa,ratio,porosity,coordination,bonds_intact,phase";

/// One history sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Cycle count of the solver.
    pub cycle: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Diagonal cell stress (Pa, tension positive).
    pub stress: [f64; 3],
    /// Average mechanical ratio.
    pub ratio: f64,
    /// Porosity.
    pub porosity: f64,
    /// Coordination number.
    pub coordination: f64,
    /// Intact bonds (bonded + softening).
    pub bonds: usize,
}

impl Sample {
    /// Measures `s` now.
    pub fn of<M: ContactModel>(s: &Solver<M>) -> Sample {
        let st = s.cell_stress();
        let b = s.bond_counts();
        Sample {
            cycle: s.cycle_count(),
            time: s.time(),
            stress: [st[(0, 0)], st[(1, 1)], st[(2, 2)]],
            ratio: s.average_ratio(),
            porosity: s.porosity(),
            coordination: s.coordination_number(),
            bonds: b[1] + b[2],
        }
    }
}

/// One row of the file: a sample and the phase that took it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HistoryRow {
    /// The sample.
    pub sample: Sample,
    /// Phase label: `relax`, `relax-solve`, `servo` (genesis), `cycle-N`, `solve-N` (scene
    /// step N), or a bonded state's name (one row per bonding). Non-empty, without commas or
    /// line breaks ([`valid_phase`]).
    pub phase: String,
}

/// Whether `phase` can be a CSV field of the file as it is: non-empty, no `,`, `\r`, `\n`.
pub fn valid_phase(phase: &str) -> bool {
    !phase.is_empty() && !phase.contains([',', '\r', '\n'])
}

/// A history CSV file.
#[derive(Debug)]
pub struct History {
    path: PathBuf,
    /// `None` while a resumed run has not touched the file yet.
    out: Option<BufWriter<File>>,
    rows: Vec<HistoryRow>,
}

fn io(path: &Path, e: std::io::Error) -> SpecimenError {
    SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

fn bad_data(path: &Path, line: usize, msg: impl std::fmt::Display) -> SpecimenError {
    io(
        path,
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("line {line}: {msg}"),
        ),
    )
}

fn write_row(w: &mut impl Write, r: &HistoryRow) -> std::io::Result<()> {
    let s = &r.sample;
    writeln!(
        w,
        "{},{:e},{:e},{:e},{:e},{:e},{},{},{},{}",
        s.cycle,
        s.time,
        s.stress[0],
        s.stress[1],
        s.stress[2],
        s.ratio,
        s.porosity,
        s.coordination,
        s.bonds,
        r.phase
    )
}

impl History {
    /// Starts `path` afresh: the header alone (atomic).
    pub fn create(path: &Path) -> Result<History> {
        let mut h = History::resume(path);
        h.rewrite()?;
        Ok(h)
    }

    /// Continues `path` for a resumed run: nothing is read or written until the first
    /// [`History::push`], [`History::reset`] or [`History::adopt_file`] (module docs).
    pub fn resume(path: &Path) -> History {
        History {
            path: path.to_path_buf(),
            out: None,
            rows: Vec::new(),
        }
    }

    /// Replaces the rows with `rows` (those a reused state carries) and rewrites the file
    /// with them (atomic); later rows are appended after them.
    pub fn reset(&mut self, rows: Vec<HistoryRow>) -> Result<()> {
        self.rows = rows;
        self.rewrite()
    }

    /// Takes the rows the file holds as they are (read back with [`read`]; none if it does
    /// not exist) and appends after them, unless this handle has written the file already
    /// (its rows are the file's then). For a reused state without a history.
    pub fn adopt_file(&mut self) -> Result<()> {
        if self.out.is_some() {
            return Ok(());
        }
        self.rows = if self.path.exists() {
            read(&self.path)?
        } else {
            Vec::new()
        };
        // Rewritten rather than opened for appending: drops the tail of an interrupted write.
        self.rewrite()
    }

    /// Writes the header and the rows to `PATH.tmp` and renames it over the file; the handle
    /// then appends to it.
    fn rewrite(&mut self) -> Result<()> {
        let tmp = crate::checkpoint::tmp_path(&self.path);
        let f = File::create(&tmp).map_err(|e| io(&tmp, e))?;
        let mut w = BufWriter::new(f);
        writeln!(w, "{HEADER}").map_err(|e| io(&tmp, e))?;
        for r in &self.rows {
            write_row(&mut w, r).map_err(|e| io(&tmp, e))?;
        }
        w.flush().map_err(|e| io(&tmp, e))?;
        w.get_ref().sync_all().map_err(|e| io(&tmp, e))?;
        // Rows still buffered for the old file are superseded: drop them unwritten, and close
        // the old handle before the rename.
        if let Some(old) = self.out.replace(w) {
            drop(old.into_parts());
        }
        std::fs::rename(&tmp, &self.path).map_err(|e| io(&self.path, e))
    }

    /// Appends a row (`phase`: see [`HistoryRow::phase`]).
    pub fn push(&mut self, s: &Sample, phase: &str) -> Result<()> {
        if !valid_phase(phase) {
            return Err(SpecimenError::InvalidInput {
                what: "history phase".into(),
                value: format!("`{phase}`"),
                allowed: "non-empty, no commas or line breaks".into(),
            });
        }
        let values = [
            s.time,
            s.stress[0],
            s.stress[1],
            s.stress[2],
            s.ratio,
            s.porosity,
        ];
        if !(values.iter().all(|x| x.is_finite()) && s.coordination.is_finite()) {
            // A diverged state (crate::guard) never reaches the file.
            return Err(SpecimenError::InvalidInput {
                what: format!("history row at cycle {} ({phase})", s.cycle),
                value: format!(
                    "time {:e} s, stress {:?} Pa, ratio {:e}, porosity {}, coordination {}",
                    s.time, s.stress, s.ratio, s.porosity, s.coordination
                ),
                allowed: "finite values (the state diverged: see the divergence guard)".into(),
            });
        }
        if self.out.is_none() {
            self.rewrite()?;
        }
        let row = HistoryRow {
            sample: s.clone(),
            phase: phase.to_string(),
        };
        if let Some(out) = &mut self.out {
            write_row(out, &row).map_err(|e| io(&self.path, e))?;
        }
        self.rows.push(row);
        Ok(())
    }

    /// Every row of the file (carried over from a reused state or the old file, and written
    /// by this handle), in order.
    pub fn rows(&self) -> &[HistoryRow] {
        &self.rows
    }

    /// Flushes the buffered rows to the file.
    pub fn flush(&mut self) -> Result<()> {
        match &mut self.out {
            Some(out) => out.flush().map_err(|e| io(&self.path, e)),
            None => Ok(()),
        }
    }
}

/// Reads a history file back. An unterminated last line (a write interrupted by a crash) is
/// dropped; anything else that is not a row as [`History`] writes it is an error naming the
/// file and the line.
pub fn read(path: &Path) -> Result<Vec<HistoryRow>> {
    let text = std::fs::read_to_string(path).map_err(|e| io(path, e))?;
    parse(&text, path)
}

/// Parses the text of a history file ([`read`]); `path` names it in errors.
pub fn parse(text: &str, path: &Path) -> Result<Vec<HistoryRow>> {
    let complete = match text.rfind('\n') {
        Some(k) => &text[..k],
        None => return Ok(Vec::new()),
    };
    let mut lines = complete.split('\n');
    if let Some(h) = lines.next()
        && h != HEADER
    {
        return Err(bad_data(
            path,
            1,
            format!("header `{h}`, expected `{HEADER}`"),
        ));
    }
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let n = k + 2;
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 10 {
            return Err(bad_data(
                path,
                n,
                format!("{} fields, expected 10 ({HEADER})", f.len()),
            ));
        }
        let num = |i: usize| -> Result<f64> {
            f[i].parse::<f64>().map_err(|_| {
                bad_data(
                    path,
                    n,
                    format!(
                        "{} `{}` is not a number",
                        HEADER.split(',').nth(i).unwrap_or("?"),
                        f[i]
                    ),
                )
            })
        };
        let cycle = f[0]
            .parse::<u64>()
            .map_err(|_| bad_data(path, n, format!("cycle `{}` is not a count", f[0])))?;
        let bonds = f[8]
            .parse::<usize>()
            .map_err(|_| bad_data(path, n, format!("bonds_intact `{}` is not a count", f[8])))?;
        if !valid_phase(f[9]) {
            return Err(bad_data(
                path,
                n,
                format!("phase `{}` is empty or holds a line break", f[9]),
            ));
        }
        rows.push(HistoryRow {
            sample: Sample {
                cycle,
                time: num(1)?,
                stress: [num(2)?, num(3)?, num(4)?],
                ratio: num(5)?,
                porosity: num(6)?,
                coordination: num(7)?,
                bonds,
            },
            phase: f[9].to_string(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(cycle: u64, phase: &str) -> HistoryRow {
        HistoryRow {
            sample: Sample {
                cycle,
                time: cycle as f64 * 1.234_567_890_123e-7,
                stress: [-1e5 / 3.0, -0.0, f64::MIN_POSITIVE],
                ratio: 1.0 / 7.0,
                porosity: 0.361_234_567_890_1,
                coordination: 1e-12 / 3.0,
                bonds: 4242,
            },
            phase: phase.to_string(),
        }
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("bondlab-history-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn rows_read_back_bit_for_bit_and_an_interrupted_line_is_dropped() {
        let d = scratch("roundtrip");
        let p = d.join("history.csv");
        let rows = vec![row(100, "servo"), row(200, "servo"), row(200, "bonded-S0")];
        let mut h = History::create(&p).unwrap();
        for r in &rows {
            h.push(&r.sample, &r.phase).unwrap();
        }
        h.flush().unwrap();
        assert_eq!(h.rows(), &rows[..]);
        let text = std::fs::read_to_string(&p).unwrap();
        let back = parse(&text, &p).unwrap();
        assert_eq!(back, rows);
        assert_eq!(back[0].sample.stress[1].to_bits(), (-0.0f64).to_bits());
        // A crash in the middle of a row leaves an unterminated line: not a row.
        let cut = format!("{text}300,1.5e-5,-1e5");
        assert_eq!(parse(&cut, &p).unwrap(), rows);
        // Resuming leaves the file alone until it is written; a reset rewrites it.
        std::fs::write(&p, &cut).unwrap();
        let mut h = History::resume(&p);
        h.flush().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), cut);
        h.reset(rows[..1].to_vec()).unwrap();
        h.push(&rows[2].sample, &rows[2].phase).unwrap();
        drop(h);
        assert_eq!(read(&p).unwrap(), vec![rows[0].clone(), rows[2].clone()]);
        assert!(!d.join("history.csv.tmp").exists());
        // Adopting the old file keeps its complete rows.
        std::fs::write(&p, &cut).unwrap();
        let mut h = History::resume(&p);
        h.adopt_file().unwrap();
        assert_eq!(h.rows(), &rows[..]);
        drop(h);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn malformed_files_are_errors_naming_the_file_and_line() {
        let p = Path::new("out/history.csv");
        let ok = format!("{HEADER}\n100,1e-5,-1e5,-1e5,-1e5,1e-3,0.36,4.5,0,servo\n");
        assert_eq!(parse(&ok, p).unwrap().len(), 1);
        for (bad, what) in [
            (format!("{ok}100,1e-5,-1e5\n"), "line 3: 3 fields"),
            (
                format!("{ok}100,x,-1e5,-1e5,-1e5,1e-3,0.36,4.5,0,servo\n"),
                "line 3: time_s `x`",
            ),
            (
                format!("{ok}-1,1e-5,-1e5,-1e5,-1e5,1e-3,0.36,4.5,0,servo\n"),
                "line 3: cycle `-1`",
            ),
            (
                format!("{ok}100,1e-5,-1e5,-1e5,-1e5,1e-3,0.36,4.5,0,\n"),
                "line 3: phase `` is empty",
            ),
            ("time,stress\n".to_string(), "line 1: header"),
        ] {
            let e = parse(&bad, p).unwrap_err().to_string();
            assert!(e.starts_with("out/history.csv: "), "{e}");
            assert!(e.contains(what), "{what}: {e}");
        }
        let mut h = History::resume(&std::env::temp_dir().join("never-written.csv"));
        assert!(h.push(&row(1, "a").sample, "a,b").is_err());
    }
}
