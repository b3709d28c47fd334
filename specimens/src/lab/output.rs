//! Files of one lab run, in `DIR/<run name>/` (every write atomic):
//! * `history.csv`: [`super::record::HEADER`], one row per sample;
//! * `stress_strain.svg` and `stress_strain.png` (900 × 600 pixels, the same chart): σ_zz (or
//!   the deviator for `triax`) in MPa against e_zz in %, the peak marked ([`FigureSign`]:
//!   tension positive, or compression positive with [`super::LabParams::compression_positive`]);
//! * `summary.json`: [`super::LabSummary`] (NaN written as `null`);
//! * `vtk/{start,peak,end}-{balls,contacts}.vtu` and `lab.pvd`: snapshots; the contacts'
//!   `bond_status` cell array colours bonds by state (0 unbonded, 1 bonded, 2 softening,
//!   4 broken in tension, 5 broken in shear). The peak snapshot is the last state whose stress
//!   set a new extreme at least 2 % beyond the previous snapshot's, so within 2 % of the peak.
//!
//! [`read_run`] reads `summary.json` and `history.csv` back (for a report that covers the runs
//! earlier scenes left in the same folder, [`super::report::write_combined_report`]).

use super::record::{HEADER, LabRow, LabSummary, csv_line};
use super::run::LabOutcome;
use super::{LabSpec, LabTest};
use crate::checkpoint::atomic_write;
use crate::error::{Result, SpecimenError};
use crate::solver::Solver;
use crate::vtk::{Pvd, balls_vtu, contacts_vtu};
use contact_api::ContactModel;
use harness::report::plot::{Figure, Mark, Panel, Series, figure_png, figure_svg};
use std::path::Path;

/// A VTK snapshot kept in memory until the run's files are written.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// `start`, `peak` or `end`.
    pub label: &'static str,
    /// Simulated time (s).
    pub time: f64,
    /// The balls VTU document.
    pub balls: String,
    /// The contacts VTU document.
    pub contacts: String,
}

impl Snapshot {
    /// The VTU documents of `s` now.
    pub fn of<M: ContactModel>(label: &'static str, s: &Solver<M>) -> Snapshot {
        Snapshot {
            label,
            time: s.time(),
            balls: balls_vtu(s),
            contacts: contacts_vtu(s),
        }
    }
}

/// Creates `dir` and its parents.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| SpecimenError::Io {
        path: dir.display().to_string(),
        source: e,
    })
}

pub(crate) fn plot_err(path: &Path, e: harness::HarnessError) -> SpecimenError {
    SpecimenError::Io {
        path: path.display().to_string(),
        source: std::io::Error::other(e.to_string()),
    }
}

/// The `(e_zz, stress)` curve of a run: σ_zz, or the deviator for `triax` (-, Pa).
pub fn curve(spec: &LabSpec, rows: &[LabRow]) -> Vec<(f64, f64)> {
    test_curve(spec.test, rows)
}

/// [`curve`] of a run known by its test only (a run read back from its folder).
pub fn test_curve(test: LabTest, rows: &[LabRow]) -> Vec<(f64, f64)> {
    rows.iter().map(|r| (r.strain[2], r.axial(test))).collect()
}

/// A file of a run that is there but cannot be used: an I/O error of kind `InvalidData`
/// naming the file and what is wrong with it.
pub(crate) fn bad_file(path: &Path, reason: impl std::fmt::Display) -> SpecimenError {
    SpecimenError::Io {
        path: path.display().to_string(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, reason.to_string()),
    }
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| SpecimenError::Io {
        path: path.display().to_string(),
        source: e,
    })
}

