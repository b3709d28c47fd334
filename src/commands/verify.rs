//! `bondlab verify`: every closed-form check, as a table.

use anyhow::Result;
use std::path::Path;
use std::process::ExitCode;

/// Runs all checks.
pub fn run(_out: &Path) -> Result<ExitCode> {
    anyhow::bail!("verify is not wired yet")
}
