//! `bondlab protocol`: one model through one single-contact protocol.

use anyhow::Result;
use contact_api::{ContactModel, PropertyValue};
use harness::ProtocolReport;
use harness::protocol::file::ProtocolFile;
use models::{ModelSet, ModelVisitor};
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
pub fn run(
    name: &str,
    model: &str,
    sets: &[String],
    out: &Path,
    models: &impl ModelSet,
) -> Result<ExitCode> {
    let overrides = harness::parse_overrides(sets)?;
    let report = models.visit(
        model,
        Protocol {
            name,
            overrides: &overrides,
            out: Some(out),
        },
    )??;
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
pub fn run_file(path: &Path, out: &Path, models: &impl ModelSet) -> Result<ExitCode> {
    let file = harness::protocol::file::read(path)?;
    let report = models
        .visit(
            &file.model,
            ProtocolFromFile {
                path,
                file: &file,
                out,
            },
        )
        .map_err(|e| anyhow::anyhow!("{}: key `model`: {e}", path.display()))??;
    print!("{}", report.render());
    Ok(ExitCode::SUCCESS)
}

/// A named protocol on the model type a name maps to.
pub(crate) struct Protocol<'a> {
    pub name: &'a str,
    pub overrides: &'a [(String, PropertyValue)],
    pub out: Option<&'a Path>,
}

impl ModelVisitor for Protocol<'_> {
    type Output = Result<ProtocolReport, harness::HarnessError>;
    fn visit<M: ContactModel>(self) -> Self::Output {
        harness::run_protocol::<M>(self.name, self.overrides, self.out)
    }
}

struct ProtocolFromFile<'a> {
    path: &'a Path,
    file: &'a ProtocolFile,
    out: &'a Path,
}

impl ModelVisitor for ProtocolFromFile<'_> {
    type Output = Result<ProtocolReport, harness::HarnessError>;
    fn visit<M: ContactModel>(self) -> Self::Output {
        harness::protocol::file::run_file::<M>(self.path, self.file, Some(self.out))
    }
}