/// Reads a `summary.json` written by [`write_run`] (`null` numbers back to NaN). The error
/// names the file: unreadable, not JSON, a field missing or of the wrong type, or a test name
/// that is not one of [`LabTest::ALL`].
pub fn read_summary(path: &Path) -> Result<LabSummary> {
    let bytes = read_bytes(path)?;
    let mut s: LabSummary = serde_json::from_slice(&bytes).map_err(|e| bad_file(path, e))?;
    let test = LabTest::parse(&s.test).map_err(|e| bad_file(path, e))?;
    // A `triax` peak deviator is always `Some` (NaN without rows); serde_json wrote NaN as
    // `null`, which reads back as `None`: put the NaN back so the summary is the one written.
    if test == LabTest::Triax && s.peak_deviator_pa.is_none() {
        s.peak_deviator_pa = Some(f64::NAN);
    }
    Ok(s)
}

/// Parses the text of a `history.csv`: the [`HEADER`] line, then one row per line (blank
/// lines are skipped; the derived columns `secant_modulus_pa` and `poisson_ratio` are not
/// read, [`LabRow`] recomputes them). The error says which line and column is wrong.
pub fn parse_history(text: &str) -> std::result::Result<Vec<LabRow>, String> {
    let columns = HEADER.split(',').count();
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h.trim_end() == HEADER => {}
        Some(h) => return Err(format!("header {h:?} is not {HEADER:?}")),
        None => return Err("empty (no header line)".into()),
    }
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let line = line.trim_end();
        if line.is_empty() {
            continue;
        }
        let n = k + 2; // 1-based, after the header
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != columns {
            return Err(format!("line {n}: {} columns, expected {columns}", c.len()));
        }
        let col = |i: usize| HEADER.split(',').nth(i).unwrap_or("?");
        let f = |i: usize| -> std::result::Result<f64, String> {
            c[i].trim()
                .parse::<f64>()
                .map_err(|_| format!("line {n}, column {}: {:?} is not a number", col(i), c[i]))
        };
        let u = |i: usize| -> std::result::Result<u64, String> {
            c[i].trim().parse::<u64>().map_err(|_| {
                format!(
                    "line {n}, column {}: {:?} is not a whole number",
                    col(i),
                    c[i]
                )
            })
        };
        let count = |i: usize| u(i).map(|x| x as usize);
        rows.push(LabRow {
            cycle: u(0)?,
            strain: [f(1)?, f(2)?, f(3)?],
            stress: [f(4)?, f(5)?, f(6)?],
            broken_tension: count(9)?,
            broken_shear: count(10)?,
            broken_ends: count(11)?,
        });
    }
    Ok(rows)
}

/// Reads a `history.csv` written by [`write_run`] ([`parse_history`]); the error names the
/// file.
pub fn read_history(path: &Path) -> Result<Vec<LabRow>> {
    let bytes = read_bytes(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| bad_file(path, e))?;
    parse_history(text).map_err(|e| bad_file(path, e))
}

/// The run in folder `dir` (written by [`write_run`]): `None` when `dir` holds no
/// `summary.json` (not a lab run: a VTK folder, a sweep); with one, its `history.csv` must be
/// there too. The run is named after its folder (the name reports and replacements go by,
/// even if the folder was renamed since).
pub fn read_run(dir: &Path) -> Result<Option<LabOutcome>> {
    let json = dir.join("summary.json");
    match std::fs::metadata(&json) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(SpecimenError::Io {
                path: json.display().to_string(),
                source: e,
            });
        }
        Ok(_) => {}
    }
    let mut summary = read_summary(&json)?;
    let rows = read_history(&dir.join("history.csv"))?;
    if let Some(name) = dir.file_name().and_then(|n| n.to_str()) {
        summary.name = name.to_string();
    }
    Ok(Some(LabOutcome { summary, rows }))
}

/// The y-axis label of [`curve`].
pub fn curve_label(spec: &LabSpec) -> &'static str {
    match spec.test {
        super::LabTest::Triax => "szz - (sxx + syy)/2 (Pa, tension positive)",
        _ => "szz (Pa, tension positive)",
    }
}

/// The sign convention of the lab figures (the files' numbers stay tension positive, Pa).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FigureSign {
    /// Tension and extension positive, the solver's convention (the default).
    #[default]
    TensionPositive,
    /// Compression and shortening positive, the geomechanics habit: stress and strain drawn
    /// negated.
    CompressionPositive,
}

