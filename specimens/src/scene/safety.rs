//! The timestep sweep: the speed/accuracy trade of the automatic timestep's safety factor
//! (Δt = safety × the stable estimate, [`crate::solver::Timestep::Auto`]) and of its recompute
//! interval (Δt recomputed every `interval` cycles, 1 = every cycle, PFC's behaviour).
//!
//! From **one** bonded state (no new genesis or bonding: only the timestep changes between
//! rows) the step runs a tension and a compression test (default `tt2` and `ucs2` at
//! 1.0 s⁻¹) for each (safety factor, recompute interval) pair of its lists, each with
//! [`LabParams::timestep_safety`](crate::lab::LabParams::timestep_safety) and
//! [`LabParams::timestep_interval`](crate::lab::LabParams::timestep_interval) set (the
//! intervals default to `[1]`: a plain safety sweep at every-cycle recomputes). Per row it
//! reports the timestep at the start of loading (s), the cycles of both tests, their wall
//! time, E and ν (tension test, secant at half the peak), the tensile and compressive peaks,
//! and the relative difference `(x − x_ref)/|x_ref|` of E, ν and both peaks from the
//! reference row: the **smallest** safety at the **smallest** interval (the most accurate
//! integration of the lists).
//!
//! The runs are independent and go through [`crate::lab::run_list`], `jobs` at a time; every
//! number but the wall times is bit-identical whatever `jobs` or the thread count. The wall
//! time of a row is the sum of its two tests' wall times while they shared the cores with the
//! other runs, so it is comparable between the rows of one sweep (cycles scale as 1/safety; a
//! longer interval saves the per-cycle cost of the recompute) rather than an absolute cost.
//!
//! Why a step of its own rather than `safeties = [...]` in the resolution sweep
//! ([`super::sweep`]): that sweep makes a new specimen per sample (genesis and bonding with
//! `resolution` and `seed` replaced) and averages over seeds, while this one starts every run
//! from the same saved state (a `from` key, like a `lab` step) and compares against a
//! reference row; their keys would be mutually exclusive. Why the interval is a key of this
//! step rather than a step `interval_sweep` of its own: both knobs are the same timestep's,
//! measured the same way from one state against one reference, and the pairs show how they
//! combine (a smaller safety leaves more room for a lagging Δt).
//!
//! Files, under `DIR/<step name>/`: `<test>-<variant>[-r<rate>]-safety<s>[-interval<n>]/…`
//! (every lab output, `summary.json` recording the safety, the interval and the timestep; the
//! `-interval<n>` part whenever `intervals` is not the default `[1]`), `samples.csv` (one row
//! per pair), `safety.md` (the table) and `safety.svg` (the relative differences, and the wall
//! time, against the safety factor, one line per interval; against the interval when there is
//! one safety and several intervals).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};
use crate::lab::output::plot_err;
use crate::lab::{LabJob, LabParams, LabSpec, LabSummary, LabTest, default_jobs, run_list};
use crate::solver::Solver;
use contact_api::ContactModel;

/// The default safety factors of a sweep.
pub const DEFAULT_SAFETIES: [f64; 4] = [0.25, 0.5, 0.8, 1.0];

/// The default recompute intervals of a sweep (cycles): every cycle only.
pub const DEFAULT_INTERVALS: [u32; 1] = [1];

fn default_intervals() -> Vec<u32> {
    DEFAULT_INTERVALS.to_vec()
}

fn one() -> u32 {
    1
}

/// What a safety sweep step runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetySpec {
    /// Step name (its output folder), default `safety`.
    pub name: String,
    /// Safety factors (-), each in (0, 1], distinct, at least one; the smallest is the
    /// reference.
    pub safeties: Vec<f64>,
    /// Recompute intervals of the automatic timestep (cycles), each ≥ 1, distinct, at least
    /// one; default [`DEFAULT_INTERVALS`]. The rows are every (safety, interval) pair; the
    /// smallest interval (with the smallest safety) is the reference.
    #[serde(default = "default_intervals")]
    pub intervals: Vec<u32>,
    /// Tension test (`tt` or `tt2`) then compression test (`ucs` or `ucs2`).
    pub tests: [LabTest; 2],
    /// Strain rate of both tests (1/s), in [1e-9, 1e3].
    pub rate: f64,
    /// Bonded-variant tag of the state (run names and reports), e.g. `S0`.
    pub variant: String,
    /// Runs at a time; 0: [`default_jobs`] (a scene's top-level `jobs` key sets it).
    pub jobs: usize,
}

