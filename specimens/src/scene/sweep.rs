//! The resolution sweep (issue 6 item 6): the speed/accuracy trade of the brick's size.
//!
//! For every resolution and seed the sweep runs the whole chain on its own: §1.1 genesis (the
//! scene's `[genesis]` table with `resolution` and `seed` replaced), §1.2 bonding with the
//! step's one variant, then one tension and one compression test (default `tt2` and `ucs2` at
//! 1.0 s⁻¹, from the same bonded state). Per resolution it reports the mean and the sample
//! standard deviation over the seeds of E (from the tension test), the tensile and the
//! compressive peaks, and the wall time of the chain (genesis + bonding + both tests).
//!
//! Samples are independent and run concurrently on `jobs` threads (each deterministic by
//! itself, so the numbers do not depend on `jobs`; only the wall times do, as the samples
//! share the cores).
//!
//! Files, under `DIR/<step name>/`: `res-<R>-seed-<S>/<test>/…` (every lab output) and
//! `res-<R>-seed-<S>/sample.json` (the sample, written last, so `--resume` keeps it),
//! `samples.csv` (one row per sample), `resolution.md` (the table) and `resolution.svg` (peaks
//! against wall time, one point per resolution).

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bonding::{BondVariant, bond_variant};
use crate::error::{Result, SpecimenError, invalid};
use crate::genesis::{BrickParams, brick_genesis};
use crate::lab::output::plot_err;
use crate::lab::{LabParams, LabSpec, LabTest, default_jobs, run_test};

/// What a sweep step runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// Step name (its output folder).
    pub name: String,
    /// Resolutions (balls across the width), each in [3, 40].
    pub resolutions: Vec<f64>,
    /// Genesis seeds, at least one.
    pub seeds: Vec<u64>,
    /// The bonding variant.
    pub variant: BondVariant,
    /// Tension test (`tt` or `tt2`) and compression test (`ucs2`, or `ucs` when available).
    pub tests: [LabTest; 2],
    /// Strain rate of both tests (1/s), > 0.
    pub rate: f64,
    /// Samples run at once; 0: one per thread of the current pool (`--threads`; a scene's
    /// top-level `jobs` key sets it).
    pub jobs: usize,
}

/// One resolution and seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSample {
    /// Resolution.
    pub resolution: f64,
    /// Genesis seed.
    pub seed: u64,
    /// Balls.
    pub balls: usize,
    /// Genesis cycles (relaxation + servo).
    pub genesis_cycles: u64,
    /// Young's modulus of the tension test (Pa).
    #[serde(deserialize_with = "crate::lab::record::nan_if_null")]
    pub youngs_modulus_pa: f64,
    /// Tensile peak (Pa, positive).
    #[serde(deserialize_with = "crate::lab::record::nan_if_null")]
    pub tension_peak_pa: f64,
    /// Compressive peak (Pa, negative).
    #[serde(deserialize_with = "crate::lab::record::nan_if_null")]
    pub compression_peak_pa: f64,
    /// Both tests reached their stop condition.
    pub reached: bool,
    /// Wall time of the genesis (s).
    pub genesis_seconds: f64,
    /// Wall time of the whole chain (s).
    pub total_seconds: f64,
}

/// Mean and spread over the seeds of one resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Resolution.
    pub resolution: f64,
    /// Samples (seeds).
    pub samples: usize,
    /// Mean ball count.
    pub balls: f64,
    /// E: mean and sample standard deviation (Pa; the spread is NaN for one seed).
    pub youngs_modulus_pa: (f64, f64),
    /// Tensile peak: mean and standard deviation (Pa).
    pub tension_peak_pa: (f64, f64),
    /// Compressive peak: mean and standard deviation (Pa).
    pub compression_peak_pa: (f64, f64),
    /// Mean wall time of a chain (s).
    pub seconds: f64,
}

impl SweepSpec {
    /// Checks the ranges (errors name the key).
    pub fn validate(&self) -> Result<()> {
        if self.resolutions.is_empty() {
            return Err(invalid(
                "sweep `resolutions`",
                "[]",
                "at least one resolution",
            ));
        }
        for &r in &self.resolutions {
            if !(3.0..=40.0).contains(&r) {
                return Err(invalid("sweep `resolutions`", r, "each in [3, 40]"));
            }
        }
        if self.seeds.is_empty() {
            return Err(invalid("sweep `seeds`", "[]", "at least one seed"));
        }
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(invalid("sweep `rate`", self.rate, "finite, > 0 (1/s)"));
        }
        if !self.tests[0].is_tension() || self.tests[1].is_tension() {
            return Err(invalid(
                "sweep `tests`",
                format!("[{}, {}]", self.tests[0].name(), self.tests[1].name()),
                "a tension test then a compression test, e.g. [\"tt2\", \"ucs2\"]",
            ));
        }
        Ok(())
    }
}

/// Mean and sample standard deviation (NaN for one value: a single seed has no spread).
fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (m, f64::NAN);
    }
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