impl FigureSign {
    /// [`FigureSign::CompressionPositive`] when `compression_positive`.
    pub fn of(compression_positive: bool) -> Self {
        if compression_positive {
            FigureSign::CompressionPositive
        } else {
            FigureSign::TensionPositive
        }
    }

    fn factor(self) -> f64 {
        match self {
            FigureSign::TensionPositive => 1.0,
            FigureSign::CompressionPositive => -1.0,
        }
    }

    /// The x-axis label: e_zz in %.
    pub fn strain_label(self) -> &'static str {
        match self {
            FigureSign::TensionPositive => "e_zz (%, extension positive)",
            FigureSign::CompressionPositive => "e_zz (%, shortening positive)",
        }
    }

    /// The y-axis label of `test`'s curve, in MPa.
    pub fn stress_label(self, test: LabTest) -> &'static str {
        match (test, self) {
            (LabTest::Triax, FigureSign::TensionPositive) => {
                "szz - (sxx + syy)/2 (MPa, tension positive)"
            }
            (LabTest::Triax, FigureSign::CompressionPositive) => {
                "(sxx + syy)/2 - szz (MPa, compression positive)"
            }
            (_, FigureSign::TensionPositive) => "szz (MPa, tension positive)",
            (_, FigureSign::CompressionPositive) => "szz (MPa, compression positive)",
        }
    }
}

/// A stress in MPa as a mark or title shows it: 3 significant digits, plain.
pub fn mpa_text(pa: f64) -> String {
    let m = pa / 1e6;
    let places = match m.abs() {
        a if a >= 100.0 => 1,
        a if a >= 10.0 => 2,
        a if a >= 1.0 => 3,
        _ => 4,
    };
    format!("{m:.places$} MPa")
}

/// The figure line of a run: [`test_curve`] as (e_zz in %, stress in MPa) in `sign`'s
/// convention, its peak (the point of largest |stress|) marked with its value.
pub fn figure_series(label: &str, test: LabTest, rows: &[LabRow], sign: FigureSign) -> Series {
    let f = sign.factor();
    let points: Vec<(f64, f64)> = test_curve(test, rows)
        .into_iter()
        .map(|(e, s)| (f * e * 100.0, f * s / 1e6))
        .collect();
    let mark = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|at| Mark {
            at,
            text: format!("peak {}", mpa_text(at.1 * 1e6)),
        });
    Series {
        label: label.to_string(),
        points,
        mark,
    }
}

/// A figure of `panels` with the lab axes of `test` in `sign`'s convention; `legend`: whether
/// to name the lines (not for a run's own figure, whose title names it).
pub fn lab_figure(
    title: &str,
    test: LabTest,
    sign: FigureSign,
    size: (u32, u32),
    panels: Vec<Panel>,
    legend: bool,
) -> Figure {
    Figure {
        title: title.to_string(),
        x_label: sign.strain_label().to_string(),
        y_label: sign.stress_label(test).to_string(),
        size,
        panels,
        legend,
    }
}

/// Writes `fig` as `path` (SVG) and beside it as PNG.
pub(crate) fn write_figure(path: &Path, fig: &Figure) -> Result<()> {
    let svg = figure_svg(fig).map_err(|e| plot_err(path, e))?;
    atomic_write(path, svg.as_bytes())?;
    let png = path.with_extension("png");
    let bytes = figure_png(fig).map_err(|e| plot_err(&png, e))?;
    atomic_write(&png, &bytes)
}

