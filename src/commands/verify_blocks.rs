//! The rigid-block part of `bondlab verify`: the cylinder squeeze on both geometries with both
//! models and the hole ([`specimens::blocks::verify`]), printed as one table and written to
//! `OUT/blocks.md`; returns the number of failed rows.

use anyhow::Result;
use specimens::blocks::scene_run::rows_table;
use std::path::Path;
use std::time::Instant;

/// Runs the block rows (`quick`: small specimens) with their files under `OUT/blocks/`.
pub fn run(out: &Path, quick: bool) -> Result<usize> {
    let t = Instant::now();
    println!("\nrigid blocks (docs/protocols.md §3 cylinder squeeze, §4 hole)");
    let rows = specimens::blocks::verify::run(quick, out)?;
    let table = rows_table(&rows);
    print!("{table}");
    let failed = rows.iter().filter(|r| r.pass == Some(false)).count();
    println!(
        "{} block rows: {failed} failed in {:.1} s",
        rows.len(),
        t.elapsed().as_secs_f64()
    );
    let md = format!(
        "# rigid blocks\n\nE and ν: middle-half (bulk) measure, the literal rule of docs/protocols.md §3 in brackets; spring network judged, soft-bond reported.\n\n{table}"
    );
    harness::report::ensure_dir(out)?;
    harness::report::write_atomic(&out.join("blocks.md"), md.as_bytes())?;
    Ok(failed)
}