/// Relative differences `(x − x_ref)/|x_ref|` (-) from the reference row; 0 on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyDiffs {
    /// Of Young's modulus.
    pub youngs_modulus: f64,
    /// Of Poisson's ratio.
    pub poisson_ratio: f64,
    /// Of the tensile peak.
    pub tension_peak: f64,
    /// Of the compressive peak (a stronger specimen is positive: both peaks are divided by
    /// the magnitude of the reference's).
    pub compression_peak: f64,
}

/// One (safety factor, recompute interval) pair's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetyRow {
    /// Safety factor (-).
    pub safety: f64,
    /// Recompute interval of the automatic timestep (cycles); 1 in rows written before it
    /// was swept.
    #[serde(default = "one")]
    pub interval: u32,
    /// Timestep at the start of the tension test's loading (s).
    pub timestep_s: f64,
    /// Cycles of the tension and the compression test.
    pub cycles: [u64; 2],
    /// Wall time of both tests (s), summed.
    pub wall_seconds: f64,
    /// Young's modulus of the tension test (Pa).
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio of the tension test (-).
    pub poisson_ratio: f64,
    /// Tensile peak (Pa, positive).
    pub tension_peak_pa: f64,
    /// Compressive peak (Pa, negative).
    pub compression_peak_pa: f64,
    /// Both tests reached their stop condition.
    pub reached: bool,
    /// Relative differences from the reference row (the smallest safety at the smallest
    /// interval).
    pub diff: SafetyDiffs,
}

impl SafetySpec {
    /// A spec with the defaults: [`DEFAULT_SAFETIES`], [`DEFAULT_INTERVALS`], `tt2` and
    /// `ucs2` at 1 s⁻¹, step name `safety`, `jobs` 0.
    pub fn new(variant: &str) -> SafetySpec {
        SafetySpec {
            name: "safety".into(),
            safeties: DEFAULT_SAFETIES.to_vec(),
            intervals: default_intervals(),
            tests: [LabTest::Tt2, LabTest::Ucs2],
            rate: 1.0,
            variant: variant.into(),
            jobs: 0,
        }
    }

    /// Checks the ranges; an error's `what` is "safety sweep" and the key in backticks, e.g.
    /// ``safety sweep `safeties` `` (the scene parser reports it as that key).
    pub fn validate(&self) -> Result<()> {
        if self.safeties.is_empty() {
            return Err(invalid(
                "safety sweep `safeties`",
                "[]",
                "at least one safety factor",
            ));
        }
        for (i, &f) in self.safeties.iter().enumerate() {
            if !(f.is_finite() && (1e-6..=1.0).contains(&f)) {
                return Err(invalid("safety sweep `safeties`", f, "each in (0, 1]"));
            }
            if self.safeties[..i].contains(&f) {
                return Err(invalid(
                    "safety sweep `safeties`",
                    format!("{f} twice"),
                    "distinct safety factors",
                ));
            }
        }
        if self.intervals.is_empty() {
            return Err(invalid(
                "safety sweep `intervals`",
                "[]",
                "at least one recompute interval",
            ));
        }
        for (i, &n) in self.intervals.iter().enumerate() {
            if n == 0 {
                return Err(invalid(
                    "safety sweep `intervals`",
                    0,
                    crate::solver::TIMESTEP_INTERVAL_ALLOWED,
                ));
            }
            if self.intervals[..i].contains(&n) {
                return Err(invalid(
                    "safety sweep `intervals`",
                    format!("{n} twice"),
                    "distinct recompute intervals",
                ));
            }
        }
        if !(self.rate.is_finite() && (1e-9..=1e3).contains(&self.rate)) {
            return Err(invalid("safety sweep `rate`", self.rate, "[1e-9, 1e3] 1/s"));
        }
        let [t, c] = self.tests;
        if !t.is_tension() || !matches!(c, LabTest::Ucs | LabTest::Ucs2) {
            return Err(invalid(
                "safety sweep `tests`",
                format!("[{}, {}]", t.name(), c.name()),
                "a tension test (tt, tt2) then an unconfined compression test (ucs, ucs2)",
            ));
        }
        if !super::valid_name(&self.name) {
            return Err(invalid(
                "safety sweep `name`",
                format!("{:?}", self.name),
                "letters, digits, `-`, `_`, `.`",
            ));
        }
        Ok(())
    }