/// Writes every file of a run into `dir` (see the module docs).
pub fn write_run(
    dir: &Path,
    spec: &LabSpec,
    rows: &[LabRow],
    summary: &LabSummary,
    snaps: &[Snapshot],
    vtk: bool,
    sign: FigureSign,
) -> Result<()> {
    // A diverged state (crate::guard) never reaches the files: strains and stresses are
    // finite in every row (the secant modulus and Poisson's ratio are NaN by definition at
    // zero axial strain, and stay so).
    if let Some(r) = rows
        .iter()
        .find(|r| !r.strain.iter().chain(&r.stress).all(|x| x.is_finite()))
    {
        return Err(crate::error::invalid(
            &format!("{}: history row at cycle {}", dir.display(), r.cycle),
            format!("strain {:?}, stress {:?} Pa", r.strain, r.stress),
            "finite values (the state diverged: see the divergence guard)",
        ));
    }
    let mut csv = String::with_capacity(64 + rows.len() * 160);
    csv.push_str(HEADER);
    csv.push('\n');
    for r in rows {
        csv.push_str(&csv_line(r, spec.test));
        csv.push('\n');
    }
    atomic_write(&dir.join("history.csv"), csv.as_bytes())?;
    let json = serde_json::to_string_pretty(summary).map_err(|e| SpecimenError::Io {
        path: dir.join("summary.json").display().to_string(),
        source: std::io::Error::other(e),
    })?;
    let svg = dir.join("stress_strain.svg");
    if !rows.is_empty() {
        let title = format!(
            "{} ({}, rate {} 1/s)",
            spec.name,
            spec.test.name(),
            spec.rate
        );
        let fig = lab_figure(
            &title,
            spec.test,
            sign,
            (900, 600),
            vec![Panel {
                title: String::new(),
                series: vec![figure_series(&spec.name, spec.test, rows, sign)],
            }],
            false,
        );
        write_figure(&svg, &fig)?;
    }
    if vtk && !snaps.is_empty() {
        let vdir = dir.join("vtk");
        ensure_dir(&vdir)?;
        let mut pvd = Pvd::default();
        for sn in snaps {
            let b = format!("vtk/{}-balls.vtu", sn.label);
            let c = format!("vtk/{}-contacts.vtu", sn.label);
            atomic_write(&dir.join(&b), sn.balls.as_bytes())?;
            atomic_write(&dir.join(&c), sn.contacts.as_bytes())?;
            pvd.push(sn.time, &b, 0);
            pvd.push(sn.time, &c, 1);
        }
        pvd.write(&dir.join("lab.pvd"))?;
    }
    // Last: a folder with `summary.json` holds a whole run (`--resume` keeps such runs).
    atomic_write(&dir.join("summary.json"), json.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::LabTest;

    #[test]
    fn figure_lines_are_in_mpa_and_percent_with_the_peak_marked_in_either_sign() {
        // A compression curve: -10, -25 (peak), -20 MPa at e_zz -0.5e-3, -1e-3, -1.2e-3;
        // the deviator of a triax row at p = -1 MPa is σ_zz + 1 MPa.
        let row = |e: f64, s: f64| LabRow {
            cycle: 0,
            strain: [0.0, 0.0, e],
            stress: [-1e6, -1e6, s],
            broken_tension: 0,
            broken_shear: 0,
            broken_ends: 0,
        };
        let rows = [
            row(0.0, 0.0),
            row(-0.5e-3, -10e6),
            row(-1e-3, -25e6),
            row(-1.2e-3, -20e6),
        ];
        let t = figure_series("ucs-S0", LabTest::Ucs, &rows, FigureSign::TensionPositive);
        assert_eq!(t.points[2], (-0.1, -25.0));
        let m = t.mark.unwrap();
        assert_eq!((m.at, m.text.as_str()), ((-0.1, -25.0), "peak -25.00 MPa"));
        let c = figure_series(
            "ucs-S0",
            LabTest::Ucs,
            &rows,
            FigureSign::CompressionPositive,
        );
        assert_eq!(c.points[2], (0.1, 25.0));
        assert_eq!(c.mark.unwrap().text, "peak 25.00 MPa");
        let d = figure_series(
            "triax",
            LabTest::Triax,
            &rows,
            FigureSign::CompressionPositive,
        );
        assert_eq!(d.points[2], (0.1, 24.0));
        assert_eq!(
            FigureSign::CompressionPositive.stress_label(LabTest::Triax),
            "(sxx + syy)/2 - szz (MPa, compression positive)"
        );
        assert_eq!(
            FigureSign::of(false).strain_label(),
            "e_zz (%, extension positive)"
        );
        assert_eq!(mpa_text(6.7782e6), "6.778 MPa");
        assert_eq!(mpa_text(-186.7e6), "-186.7 MPa");
    }

    #[test]
    fn history_lines_read_back_and_bad_ones_say_where() {
        let rows = [
            LabRow {
                cycle: 0,
                strain: [0.0; 3],
                stress: [0.0; 3],
                broken_tension: 0,
                broken_shear: 0,
                broken_ends: 0,
            },
            LabRow {
                cycle: 12,
                strain: [-1.5e-5, -1.25e-5, 1.0 / 3.0 * 1e-4],
                stress: [1e3, -2e3, 3.123456789e6],
                broken_tension: 3,
                broken_shear: 1,
                broken_ends: 2,
            },
        ];
        // The first row has e_zz = 0: NaN secant and Poisson columns, skipped on reading.
        let text = format!(
            "{HEADER}\n{}\n\n{}\n",
            csv_line(&rows[0], LabTest::Tt),
            csv_line(&rows[1], LabTest::Tt)
        );
        assert!(text.contains("NaN"));
        assert_eq!(parse_history(&text).unwrap(), rows);
        assert_eq!(parse_history(&format!("{HEADER}\n")).unwrap(), []);
        let e = parse_history("").unwrap_err();
        assert!(e.contains("no header"), "{e}");
        let e = parse_history("cycle,e_zz\n1,2\n").unwrap_err();
        assert!(e.contains("header \"cycle,e_zz\""), "{e}");
        let bad = text.replace("12,", "x,");
        let e = parse_history(&bad).unwrap_err();
        assert!(
            e.contains("line 4, column cycle") && e.contains("\"x\""),
            "{e}"
        );
        let bad = text.replace("3.123456789e6", "3.1.2");
        let e = parse_history(&bad).unwrap_err();
        assert!(e.contains("column szz_pa"), "{e}");
    }

    #[test]
    fn a_summary_with_null_numbers_reads_back_as_written() {
        let dir = std::env::temp_dir().join(format!("bondlab-summary-{}", std::process::id()));
        ensure_dir(&dir).unwrap();
        let path = dir.join("summary.json");
        let json = r#"{"name":"triax-S0-p100kPa","test":"triax","variant":"S0","strain_rate":1.0,
            "confinement_pa":-1e5,"peak_stress_pa":null,"strain_at_peak":null,
            "peak_deviator_pa":null,"youngs_modulus_pa":null,"poisson_ratio":null,
            "modulus_definition":"","bonds_total":5,"bonds_broken_tension":0,
            "bonds_broken_shear":0,"bonds_broken_ends":null,"bonds_broken_middle":null,
            "bonds_broken_ends_at_peak":null,"bonds_broken_middle_at_peak":null,
            "platen_friction":null,"cycles":0,"servo_cycles":3,"wall_seconds":0.5,"balls":9,
            "stop_reason":"x","reached":false}"#;
        atomic_write(&path, json.as_bytes()).unwrap();
        let s = read_summary(&path).unwrap();
        assert!(s.peak_stress_pa.is_nan() && s.youngs_modulus_pa.is_nan());
        assert!(s.peak_deviator_pa.is_some_and(f64::is_nan));
        assert_eq!(s.servo_cycles, Some(3));
        atomic_write(&path, json.replace("\"triax\"", "\"shear\"").as_bytes()).unwrap();
        let e = read_summary(&path).unwrap_err().to_string();
        assert!(e.contains("summary.json") && e.contains("lab test"), "{e}");
        // No history next to a summary: an error naming the missing file.
        let e = read_run(&dir).unwrap_err().to_string();
        assert!(e.contains("summary.json"), "{e}");
        atomic_write(&path, json.as_bytes()).unwrap();
        let e = read_run(&dir).unwrap_err().to_string();
        assert!(e.contains("history.csv"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
