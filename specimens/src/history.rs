//! Cell histories to CSV: one row per sample with the cycle, time, diagonal cell stress,
//! average ratio, porosity, coordination number and intact bonds, tagged with the phase.
//!
//! The file is opened in append mode (a resumed run continues the same file); the header is
//! written when the file is new or empty. Rows are buffered and flushed at [`History::flush`]
//! and on drop.

use crate::error::{Result, SpecimenError};
use crate::solver::Solver;
use contact_api::ContactModel;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The CSV header.
pub const HEADER: &str =
    "cycle,time_s,sxx_pa,syy_pa,szz_pa,ratio,porosity,coordination,bonds_intact,phase";

/// One history row.
#[derive(Debug, Clone, PartialEq)]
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

/// A history CSV file.
#[derive(Debug)]
pub struct History {
    path: PathBuf,
    out: BufWriter<std::fs::File>,
    rows: u64,
}

fn io(path: &Path, e: std::io::Error) -> SpecimenError {
    SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

impl History {
    /// Opens (appends to) `path`, writing the header if the file is new or empty.
    pub fn open(path: &Path) -> Result<History> {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| io(path, e))?;
        let empty = f.metadata().map_err(|e| io(path, e))?.len() == 0;
        let mut h = History {
            path: path.to_path_buf(),
            out: BufWriter::new(f),
            rows: 0,
        };
        if empty {
            writeln!(h.out, "{HEADER}").map_err(|e| io(path, e))?;
        }
        Ok(h)
    }

    /// Appends a row.
    pub fn push(&mut self, s: &Sample, phase: &str) -> Result<()> {
        writeln!(
            self.out,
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
            phase
        )
        .map_err(|e| io(&self.path, e))?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written by this handle.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flushes the buffered rows to the file.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| io(&self.path, e))
    }
}