/// Groups samples by resolution, in the spec's order.
pub fn rows(spec: &SweepSpec, samples: &[SweepSample]) -> Vec<SweepRow> {
    spec.resolutions
        .iter()
        .map(|&r| {
            let s: Vec<&SweepSample> = samples.iter().filter(|s| s.resolution == r).collect();
            let pick = |f: &dyn Fn(&SweepSample) -> f64| s.iter().map(|x| f(x)).collect::<Vec<_>>();
            SweepRow {
                resolution: r,
                samples: s.len(),
                balls: mean_std(&pick(&|x| x.balls as f64)).0,
                youngs_modulus_pa: mean_std(&pick(&|x| x.youngs_modulus_pa)),
                tension_peak_pa: mean_std(&pick(&|x| x.tension_peak_pa)),
                compression_peak_pa: mean_std(&pick(&|x| x.compression_peak_pa)),
                seconds: mean_std(&pick(&|x| x.total_seconds)).0,
            }
        })
        .collect()
}

fn run_one(
    genesis: &BrickParams,
    spec: &SweepSpec,
    resolution: f64,
    seed: u64,
    dir: &Path,
) -> Result<SweepSample> {
    let t0 = Instant::now();
    let p = BrickParams {
        resolution,
        seed,
        ..*genesis
    };
    let (iso, g) = brick_genesis(&p)?;
    let genesis_seconds = crate::wall_seconds(t0);
    let (bonded, _) = bond_variant(iso, &spec.variant)?;
    let sample_dir = dir.join(sample_folder(resolution, seed));
    let mut out = Vec::new();
    for test in spec.tests {
        let lab = LabSpec::new(test, spec.rate, None, &spec.variant.tag);
        out.push(run_test(
            &bonded,
            &lab,
            &LabParams::default(),
            Some(&sample_dir),
        )?);
    }
    let sample = SweepSample {
        resolution,
        seed,
        balls: bonded.balls().len(),
        genesis_cycles: g.relax_cycles + g.servo_cycles,
        youngs_modulus_pa: out[0].summary.youngs_modulus_pa,
        tension_peak_pa: out[0].summary.peak_stress_pa,
        compression_peak_pa: out[1].summary.peak_stress_pa,
        reached: out.iter().all(|o| o.summary.reached),
        genesis_seconds,
        total_seconds: crate::wall_seconds(t0),
    };
    let path = sample_dir.join(SAMPLE_FILE);
    let json = serde_json::to_string_pretty(&sample).map_err(|e| SpecimenError::Io {
        path: path.display().to_string(),
        source: std::io::Error::other(e),
    })?;
    crate::checkpoint::atomic_write(&path, json.as_bytes())?;
    Ok(sample)
}

/// The file in a sample's folder that holds its [`SweepSample`] (JSON, NaN as `null`),
/// written last: a folder with it holds a whole sample (`--resume` keeps such samples).
pub const SAMPLE_FILE: &str = "sample.json";

/// The samples of a sweep, `(resolution, seed)`, resolution-major in seed order (the order
/// of the report).
pub fn samples_of(spec: &SweepSpec) -> Vec<(f64, u64)> {
    spec.resolutions
        .iter()
        .flat_map(|&r| spec.seeds.iter().map(move |&s| (r, s)))
        .collect()
}

/// The folder of a sample, relative to the sweep's folder.
pub fn sample_folder(resolution: f64, seed: u64) -> String {
    format!("res-{resolution}-seed-{seed}")
}

