//! `bondlab models`: the property tables of the registered models.

use anyhow::Result;
use contact_api::Access;
use models::ModelSet;
use std::process::ExitCode;

/// Prints every registered model (or the one named) with its properties.
pub fn run(name: Option<&str>, models: &impl ModelSet) -> Result<ExitCode> {
    let catalog = models.catalog();
    if let Some(n) = name
        && !catalog.iter().any(|m| m.name == n)
    {
        return Err(models.unknown(n).into());
    }
    for info in catalog.iter().filter(|m| name.is_none_or(|n| n == m.name)) {
        println!("{}\n  {}\n", info.name, info.description);
        println!(
            "  {:<14} {:<8} {:<10} {:<4} {:<28} meaning",
            "property", "unit", "default", "rw", "range"
        );
        for p in info.properties {
            let rw = match p.access {
                Access::ReadWrite => "rw",
                Access::ReadOnly => "ro",
            };
            println!(
                "  {:<14} {:<8} {:<10} {:<4} {:<28} {}",
                p.name, p.unit, p.default, rw, p.range, p.description
            );
        }
        println!();
    }
    Ok(ExitCode::SUCCESS)
}
