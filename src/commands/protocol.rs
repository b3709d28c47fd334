//! `bondlab protocol`: one model through one single-contact protocol.

use anyhow::Result;
use std::path::Path;
use std::process::ExitCode;

/// Lists the protocols.
pub fn list() -> Result<ExitCode> {
    for (name, description) in harness::protocol_names() {
        println!("{name:<12} {description}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs protocol `name` on `model` with `--set` overrides, writing into `out`. Exits 1 when a
/// closed-form check of the protocol fails.
pub fn run(name: &str, model: &str, sets: &[String], out: &Path) -> Result<ExitCode> {
    let overrides = harness::parse_overrides(sets)?;
    let report =
        models::with_model!(model, M => harness::run_protocol::<M>(name, &overrides, Some(out)))??;
    print!("{}", report.render());
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        eprintln!(
            "error: a closed-form check of `{name}` on `{model}` failed (see the table above)"
        );
        ExitCode::from(1)
    })
}

/// Runs a protocol written in TOML.
pub fn run_file(path: &Path, out: &Path) -> Result<ExitCode> {
    let file = harness::protocol::file::read(path)?;
    let report = models::with_model!(&file.model, M => harness::protocol::file::run_file::<M>(path, &file, Some(out)))
        .map_err(|e| anyhow::anyhow!("{}: key `model`: {e}", path.display()))??;
    print!("{}", report.render());
    Ok(ExitCode::SUCCESS)
}
