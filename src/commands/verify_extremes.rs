//! `bondlab verify --extremes`: the stability map ([`specimens::extremes`]). Every cell is
//! printed as it finishes; then `OUT/extremes/extremes.json` (`{"cells": [{"model",
//! "specimen", "knob", "value", "outcome", "energy_error", "result_error", "wall_s"}]}`, null
//! where a number does not apply, never NaN), `extremes.md` (the table, with the result, the
//! energy bound, the tolerance of the unit cells and the guard's message of stopped cells) and
//! `extremes.svg` / `extremes.png` (the heat map), each written atomically. Exit status 1
//! when a cell is missed (unstable and not stopped) or a unit cell is outside its tolerance.

use anyhow::{Context, Result};
use harness::report::heatmap::{HeatCell, HeatMap, HeatRow, heatmap_png, heatmap_svg};
use specimens::extremes::{Cell, Knob, Outcome, SpecimenKind, full_plan, run_cells, to_json};
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// Whether a unit cell's result is outside its round-off tolerance.
fn off_tolerance(c: &Cell) -> bool {
    match (c.tolerance, c.result_error) {
        (Some(t), Some(e)) => e.abs() > t,
        _ => false,
    }
}

fn sci(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.2e}"))
}

/// The Markdown table (and counts) of `cells`; `wall` the map's wall time (s).
pub fn markdown(cells: &[Cell], wall: f64) -> String {
    let count = |o: Outcome| cells.iter().filter(|c| c.outcome == o).count();
    let mut md = format!(
        "# Stability map\n\n{} cells: {} stable, {} stopped by the guard, {} missed; {:.1} s wall.\n\n",
        cells.len(),
        count(Outcome::Stable),
        count(Outcome::Stopped),
        count(Outcome::Missed),
        wall
    );
    md += "Result: brick `tt` peak / bond E*; packing bulk modulus / E*; cylinder E / E_in. \
           Result error against the specimen's reference cell; energy error |W − ΔU − ΔK − D| \
           over the largest term, with the scheme's bound beside it; unit cells: the round-off \
           tolerance derived from their cycles.\n\n";
    md += "| model | specimen | knob | value | outcome | cycles | energy error (bound) | result | result error (tolerance) | wall s | note |\n|---|---|---|---:|---|---:|---|---:|---|---:|---|\n";
    for c in cells {
        let tol = c
            .tolerance
            .map_or(String::new(), |t| format!(" (≤ {t:.1e})"));
        let note = c.note.replace('|', "\\|");
        let note = if note.chars().count() > 160 {
            note.chars().take(160).collect::<String>() + "…"
        } else {
            note
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} ({}) | {} | {}{} | {:.2} | {} |",
            c.specimen.model(),
            c.specimen.name(),
            c.knob.name(),
            c.value,
            c.outcome.name(),
            c.cycles,
            sci(c.energy_error),
            sci(c.energy_allowed),
            c.result.map_or("-".into(), |v| format!("{v:.4e}")),
            c.result_error.map_or("-".into(), |v| format!("{v:+.2e}")),
            tol,
            c.wall_s,
            note
        );
    }
    md
}

const GREEN: (u8, u8, u8) = (120, 200, 120);
const PALE: (u8, u8, u8) = (200, 230, 170);
const AMBER: (u8, u8, u8) = (250, 190, 80);
const RED: (u8, u8, u8) = (230, 70, 60);

