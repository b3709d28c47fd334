//! CSV histories: a long table (one row per contact per record) and a wide table (one column
//! per contact for one quantity).
//!
//! Long format columns: `contact`, then every numeric column of [`crate::record::COLUMNS`]
//! (units in their rustdoc and in [`column_units`]), then `bond_status` (label) and `events`
//! (`|`-separated event names since the previous record). Values not defined (a stress on a
//! model without area) are empty cells. Numbers are written with Rust's shortest round-trip
//! formatting (scientific outside [1e-3, 1e6)), so a reload is bit-exact.

use crate::driver::ContactHistory;
use crate::error::HarnessError;
use crate::record::{COLUMNS, Column, column, event_text};
use std::path::Path;

fn csv_err(e: impl std::fmt::Display) -> HarnessError {
    HarnessError::Write {
        path: "<memory>".into(),
        reason: format!("CSV encoding: {e}"),
    }
}

/// Shortest round-trip text of a number: plain for magnitudes in [1e-3, 1e6) (and 0),
/// scientific otherwise (`4.9999999999999996e-6`); `None` is an empty cell.
fn cell(v: Option<f64>) -> String {
    match v {
        None => String::new(),
        Some(x) if x == 0.0 || (1e-3..1e6).contains(&x.abs()) || !x.is_finite() => x.to_string(),
        Some(x) => format!("{x:e}"),
    }
}

/// `(name, unit)` of every long-format column, in order.
pub fn column_units() -> Vec<(&'static str, &'static str)> {
    let mut v = vec![("contact", "-")];
    v.extend(COLUMNS.iter().map(|c| (c.name, c.unit)));
    v.push(("bond_status", "-"));
    v.push(("events", "-"));
    v
}

/// The long-format CSV as bytes.
pub fn long_csv(histories: &[ContactHistory]) -> Result<Vec<u8>, HarnessError> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    w.write_record(column_units().iter().map(|(n, _)| *n))
        .map_err(csv_err)?;
    let mut row: Vec<String> = Vec::with_capacity(COLUMNS.len() + 3);
    for h in histories {
        for r in &h.records {
            row.clear();
            row.push(h.label.clone());
            row.extend(COLUMNS.iter().map(|c| cell(c.value(r))));
            row.push(r.bond_status.label().to_string());
            row.push(event_text(r.events));
            w.write_record(&row).map_err(csv_err)?;
        }
    }
    w.into_inner().map_err(csv_err)
}

/// The wide-format CSV as bytes: columns `step`, `<x>`, then `<y>_<label>` per contact, one row
/// per recorded step (the union of the contacts' record steps; a contact without a record at
/// that step leaves its cell empty). The `x` value of a row is taken from the first contact that
/// has a record at that step, so choose an `x` all contacts share (`step`, `time`, or the
/// displacement when every contact follows the same motion, as in the seed's decks).
pub fn wide_csv(histories: &[ContactHistory], x: &str, y: &str) -> Result<Vec<u8>, HarnessError> {
    let xc: &Column = column(x)?;
    let yc: &Column = column(y)?;
    let mut steps: Vec<u64> = histories
        .iter()
        .flat_map(|h| h.records.iter().map(|r| r.step))
        .collect();
    steps.sort_unstable();
    steps.dedup();
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let mut header = vec!["step".to_string()];
    if x != "step" {
        header.push(x.to_string());
    }
    header.extend(histories.iter().map(|h| format!("{y}_{}", h.label)));
    w.write_record(&header).map_err(csv_err)?;
    let mut cursors = vec![0usize; histories.len()];
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    for s in steps {
        row.clear();
        row.push(s.to_string());
        let mut xval = None;
        let mut ys = Vec::with_capacity(histories.len());
        for (h, cur) in histories.iter().zip(cursors.iter_mut()) {
            while *cur < h.records.len() && h.records[*cur].step < s {
                *cur += 1;
            }
            match h.records.get(*cur).filter(|r| r.step == s) {
                Some(r) => {
                    if xval.is_none() {
                        xval = Some(xc.value(r));
                    }
                    ys.push(cell(yc.value(r)));
                }
                None => ys.push(String::new()),
            }
        }
        if x != "step" {
            row.push(cell(xval.flatten()));
        }
        row.extend(ys);
        w.write_record(&row).map_err(csv_err)?;
    }
    w.into_inner().map_err(csv_err)
}

/// Writes the long-format CSV to `path` atomically.
pub fn write_long_csv(path: &Path, histories: &[ContactHistory]) -> Result<(), HarnessError> {
    let bytes = long_csv(histories)?;
    super::write_atomic(path, &bytes)
}

/// Writes the wide-format CSV (see [`wide_csv`]) to `path` atomically.
pub fn write_wide_csv(
    path: &Path,
    histories: &[ContactHistory],
    x: &str,
    y: &str,
) -> Result<(), HarnessError> {
    let bytes = wide_csv(histories, x, y)?;
    super::write_atomic(path, &bytes)
}
