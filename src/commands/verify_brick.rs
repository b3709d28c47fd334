//! The brick part of `bondlab verify`: genesis, bonding and the lab tests of
//! docs/protocols.md §1.1–1.4 ([`specimens::lab`]), a table and the internal-consistency
//! checks of docs/protocols.md §1.6.
//!
//! * default: resolution 10, the run list of docs/protocols.md §1.5; S0: `tt` and `ucs` at ε̇ = 1.0 and 0.1,
//!   `tt2`, `ucs2`, `triax` at 1.0 with p = −10e3, −100e3, −500e3, −1e6, −10e6 Pa; S10 and
//!   S20-COH: `tt2` and `ucs2`.
//! * `--quick`: resolution 6; S0: `tt`, `tt2`, `ucs`, `ucs2`; S10: `tt2`, `ucs2`; all at 1.0
//!   (checks: tt vs tt2 peak, ucs vs ucs2 E, the platen bracket, S10's compression/tension
//!   ratio above S0's, every run reaching its stop).
//! * Both also run S0 `ucs` at 1.0 with frictionless platens (`ucs-S0-mu0`): the bracket
//!   |ucs(μ=0)| ≤ |ucs2| ≤ |ucs(μ=0.5)| of docs/protocols.md §1.6 needs it (the run itself
//!   is bondlab's addition, docs/protocols.md §1.7; [`specimens::lab::report::consistency`]).
//!
//! The runs are independent and run `jobs` at a time ([`specimens::lab::run_list_watched`];
//! `--jobs`, default the number of cores), one line each as they finish and a heartbeat line
//! per run still going every `heartbeat` (`--heartbeat`, 30 s by default), so a log written to
//! a file is never silent for long; the table keeps the list order.
//!
//! Writes `OUT/brick/` (the bonded checkpoints, one folder per run, `lab-report.md` and the
//! group figures) and returns the Markdown section for `OUT/verify.md`.

use anyhow::Result;
use specimens::bonding::{BondVariant, bond_variant};
use specimens::lab::report::{consistency, markdown_checks, markdown_table, text_table};
use specimens::lab::{
    LabJob, LabParams, LabSpec, LabTest, Running, default_jobs, heartbeat_line, run_list_watched,
};
use specimens::{BrickParams, brick_genesis};
use std::path::Path;
use std::time::{Duration, Instant};

/// The §1.2 variants by tag.
fn variant(tag: &str) -> BondVariant {
    let mut v = BondVariant {
        tag: tag.into(),
        ..Default::default()
    };
    match tag {
        "S10" => {
            v.soft = 10.0;
            v.cut = 0.0;
        }
        "S20-COH" => {
            v.soft = 20.0;
            v.cut = 0.0;
            v.coh = 1000e6;
        }
        _ => {}
    }
    v
}

/// The S0 `ucs` with frictionless platens beside the protocol's (module docs).
fn smooth_platens_ucs() -> (usize, LabSpec, Option<f64>) {
    let mut spec = LabSpec::new(LabTest::Ucs, 1.0, None, VARIANTS[0]);
    spec.name.push_str("-mu0");
    (0, spec, Some(0.0))
}

/// The run list: `(variant index into VARIANTS, spec, platen friction of a ucs run or None
/// for the default)`, heaviest first (expected cycles at resolution 10 in the comments), so
/// the long runs start at once.
fn plan(quick: bool) -> Vec<(usize, LabSpec, Option<f64>)> {
    let mut list = Vec::new();
    let mut add = |k: usize, test, rate, p| {
        list.push((k, LabSpec::new(test, rate, p, VARIANTS[k]), None));
    };
    if quick {
        // No rate-0.1 run here: tt at 0.1 takes ~9× the cycles of tt at 1.0 (resolution 6:
        // 31 719 cycles, 31 s beside another run), more than the rest of the quick set.
        add(1, LabTest::Ucs2, 1.0, None);
        add(0, LabTest::Ucs, 1.0, None);
        add(0, LabTest::Ucs2, 1.0, None);
        add(1, LabTest::Tt2, 1.0, None);
        add(0, LabTest::Tt, 1.0, None);
        add(0, LabTest::Tt2, 1.0, None);
        list.insert(1, smooth_platens_ucs());
        return list;
    }
    // triax −10 MPa ~174k cycles; ucs at 0.1 ~10× ucs at 1.0.
    add(0, LabTest::Triax, 1.0, Some(-10e6));
    add(0, LabTest::Ucs, 0.1, None);
    for p in [-1e6, -500e3, -100e3, -10e3] {
        add(0, LabTest::Triax, 1.0, Some(p));
    }
    add(2, LabTest::Ucs2, 1.0, None); // ~94k
    add(1, LabTest::Ucs2, 1.0, None); // ~50k
    add(0, LabTest::Tt, 0.1, None); // ~40k
    add(2, LabTest::Tt2, 1.0, None); // ~22k
    add(0, LabTest::Ucs, 1.0, None);
    add(0, LabTest::Ucs2, 1.0, None); // ~16k
    add(1, LabTest::Tt2, 1.0, None); // ~11k
    add(0, LabTest::Tt, 1.0, None); // ~4k
    add(0, LabTest::Tt2, 1.0, None);
    // ~21k cycles: beside the ucs at 1.0 in the list's order.
    let at = list
        .iter()
        .position(|(_, sp, _)| sp.test == LabTest::Ucs && sp.rate == 1.0)
        .map_or(list.len(), |k| k + 1);
    list.insert(at, smooth_platens_ucs());
    list
}