    /// The run name of `test` at safety `f` and recompute interval `n`:
    /// [`LabSpec::default_name`] then `-safety<f>`, then `-interval<n>` unless the sweep's
    /// intervals are the default `[1]` (a plain safety sweep keeps its names).
    pub fn run_name(&self, test: LabTest, f: f64, n: u32) -> String {
        let base = format!(
            "{}-safety{f}",
            LabSpec::default_name(test, self.rate, None, &self.variant)
        );
        if self.sweeps_intervals() {
            format!("{base}-interval{n}")
        } else {
            base
        }
    }

    /// Whether the intervals are anything but the default `[1]` (then the run names, the
    /// figure and its title show them).
    pub fn sweeps_intervals(&self) -> bool {
        self.intervals != DEFAULT_INTERVALS
    }

    /// The (safety, interval) pairs of the rows, in their order: each safety of the list with
    /// each interval of its list.
    pub fn pairs(&self) -> Vec<(f64, u32)> {
        self.safeties
            .iter()
            .flat_map(|&f| self.intervals.iter().map(move |&n| (f, n)))
            .collect()
    }

    /// The smallest safety factor (the reference row's).
    pub fn reference(&self) -> f64 {
        self.safeties.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The smallest recompute interval (the reference row's; 1 for an empty list).
    pub fn reference_interval(&self) -> u32 {
        self.intervals.iter().copied().min().unwrap_or(1)
    }
}

/// `(x − r)/|r|`: 0 when `x == r` (the reference itself), NaN when `r` is 0 or not finite.
fn rel(x: f64, r: f64) -> f64 {
    if x == r { 0.0 } else { (x - r) / r.abs() }
}

/// The rows, in the spec's order ([`SafetySpec::pairs`]), from every run's summary
/// (`summaries[2k]` the tension and `summaries[2k + 1]` the compression test of the k-th
/// pair).
pub fn rows(spec: &SafetySpec, summaries: &[LabSummary]) -> Vec<SafetyRow> {
    let mut rows: Vec<SafetyRow> = spec
        .pairs()
        .into_iter()
        .zip(summaries.chunks_exact(2))
        .map(|((safety, interval), pair)| {
            let (t, c) = (&pair[0], &pair[1]);
            SafetyRow {
                safety,
                interval,
                timestep_s: t.timestep_s,
                cycles: [t.cycles, c.cycles],
                wall_seconds: t.wall_seconds + c.wall_seconds,
                youngs_modulus_pa: t.youngs_modulus_pa,
                poisson_ratio: t.poisson_ratio,
                tension_peak_pa: t.peak_stress_pa,
                compression_peak_pa: c.peak_stress_pa,
                reached: t.reached && c.reached,
                diff: SafetyDiffs {
                    youngs_modulus: 0.0,
                    poisson_ratio: 0.0,
                    tension_peak: 0.0,
                    compression_peak: 0.0,
                },
            }
        })
        .collect();
    let (reference, ref_interval) = (spec.reference(), spec.reference_interval());
    if let Some(r) = rows
        .iter()
        .find(|r| r.safety == reference && r.interval == ref_interval)
        .cloned()
    {
        for x in &mut rows {
            x.diff = SafetyDiffs {
                youngs_modulus: rel(x.youngs_modulus_pa, r.youngs_modulus_pa),
                poisson_ratio: rel(x.poisson_ratio, r.poisson_ratio),
                tension_peak: rel(x.tension_peak_pa, r.tension_peak_pa),
                // Compression peaks are negative: on the magnitudes, a stronger specimen is a
                // positive change (and the reference's own stays +0, not −0).
                compression_peak: rel(-x.compression_peak_pa, -r.compression_peak_pa),
            };
        }
    }
    rows
}

/// The runs of a sweep, in the order of [`rows`]' summaries (the k-th pair's tension run at
/// `2k`, its compression run at `2k + 1`), and the order the workers take them: smallest
/// safety first (the longest runs), then smallest interval (the dearest cycles), compression
/// before tension (more cycles).
pub fn runs(spec: &SafetySpec) -> (Vec<LabJob>, Vec<usize>) {
    let pairs = spec.pairs();
    let mut list: Vec<LabJob> = Vec::new();
    for &(f, n) in &pairs {
        for test in spec.tests {
            let mut lab = LabSpec::new(test, spec.rate, None, &spec.variant);
            lab.name = spec.run_name(test, f, n);
            list.push(LabJob {
                state: 0,
                spec: lab,
                params: LabParams {
                    timestep_safety: Some(f),
                    timestep_interval: Some(n),
                    ..LabParams::default()
                },
            });
        }
    }
    let mut order: Vec<usize> = (0..list.len()).collect();
    order.sort_by(|&a, &b| {
        let ((fa, na), (fb, nb)) = (pairs[a / 2], pairs[b / 2]);
        fa.total_cmp(&fb)
            .then(na.cmp(&nb))
            .then((b % 2).cmp(&(a % 2)))
    });
    (list, order)
}

/// The rows from every run's summary (in [`runs`]' list order) and the files `samples.csv`,
/// `safety.md` and `safety.svg` in `dir`.
pub fn finish(spec: &SafetySpec, summaries: &[LabSummary], dir: &Path) -> Result<Vec<SafetyRow>> {
    let rows = rows(spec, summaries);
    write_files(spec, &rows, dir)?;
    Ok(rows)
}

/// Runs the sweep from `state` (a bonded state with an automatic timestep: a fixed one is an
/// error naming `timestep_safety`; every run sets the safety and the interval, so the state's
/// own interval plays no part), writing under `out/<spec.name>/`; `done` sees every
/// run's summary as it finishes (any order). Returns the rows in the spec's order.
pub fn run_safety_sweep<M: ContactModel>(
    state: &Solver<M>,
    spec: &SafetySpec,
    out: &Path,
    mut done: impl FnMut(&LabSummary),
) -> Result<Vec<SafetyRow>> {
    spec.validate()?;
    let dir = out.join(&spec.name);
    let (list, order) = runs(spec);
    let ordered: Vec<LabJob> = order.iter().map(|&k| list[k].clone()).collect();
    let jobs = if spec.jobs == 0 {
        default_jobs()
    } else {
        spec.jobs
    };
    let results = run_list(
        std::slice::from_ref(state),
        &ordered,
        Some(&dir),
        jobs,
        |_, r| {
            if let Ok(o) = r {
                done(&o.summary);
            }
        },
    )?;
    let mut summaries: Vec<Option<LabSummary>> = vec![None; list.len()];
    for (&k, r) in order.iter().zip(results) {
        summaries[k] = Some(r?.summary);
    }
    let summaries: Vec<LabSummary> = summaries.into_iter().flatten().collect();
    finish(spec, &summaries, &dir)
}

/// `samples.csv`, `safety.md` and `safety.svg`.
fn write_files(spec: &SafetySpec, rows: &[SafetyRow], dir: &Path) -> Result<()> {
    let mut csv = String::from(
        "safety,timestep_s,tension_cycles,compression_cycles,interval,wall_seconds,youngs_modulus_pa,poisson_ratio,tension_peak_pa,compression_peak_pa,reached,rel_youngs_modulus,rel_poisson_ratio,rel_tension_peak,rel_compression_peak\n",
    );
    for r in rows {
        csv += &format!(
            "{},{:e},{},{},{},{:.3},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{:e}\n",
            r.safety,
            r.timestep_s,
            r.cycles[0],
            r.cycles[1],
            r.interval,
            r.wall_seconds,
            r.youngs_modulus_pa,
            r.poisson_ratio,
            r.tension_peak_pa,
            r.compression_peak_pa,
            r.reached,
            r.diff.youngs_modulus,
            r.diff.poisson_ratio,
            r.diff.tension_peak,
            r.diff.compression_peak
        );
    }
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        harness::report::write_atomic(&path, bytes).map_err(|e| plot_err(&path, e))
    };
    write("samples.csv", csv.as_bytes())?;
    write("safety.md", markdown(spec, rows).as_bytes())?;
    write("safety.svg", svg(spec, rows, dir)?.as_bytes())?;
    Ok(())
}

/// Two panels in one SVG, stacked: the relative differences (%) and the wall time (s) against
/// the safety factor, one line per quantity and interval (their scales differ by orders of
/// magnitude, so one axis would flatten the differences); against the interval (cycles)
/// instead when the sweep has one safety and several intervals.
fn svg(spec: &SafetySpec, rows: &[SafetyRow], dir: &Path) -> Result<String> {
    let by_interval = spec.safeties.len() == 1 && spec.intervals.len() > 1;
    // The lines: one per interval against the safety, or one against the interval.
    let groups: Vec<(String, Vec<&SafetyRow>)> = if by_interval {
        vec![(String::new(), rows.iter().collect())]
    } else {
        spec.intervals
            .iter()
            .map(|&n| {
                let tag = if spec.sweeps_intervals() {
                    format!(", interval {n}")
                } else {
                    String::new()
                };
                (tag, rows.iter().filter(|r| r.interval == n).collect())
            })
            .collect()
    };
    let x = |r: &SafetyRow| {
        if by_interval {
            f64::from(r.interval)
        } else {
            r.safety
        }
    };
    let [t, c] = spec.tests.map(LabTest::name);
    type Of = fn(&SafetyRow) -> f64;
    let quantities: [(String, Of); 3] = [
        (format!("{t} peak (%)"), |r| 100.0 * r.diff.tension_peak),
        (format!("|{c} peak| (%)"), |r| {
            100.0 * r.diff.compression_peak
        }),
        ("E (%)".to_string(), |r| 100.0 * r.diff.youngs_modulus),
    ];
    let mut diffs = Vec::new();
    let mut wall = Vec::new();
    for (tag, g) in &groups {
        for (label, f) in &quantities {
            diffs.push((
                format!("{label}{tag}"),
                g.iter().map(|r| (x(r), f(r))).collect::<Vec<_>>(),
            ));
        }
        wall.push((
            format!("wall time, both tests (s){tag}"),
            g.iter().map(|r| (x(r), r.wall_seconds)).collect::<Vec<_>>(),
        ));
    }
    let reference = if spec.sweeps_intervals() {
        format!(
            "safety {} at interval {}",
            spec.reference(),
            spec.reference_interval()
        )
    } else {
        format!("safety {}", spec.reference())
    };
    let (what, x_label) = if by_interval {
        (
            format!("timestep interval sweep (safety {})", spec.reference()),
            "timestep recompute interval (cycles)",
        )
    } else {
        (
            "timestep safety sweep".to_string(),
            "timestep safety factor",
        )
    };
    let err = |e| plot_err(&dir.join("safety.svg"), e);
    let (w, h) = (900u32, 500u32);
    let top = harness::report::plot::svg_xy(
        &format!("{what}: relative difference from {reference}"),
        x_label,
        "relative difference (%)",
        (w, h),
        &diffs,
    )
    .map_err(err)?;
    let bottom = harness::report::plot::svg_xy(
        &format!("{what}: wall time"),
        x_label,
        "wall time (s)",
        (w, h),
        &wall,
    )
    .map_err(err)?;
    // Nested <svg> elements: the second panel placed below the first.
    let strip = |s: &str| {
        s.find("<svg")
            .map_or_else(|| s.to_string(), |k| s[k..].to_string())
    };
    let bottom = strip(&bottom).replacen("<svg ", &format!("<svg y=\"{h}\" "), 1);
    Ok(format!(
        "<svg width=\"{w}\" height=\"{}\" viewBox=\"0 0 {w} {}\" xmlns=\"http://www.w3.org/2000/svg\">\n{}\n{bottom}\n</svg>\n",
        2 * h,
        2 * h,
        strip(&top)
    ))
}

/// The per-pair table (safety, then the recompute interval in cycles); differences in % from
/// the reference row (the smallest safety at the smallest interval).
pub fn markdown(spec: &SafetySpec, rows: &[SafetyRow]) -> String {
    let [t, c] = spec.tests.map(LabTest::name);
    let pct = |x: f64| {
        if x.is_finite() {
            format!("{:+.3}", 100.0 * x)
        } else {
            "-".into()
        }
    };
    let mut md = format!(
        "| safety | Δt (s) | interval | cycles {t} | cycles {c} | wall s | E (GPa) | ν | {t} peak (MPa) | {c} peak (MPa) | ΔE % | Δν % | Δ{t} peak % | Δ\\|{c} peak\\| % |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        md += &format!(
            "| {}{} | {:.3e} | {} | {} | {} | {:.1} | {:.3} | {:.4} | {:.3} | {:.3} | {} | {} | {} | {} |\n",
            r.safety,
            if r.reached { "" } else { " (cap)" },
            r.timestep_s,
            r.interval,
            r.cycles[0],
            r.cycles[1],
            r.wall_seconds,
            r.youngs_modulus_pa / 1e9,
            r.poisson_ratio,
            r.tension_peak_pa / 1e6,
            r.compression_peak_pa / 1e6,
            pct(r.diff.youngs_modulus),
            pct(r.diff.poisson_ratio),
            pct(r.diff.tension_peak),
            pct(r.diff.compression_peak)
        );
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_difference_is_zero_on_the_reference_and_signed_otherwise() {
        assert_eq!(rel(3.5e6, 3.5e6), 0.0);
        assert!((rel(1.1, 1.0) - 0.1).abs() < 1e-15);
        // A negative reference: the magnitude divides, so the sign is x − r's.
        assert!((rel(-1.1, -1.0) + 0.1).abs() < 1e-15);
        assert!(rel(1.0, 0.0).is_infinite());
    }

    #[test]
    fn bad_specs_name_the_key_and_the_range() {
        let ok = SafetySpec::new("S0");
        assert!(ok.validate().is_ok());
        assert_eq!(ok.reference(), 0.25);
        for (bad, key, allowed) in [
            (vec![], "safeties", "at least one"),
            (vec![0.5, 0.0], "safeties", "(0, 1]"),
            (vec![1.5], "safeties", "(0, 1]"),
            (vec![f64::NAN], "safeties", "(0, 1]"),
            (vec![0.5, 0.5], "safeties", "distinct"),
        ] {
            let s = SafetySpec {
                safeties: bad,
                ..ok.clone()
            };
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(key) && e.contains(allowed), "{e}");
        }
        let s = SafetySpec {
            tests: [LabTest::Tt2, LabTest::Triax],
            ..ok.clone()
        };
        assert!(s.validate().unwrap_err().to_string().contains("`tests`"));
        assert_eq!(ok.run_name(LabTest::Ucs2, 0.5, 1), "ucs2-S0-safety0.5");
        // An interval sweep names the interval of every run, 1 included.
        let iv = SafetySpec {
            intervals: vec![1, 10],
            ..ok.clone()
        };
        assert!(iv.validate().is_ok());
        assert_eq!(
            iv.run_name(LabTest::Tt2, 0.8, 1),
            "tt2-S0-safety0.8-interval1"
        );
        assert_eq!(
            iv.run_name(LabTest::Tt2, 0.8, 10),
            "tt2-S0-safety0.8-interval10"
        );
        assert_eq!(iv.pairs().len(), 8);
        assert_eq!(iv.pairs()[..2], [(0.25, 1), (0.25, 10)]);
        assert_eq!((iv.reference(), iv.reference_interval()), (0.25, 1));
        for (bad, allowed) in [
            (vec![], "at least one"),
            (vec![1, 0], "from 1 to"),
            (vec![10, 10], "distinct"),
        ] {
            let s = SafetySpec {
                intervals: bad,
                ..ok.clone()
            };
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains("`intervals`") && e.contains(allowed), "{e}");
        }
    }
}
