//! `bondlab verify`: every protocol of [`harness::VERIFY_PLAN`] with its closed-form checks,
//! the conformance suite of every registered model, printed as tables and written to
//! `OUT/verify.md`; exit status 1 if any check fails.

use anyhow::Result;
use harness::Check;
use harness::conformance::{Outcome, SuiteConfig, SuiteReport};
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// One model's conformance suite, monomorphised for it.
pub type SuiteRun = dyn Fn(&SuiteConfig) -> SuiteReport;

struct Row {
    protocol: &'static str,
    model: &'static str,
    check: Check,
}

/// What `bondlab verify` was asked for.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct VerifyOptions {
    /// Small specimens for the brick lab set and the rigid-block rows.
    pub quick: bool,
    /// Brick lab runs at a time (`None`: the number of cores).
    pub jobs: Option<usize>,
    /// Seconds between the progress lines of lab runs still going (`None`: 30).
    pub heartbeat: Option<f64>,
    /// Draw the brick lab figures compression positive.
    pub compression_positive: bool,
}

/// Runs all checks, writing each protocol's CSV and SVG under `OUT/<model>/`, then the
/// brick lab set ([`super::verify_brick`]) and the rigid-block rows
/// ([`super::verify_blocks`]); see [`VerifyOptions`]. `suites`: every registered model in
/// listing order, with the run of its conformance suite when it has a subject.
///
/// The protocol rows run on the built-in models (the closed forms are theirs), so the whole
/// plan runs whatever models are registered.
pub fn run(
    out: &Path,
    opts: &VerifyOptions,
    suites: &[(&'static str, Option<&SuiteRun>)],
) -> Result<ExitCode> {
    let VerifyOptions {
        quick,
        jobs,
        heartbeat,
        compression_positive,
    } = *opts;
    let heartbeat = super::run::heartbeat_interval(heartbeat)?;
    let builtins = models::builtin();
    let max = specimens::lab::run::MAX_JOBS;
    if let Some(j) = jobs
        && !(1..=max).contains(&j)
    {
        anyhow::bail!("--jobs: {j} (allowed: [1, {max}])");
    }
    let start = Instant::now();
    let mut rows = Vec::new();
    let mut markdown = String::from("# bondlab verify\n\n");
    for &(protocol, model) in harness::VERIFY_PLAN {
        let dir = out.join(model);
        let t = Instant::now();
        let report = models::ModelSet::visit(
            &builtins,
            model,
            super::protocol::Protocol {
                name: protocol,
                overrides: &[],
                out: Some(&dir),
            },
        )??;
        let _ = writeln!(
            markdown,
            "## `{protocol}` on `{model}` ({:.2} s)\n\n{}\n",
            t.elapsed().as_secs_f64(),
            harness::verify::markdown_table(&report.checks)
        );
        rows.extend(report.checks.into_iter().map(|check| Row {
            protocol,
            model,
            check,
        }));
    }
    print_table(&rows);
    let mut failed = rows.iter().filter(|r| !r.check.passed).count();

    println!("\nconformance suite (property-based, fixed seed)");
    println!("{:<14} {:<28} {:>7}  result", "model", "property", "cases");
    let config = SuiteConfig::default();
    for &(model, run) in suites {
        let Some(run) = run else {
            println!(
                "{model:<14} {:<28} {:>7}  no conformance subject registered",
                "-", "-"
            );
            let _ = writeln!(
                markdown,
                "## Conformance of `{model}`\n\nno conformance subject registered\n"
            );
            continue;
        };
        let suite = run(&config);
        for r in &suite.results {
            let result = match &r.outcome {
                Outcome::Passed => "pass".to_string(),
                Outcome::Failed(why) => format!("FAIL: {why}"),
                Outcome::Skipped(why) => format!("skipped ({why})"),
            };
            println!(
                "{:<14} {:<28} {:>7}  {result}",
                suite.subject, r.name, r.cases_run
            );
        }
        failed += suite.failures().len();
        let _ = writeln!(markdown, "{suite}");
    }
    // Specimen decks: each adds its failed-check count (and its Markdown).
    let (brick_md, brick_failed) =
        super::verify_brick::run(out, quick, jobs, heartbeat, compression_positive)?;
    markdown.push_str(&brick_md);
    failed += brick_failed;
    failed += super::verify_blocks::run(out, quick)?;
    println!(
        "\n{} closed-form checks, the conformance suites and the specimen decks: {} failed in {:.2} s",
        rows.len(),
        failed,
        start.elapsed().as_secs_f64()
    );
    harness::report::ensure_dir(out)?;
    let path = out.join("verify.md");
    harness::report::write_atomic(&path, markdown.as_bytes())?;
    println!("wrote {}", path.display());
    Ok(if failed == 0 && !rows.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn print_table(rows: &[Row]) {
    let w = rows
        .iter()
        .map(|r| r.check.name.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    println!(
        "{:<10} {:<14} {:<w$}  {:>13}  {:>13}  {:>9}  {:>9}  result",
        "protocol", "model", "check", "expected", "measured", "deviation", "tolerance"
    );
    for r in rows {
        let c = &r.check;
        println!(
            "{:<10} {:<14} {:<w$}  {:>13.6e}  {:>13.6e}  {:>9.2e}  {:>9.2e}  {}",
            r.protocol,
            r.model,
            c.name,
            c.expected,
            c.measured,
            c.deviation,
            c.tolerance,
            if c.passed { "pass" } else { "FAIL" }
        );
    }
}