const VARIANTS: [&str; 3] = ["S0", "S10", "S20-COH"];

/// Runs the brick set into `out/brick`; prints the table and the checks; returns the Markdown
/// section and the number of failed checks.
/// `jobs`: lab runs at a time (`None`: the number of cores); `heartbeat`: wall time between
/// the progress lines of the runs still going; `compression_positive`: the figures'
/// convention (the table's numbers stay tension positive).
pub fn run(
    out: &Path,
    quick: bool,
    jobs: Option<usize>,
    heartbeat: Duration,
    compression_positive: bool,
) -> Result<(String, usize)> {
    let t0 = Instant::now();
    let dir = out.join("brick");
    std::fs::create_dir_all(&dir)?;
    let params = BrickParams {
        resolution: if quick { 6.0 } else { 10.0 },
        ..Default::default()
    };
    println!(
        "\nbrick (docs/protocols.md §1.1-1.4), resolution {}: genesis ...",
        params.resolution
    );
    let (iso, g) = brick_genesis(&params)?;
    println!(
        "genesis: {} balls, {} + {} cycles, {:.1} s",
        g.balls,
        g.relax_cycles,
        g.servo_cycles,
        t0.elapsed().as_secs_f64()
    );
    let list = plan(quick);
    // Bond only the variants the list uses.
    let mut states = Vec::new();
    for (k, tag) in VARIANTS.iter().enumerate() {
        if list.iter().any(|(v, _, _)| *v == k) {
            let v = variant(tag);
            let (s, _) = bond_variant(iso.clone(), &v)?;
            s.save(&dir.join(format!("{}.ckpt", v.state_name())))?;
            states.push(s);
        }
    }
    let used: Vec<usize> = (0..VARIANTS.len())
        .filter(|k| list.iter().any(|(v, _, _)| v == k))
        .collect();
    let lab = LabParams::default();
    let list: Vec<LabJob> = list
        .into_iter()
        .map(|(k, spec, mu)| LabJob {
            state: used.iter().position(|u| *u == k).expect("bonded above"),
            spec,
            params: LabParams {
                platen_friction: mu.or(lab.platen_friction),
                compression_positive,
                ..lab
            },
        })
        .collect();
    let jobs = jobs.unwrap_or_else(default_jobs);
    println!(
        "lab: {} runs, {} at a time",
        list.len(),
        jobs.min(list.len())
    );
    let t_lab = Instant::now();
    let beat = |running: &[Running]| {
        for r in running {
            println!("{}", heartbeat_line(&list[r.index], &r.status));
        }
    };
    let done = |k: usize, r: &specimens::Result<specimens::lab::LabOutcome>| match r {
        Ok(o) => {
            let s = &o.summary;
            println!(
                "  {:<22} peak {:.3e} Pa, E {:.3e} Pa, {} cycles, {:.1} s ({})",
                s.name,
                s.peak_stress_pa,
                s.youngs_modulus_pa,
                s.cycles,
                s.wall_seconds,
                s.stop_reason
            );
        }
        Err(e) => println!("  {:<22} failed: {e}", list[k].spec.name),
    };
    let results = run_list_watched(
        &states,
        &list,
        Some(&dir),
        jobs,
        done,
        Some((heartbeat, beat)),
    )?;
    // The table in the order of docs/protocols.md §1.5 whatever the run order: by variant, test, rate 1.0
    // before 0.1, rising confinement.
    let mut runs = Vec::new();
    for (job, r) in list.iter().zip(results) {
        let o = r.map_err(|e| anyhow::anyhow!("lab run {}: {e}", job.spec.name))?;
        runs.push((job.spec.clone(), o));
    }
    runs.sort_by_key(|(sp, _)| {
        (
            VARIANTS.iter().position(|v| *v == sp.variant),
            LabTest::ALL.iter().position(|t| *t == sp.test),
            sp.rate != 1.0,
            sp.confinement.map(|p| p.abs() as u64),
        )
    });
    let checks = specimens::lab::report::write_report(&dir, &runs, compression_positive)?;
    let summaries: Vec<_> = runs.iter().map(|(_, o)| o.summary.clone()).collect();
    debug_assert_eq!(checks, consistency(&summaries));
    println!("\n{}", text_table(&summaries));
    println!("{:<60} {:<60} result", "consistency check", "numbers");
    for c in &checks {
        println!(
            "{:<60} {:<60} {}",
            c.name,
            c.detail,
            if c.passed { "pass" } else { "FAIL" }
        );
    }
    let failed = checks.iter().filter(|c| !c.passed).count() + usize::from(checks.is_empty());
    let lab_wall = t_lab.elapsed().as_secs_f64();
    println!(
        "brick: {} runs in {lab_wall:.1} s (sum of run walls {:.1} s), total with genesis {:.1} s; {failed} check(s) failed",
        runs.len(),
        summaries.iter().map(|s| s.wall_seconds).sum::<f64>(),
        t0.elapsed().as_secs_f64()
    );
    let md = format!(
        "## Brick lab tests (resolution {}, {} balls)\n\nGenesis {} + {} cycles; lab runs {lab_wall:.1} s wall; total {:.1} s. Files in `brick/`.\n\n{}\n{}\n",
        params.resolution,
        g.balls,
        g.relax_cycles,
        g.servo_cycles,
        t0.elapsed().as_secs_f64(),
        markdown_table(&summaries),
        markdown_checks(&checks)
    );
    Ok((md, failed))
}