/// The sample stored in `folder` ([`SAMPLE_FILE`]), if it is there and readable.
pub fn stored_sample(folder: &Path) -> Option<SweepSample> {
    let text = std::fs::read_to_string(folder.join(SAMPLE_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Runs the samples `which` (indices into [`samples_of`]) `jobs` at a time in the current
/// rayon pool, the largest resolutions first, each writing its folder under `dir`; `done`
/// sees every sample's index and result as it finishes (any order, any thread). Returns the
/// results by index, in the order of `which` sorted; a failed sample does not stop the
/// others.
pub fn run_samples(
    genesis: &BrickParams,
    spec: &SweepSpec,
    dir: &Path,
    which: &[usize],
    jobs: usize,
    done: &(dyn Fn(usize, &Result<SweepSample>) + Sync),
) -> Result<Vec<(usize, Result<SweepSample>)>> {
    let work = samples_of(spec);
    let jobs = if jobs == 0 { default_jobs() } else { jobs };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| SpecimenError::ThreadPool(e.to_string()))?;
    // Largest resolutions first (the order of the list is the order of the report), so the
    // long samples do not end up last on one thread.
    let mut order: Vec<usize> = which.to_vec();
    order.sort_by(|&a, &b| work[b].0.total_cmp(&work[a].0).then(a.cmp(&b)));
    let mut ran: Vec<(usize, Result<SweepSample>)> = pool.install(|| {
        order
            .par_iter()
            .map(|&k| {
                let (r, s) = work[k];
                let x = run_one(genesis, spec, r, s, dir);
                done(k, &x);
                (k, x)
            })
            .collect()
    });
    ran.sort_by_key(|(k, _)| *k);
    Ok(ran)
}

/// The rows of `samples` (every sample of the sweep, in [`samples_of`] order) and the files
/// `samples.csv`, `resolution.md` and `resolution.svg` in `dir`.
pub fn finish(spec: &SweepSpec, samples: &[SweepSample], dir: &Path) -> Result<Vec<SweepRow>> {
    let rows = rows(spec, samples);
    write_files(spec, samples, &rows, dir)?;
    Ok(rows)
}

/// Runs the sweep, writing its files under `out/<spec.name>/`; `done` sees every sample as it
/// finishes (any order). Returns the samples (resolution-major, seed order) and the rows; the
/// first failed sample (in that order) is the error, after the others have run.
pub fn run_sweep(
    genesis: &BrickParams,
    spec: &SweepSpec,
    out: &Path,
    done: &(dyn Fn(&SweepSample) + Sync),
) -> Result<(Vec<SweepSample>, Vec<SweepRow>)> {
    spec.validate()?;
    let dir = out.join(&spec.name);
    let all: Vec<usize> = (0..samples_of(spec).len()).collect();
    let ran = run_samples(genesis, spec, &dir, &all, spec.jobs, &|_, x| {
        if let Ok(x) = x {
            done(x);
        }
    })?;
    let samples: Vec<SweepSample> = ran.into_iter().map(|(_, x)| x).collect::<Result<_>>()?;
    let rows = finish(spec, &samples, &dir)?;
    Ok((samples, rows))
}

/// `samples.csv`, `resolution.md` and `resolution.svg`.
fn write_files(
    spec: &SweepSpec,
    samples: &[SweepSample],
    rows: &[SweepRow],
    dir: &Path,
) -> Result<()> {
    let mut csv = String::from(
        "resolution,seed,balls,genesis_cycles,youngs_modulus_pa,tension_peak_pa,compression_peak_pa,reached,genesis_seconds,total_seconds\n",
    );
    for s in samples {
        csv += &format!(
            "{},{},{},{},{:e},{:e},{:e},{},{:.3},{:.3}\n",
            s.resolution,
            s.seed,
            s.balls,
            s.genesis_cycles,
            s.youngs_modulus_pa,
            s.tension_peak_pa,
            s.compression_peak_pa,
            s.reached,
            s.genesis_seconds,
            s.total_seconds
        );
    }
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        harness::report::write_atomic(&path, bytes).map_err(|e| plot_err(&path, e))
    };
    write("samples.csv", csv.as_bytes())?;
    write("resolution.md", markdown(spec, rows).as_bytes())?;
    let series = vec![
        (
            format!("{} peak (MPa)", spec.tests[0].name()),
            rows.iter()
                .map(|r| (r.seconds, r.tension_peak_pa.0 / 1e6))
                .collect(),
        ),
        (
            format!("|{} peak| (MPa)", spec.tests[1].name()),
            rows.iter()
                .map(|r| (r.seconds, -r.compression_peak_pa.0 / 1e6))
                .collect(),
        ),
        (
            "E (GPa)".to_string(),
            rows.iter()
                .map(|r| (r.seconds, r.youngs_modulus_pa.0 / 1e9))
                .collect(),
        ),
    ];
    let svg = harness::report::plot::svg_xy(
        "brick resolution sweep: mean over seeds, one point per resolution",
        "wall time per sample (s)",
        "MPa / GPa",
        (900, 600),
        &series,
    )
    .map_err(|e| plot_err(&dir.join("resolution.svg"), e))?;
    write("resolution.svg", svg.as_bytes())?;
    Ok(())
}

/// The per-resolution table (mean ± sample standard deviation over the seeds).
pub fn markdown(spec: &SweepSpec, rows: &[SweepRow]) -> String {
    // One seed has no spread: "–" rather than a misleading "± 0.00".
    let pm = |(m, s): (f64, f64), scale: f64| {
        if s.is_nan() {
            format!("{:.2} ± –", m / scale)
        } else {
            format!("{:.2} ± {:.2}", m / scale, s / scale)
        }
    };
    let mut md = format!(
        "| resolution | seeds | balls | E (GPa) | {} peak (MPa) | {} peak (MPa) | C/T | wall s per sample |\n|---|---|---|---|---|---|---|---|\n",
        spec.tests[0].name(),
        spec.tests[1].name()
    );
    for r in rows {
        md += &format!(
            "| {} | {} | {:.0} | {} | {} | {} | {:.2} | {:.1} |\n",
            r.resolution,
            r.samples,
            r.balls,
            pm(r.youngs_modulus_pa, 1e9),
            pm(r.tension_peak_pa, 1e6),
            pm(r.compression_peak_pa, 1e6),
            -r.compression_peak_pa.0 / r.tension_peak_pa.0,
            r.seconds
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_spread() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0, 4.0]);
        assert!((m - 2.5).abs() < 1e-15);
        // Sample variance: (2.25 + 0.25 + 0.25 + 2.25)/3 = 5/3.
        assert!((s - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        let (m1, s1) = mean_std(&[7.0]);
        assert_eq!(m1, 7.0);
        assert!(s1.is_nan(), "one value has no sample spread: {s1}");
    }
}