/// The heat map: one row per specimen and knob, a cell per value coloured by outcome (stable
/// cells pale when their result is more than 10 % from the reference).
pub fn heatmap(cells: &[Cell]) -> HeatMap {
    let mut rows: Vec<HeatRow> = Vec::new();
    for sp in SpecimenKind::ALL {
        for knob in Knob::ALL {
            let mine: Vec<&Cell> = cells
                .iter()
                .filter(|c| c.specimen == sp && c.knob == knob)
                .collect();
            if mine.is_empty() {
                continue;
            }
            rows.push(HeatRow {
                label: format!("{} ({}) / {}", sp.name(), sp.model(), knob.name()),
                cells: mine
                    .iter()
                    .map(|c| {
                        let rgb = match c.outcome {
                            Outcome::Stopped => AMBER,
                            Outcome::Missed => RED,
                            Outcome::Stable
                                if c.result_error.is_some_and(|e| e.abs() > 0.1)
                                    || off_tolerance(c) =>
                            {
                                PALE
                            }
                            Outcome::Stable => GREEN,
                        };
                        let err = c
                            .result_error
                            .map_or(String::new(), |e| format!(" {:+.0}%", 100.0 * e));
                        HeatCell {
                            rgb,
                            text: format!("{}{err}", c.value),
                        }
                    })
                    .collect(),
            });
        }
    }
    HeatMap {
        title: "bondlab stability map: outcome per knob value (result error vs the reference cell)"
            .into(),
        rows,
        legend: vec![
            (GREEN, "stable, result within 10 % of the reference".into()),
            (
                PALE,
                "stable, result more than 10 % off (physics of the knob, not instability)".into(),
            ),
            (AMBER, "stopped by the divergence guard".into()),
            (RED, "missed: unstable and not stopped (a defect)".into()),
        ],
    }
}

/// Checks that `dir` can be created and written, before any work.
fn check_writable(dir: &Path) -> Result<()> {
    harness::report::ensure_dir(dir)?;
    let probe = dir.join(".extremes-write-check");
    harness::report::write_atomic(&probe, b"")
        .with_context(|| format!("output directory {} is not writable", dir.display()))?;
    std::fs::remove_file(&probe).with_context(|| format!("removing {}", probe.display()))?;
    Ok(())
}

/// Writes the four files of `cells` into `dir`.
pub fn write_files(dir: &Path, cells: &[Cell], wall: f64) -> Result<()> {
    let w = |name: &str, bytes: &[u8]| -> Result<()> {
        harness::report::write_atomic(&dir.join(name), bytes)?;
        Ok(())
    };
    w("extremes.json", to_json(cells).as_bytes())?;
    w("extremes.md", markdown(cells, wall).as_bytes())?;
    let map = heatmap(cells);
    w("extremes.svg", heatmap_svg(&map)?.as_bytes())?;
    w("extremes.png", &heatmap_png(&map)?)?;
    Ok(())
}

/// Runs the whole map into `out/extremes/`.
pub fn run(out: &Path) -> Result<ExitCode> {
    let dir = out.join("extremes");
    check_writable(&dir)?;
    let plan = full_plan();
    println!(
        "stability map: {} cells (3 specimens x 6 knobs), files in {}",
        plan.len(),
        dir.display()
    );
    let t0 = Instant::now();
    let cells = run_cells(&plan, |c| {
        println!(
            "  {:<15} {:<18} {:>9} {:<8} energy {:>9} result error {:>10} {:>7.2} s{}",
            c.specimen.name(),
            c.knob.name(),
            c.value,
            c.outcome.name(),
            sci(c.energy_error),
            c.result_error.map_or("-".into(), |v| format!("{v:+.2e}")),
            c.wall_s,
            if c.outcome == Outcome::Stable {
                String::new()
            } else {
                format!(": {}", c.note.chars().take(140).collect::<String>())
            }
        );
    })?;
    let wall = t0.elapsed().as_secs_f64();
    write_files(&dir, &cells, wall)?;
    let missed = cells
        .iter()
        .filter(|c| c.outcome == Outcome::Missed)
        .count();
    let stopped = cells
        .iter()
        .filter(|c| c.outcome == Outcome::Stopped)
        .count();
    let off = cells.iter().filter(|c| off_tolerance(c)).count();
    println!(
        "{} cells in {wall:.1} s: {} stable, {stopped} stopped, {missed} missed; {off} unit cell(s) outside the round-off tolerance; wrote {}",
        cells.len(),
        cells.len() - stopped - missed,
        dir.join("extremes.{json,md,svg,png}").display()
    );
    Ok(if missed == 0 && off == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
