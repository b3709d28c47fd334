//! `bondlab protocol`: one model through one single-contact protocol.

use anyhow::Result;
use std::path::Path;
use std::process::ExitCode;

/// Lists the protocols.
pub fn list() -> Result<ExitCode> {
    anyhow::bail!("protocols are not wired yet")
}

/// Runs a protocol.
pub fn run(_name: &str, _model: &str, _sets: &[String], _out: &Path) -> Result<ExitCode> {
    anyhow::bail!("protocols are not wired yet")
}
