//! Check tables: a measured value against what the model definition implies.

use std::fmt::Write;

/// One comparison of a measured value with its closed-form expectation.
///
/// `deviation = |measured − expected| / scale`, where `scale` is `|expected|` for
/// [`Check::relative`] and an explicit reference (e.g. the peak force) for
/// [`Check::scaled`], so the deviation is always relative and dimensionless. The check passes
/// when `deviation <= tolerance` (a NaN deviation fails).
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What is compared, e.g. `peak compressive force = kn*overlap`.
    pub name: String,
    /// Closed-form value (in the quantity's unit).
    pub expected: f64,
    /// Value measured in the run.
    pub measured: f64,
    /// Relative deviation (dimensionless).
    pub deviation: f64,
    /// Largest accepted deviation (dimensionless).
    pub tolerance: f64,
    /// `deviation <= tolerance`.
    pub passed: bool,
}

impl Check {
    /// Relative to the expected value: `|m − e| / |e|`; when `e = 0` the deviation is `|m|`
    /// (use [`Check::scaled`] to give a meaningful reference instead).
    pub fn relative(name: impl Into<String>, expected: f64, measured: f64, tolerance: f64) -> Self {
        let scale = if expected != 0.0 { expected.abs() } else { 1.0 };
        Self::scaled(name, expected, measured, scale, tolerance)
    }

    /// Relative to a reference magnitude `scale` (> 0): `|m − e| / scale`.
    pub fn scaled(
        name: impl Into<String>,
        expected: f64,
        measured: f64,
        scale: f64,
        tolerance: f64,
    ) -> Self {
        let deviation = (measured - expected).abs() / scale.abs();
        Check {
            name: name.into(),
            expected,
            measured,
            deviation,
            tolerance,
            passed: deviation <= tolerance,
        }
    }
}

/// `<label>: energy balance at end`: the work done on the contact (trapezoidal) against the
/// stored plus dissipated energy of the last record, relative to the work, at 1e-9.
pub fn energy_balance(label: &str, last: &crate::record::Record) -> Check {
    Check::scaled(
        format!("{label}: energy balance at end: work = strain + dissipated (J)"),
        last.work,
        last.energies.strain + last.energies.total_dissipated(),
        last.work.abs().max(f64::MIN_POSITIVE),
        1e-9,
    )
}

/// True when every check passed (and there is at least one).
pub fn all_passed(checks: &[Check]) -> bool {
    !checks.is_empty() && checks.iter().all(|c| c.passed)
}

fn status(c: &Check) -> &'static str {
    if c.passed { "pass" } else { "FAIL" }
}

/// Fixed-width plain-text table: check, expected, measured, deviation, tolerance, result.
pub fn text_table(checks: &[Check]) -> String {
    let w = checks
        .iter()
        .map(|c| c.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(5);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<w$}  {:>14}  {:>14}  {:>10}  {:>10}  result",
        "check", "expected", "measured", "deviation", "tolerance"
    );
    let _ = writeln!(
        s,
        "{}",
        "-".repeat(w + 2 + 14 + 2 + 14 + 2 + 10 + 2 + 10 + 8)
    );
    for c in checks {
        let _ = writeln!(
            s,
            "{:<w$}  {:>14.6e}  {:>14.6e}  {:>10.2e}  {:>10.2e}  {}",
            c.name,
            c.expected,
            c.measured,
            c.deviation,
            c.tolerance,
            status(c)
        );
    }
    s
}

/// The same table in GitHub Markdown.
pub fn markdown_table(checks: &[Check]) -> String {
    let mut s = String::from(
        "| check | expected | measured | deviation | tolerance | result |\n|---|---:|---:|---:|---:|---|\n",
    );
    for c in checks {
        let _ = writeln!(
            s,
            "| {} | {:.6e} | {:.6e} | {:.2e} | {:.2e} | {} |",
            c.name.replace('|', "\\|"),
            c.expected,
            c.measured,
            c.deviation,
            c.tolerance,
            status(c)
        );
    }
    s
}
