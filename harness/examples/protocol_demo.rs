//! Runs `pull` and `shear` on the linear model and writes the CSV and SVG files to a directory
//! (default `out/harness-demo`): `cargo run --release -p harness --example protocol_demo [DIR]`.

use harness::run_protocol;
use models::Linear;
use std::path::PathBuf;

fn main() -> Result<(), harness::HarnessError> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("out/harness-demo"));
    for name in ["pull", "shear"] {
        let report = run_protocol::<Linear>(name, &[], Some(&dir))?;
        println!("{}", report.render());
    }
    Ok(())
}
